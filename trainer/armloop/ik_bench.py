"""IK benchmark (a report, never a gate): on one set of targets the seed
networks never saw (uniform random q within the limits -> FK, seeded), the
firmware IK with and without its network seed, the network alone (f32, s8),
roboticstoolbox-python's C++ ik_LM and ikpy. Success is judged the same way
for every solver: the trainer's FK (torch, float64) of the returned q is
within 0.1 mm of the target and q is within the joint limits. Figures go to
DIR/ik.json and DIR/ik.md.

Timing: armloop rows are the compiled tool's per-solve wall time (median of
--repeat solves of each target, no Python in the loop); rtb and ikpy are
timed around their Python call, as a Python user would call them.
"""

from __future__ import annotations

import json
import math
import os
import platform
import time
from pathlib import Path

import numpy as np
from rich.console import Console
from rich.table import Table

from armloop.console import report_console
from armloop.ik_firmware import IkToolError, run_tool, write_targets

TOL_M = 1e-4
TARGET_SEED = 20261213  # not a seed the trainer's data uses for its nets (armloop.ik.data)

# (row name, --seed, --net-only)
ARMLOOP_ROWS = (
    ("armloop net f32 alone", "net", True),
    ("armloop net s8 alone", "net-s8", True),
    ("armloop DLS + net f32 seed", "net", False),
    ("armloop DLS + net s8 seed", "net-s8", False),
    ("armloop DLS, no seed", "none", False),
)
RTB_ROW = "rtb ik_LM (C++, from Python)"
IKPY_ROW = "ikpy inverse_kinematics"


def _stats(values) -> dict:
    v = np.asarray(values, dtype=np.float64)
    return {"p50": float(np.percentile(v, 50)), "p99": float(np.percentile(v, 99)), "max": float(np.max(v))}


