"""CAN logs -> training sets for the learned inverse dynamics.

Input: any CAN log python-can reads (BLF, ASC, candump .log) of an arm
driven in torque mode over ODrive CAN Simple, with the arm's drive train
(node ids, gear ratios, directions, encoder zero offsets): either a collect
directory (`armloop collect`, whose collect.json names the logs, their
split and the drive train) or explicit log files plus the drive train.
Nothing sim-only is used (no Sim_Sync, no LCM truth), so a real arm's log
works the same.

Decoding (the project DBC through armloop.can_protocol):
  * q, dq   from Get_Encoder_Estimates (motor turns, turns/s), mapped to
            the joint exactly as firmware/can/include/armloop/can/
            drive_mapping.hpp does: q = dir (pos - zero) 2 pi / gear,
            dq = dir vel 2 pi / gear;
  * tau     from Set_Input_Torque (motor N m): tau_joint = dir tau_motor gear.
Anything that does not decode (unknown id, wrong length, non-finite
values, error or remote frames) is counted and skipped, never guessed at.

Tracking window: from the first instant every joint has received a torque
command (the firmware arms the drives, then sends torques from its first
tick; before that no torque acts), precisely from the first encoder estimate
after it, so grid point k sits on encoder sample k, to the first of: the
last encoder estimate, the last command plus one period, a Set_Axis_State
other than CLOSED_LOOP_CONTROL, an Estop, or a heartbeat reporting an error
or a state other than CLOSED_LOOP_CONTROL.

Resampling, onto a uniform grid t_k = t_start + k dt (dt defaults to the
loop period, 1 ms, because the networks are recurrent and run at the loop
rate):
  * q, dq: linear interpolation per joint on that joint's encoder stamps;
  * tau:   the command stream is a zero-order hold (a drive applies each
           setpoint until the next arrives); tau[k] is its mean over the
           grid interval [t_k, t_k + dt]: the torque that acted over that
           interval. When one command spans the interval (the ideal case:
           the command sent after encoder sample k acts over [t_k, t_k+dt])
           that is exactly that command; when the next command lands inside
           the interval, as the host's unsynchronised clock makes it do,
           the mean weights both by the time each was in effect;
  * qdd:   (dq[k+1] - dq[k]) / dt, the mean acceleration over the same
           interval, i.e. the acceleration the paired torque produced,
           then zero-phase Savitzky-Golay smoothing. Non-causal on purpose:
           training is offline, and in the loop the network is fed the
           reference acceleration, not a differentiated measurement, so
           nothing has to be causal. The last grid point (no forward
           difference) is dropped: sample k is (t_k, q_k, dq_k, qdd_k, tau_k).
The default window/order (5 samples, order 2: the classic 5-point
quadratic smoother, -3 dB at 238 Hz; order 3 is the same filter, SG
smoothing weights of orders 2m and 2m+1 coincide) were chosen by
measurement on the paper-scale collection (30 realtime logs of the
simulated arm, 281,425 samples): the residual tau - (M qdd + C dq + G +
Fv dq + Fc sign dq), RMSE j1/j2 in N m, on the clean samples (outside
torque chatter and away from late encoder estimates, 72 % of them) and on
all, by window/order:
    raw difference 0.197/0.107 (all 17.9/9.2)   5/2  0.157/0.104 (17.8/12.8)
    3/1  0.151/0.114 (27.6/20.9)   7/2  0.153/0.120 (32.2/23.7)
    11/4 0.158/0.123 (35.9/26.3)   21/2 0.167/0.148 (52.7/39.6)
    31/2 0.252/0.172 (51.8/38.6)   51/2 0.578/0.271 (52.7/39.2)
    101/2 1.59/0.65 (54.7/40.7);   clean p99: raw 0.68/0.46, 5/2 0.50/0.46,
    21/2 0.73/0.61.
The log's stamps are the kernel's receive times, good to microseconds, so
there is little noise to take out: a light smoother removes single-sample
jitter (RMSE and p99 below the raw difference's); wider windows cut real
high-frequency acceleration the paired torque produced (beyond ~21 the
clean residual rises, and inside torque chatter every window wider than 5
loses most of the match). A real arm's noisier velocity estimates may want
a wider window: measure with --savgol-window on its log.
Inside torque chatter (a sliding-mode controller with too much loop delay
flips its command by tens of N m every tick) no filter makes the per-sample
physics hold, see `chatter_mask`; those samples are kept and counted
(dataset.json chatter_fraction), not dropped. Likewise samples near late
encoder estimates (irregular_timing_fraction).

The arrays' t counts seconds from the log's tracking start (exact multiples
of dt; the log's own epoch stamps resolve only ~0.24 us in float64), so the
pieces of a split trajectory keep their place in it.

Gaps: a stream (any joint's encoder estimates or torque commands) silent
for more than --max-gap (default 5 ms, five loop periods) inside the
tracking window splits the trajectory there (NAME_seg1, NAME_seg2, ...);
the grid restarts on the first encoder sample once every stream is back.
Pieces shorter than --min-segment are dropped; a log with nothing left is
left out of a multi-log dataset (dataset.json "skipped"). All are printed.

Output: OUT/dataset.json and OUT/<name>.npz per trajectory (float64 arrays
t (N,), q (N,2), dq (N,2), qdd (N,2), tau (N,2)); `load_dataset` reads it.
"""

from __future__ import annotations

import hashlib
import io
import json
import math
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Iterable

import can
import numpy as np

from armloop import can_protocol as cp
from armloop.learn.provenance import sha256_file  # noqa: F401 (re-exported)

FEATURES = ["q1", "q2", "dq1", "dq2", "qdd1", "qdd2"]
TARGETS = ["tau1", "tau2"]
ARRAYS = ("t", "q", "dq", "qdd", "tau")
JOINTS = 2
AXIS_CLOSED_LOOP = 8

DEFAULT_DT = 0.001
DEFAULT_SAVGOL_WINDOW = 5
DEFAULT_SAVGOL_ORDER = 2
DEFAULT_MAX_GAP_S = 0.005
DEFAULT_MIN_SEGMENT_S = 0.5
DATASET_FORMAT = "armloop-dataset-1"
CHATTER_WINDOW = 21
IRREGULAR_PERIODS = 1.5
CHATTER_THRESHOLD_NM = 2.0


