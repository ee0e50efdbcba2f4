"""Benchmark of the closed loop (a report, never a test gate).

Lockstep: how much faster than real time the firmware and the ODE arm close
the loop over the UDP CAN bus, run several times since wall time varies.
Realtime: deadline misses and per-section tick compute at 1 kHz on this
host. Both: bus load for two joints at 1 kHz. Figures go to
DIR/loop_bench.json and DIR/loop_bench.md.
"""

from __future__ import annotations

import json
import platform
import statistics
from pathlib import Path

import numpy as np
from rich.console import Console
from rich.table import Table

from armloop.console import report_console

from armloop.closed_loop import RunConfig, run_closed_loop
from armloop.metrics import load_csv


def _pct(values: np.ndarray) -> dict:
    return {"p50": float(np.percentile(values, 50)), "p99": float(np.percentile(values, 99)),
            "max": float(np.max(values))}


def _sections(run_dirs: list[Path]) -> dict:
    traces = [load_csv(d / "trace.csv") for d in run_dirs]
    return {name: _pct(np.concatenate([t[f"{name}_us"] for t in traces]))
            for name in ("rx", "control", "tx", "compute")}


def run_bench(out_dir: Path, lockstep_runs: int = 5, duration_s: float = 10.0,
              console: Console | None = None) -> dict:
    console = console or report_console()
    lockstep = []
    for i in range(lockstep_runs):
        with console.status(f"lockstep run {i + 1}/{lockstep_runs}"):
            lockstep.append(run_closed_loop(RunConfig(out_dir=out_dir / f"lockstep{i}",
                                                      duration_s=duration_s)))
    with console.status("realtime run"):
        realtime = run_closed_loop(RunConfig(out_dir=out_dir / "realtime", clock="realtime",
                                             duration_s=duration_s))
    factors = [r.metrics["realtime_factor"] for r in lockstep]
    m0 = lockstep[0].metrics
    report = {
        "host": {"machine": platform.machine(), "processor": platform.processor(),
                 "python": platform.python_version()},
        "lockstep": {
            "runs": lockstep_runs,
            "realtime_factor": {"min": min(factors), "median": statistics.median(factors),
                                "max": max(factors)},
            "tick_us": _sections([r.out_dir for r in lockstep]),
            "avg_rmse_deg": [r.metrics["avg_rmse_deg"] for r in lockstep],
        },
        "realtime": {
            "ticks": realtime.metrics["ticks"],
            "wall_s": realtime.metrics["firmware_stats"]["wall_s"],
            "deadline_misses": realtime.metrics["deadline_misses"],
            "tick_us": _sections([realtime.out_dir]),
            "avg_rmse_deg": realtime.metrics["avg_rmse_deg"],
        },
        "bus": m0["bus_frames"],
    }
    (out_dir / "loop_bench.json").write_text(json.dumps(report, indent=2))

    table = Table(title="closed-loop benchmark (report only, never a gate)")
    for col in ("clock", "x real time", "deadline misses", "tick p50/p99/max (us)",
                "control p50/p99/max (us)", "avg RMSE (deg)"):
        table.add_column(col, justify="right")
    fmt = lambda s: f"{s['p50']:.1f}/{s['p99']:.1f}/{s['max']:.0f}"  # noqa: E731
    ls = report["lockstep"]
    table.add_row("lockstep", f"{ls['realtime_factor']['min']:.1f}-{ls['realtime_factor']['max']:.1f} "
                  f"(median {ls['realtime_factor']['median']:.1f})", "-",
                  fmt(ls["tick_us"]["compute"]), fmt(ls["tick_us"]["control"]),
                  f"{statistics.mean(ls['avg_rmse_deg']):.4f}")
    rt = report["realtime"]
    table.add_row("realtime", f"{rt['ticks'] / 1000 / rt['wall_s']:.2f}", str(rt["deadline_misses"]),
                  fmt(rt["tick_us"]["compute"]), fmt(rt["tick_us"]["control"]),
                  f"{rt['avg_rmse_deg']:.4f}")
    console.print(table)
    bus = report["bus"]
    console.print(f"bus: {bus['frames_per_s']:.0f} frames/s, load {bus['nominal']:.1%} of 1 Mbit/s "
                  f"nominal, {bus['worst_case_stuffing']:.1%} with worst-case bit stuffing")
    md = [
        "# Closed-loop benchmark", "",
        f"Host: {report['host']['machine']} {report['host']['processor']}", "",
        "| clock | x real time | deadline misses | tick p50/p99/max (us) | control p50/p99/max (us) |",
        "|---|---|---|---|---|",
        f"| lockstep ({lockstep_runs} runs) | {ls['realtime_factor']['min']:.1f}-{ls['realtime_factor']['max']:.1f} "
        f"(median {ls['realtime_factor']['median']:.1f}) | - | {fmt(ls['tick_us']['compute'])} | "
        f"{fmt(ls['tick_us']['control'])} |",
        f"| realtime | {rt['ticks'] / 1000 / rt['wall_s']:.2f} | {rt['deadline_misses']} | "
        f"{fmt(rt['tick_us']['compute'])} | {fmt(rt['tick_us']['control'])} |", "",
        f"Bus: {bus['frames_per_s']:.0f} frames/s, {bus['nominal']:.1%} of 1 Mbit/s nominal, "
        f"{bus['worst_case_stuffing']:.1%} worst case with bit stuffing.", "",
    ]
    (out_dir / "loop_bench.md").write_text("\n".join(md))
    return report
