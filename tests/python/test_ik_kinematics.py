"""Trainer kinematics for issue 4: DH and axis (Rodrigues) forms agree, the analytic
Jacobian matches finite differences, q7 does not move the end point, and the
committed shared vectors file is exactly what the generator writes."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from armloop.ik import arms, kinematics as K, vectors


def _random_q(spec, n, seed):
    lo, hi = spec.limits()
    return torch.from_numpy(lo + (hi - lo) * np.random.default_rng(seed).random((n, spec.n_joints)))


def test_dh_and_axis_forms_agree_for_tsai7():
    q = _random_q(arms.TSAI7, 500, 1)
    p_dh = K.fk_position(arms.TSAI7, q)
    p_axis = K.fk_position_axis(arms.TSAI7_AXIS, q)
    assert p_dh.dtype == torch.float64
    assert (p_dh - p_axis).abs().max().item() < 1e-12
    _, j_dh = K.fk_and_jacobian(arms.TSAI7, q)
    _, j_axis = K.fk_and_jacobian(arms.TSAI7_AXIS, q)
    assert (j_dh - j_axis).abs().max().item() < 1e-12


def test_dh_matches_a_plain_matrix_product():
    """The batched torch chain against Tsai eq. 3-4 written out with numpy."""
    q = _random_q(arms.TSAI7, 5, 2).numpy()
    for row in q:
        t = np.eye(4)
        for qi, (offset, d, a, alpha) in zip(row, arms.TSAI7.dh):
            t = t @ arms.dh_transform(qi + offset, d, a, alpha)
        assert np.abs(K.fk_numpy(arms.TSAI7, row) - t[:3, 3]).max() < 1e-14


def test_zero_pose_is_the_table_geometry():
    # links 250 + 254 + 197 mm hang straight along -y at q = 0; d6 and d7 offset x/z
    p = K.fk_numpy(arms.TSAI7, np.zeros(7))
    assert p == pytest.approx([-0.0015, -0.701, -0.020], abs=1e-15)


@pytest.mark.parametrize("spec", [arms.TSAI7, arms.TSAI7_AXIS, arms.revez_arm(5), arms.planar(3)],
                         ids=lambda s: s.name)
def test_jacobian_matches_finite_differences(spec):
    q = _random_q(spec, 20, 3)
    jac = K.position_jacobian(spec, q)
    h = 1e-6
    for i in range(spec.n_joints):
        dq = torch.zeros_like(q)
        dq[:, i] = h
        fd = (K.fk_position(spec, q + dq) - K.fk_position(spec, q - dq)) / (2 * h)
        assert (fd - jac[:, :, i]).abs().max().item() < 1e-8, f"column {i + 1}"


def test_jacobian_matches_autograd():
    q = _random_q(arms.TSAI7, 8, 4)
    ad = torch.autograd.functional.jacobian(lambda x: K.fk_position(arms.TSAI7, x).sum(0), q)
    assert (ad.permute(1, 0, 2) - K.position_jacobian(arms.TSAI7, q)).abs().max().item() < 1e-13


def test_q7_does_not_move_the_end_point():
    q = _random_q(arms.TSAI7, 200, 5)
    assert K.position_jacobian(arms.TSAI7, q)[:, :, 6].abs().max().item() < 1e-15
    q2 = q.clone()
    q2[:, 6] = -q2[:, 6] + 1.0
    assert (K.fk_position(arms.TSAI7, q) - K.fk_position(arms.TSAI7, q2)).abs().max().item() < 1e-15


def test_float32_batches_work():
    q = _random_q(arms.TSAI7, 64, 6).float()
    p = K.fk_position(arms.TSAI7, q)
    assert p.dtype == torch.float32 and p.shape == (64, 3)
    assert (p.double() - K.fk_position(arms.TSAI7, q.double())).abs().max().item() < 1e-6


def test_rodrigues_is_a_rotation_and_revez_arms_reach_one_metre():
    r = arms.rodrigues(np.array([1.0, 2.0, 3.0]), 0.7)
    assert np.allclose(r @ r.T, np.eye(3), atol=1e-15) and math.isclose(np.linalg.det(r), 1.0)
    for n in range(1, 8):
        spec = arms.revez_arm(n)
        assert spec.n_joints == n
        assert K.fk_numpy(spec, np.zeros(n)) == pytest.approx([1.0, 0.0, 0.0])
        assert np.all(np.linalg.norm(K.fk_numpy(spec, _random_q(spec, 50, n).numpy()), axis=1) <= 1 + 1e-12)
    with pytest.raises(ValueError, match="1..7"):
        arms.revez_arm(8)


def test_bad_input_is_a_clear_error():
    with pytest.raises(ValueError, match=r"\(B, 7\)"):
        K.fk_position(arms.TSAI7, torch.zeros(3, 6, dtype=torch.float64))
    with pytest.raises(ValueError, match="unit"):
        arms.ArmSpec("bad", (-1.0,), (1.0,), axes=np.array([[0.0, 0.0, 2.0]]),
                     points=np.zeros((1, 3)), end=np.ones(3))


def test_shared_vectors_file_is_reproducible(tmp_path):
    committed = vectors.default_path()
    assert committed.exists(), f"{committed} missing: run python -m armloop.ik.vectors"
    fresh = vectors.write_vectors(tmp_path / "v.csv")
    assert fresh.read_text() == committed.read_text()
    data = np.loadtxt(committed, delimiter=",", skiprows=1)
    assert data.shape == (64, 31)
    assert np.all(arms.TSAI7.within_limits(data[:, :7]))
    p, jac = K.fk_and_jacobian(arms.TSAI7, torch.from_numpy(data[:, :7]))
    assert np.abs(p.numpy() - data[:, 7:10]).max() < 1e-15
    assert np.abs(jac.numpy().reshape(64, 21) - data[:, 10:]).max() < 1e-15