class DatasetError(ValueError):
    """A log or manifest that cannot become a dataset; the message says why."""


# --------------------------------------------------------------------------- drive train

@dataclass(frozen=True)
class DriveTrain:
    """Per joint: CAN node id, gear ratio (motor turns per joint turn),
    direction (+1/-1), motor turns at joint angle 0. Same meaning as the
    firmware's and simulator's --nodes --gear --direction --zero-offset."""

    nodes: tuple[int, ...]
    gear: tuple[float, ...]
    direction: tuple[int, ...]
    zero_offset_rev: tuple[float, ...]

    def __post_init__(self):
        n = len(self.nodes)
        if n != JOINTS or not (len(self.gear) == len(self.direction) == len(self.zero_offset_rev) == n):
            raise DatasetError(f"drive train: need {JOINTS} values each of nodes, gear, direction and "
                               f"zero_offset_rev, got {self.as_dict()}")
        if len(set(self.nodes)) != n or not all(0 <= int(x) <= cp.MAX_NODE_ID for x in self.nodes):
            raise DatasetError(f"drive train: node ids must be distinct, 0..{cp.MAX_NODE_ID}: {self.nodes}")
        for g in self.gear:
            if not (math.isfinite(g) and g > 0):
                raise DatasetError(f"drive train: gear ratios must be finite and > 0, got {self.gear}")
        for d in self.direction:
            if d not in (1, -1):
                raise DatasetError(f"drive train: directions must be +1 or -1, got {self.direction}")
        for z in self.zero_offset_rev:
            if not math.isfinite(z):
                raise DatasetError(f"drive train: zero offsets must be finite, got {self.zero_offset_rev}")

    @classmethod
    def from_dict(cls, d: dict) -> "DriveTrain":
        if isinstance(d, dict) and "drive_train" in d:   # a whole collect.json
            d = d["drive_train"]
        try:
            return cls(tuple(int(x) for x in d["nodes"]), tuple(float(x) for x in d["gear"]),
                       tuple(int(x) for x in d["direction"]),
                       tuple(float(x) for x in d["zero_offset_rev"]))
        except (KeyError, TypeError, ValueError) as e:
            raise DatasetError(f"drive train: expected nodes, gear, direction, zero_offset_rev lists, "
                               f"got {d!r} ({e})") from None

    def as_dict(self) -> dict:
        return {"nodes": list(self.nodes), "gear": list(self.gear), "direction": list(self.direction),
                "zero_offset_rev": list(self.zero_offset_rev)}

    # drive_mapping.hpp, vectorised
    def joint_position_rad(self, j: int, pos_rev):
        return self.direction[j] * (np.asarray(pos_rev) - self.zero_offset_rev[j]) * (2 * math.pi) / self.gear[j]

    def joint_velocity_rad_s(self, j: int, vel_rev_s):
        return self.direction[j] * np.asarray(vel_rev_s) * (2 * math.pi) / self.gear[j]

    def joint_torque_nm(self, j: int, motor_torque_nm):
        return self.direction[j] * np.asarray(motor_torque_nm) * self.gear[j]


# --------------------------------------------------------------------------- decoding

@dataclass
class DecodedLog:
    """The streams of one log, per joint, in joint units, time-sorted."""

    path: Path
    enc_t: list[np.ndarray]
    q: list[np.ndarray]
    dq: list[np.ndarray]
    cmd_t: list[np.ndarray]
    tau: list[np.ndarray]
    end_markers: list[tuple[float, str]]    # (t, why) events that end torque control
    counts: dict


def _read_frames(path: Path, counts: dict, warn: Callable[[str], None]) -> Iterable[can.Message]:
    if not path.exists():
        raise DatasetError(f"{path}: no such log file")
    if not path.is_file():
        raise DatasetError(f"{path}: not a file")
    try:
        reader = can.LogReader(str(path))
    except ValueError as e:   # unknown suffix
        raise DatasetError(f"{path}: {e} (python-can reads .blf, .asc, .log, .csv, .trc, ...)") from None
    except Exception as e:    # BLFParseError and friends
        raise DatasetError(f"{path}: not a readable CAN log ({type(e).__name__}: {e})") from None
    it = iter(reader)
    try:
        while True:
            try:
                msg = next(it)
            except StopIteration:
                return
            except Exception as e:
                # A reader that cannot go on (a truncated or corrupt file): keep what it read.
                if counts["frames"] == 0:
                    raise DatasetError(f"{path}: not a readable CAN log ({type(e).__name__}: {e})") from None
                warn(f"{path.name}: the log is unreadable after {counts['frames']} frames "
                     f"({type(e).__name__}: {e}); using what came before")
                counts["truncated"] = True
                return
            counts["frames"] += 1
            yield msg
    finally:
        stop = getattr(reader, "stop", None)
        if stop is not None:
            stop()


