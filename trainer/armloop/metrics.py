"""Metrics of a closed-loop run, from what the two processes wrote.

Tracking error is e = q - q_desired as the firmware saw it (measured q from
the drives' float32 encoder estimates; the quantisation is ~1e-7 rad, far
below the errors of interest). In lockstep the sim's ground truth is aligned
tick by tick through the Sim_Sync step and reported beside it.

Paper conventions (Patel et al., Table 2): RMSE per joint in degrees over the
whole run; "average RMSE" is the mean of the joint RMSEs.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

JOINTS = 2
MODE_TRACK = 2


def load_csv(path: Path) -> np.ndarray:
    """A CSV with a header row as a numpy structured array."""
    data = np.genfromtxt(path, delimiter=",", names=True, dtype=float)
    return np.atleast_1d(data)


def _percentiles(values: np.ndarray) -> dict:
    if values.size == 0:
        return {"p50": None, "p99": None, "max": None}
    return {
        "p50": float(np.percentile(values, 50)),
        "p99": float(np.percentile(values, 99)),
        "max": float(np.max(values)),
    }


def tracking_errors_deg(trace: np.ndarray) -> np.ndarray:
    """(ticks, joints) tracking error in degrees."""
    return np.degrees(
        np.stack([trace[f"q{j}"] - trace[f"qd{j}"] for j in range(1, JOINTS + 1)], axis=1)
    )


def recovery_time_s(t: np.ndarray, err: np.ndarray, t_dist: float, hold_s: float = 0.1) -> float | None:
    """Time from t_dist until |err| is back within 2x the pre-disturbance
    error (the largest |err| of the whole run before t_dist) and then stays
    there for `hold_s`. None when that never happens within the run."""
    before = t < t_dist
    after = np.nonzero(t >= t_dist)[0]
    if not before.any() or after.size == 0:
        return None
    bound = 2.0 * float(np.max(np.abs(err[before])))
    inside = np.abs(err) <= bound
    dt = float(np.median(np.diff(t))) if len(t) > 1 else 0.0
    hold = max(1, int(round(hold_s / dt))) if dt > 0 else 1
    peak = after[int(np.argmax(np.abs(err[after])))]
    for i in range(peak, len(t) - hold + 1):
        if inside[i : i + hold].all():
            return float(t[i] - t_dist)
    return None


def bus_load(firmware_stats: dict, sim_stats: dict, seconds: float) -> dict:
    """Fraction of a 1 Mbit/s bus used by every frame either side sent.
    Nominal classic-CAN frame length with an 11-bit id: 47 + 8*dlc bits
    (SOF..EOF plus interframe space); worst-case bit stuffing adds
    floor((34 + 8*dlc - 1)/4) bits per frame, approximated here as
    (33 + 8*dlc)/4 averaged over frames."""
    frames = bytes_ = 0
    for bus in (firmware_stats.get("bus", {}), sim_stats.get("bus", {})):
        frames += int(bus.get("tx_frames", 0))
        bytes_ += int(bus.get("tx_data_bytes", 0))
    nominal_bits = 47 * frames + 8 * bytes_
    stuffing_bits = (33 * frames + 8 * bytes_) / 4.0
    rate = 1e6 * seconds if seconds > 0 else float("nan")
    return {
        "frames": frames,
        "frames_per_s": frames / seconds if seconds > 0 else None,
        "nominal": nominal_bits / rate,
        "worst_case_stuffing": (nominal_bits + stuffing_bits) / rate,
    }


def _has(trace: np.ndarray, column: str) -> bool:
    return trace.dtype.names is not None and column in trace.dtype.names


def _nn_step_us(trace: np.ndarray) -> np.ndarray:
    """Per-tick NN step time of the ticks on which a net ran (nn_us > 0)."""
    if not _has(trace, "nn_us"):
        return np.array([])
    nn = trace["nn_us"]
    return nn[nn > 0]


def compute_run_metrics(out_dir: Path, cfg) -> dict:
    trace = load_csv(out_dir / "trace.csv")
    fw_stats = json.loads((out_dir / "firmware_stats.json").read_text())
    sim_stats_path = out_dir / "sim_stats.json"
    sim_stats = json.loads(sim_stats_path.read_text()) if sim_stats_path.exists() else {}

    t = trace["t"]
    err = tracking_errors_deg(trace)
    tracking = trace["mode"] == MODE_TRACK
    e = err[tracking] if tracking.any() else err
    rmse = np.sqrt(np.mean(e**2, axis=0))
    seconds = len(trace) / cfg.rate_hz
    bus = bus_load(fw_stats, sim_stats, seconds)

    m: dict = {
        "controller": cfg.controller,
        "precision": getattr(cfg, "precision", "f32"),
        "nn_input": getattr(cfg, "nn_input", "measured"),
        "trajectory": cfg.trajectory,
        "disturbance_time_s": cfg.disturbance_time_s,
        "clock": cfg.clock,
        "bus": cfg.bus,
        "rate_hz": cfg.rate_hz,
        "ticks": int(len(trace)),
        "ticks_tracking": int(tracking.sum()),
        "rmse_deg": [float(v) for v in rmse],
        "avg_rmse_deg": float(np.mean(rmse)),
        "max_abs_error_deg": float(np.max(np.abs(e))),
        "max_abs_error_deg_per_joint": [float(v) for v in np.max(np.abs(e), axis=0)],
        "peak_error_after_disturbance_deg": None,
        "recovery_time_s": None,
        "deadline_misses": int(fw_stats.get("deadline_misses", 0)),
        "tick_compute_us": _percentiles(trace["compute_us"]),
        "tick_sections_us": {
            name: _percentiles(trace[f"{name}_us"]) for name in ("rx", "control", "tx")
        },
        # The learned net's step (inside "control"), over the ticks it ran.
        "nn_step_us": _percentiles(_nn_step_us(trace)),
        "nn_fallback_ticks": int(np.count_nonzero(trace["nn_fallback"])) if _has(trace, "nn_fallback") else 0,
        "warnings": int(fw_stats.get("warnings", 0)),
        "bus_load": bus["nominal"],
        "bus_frames": bus,
        "realtime_factor": fw_stats.get("realtime_factor"),
        "faults": int(fw_stats.get("faults", 0)),
        "max_abs_tau_nm": [float(np.max(np.abs(trace[f"tau{j}"]))) for j in range(1, JOINTS + 1)],
        "saturated_ticks": int(np.count_nonzero(trace["saturated"])),
        "rx_bad_frames": int(trace["rx_bad"][-1]) if len(trace) else 0,
        "telemetry_dropped": int(fw_stats.get("telemetry_dropped", 0)),
        "firmware_stats": fw_stats,
        "sim_stats": sim_stats,
    }
    if cfg.disturbance_time_s is not None:
        after = t >= cfg.disturbance_time_s
        if after.any():
            m["peak_error_after_disturbance_deg"] = [
                float(v) for v in np.max(np.abs(err[after]), axis=0)
            ]
            m["recovery_time_s"] = [
                recovery_time_s(t, err[:, j], cfg.disturbance_time_s) for j in range(JOINTS)
            ]
    truth_path = out_dir / "sim_truth.csv"
    if cfg.clock == "lockstep" and truth_path.exists():
        m["rmse_true_deg"] = _true_rmse(trace, load_csv(truth_path), tracking)
    return m


def _true_rmse(trace: np.ndarray, truth: np.ndarray, tracking: np.ndarray) -> list[float] | None:
    """RMSE of the sim's true q against q_desired, aligned by Sim_Sync step."""
    if truth.size == 0:
        return None
    by_step = {int(s): i for i, s in enumerate(truth["step"])}
    rows = [by_step.get(int(s)) for s in trace["sync_step"]]
    keep = np.array([r is not None for r in rows]) & tracking
    if not keep.any():
        return None
    idx = np.array([r for r, k in zip(rows, keep) if k], dtype=int)
    out = []
    for j in range(1, JOINTS + 1):
        e = np.degrees(truth[f"q{j}"][idx] - trace[f"qd{j}"][keep])
        out.append(float(math.sqrt(np.mean(e**2))))
    return out
