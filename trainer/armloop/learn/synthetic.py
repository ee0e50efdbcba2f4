"""Synthetic inverse-dynamics data sets, for tests and for sizing the trainer.

Each trajectory is the firmware's `sines:SEED` reference (a port of
SinesTrajectory: splitmix64 draws, three sinusoids per joint between 0.1 and
0.5 Hz, excursions 0.6 / 0.8 rad, a 1 s quintic fade-in from rest at the
start pose) taken as the arm's motion, and the torque is what the simulated
arm needs for exactly that motion:

    tau = M(q) qdd + C(q, dq) dq + G(q) + Fv dq + Fc sign(dq)

(armloop.learn.twolink). No closed loop, no noise: the learnable ground truth.
The collected data sets (armloop.learn.collect) come from the real loop.

In memory as an armloop.learn.dataset.Dataset, or written in its format
(DIR/dataset.json and one DIR/<name>.npz per trajectory with float64 t (N,),
q, dq, qdd, tau (N, 2)) for armloop.learn.dataset.load_dataset.
"""

from __future__ import annotations

import hashlib
import io
import json
import math
import zipfile
from pathlib import Path

import numpy as np

from armloop.learn import twolink
from armloop.learn.dataset import Dataset, Trajectory

FEATURES = ["q1", "q2", "dq1", "dq2", "qdd1", "qdd2"]
TARGETS = ["tau1", "tau2"]
_MASK64 = (1 << 64) - 1
Q0 = (-math.pi / 2.0, 0.0)  # rad, the sim's start pose (--q0), where `armloop run` anchors sines:SEED


class SplitMix64:
    """armloop::SplitMix64 bit for bit (firmware/core/include/armloop/core/splitmix64.hpp)."""

    def __init__(self, seed: int) -> None:
        self.state = seed & _MASK64

    def next(self) -> int:
        self.state = (self.state + 0x9E3779B97F4A7C15) & _MASK64
        z = self.state
        z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & _MASK64
        z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & _MASK64
        return z ^ (z >> 31)

    def next_unit(self) -> float:
        return float(self.next() >> 11) * 2.0**-53

    def next_in(self, lo: float, hi: float) -> float:
        return lo + (hi - lo) * self.next_unit()


def sines_reference(seed: int, t: np.ndarray, anchor=Q0, terms: int = 3,
                    min_freq_hz: float = 0.1, max_freq_hz: float = 0.5,
                    amplitude_rad=(0.6, 0.8), ramp_s: float = 1.0):
    """q, dq, qdd (N, 2) of `sines:SEED` at times t (the firmware's SinesTrajectory<2>)."""
    rng = SplitMix64(seed)
    t = np.asarray(t, dtype=np.float64)
    s = np.clip(t / ramp_s, 0.0, 1.0)
    inside = (t < ramp_s).astype(np.float64)
    w = s**3 * (10.0 - 15.0 * s + 6.0 * s * s)
    dw = inside * 30.0 * s * s * (1.0 - s) ** 2 / ramp_s
    ddw = inside * 60.0 * s * (1.0 - s) * (1.0 - 2.0 * s) / ramp_s**2
    q, dq, qdd = (np.empty((t.size, 2)) for _ in range(3))
    for j in range(2):
        draws = []
        for _ in range(terms):
            omega = 2.0 * math.pi * rng.next_in(min_freq_hz, max_freq_hz)
            phase = rng.next_in(0.0, 2.0 * math.pi)
            weight = rng.next_in(0.5, 1.0)
            draws.append((weight, omega, phase))
        weight_sum = sum(d[0] for d in draws)
        offset = sum(d[0] * math.sin(d[2]) for d in draws)
        scale = amplitude_rad[j] / (weight_sum + abs(offset))
        f = np.zeros_like(t)
        df = np.zeros_like(t)
        ddf = np.zeros_like(t)
        for weight, omega, phase in draws:
            a = weight * scale
            angle = omega * t + phase
            f += a * (np.sin(angle) - math.sin(phase))
            df += a * omega * np.cos(angle)
            ddf -= a * omega * omega * np.sin(angle)
        q[:, j] = anchor[j] + w * f
        dq[:, j] = dw * f + w * df
        qdd[:, j] = ddw * f + 2.0 * dw * df + w * ddf
    return q, dq, qdd


def sines_trajectory(seed: int, duration_s: float = 10.0, dt: float = 0.001, split: str = "train",
                     viscous=twolink.SIM_FRICTION_VISCOUS, coulomb=twolink.SIM_FRICTION_COULOMB) -> Trajectory:
    n = int(round(duration_s / dt))
    t = np.arange(n, dtype=np.float64) * dt
    q, dq, qdd = sines_reference(seed, t)
    tau = twolink.plant_torque(q, dq, qdd, viscous=viscous, coulomb=coulomb)
    return Trajectory(name=f"sines_{seed}", t=t, q=q, dq=dq, qdd=qdd, tau=tau, split=split)


def make_dataset(n_train: int = 27, n_test: int = 3, duration_s: float = 10.0, dt: float = 0.001,
                 train_seed0: int = 1001, test_seed0: int = 1) -> Dataset:
    """In memory. Test seeds default to 1..3, the demo's trajectories; train seeds from 1001."""
    train = [sines_trajectory(train_seed0 + i, duration_s, dt, "train") for i in range(n_train)]
    test = [sines_trajectory(test_seed0 + i, duration_s, dt, "test") for i in range(n_test)]
    entries, h = [], hashlib.sha256()
    for tr in train + test:
        blob = npz_bytes(tr)
        h.update(blob)
        entries.append({"name": tr.name, "split": tr.split, "samples": len(tr), "file": f"{tr.name}.npz",
                        "npz_sha256": hashlib.sha256(blob).hexdigest(), "duration_s": len(tr) * dt})
    meta = {"format": "armloop-dataset-1", "dt": dt, "features": FEATURES, "targets": TARGETS,
            "source": "synthetic",
            "generator": "armloop.learn.synthetic (sines:SEED, exact rigid body + sim friction, no loop)",
            "trajectories": entries, "dataset_sha256": h.hexdigest()}
    return Dataset(meta=meta, train=train, test=test)


def npz_bytes(tr: Trajectory) -> bytes:
    """The trajectory's .npz with fixed zip metadata (same arrays, same bytes), so
    dataset_sha256 (sha256 over the npz files in dataset.json order, as
    armloop.learn.dataset.load_dataset verifies it) is a content hash."""
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", compression=zipfile.ZIP_STORED) as zf:
        for key in ("t", "q", "dq", "qdd", "tau"):
            info = zipfile.ZipInfo(f"{key}.npy", date_time=(1980, 1, 1, 0, 0, 0))
            info.external_attr = 0o644 << 16
            payload = io.BytesIO()
            np.lib.format.write_array(payload, np.ascontiguousarray(getattr(tr, key), dtype=np.float64),
                                      allow_pickle=False)
            zf.writestr(info, payload.getvalue())
    return buf.getvalue()


def write_dataset(ds: Dataset, out_dir: Path) -> Path:
    """DIR/dataset.json + DIR/<name>.npz, readable by armloop.learn.dataset.load_dataset."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    for tr in ds.train + ds.test:
        (out_dir / f"{tr.name}.npz").write_bytes(npz_bytes(tr))
    (out_dir / "dataset.json").write_text(json.dumps(ds.meta, indent=2) + "\n")
    return out_dir


def write_synthetic_dataset(out_dir: Path, **kwargs) -> Path:
    return write_dataset(make_dataset(**kwargs), out_dir)
