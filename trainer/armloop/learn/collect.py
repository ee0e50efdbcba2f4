"""Collecting training data the way a user with a real arm would: drive the
arm through excitation/tracking trajectories with the model-based ASMC and
record the CAN bus with python-can's logger, one log file per trajectory.

Nothing here reads the simulator's side channels (Sim_Sync, LCM truth): the
log holds what a bus logger on a real arm would see, encoder estimates from
the drives and torque commands from the firmware, and `armloop dataset`
turns it into a training set from that alone.

The clock defaults to **lockstep**, paced to `max_speed` (2x) real time.
python-can stamps every frame with the time it was received, and a free
lockstep run goes ~18x faster than real time, so receive stamps are not the
arm's time. `armloop dataset` therefore reads a lockstep log on the drives'
own clock (time base "cyclic": estimate i of a cyclic Get_Encoder_Estimates
stream was taken at i * period, which needs a loss-free log, and the lost
frame count is measured here). Pacing exists for the logger: a Python
logger keeps up with ~2x real time, not with 18x. Why not realtime, as a
real arm would run: on this shared 2-core host the realtime sim stalls for
milliseconds and the realtime ASMC, one tick behind, chatters on 5-70 % of
the samples (measured), and such samples are poor inverse-dynamics data.
`--clock realtime` is there for a real arm (or a quiet host); its logs use
the receive time base.

Per trajectory: the python-can Bus is opened (and joined to the multicast
group, so frames buffer in its socket from then on) before either process
starts, a can.Notifier thread feeds a can.Logger (BLF, ASC or candump .log)
and a counter, the closed loop runs (armloop.closed_loop), and the bus is
closed once it has been quiet for a moment after both processes ended.

Keeping up is checked, not assumed: frames per second over the tracking
window against what the protocol must produce (per node and tick one
encoder estimate and one torque command, 10 Hz heartbeats, plus Sim_Sync in
lockstep), the logger's lag (processing time minus kernel receive stamp),
encoder gaps per node (late or missing estimates, the only sign of loss on a
real arm) and, for the simulator, the exact loss: frames both processes
report sending minus frames in the log.
"""

from __future__ import annotations

import json
import os
import socket
import time
from dataclasses import dataclass, field
from pathlib import Path

import can

from armloop import can_protocol as cp
from armloop.closed_loop import (CAN_GROUP, CAN_PORT, DEFAULT_DIRECTION, DEFAULT_GEAR, DEFAULT_NODES,
                                 DEFAULT_ZERO_OFFSET_REV, LCM_PORT, RunConfig, RunError,
                                 run_closed_loop)
from armloop.learn.provenance import sha256_file  # noqa: F401 (re-exported)

FORMATS = ("blf", "asc", "log")
TRAIN_SEED0 = 101   # training trajectories sines:101, sines:102, ...
TEST_SEED0 = 1      # held-out test trajectories sines:1..3 (the issue-2 demo's)
PAPER_TRAIN = 27
PAPER_TEST = 3
HEARTBEAT_HZ = 10.0
# An encoder interval longer than this many periods counts as a gap.
GAP_PERIODS = 1.5
QUIET_S = 0.2        # the bus must be this quiet after the run before it is closed
RCVBUF_BYTES = 8 << 20

ENCODER_CMD = 0x09
TORQUE_CMD = 0x0E


class CollectError(RuntimeError):
    """Collection failed; the message says where and why."""