def _judge(q: np.ndarray, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(err_m, solved) per target with the trainer's FK, independent of each solver's report."""
    import torch

    from armloop.ik.arms import TSAI7
    from armloop.ik.kinematics import fk_position

    lo, hi = TSAI7.limits()
    q = np.asarray(q, dtype=np.float64)
    finite = np.all(np.isfinite(q), axis=1)
    reached = fk_position(TSAI7, torch.from_numpy(np.where(finite[:, None], q, 0.0))).numpy()
    err = np.where(finite, np.linalg.norm(reached - p, axis=1), np.inf)
    inside = np.all((q >= lo - 1e-9) & (q <= hi + 1e-9), axis=1)
    return err, (err <= TOL_M) & inside & finite


def _row(name: str, q: np.ndarray, p: np.ndarray, time_us: np.ndarray, iters=None, notes: str = "") -> dict:
    err, solved = _judge(q, p)
    row = {"name": name, "targets": int(len(p)), "solved_share": float(np.mean(solved)),
           "unsolved": int(np.sum(~solved)), "err_m": _stats(err[np.isfinite(err)]) if np.any(np.isfinite(err)) else None,
           "time_us": _stats(time_us), "notes": notes}
    if iters is not None:
        row["iters"] = _stats(iters)
    return row


def tsai7_rtb():
    """roboticstoolbox DHRobot from Tsai Table 1 with the contract's limits; returns its ETS
    (ik_LM on the ETS is the C++ solver without the DHRobot -> ETS conversion per call)."""
    import roboticstoolbox as rtb

    from armloop.ik.arms import TSAI7

    lo, hi = TSAI7.limits()
    links = [rtb.RevoluteDH(d=float(d), a=float(a), alpha=float(al), offset=float(o), qlim=[float(l), float(h)])
             for (o, d, a, al), l, h in zip(np.asarray(TSAI7.dh), lo, hi)]
    return rtb.DHRobot(links, name="tsai7").ets()


def _check_fk(name: str, fk, n: int = 16) -> None:
    """The competitor's model is the same arm: its FK matches the trainer's to 1e-12 m."""
    import torch

    from armloop.ik.arms import TSAI7
    from armloop.ik.kinematics import fk_position

    lo, hi = TSAI7.limits()
    q = lo + (hi - lo) * np.random.default_rng(1).random((n, 7))
    ref = fk_position(TSAI7, torch.from_numpy(q)).numpy()
    worst = max(float(np.max(np.abs(fk(qi) - r))) for qi, r in zip(q, ref))
    if worst > 1e-12:
        raise RuntimeError(f"{name}: its FK differs from armloop's by {worst:.3g} m; the model is wrong")


def _bench_rtb(p: np.ndarray, console: Console) -> dict:
    ets = tsai7_rtb()
    _check_fk("rtb", lambda q: ets.fkine(q).A[:3, 3])
    mask = np.array([1, 1, 1, 0, 0, 0], dtype=np.float64)
    tol = 0.5 * TOL_M ** 2  # ik_LM's tol bounds E = 1/2 e^T e (m^2): 0.1 mm <-> 5e-9
    q = np.zeros((len(p), 7))
    times = np.zeros(len(p))
    iters = np.zeros(len(p))
    tep = np.eye(4)
    for _ in range(20):  # warm-up
        ets.ik_LM(tep, mask=mask, tol=tol, joint_limits=True)
    with console.status(f"rtb ik_LM on {len(p)} targets"):
        for i, target in enumerate(p):
            tep = np.eye(4)
            tep[:3, 3] = target
            t0 = time.perf_counter()
            sol = ets.ik_LM(tep, mask=mask, tol=tol, joint_limits=True)
            times[i] = (time.perf_counter() - t0) * 1e6
            q[i] = sol.q
            iters[i] = sol.iterations
    import roboticstoolbox

    return _row(RTB_ROW, q, p, times, iters,
                notes=f"roboticstoolbox-python {roboticstoolbox.__version__}, DHRobot(Table 1).ets().ik_LM, "
                      f"mask [1,1,1,0,0,0], tol 5e-9 (E = 1/2|e|^2), joint_limits, defaults ilimit 30 slimit 100")


def tsai7_ikpy():
    """ikpy Chain from the DH table: link i's origin is row i-1's fixed part
    Trans(a, 0, d) Rot(x, alpha) times Rot(z, offset_i), then a rotation about z."""
    import warnings

    import ikpy.chain
    import ikpy.link
    from scipy.spatial.transform import Rotation

    from armloop.ik.arms import TSAI7

    def rx(a):
        c, s = math.cos(a), math.sin(a)
        return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])

    def rz(a):
        c, s = math.cos(a), math.sin(a)
        return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])

    lo, hi = TSAI7.limits()
    euler = lambda r: Rotation.from_matrix(r).as_euler("xyz")  # noqa: E731  (ikpy's rpy: Rz Ry Rx)
    links = [ikpy.link.OriginLink]
    t_prev, r_prev = np.zeros(3), np.eye(3)
    for i, (o, d, a, al) in enumerate(np.asarray(TSAI7.dh)):
        links.append(lambda i=i, t=t_prev, r=r_prev @ rz(o): ikpy.link.URDFLink(
            name=f"j{i + 1}", origin_translation=t, origin_orientation=euler(r), rotation=[0, 0, 1],
            bounds=(float(lo[i]), float(hi[i]))))
        t_prev, r_prev = np.array([a, 0.0, d]), rx(al)
    links.append(lambda t=t_prev, r=r_prev: ikpy.link.URDFLink(
        name="tip", origin_translation=t, origin_orientation=euler(r), joint_type="fixed"))
    with warnings.catch_warnings():  # gimbal lock of the rpy split is harmless: the matrix is what counts
        warnings.simplefilter("ignore", UserWarning)
        return ikpy.chain.Chain([lk() for lk in links], active_links_mask=[False] + [True] * 7 + [False])


def _bench_ikpy(p: np.ndarray, console: Console) -> dict:
    import ikpy

    chain = tsai7_ikpy()
    _check_fk("ikpy", lambda q: chain.forward_kinematics(np.r_[0.0, q, 0.0])[:3, 3])
    q = np.zeros((len(p), 7))
    times = np.zeros(len(p))
    with console.status(f"ikpy on {len(p)} targets"):
        for i, target in enumerate(p):
            t0 = time.perf_counter()
            sol = chain.inverse_kinematics(target)
            times[i] = (time.perf_counter() - t0) * 1e6
            q[i] = sol[1:8]
    return _row(IKPY_ROW, q, p, times,
                notes=f"ikpy {getattr(ikpy, '__version__', '?')}, Chain from Table 1, position only, "
                      f"default optimiser, start q = 0; the first {len(p)} targets")


def _skipped(name: str, reason: str) -> dict:
    return {"name": name, "skipped": reason}


def run_ik_bench(out_dir: Path, n_targets: int = 2000, ikpy_targets: int = 200, repeat: int = 5,
                 seed: int = TARGET_SEED, console: Console | None = None) -> dict:
    from armloop.ik.data import uniform_joint_samples

    console = console or report_console()
    out_dir.mkdir(parents=True, exist_ok=True)
    load_before = os.getloadavg()
    _, p = uniform_joint_samples(n_targets, seed=seed)
    targets_csv = out_dir / "ik_targets.csv"
    write_targets(targets_csv, p)
    rows = []
    for name, seed_kind, net_only in ARMLOOP_ROWS:
        try:
            with console.status(name):
                r = run_tool(targets_csv, out_dir / f"ik_{seed_kind}{'_alone' if net_only else ''}.csv",
                             seed=seed_kind, net_only=net_only, repeat=repeat)
        except IkToolError as e:
            if "no tsai7 seed net" in str(e):
                rows.append(_skipped(name, "no seed net in this build (firmware/models/tsai7_ik_*.h not committed)"))
                continue
            raise
        notes = ("the net's guess clamped into the limits, one FK to judge it" if net_only else
                 f"restarted on {np.mean(r.restarts > 0):.1%} of targets, at most "
                 f"{int(r.restarts.max())} restarts")
        rows.append(_row(name, r.q, p, r.time_us, r.iters, notes=notes))
    try:
        rows.append(_bench_rtb(p, console))
    except ImportError as e:
        rows.append(_skipped(RTB_ROW, f"roboticstoolbox-python not importable: {e}"))
    try:
        rows.append(_bench_ikpy(p[:ikpy_targets], console))
    except ImportError as e:
        rows.append(_skipped(IKPY_ROW, f"ikpy not importable: {e}"))

    rtb = next((r for r in rows if r["name"] == RTB_ROW and "skipped" not in r), None)
    for r in rows:
        if rtb is not None and "skipped" not in r:
            r["speedup_vs_rtb_p50"] = rtb["time_us"]["p50"] / r["time_us"]["p50"]
            r["solved_minus_rtb"] = r["solved_share"] - rtb["solved_share"]
    report = {
        "tolerance_m": TOL_M, "targets": n_targets, "target_seed": seed, "repeat": repeat,
        "targets_csv": str(targets_csv),
        "host": {"machine": platform.machine(), "processor": platform.processor(), "cpus": os.cpu_count(),
                 "python": platform.python_version(), "loadavg_before": load_before,
                 "loadavg_after": os.getloadavg()},
        "rows": rows,
    }
    (out_dir / "ik.json").write_text(json.dumps(report, indent=2))
    (out_dir / "ik.md").write_text(_markdown(report))
    _print(report, console)
    return report


def _fmt_t(s: dict) -> str:
    return f"{s['p50']:.2f} / {s['p99']:.1f} / {s['max']:.0f}"


def _markdown(rep: dict) -> str:
    h = rep["host"]
    lines = [
        "# IK benchmark (report only, never a gate)",
        "",
        f"{rep['targets']} targets: uniform random q within the tsai7 limits (seed {rep['target_seed']}) -> FK. "
        f"Solved = the trainer's FK of the returned q within {rep['tolerance_m'] * 1e3:.1f} mm and q within "
        f"the limits. armloop times: the compiled tool, median of {rep['repeat']} solves per target; rtb and "
        "ikpy: around the Python call.",
        f"Host: {h['processor'] or h['machine']}, {h['cpus']} CPUs, load average {h['loadavg_before'][0]:.1f} "
        f"before / {h['loadavg_after'][0]:.1f} after (a shared machine: tails are preemption).",
        "",
        "| solver | targets | solved <= 0.1 mm | time p50 / p99 / max (us) | iterations p50 / p99 | x faster than rtb (p50) | notes |",
        "|---|---:|---:|---:|---:|---:|---|",
    ]
    for r in rep["rows"]:
        if "skipped" in r:
            lines.append(f"| {r['name']} | - | - | - | - | - | skipped: {r['skipped']} |")
            continue
        it = f"{r['iters']['p50']:.0f} / {r['iters']['p99']:.0f}" if "iters" in r else "-"
        sp = f"{r['speedup_vs_rtb_p50']:.3g}" if "speedup_vs_rtb_p50" in r else "-"
        lines.append(f"| {r['name']} | {r['targets']} | {r['solved_share']:.2%} ({r['unsolved']} missed) | "
                     f"{_fmt_t(r['time_us'])} | {it} | {sp} | {r['notes']} |")
    return "\n".join(lines) + "\n"


def _print(rep: dict, console: Console) -> None:
    table = Table(title=f"IK benchmark, {rep['targets']} unseen targets, tol 0.1 mm (report only, never a gate)")
    for col in ("solver", "n", "solved", "time p50/p99/max (us)", "iters p50/p99", "x vs rtb"):
        table.add_column(col, justify="right")
    for r in rep["rows"]:
        if "skipped" in r:
            table.add_row(r["name"], "-", "skipped", r["skipped"], "-", "-")
            continue
        it = f"{r['iters']['p50']:.0f}/{r['iters']['p99']:.0f}" if "iters" in r else "-"
        sp = f"{r['speedup_vs_rtb_p50']:.3g}" if "speedup_vs_rtb_p50" in r else "-"
        table.add_row(r["name"], str(r["targets"]), f"{r['solved_share']:.2%}", _fmt_t(r["time_us"]), it, sp)
    console.print(table)