def decode_log(path: Path, drive_train: DriveTrain, warn: Callable[[str], None] = print) -> DecodedLog:
    """Decodes every frame of a log with the project DBC."""
    path = Path(path)
    node_to_joint = {n: j for j, n in enumerate(drive_train.nodes)}
    counts = {"frames": 0, "encoder": [0] * JOINTS, "torque": [0] * JOINTS, "malformed": 0,
              "malformed_reasons": {}, "nonfinite": 0, "other_nodes": 0, "remote": 0,
              "error_frames": 0, "sim_sync": 0, "other_messages": 0, "out_of_order": 0,
              "duplicate_stamps": 0, "truncated": False}
    enc = [[] for _ in range(JOINTS)]
    cmd = [[] for _ in range(JOINTS)]
    markers: list[tuple[float, str]] = []

    def malformed(reason: str) -> None:
        counts["malformed"] += 1
        counts["malformed_reasons"][reason] = counts["malformed_reasons"].get(reason, 0) + 1

    for msg in _read_frames(path, counts, warn):
        if msg.is_error_frame:
            counts["error_frames"] += 1
            continue
        ts = float(msg.timestamp)
        if not math.isfinite(ts):
            malformed("non-finite timestamp")
            continue
        try:
            node, name, sig = cp.decode(msg)
        except cp.WrongLengthError:
            malformed("wrong length")
            continue
        except cp.DecodeError:
            malformed("not a protocol message")
            continue
        except Exception:   # cantools on a frame no reader should have produced
            malformed("undecodable")
            continue
        if name == cp.SIM_SYNC:
            counts["sim_sync"] += 1
            continue
        if msg.is_remote_frame:
            counts["remote"] += 1
            continue
        j = node_to_joint.get(node)
        if j is None:
            counts["other_nodes"] += 1
            continue
        if name == "Get_Encoder_Estimates":
            pos, vel = float(sig["Pos_Estimate"]), float(sig["Vel_Estimate"])
            if not (math.isfinite(pos) and math.isfinite(vel)):
                counts["nonfinite"] += 1
                continue
            enc[j].append((ts, pos, vel))
            counts["encoder"][j] += 1
        elif name == "Set_Input_Torque":
            tau = float(sig["Input_Torque"])
            if not math.isfinite(tau):
                counts["nonfinite"] += 1
                continue
            cmd[j].append((ts, tau))
            counts["torque"][j] += 1
        elif name == "Set_Axis_State":
            if int(sig["Axis_Requested_State"]) != AXIS_CLOSED_LOOP:
                markers.append((ts, f"Set_Axis_State {int(sig['Axis_Requested_State'])} to node {node}"))
        elif name == "Estop":
            markers.append((ts, f"Estop to node {node}"))
        elif name == "Heartbeat":
            err, state = int(sig["Axis_Error"]), int(sig["Axis_State"])
            if err != 0:
                markers.append((ts, f"node {node} heartbeat axis_error=0x{err:X}"))
            elif state != AXIS_CLOSED_LOOP:
                markers.append((ts, f"node {node} heartbeat state {state}"))
        else:
            counts["other_messages"] += 1

    if counts["frames"] == 0:
        raise DatasetError(f"{path}: the log holds no CAN frames")
    for j in range(JOINTS):
        if counts["encoder"][j] == 0:
            raise DatasetError(
                f"{path}: no Get_Encoder_Estimates from node {drive_train.nodes[j]} (joint {j + 1}) "
                f"among {counts['frames']} frames; wrong --nodes, or not a log of this arm?")
        if counts["torque"][j] == 0:
            raise DatasetError(
                f"{path}: no Set_Input_Torque to node {drive_train.nodes[j]} (joint {j + 1}) among "
                f"{counts['frames']} frames; the arm was never driven in torque mode")

    def stream(rows, width):
        a = np.asarray(rows, dtype=float).reshape(-1, width)
        if np.any(np.diff(a[:, 0]) < 0):
            counts["out_of_order"] += int(np.sum(np.diff(a[:, 0]) < 0))
            a = a[np.argsort(a[:, 0], kind="stable")]
        # np.interp needs strictly increasing stamps: of equal stamps keep the last
        keep = np.append(np.diff(a[:, 0]) > 0, True)
        counts["duplicate_stamps"] += int(np.sum(~keep))
        return a[keep]

    enc_a = [stream(enc[j], 3) for j in range(JOINTS)]
    cmd_a = [stream(cmd[j], 2) for j in range(JOINTS)]
    dt_ = drive_train
    return DecodedLog(
        path=path,
        enc_t=[a[:, 0] for a in enc_a],
        q=[dt_.joint_position_rad(j, enc_a[j][:, 1]) for j in range(JOINTS)],
        dq=[dt_.joint_velocity_rad_s(j, enc_a[j][:, 2]) for j in range(JOINTS)],
        cmd_t=[a[:, 0] for a in cmd_a],
        tau=[dt_.joint_torque_nm(j, cmd_a[j][:, 1]) for j in range(JOINTS)],
        end_markers=sorted(markers),
        counts=counts,
    )


# --------------------------------------------------------------------------- filtering

def auto_time_base(log: DecodedLog, period_s: float) -> str:
    """For a log without a manifest: "receive" when its stamps keep the
    drives' message period (a live recording), "cyclic" when they do not (a
    paced or free lockstep run, whose stamps run fast)."""
    d = np.diff(log.enc_t[0])
    if d.size == 0:
        return "receive"
    return "receive" if abs(float(np.median(d)) / period_s - 1.0) < 0.2 else "cyclic"


def retime_cyclic(log: DecodedLog, period_s: float) -> DecodedLog:
    """The log on the drives' clock (FilterConfig.time_base "cyclic"): joint
    j's i-th encoder estimate at i * period; every other event at the time of
    the last joint-1 estimate received before it. Raises DatasetError when
    the streams show a lost frame (the joints' estimate counts drift apart),
    since one lost cyclic frame would shift every later sample."""
    ref = log.enc_t[0]

    def tick_of(t_recv: np.ndarray) -> np.ndarray:
        return np.searchsorted(ref, t_recv, side="right") - 1

    for j in range(1, JOINTS):
        # joint j's estimate i comes right after joint 1's estimate i (one
        # drive's frames back to back, the next drive's after): same tick
        ticks = tick_of(log.enc_t[j])
        drift = ticks - np.arange(ticks.size)
        if np.any(np.abs(drift) > 1):
            i = int(np.argmax(np.abs(drift) > 1))
            raise DatasetError(
                f"{log.path}: joint {j + 1}'s encoder estimate {i} does not pair with joint 1's "
                f"(drift {int(drift[i])} ticks): frames were lost, and a cyclic time base needs a "
                "loss-free log; use --time-base receive")
    enc_t = [period_s * np.arange(t.size, dtype=float) for t in log.enc_t]
    cmd_t, taus = [], []
    for t, tau in zip(log.cmd_t, log.tau):
        ct = period_s * tick_of(t).astype(float)
        keep = np.append(np.diff(ct) > 0, True)   # of two commands in one tick the last acts
        cmd_t.append(ct[keep])
        taus.append(tau[keep])
    markers = [(float(period_s * tick_of(np.array([t]))[0]), why) for t, why in log.end_markers]
    counts = dict(log.counts, time_base="cyclic")
    return DecodedLog(path=log.path, enc_t=enc_t, q=log.q, dq=log.dq, cmd_t=cmd_t, tau=taus,
                      end_markers=markers, counts=counts)