@dataclass
class CollectConfig:
    out_dir: Path
    train: int = PAPER_TRAIN
    test: int = PAPER_TEST
    duration_s: float = 10.0
    clock: str = "lockstep"
    max_speed: float = 2.0              # lockstep pacing, simulated s per wall s
    format: str = "blf"
    rate_hz: float = 1000.0
    controller: str = "asmc"
    bus: str = "udp"                    # udp | socketcan
    can_interface: str = "vcan0"
    can_port: int = CAN_PORT
    lcm_port: int = LCM_PORT
    nodes: tuple[int, int] = DEFAULT_NODES
    gear: tuple[float, float] = DEFAULT_GEAR
    direction: tuple[int, int] = DEFAULT_DIRECTION
    zero_offset_rev: tuple[float, float] = DEFAULT_ZERO_OFFSET_REV
    train_seed0: int = TRAIN_SEED0
    test_seed0: int = TEST_SEED0
    # Niceness increment for the run (the sim, the firmware and the logger
    # inherit it): None = -10 where allowed (root), else 0. The realtime
    # simulator stalls with its process on a busy host, and a stalled
    # "arm" leaves gaps no real arm would.
    nice: int | None = None
    extra_run_args: dict = field(default_factory=dict)   # more RunConfig fields

    def validate(self) -> None:
        if self.format not in FORMATS:
            raise ValueError(f"--format must be one of {', '.join(FORMATS)}, got {self.format!r}")
        if self.clock not in ("realtime", "lockstep"):
            raise ValueError(f"--clock must be realtime or lockstep, got {self.clock!r}")
        if self.bus not in ("udp", "socketcan"):
            raise ValueError(f"--bus must be udp or socketcan, got {self.bus!r}")
        if self.train < 0 or self.test < 0 or self.train + self.test == 0:
            raise ValueError("--train and --test must be >= 0 and not both 0")
        if not self.duration_s > 0:
            raise ValueError(f"--duration must be > 0, got {self.duration_s}")


@dataclass(frozen=True)
class PlannedTrajectory:
    name: str          # sines_101
    trajectory: str    # sines:101
    split: str         # train | test


def plan(cfg: CollectConfig) -> list[PlannedTrajectory]:
    out = []
    for split, n, seed0 in (("train", cfg.train, cfg.train_seed0), ("test", cfg.test, cfg.test_seed0)):
        for seed in range(seed0, seed0 + n):
            out.append(PlannedTrajectory(f"sines_{seed}", f"sines:{seed}", split))
    return out


def expected_frames_per_s(rate_hz: float, joints: int, clock: str) -> float:
    """Frames the protocol puts on the bus per second while tracking."""
    per_s = joints * (2 * rate_hz + HEARTBEAT_HZ)
    return per_s + (rate_hz if clock == "lockstep" else 0.0)


def open_bus(cfg: CollectConfig) -> can.BusABC:
    """The python-can bus the firmware and the drives talk on."""
    if cfg.bus == "udp":
        bus = cp.open_udp_bus(CAN_GROUP, cfg.can_port)
        _enlarge_receive_buffer(bus)
        return bus
    return can.Bus(interface="socketcan", channel=cfg.can_interface, receive_own_messages=False)


def _enlarge_receive_buffer(bus: can.BusABC) -> int | None:
    """Best effort: a multi-megabyte socket buffer, so a logger stall (GC,
    a BLF container being compressed) delays frames instead of losing them.
    The stamps are the kernel's, so a delay changes nothing in the log."""
    sock = getattr(getattr(bus, "_multicast", None), "_socket", None)
    if not isinstance(sock, socket.socket):
        return None
    for opt in (getattr(socket, "SO_RCVBUFFORCE", None), socket.SO_RCVBUF):
        if opt is None:
            continue
        try:
            sock.setsockopt(socket.SOL_SOCKET, opt, RCVBUF_BYTES)
            break
        except OSError:
            continue
    return sock.getsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF)


