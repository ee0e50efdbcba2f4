"""`armloop bench nn`: what a learned controller costs per tick (a report,
never a test gate).

Three figures, measured in one process so that the ratios compare like with
like on the same host at the same moment:
  1. the control section of the compiled firmware's tick (the whole
     control_step: sliding terms, network step, fallback check, output
     guard), from the per-section timers of a short lockstep closed-loop
     run per controller and precision;
  2. the network step alone in the C runtime (armloop_nn_bench, vector and
     portable builds);
  3. a torch eager single step of the same network (LSTM/GRU-200 + FC-50 +
     head, batch 1, no grad) on one thread, the baseline the issue names.
Writes DIR/nn_bench.json and DIR/nn_bench.md.
"""

from __future__ import annotations

import json
import platform
import subprocess
import time
from pathlib import Path

import numpy as np
from rich.console import Console
from rich.table import Table

from armloop import paths
from armloop.closed_loop import RunConfig, run_closed_loop
from armloop.console import report_console
from armloop.metrics import load_csv

CONTROLLERS = ("asmc", "lstm", "gru", "lstm+asmc", "gru+asmc")


def _pct_us(values_us: np.ndarray) -> dict:
    return {"p50": float(np.percentile(values_us, 50)), "p99": float(np.percentile(values_us, 99)),
            "max": float(np.max(values_us)), "samples": int(values_us.size)}


def torch_eager_step_us(cell: str, steps: int = 2000, warmup: int = 200) -> dict:
    """One eager step of the paper's network, batch 1, one thread."""
    import torch

    from armloop.learn.models import InverseDynamicsRNN

    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        torch.manual_seed(0)
        model = InverseDynamicsRNN(cell).eval()
        x = torch.zeros(1, 6)
        samples = np.empty(steps)
        with torch.no_grad():
            state = None
            for _ in range(warmup):
                _, state = model.step(x, state)
            for i in range(steps):
                t0 = time.perf_counter_ns()
                _, state = model.step(x, state)
                samples[i] = (time.perf_counter_ns() - t0) / 1e3
    finally:
        torch.set_num_threads(threads)
    return _pct_us(samples)


def firmware_control_us(out_dir: Path, controller: str, precision: str | None, duration_s: float) -> dict:
    cfg = RunConfig(out_dir=out_dir, controller=controller, duration_s=duration_s)
    if precision is not None:
        cfg.precision = precision
    res = run_closed_loop(cfg)
    trace = load_csv(res.out_dir / "trace.csv")
    return {"control_us": _pct_us(np.asarray(trace["control_us"], dtype=float)),
            "tick_us": _pct_us(np.asarray(trace["compute_us"], dtype=float)),
            "avg_rmse_deg": res.metrics["avg_rmse_deg"]}


def kernel_bench(binary: str) -> dict | None:
    exe = paths.build_dir() / "firmware" / "nn" / binary
    if not exe.exists():
        found = list(paths.build_dir().rglob(binary))
        if not found:
            return None
        exe = found[0]
    out = subprocess.run([str(exe)], capture_output=True, text=True, check=True, timeout=300)
    return json.loads(out.stdout)


def run_nn_bench(out_dir: Path, duration_s: float = 5.0, console: Console | None = None) -> dict:
    console = console or report_console()
    out_dir.mkdir(parents=True, exist_ok=True)
    report: dict = {"host": {"machine": platform.machine(), "processor": platform.processor()},
                    "firmware": {}, "kernels": {}, "torch_eager": {}}
    for controller in CONTROLLERS:
        for precision in ((None,) if controller == "asmc" else ("f32", "s8")):
            key = controller if precision is None else f"{controller}/{precision}"
            with console.status(f"firmware tick: {key}"):
                report["firmware"][key] = firmware_control_us(
                    out_dir / "runs" / key.replace("/", "-").replace("+", "_"), controller, precision,
                    duration_s)
    for binary in ("armloop_nn_bench", "armloop_nn_bench_portable"):
        with console.status(f"kernels: {binary}"):
            report["kernels"][binary] = kernel_bench(binary)
    for cell in ("lstm", "gru"):
        with console.status(f"torch eager step: {cell}"):
            report["torch_eager"][cell] = torch_eager_step_us(cell)

    table = Table(title="per-tick compute of each controller (report only, never a gate)")
    for col in ("controller", "control p50/p99/max (us)", "torch eager step p50 (us)",
                "torch / firmware (p50)"):
        table.add_column(col, justify="right")
    md = ["# Learned controllers: compute per tick", "",
          f"Host: {report['host']['machine']} {report['host']['processor']}. Firmware: the control "
          f"section of the tick in a {duration_s:g} s lockstep run at 1 kHz. Torch: eager single step, "
          "batch 1, one thread, same process.", "",
          "| controller | control p50/p99/max (us) | torch eager p50 (us) | torch / firmware (p50) |",
          "|---|---|---|---|"]
    ratios = {}
    for key, fw in report["firmware"].items():
        c = fw["control_us"]
        cell = "lstm" if key.startswith("lstm") else "gru" if key.startswith("gru") else None
        torch_p50 = report["torch_eager"][cell]["p50"] if cell else None
        ratio = torch_p50 / c["p50"] if torch_p50 and c["p50"] > 0 else None
        if ratio is not None:
            ratios[key] = ratio
        cells = [key, f"{c['p50']:.2f}/{c['p99']:.2f}/{c['max']:.1f}",
                 "-" if torch_p50 is None else f"{torch_p50:.1f}",
                 "-" if ratio is None else f"{ratio:.0f}x"]
        table.add_row(*cells)
        md.append("| " + " | ".join(cells) + " |")
    report["torch_over_firmware_p50"] = ratios
    console.print(table)
    for binary, k in report["kernels"].items():
        if k is None:
            md.append(f"\n{binary}: not built")
            continue
        md.append(f"\nC runtime alone ({binary}): `{json.dumps(k)}`")
        console.print(f"{binary}: {json.dumps(k)}")
    (out_dir / "nn_bench.json").write_text(json.dumps(report, indent=2))
    (out_dir / "nn_bench.md").write_text("\n".join(md) + "\n")
    console.print(f"report: {out_dir / 'nn_bench.md'}")
    return report
