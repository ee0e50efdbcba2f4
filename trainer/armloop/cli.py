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
    """Configure (once) and build the C++ tree (presets aarch64, baremetal: docs/deploy.md)."""
    from armloop import deploy
    if preset in deploy.CROSS_PRESETS:
        deploy.ensure_cross_tools()
    build_mod.ensure_built(preset, quiet=False)


@app.command()
def test(
    pytest_args: list[str] = typer.Argument(None, help="extra arguments for pytest"),
    cpp: bool = typer.Option(True, help="run the C++ (ctest) suites"),
    python: bool = typer.Option(True, help="run the pytest suites"),
) -> None:
    """Build, then run every test (ctest + pytest) inside a private network namespace."""
    from armloop import deploy
    deploy.ensure_cross_tools()  # before the netns: apt needs the network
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
    controller: str = typer.Option("asmc", help="asmc | none | lstm | gru | lstm+asmc | gru+asmc "
                                   "(lstm, gru: tau_NN alone, eq. 32; +asmc: tau_NN - K S - Gamma int(S), eq. 15)"),
    precision: str = typer.Option("f32", help="f32 | s8: the committed models the learned controllers run"),
    nn_input: str = typer.Option("measured", "--nn-input",
                                 help="measured: the net sees measured (q, dq) and the sliding qdd_r; "
                                      "desired: the trajectory's (q_d, dq_d, qdd_d)"),
    trajectory: str = typer.Option("sines:1", help="sines:SEED, a CSV file t,q1,q2,dq1,dq2,ddq1,ddq2, or "
                                    "cartesian:circle[:RADIUS_M[:PERIOD_S]] (tool point on a circle, IK per tick)"),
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
    cfg = RunConfig(out_dir=out, arm=arm, controller=controller, precision=precision,
                    nn_input=nn_input, trajectory=trajectory,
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
    suite: str = typer.Option("loop", help="loop (closed-loop speed, deadlines, bus load) | nn (per-tick "
                              "compute of every controller vs a torch eager step) | all | ik (firmware IK "
                              "vs rtb ik_LM and ikpy, not part of all)"),
) -> None:
    """Benchmark the closed loop (lockstep speed, realtime deadlines, tick compute, bus
    load) and the learned controllers; prints a report, never gates anything."""
    if suite not in ("loop", "nn", "all", "ik"):
        typer.echo(f"[armloop] --suite must be loop, nn, all or ik, got {suite!r}", err=True)
        raise typer.Exit(2)
    netns.reexec_in_private_netns()
    build_mod.ensure_built("release")
    if suite in ("loop", "all"):
        from armloop.bench import run_bench

        run_bench(out.resolve(), lockstep_runs=runs)
    if suite in ("nn", "all"):
        from armloop.learn.nn_bench import run_nn_bench

        run_nn_bench(out.resolve())
    if suite == "ik":
        from armloop.ik_bench import run_ik_bench

        run_ik_bench(out.resolve())


report_app = typer.Typer(no_args_is_help=True, help="Generated reports (measured, beside the papers).")
app.add_typer(report_app, name="report")


@report_app.command("table2")
def report_table2(
    out: Path = typer.Option(Path("out/table2"), "--out", help="output directory"),
    duration: float = typer.Option(10.0, help="seconds per run"),
    nn_input: list[str] = typer.Option(["measured", "desired"], "--nn-input",
                                       help="network inputs to measure (repeatable): measured | desired"),
    dataset: Optional[Path] = typer.Option(None, "--dataset", help="also measure torque prediction on "
                                           "this data set's test split (f32 torch-free: the C runtime)"),
) -> None:
    """Patel et al. Table 2 regenerated: ASMC, LSTM, GRU, LSTM+ASMC, GRU+ASMC (f32 and s8, the
    committed model headers) on the 3 held-out trajectories, with and without the t = 7 s
    disturbance; writes table2.md/json and figure8.png."""
    from armloop.learn.report import run_table2

    for v in nn_input:
        if v not in ("measured", "desired"):
            typer.echo(f"[armloop] --nn-input must be measured or desired, got {v!r}", err=True)
            raise typer.Exit(2)
    netns.reexec_in_private_netns()
    build_mod.ensure_built("release")
    run_table2(out.resolve(), duration_s=duration, nn_inputs=tuple(nn_input), dataset=dataset)