class BusStats(can.Listener):
    """Counts what the logger sees, cheaply (by id, no decoding): runs in the
    Notifier thread beside the writer."""

    def __init__(self, nodes, rate_hz: float):
        self.frames = 0
        self.nodes = {int(n): i for i, n in enumerate(nodes)}
        self.encoder = [0] * len(nodes)
        self.torque = [0] * len(nodes)
        self.first_torque: float | None = None
        self.last_torque: float | None = None
        self.window_start_frames = 0
        self.window_frames = 0
        self.last_frame_wall = time.monotonic()
        self.lag: list[float] = []
        self._last_enc: list[float | None] = [None] * len(nodes)
        self.period = 1.0 / rate_hz
        self.encoder_gaps = 0                # intervals > GAP_PERIODS periods
        self.encoder_missing_est = 0         # periods those gaps span beyond one
        self.encoder_max_gap_s = 0.0

    def on_message_received(self, msg: can.Message) -> None:
        now = time.time()
        self.frames += 1
        self.last_frame_wall = time.monotonic()
        if self.frames % 16 == 0:
            self.lag.append(now - msg.timestamp)
        if msg.is_extended_id or msg.is_error_frame or msg.is_remote_frame:
            return
        j = self.nodes.get(msg.arbitration_id >> cp.NODE_SHIFT)
        if j is None:
            return
        cmd = msg.arbitration_id & cp.CMD_MASK
        if cmd == ENCODER_CMD:
            self.encoder[j] += 1
            last = self._last_enc[j]
            if last is not None and self.first_torque is not None:
                gap = msg.timestamp - last
                self.encoder_max_gap_s = max(self.encoder_max_gap_s, gap)
                if gap > GAP_PERIODS * self.period:
                    self.encoder_gaps += 1
                    self.encoder_missing_est += max(0, round(gap / self.period) - 1)
            self._last_enc[j] = msg.timestamp
        elif cmd == TORQUE_CMD:
            self.torque[j] += 1
            if self.first_torque is None:
                self.first_torque = msg.timestamp
                self.window_start_frames = self.frames
            self.last_torque = msg.timestamp
            self.window_frames = self.frames - self.window_start_frames

    def summary(self) -> dict:
        window = (self.last_torque - self.first_torque) if self.first_torque is not None else 0.0
        lag = sorted(self.lag)
        pct = (lambda q: lag[min(len(lag) - 1, int(q * len(lag)))] * 1e3) if lag else (lambda q: None)
        return {
            "frames": self.frames,
            "encoder_frames": list(self.encoder),
            "torque_frames": list(self.torque),
            "tracking_window_s": window,
            "frames_per_s": self.window_frames / window if window > 0 else None,
            "encoder_gaps": self.encoder_gaps,
            "encoder_missing_est": self.encoder_missing_est,
            "encoder_max_gap_ms": self.encoder_max_gap_s * 1e3,
            "logger_lag_ms": {"p50": pct(0.5), "p99": pct(0.99), "max": lag[-1] * 1e3 if lag else None},
        }


class Recording:
    """A python-can bus and logger around one run. Enter before the run
    starts, leave after it ended."""

    def __init__(self, cfg: CollectConfig, log_path: Path):
        self.cfg = cfg
        self.log_path = log_path
        self.stats = BusStats(cfg.nodes, cfg.rate_hz)
        self.bus: can.BusABC | None = None
        self.writer = None
        self.notifier: can.Notifier | None = None

    def __enter__(self) -> "Recording":
        self.log_path.parent.mkdir(parents=True, exist_ok=True)
        try:
            self.bus = open_bus(self.cfg)
        except (can.CanError, OSError) as e:
            raise CollectError(f"cannot open the {self.cfg.bus} CAN bus for logging: {e}") from e
        self.writer = can.Logger(str(self.log_path))
        self.notifier = can.Notifier(self.bus, [self.writer, self.stats], timeout=0.05)
        return self

    def wait_quiet(self, quiet_s: float = QUIET_S, limit_s: float = 5.0) -> None:
        """Until no frame arrived for quiet_s: what the processes sent last is drained."""
        end = time.monotonic() + limit_s
        while time.monotonic() < end and time.monotonic() - self.stats.last_frame_wall < quiet_s:
            time.sleep(0.02)

    def __exit__(self, *exc) -> None:
        try:
            if self.notifier is not None:
                self.notifier.stop()      # stops the writer too (flushes, closes the file)
        finally:
            if self.bus is not None:
                self.bus.shutdown()
        if self.notifier is not None and self.notifier.exception is not None:
            raise CollectError(f"logging {self.log_path} failed: {self.notifier.exception!r}")


