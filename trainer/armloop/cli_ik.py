"""`armloop ik`: the firmware IK (compiled, firmware/ik) on a CSV of targets."""

from __future__ import annotations

import os
from pathlib import Path

import typer


def ik(
    arm: str = typer.Option("tsai7", "--arm", help="tsai7 (Tsai Table 1, 7 joints) | twolink (the loop's planar arm)"),
    targets: Path = typer.Option(..., "--targets", help="CSV with the header x,y,z (metres), one target per line"),
    out: Path = typer.Option(..., "--out", help="output CSV: q1..qN (rad), err_m, iters, status, time_us, ..."),
    seed: str = typer.Option("none", "--seed", help="net (f32 seed network) | net-s8 | none (home pose)"),
    repeat: int = typer.Option(1, "--repeat", help="solve each target K times, time_us = the median"),
) -> None:
    """Solve position targets with the firmware's IK (damped least squares with joint limits and
    bounded restarts, optionally seeded by the committed network); one row per target."""
    import numpy as np  # here, not at the top: cli.py imports this module for every command

    from armloop import build as build_mod
    from armloop.ik_firmware import STATUSES, IkToolError, run_tool

    if not os.environ.get("ARMLOOP_BUILD_DIR"):
        build_mod.ensure_built("release")
    try:
        rows = run_tool(targets, out, arm=arm, seed=seed, repeat=repeat)
    except IkToolError as e:
        typer.echo(f"[armloop] ik: {e}", err=True)
        raise typer.Exit(1)
    n = len(rows)
    counts = {s: int(np.sum(rows.status == s)) for s in STATUSES}
    if n:
        typer.echo(f"[armloop] ik: {n} targets, " + ", ".join(f"{k} {v}" for k, v in counts.items() if v)
                   + f"; time_us p50 {np.median(rows.time_us):.2f}, max {np.max(rows.time_us):.2f}")
    typer.echo(f"[armloop] wrote {out}")


def register(app: typer.Typer) -> None:
    app.command("ik")(ik)
