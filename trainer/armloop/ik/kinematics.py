"""Batched forward kinematics (end-point position) and position Jacobian in torch.

Works in whatever dtype/device q has (float64 for the shared vectors, float32 for
training). Both arm forms are supported: the DH chain (Tsai eq. 3-4) and the
axis form (Revez, Rodrigues rotations). The Jacobian is analytic: column i is
w_i x (p - r_i), with w_i, r_i the current axis and a point on it.
"""

from __future__ import annotations

import numpy as np
import torch

from armloop.ik.arms import ArmSpec, to_axis_form


def _as_batch(spec: ArmSpec, q: torch.Tensor) -> torch.Tensor:
    if not torch.is_tensor(q):
        q = torch.as_tensor(np.asarray(q), dtype=torch.float64)
    if q.ndim != 2 or q.shape[1] != spec.n_joints:
        raise ValueError(f"{spec.name}: q must be (B, {spec.n_joints}), got {tuple(q.shape)}")
    return q


def _dh_frames(spec: ArmSpec, q: torch.Tensor):
    """Yield (R, o) of frame i-1 before joint i for i = 1..n, then the end frame."""
    dh = torch.as_tensor(spec.dh, dtype=q.dtype, device=q.device)
    b = q.shape[0]
    rot = torch.eye(3, dtype=q.dtype, device=q.device).expand(b, 3, 3)
    org = torch.zeros(b, 3, dtype=q.dtype, device=q.device)
    frames = []
    for i in range(spec.n_joints):
        frames.append((rot, org))
        offset, d, a, alpha = dh[i]
        th = q[:, i] + offset
        ct, st = torch.cos(th), torch.sin(th)
        ca, sa = torch.cos(alpha), torch.sin(alpha)
        zero = torch.zeros_like(ct)
        local_r = torch.stack([
            torch.stack([ct, -st * ca, st * sa], -1),
            torch.stack([st, ct * ca, -ct * sa], -1),
            torch.stack([zero, sa.expand_as(ct), ca.expand_as(ct)], -1)], -2)
        local_t = torch.stack([a * ct, a * st, d.expand_as(ct)], -1)
        org = org + torch.einsum("bij,bj->bi", rot, local_t)
        rot = rot @ local_r
    frames.append((rot, org))
    return frames


def _rodrigues(axis: torch.Tensor, angle: torch.Tensor) -> torch.Tensor:
    """(B,3,3) rotations about unit axes (B,3) or (3,) by angles (B,)."""
    axis = axis.expand(angle.shape[0], 3)
    ux, uy, uz = axis[:, 0], axis[:, 1], axis[:, 2]
    zero = torch.zeros_like(ux)
    k = torch.stack([torch.stack([zero, -uz, uy], -1),
                     torch.stack([uz, zero, -ux], -1),
                     torch.stack([-uy, ux, zero], -1)], -2)
    c, s = torch.cos(angle)[:, None, None], torch.sin(angle)[:, None, None]
    eye = torch.eye(3, dtype=angle.dtype, device=angle.device)
    return c * eye + s * k + (1.0 - c) * axis[:, :, None] * axis[:, None, :]


def _axis_chain(spec: ArmSpec, q: torch.Tensor):
    """Current (axis, point) of every joint and the end point, by composing the joint motions
    x -> r_i + R_i (x - r_i) from the base outwards."""
    axes = torch.as_tensor(spec.axes, dtype=q.dtype, device=q.device)
    points = torch.as_tensor(spec.points, dtype=q.dtype, device=q.device)
    end = torch.as_tensor(spec.end, dtype=q.dtype, device=q.device)
    b = q.shape[0]
    rot = torch.eye(3, dtype=q.dtype, device=q.device).expand(b, 3, 3)
    trans = torch.zeros(b, 3, dtype=q.dtype, device=q.device)
    cur_axes, cur_points = [], []
    for i in range(spec.n_joints):
        cur_axes.append(torch.einsum("bij,j->bi", rot, axes[i]))
        cur_points.append(torch.einsum("bij,j->bi", rot, points[i]) + trans)
        r_i = _rodrigues(axes[i], q[:, i])
        # G <- G o E_i with E_i(x) = R_i x + (r_i - R_i r_i)
        step_t = points[i] - torch.einsum("bij,j->bi", r_i, points[i])
        trans = trans + torch.einsum("bij,bj->bi", rot, step_t)
        rot = rot @ r_i
    p = torch.einsum("bij,j->bi", rot, end) + trans
    return cur_axes, cur_points, p


def fk_position_dh(spec: ArmSpec, q: torch.Tensor) -> torch.Tensor:
    q = _as_batch(spec, q)
    if spec.form != "dh":
        raise ValueError(f"{spec.name}: not a DH arm")
    return _dh_frames(spec, q)[-1][1]


def fk_position_axis(spec_axis: ArmSpec, q: torch.Tensor) -> torch.Tensor:
    """End point (B,3) from the axis form (a DH spec is converted first)."""
    spec_axis = to_axis_form(spec_axis)
    q = _as_batch(spec_axis, q)
    return _axis_chain(spec_axis, q)[2]


def fk_position(spec: ArmSpec, q: torch.Tensor) -> torch.Tensor:
    """End point (B,3), m, of either form; q (B,n) rad."""
    return fk_position_dh(spec, q) if spec.form == "dh" else fk_position_axis(spec, q)


def fk_and_jacobian(spec: ArmSpec, q: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """(p (B,3), J (B,3,n)) with J = dp/dq, analytic."""
    q = _as_batch(spec, q)
    if spec.form == "dh":
        frames = _dh_frames(spec, q)
        p = frames[-1][1]
        cols = [torch.linalg.cross(r[:, :, 2], p - o) for r, o in frames[:-1]]
    else:
        cur_axes, cur_points, p = _axis_chain(spec, q)
        cols = [torch.linalg.cross(w, p - r) for w, r in zip(cur_axes, cur_points)]
    return p, torch.stack(cols, dim=-1)


def position_jacobian(spec: ArmSpec, q: torch.Tensor) -> torch.Tensor:
    """(B,3,n) d(end point)/dq, m/rad."""
    return fk_and_jacobian(spec, q)[1]


def fk_numpy(spec: ArmSpec, q: np.ndarray) -> np.ndarray:
    """Float64 numpy convenience wrapper: (B,n) or (n,) -> (B,3) or (3,)."""
    q = np.asarray(q, dtype=np.float64)
    single = q.ndim == 1
    p = fk_position(spec, torch.from_numpy(np.atleast_2d(q))).numpy()
    return p[0] if single else p
