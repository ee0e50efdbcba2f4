"""Revez's DOF study (thesis chapter 6) on his arms of 1..7 joints.

His network, as he describes it (sections 5.2-5.3): 3 inputs (target x, y, z),
one hidden layer of sigmoid units, a linear output per joint, full-batch
gradient descent ("iterations"), learning rate 0.25, loss sin^2(delta/2)
(eq. 5.13) on each joint, training data from random joint angles through the
FK model. Figure 6.1: final loss after 10 000 iterations with 12 hidden neurons
vs the number of joints. Figure 6.2: hidden neurons needed to bring the loss
below a threshold (he settled on 0.42, his 5-degree goal being out of reach
for 2 joints already) vs the number of joints.

What he does not give and we fix (say so in the report):
  * The loss reduction: we take the mean over samples and joints. That makes
    his feasibility goal 1.90e-3 exactly a uniform 5 deg error, sin^2(2.5 deg),
    for any number of joints, which is how he relates the two. A sum over the
    joints would make 0.42 a 7x stricter threshold at 7 joints.
  * Sample count and the targets' scaling (ours: `samples` random poses; targets
    fed in metres as he does, his arms reach 1 m; joint outputs in radians).
  * The arms' geometry (armloop.ik.arms.revez_arm: links 1/n m, axes z, y, z, ...,
    angles in [-pi, pi]).
The 0.42 threshold is thus a mean sin^2 of 0.42, i.e. barely better than a
constant guess (0.5 for uniform angles); we also report the thresholds of a
uniform 60 deg and 30 deg error and of his 5 deg goal.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
import torch
from torch import nn

from armloop.ik import nets
from armloop.ik.arms import revez_arm
from armloop.ik.kinematics import fk_position

PAPER_LR = 0.25
PAPER_ITERATIONS = 10_000
PAPER_HIDDEN = 12
PAPER_THRESHOLD = 0.42
PAPER_GOAL = 1.90e-3  # ~ sin^2(2.5 deg): his "average difference < 5 degrees"


@dataclass(frozen=True)
class RevezConfig:
    joints: tuple = (1, 2, 3, 4, 5, 6, 7)
    samples: int = 1000
    test_samples: int = 2000
    iterations: int = PAPER_ITERATIONS
    lr: float = PAPER_LR
    hidden: int = PAPER_HIDDEN
    hidden_sweep: tuple = (1, 2, 4, 8, 12, 16, 32, 64, 128)
    thresholds: tuple = (PAPER_THRESHOLD, nets.sin2_of_degrees(60.0), nets.sin2_of_degrees(30.0), PAPER_GOAL)
    seed: int = 0


def revez_data(n: int, samples: int, seed: int) -> tuple[torch.Tensor, torch.Tensor]:
    """(p (S,3) m, q (S,n) rad): joint angles uniform in the arm's limits through FK."""
    spec = revez_arm(n)
    rng = np.random.default_rng(seed)
    lo, hi = spec.limits()
    q = rng.uniform(lo, hi, size=(samples, n))
    p = fk_position(spec, torch.from_numpy(q)).numpy()
    return torch.tensor(p, dtype=torch.float32), torch.tensor(q, dtype=torch.float32)


class RevezNet(nn.Module):
    """3 -> hidden (sigmoid) -> n (linear), his BPNN."""

    def __init__(self, n: int, hidden: int):
        super().__init__()
        self.hidden = nn.Linear(3, hidden)
        self.out = nn.Linear(hidden, n)

    def forward(self, p):
        return self.out(torch.sigmoid(self.hidden(p)))


