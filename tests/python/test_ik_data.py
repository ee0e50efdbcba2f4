"""IK data generators (issue 4, Tsai 4.1): the reaching demonstrations and the
uniform sets are seeded, inside the joint limits and FK-consistent."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from armloop.ik import data
from armloop.ik.arms import TSAI7
from armloop.ik.kinematics import fk_position
from armloop.ik.solve import dls_ik


@pytest.fixture(scope="module")
def demos():
    torch.set_num_threads(1)
    return data.reaching_demos(seed=0)


def _fk(q):
    return fk_position(TSAI7, torch.as_tensor(q, dtype=torch.float64)).numpy()


def test_demo_structure_matches_tsai_4_1(demos):
    train_traj = np.unique(demos.traj[demos.train])
    test_traj = np.unique(demos.traj[~demos.train])
    assert len(train_traj) == 9 * 20 and len(test_traj) == 8
    assert sorted(np.unique(demos.loc[demos.train])) == list(range(9))
    assert sorted(np.unique(demos.loc[~demos.train])) == list(range(9, 17))
    for j in np.unique(demos.traj):  # one location per trajectory, time increasing from 0 at 50 Hz
        m = demos.traj == j
        assert len(np.unique(demos.loc[m])) == 1
        assert demos.t_s[m][0] == 0.0 and np.allclose(np.diff(demos.t_s[m]), 1.0 / data.SAMPLE_HZ)
    train_locs, test_locs = data.bottle_locations()
    d = np.linalg.norm(test_locs[:, None, :] - train_locs[None, :, :], axis=2)
    assert d.min() > 0.03, "test bottle locations must differ from the training ones"


def test_demos_in_limits_and_fk_consistent(demos):
    assert np.all(TSAI7.within_limits(demos.q))
    assert np.abs(_fk(demos.q) - demos.p).max() < 1e-12
    assert demos.path_err_m.max() < 1e-3  # the IK followed the planned path to < 1 mm


def test_demos_reach_the_bottle_and_vary(demos):
    last = np.r_[np.diff(demos.traj) != 0, True]
    reach = np.linalg.norm(demos.p[last] - demos.locations[demos.loc[last]], axis=1)
    assert reach.max() < 0.05  # placement jitter is N(0, 1 cm) per axis
    # natural variation: durations, postures differ between trajectories to one location
    m = demos.loc[last] == 0
    assert np.degrees(demos.q[last][m].std(0))[:6].max() > 2.0
    lengths = np.bincount(demos.traj)
    assert lengths.min() >= 0.9 * data.SAMPLE_HZ and lengths.max() <= 1.6 * data.SAMPLE_HZ + 1
    assert lengths.std() > 3


def test_demos_are_seeded():
    a = data.reaching_demos(seed=3)
    b = data.reaching_demos(seed=3)
    assert np.array_equal(a.q, b.q) and np.array_equal(a.p, b.p)
    c = data.reaching_demos(seed=4)
    assert a.q.shape != c.q.shape or not np.array_equal(a.q, c.q)


def test_uniform_joint_samples():
    q, p = data.uniform_joint_samples(5000, 11)
    assert np.all(TSAI7.within_limits(q)) and np.abs(_fk(q) - p).max() < 1e-15
    q2, _ = data.uniform_joint_samples(5000, 11)
    assert np.array_equal(q, q2)
    lo, hi = TSAI7.limits()
    assert np.all(q.min(0) < lo + 0.01 * (hi - lo)) and np.all(q.max(0) > hi - 0.01 * (hi - lo))
    with pytest.raises(ValueError, match="positive"):
        data.uniform_joint_samples(0, 1)


def test_workspace_targets_have_consistent_branch_labels():
    ws = data.uniform_workspace_targets(2000, 3)
    assert len(ws.p) == ws.n_drawn and 0.8 * ws.n_drawn < np.count_nonzero(ws.from_rest) < ws.n_drawn
    assert np.all(TSAI7.within_limits(ws.q)) and np.abs(_fk(ws.q) - ws.p).max() <= 1e-4
    assert np.all(ws.q[:, 6] == 0.0)
    # single-valued: nearest-neighbour targets get nearby labels, unlike the sampled q
    d = np.linalg.norm(ws.p[:, None, :] - ws.p[None, :, :], axis=2)
    np.fill_diagonal(d, np.inf)
    nn = d.argmin(1)
    close = d[np.arange(len(nn)), nn] < 0.03
    dq_label = np.abs(ws.q - ws.q[nn])[close, :6].max(1)
    q_raw, _ = data.uniform_joint_samples(2000, 3)
    dq_raw = np.abs(q_raw - q_raw[nn])[close, :6].max(1)
    assert close.sum() > 200
    assert np.median(dq_label) < 0.3 and np.median(dq_label) < 0.25 * np.median(dq_raw)
    dropped = data.uniform_workspace_targets(500, 3, fill_missed=False)
    assert len(dropped.p) < 500 and dropped.from_rest.all()


def test_dls_clear_error_and_limits():
    with pytest.raises(ValueError, match=r"\(B,3\)"):
        dls_ik(TSAI7, torch.zeros(2, 2, dtype=torch.float64), torch.zeros(2, 7, dtype=torch.float64))
    far = torch.tensor([[0.0, 0.0, 2.0]], dtype=torch.float64)  # beyond the 0.70 m reach
    rest = torch.as_tensor(np.radians(data.REST_POSE_DEG), dtype=torch.float64)[None]
    res = dls_ik(TSAI7, far, rest, iters=200)
    # the closest reach: 2.0 m minus the stretched arm (0.7013 m)
    assert TSAI7.within_limits(res.q.numpy()).all() and 1.298 < res.err_m.item() < 1.35


def test_joint_distribution_plot(demos, tmp_path):
    out = tmp_path / "fig13.png"
    data.plot_joint_distribution(demos.q, demos.p, out, "demos")
    assert out.stat().st_size > 10_000
