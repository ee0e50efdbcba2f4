"""The learned controllers in the closed loop (Patel et al. eq. 15, 32-34):
the real firmware runs the committed model headers (firmware/models/) over
the NN runtime against the ODE arm, lockstep over the UDP CAN bus.

The committed headers are the trained shipped models (trained on a
paper-scale collect of sines:101-127; sines:1-3 are held out). Measured with
them, lockstep, 10 s, mean of sines:1-3 (armloop report table2, 2026-12-13):
  lstm+asmc 0.0002 deg avg RMSE (f32 and s8), gru+asmc 0.0002 deg;
  with d = (250, 100) N m from 7 s: 0.012 (f32) / 0.019 (s8) deg, peak
  |e| after d ~0.24 deg (the paper's LSTM+ASMC: 0.4 deg);
  lstm alone (measured input, eq. 32) 0.011 deg, gru alone 0.025 deg.
The bounds below are ~10x those, far below the paper's rows they stand for.
"""

from __future__ import annotations

import numpy as np
import pytest

from armloop.closed_loop import ClosedLoop, RunConfig, firmware_command, lcm_url
from armloop.metrics import compute_run_metrics
from closed_loop_support import (
    FAULT_NONFINITE_OUTPUT,
    MODE_FAULT,
    MODE_TRACK,
    lcm_listening,
    make_config,
    run,
    torques,
    trace,
)

CONTROLLER_ASMC = 1
CONTROLLER_LSTM = 2
CONTROLLER_LSTM_ASMC = 4
CONTROLLER_GRU_ASMC = 5
TAU_MAX = (350.0, 150.0)

# Bounds, ~10x the measured numbers (docstring); the paper's rows beside.
LSTM_ASMC_AVG_RMSE_DEG = 0.005        # paper, Table 2: 0.1709
LSTM_ASMC_PEAK_AFTER_D_DEG = 0.4      # paper, Figure 8: LSTM+ASMC peaks at 0.4 deg
NN_ALONE_AVG_RMSE_DEG = 0.15          # paper, Table 2: 13.68 (LSTM)


def _nn_columns(t: np.ndarray) -> np.ndarray:
    return np.stack([t["tau_nn1"], t["tau_nn2"]], axis=1)


def _assert_sane_learned_run(res, controller_value: int) -> np.ndarray:
    m = res.metrics
    fw = m["firmware_stats"]
    assert m["faults"] == 0, fw
    t = trace(res)
    assert np.all(np.isfinite(torques(t)))
    assert np.all(np.abs(t["tau1"]) <= TAU_MAX[0]) and np.all(np.abs(t["tau2"]) <= TAU_MAX[1])
    assert np.all(t["controller"] == controller_value)
    # One net step on every tick (HOLD before the start, then TRACK).
    assert np.all(t["nn_us"] > 0.0)
    assert fw["nn"]["steps"] == m["ticks"]
    assert 0 < fw["nn"]["p50_step_ns"] <= fw["nn"]["p99_step_ns"] <= fw["nn"]["max_step_ns"]
    assert np.all(np.isfinite(_nn_columns(t)))
    assert m["nn_step_us"]["p50"] is not None
    return t


@pytest.mark.usefixtures("multicast", "build_dir")
@pytest.mark.parametrize("precision", ["f32", "s8"])
def test_lstm_plus_asmc_runs_the_committed_net_and_holds_the_arm(tmp_path, precision):
    res = run(tmp_path, f"lstm_asmc_{precision}", controller="lstm+asmc", precision=precision,
              trajectory="sines:1", duration_s=3.0)
    t = _assert_sane_learned_run(res, CONTROLLER_LSTM_ASMC)
    m = res.metrics
    fw = m["firmware_stats"]
    assert fw["nn"]["precision"] == precision and fw["nn"]["input"] == "measured"
    assert f"twolink_lstm_{precision}" in fw["nn"]["models"]
    # No fallback: the net's outputs are finite and plausible.
    assert fw["nn"]["fallback_ticks"] == 0 and m["warnings"] == 0
    tracking = t["mode"] == MODE_TRACK
    assert tracking.sum() > 2900
    print(f"lstm+asmc {precision}: avg RMSE {m['avg_rmse_deg']:.4f} deg, max |e| "
          f"{m['max_abs_error_deg']:.4f} deg, NN step p50/p99 {fw['nn']['p50_step_ns'] / 1e3:.2f}/"
          f"{fw['nn']['p99_step_ns'] / 1e3:.2f} us (trace: {m['nn_step_us']}), "
          f"tick {m['tick_compute_us']}, trained={fw['nn']['models_trained']}")
    assert fw["nn"]["models_trained"], "the committed headers must be the trained models"
    assert m["avg_rmse_deg"] < LSTM_ASMC_AVG_RMSE_DEG, m["rmse_deg"]


