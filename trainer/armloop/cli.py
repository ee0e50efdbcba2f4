"""The armloop command. Every user-facing job is a subcommand here."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Optional

import typer

from armloop import build as build_mod
from armloop import netns

app = typer.Typer(
    add_completion=False,
    no_args_is_help=True,
    help="armloop: learned-model robot arm control. Firmware loop, ODE sim, trainer.",
)


@app.command()
def build(preset: str = typer.Option("release", help="CMake preset to build")) -> None:
    """Configure (once) and build the C++ tree."""
    build_mod.ensure_built(preset, quiet=False)


@app.command()
def test(
    pytest_args: list[str] = typer.Argument(None, help="extra arguments for pytest"),
    cpp: bool = typer.Option(True, help="run the C++ (ctest) suites"),
    python: bool = typer.Option(True, help="run the pytest suites"),
) -> None:
    """Build, then run every test (ctest + pytest) inside a private network namespace."""
    netns.reexec_in_private_netns()
    build_mod.ensure_built("release")
    from armloop import test_runner

    failed = []
    if cpp and test_runner.run_ctest("release") != 0:
        failed.append("ctest")
    if python and test_runner.run_pytest(list(pytest_args or [])) != 0:
        failed.append("pytest")
    if failed:
        typer.echo(f"[armloop] FAILED: {', '.join(failed)}", err=True)
        raise typer.Exit(1)
    typer.echo("[armloop] all tests passed")


@app.command()
def run(
    out: Path = typer.Option(..., "--out", help="output directory"),
    arm: str = typer.Option("twolink", help="arm model"),
    controller: str = typer.Option("asmc", help="controller"),
    trajectory: str = typer.Option("sines:1", help="sines:SEED or a CSV file t,q1,q2,dq1,dq2,ddq1,ddq2"),
    duration: float = typer.Option(10.0, help="seconds"),
    rate: float = typer.Option(1000.0, help="loop rate, Hz"),
    disturbance: Optional[float] = typer.Option(None, help="start time (s) of the step disturbance d = (250, 100) N m"),
    bus: str = typer.Option("udp", help="udp | socketcan"),
    can_interface: str = typer.Option("vcan0", help="SocketCAN interface (with --bus socketcan)"),
    clock: str = typer.Option("lockstep", help="lockstep | realtime"),
    inject: list[str] = typer.Option([], help="sim fault injection, e.g. silence@5.0:1 (repeatable)"),
) -> None:
    """Close the loop: the firmware controls the ODE arm over CAN; writes DIR/metrics.json,
    DIR/trace.csv and DIR/tracking_error.png."""
    from armloop.closed_loop import RunConfig, RunError, run_closed_loop

    netns.reexec_in_private_netns()
    build_mod.ensure_built("release")
    cfg = RunConfig(out_dir=out, arm=arm, controller=controller, trajectory=trajectory,
                    duration_s=duration, rate_hz=rate, disturbance_time_s=disturbance, bus=bus,
                    can_interface=can_interface, clock=clock, inject=list(inject))
    try:
        res = run_closed_loop(cfg)
    except (RunError, ValueError, FileNotFoundError) as e:
        typer.echo(f"[armloop] {e}", err=True)
        raise typer.Exit(1)
    m = res.metrics
    typer.echo(json.dumps({k: m[k] for k in ("rmse_deg", "avg_rmse_deg", "max_abs_error_deg",
                                             "peak_error_after_disturbance_deg", "recovery_time_s",
                                             "ticks", "deadline_misses", "tick_compute_us",
                                             "bus_load", "realtime_factor", "faults")}, indent=2))
    typer.echo(f"[armloop] wrote {out}/metrics.json, trace.csv, tracking_error.png")


@app.command()
def demo(
    out: Path = typer.Option(Path("out/demo"), "--out", help="output directory"),
    bus: str = typer.Option("udp", help="udp | socketcan"),
    clock: str = typer.Option("lockstep", help="lockstep | realtime"),
) -> None:
    """The main job: ASMC on three test trajectories, with and without the t = 7 s
    disturbance, beside the paper's Table 2."""
    from armloop.demo import run_demo

    netns.reexec_in_private_netns()
    build_mod.ensure_built("release")
    run_demo(out.resolve(), bus=bus, clock=clock)


@app.command()
def bench(
    out: Path = typer.Option(Path("out/bench"), "--out", help="output directory"),
    runs: int = typer.Option(5, help="lockstep runs"),
) -> None:
    """Benchmark the closed loop (lockstep speed, realtime deadlines, tick compute, bus
    load); prints a report, never gates anything."""
    from armloop.bench import run_bench

    netns.reexec_in_private_netns()
    build_mod.ensure_built("release")
    run_bench(out.resolve(), lockstep_runs=runs)


def main() -> None:
    app()


if __name__ == "__main__":
    main()
