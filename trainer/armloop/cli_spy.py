"""`armloop spy`: lcm-spy on the running system's LCM, every channel decoded.

lcm-spy decodes a message when a class with its fingerprint is on CLASSPATH,
so the command only has to find lcm-spy (the PyPI lcm wheel's), put the
build's types jar on CLASSPATH and pass the URL the firmware and the sim
publish on. `--demo` also runs a realtime closed loop beside it, both inside
one private network namespace: `armloop run` and `armloop demo` put the
system they start in a namespace of its own, which a spy on the host cannot
hear.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import NoReturn, Optional

import typer

from armloop import lcm_java, netns
from armloop.closed_loop import lcm_url

SPY_START_S = 3.0


def _fail(message: str, code: int = 1) -> NoReturn:
    typer.echo(f"[armloop] spy: {message}", err=True)
    raise typer.Exit(code)


def demo_run(out: str, duration: float) -> None:
    """One realtime closed loop for lcm-spy to watch (ASMC, sines:1, the step disturbance half-way)."""
    from armloop.closed_loop import RunConfig, run_closed_loop

    # Stale limit 200 ms, as the realtime test's: a simulator stalled by a busy
    # desktop is not what a spectator wants to watch fault.
    run_closed_loop(RunConfig(out_dir=Path(out), trajectory="sines:1", clock="realtime", duration_s=duration,
                              disturbance_time_s=duration * 0.5, encoder_stale_ticks=200))


def _demo_command(out: Path, duration: float) -> list[str]:
    return [sys.executable, "-c", "import sys; from armloop.cli_spy import demo_run; "
            "demo_run(sys.argv[1], float(sys.argv[2]))", str(out), str(duration)]


def spy(
    url: Optional[str] = typer.Option(None, "--url", help=f"LCM URL to watch (default: the firmware's and "
                                      f"the sim's, {lcm_url()})"),
    preset: str = typer.Option("release", help="build whose LCM types jar lcm-spy loads"),
    demo: bool = typer.Option(False, "--demo", help="also run realtime closed loops (ASMC on sines:1, step "
                              "disturbance half-way, repeated) beside lcm-spy in one private network namespace"),
    duration: float = typer.Option(10.0, help="with --demo: seconds per closed-loop run (sines:1 lasts 10 s)"),
    out: Path = typer.Option(Path("out/spy"), "--out", help="with --demo: the runs' output directory"),
) -> None:
    """lcm-spy with the armloop message types: every channel (ARMLOOP_STATUS, ARMLOOP_SIM_TRUTH,
    ARMLOOP_COMMAND, ARMLOOP_ESTOP, ...) decoded, each field plottable."""
    if not os.environ.get("DISPLAY"):
        _fail("lcm-spy is a Swing window and needs a display, but $DISPLAY is unset "
              "(log in with ssh -X, or run under a virtual one: xvfb-run -a ./armloop spy)", 2)
    if demo and url is not None and url != lcm_url():
        _fail(f"--demo publishes on {lcm_url()}; leave --url out", 2)
    if demo:
        from armloop import build as build_mod

        netns.reexec_in_private_netns()
        if not os.environ.get("ARMLOOP_BUILD_DIR"):   # a build the caller manages
            build_mod.ensure_built(preset)
            os.environ["ARMLOOP_PRESET"] = preset       # the runs use that build's binaries
    try:
        jar = lcm_java.types_jar(preset)
        script = lcm_java.lcm_spy_script()
        lcm_java.java_executable()
    except lcm_java.LcmJavaError as e:
        _fail(str(e))
    url = url or lcm_url()
    cmd = [str(script), "--lcm-url", url, "--title-url"]
    env = lcm_java.spy_environment(jar)
    typer.echo(f"[armloop] lcm-spy on {url} with {jar}", err=True)
    if not demo:
        if not netns.in_private_netns():
            typer.echo("[armloop] (a system started by `armloop run`/`demo` lives in its own network "
                       "namespace; `armloop spy --demo` runs one beside lcm-spy)", err=True)
        os.execve(cmd[0], cmd, env)
    _spy_beside_demo(cmd, env, out.resolve(), duration)


def _interrupt(signum, frame) -> None:
    raise KeyboardInterrupt


def _spy_beside_demo(cmd: list[str], env: dict, out: Path, duration: float) -> None:
    """lcm-spy in the foreground; closed loops one after another until it closes."""
    out.mkdir(parents=True, exist_ok=True)
    log = open(out / "runs.log", "a")
    signal.signal(signal.SIGTERM, _interrupt)   # a terminated spy still ends its runs
    spy_proc = subprocess.Popen(cmd, env=env)
    run_proc: subprocess.Popen | None = None
    runs = 0
    try:
        time.sleep(SPY_START_S)   # the JVM starting beside a realtime loop would stall the loop
        while spy_proc.poll() is None:
            if run_proc is None or run_proc.poll() is not None:
                if run_proc is not None and run_proc.returncode != 0:
                    typer.echo(f"[armloop] spy: closed-loop run failed (rc={run_proc.returncode}); "
                               f"see {out / 'runs.log'}", err=True)
                    break
                runs += 1
                # Own session: ending it ends the firmware and the simulator with it.
                run_proc = subprocess.Popen(_demo_command(out, duration), stdout=log, stderr=subprocess.STDOUT,
                                            start_new_session=True)
            time.sleep(0.2)
    except KeyboardInterrupt:
        pass
    finally:
        if run_proc is not None and run_proc.poll() is None:
            os.killpg(run_proc.pid, signal.SIGTERM)
            run_proc.wait()
        if spy_proc.poll() is None:
            spy_proc.terminate()
            try:
                spy_proc.wait(timeout=5)
            except subprocess.TimeoutExpired:
                spy_proc.kill()
        log.close()
    typer.echo(f"[armloop] spy: {runs} closed-loop run(s) in {out}", err=True)


def register(app: typer.Typer) -> None:
    app.command("spy")(spy)