def _ensure_built_unless_overridden() -> None:
    """ARMLOOP_BUILD_DIR names a build the caller manages; otherwise build the release preset."""
    import os

    if not os.environ.get("ARMLOOP_BUILD_DIR"):
        build_mod.ensure_built("release")


def _float_pair(text: Optional[str], name: str) -> Optional[tuple]:
    if text is None:
        return None
    try:
        values = tuple(float(v) for v in text.split(","))
    except ValueError:
        raise typer.BadParameter(f"{name}: expected A,B numbers, got {text!r}")
    if len(values) != 2:
        raise typer.BadParameter(f"{name}: expected two values A,B, got {text!r}")
    return values


@app.command()
def collect(
    out: Path = typer.Option(Path("out/collect"), "--out", help="output directory (logs/, runs/, collect.json)"),
    train: int = typer.Option(27, "--train", help="training trajectories sines:101 .. sines:(100+N)"),
    test_count: int = typer.Option(3, "--test", help="held-out test trajectories sines:1 .. sines:M"),
    duration: float = typer.Option(10.0, "--duration", help="seconds per trajectory"),
    clock: str = typer.Option("lockstep", help="lockstep (paced, read on the drives' cyclic clock) | realtime"),
    max_speed: float = typer.Option(2.0, help="lockstep pacing: simulated s per wall s (the logger keeps up)"),
    log_format: str = typer.Option("blf", "--format", help="blf | asc | log (candump)"),
    bus: str = typer.Option("udp", help="udp | socketcan"),
    can_interface: str = typer.Option("vcan0", help="SocketCAN interface (with --bus socketcan)"),
    rate: float = typer.Option(1000.0, help="loop rate, Hz"),
    controller: str = typer.Option("asmc", help="controller driving the arm"),
    nice: Optional[int] = typer.Option(None, help="niceness increment for the run (default -10 as root, else 0)"),
) -> None:
    """Record training data like a user with a real arm: ASMC drives the arm (the sim) through
    excitation trajectories while python-can logs the CAN bus, one log per trajectory; writes
    DIR/collect.json. Lockstep paced to --max-speed by default; `armloop dataset` reads such logs
    on the drives' cyclic clock (see armloop.learn.collect for why not realtime here)."""
    from armloop.learn.collect import CollectConfig, CollectError
    from armloop.learn.collect import collect as run_collect

    netns.reexec_in_private_netns()
    _ensure_built_unless_overridden()
    cfg = CollectConfig(out_dir=out.resolve(), train=train, test=test_count, duration_s=duration,
                        clock=clock, max_speed=max_speed, format=log_format, bus=bus, can_interface=can_interface,
                        rate_hz=rate, controller=controller, nice=nice)
    try:
        run_collect(cfg)
    except (CollectError, ValueError, FileNotFoundError) as e:
        typer.echo(f"[armloop] {e}", err=True)
        raise typer.Exit(1)


