"""A small batched damped-least-squares IK in torch, for the trainer only (data
generation and targets for the seed network). The firmware has its own solver;
this one never needs to be fast, only deterministic and inside the joint limits.

Each iteration: dq = J^T (J J^T + lam^2 I)^-1 e  +  N (k W (q_pref - q)), with
N = I - J^T (J J^T + lam^2 I)^-1 J the (damped) null-space projector, the step
clipped per joint and q clamped to the limits. The posture term is what makes
the redundant 7-DOF answer single-valued and human-like.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Optional

import torch

from armloop.ik.arms import ArmSpec
from armloop.ik.kinematics import fk_and_jacobian, fk_position


@dataclass
class DlsResult:
    q: torch.Tensor        # (B, n) rad, within limits
    err_m: torch.Tensor    # (B,) |FK(q) - target|, m
    iters: int


def limits_tensor(spec: ArmSpec, like: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    lo, hi = spec.limits()
    return (torch.as_tensor(lo, dtype=like.dtype, device=like.device),
            torch.as_tensor(hi, dtype=like.dtype, device=like.device))


def dls_ik(spec: ArmSpec, target: torch.Tensor, q0: torch.Tensor, *,
           q_pref: Optional[torch.Tensor] = None, w_pref: Optional[torch.Tensor] = None,
           posture_gain: float = 0.1, iters: int = 50, damping: float = 0.02,
           max_step: float = 0.15, tol_m: float = 0.0) -> DlsResult:
    """Solve FK(q) = target for a batch; q0 (B,n) start, q_pref (B,n) or (n,) posture bias.

    w_pref: per-joint posture weights (n,) (larger = that joint stays nearer q_pref).
    tol_m > 0 stops early once every row is within tol_m (never changes converged rows'
    answer: rows are frozen when they meet it).
    """
    if target.ndim != 2 or target.shape[1] != 3 or q0.shape != (target.shape[0], spec.n_joints):
        raise ValueError(f"dls_ik: target must be (B,3) and q0 (B,{spec.n_joints}); "
                         f"got {tuple(target.shape)} and {tuple(q0.shape)}")
    lo, hi = limits_tensor(spec, q0)
    q = torch.clamp(q0.clone(), lo, hi)
    n = spec.n_joints
    eye3 = torch.eye(3, dtype=q.dtype, device=q.device)
    eye_n = torch.eye(n, dtype=q.dtype, device=q.device)
    if w_pref is None:
        w_pref = torch.ones(n, dtype=q.dtype, device=q.device)
    active = torch.ones(q.shape[0], dtype=torch.bool, device=q.device)
    it = 0
    for it in range(1, iters + 1):
        p, jac = fk_and_jacobian(spec, q)
        e = target - p
        if tol_m > 0:
            active = active & (e.norm(dim=1) > tol_m)
            if not bool(active.any()):
                break
        jt = jac.transpose(1, 2)
        a = jac @ jt + (damping ** 2) * eye3
        sol = torch.linalg.solve(a, torch.cat([e[:, :, None], jac], dim=2))
        dq = (jt @ sol[:, :, :1])[:, :, 0]
        if q_pref is not None:
            null = eye_n - jt @ sol[:, :, 1:]
            bias = posture_gain * w_pref * (q_pref - q)
            dq = dq + (null @ bias[:, :, None])[:, :, 0]
        dq = torch.clamp(dq, -max_step, max_step)
        q = torch.where(active[:, None], torch.clamp(q + dq, lo, hi), q)
    err = (fk_position(spec, q) - target).norm(dim=1)
    return DlsResult(q=q, err_m=err, iters=it)