class _niceness:
    """Raises this thread's priority for the block (threads and processes
    started inside inherit it), then restores it."""

    def __init__(self, increment: int | None):
        if increment is None:
            increment = -10 if os.geteuid() == 0 else 0
        self.increment = increment
        self.old: int | None = None

    def __enter__(self):
        if self.increment:
            try:
                self.old = os.getpriority(os.PRIO_PROCESS, 0)
                os.setpriority(os.PRIO_PROCESS, 0, max(-20, min(19, self.old + self.increment)))
            except OSError:
                self.old = None
        return self

    def __exit__(self, *exc):
        if self.old is not None:
            try:
                os.setpriority(os.PRIO_PROCESS, 0, self.old)
            except OSError:
                pass


def _sent_by_processes(run_dir: Path) -> int | None:
    """Frames the firmware and the simulator say they put on the bus."""
    total = 0
    for name in ("firmware_stats.json", "sim_stats.json"):
        try:
            total += int(json.loads((run_dir / name).read_text())["bus"]["tx_frames"])
        except (OSError, KeyError, ValueError, TypeError):
            return None
    return total


def collect_one(cfg: CollectConfig, item: PlannedTrajectory) -> dict:
    out = cfg.out_dir
    log_rel = Path("logs") / item.split / f"{item.name}.{cfg.format}"
    run_dir = out / "runs" / item.split / item.name
    run_cfg = RunConfig(out_dir=run_dir, controller=cfg.controller, trajectory=item.trajectory,
                        duration_s=cfg.duration_s, rate_hz=cfg.rate_hz, bus=cfg.bus,
                        can_interface=cfg.can_interface, can_port=cfg.can_port,
                        lcm_port=cfg.lcm_port, clock=cfg.clock, nodes=tuple(cfg.nodes),
                        gear=tuple(cfg.gear), direction=tuple(cfg.direction),
                        zero_offset_rev=tuple(cfg.zero_offset_rev), **cfg.extra_run_args)
    if cfg.clock == "lockstep" and cfg.max_speed > 0:
        run_cfg.sim_args = [*run_cfg.sim_args, "--max-speed", f"{cfg.max_speed:g}"]
    start = time.monotonic()
    with _niceness(cfg.nice), Recording(cfg, out / log_rel) as rec:
        result = run_closed_loop(run_cfg)
        rec.wait_quiet()
    wall = time.monotonic() - start
    stats = rec.stats.summary()
    sent = _sent_by_processes(run_dir)
    stats["frames_sent"] = sent
    stats["frames_lost"] = None if sent is None else sent - stats["frames"]
    stats["frames_per_s_expected"] = expected_frames_per_s(cfg.rate_hz, len(cfg.nodes), cfg.clock)
    m = result.metrics
    return {
        "name": item.name,
        "trajectory": item.trajectory,
        "split": item.split,
        "log": log_rel.as_posix(),
        "duration_s": float(cfg.duration_s),
        "frames": stats["frames"],
        "log_sha256": sha256_file(out / log_rel),
        "log_bytes": (out / log_rel).stat().st_size,
        "run_dir": run_dir.relative_to(out).as_posix(),
        "wall_s": wall,
        "logger": stats,
        "tracking": {"avg_rmse_deg": m.get("avg_rmse_deg"), "rmse_deg": m.get("rmse_deg"),
                     "deadline_misses": m.get("deadline_misses"), "faults": m.get("faults")},
    }


def manifest_head(cfg: CollectConfig) -> dict:
    rate = int(cfg.rate_hz) if float(cfg.rate_hz).is_integer() else cfg.rate_hz
    return {
        "format": cfg.format,
        "rate_hz": rate,
        "clock": cfg.clock,
        "max_speed": cfg.max_speed if cfg.clock == "lockstep" else None,
        "controller": cfg.controller,
        "drive_train": {"nodes": [int(n) for n in cfg.nodes], "gear": [float(g) for g in cfg.gear],
                        "direction": [int(d) for d in cfg.direction],
                        "zero_offset_rev": [float(z) for z in cfg.zero_offset_rev]},
        "bus": (f"udp://{CAN_GROUP}:{cfg.can_port}" if cfg.bus == "udp"
                else f"socketcan://{cfg.can_interface}"),
        "python_can": can.__version__,
        "timestamps": "python-can receive time (kernel SO_TIMESTAMPNS), seconds",
        "nice": _niceness(cfg.nice).increment,
    }