@pytest.mark.usefixtures("multicast", "build_dir")
@pytest.mark.parametrize("precision", ["f32", "s8"])
def test_lstm_plus_asmc_rejects_the_step_disturbance(tmp_path, precision):
    """d = (250, 100) N m from t = 1.5 s: the sliding PI part absorbs it while
    the net keeps supplying the dynamics; no fault, no fallback."""
    res = run(tmp_path, f"lstm_asmc_d_{precision}", controller="lstm+asmc", precision=precision,
              trajectory="sines:1", duration_s=3.0, disturbance_time_s=1.5)
    _assert_sane_learned_run(res, CONTROLLER_LSTM_ASMC)
    m = res.metrics
    peak = max(m["peak_error_after_disturbance_deg"])
    print(f"lstm+asmc {precision} with d: avg RMSE {m['avg_rmse_deg']:.4f} deg, peak after d {peak:.3f} deg, "
          f"recovery {m['recovery_time_s']}")
    assert m["firmware_stats"]["nn"]["fallback_ticks"] == 0
    assert peak < LSTM_ASMC_PEAK_AFTER_D_DEG, m["peak_error_after_disturbance_deg"]


@pytest.mark.usefixtures("multicast", "build_dir")
def test_gru_plus_asmc_with_the_desired_trajectory_as_input(tmp_path):
    res = run(tmp_path, "gru_asmc_desired", controller="gru+asmc", precision="f32", nn_input="desired",
              trajectory="sines:2", duration_s=2.0)
    _assert_sane_learned_run(res, CONTROLLER_GRU_ASMC)
    fw = res.metrics["firmware_stats"]
    assert fw["nn"]["input"] == "desired"
    assert "twolink_gru_f32" in fw["nn"]["models"]
    m = res.metrics
    print(f"gru+asmc f32 desired: avg RMSE {m['avg_rmse_deg']:.4f} deg, max |e| {m['max_abs_error_deg']:.4f} deg")
    # Measured (report table2, 10 s): 0.003 deg; the measured-input default gives 0.0002.
    assert m["avg_rmse_deg"] < 10 * LSTM_ASMC_AVG_RMSE_DEG, m["rmse_deg"]


@pytest.mark.usefixtures("multicast", "build_dir")
def test_net_alone_sends_the_nets_torque(tmp_path):
    """eq. (32): tau = tau_NN, every torque sent is the net's (saturated). Fed
    the measured state and qdd_r, the trained net alone tracks: qdd_r carries
    the feedback (a computed-torque controller with a learned model)."""
    res = run(tmp_path, "lstm_alone", controller="lstm", precision="s8", trajectory="sines:1",
              duration_s=2.0)
    t = trace(res)
    assert np.all(t["controller"] == CONTROLLER_LSTM)
    assert res.metrics["faults"] == 0
    assert res.metrics["avg_rmse_deg"] < NN_ALONE_AVG_RMSE_DEG, res.metrics["rmse_deg"]
    running = t["mode"] != MODE_FAULT
    assert running.sum() > 10
    expected = np.clip(_nn_columns(t)[running], -np.array(TAU_MAX), np.array(TAU_MAX))
    assert np.allclose(torques(t)[running], expected, rtol=1e-7, atol=1e-6)
    assert np.all(np.isfinite(torques(t)))
    assert int(res.metrics["faults"]) & FAULT_NONFINITE_OUTPUT == 0