def savgol_coefficients(window: int, order: int) -> np.ndarray:
    """Least-squares smoothing weights of a centred window (value, deriv 0)."""
    half = window // 2
    x = np.arange(-half, half + 1, dtype=float)
    A = np.vander(x, order + 1, increasing=True)
    return np.linalg.pinv(A)[0]


def savgol_filter(x: np.ndarray, window: int, order: int) -> np.ndarray:
    """Zero-phase Savitzky-Golay smoothing along axis 0 (numpy only).

    The interior is the symmetric least-squares polynomial fit of each
    centred window evaluated at its centre (a symmetric FIR filter: no phase
    shift); the first and last window//2 samples are the fit of the first /
    last full window evaluated there (scipy's mode='interp'). A series shorter
    than the window is fitted with the longest odd window that fits.
    window 1 or order >= window - 1 leaves the data unchanged."""
    x = np.asarray(x, dtype=float)
    if window < 1 or window % 2 == 0:
        raise ValueError(f"Savitzky-Golay window must be odd and >= 1, got {window}")
    if order < 0:
        raise ValueError(f"Savitzky-Golay order must be >= 0, got {order}")
    n = x.shape[0]
    if n == 0:
        return x.copy()
    if window > n:
        window = n if n % 2 == 1 else n - 1
    if window <= 1 or order >= window - 1:
        return x.copy()
    h = savgol_coefficients(window, order)
    half = window // 2
    flat = x.reshape(n, -1)
    out = np.empty_like(flat)
    t = np.arange(window, dtype=float)
    for c in range(flat.shape[1]):
        col = flat[:, c]
        out[half:n - half, c] = np.convolve(col, h[::-1], mode="valid")
        head = np.polyval(np.polyfit(t, col[:window], order), t[:half])
        tail = np.polyval(np.polyfit(t, col[-window:], order), t[window - half:])
        out[:half, c] = head
        out[n - half:, c] = tail
    return out.reshape(x.shape)


# --------------------------------------------------------------------------- resampling

@dataclass
class FilterConfig:
    dt: float = DEFAULT_DT
    savgol_window: int = DEFAULT_SAVGOL_WINDOW
    savgol_order: int = DEFAULT_SAVGOL_ORDER
    max_gap_s: float = DEFAULT_MAX_GAP_S
    min_segment_s: float = DEFAULT_MIN_SEGMENT_S
    # Where sample times come from. "receive": the log's timestamps (python-can
    # stamps a frame when the host receives it). "cyclic": the drives' own
    # clock: Get_Encoder_Estimates is a cyclic message (ODrive's
    # encoder_msg_rate_ms), so estimate i of a joint was taken at i * period,
    # and a torque command belongs to the tick of the last estimate before it
    # in the log. Cyclic is exact when no frame is lost (checked) and the only
    # usable time base for a lockstep sim log, whose receive stamps run ~18x
    # fast; it also removes host receive jitter from a real arm's log.
    # "auto": cyclic for a collect manifest with clock lockstep, else receive.
    time_base: str = "auto"
    cyclic_period_s: float | None = None  # default: dt

    @property
    def cyclic_period(self) -> float:
        return self.cyclic_period_s or self.dt

    def validate(self) -> None:
        if self.time_base not in ("auto", "receive", "cyclic"):
            raise DatasetError(f"--time-base must be auto, receive or cyclic, got {self.time_base!r}")
        if not (math.isfinite(self.dt) and self.dt > 0):
            raise DatasetError(f"--dt must be > 0, got {self.dt}")
        if self.savgol_window < 1 or self.savgol_window % 2 == 0:
            raise DatasetError(f"--savgol-window must be odd and >= 1, got {self.savgol_window}")
        if self.savgol_order < 0:
            raise DatasetError(f"--savgol-order must be >= 0, got {self.savgol_order}")
        if self.savgol_window > 1 and self.savgol_order >= self.savgol_window - 1:
            raise DatasetError(f"--savgol-order {self.savgol_order} must be < window - 1 "
                               f"({self.savgol_window - 1}) or the filter does nothing")
        if not self.max_gap_s > self.dt:
            raise DatasetError(f"--max-gap must exceed --dt, got {self.max_gap_s}")

    def describe(self) -> dict:
        return {
            "cyclic_period_s": self.cyclic_period,
            "grid": "uniform, t_k = t_start + k dt; t_start = the first encoder estimate after every "
                    "joint has a torque command (grid point k on encoder sample k)",
            "q_dq": "linear interpolation per joint on the sample times of the time base",
            "tau": "zero-order hold of the Set_Input_Torque commands at their timestamps, "
                   "averaged over each grid interval [t_k, t_k + dt] (the torque that acted over it)",
            "qdd": {"method": "forward difference (dq[k+1] - dq[k]) / dt, then zero-phase Savitzky-Golay",
                    "savgol_window": self.savgol_window, "savgol_order": self.savgol_order,
                    "causal": False},
            "pairing": "sample k = (t_k, q(t_k), dq(t_k), qdd over [t_k, t_k+dt], tau over [t_k, t_k+dt])",
            "max_gap_s": self.max_gap_s,
            "min_segment_s": self.min_segment_s,
            "trim": "start at the first torque command to every joint (see grid); end at the first of the last "
                    "encoder estimate, the last command + dt, a non-closed-loop Set_Axis_State, an "
                    "Estop, or a heartbeat with an error or a non-closed-loop state",
        }


@dataclass
class Segment:
    t: np.ndarray
    q: np.ndarray
    dq: np.ndarray
    qdd: np.ndarray
    tau: np.ndarray
    qdd_raw: np.ndarray
    # samples within the filter's reach of an encoder interval longer than
    # IRREGULAR_PERIODS grid steps (late or missing estimates): kept, counted
    irregular: np.ndarray | None = None