def collect(cfg: CollectConfig, console=None, progress: bool = True) -> dict:
    """Runs every planned trajectory, writes DIR/collect.json, returns it."""
    from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

    from armloop.console import report_console

    cfg.validate()
    console = console or report_console()
    cfg.out_dir.mkdir(parents=True, exist_ok=True)
    items = plan(cfg)
    manifest = manifest_head(cfg)
    manifest["trajectories"] = []
    start = time.monotonic()
    columns = (TextColumn("[progress.description]{task.description}"), BarColumn(),
               TextColumn("{task.completed}/{task.total}"), TimeElapsedColumn())
    with Progress(*columns, console=console, disable=not progress, transient=False) as bar:
        task = bar.add_task("collecting", total=len(items))
        for item in items:
            bar.update(task, description=f"{item.split} {item.trajectory} ({cfg.duration_s:g} s, {cfg.clock})")
            try:
                entry = collect_one(cfg, item)
            except RunError as e:
                raise CollectError(f"{item.trajectory}: {e}") from e
            manifest["trajectories"].append(entry)
            lg = entry["logger"]
            lost = lg["frames_lost"]
            console.print(
                f"  {item.split:5s} {item.name:10s} {entry['frames']:6d} frames "
                f"{_fmt(lg['frames_per_s'], 0)}/s (expected {lg['frames_per_s_expected']:.0f}), "
                f"lost {'?' if lost is None else lost}, encoder gaps {lg['encoder_gaps']} "
                f"(max {lg['encoder_max_gap_ms']:.1f} ms), lag p99 {_fmt(lg['logger_lag_ms']['p99'], 2)} ms, "
                f"RMSE {_fmt(entry['tracking']['avg_rmse_deg'], 4)} deg, {entry['wall_s']:.1f} s")
            bar.advance(task)
            _write_manifest(cfg.out_dir, manifest)     # partial manifests survive a crash
    manifest["totals"] = _totals(manifest["trajectories"], time.monotonic() - start)
    _write_manifest(cfg.out_dir, manifest)
    t = manifest["totals"]
    console.print(
        f"[bold]collected[/] {t['trajectories']} trajectories ({t['train']} train, {t['test']} test) in "
        f"{t['wall_s']:.1f} s wall: {t['frames']} frames, {t['log_bytes'] / 1e6:.1f} MB of {cfg.format}, "
        f"{_fmt(t['frames_per_s_mean'], 0)} frames/s, lost {t['frames_lost']}, encoder gaps {t['encoder_gaps']}")
    console.print(f"wrote {cfg.out_dir / 'collect.json'}")
    return manifest


def _fmt(v, digits) -> str:
    return "-" if v is None else f"{v:.{digits}f}"


def _totals(entries: list[dict], wall: float) -> dict:
    rates = [e["logger"]["frames_per_s"] for e in entries if e["logger"]["frames_per_s"]]
    lost = [e["logger"]["frames_lost"] for e in entries]
    return {
        "trajectories": len(entries),
        "train": sum(e["split"] == "train" for e in entries),
        "test": sum(e["split"] == "test" for e in entries),
        "wall_s": wall,
        "frames": sum(e["frames"] for e in entries),
        "log_bytes": sum(e["log_bytes"] for e in entries),
        "frames_per_s_mean": sum(rates) / len(rates) if rates else None,
        "frames_lost": None if any(x is None for x in lost) else sum(lost),
        "encoder_gaps": sum(e["logger"]["encoder_gaps"] for e in entries),
    }


def _write_manifest(out_dir: Path, manifest: dict) -> None:
    tmp = out_dir / "collect.json.tmp"
    tmp.write_text(json.dumps(manifest, indent=2) + "\n")
    os.replace(tmp, out_dir / "collect.json")
