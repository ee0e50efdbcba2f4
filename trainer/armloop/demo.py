"""The main job: Table 2 of Patel et al. reproduced by measurement, for the
model-based ASMC and the learned LSTM+ASMC and GRU+ASMC (the committed int8
models, as the firmware ships).

Three smooth 10 s test trajectories (the built-in family, seeds 1-3, held
out of the networks' training data), each without and with the step
disturbance d = (250, 100) N m from t = 7 s, at 1 kHz in lockstep over the
UDP CAN bus. Prints a table beside the paper's numbers and writes
DIR/summary.json and DIR/figure7.png (ASMC). `armloop report table2` has
every controller and precision.
"""

from __future__ import annotations

import json
from pathlib import Path

from rich.console import Console
from rich.table import Table

from armloop.console import report_console

from armloop.closed_loop import RunConfig, run_closed_loop
from armloop.plots import figure7, figure8

# Patel et al., Table 2 (degrees): joint 1, joint 2, average.
PAPER = {
    ("asmc", None): (0.0413, 0.0616, 0.0514),
    ("asmc", 7.0): (0.0429, 0.0685, 0.0557),
    ("lstm+asmc", None): (0.1608, 0.1810, 0.1709),
    ("lstm+asmc", 7.0): (0.1613, 0.1824, 0.1718),
    ("gru+asmc", None): (0.1598, 0.1790, 0.1694),
    ("gru+asmc", 7.0): (0.1603, 0.1804, 0.1703),
}
# (controller, precision): the learned ones run the committed int8 headers.
CONTROLLERS = (("asmc", None), ("lstm+asmc", "s8"), ("gru+asmc", "s8"))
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
    for controller, precision in CONTROLLERS:
        for trajectory in TEST_TRAJECTORIES:
            for t_dist in (None, DISTURBANCE_TIME_S):
                scenario = f"{trajectory.replace(':', '')}_{'dist' if t_dist else 'nodist'}"
                tag = scenario if controller == "asmc" else f"{controller.replace('+', '_')}_{precision}/{scenario}"
                cfg = RunConfig(out_dir=out_dir / tag, controller=controller, trajectory=trajectory, bus=bus,
                                clock=clock, duration_s=duration_s, disturbance_time_s=t_dist)
                if precision is not None:
                    cfg.precision = precision
                label = controller.upper() + ("" if precision is None else f" ({precision})")
                with console.status(f"closed loop: {label} on {trajectory}"
                                    f"{'' if t_dist is None else ', disturbance at 7 s'}"):
                    res = run_closed_loop(cfg)
                results.append((label, controller, trajectory, t_dist, res))

    table = Table(title="1 kHz, ODE two-link arm over CAN (cf. Patel et al. Table 2)")
    for col in ("controller", "trajectory", "d(t)", "RMSE q1 (deg)", "RMSE q2 (deg)", "avg RMSE (deg)",
                "peak |e| after d, q1/q2 (deg)", "recovery q1/q2 (s)", "x real time"):
        table.add_column(col, justify="right")
    summary = {"runs": [], "averages": {}}
    for label, controller, trajectory, t_dist, res in results:
        m = res.metrics
        table.add_row(label, trajectory, "none" if t_dist is None else f"t = {t_dist:g} s",
                      _fmt(m["rmse_deg"][0]), _fmt(m["rmse_deg"][1]), _fmt(m["avg_rmse_deg"]),
                      _fmt(m["peak_error_after_disturbance_deg"], 3),
                      _fmt(m["recovery_time_s"], 3), _fmt(m["realtime_factor"], 1))
        summary["runs"].append({"controller": label, "trajectory": trajectory, "disturbance_time_s": t_dist,
                                "out_dir": str(res.out_dir),
                                **{k: m[k] for k in ("rmse_deg", "avg_rmse_deg", "max_abs_error_deg",
                                                     "peak_error_after_disturbance_deg",
                                                     "recovery_time_s", "realtime_factor",
                                                     "tick_compute_us", "bus_load")}})
    for label, controller in dict.fromkeys((lbl, c) for lbl, c, *_ in results):
        for t_dist in (None, DISTURBANCE_TIME_S):
            paper = PAPER[(controller, t_dist)]
            rows = [r.metrics for (lbl, _, _, d, r) in results if lbl == label and d == t_dist]
            j1 = sum(m["rmse_deg"][0] for m in rows) / len(rows)
            j2 = sum(m["rmse_deg"][1] for m in rows) / len(rows)
            avg = (j1 + j2) / 2
            when = "none" if t_dist is None else f"t = {t_dist:g} s"
            table.add_row(f"[bold]{label}[/]", "mean of 3", when, _fmt(j1), _fmt(j2), f"[bold]{avg:.4f}[/]",
                          "", "", "")
            table.add_row("[dim]paper[/]", "", when, *(f"[dim]{v:.4f}[/]" for v in paper), "", "", "")
            key = f"{label}/{'no_disturbance' if t_dist is None else 'disturbance'}"
            summary["averages"][key] = {"rmse_deg": [j1, j2], "avg_rmse_deg": avg, "paper": list(paper),
                                        "at_or_below_paper": avg <= paper[2]}
    console.print(table)
    fig = figure7([("no disturbance", out_dir / "sines1_nodist", None),
                   ("disturbance at 7 s", out_dir / "sines1_dist", DISTURBANCE_TIME_S)],
                  out_dir / "figure7.png")
    fig8 = figure8({d is not None: [(label, res.out_dir) for (label, _, tr, dd, res) in results
                                    if tr == TEST_TRAJECTORIES[0] and dd == d]
                    for d in (None, DISTURBANCE_TIME_S)}, DISTURBANCE_TIME_S, out_dir / "figure8.png")
    (out_dir / "summary.json").write_text(json.dumps(summary, indent=2))
    console.print(f"figures and traces in {out_dir} (Figure 7 style: {fig.name}, Figure 8 style: {fig8.name})")
    return summary
