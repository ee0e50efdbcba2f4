"""The main job: the paper's ASMC rows of Table 2 reproduced by measurement.

Three smooth 10 s test trajectories (the built-in family, seeds 1-3), each
without and with the step disturbance d = (250, 100) N m from t = 7 s, ASMC
at 1 kHz in lockstep over the UDP CAN bus. Prints a table beside the paper's
numbers and writes DIR/summary.json and DIR/figure7.png.
"""

from __future__ import annotations

import json
from pathlib import Path

from rich.console import Console
from rich.table import Table

from armloop.console import report_console

from armloop.closed_loop import RunConfig, run_closed_loop
from armloop.plots import figure7

# Patel et al., Table 2, ASMC rows (degrees): joint 1, joint 2, average.
PAPER_ASMC = {
    None: (0.0413, 0.0616, 0.0514),
    7.0: (0.0429, 0.0685, 0.0557),
}
TEST_TRAJECTORIES = ("sines:1", "sines:2", "sines:3")
DISTURBANCE_TIME_S = 7.0


def _fmt(v, digits=4) -> str:
    if v is None:
        return "-"
    if isinstance(v, (list, tuple)):
        return "/".join(_fmt(x, digits) for x in v)
    return f"{v:.{digits}f}"


def run_demo(out_dir: Path, bus: str = "udp", clock: str = "lockstep",
             duration_s: float = 10.0, console: Console | None = None) -> dict:
    console = console or report_console()
    results = []
    for trajectory in TEST_TRAJECTORIES:
        for t_dist in (None, DISTURBANCE_TIME_S):
            tag = f"{trajectory.replace(':', '')}_{'dist' if t_dist else 'nodist'}"
            cfg = RunConfig(out_dir=out_dir / tag, trajectory=trajectory, bus=bus, clock=clock,
                            duration_s=duration_s, disturbance_time_s=t_dist)
            with console.status(f"closed loop: ASMC on {trajectory}"
                                f"{'' if t_dist is None else ', disturbance at 7 s'}"):
                res = run_closed_loop(cfg)
            results.append((trajectory, t_dist, res))

    table = Table(title="ASMC, 1 kHz, ODE two-link arm over CAN (cf. Patel et al. Table 2)")
    for col in ("trajectory", "d(t)", "RMSE q1 (deg)", "RMSE q2 (deg)", "avg RMSE (deg)",
                "peak |e| after d, q1/q2 (deg)", "recovery q1/q2 (s)", "x real time"):
        table.add_column(col, justify="right")
    summary = {"runs": [], "averages": {}}
    for trajectory, t_dist, res in results:
        m = res.metrics
        table.add_row(trajectory, "none" if t_dist is None else f"t = {t_dist:g} s",
                      _fmt(m["rmse_deg"][0]), _fmt(m["rmse_deg"][1]), _fmt(m["avg_rmse_deg"]),
                      _fmt(m["peak_error_after_disturbance_deg"], 3),
                      _fmt(m["recovery_time_s"], 3), _fmt(m["realtime_factor"], 1))
        summary["runs"].append({"trajectory": trajectory, "disturbance_time_s": t_dist,
                                "out_dir": str(res.out_dir),
                                **{k: m[k] for k in ("rmse_deg", "avg_rmse_deg", "max_abs_error_deg",
                                                     "peak_error_after_disturbance_deg",
                                                     "recovery_time_s", "realtime_factor",
                                                     "tick_compute_us", "bus_load")}})
    for t_dist, paper in PAPER_ASMC.items():
        rows = [r.metrics for (_, d, r) in results if d == t_dist]
        j1 = sum(m["rmse_deg"][0] for m in rows) / len(rows)
        j2 = sum(m["rmse_deg"][1] for m in rows) / len(rows)
        avg = (j1 + j2) / 2
        label = "none" if t_dist is None else f"t = {t_dist:g} s"
        table.add_row("[bold]mean of 3[/]", label, _fmt(j1), _fmt(j2), f"[bold]{avg:.4f}[/]", "", "", "")
        table.add_row("[dim]paper[/]", label, *(f"[dim]{v:.4f}[/]" for v in paper), "", "", "")
        summary["averages"]["no_disturbance" if t_dist is None else "disturbance"] = {
            "rmse_deg": [j1, j2], "avg_rmse_deg": avg, "paper": list(paper),
            "at_or_below_paper": avg <= paper[2]}
    console.print(table)
    fig = figure7([("no disturbance", out_dir / "sines1_nodist", None),
                   ("disturbance at 7 s", out_dir / "sines1_dist", DISTURBANCE_TIME_S)],
                  out_dir / "figure7.png")
    (out_dir / "summary.json").write_text(json.dumps(summary, indent=2))
    console.print(f"figures and traces in {out_dir} (Figure 7 style: {fig.name})")
    return summary
