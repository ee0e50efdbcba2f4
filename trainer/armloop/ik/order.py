"""Tsai Algorithm 1: greedy optimisation of the HNN's joint output order.

Iteration i (of n-1) tries every joint still unsorted as the next-to-be-output-
last: the candidate HNN is [the other unsorted joints as one MLP stage] then
[that joint] then the already sorted joints, one stage each (Tsai Fig. 10).
Each candidate is trained and scored by its distance error; the best joint is
prepended to the sorted list. After n-1 iterations the one joint left is first.

`evaluate(stages)` is the scorer (train an HNN with those stages, return its
mean distance error); armloop.ik.report passes one that trains on the training
split and scores on the validation split, so the test set never picks the order.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable, Sequence


@dataclass
class OrderSearch:
    order: list                                 # the optimised output order (joint indices)
    iterations: list = field(default_factory=list)  # per iteration: candidates and the choice

    def as_dict(self) -> dict:
        return {"order": self.order, "iterations": self.iterations}


def candidate_stages(unsorted: Sequence[int], theta: int, sorted_: Sequence[int]) -> list:
    """[unsorted - {theta}] + [theta] + sorted, as HNN stages (an empty first group dropped)."""
    rest = [j for j in unsorted if j != theta]
    stages = ([rest] if rest else []) + [[theta]] + [[j] for j in sorted_]
    return stages


def optimise_order(n: int, evaluate: Callable[[list], float],
                   log: Callable[[str], None] = lambda s: None) -> OrderSearch:
    if n < 1:
        raise ValueError(f"optimise_order: n must be >= 1, got {n}")
    unsorted = list(range(n))
    sorted_: list = []
    result = OrderSearch(order=[])
    for it in range(n - 1):
        scores = {}
        for theta in unsorted:
            stages = candidate_stages(unsorted, theta, sorted_)
            scores[theta] = float(evaluate(stages))
            log(f"order iteration {it + 1}: joint {theta} last-but-{len(sorted_)} -> {scores[theta]:.6g}")
        best = min(unsorted, key=lambda t: scores[t])
        result.iterations.append({"iteration": it + 1, "errors": {str(k): v for k, v in scores.items()},
                                  "chosen": best})
        unsorted.remove(best)
        sorted_.insert(0, best)
    result.order = unsorted + sorted_
    return result
