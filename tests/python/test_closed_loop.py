"""The closed loop on real parts: the compiled firmware controls the ODE arm
over the UDP CAN bus (python-can's udp_multicast wire format), with LCM for
operators, inside the private network namespace `./armloop test` creates.

Each test injects one problem through the real bus (or LCM) and checks what
the firmware did about it, from its per-tick trace and the sim's truth.
"""

from __future__ import annotations

import json
import os
import signal
import socket
import time

import numpy as np
import pytest

from armloop.closed_loop import ClosedLoop, lcm_url
from armloop.metrics import compute_run_metrics
from closed_loop_support import (
    AXIS_IDLE,
    FAULT_DRIVE_ERROR,
    FAULT_ENCODER_STALE,
    FAULT_ESTOP,
    FAULT_HEARTBEAT_LOST,
    FAULT_NONFINITE_STATE,
    MODE_FAULT,
    ODRIVE_ERROR_DRV_FAULT,
    ODRIVE_ERROR_ESTOP,
    ODRIVE_ERROR_WATCHDOG,
    PAPER_ASMC_AVG_RMSE_DEG,
    PAPER_ASMC_AVG_RMSE_WITH_DISTURBANCE_DEG,
    assert_tracks_sines1_within_the_papers_error,
    first_tick_with,
    lcm_listening,
    make_config,
    run,
    torques,
    trace,
    truth,
)

pytestmark = pytest.mark.usefixtures("multicast", "build_dir")


def test_tracks_a_smooth_trajectory_within_the_papers_error(tmp_path):
    assert_tracks_sines1_within_the_papers_error(run(tmp_path, "track", trajectory="sines:1"))


def test_rejects_the_papers_step_disturbance(tmp_path):
    res = run(tmp_path, "dist", trajectory="sines:2", disturbance_time_s=7.0)
    m = res.metrics
    assert m["faults"] == 0
    assert m["avg_rmse_deg"] < PAPER_ASMC_AVG_RMSE_WITH_DISTURBANCE_DEG, m["rmse_deg"]
    # The paper's ASMC peaks at 2.5 deg and is back on track within ~0.1 s.
    assert max(m["peak_error_after_disturbance_deg"]) < 2.5
    assert all(r is not None and r < 0.5 for r in m["recovery_time_s"]), m["recovery_time_s"]
    t = trace(res)
    after = t["t"] > 7.5
    # The integral term now carries the disturbance: mean torque shifted by ~d.
    assert np.mean(t["tau1"][after]) > 150.0


def test_silenced_drive_latches_stale_encoder_and_zeroes_torque(tmp_path):
    res = run(tmp_path, "silence", trajectory="sines:1", duration_s=5.0, inject=["silence@3.0:1"])
    t = trace(res)
    silenced_tick = 3000
    latched = first_tick_with(t, FAULT_ENCODER_STALE)
    assert latched is not None
    # Stale after more than 3 ticks without an estimate: latched a few ticks after silence.
    assert silenced_tick <= latched <= silenced_tick + 5, latched
    assert np.all(torques(t)[latched:] == 0.0)
    assert np.all(t["mode"][latched:] == MODE_FAULT)
    assert np.all(t["faults"][latched:].astype(int) & FAULT_ENCODER_STALE)
    # The drive's heartbeat stops too: lost after the 0.25 s heartbeat timeout
    # (counted from its last heartbeat, at most 0.1 s before the silence).
    lost = first_tick_with(t, FAULT_HEARTBEAT_LOST)
    assert lost is not None and silenced_tick + 150 <= lost <= silenced_tick + 252, lost
    # The arm got no torque from the step after the fault on.
    truth_rows = truth(res)
    after = truth_rows["step"] > latched + 1
    assert np.all(truth_rows["tau1"][after] == 0.0) and np.all(truth_rows["tau2"][after] == 0.0)


