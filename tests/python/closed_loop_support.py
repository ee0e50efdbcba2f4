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

_port_counter = itertools.count()


def private_ports() -> tuple[int, int]:
    """A fresh (CAN port, LCM port) pair per run, so no two runs of a test
    session can ever hear each other."""
    base = 30000 + (os.getpid() % 500) * 40 + 2 * (next(_port_counter) % 20)
    return base, base + 1


def make_config(tmp_path: Path, name: str, **kwargs) -> RunConfig:
    can_port, lcm_port = private_ports()
    kwargs.setdefault("can_port", can_port)
    kwargs.setdefault("lcm_port", lcm_port)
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
