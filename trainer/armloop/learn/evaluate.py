"""Held-out evaluation of an inverse-dynamics network, the way the firmware runs it.

Each trajectory is streamed from the zero state over its whole length, one
step() per sample (per tick), in eval mode (no dropout). Reported per joint,
overall (all samples pooled) and per trajectory:

  * rmse_nm: torque RMSE, N m;
  * variance_explained: 1 - SSE / SST, SST about the mean torque (of the
    trajectory, or of all samples pooled) -- the paper's "up to 90 % of the
    required torque";
  * max_abs_error_nm.

The same numbers for the nominal rigid-body model the controller already has,
tau = M qdd + C dq + G without friction (armloop.learn.twolink), on the same
data; `error_reduction_vs_nominal` = 1 - SSE_network / SSE_nominal says how
much of the nominal model's squared error the network removes (negative: the
network is worse than the model it would replace).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Optional

import numpy as np
import torch

from armloop.learn import twolink
from armloop.learn.models import InverseDynamicsRNN


def predict(model: InverseDynamicsRNN, features: np.ndarray, device="cpu", mode: str = "step") -> np.ndarray:
    """(N, 6) raw features -> (N, 2) torque, from the zero state. mode "step": one step()
    per sample (the firmware's loop); "sequence": one forward() over the whole sequence
    (the same recurrence, faster; tests check the two agree)."""
    if mode not in ("step", "sequence"):
        raise ValueError(f"mode must be step or sequence, got {mode!r}")
    model.eval()
    x = torch.as_tensor(np.asarray(features), dtype=torch.float32, device=device)
    # Batch 1: every step is a few small matrix-vector products, where worker threads only
    # add synchronisation (on a busy 2-core machine 2 threads ran 15x slower than 1).
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        with torch.inference_mode():
            if mode == "sequence":
                tau, _ = model(x[None])
                return tau[0].double().cpu().numpy()
            out = torch.empty(x.shape[0], 2, dtype=torch.float32, device=device)
            state = None
            for k in range(x.shape[0]):
                tau, state = model.step(x[k:k + 1], state)
                out[k] = tau[0]
            return out.double().cpu().numpy()
    finally:
        torch.set_num_threads(threads)


def _stats(pred: np.ndarray, target: np.ndarray) -> dict:
    err = pred - target
    sse = (err**2).sum(axis=0)
    sst = ((target - target.mean(axis=0)) ** 2).sum(axis=0)
    return {"rmse_nm": np.sqrt(sse / len(target)).tolist(),
            "variance_explained": (1.0 - sse / np.where(sst > 0, sst, np.nan)).tolist(),
            "max_abs_error_nm": np.abs(err).max(axis=0).tolist(),
            "sse": sse.tolist(), "sst": sst.tolist()}


def _compare(net: dict, nom: dict) -> list[float]:
    return [1.0 - a / b if b > 0 else float("nan") for a, b in zip(net["sse"], nom["sse"])]


def evaluate(model: InverseDynamicsRNN, trajectories, device="cpu", mode: str = "step",
             nominal_params: twolink.TwoLinkParams = twolink.TwoLinkParams()) -> dict:
    """Streams every trajectory (objects with name, q, dq, qdd, tau, features(), targets())."""
    model = model.to(device)
    per, preds, noms, targets = [], [], [], []
    for tr in trajectories:
        target = np.asarray(tr.targets(), dtype=np.float64)
        pred = predict(model, tr.features(), device=device, mode=mode)
        nom = twolink.inverse_dynamics(tr.q, tr.dq, tr.qdd, nominal_params)
        net_s, nom_s = _stats(pred, target), _stats(nom, target)
        per.append({"name": tr.name, "samples": len(target), "network": net_s, "nominal": nom_s,
                    "error_reduction_vs_nominal": _compare(net_s, nom_s)})
        preds.append(pred)
        noms.append(nom)
        targets.append(target)
    if not per:
        raise ValueError("evaluate: no trajectories")
    target = np.concatenate(targets)
    net_s, nom_s = _stats(np.concatenate(preds), target), _stats(np.concatenate(noms), target)
    return {"mode": mode, "cell": model.cell, "samples": int(len(target)),
            "overall": {"network": net_s, "nominal": nom_s,
                        "error_reduction_vs_nominal": _compare(net_s, nom_s)},
            "trajectories": per}


def summary(result: dict) -> dict:
    """The overall numbers only (what a model's meta keeps)."""
    o = result["overall"]
    return {"samples": result["samples"], "mode": result["mode"],
            "rmse_nm": o["network"]["rmse_nm"], "variance_explained": o["network"]["variance_explained"],
            "nominal_rmse_nm": o["nominal"]["rmse_nm"],
            "nominal_variance_explained": o["nominal"]["variance_explained"],
            "error_reduction_vs_nominal": o["error_reduction_vs_nominal"]}


def print_report(result: dict, console=None, title: Optional[str] = None) -> None:
    from rich.table import Table

    from armloop.console import report_console

    console = console or report_console()
    table = Table(title=title or f"{result['cell']} inverse dynamics, streamed from zero state "
                                 f"({result['mode']}, {result['samples']:,} samples)")
    for col in ("trajectory", "joint", "RMSE net (N m)", "RMSE nominal (N m)", "var. expl. net",
                "var. expl. nominal", "max |e| net", "SSE cut vs nominal"):
        table.add_column(col, justify="left" if col == "trajectory" else "right")
    rows = [(r["name"], r) for r in result["trajectories"]] + [("overall", result["overall"])]
    for name, r in rows:
        for j in range(2):
            table.add_row(name if j == 0 else "", str(j + 1), f"{r['network']['rmse_nm'][j]:.3f}",
                          f"{r['nominal']['rmse_nm'][j]:.3f}", f"{100 * r['network']['variance_explained'][j]:.2f} %",
                          f"{100 * r['nominal']['variance_explained'][j]:.2f} %",
                          f"{r['network']['max_abs_error_nm'][j]:.3f}",
                          f"{100 * r['error_reduction_vs_nominal'][j]:.1f} %",
                          end_section=(j == 1 and name != "overall"))
    console.print(table)


def write_report(result: dict, path: Path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(result, indent=2) + "\n")
    return path
