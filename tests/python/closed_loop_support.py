"""Helpers for the closed-loop tests: runs on private ports, trace access."""

from __future__ import annotations

import itertools
import os
import threading
from contextlib import contextmanager
from pathlib import Path

import numpy as np

from armloop.closed_loop import RunConfig, run_closed_loop
from armloop.metrics import load_csv

FAULT_ENCODER_STALE = 1
FAULT_HEARTBEAT_LOST = 2
FAULT_DRIVE_ERROR = 4
FAULT_DRIVE_NOT_ARMED = 8
FAULT_NONFINITE_STATE = 16
FAULT_NONFINITE_OUTPUT = 32
FAULT_ESTOP = 64
MODE_TRACK = 2
MODE_FAULT = 3
AXIS_IDLE = 1
AXIS_CLOSED_LOOP = 8
ODRIVE_ERROR_DRV_FAULT = 0x20
ODRIVE_ERROR_WATCHDOG = 0x01000000
ODRIVE_ERROR_ESTOP = 0x02000000

# The paper's ASMC numbers (Patel et al., Table 2, average RMSE in degrees).
PAPER_ASMC_AVG_RMSE_DEG = 0.0514
PAPER_ASMC_AVG_RMSE_WITH_DISTURBANCE_DEG = 0.0557

_port_counter = itertools.count()

# The CAN bus the closed-loop tests run over: udp (the default, here and in
# CI) or socketcan, which tests/hil/run_vcan.sh selects for a vcan0 it made.
TEST_BUS = os.environ.get("ARMLOOP_TEST_BUS", "udp")
TEST_CAN_INTERFACE = os.environ.get("ARMLOOP_TEST_CAN_INTERFACE", "vcan0")
if TEST_BUS not in ("udp", "socketcan"):
    raise ValueError(f"ARMLOOP_TEST_BUS must be udp or socketcan, got {TEST_BUS!r}")


def private_ports() -> tuple[int, int]:
    """A fresh (CAN port, LCM port) pair per run, so no two runs of a test
    session can ever hear each other."""
    base = 30000 + (os.getpid() % 500) * 40 + 2 * (next(_port_counter) % 20)
    return base, base + 1


def make_config(tmp_path: Path, name: str, **kwargs) -> RunConfig:
    can_port, lcm_port = private_ports()
    kwargs.setdefault("can_port", can_port)
    kwargs.setdefault("lcm_port", lcm_port)
    kwargs.setdefault("bus", TEST_BUS)
    kwargs.setdefault("can_interface", TEST_CAN_INTERFACE)
    return RunConfig(out_dir=tmp_path / name, **kwargs)


def run(tmp_path: Path, name: str, **kwargs):
    return run_closed_loop(make_config(tmp_path, name, **kwargs))


def _out_dir(result_or_dir) -> Path:
    return result_or_dir if isinstance(result_or_dir, Path) else result_or_dir.out_dir


def trace(result_or_dir) -> np.ndarray:
    """The firmware's per-tick trace of a run (a RunResult or its out dir)."""
    return load_csv(_out_dir(result_or_dir) / "trace.csv")


def truth(result_or_dir) -> np.ndarray:
    """The sim's per-step ground truth of a run (a RunResult or its out dir)."""
    return load_csv(_out_dir(result_or_dir) / "sim_truth.csv")


def assert_tracks_sines1_within_the_papers_error(res) -> np.ndarray:
    """The bounds a default-length `trajectory="sines:1"` ASMC run must meet,
    wherever the firmware runs (natively, under qemu); returns its trace."""
    m = res.metrics
    assert m["ticks"] == 10000
    assert m["faults"] == 0
    assert m["telemetry_dropped"] == 0
    assert m["avg_rmse_deg"] < PAPER_ASMC_AVG_RMSE_DEG, m["rmse_deg"]
    # The sim's truth agrees with what the firmware measured through the drives.
    assert np.allclose(m["rmse_true_deg"], m["rmse_deg"], rtol=0.05, atol=1e-4)
    t = trace(res)
    assert np.all(np.isfinite(torques(t)))
    assert np.all(np.abs(t["tau1"]) <= 350.0) and np.all(np.abs(t["tau2"]) <= 150.0)
    return t


def first_tick_with(trace_rows: np.ndarray, fault_bit: int) -> int | None:
    hits = np.nonzero(trace_rows["faults"].astype(int) & fault_bit)[0]
    return int(hits[0]) if hits.size else None


def torques(trace_rows: np.ndarray) -> np.ndarray:
    return np.stack([trace_rows["tau1"], trace_rows["tau2"]], axis=1)


@contextmanager
def lcm_listening(url: str, handlers: dict):
    """An lcm.LCM on `url` with {channel: handler(channel, data)} subscribed,
    serviced by a background thread for the duration of the block."""
    import lcm

    lc = lcm.LCM(url)
    for channel, handler in handlers.items():
        lc.subscribe(channel, handler)
    done = threading.Event()

    def pump():
        while not done.is_set():
            lc.handle_timeout(20)

    thread = threading.Thread(target=pump, daemon=True)
    thread.start()
    try:
        yield lc
    finally:
        done.set()
        thread.join()