def test_estop_over_lcm_sends_can_estop_to_every_drive(tmp_path, lcm_types):
    cfg = make_config(tmp_path, "estop", trajectory="sines:1", duration_s=6.0)
    pressed_at_tick = []
    lc_box = []

    def on_status(_channel, data):
        status = lcm_types.arm_status_t.decode(data)
        if status.tick >= 2000 and not pressed_at_tick:
            msg = lcm_types.estop_t()
            msg.utime = int(time.time() * 1e6)
            msg.source = "pytest"
            msg.reason = "testing e-stop"
            lc_box[0].publish("ARMLOOP_ESTOP", msg.encode())
            pressed_at_tick.append(status.tick)

    with lcm_listening(lcm_url(cfg.lcm_port), {"ARMLOOP_STATUS": on_status}) as lc:
        lc_box.append(lc)
        with ClosedLoop(cfg) as loop:
            fw_rc, sim_rc = loop.wait()
    assert (fw_rc, sim_rc) == (0, 0)
    assert pressed_at_tick, "never saw ARMLOOP_STATUS to press e-stop on"
    m = compute_run_metrics(cfg.out_dir, cfg)
    t = trace(cfg.out_dir)
    latched = first_tick_with(t, FAULT_ESTOP)
    assert latched is not None and latched >= pressed_at_tick[0]
    assert np.all(torques(t)[latched:] == 0.0)
    truth_rows = truth(cfg.out_dir)
    after = truth_rows["step"] > latched + 2
    for j in (1, 2):
        assert np.all(truth_rows[f"state{j}"][after] == AXIS_IDLE)
        assert np.all(truth_rows[f"err{j}"][after].astype(int) & ODRIVE_ERROR_ESTOP)
    assert m["firmware_stats"]["lcm"]["estops"] >= 1


def test_one_nan_encoder_frame_is_rejected_and_tracking_goes_on(tmp_path):
    res = run(tmp_path, "nan1", trajectory="sines:3", duration_s=6.0, inject=["nan@4.0:0"])
    m = res.metrics
    assert m["faults"] == 0
    assert m["firmware_stats"]["drives"]["rejected_nonfinite"] == 1
    assert np.all(np.isfinite(torques(trace(res))))
    assert m["avg_rmse_deg"] < PAPER_ASMC_AVG_RMSE_DEG


def test_persistent_nan_latches_a_fault_and_never_reaches_the_bus(tmp_path):
    res = run(tmp_path, "nan20", trajectory="sines:3", duration_s=6.0, inject=["nan@4.0:0:20"])
    t = trace(res)
    latched = first_tick_with(t, FAULT_ENCODER_STALE | FAULT_NONFINITE_STATE)
    assert latched is not None and 4000 <= latched <= 4006, latched
    assert np.all(np.isfinite(torques(t)))
    assert np.all(torques(t)[latched:] == 0.0)


def test_drive_error_in_heartbeat_latches_drive_error(tmp_path):
    res = run(tmp_path, "axiserr", trajectory="sines:1", duration_s=6.0, inject=["axis-error@4.0:0"])
    t = trace(res)
    latched = first_tick_with(t, FAULT_DRIVE_ERROR)
    # The error shows in the next heartbeat (10 Hz): within 100 ms + a tick.
    assert latched is not None and 4000 <= latched <= 4101, latched
    assert np.all(torques(t)[latched:] == 0.0)
    truth_rows = truth(res)
    assert np.any(truth_rows["err1"].astype(int) & ODRIVE_ERROR_DRV_FAULT)
    # The firmware asked the drive for details (RTR Get_Error) and got them.
    detail = res.metrics["firmware_stats"]["drive_errors"][0]
    assert detail["active_errors"] & ODRIVE_ERROR_DRV_FAULT
    assert detail["heartbeat_axis_error"] & ODRIVE_ERROR_DRV_FAULT


