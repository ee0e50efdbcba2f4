"""Closing the loop: the ODE arm (armloop_sim) and the control binary
(armloop_firmware) as two processes talking ODrive CAN Simple over a bus.

One RunConfig describes a run; run_closed_loop() starts both processes with
matching drive-train flags, waits for the firmware to finish its run (it
leaves every drive IDLE, which ends the simulator too), then reads what both
wrote and computes the metrics (armloop.metrics).
"""

from __future__ import annotations

import csv
import json
import math
import subprocess
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

from armloop import paths

# The demo arm's drive train: geared motors, one mounted mirrored, encoders
# not zeroed at the joint zero. Non-trivial on purpose, so every run
# exercises the motor <-> joint mapping on both ends of the bus.
DEFAULT_NODES = (0, 1)
DEFAULT_GEAR = (20.0, 12.0)
DEFAULT_DIRECTION = (1, -1)
DEFAULT_ZERO_OFFSET_REV = (0.125, -0.3)

REALTIME_SIM_STALE_TICKS = 20

# Arm hanging straight down, at rest.
DEFAULT_Q0 = (-math.pi / 2, 0.0)
# Start pose for Cartesian references (cartesian:...): elbow bent, since a
# straight elbow is singular and the firmware refuses to start a circle there.
CARTESIAN_Q0 = (-1.0, 1.5)

CAN_GROUP = "239.74.163.2"
CAN_PORT = 43113
LCM_GROUP = "239.255.76.67"
LCM_PORT = 7667


# --controller names the firmware knows (armloop_firmware --help): the
# paper's ASMC (eq. 10), the learned nets alone (eq. 32) and with the ASMC's
# sliding PI part (eq. 15, 33-34); none = zero torque.
CONTROLLERS = ("asmc", "none", "lstm", "gru", "lstm+asmc", "gru+asmc")
PRECISIONS = ("f32", "s8")           # which committed models the learned controllers run
NN_INPUTS = ("measured", "desired")  # measured (q, dq) and qdd_r | the trajectory's (q_d, dq_d, qdd_d)


def lcm_url(port: int = LCM_PORT) -> str:
    return f"udpm://{LCM_GROUP}:{port}?ttl=0"


@dataclass
class RunConfig:
    """One closed-loop run. Defaults are the paper's set-up (Table 2, ASMC)."""

    out_dir: Path
    arm: str = "twolink"
    controller: str = "asmc"             # one of CONTROLLERS
    precision: str = "f32"               # f32 | s8, for the learned controllers
    nn_input: str = "measured"           # measured | desired, what the net sees
    trajectory: str = "sines:1"          # sines:SEED or a CSV file
    duration_s: float = 10.0
    rate_hz: float = 1000.0
    disturbance_time_s: float | None = None
    disturbance_nm: tuple[float, float] = (250.0, 100.0)
    bus: str = "udp"                     # udp | socketcan
    can_interface: str = "vcan0"         # for socketcan
    can_port: int = CAN_PORT             # for udp
    lcm_port: int = LCM_PORT
    clock: str = "lockstep"              # lockstep | realtime
    nodes: tuple[int, int] = DEFAULT_NODES
    gear: tuple[float, float] = DEFAULT_GEAR
    direction: tuple[int, int] = DEFAULT_DIRECTION
    zero_offset_rev: tuple[float, float] = DEFAULT_ZERO_OFFSET_REV
    q0: tuple[float, float] | None = None   # None: DEFAULT_Q0, or the CSV's first row
    friction_viscous: tuple[float, float] | None = None  # None: the sim's defaults
    friction_coulomb: tuple[float, float] | None = None
    inject: list[str] = field(default_factory=list)    # sim fault injections
    firmware_args: list[str] = field(default_factory=list)
    sim_args: list[str] = field(default_factory=list)
    status_decimation: int = 10
    # Ticks without an encoder estimate before ENCODER_STALE latches. None:
    # the firmware's 3 in lockstep; in realtime REALTIME_SIM_STALE_TICKS,
    # because a simulator on a host without real-time scheduling stalls for
    # milliseconds now and then, which a real drive would not.
    encoder_stale_ticks: int | None = None

    def validate(self) -> None:
        """Raises ValueError naming the field and the choices."""
        if self.arm != "twolink":
            raise ValueError(f"--arm: only 'twolink' exists so far, got {self.arm!r}")
        for name, value, choices in (("controller", self.controller, CONTROLLERS),
                                     ("precision", self.precision, PRECISIONS),
                                     ("nn-input", self.nn_input, NN_INPUTS)):
            if value not in choices:
                raise ValueError(f"--{name}: expected one of {', '.join(choices)}; got {value!r}")

    def bus_spec(self) -> str:
        if self.bus == "udp":
            return f"udp://{CAN_GROUP}:{self.can_port}"
        if self.bus == "socketcan":
            return f"socketcan://{self.can_interface}"
        raise ValueError(f"bus must be udp or socketcan, got {self.bus!r}")