def tracking_window(log: DecodedLog) -> tuple[float, float, str]:
    """(t_start, t_end, why it ends)."""
    t_cmd = max(t[0] for t in log.cmd_t)
    # The grid starts at the first encoder estimate after every joint has a
    # command, so grid point k sits on encoder sample k (the drives send all
    # joints' estimates back to back): interpolation then only corrects jitter.
    after = log.enc_t[0][log.enc_t[0] >= t_cmd]
    t_start = float(after[0]) if after.size else t_cmd
    t_start = max(t_start, max(t[0] for t in log.enc_t))
    diffs = [np.diff(t) for t in log.cmd_t if len(t) > 1]
    cmd_period = float(np.median(np.concatenate(diffs))) if diffs else 0.0
    ends = [(min(t[-1] for t in log.enc_t), "last encoder estimate"),
            (min(t[-1] for t in log.cmd_t) + cmd_period, "last torque command")]
    ends += [(t, why) for (t, why) in log.end_markers if t > t_start]
    t_end, why = min(ends)
    return t_start, t_end, why


def find_gaps(log: DecodedLog, t0: float, t1: float, max_gap_s: float) -> list[tuple[float, float, str]]:
    """Intervals inside [t0, t1] where some stream was silent for > max_gap_s."""
    gaps = []
    for kind, streams in (("encoder", log.enc_t), ("torque", log.cmd_t)):
        for j, t in enumerate(streams):
            inside = t[(t >= t0) & (t <= t1)]
            # the edges count too: a stream must be live at both ends
            pts = np.concatenate([[t[t <= t0][-1]] if np.any(t <= t0) else [t0], inside,
                                  [t[t >= t1][0]] if np.any(t >= t1) else [t1]])
            d = np.diff(pts)
            for i in np.nonzero(d > max_gap_s)[0]:
                gaps.append((float(pts[i]), float(pts[i + 1]), f"joint {j + 1} {kind}"))
    gaps.sort()
    merged: list[list] = []
    for a, b, why in gaps:
        if merged and a <= merged[-1][1]:
            merged[-1][1] = max(merged[-1][1], b)
            if why not in merged[-1][2]:
                merged[-1][2] += f", {why}"
        else:
            merged.append([a, b, why])
    return [tuple(m) for m in merged]


def _restart_after(log: DecodedLog, t: float) -> float:
    """Where the grid restarts after a gap ending at t: once every stream has
    spoken again, on the next joint-1 encoder estimate (the grid sits on
    encoder samples, as at the start)."""
    live = t
    for stream in (*log.enc_t, *log.cmd_t):
        later = stream[stream >= t]
        live = max(live, float(later[0]) if later.size else math.inf)
    nxt = log.enc_t[0][log.enc_t[0] >= live]
    return float(nxt[0]) if nxt.size else math.inf


def _zoh_interval_mean(cmd_t: np.ndarray, cmd_v: np.ndarray, grid: np.ndarray) -> np.ndarray:
    """Mean over [grid[k], grid[k+1]] of the zero-order hold of (cmd_t, cmd_v).
    Its integral is piecewise linear with knots at the command stamps, so
    interpolating the cumulative integral is exact."""
    far = max(grid[-1], cmd_t[-1]) + 1.0
    knots = np.append(cmd_t, far)
    cum = np.concatenate([[0.0], np.cumsum(cmd_v * np.diff(knots))])
    U = np.interp(grid, knots, cum)
    return np.diff(U) / np.diff(grid)


