"""The nominal two-link arm in numpy: a reference for checking datasets.

A line-by-line port of firmware/core/include/armloop/core/twolink_model.hpp
(Patel et al. eq. 29 after Slotine & Li, with the exact gravity term of a
centre of mass offset by delta_e) and the simulator's friction model
(sim/src/sim_options.cpp defaults: viscous Fv dq, Coulomb Fc sign(dq)).

    M(q) qdd + C(q, dq) dq + G(q) + Fv dq + Fc sign(dq) = tau

The ODE arm (sim/) physically is this arm; the controller's nominal model is
the same without friction. Vectorised over a leading axis: q, dq, qdd are
(..., 2) arrays.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class TwoLinkParams:
    """TwoLinkParams::slotine_li() of twolink_model.hpp."""

    m1: float = 1.0
    l1: float = 1.0
    me: float = 2.0
    delta_e: float = math.radians(30.0)
    I1: float = 0.12
    lc1: float = 0.5
    Ie: float = 0.25
    lce: float = 0.6
    g: float = 9.81

    @property
    def a(self) -> tuple[float, float, float, float, float, float]:
        """The lumped parameters a1..a6."""
        p = self
        return (p.I1 + p.m1 * p.lc1 ** 2 + p.Ie + p.me * p.lce ** 2 + p.me * p.l1 ** 2,
                p.Ie + p.me * p.lce ** 2,
                p.me * p.l1 * p.lce * math.cos(p.delta_e),
                p.me * p.l1 * p.lce * math.sin(p.delta_e),
                (p.m1 * p.lc1 + p.me * p.l1) * p.g,
                p.me * p.lce * p.g)


# The simulator's default friction (armloop_sim --friction-viscous/--friction-coulomb).
SIM_FRICTION_VISCOUS = (2.0, 1.0)   # N m s/rad
SIM_FRICTION_COULOMB = (1.5, 0.8)   # N m


def mass_matrix(q: np.ndarray, p: TwoLinkParams = TwoLinkParams()) -> np.ndarray:
    """(..., 2, 2)."""
    a1, a2, a3, a4, _, _ = p.a
    q = np.asarray(q, dtype=float)
    c2, s2 = np.cos(q[..., 1]), np.sin(q[..., 1])
    m12 = a2 + a3 * c2 + a4 * s2
    M = np.empty(q.shape[:-1] + (2, 2))
    M[..., 0, 0] = a1 + 2.0 * a3 * c2 + 2.0 * a4 * s2
    M[..., 0, 1] = m12
    M[..., 1, 0] = m12
    M[..., 1, 1] = a2
    return M


def coriolis(q: np.ndarray, dq: np.ndarray, p: TwoLinkParams = TwoLinkParams()) -> np.ndarray:
    """C(q, dq), (..., 2, 2): C = [-h dq2, -h (dq1 + dq2); h dq1, 0]."""
    _, _, a3, a4, _, _ = p.a
    q, dq = np.asarray(q, dtype=float), np.asarray(dq, dtype=float)
    h = a3 * np.sin(q[..., 1]) - a4 * np.cos(q[..., 1])
    C = np.zeros(q.shape[:-1] + (2, 2))
    C[..., 0, 0] = -h * dq[..., 1]
    C[..., 0, 1] = -h * (dq[..., 0] + dq[..., 1])
    C[..., 1, 0] = h * dq[..., 0]
    return C


def gravity(q: np.ndarray, p: TwoLinkParams = TwoLinkParams()) -> np.ndarray:
    """G(q), (..., 2)."""
    _, _, _, _, a5, a6 = p.a
    q = np.asarray(q, dtype=float)
    ce = np.cos(q[..., 0] + q[..., 1] - p.delta_e)
    return np.stack([a5 * np.cos(q[..., 0]) + a6 * ce, a6 * ce], axis=-1)


def inverse_dynamics(q, dq, qdd, p: TwoLinkParams = TwoLinkParams()) -> np.ndarray:
    """tau = M qdd + C dq + G (the nominal model, no friction), (..., 2)."""
    dq, qdd = np.asarray(dq, dtype=float), np.asarray(qdd, dtype=float)
    return (np.einsum("...ij,...j->...i", mass_matrix(q, p), qdd)
            + np.einsum("...ij,...j->...i", coriolis(q, dq, p), dq) + gravity(q, p))


def friction(dq, viscous=SIM_FRICTION_VISCOUS, coulomb=SIM_FRICTION_COULOMB) -> np.ndarray:
    """Fv dq + Fc sign(dq), the torque friction takes from the motors, (..., 2)."""
    dq = np.asarray(dq, dtype=float)
    return np.asarray(viscous) * dq + np.asarray(coulomb) * np.sign(dq)


def plant_torque(q, dq, qdd, p: TwoLinkParams = TwoLinkParams(),
                 viscous=SIM_FRICTION_VISCOUS, coulomb=SIM_FRICTION_COULOMB) -> np.ndarray:
    """The torque the simulated arm needs for qdd at (q, dq): rigid body plus friction."""
    return inverse_dynamics(q, dq, qdd, p) + friction(dq, viscous, coulomb)