@dataclass
class RunResult:
    config: RunConfig
    metrics: dict
    firmware_rc: int
    sim_rc: int
    out_dir: Path


class RunError(RuntimeError):
    """A process of the closed loop failed; the message carries its log tail."""


def _csv_pair(values) -> str:
    return ",".join(repr(float(v)) if isinstance(v, float) else str(v) for v in values)


def trajectory_start(spec: str) -> tuple[float, float] | None:
    """The first row's (q1, q2) of a CSV trajectory, None for built-ins."""
    if spec.startswith("sines:"):
        return None
    if spec.startswith("cartesian:"):
        return CARTESIAN_Q0
    with open(spec, newline="") as f:
        row = next(csv.DictReader(f))
    return float(row["q1"]), float(row["q2"])


def drive_train_flags(cfg: RunConfig) -> list[str]:
    """Flags both binaries take identically: the bus and the drive train."""
    return [
        "--bus", cfg.bus_spec(),
        "--rate", str(cfg.rate_hz),
        "--nodes", _csv_pair(cfg.nodes),
        "--gear", _csv_pair(cfg.gear),
        "--direction", _csv_pair(cfg.direction),
        "--zero-offset", _csv_pair(cfg.zero_offset_rev),
        "--lcm-url", lcm_url(cfg.lcm_port),
        "--clock", cfg.clock,
    ]


def sim_command(cfg: RunConfig) -> list[str]:
    q0 = cfg.q0 or trajectory_start(cfg.trajectory) or DEFAULT_Q0
    cmd = [
        str(paths.binary("armloop_sim")),
        *drive_train_flags(cfg),
        # The sim's own cap: a little longer than the firmware's run, which
        # ends it earlier by setting the drives IDLE.
        "--duration", str(cfg.duration_s + 1.0),
        "--q0", _csv_pair(q0),
        "--truth-csv", str(cfg.out_dir / "sim_truth.csv"),
        "--stats-json", str(cfg.out_dir / "sim_stats.json"),
    ]
    if cfg.disturbance_time_s is not None:
        cmd += ["--disturbance-time", str(cfg.disturbance_time_s),
                "--disturbance", _csv_pair(cfg.disturbance_nm)]
    if cfg.friction_viscous is not None:
        cmd += ["--friction-viscous", _csv_pair(cfg.friction_viscous)]
    if cfg.friction_coulomb is not None:
        cmd += ["--friction-coulomb", _csv_pair(cfg.friction_coulomb)]
    for spec in cfg.inject:
        cmd += ["--inject", spec]
    return cmd + list(cfg.sim_args)