def resample(log: DecodedLog, t0: float, t1: float, fc: FilterConfig,
             t_ref: float | None = None) -> Segment | None:
    """One gap-free stretch [t0, t1] of the log onto the grid; the returned t
    counts from t_ref (default t0), the start of the log's tracking window."""
    k = int(math.floor((t1 - t0) / fc.dt + 1e-9))
    if k < 2:
        return None
    t_ref = t0 if t_ref is None else t_ref
    steps = fc.dt * np.arange(k + 1)
    grid = t0 + steps
    # log stamps are epoch seconds (float64 resolution ~0.24 us); the grid
    # handed out counts from the tracking start, so its steps are exact
    t_rel = (t0 - t_ref) + steps
    q = np.stack([np.interp(grid, log.enc_t[j], log.q[j]) for j in range(JOINTS)], axis=1)
    dq = np.stack([np.interp(grid, log.enc_t[j], log.dq[j]) for j in range(JOINTS)], axis=1)
    tau = np.stack([_zoh_interval_mean(log.cmd_t[j], log.tau[j], grid) for j in range(JOINTS)], axis=1)
    qdd_raw = np.diff(dq, axis=0) / fc.dt
    qdd = savgol_filter(qdd_raw, fc.savgol_window, fc.savgol_order)
    irregular = np.zeros(k, dtype=bool)
    reach = (fc.savgol_window // 2 + 1) * fc.dt
    for et in log.enc_t:
        inside = et[(et >= t0 - fc.dt) & (et <= t1 + fc.dt)]
        d = np.diff(inside)
        for i in np.nonzero(d > IRREGULAR_PERIODS * fc.dt)[0]:
            irregular |= (grid[:-1] >= inside[i] - reach) & (grid[:-1] <= inside[i + 1] + reach)
    return Segment(t=t_rel[:-1], q=q[:-1], dq=dq[:-1], qdd=qdd, tau=tau, qdd_raw=qdd_raw,
                   irregular=irregular)


def log_segments(log: DecodedLog, fc: FilterConfig, warn: Callable[[str], None] = print,
                 expected_duration_s: float | None = None) -> tuple[list[Segment], dict]:
    """The tracking window of a log, split at gaps, resampled."""
    t_start, t_end, why = tracking_window(log)
    info = {"t_start": t_start, "t_end": t_end, "ends_at": why, "gaps": [], "dropped_s": 0.0}
    name = log.path.name
    if t_end - t_start < 2 * fc.dt:
        raise DatasetError(f"{log.path}: no tracking window (torque commands from "
                           f"{t_start:.3f} to {t_end:.3f}, ended by {why})")
    span = t_end - t_start
    if expected_duration_s is not None and abs(span - expected_duration_s) > 0.05 * expected_duration_s + 0.05:
        warn(f"{name}: tracking window is {span:.3f} s, the manifest says {expected_duration_s:g} s "
             f"(ends at: {why})")
    gaps = find_gaps(log, t_start, t_end, fc.max_gap_s)
    pieces, a = [], t_start
    for g0, g1, what in gaps:
        info["gaps"].append({"from_s": g0 - t_start, "to_s": g1 - t_start, "streams": what})
        warn(f"{name}: {1e3 * (g1 - g0):.1f} ms gap at t = {g0 - t_start:.3f} s ({what}); "
             f"splitting the trajectory there")
        pieces.append((a, g0))
        a = _restart_after(log, g1)
    pieces.append((a, t_end))
    segments = []
    for p0, p1 in pieces:
        if p1 - p0 < fc.min_segment_s:
            if p1 > p0:
                info["dropped_s"] += p1 - p0
                if len(pieces) > 1:
                    warn(f"{name}: dropping a {p1 - p0:.3f} s piece at t = {p0 - t_start:.3f} s "
                         f"(shorter than --min-segment {fc.min_segment_s:g} s)")
            continue
        seg = resample(log, p0, p1, fc, t_ref=t_start)
        if seg is not None:
            segments.append(seg)
    if not segments:
        raise DatasetError(f"{log.path}: nothing usable: every gap-free piece of the tracking window is "
                           f"shorter than --min-segment {fc.min_segment_s:g} s ({len(gaps)} gaps)")
    return segments, info


# --------------------------------------------------------------------------- writing

def _npz_bytes(arrays: dict[str, np.ndarray]) -> bytes:
    """An .npz np.load reads, with fixed zip metadata: the same arrays give
    the same bytes, so dataset_sha256 is reproducible."""
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", compression=zipfile.ZIP_STORED) as zf:
        for key in ARRAYS:
            info = zipfile.ZipInfo(f"{key}.npy", date_time=(1980, 1, 1, 0, 0, 0))
            info.external_attr = 0o644 << 16
            payload = io.BytesIO()
            np.lib.format.write_array(payload, np.ascontiguousarray(arrays[key], dtype=np.float64),
                                      allow_pickle=False)
            zf.writestr(info, payload.getvalue())
    return buf.getvalue()


@dataclass
class LogSource:
    path: Path                 # where it is
    log: str                   # how the manifest names it (or the absolute path)
    name: str
    split: str
    sha256_expected: str | None = None
    duration_s: float | None = None


def sources_from_collect(manifest_path: Path) -> tuple[list[LogSource], DriveTrain, dict]:
    manifest_path = Path(manifest_path)
    if manifest_path.is_dir():
        manifest_path = manifest_path / "collect.json"
    try:
        manifest = json.loads(manifest_path.read_text())
    except FileNotFoundError:
        raise DatasetError(f"{manifest_path}: no collect manifest there") from None
    except (OSError, ValueError) as e:
        raise DatasetError(f"{manifest_path}: unreadable collect manifest ({e})") from None
    if not isinstance(manifest, dict) or not isinstance(manifest.get("trajectories"), list):
        raise DatasetError(f"{manifest_path}: not a collect manifest (no trajectories list)")
    if "drive_train" not in manifest:
        raise DatasetError(f"{manifest_path}: the manifest has no drive_train")
    train = DriveTrain.from_dict(manifest["drive_train"])
    sources = []
    for e in manifest["trajectories"]:
        try:
            sources.append(LogSource(path=manifest_path.parent / e["log"], log=e["log"], name=e["name"],
                                     split=e["split"], sha256_expected=e.get("log_sha256"),
                                     duration_s=e.get("duration_s")))
        except (KeyError, TypeError):
            raise DatasetError(f"{manifest_path}: trajectory entry without name/split/log: {e!r}") from None
    return sources, train, manifest


@dataclass
class BuildResult:
    out_dir: Path
    meta: dict
    segments: dict[str, Segment] = field(default_factory=dict)


def chatter_mask(tau: np.ndarray, window: int = CHATTER_WINDOW, threshold_nm: float = CHATTER_THRESHOLD_NM) -> np.ndarray:
    """(N,) bool: samples inside torque chatter, where the RMS of the torque's
    second difference over `window` samples exceeds `threshold_nm` on any
    joint. Smooth tracking changes the command by far less than that per
    tick; a sliding-mode controller with too much loop delay flips it by tens
    of N m. A diagnostic (dataset.json's chatter_fraction), never a filter."""
    tau = np.asarray(tau, dtype=float)
    d2 = np.zeros_like(tau)
    if tau.shape[0] >= 3:
        d2[1:-1] = tau[2:] - 2.0 * tau[1:-1] + tau[:-2]
    k = np.ones(window) / window
    ms = np.stack([np.convolve(d2[:, j] ** 2, k, mode="same") for j in range(tau.shape[1])], axis=1)
    return (np.sqrt(ms) > threshold_nm).any(axis=1)


def build_dataset(sources: list[LogSource], drive_train: DriveTrain, out_dir: Path,
                  fc: FilterConfig | None = None, manifest_path=None,
                  console=None, warn: Callable[[str], None] | None = None) -> BuildResult:
    """Decodes and resamples every source log; writes OUT/dataset.json and one
    OUT/<name>.npz per trajectory."""
    fc = fc or FilterConfig()
    fc.validate()
    if not sources:
        raise DatasetError("no logs given")
    if console is None:
        from armloop.console import report_console
        console = report_console()
    if warn is None:
        def warn(text: str) -> None:
            console.print(f"[yellow]warning:[/] {text}", highlight=False)
    for s in sources:
        if s.split not in ("train", "test"):
            raise DatasetError(f"{s.log}: split must be train or test, got {s.split!r}")
    time_base = fc.time_base
    if time_base == "auto" and manifest_path is not None and not isinstance(manifest_path, (list, tuple)):
        clock = json.loads(Path(manifest_path).read_text()).get("clock")
        time_base = "cyclic" if clock == "lockstep" else "receive"
    chosen_bases: set[str] = set()
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    entries, logs_meta, decode_meta, segs_out, skipped = [], [], {}, {}, []
    used_names: set[str] = set()
    for s in sources:
        if not s.path.exists():
            raise DatasetError(f"{s.path}: no such log file" + (f" (named by {manifest_path})" if manifest_path else ""))
        digest = sha256_file(s.path)
        if s.sha256_expected and digest != s.sha256_expected:
            raise DatasetError(f"{s.path}: sha256 {digest[:12]}... differs from the manifest's "
                               f"{s.sha256_expected[:12]}...: the log changed since it was collected")
        logs_meta.append({"log": s.log, "sha256": digest})
        log = decode_log(s.path, drive_train, warn)
        base = time_base if time_base != "auto" else auto_time_base(log, fc.cyclic_period)
        chosen_bases.add(base)
        if base == "cyclic":
            log = retime_cyclic(log, fc.cyclic_period)
        c = log.counts
        if c["malformed"] or c["nonfinite"]:
            warn(f"{s.path.name}: skipped {c['malformed']} malformed frames {c['malformed_reasons']} and "
                 f"{c['nonfinite']} with non-finite values")
        try:
            segments, info = log_segments(log, fc, warn, s.duration_s)
        except DatasetError as e:
            if len(sources) == 1:
                raise
            # one bad take does not spoil the rest; said and recorded
            warn(f"leaving {s.name} out: {e}")
            skipped.append({"name": s.name, "log": s.log, "why": str(e)})
            decode_meta[s.name] = {**c, "skipped": str(e)}
            continue
        decode_meta[s.name] = {**c, **info}
        for i, seg in enumerate(segments):
            name = s.name if len(segments) == 1 else f"{s.name}_seg{i + 1}"
            base, n = name, 2
            while name in used_names:
                name, n = f"{base}_{n}", n + 1
            used_names.add(name)
            blob = _npz_bytes({"t": seg.t, "q": seg.q, "dq": seg.dq, "qdd": seg.qdd, "tau": seg.tau})
            (out_dir / f"{name}.npz").write_bytes(blob)
            segs_out[name] = seg
            entries.append({"name": name, "split": s.split, "samples": int(seg.t.shape[0]), "log": s.log,
                            "log_sha256": digest, "file": f"{name}.npz",
                            "npz_sha256": hashlib.sha256(blob).hexdigest(),
                            "t_start_s": float(seg.t[0]),
                            "duration_s": float(seg.t.shape[0] * fc.dt),
                            "chatter_fraction": float(chatter_mask(seg.tau).mean()),
                            "irregular_timing_fraction": float(seg.irregular.mean())})
        console.print(f"  {s.split:5s} {s.name:12s} {c['frames']:6d} frames: encoder {c['encoder']}, "
                      f"torque {c['torque']}, skipped {c['malformed'] + c['nonfinite']}; "
                      f"{sum(x.t.shape[0] for x in segments)} samples in {len(segments)} piece(s), "
                      f"{len(info['gaps'])} gap(s)", highlight=False)
    if not entries:
        raise DatasetError("no usable data in any log: " + "; ".join(x["why"] for x in skipped))
    h = hashlib.sha256()
    for e in entries:
        h.update((out_dir / e["file"]).read_bytes())
    meta = {
        "format": DATASET_FORMAT,
        "dt": fc.dt,
        "features": list(FEATURES),
        "targets": list(TARGETS),
        "arrays": {"t": "(N,) s since the log's tracking start (decode.NAME.t_start, log time)",
                   "q": "(N,2) rad", "dq": "(N,2) rad/s",
                   "qdd": "(N,2) rad/s^2", "tau": "(N,2) N m at the joint"},
        "filter": {**fc.describe(), "time_base": "/".join(sorted(chosen_bases))},
        "drive_train": drive_train.as_dict(),
        "source": _source_meta(manifest_path, logs_meta),
        "trajectories": entries,
        "skipped": skipped,
        "decode": decode_meta,
        "dataset_sha256": h.hexdigest(),
    }
    (out_dir / "dataset.json").write_text(json.dumps(meta, indent=2) + "\n")
    n_train = sum(e["samples"] for e in entries if e["split"] == "train")
    n_test = sum(e["samples"] for e in entries if e["split"] == "test")
    console.print(f"[bold]dataset[/] {len(entries)} trajectories, {n_train} train + {n_test} test samples "
                  f"at dt = {fc.dt:g} s -> {out_dir / 'dataset.json'}", highlight=False)
    return BuildResult(out_dir, meta, segs_out)


def _source_meta(manifest_path, logs_meta: list[dict]) -> dict:
    paths_ = [] if manifest_path is None else (
        list(manifest_path) if isinstance(manifest_path, (list, tuple)) else [manifest_path])
    paths_ = [Path(p) for p in paths_]
    if len(paths_) <= 1:
        m = paths_[0] if paths_ else None
        return {"manifest": str(m.resolve()) if m else None,
                "manifest_sha256": sha256_file(m) if m else None, "logs": logs_meta}
    return {"manifest": [str(p.resolve()) for p in paths_],
            "manifest_sha256": [sha256_file(p) for p in paths_], "logs": logs_meta}


def _is_manifest(path: Path) -> bool:
    return (path.is_dir() and (path / "collect.json").exists()) or (path.suffix == ".json")


def build_from_paths(paths: list[Path], test_logs: list[Path] | None = None, split: str = "train",
                     out_dir: Path | None = None, drive_train: DriveTrain | None = None,
                     fc: FilterConfig | None = None, console=None) -> BuildResult:
    """The `armloop dataset` front end: collect directories / collect.json
    files and explicit log files (split `split`, plus `test_logs` for the
    test split) into one dataset. The drive train comes from the manifest
    unless given; explicit logs need one (a manifest's or `drive_train`)."""
    sources: list[LogSource] = []
    manifests: list[Path] = []
    trains: list[DriveTrain] = []
    explicit: list[tuple[Path, str]] = []
    for p in paths:
        p = Path(p)
        if p.is_dir() and not (p / "collect.json").exists():
            raise DatasetError(f"{p}: a directory without collect.json (give a collect directory or log files)")
        if _is_manifest(p):
            srcs, train, _ = sources_from_collect(p)
            manifests.append(p / "collect.json" if p.is_dir() else p)
            trains.append(train)
            sources += srcs
        else:
            explicit.append((p, split))
    explicit += [(Path(p), "test") for p in (test_logs or [])]
    for p, _ in explicit:
        if not p.exists():
            raise DatasetError(f"{p}: no such log file")
    if drive_train is None:
        if not trains:
            raise DatasetError("explicit log files need the arm's drive train: --drive-train FILE.json or "
                               "--nodes A,B --gear A,B --direction A,B --zero-offset A,B")
        if any(t != trains[0] for t in trains[1:]):
            raise DatasetError("the collect manifests describe different drive trains; one dataset is one arm")
        drive_train = trains[0]
    for p, sp in explicit:
        sources.append(LogSource(path=p, log=str(p.resolve()), name=p.name.split(".")[0], split=sp))
    if out_dir is None:
        if len(manifests) != 1:
            raise DatasetError("--out is needed unless exactly one collect directory is given")
        out_dir = manifests[0].parent / "dataset"
    return build_dataset(sources, drive_train, out_dir, fc,
                         manifest_path=(manifests[0] if len(manifests) == 1 else manifests or None),
                         console=console)


def physics_report(segments: dict[str, "Segment | Trajectory"], params=None,
                   viscous=None, coulomb=None) -> dict:
    """Residual tau - (M qdd + C dq + G + Fv dq + Fc sign dq) per trajectory
    and overall, N m: RMSE, median |r|, and RMSE outside torque chatter."""
    from armloop.learn import twolink as tl

    kw = {}
    if params is not None:
        kw["p"] = params
    if viscous is not None:
        kw["viscous"] = viscous
    if coulomb is not None:
        kw["coulomb"] = coulomb
    rows, all_r, all_m, all_i = {}, [], [], []
    for name, seg in segments.items():
        r = seg.tau - tl.plant_torque(seg.q, seg.dq, seg.qdd, **kw)
        m = chatter_mask(seg.tau)
        irr = getattr(seg, "irregular", None)
        irr = np.zeros(len(r), dtype=bool) if irr is None else irr
        rows[name] = _residual_stats(r, m, irr)
        all_r.append(r)
        all_m.append(m)
        all_i.append(irr)
    total = (_residual_stats(np.concatenate(all_r), np.concatenate(all_m), np.concatenate(all_i))
             if all_r else None)
    return {"trajectories": rows, "all": total}


def _residual_stats(r: np.ndarray, chatter: np.ndarray, irregular: np.ndarray) -> dict:
    rms = lambda x: np.sqrt(np.mean(x ** 2, axis=0)).tolist() if x.size else None  # noqa: E731
    clean = ~chatter & ~irregular
    return {"samples": int(r.shape[0]), "rmse_nm": rms(r),
            "median_abs_nm": np.median(np.abs(r), axis=0).tolist(),
            "chatter_fraction": float(chatter.mean()),
            "irregular_timing_fraction": float(irregular.mean()),
            "rmse_outside_chatter_nm": rms(r[~chatter]),
            "clean_fraction": float(clean.mean()),
            "rmse_clean_nm": rms(r[clean])}


def print_physics_report(result: BuildResult, console=None) -> dict:
    from rich.table import Table

    from armloop.console import report_console

    console = console or report_console()
    rep = physics_report(result.segments)
    table = Table(title="tau - (M qdd + C dq + G + Fv dq + Fc sign dq), N m (nominal two-link + sim friction)")
    for col in ("trajectory", "samples", "RMSE j1/j2", "median |r|", "chatter", "irregular",
                "RMSE outside chatter", "RMSE clean (neither)"):
        table.add_column(col, justify="right")
    fmt = lambda v: "-" if v is None else "/".join(f"{x:.3f}" for x in v)  # noqa: E731
    for name, row in [*rep["trajectories"].items(), ("[bold]all[/]", rep["all"])]:
        table.add_row(name, str(row["samples"]), fmt(row["rmse_nm"]), fmt(row["median_abs_nm"]),
                      f"{100 * row['chatter_fraction']:.1f} %",
                      f"{100 * row['irregular_timing_fraction']:.1f} %",
                      fmt(row["rmse_outside_chatter_nm"]), fmt(row["rmse_clean_nm"]))
    console.print(table)
    return rep


# --------------------------------------------------------------------------- reading

@dataclass
class Trajectory:
    name: str
    t: np.ndarray      # (N,)
    q: np.ndarray      # (N, 2)
    dq: np.ndarray     # (N, 2)
    qdd: np.ndarray    # (N, 2)
    tau: np.ndarray    # (N, 2)
    split: str = "train"

    def features(self) -> np.ndarray:
        """(N, 6): q1, q2, dq1, dq2, qdd1, qdd2."""
        return np.concatenate([self.q, self.dq, self.qdd], axis=1)

    def targets(self) -> np.ndarray:
        """(N, 2): tau1, tau2."""
        return self.tau

    def __len__(self) -> int:
        return int(self.t.shape[0])


@dataclass
class Dataset:
    meta: dict
    train: list[Trajectory]
    test: list[Trajectory]
    path: Path | None = None


def load_dataset(path, verify: bool = True) -> Dataset:
    """Reads OUT/dataset.json (or the directory holding it) and its npz
    files. verify: check dataset_sha256 against the files."""
    path = Path(path)
    meta_path = path / "dataset.json" if path.is_dir() else path
    try:
        meta = json.loads(meta_path.read_text())
    except FileNotFoundError:
        raise DatasetError(f"{meta_path}: no dataset there (armloop dataset writes it)") from None
    except (OSError, ValueError) as e:
        raise DatasetError(f"{meta_path}: unreadable dataset.json ({e})") from None
    root = meta_path.parent
    h = hashlib.sha256()
    train, test = [], []
    for e in meta.get("trajectories", []):
        f = root / e.get("file", f"{e['name']}.npz")
        try:
            blob = f.read_bytes()
        except OSError as err:
            raise DatasetError(f"{f}: cannot read ({err})") from None
        h.update(blob)
        with np.load(io.BytesIO(blob), allow_pickle=False) as z:
            arrays = {k: np.asarray(z[k], dtype=np.float64) for k in ARRAYS}
        traj = Trajectory(name=e["name"], split=e["split"], **arrays)
        if len(traj) != e["samples"]:
            raise DatasetError(f"{f}: {len(traj)} samples, dataset.json says {e['samples']}")
        (train if e["split"] == "train" else test).append(traj)
    if verify and meta.get("dataset_sha256") and h.hexdigest() != meta["dataset_sha256"]:
        raise DatasetError(f"{meta_path}: the npz files do not match dataset_sha256 (changed since written)")
    return Dataset(meta=meta, train=train, test=test, path=root)