def test_malformed_frames_and_garbage_are_counted_and_ignored(tmp_path, lcm_types, udp_bus):
    cfg = make_config(tmp_path, "garbage", trajectory="sines:2", duration_s=6.0, inject=["malformed@2.0"])
    garbage = [b"", b"\x00", b"\xff" * 40, b"\x81\xa4data\xc4\x10" + b"x" * 3, os.urandom(64)]
    sent = 0
    with ClosedLoop(cfg) as loop:
        sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        sock.setsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_TTL, 0)
        sock.setsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_IF, socket.inet_aton("127.0.0.1"))
        import lcm

        lc = lcm.LCM(lcm_url(cfg.lcm_port))
        deadline = time.monotonic() + 3.0
        while loop.firmware.poll() is None and time.monotonic() < deadline:
            for g in garbage:
                sock.sendto(g, ("239.74.163.2", cfg.can_port))
                sent += 1
            lc.publish("ARMLOOP_COMMAND", b"not an operator command")
            time.sleep(0.01)
        fw_rc, sim_rc = loop.wait()
    assert (fw_rc, sim_rc) == (0, 0)
    assert sent > 0
    m = compute_run_metrics(cfg.out_dir, cfg)
    fw = m["firmware_stats"]
    assert m["faults"] == 0
    assert m["ticks"] == 6000
    assert fw["drives"]["bad_frames"] >= 2          # wrong-DLC encoder and heartbeat frames
    # extended id and unknown command: dropped by the bus filter or ignored by the decoder
    assert fw["drives"]["ignored_frames"] + fw["bus"]["rx_filtered"] >= 2
    assert fw["bus"]["rx_malformed"] >= 1  # undecodable datagrams
    assert fw["lcm"]["bad_messages"] >= 1
    assert m["avg_rmse_deg"] < PAPER_ASMC_AVG_RMSE_DEG


def test_sim_drive_watchdog_zeroes_torque_when_commands_stop(tmp_path):
    """Realtime clock: freeze the firmware process; the drives' torque
    watchdog must disarm them within its timeout."""
    cfg = make_config(tmp_path, "watchdog", trajectory="sines:1", duration_s=4.0, clock="realtime")
    with ClosedLoop(cfg) as loop:
        time.sleep(2.0)
        os.kill(loop.firmware.pid, signal.SIGSTOP)
        time.sleep(0.5)
        os.kill(loop.firmware.pid, signal.SIGCONT)
        loop.wait()
    truth_rows = truth(cfg.out_dir)
    tripped = truth_rows["err1"].astype(int) & ODRIVE_ERROR_WATCHDOG
    assert np.any(tripped), "watchdog never fired"
    first = int(np.nonzero(tripped)[0][0])
    assert np.all(truth_rows["tau1"][first + 1:] == 0.0)
    assert np.all(truth_rows["state1"][first + 1:] == AXIS_IDLE)
    # When it wakes up the firmware sees the drive error and latches it.
    t = trace(cfg.out_dir)
    assert first_tick_with(t, FAULT_DRIVE_ERROR) is not None


def test_realtime_clock_runs_at_the_loop_rate(tmp_path):
    # What is tested is the fixed rate; a simulator process stalled by a
    # loaded CI host for > 20 ms (the realtime default's stale limit) is not
    # the firmware's fault, so the stale limit here is 200 ms.
    res = run(tmp_path, "realtime", trajectory="sines:1", duration_s=2.0, clock="realtime",
              encoder_stale_ticks=200)
    m = res.metrics
    assert m["ticks"] == 2000
    assert m["faults"] == 0
    wall = m["firmware_stats"]["wall_s"]
    assert 1.9 < wall < 3.0, wall   # fixed rate: 2000 ticks at 1 kHz take ~2 s
    # Report, don't gate: deadline misses depend on this machine's load.
    print(f"realtime: {m['deadline_misses']} deadline misses, tick {m['tick_compute_us']}")


def test_metrics_json_has_what_the_run_command_promises(tmp_path):
    res = run(tmp_path, "keys", trajectory="sines:1", duration_s=2.0)
    m = json.loads((res.out_dir / "metrics.json").read_text())
    for key in ("rmse_deg", "avg_rmse_deg", "max_abs_error_deg", "peak_error_after_disturbance_deg",
                "ticks", "deadline_misses", "tick_compute_us", "bus_load"):
        assert key in m
    assert set(m["tick_compute_us"]) == {"p50", "p99", "max"}
    assert 0.0 < m["bus_load"] < 1.0
    assert (res.out_dir / "tracking_error.png").stat().st_size > 10000