def firmware_command(cfg: RunConfig) -> list[str]:
    stale = cfg.encoder_stale_ticks
    if stale is None and cfg.clock == "realtime":
        stale = REALTIME_SIM_STALE_TICKS
    extra = [] if stale is None else ["--encoder-stale-ticks", str(stale)]
    return [
        str(paths.binary("armloop_firmware")),
        *drive_train_flags(cfg),
        "--duration", str(cfg.duration_s),
        "--controller", cfg.controller,
        "--precision", cfg.precision,
        "--nn-input", cfg.nn_input,
        "--trajectory", cfg.trajectory,
        "--status-decimation", str(cfg.status_decimation),
        "--trace-csv", str(cfg.out_dir / "trace.csv"),
        "--stats-json", str(cfg.out_dir / "firmware_stats.json"),
        *extra,
        *cfg.firmware_args,
    ]


def _tail(path: Path, lines: int = 30) -> str:
    try:
        return "\n".join(path.read_text(errors="replace").splitlines()[-lines:])
    except FileNotFoundError:
        return "(no log)"


class ClosedLoop:
    """The two processes of one run; use as a context manager so neither
    outlives the run, whatever happens in between."""

    def __init__(self, cfg: RunConfig):
        cfg.validate()
        self.cfg = cfg
        cfg.out_dir.mkdir(parents=True, exist_ok=True)
        self.sim: subprocess.Popen | None = None
        self.firmware: subprocess.Popen | None = None
        self._logs: list = []

    def __enter__(self) -> "ClosedLoop":
        cfg = self.cfg
        (cfg.out_dir / "config.json").write_text(json.dumps(asdict(cfg), default=str, indent=2))
        self.sim = self._start("sim", sim_command(cfg))
        self.firmware = self._start("firmware", firmware_command(cfg))
        return self

    def _start(self, name: str, cmd: list[str]) -> subprocess.Popen:
        log = open(self.cfg.out_dir / f"{name}.log", "w")
        self._logs.append(log)
        log.write(" ".join(cmd) + "\n")
        log.flush()
        return subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT)

    def wait(self) -> tuple[int, int]:
        """Waits for the firmware to finish its run and the sim to follow."""
        cfg = self.cfg
        # Lockstep runs >= 10x faster than real time; allow real time plus set-up anyway.
        budget = cfg.duration_s * 1.5 + 20.0
        try:
            fw_rc = self.firmware.wait(timeout=budget)
        except subprocess.TimeoutExpired:
            self.firmware.kill()
            fw_rc = self.firmware.wait()
        try:
            sim_rc = self.sim.wait(timeout=10.0)
        except subprocess.TimeoutExpired:
            self.sim.terminate()
            sim_rc = self.sim.wait(timeout=5.0)
        return fw_rc, sim_rc

    def __exit__(self, *exc) -> None:
        for proc in (self.firmware, self.sim):
            if proc is not None and proc.poll() is None:
                proc.kill()
                proc.wait()
        for log in self._logs:
            log.close()


def run_closed_loop(cfg: RunConfig, check: bool = True) -> RunResult:
    """Runs one closed loop to completion and writes DIR/metrics.json,
    DIR/trace.csv (firmware, every tick), DIR/sim_truth.csv and
    DIR/tracking_error.png."""
    from armloop import metrics as metrics_mod
    from armloop import plots

    start = time.monotonic()
    with ClosedLoop(cfg) as loop:
        fw_rc, sim_rc = loop.wait()
    wall = time.monotonic() - start
    if check and (fw_rc != 0 or sim_rc != 0):
        raise RunError(
            f"closed loop failed (firmware rc={fw_rc}, sim rc={sim_rc}) in {cfg.out_dir}\n"
            f"--- firmware.log ---\n{_tail(cfg.out_dir / 'firmware.log')}\n"
            f"--- sim.log ---\n{_tail(cfg.out_dir / 'sim.log')}"
        )
    m = metrics_mod.compute_run_metrics(cfg.out_dir, cfg)
    m["orchestrator_wall_s"] = wall
    (cfg.out_dir / "metrics.json").write_text(json.dumps(m, indent=2))
    if (cfg.out_dir / "trace.csv").exists():
        plots.tracking_error_figure(cfg.out_dir, cfg)
    return RunResult(cfg, m, fw_rc, sim_rc, cfg.out_dir)