@pytest.mark.usefixtures("multicast", "build_dir")
def test_nan_encoder_frames_never_reach_the_net(tmp_path):
    """The sim's NaN encoder estimates are rejected at the bus edge: the net
    keeps seeing the last valid state, no fallback, no fault."""
    res = run(tmp_path, "lstm_nan2", controller="lstm+asmc", precision="f32", trajectory="sines:3",
              duration_s=2.5, inject=["nan@1.5:0:2"])
    m = res.metrics
    assert m["firmware_stats"]["drives"]["rejected_nonfinite"] == 2
    _assert_sane_learned_run(res, CONTROLLER_LSTM_ASMC)
    assert m["firmware_stats"]["nn"]["fallback_ticks"] == 0


@pytest.mark.usefixtures("multicast", "build_dir")
def test_operator_switches_to_a_learned_controller_over_lcm(tmp_path, lcm_types):
    cfg = make_config(tmp_path, "switch", trajectory="sines:1", duration_s=2.0, status_decimation=1)
    statuses = []
    lc_box = []

    def on_status(_channel, data):
        status = lcm_types.arm_status_t.decode(data)
        statuses.append(status)
        if status.tick == 500:
            msg = lcm_types.operator_command_t()
            msg.command = lcm_types.operator_command_t.CMD_SET_CONTROLLER
            msg.controller = lcm_types.arm_status_t.CONTROLLER_GRU_ASMC
            lc_box[0].publish("ARMLOOP_COMMAND", msg.encode())

    with lcm_listening(lcm_url(cfg.lcm_port), {"ARMLOOP_STATUS": on_status}) as lc:
        lc_box.append(lc)
        with ClosedLoop(cfg) as loop:
            assert loop.wait() == (0, 0)
    m = compute_run_metrics(cfg.out_dir, cfg)
    assert m["faults"] == 0
    t = trace(cfg.out_dir)
    switched = np.nonzero(t["controller"] == CONTROLLER_GRU_ASMC)[0]
    assert switched.size > 1000, "the switch never arrived"
    first = int(switched[0])
    assert np.all(t["controller"][:first] == CONTROLLER_ASMC)
    assert np.all(t["nn_us"][:first] == 0.0) and np.all(t["nn_us"][first:] > 0.0)
    assert np.all(_nn_columns(t)[:first] == 0.0)
    assert np.any(_nn_columns(t)[first:] != 0.0)
    # The status messages carry the new fields.
    late = [s for s in statuses if s.tick > first + 10]
    assert late and all(s.controller == lcm_types.arm_status_t.CONTROLLER_GRU_ASMC for s in late)
    assert all(len(s.tau_nn) == 2 and s.warnings == 0 for s in late)
    assert any(s.tau_nn[0] != 0.0 for s in late)
    assert lcm_types.arm_status_t.WARN_NN_FALLBACK == 1


def test_run_config_validates_the_learned_options(tmp_path):
    cfg = RunConfig(out_dir=tmp_path, controller="gru+asmc", precision="s8", nn_input="desired")
    cfg.validate()
    cmd = firmware_command(cfg)
    for flag, value in (("--controller", "gru+asmc"), ("--precision", "s8"), ("--nn-input", "desired")):
        assert cmd[cmd.index(flag) + 1] == value
    assert RunConfig(out_dir=tmp_path).precision == "f32"
    assert RunConfig(out_dir=tmp_path).nn_input == "measured"
    for bad in (dict(controller="lstm+pid"), dict(precision="f16"), dict(nn_input="truth")):
        with pytest.raises(ValueError) as e:
            RunConfig(out_dir=tmp_path, **bad).validate()
        assert "expected one of" in str(e.value)
    with pytest.raises(ValueError, match="lstm, gru, lstm\\+asmc, gru\\+asmc"):
        RunConfig(out_dir=tmp_path, controller="rnn").validate()