@app.command()
def dataset(
    sources: Optional[list[Path]] = typer.Argument(None, help="collect directories, collect.json files or CAN log files"),
    out: Optional[Path] = typer.Option(None, "--out", help="output directory (default: COLLECT_DIR/dataset)"),
    split: str = typer.Option("train", help="split of explicitly given log files: train | test"),
    test_log: list[Path] = typer.Option([], "--test-log", help="a log file for the test split (repeatable)"),
    drive_train: Optional[Path] = typer.Option(None, "--drive-train",
                                               help="JSON with nodes, gear, direction, zero_offset_rev (a collect.json works)"),
    nodes: Optional[str] = typer.Option(None, help="drive train for explicit logs: CAN node ids A,B"),
    gear: Optional[str] = typer.Option(None, help="motor turns per joint turn A,B"),
    direction: Optional[str] = typer.Option(None, help="+1/-1 per joint A,B"),
    zero_offset: Optional[str] = typer.Option(None, help="motor turns at joint angle 0, A,B"),
    dt: float = typer.Option(0.001, help="grid step, s (the loop period)"),
    savgol_window: Optional[int] = typer.Option(None, help="Savitzky-Golay window for qdd, samples (odd)"),
    savgol_order: Optional[int] = typer.Option(None, help="Savitzky-Golay polynomial order"),
    max_gap: float = typer.Option(0.005, help="split where a stream is silent longer than this, s"),
    min_segment: float = typer.Option(0.5, help="drop pieces shorter than this, s"),
    time_base: str = typer.Option("auto", help="receive (log stamps) | cyclic (the drives' message "
                                  "period; needs a loss-free log) | auto (cyclic for lockstep collects)"),
    physics: bool = typer.Option(False, "--physics", help="also print the residual against the nominal "
                                 "two-link model + the sim's friction (for sim logs)"),
) -> None:
    """Turn CAN logs into a training set: decode with the project DBC, map motor to joint units,
    resample onto a uniform grid, qdd by forward difference + zero-phase Savitzky-Golay; writes
    OUT/dataset.json and OUT/<name>.npz per trajectory."""
    from armloop.learn import dataset as ds

    try:
        fc = ds.FilterConfig(dt=dt, max_gap_s=max_gap, min_segment_s=min_segment, time_base=time_base)
        if savgol_window is not None:
            fc.savgol_window = savgol_window
        if savgol_order is not None:
            fc.savgol_order = savgol_order
        flags = {"nodes": nodes, "gear": gear, "direction": direction, "zero_offset_rev": zero_offset}
        given = {k: _float_pair(v, k) for k, v in flags.items() if v is not None}
        train_override = None
        if drive_train is not None:
            try:
                train_override = ds.DriveTrain.from_dict(json.loads(drive_train.read_text()))
            except (OSError, ValueError) as e:
                raise ds.DatasetError(f"--drive-train {drive_train}: {e}")
        if given:
            if len(given) != 4 and train_override is None:
                raise ds.DatasetError("give all of --nodes, --gear, --direction, --zero-offset (or --drive-train)")
            base = train_override.as_dict() if train_override else {}
            base.update({k: list(v) for k, v in given.items()})
            train_override = ds.DriveTrain.from_dict(base)
        result = ds.build_from_paths(list(sources or []), list(test_log), split=split, out_dir=out,
                                     drive_train=train_override, fc=fc)
        if physics:
            ds.print_physics_report(result)
    except ds.DatasetError as e:
        typer.echo(f"[armloop] {e}", err=True)
        raise typer.Exit(1)


@app.command()
def export(
    model: Optional[Path] = typer.Argument(None, help="model file (written by the trainer)"),
    dataset: Optional[Path] = typer.Option(None, help="data set (dir or dataset.json): calibration on its "
                                                      "training split, accuracy and vectors on its test split"),
    calib: Optional[Path] = typer.Option(None, help="without --dataset: calibration inputs, .npz with x (T,6) or "
                                                    "(B,T,6), or q, dq, qdd; default synthetic inputs"),
    name: Optional[str] = typer.Option(None, help="symbol prefix and file name (default twolink_<cell>)"),
    out_dir: Optional[Path] = typer.Option(None, "--out-dir", help="output directory (default firmware/models)"),
    precision: list[str] = typer.Option(["f32", "s8"], help="f32 and/or s8 (repeatable)"),
    vector_steps: int = typer.Option(64, help="steps of the golden test vectors"),
    untrained: Optional[str] = typer.Option(None, help="instead of MODEL: a freshly initialised lstm|gru"),
    seed: int = typer.Option(0, help="with --untrained: torch.manual_seed"),
    hidden: int = typer.Option(200, help="with --untrained: hidden size"),
    fc: int = typer.Option(50, help="with --untrained: fc size"),
) -> None:
    """Export a model as C headers for the firmware NN runtime: <name>_f32.h, <name>_s8.h and
    their golden vectors (docs/nn_runtime.md)."""
    from armloop.console import report_console
    from armloop.learn.export import ExportError, run_cli

    try:
        run_cli(model, untrained, seed, hidden, fc, dataset, calib, name, out_dir, precision, vector_steps,
                console=report_console())
    except ExportError as e:
        typer.echo(f"[armloop] export: {e}", err=True)
        raise typer.Exit(1)


