"""The firmware IK from Python: runs the compiled `armloop_ik` tool (the same
solver the control binary links, firmware/ik) on a CSV of targets and reads
its per-target rows back. docs/ik_firmware.md describes the solver."""

from __future__ import annotations

import csv
import subprocess
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from armloop import paths

STATUSES = ("converged", "not_converged", "unreachable", "invalid_input")
ARMS = {"tsai7": 7, "twolink": 2}
SEEDS = ("none", "net", "net-s8")


class IkToolError(RuntimeError):
    """armloop_ik refused its input (the message names the file and line) or is missing."""


def ik_binary() -> Path:
    return paths.build_dir() / "firmware" / "ik" / "armloop_ik"


@dataclass
class IkRows:
    """One entry per target, in the input's order."""

    q: np.ndarray          # (n, joints) rad
    err_m: np.ndarray      # (n,) m, distance of the reached point from the target
    iters: np.ndarray      # (n,) FK + Jacobian evaluations
    status: np.ndarray     # (n,) str, one of STATUSES
    time_us: np.ndarray    # (n,) wall time of the solve, median of --repeat
    restarts: np.ndarray   # (n,)
    net_seeded: np.ndarray  # (n,) bool
    reach_m: np.ndarray    # (n, 3) m, the end point at q

    def __len__(self) -> int:
        return len(self.err_m)


def write_targets(path: Path, p: np.ndarray) -> None:
    """p (n, 3) metres -> CSV with the header x,y,z (%.17g, exact round trip)."""
    p = np.asarray(p, dtype=np.float64).reshape(-1, 3)
    path.parent.mkdir(parents=True, exist_ok=True)
    np.savetxt(path, p, delimiter=",", header="x,y,z", comments="", fmt="%.17g")


def run_tool(targets: Path, out: Path, arm: str = "tsai7", seed: str = "none", net_only: bool = False,
             repeat: int = 1, options: dict | None = None) -> IkRows:
    """Runs armloop_ik; options maps tool flags without dashes (tolerance, max-iterations,
    max-restarts) to values. Raises IkToolError with the tool's message."""
    if arm not in ARMS:
        raise IkToolError(f"--arm: one of {', '.join(ARMS)}, got {arm!r}")
    if seed not in SEEDS:
        raise IkToolError(f"--seed: one of {', '.join(SEEDS)}, got {seed!r}")
    exe = ik_binary()
    if not exe.exists():
        raise IkToolError(f"{exe} is not built (cmake --build {paths.build_dir()} --target armloop_ik)")
    cmd = [str(exe), "--arm", arm, "--targets", str(targets), "--out", str(out), "--seed", seed,
           "--repeat", str(repeat)]
    if net_only:
        cmd.append("--net-only")
    for k, v in (options or {}).items():
        cmd += [f"--{k}", str(v)]
    out.parent.mkdir(parents=True, exist_ok=True)
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0:
        raise IkToolError((proc.stderr or proc.stdout).strip() or f"armloop_ik exited {proc.returncode}")
    return read_rows(out, ARMS[arm])


def read_rows(path: Path, joints: int) -> IkRows:
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    col = lambda name, t=float: np.array([t(r[name]) for r in rows])  # noqa: E731
    return IkRows(
        q=np.array([[float(r[f"q{j + 1}"]) for j in range(joints)] for r in rows]).reshape(-1, joints),
        err_m=col("err_m"), iters=col("iters", int), status=col("status", str), time_us=col("time_us"),
        restarts=col("restarts", int), net_seeded=col("net_seeded", int).astype(bool),
        reach_m=np.array([[float(r[k]) for k in ("reach_x", "reach_y", "reach_z")] for r in rows]).reshape(-1, 3),
    )
