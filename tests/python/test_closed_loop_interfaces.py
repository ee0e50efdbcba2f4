"""What users and their tools see of a running closed loop: the CAN bus
through python-can and the project DBC, LCM through the generated bindings,
CSV trajectories, and clear errors for bad input."""

from __future__ import annotations

import csv
import math
import subprocess

import can
import numpy as np
import pytest

from armloop import can_protocol, paths
from armloop.closed_loop import ClosedLoop, firmware_command, lcm_url
from armloop.socketcan import unavailable_reason as socketcan_unavailable_reason
from closed_loop_support import lcm_listening, make_config, run, trace

pytestmark = pytest.mark.usefixtures("multicast", "build_dir")


def test_python_can_logger_records_the_bus_and_the_dbc_decodes_it(tmp_path, udp_bus):
    """A realtime run watched by python-can's udp_multicast interface and
    can.Logger, as `python -m can.logger -i udp_multicast` would."""
    cfg = make_config(tmp_path, "canlog", trajectory="sines:1", duration_s=1.5, clock="realtime")
    log_path = tmp_path / "bus.log"
    with can_protocol.recording_udp_bus(cfg.can_port, log_path):
        with ClosedLoop(cfg) as loop:
            assert loop.wait() == (0, 0)

    counts: dict[tuple[int, str], int] = {}
    torques = []
    for msg in can.LogReader(str(log_path)):
        node, name, signals = can_protocol.decode(msg)
        counts[(node, name)] = counts.get((node, name), 0) + 1
        if name == "Set_Input_Torque" and node == 0:
            torques.append(signals["Input_Torque"])
    for node in cfg.nodes:
        assert counts.get((node, "Get_Encoder_Estimates"), 0) > 1000
        assert counts.get((node, "Set_Input_Torque"), 0) > 1000
        assert counts.get((node, "Heartbeat"), 0) >= 10
        assert counts.get((node, "Set_Axis_State"), 0) >= 1
    # Motor torque on the wire = joint torque / gear ratio (joint 1: +1 direction).
    t = trace(cfg.out_dir)
    assert max(abs(x) for x in torques) == pytest.approx(
        np.max(np.abs(t["tau1"])) / cfg.gear[0], rel=0.05)


def test_lcm_status_and_sim_truth_decode_with_the_generated_types(tmp_path, lcm_types):
    cfg = make_config(tmp_path, "lcm", trajectory="sines:1", duration_s=2.0, clock="realtime")
    statuses, truths = [], []
    handlers = {
        "ARMLOOP_STATUS": lambda _c, d: statuses.append(lcm_types.arm_status_t.decode(d)),
        "ARMLOOP_SIM_TRUTH": lambda _c, d: truths.append(lcm_types.sim_truth_t.decode(d)),
    }
    with lcm_listening(lcm_url(cfg.lcm_port), handlers):
        with ClosedLoop(cfg) as loop:
            assert loop.wait() == (0, 0)
    # 2 s at 1 kHz, status every 10th tick, truth every 10th step.
    assert len(statuses) > 150 and len(truths) > 150
    s = statuses[len(statuses) // 2]
    assert s.num_joints == 2 and len(s.q) == 2 and s.mode == s.MODE_TRACK and s.faults == 0
    assert all(abs(a - b) < 0.01 for a, b in zip(s.q, s.q_desired))
    assert s.utime > 1.6e15  # microseconds since the epoch
    tr = truths[len(truths) // 2]
    assert list(tr.axis_state) == [8, 8] and list(tr.axis_error) == [0, 0]


def test_a_csv_trajectory_is_followed(tmp_path):
    path = tmp_path / "circle.csv"
    q0 = (-math.pi / 2, 0.3)
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["t", "q1", "q2", "dq1", "dq2", "ddq1", "ddq2"])
        for k in range(0, 301):
            t = k * 0.01
            s = 0.5 * (1 - math.cos(math.pi * t / 3.0))   # 0 -> 1 in 3 s, at rest at both ends
            ds = 0.5 * math.pi / 3.0 * math.sin(math.pi * t / 3.0)
            dds = 0.5 * (math.pi / 3.0) ** 2 * math.cos(math.pi * t / 3.0)
            w.writerow([t, q0[0] + 0.4 * s, q0[1] - 0.5 * s, 0.4 * ds, -0.5 * ds, 0.4 * dds, -0.5 * dds])
    res = run(tmp_path, "csv", trajectory=str(path), duration_s=3.0)
    m = res.metrics
    assert m["faults"] == 0
    assert m["avg_rmse_deg"] < 0.05
    t = trace(res)
    assert t["qd1"][-1] == pytest.approx(q0[0] + 0.4, abs=1e-3)


def test_a_bad_trajectory_file_is_a_clear_error(tmp_path):
    bad = tmp_path / "bad.csv"
    bad.write_text("t,q1,q2,dq1,dq2,ddq1,ddq2\n0,0,0,0,0,0,0\n0.01,0,zero,0,0,0,0\n")
    cfg = make_config(tmp_path, "badcsv", trajectory=str(bad), duration_s=1.0)
    with ClosedLoop(cfg) as loop:
        fw_rc, _ = loop.wait()
    log = (cfg.out_dir / "firmware.log").read_text()
    assert fw_rc != 0
    assert "bad.csv:3:" in log and "not a number" in log   # file:line:column: what


def test_a_missing_trajectory_file_is_a_clear_error(tmp_path):
    cfg = make_config(tmp_path, "nocsv", trajectory=str(tmp_path / "missing.csv"), duration_s=1.0)
    out = subprocess.run(firmware_command(cfg) + ["--arm-timeout", "0.2"], capture_output=True, text=True)
    assert out.returncode != 0
    assert "missing.csv" in out.stderr


def test_unknown_flags_are_rejected_by_both_binaries():
    for name in ("armloop_firmware", "armloop_sim"):
        out = subprocess.run([str(paths.binary(name)), "--no-such-flag", "1"], capture_output=True, text=True)
        assert out.returncode == 2, (name, out.stderr)
        assert "no-such-flag" in out.stderr


def test_closed_loop_over_socketcan_where_vcan_exists(tmp_path):
    reason = socketcan_unavailable_reason("vcan0")
    if reason:
        pytest.skip(f"SocketCAN closed loop needs vcan0: {reason}")
    res = run(tmp_path, "socketcan", trajectory="sines:1", duration_s=5.0, bus="socketcan")
    assert res.metrics["faults"] == 0
    assert res.metrics["avg_rmse_deg"] < 0.0514