def _gd(net: RevezNet, p: torch.Tensor, q: torch.Tensor, iterations: int, lr: float) -> None:
    """Full-batch gradient descent with hand-written back-propagation, as Revez (his
    dz2 = dL/dA2; here dL/dA2 = sin(delta) / (2 S n) for the mean sin^2(delta/2)):
    about 10x faster than autograd at these sizes."""
    w1, b1 = net.hidden.weight.data, net.hidden.bias.data
    w2, b2 = net.out.weight.data, net.out.bias.data
    scale = 1.0 / (2.0 * q.numel())
    for _ in range(iterations):
        a1 = torch.sigmoid(torch.addmm(b1, p, w1.t()))
        a2 = torch.addmm(b2, a1, w2.t())
        dz2 = torch.sin(a2 - q).mul_(scale)
        gw2 = dz2.t() @ a1
        gb2 = dz2.sum(0)
        dz1 = (dz2 @ w2).mul_(a1).mul_(1.0 - a1)
        gw1 = dz1.t() @ p
        gb1 = dz1.sum(0)
        w2.sub_(lr * gw2)
        b2.sub_(lr * gb2)
        w1.sub_(lr * gw1)
        b1.sub_(lr * gb1)


def train_revez(n: int, hidden: int, cfg: RevezConfig, seed_offset: int = 0) -> dict:
    """Full-batch gradient descent; returns final train loss, test loss and mean angle error."""
    p, q = revez_data(n, cfg.samples, cfg.seed + 17 * n)
    pt, qt = revez_data(n, cfg.test_samples, cfg.seed + 17 * n + 1)
    torch.manual_seed(cfg.seed + seed_offset)
    net = RevezNet(n, hidden)
    t0 = time.perf_counter()
    with torch.no_grad():
        _gd(net, p, q, cfg.iterations, cfg.lr)
        train_loss = float(nets.sin2_loss(net(p), q))
        pred = net(pt)
        test_loss = float(nets.sin2_loss(pred, qt))
        d = pred - qt
        ang = float(torch.rad2deg(torch.atan2(torch.sin(d), torch.cos(d)).abs()).mean())
        dist = float(torch.linalg.norm(fk_position(revez_arm(n), pred.double()) - pt.double(), dim=1).mean())
    return {"joints": n, "hidden": hidden, "train_loss": train_loss, "test_loss": test_loss,
            "mean_angle_error_deg": ang, "mean_distance_error_m": dist,
            "seconds": time.perf_counter() - t0}


def neurons_needed(n: int, cfg: RevezConfig, runs: dict) -> dict:
    """Smallest hidden size in the sweep whose final training loss is below each threshold
    (None: not reached in the sweep). `runs` caches (n, hidden) -> result."""
    out = {}
    for h in cfg.hidden_sweep:
        if (n, h) not in runs:
            runs[(n, h)] = train_revez(n, h, cfg)
        loss = runs[(n, h)]["train_loss"]
        for thr in cfg.thresholds:
            key = f"{thr:.4g}"
            if key not in out and loss < thr:
                out[key] = h
        if all(f"{thr:.4g}" in out for thr in cfg.thresholds):
            break
    return {f"{thr:.4g}": out.get(f"{thr:.4g}") for thr in cfg.thresholds}


def run_study(cfg: RevezConfig, log=lambda s: None) -> dict:
    """Figure 6.1 (final loss at cfg.hidden neurons vs joints) and Figure 6.2 (neurons needed)."""
    runs: dict = {}
    fig61 = []
    for n in cfg.joints:
        r = train_revez(n, cfg.hidden, cfg)
        runs[(n, cfg.hidden)] = r
        fig61.append(r)
        log(f"revez {n} joints, {cfg.hidden} hidden: loss {r['train_loss']:.4g}, "
            f"mean angle error {r['mean_angle_error_deg']:.1f} deg ({r['seconds']:.1f} s)")
    fig62 = []
    for n in cfg.joints:
        need = neurons_needed(n, cfg, runs)
        fig62.append({"joints": n, "neurons_needed": need})
        log(f"revez {n} joints: neurons needed {need}")
    return {"config": {k: (list(v) if isinstance(v, tuple) else v) for k, v in cfg.__dict__.items()},
            "figure_6_1": fig61, "figure_6_2": fig62,
            "all_runs": [runs[k] for k in sorted(runs)],
            "goal_deg": 5.0, "goal_loss": PAPER_GOAL,
            "thresholds_deg": {f"{t:.4g}": math.degrees(2 * math.asin(math.sqrt(t))) for t in cfg.thresholds}}
