"""The closed loop following a Cartesian reference (docs/ik_lcm.md): the
firmware solves the two-link arm's IK every tick for a circle of the tool
point (`--trajectory cartesian:circle:R:T`), the ASMC tracks the joint
reference, and the ODE arm's true tool point (sim truth through FK) stays
on the circle. Lockstep, so the numbers don't depend on the host's load."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from armloop.closed_loop import CARTESIAN_Q0, ClosedLoop
from closed_loop_support import MODE_TRACK, make_config, run, trace, truth

pytestmark = pytest.mark.usefixtures("multicast", "build_dir")

RADIUS_M, PERIOD_S = 0.3, 3.0
# Tool-point tracking bounds under the paper's ASMC, lockstep: RMSE below
# the IK's own tolerance (0.1 mm), peak below 0.5 mm. Measured here: RMSE
# ~0.007 mm, peak ~0.04 mm (the fade-in's start); a joint-space error of the
# size test_closed_loop.py allows (0.05 deg RMSE) would be ~1.7 mm at the tip.
TIP_RMSE_BOUND_M = 1e-4
TIP_MAX_BOUND_M = 5e-4


def tool_point(q1: np.ndarray, q2: np.ndarray) -> np.ndarray:
    """The two-link arm's tool point, 1 m links (firmware/ik arms.hpp)."""
    return np.stack([np.cos(q1) + np.cos(q1 + q2), np.sin(q1) + np.sin(q1 + q2)], axis=1)


def test_asmc_follows_a_cartesian_circle_solved_by_the_tick_ik(tmp_path):
    res = run(tmp_path, "cartesian", trajectory=f"cartesian:circle:{RADIUS_M}:{PERIOD_S}", duration_s=8.0)
    assert (res.firmware_rc, res.sim_rc) == (0, 0)
    m = res.metrics
    assert m["faults"] == 0
    t = trace(res)
    assert np.all(t["warnings"].astype(int) == 0), "the tick's IK held the reference"
    stats = json.loads((res.out_dir / "firmware_stats.json").read_text())
    (c,) = stats["cartesian"]
    assert c["name"] == f"cartesian:circle:{RADIUS_M:g}:{PERIOD_S:g}"
    assert c["held"] == 0 and stats["reference_held_ticks"] == 0
    assert c["samples"] >= 8000 and c["max_iterations"] <= 8 and c["max_err_m"] < 1e-6

    # The joint reference the firmware solved puts the tool point on the circle
    # (through the start point, centre RADIUS towards the base).
    tracking = t["mode"] == MODE_TRACK
    x_ref = tool_point(t["qd1"][tracking], t["qd2"][tracking])
    p0 = tool_point(np.array([CARTESIAN_Q0[0]]), np.array([CARTESIAN_Q0[1]]))[0]
    centre = p0 - RADIUS_M * p0 / np.linalg.norm(p0)
    assert np.max(np.abs(np.linalg.norm(x_ref - centre, axis=1) - RADIUS_M)) < 1e-6
    # ... and goes round: more than 2 turns in 8 s (1 s fade-in, 3 s a turn).
    angle = np.unwrap(np.arctan2(x_ref[:, 1] - centre[1], x_ref[:, 0] - centre[0]))
    assert abs(angle[-1] - angle[0]) > 2 * 2 * math.pi

    # The arm's true tool point (the sim's q, which the firmware never sees).
    tr = truth(res)
    by_step = {int(s): i for i, s in enumerate(tr["step"])}
    rows = np.array([by_step.get(int(s), -1) for s in t["sync_step"][tracking]])
    ok = rows >= 0
    assert ok.mean() > 0.99
    x_true = tool_point(tr["q1"][rows[ok]], tr["q2"][rows[ok]])
    err = np.linalg.norm(x_true - x_ref[ok], axis=1)
    rmse, peak = float(np.sqrt(np.mean(err**2))), float(np.max(err))
    print(f"\n[cartesian] tool point vs circle (sim truth): RMSE {rmse * 1e3:.3f} mm, max {peak * 1e3:.3f} mm; "
          f"tick IK {c['mean_iterations']:.2f} FK+J per tick (max {c['max_iterations']}); control section "
          f"p50 {np.median(t['control_us'][tracking]):.2f} us, max {np.max(t['control_us'][tracking]):.1f} us")
    assert rmse < TIP_RMSE_BOUND_M
    assert peak < TIP_MAX_BOUND_M


def test_a_circle_the_arm_cannot_follow_is_refused_before_arming(tmp_path):
    """Radius 0.9 m from a 1.46 m reach would pass the base: a clear error at set-up."""
    cfg = make_config(tmp_path, "toobig", trajectory="cartesian:circle:0.9", duration_s=1.0)
    with ClosedLoop(cfg) as loop:
        fw_rc, _ = loop.wait()
    log = (cfg.out_dir / "firmware.log").read_text()
    assert fw_rc != 0
    assert "cartesian:circle" in log and "smaller radius" in log