@app.command("train")
def train_cmd(
    dataset: Path = typer.Option(..., "--dataset", help="data set directory (dataset.json + npz)"),
    model: str = typer.Option("lstm", "--model", help="lstm | gru"),
    config: str = typer.Option("ship", "--config", help="fast | ship | full (the paper's 500 epochs)"),
    out: Path = typer.Option(..., "--out", help="output directory"),
    seed: int = typer.Option(0, help="seed of weights, windows and dropout"),
    epochs: Optional[int] = typer.Option(None, help="override the config's epochs"),
    device: str = typer.Option("auto", help="auto | cpu | cuda"),
    resume: Optional[Path] = typer.Option(None, help="continue from OUT/checkpoints/epoch_XXXX.pt"),
    threads: int = typer.Option(1, help="CPU threads, fixed (results depend on it); 2 pays only on an idle "
                                        "machine, on a busy one 2 threads ran 5-15x slower than 1"),
) -> None:
    """Train the paper's LSTM/GRU inverse-dynamics network at the loop rate; writes OUT/model.pt,
    OUT/best.pt, OUT/checkpoints/, OUT/train_log.json, OUT/evaluation.json."""
    from armloop.learn.evaluate import print_report
    from armloop.learn.train import train as run_train

    if model not in ("lstm", "gru"):
        raise typer.BadParameter(f"--model: lstm or gru, got {model!r}")
    try:
        res = run_train(dataset, model, config, out, seed=seed, epochs=epochs, device=device,
                        resume=resume, threads=threads)
    except (ValueError, RuntimeError, FileNotFoundError) as e:
        typer.echo(f"[armloop] train: {e}", err=True)
        raise typer.Exit(1)
    if res.metrics:
        print_report(res.metrics, title=f"{model} model.pt on the test split (streamed from zero state)")
    typer.echo(f"[armloop] wrote {out}/model.pt, best.pt (epoch {res.best_epoch}), train_log.json")


@app.command("evaluate")
def evaluate_cmd(
    model: Path = typer.Option(..., "--model", help="model file (model.pt, best.pt or a checkpoint)"),
    dataset: Path = typer.Option(..., "--dataset", help="data set directory"),
    split: str = typer.Option("test", help="test | train | all"),
    out: Optional[Path] = typer.Option(None, "--out", help="JSON report (default: next to the model)"),
    mode: str = typer.Option("step", help="step (one step per tick, as the firmware) | sequence"),
) -> None:
    """Stream a data set's trajectories through a model from the zero state: torque RMSE and
    variance explained per joint, beside the nominal rigid-body model."""
    from armloop.learn.evaluate import evaluate, print_report, write_report
    from armloop.learn.models import load_model
    from armloop.learn.train import load_dataset

    try:
        net, _ = load_model(model)
        ds = load_dataset(dataset)
    except (ValueError, OSError) as e:
        typer.echo(f"[armloop] evaluate: {e}", err=True)
        raise typer.Exit(1)
    trajectories = {"test": ds.test, "train": ds.train, "all": ds.train + ds.test}.get(split)
    if not trajectories:
        typer.echo(f"[armloop] evaluate: no {split} trajectories in {dataset}", err=True)
        raise typer.Exit(1)
    result = evaluate(net, trajectories, mode=mode)
    result["model"], result["dataset"], result["split"] = str(model), str(dataset), split
    print_report(result)
    path = write_report(result, out or model.with_name(f"{model.stem}_eval_{split}.json"))
    typer.echo(f"[armloop] wrote {path}")


from armloop import cli_spy  # noqa: E402  (armloop spy: lcm-spy with the types jar)
cli_spy.register(app)
from armloop import cli_ikseed  # noqa: E402  (armloop ik-seed: the IK seed network)
cli_ikseed.register(app)
from armloop.ik import report as ik_report  # noqa: E402  (armloop report ik: the IK study)
ik_report.register_cli(report_app)
from armloop import cli_ik  # noqa: E402  (armloop ik: the firmware IK on a CSV of targets)
cli_ik.register(app)


def main() -> None:
    app()


if __name__ == "__main__":
    main()
