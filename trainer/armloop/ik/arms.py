"""Arm descriptions for the IK work (issue 4): the 7-DOF arm of Tsai Table 1 in
standard DH form, the joint-axis / link-offset (Rodrigues) form Revez uses, the
conversion between them, and Revez's arms of 1..7 joints.

Two forms of one thing, both in SI units (m, rad):

* DH (Tsai): per joint (offset, d, a, alpha); T_i = Rz(q_i + offset_i) Tz(d_i)
  Tx(a_i) Rx(alpha_i); the end point is the origin of the last frame.
* Axis form (Revez, product of exponentials): at q = 0, joint i is a unit axis
  `axes[i]` through the point `points[i]` (base frame); `end` is the end point.
  Joint i rotates everything downstream of it about its (current) axis by q_i
  with Rodrigues' formula R = cos q I + sin q [u]x + (1 - cos q) u u^T.

`to_axis_form` turns the first into the second exactly: the axis of joint i is
the z axis of frame i-1 at q = 0, its point that frame's origin.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Optional

import numpy as np

DEG = math.pi / 180.0


@dataclass(frozen=True)
class ArmSpec:
    """A serial revolute arm. Exactly one of `dh` or (`axes`, `points`, `end`) is set.

    lower/upper: joint limits on q (rad), one per joint.
    dh: (n, 4) rows (offset rad, d m, a m, alpha rad).
    axes, points: (n, 3) unit joint axes and a point on each, base frame, q = 0.
    end: (3,) end point at q = 0, base frame (m).
    """

    name: str
    lower: tuple
    upper: tuple
    dh: Optional[np.ndarray] = field(default=None, compare=False)
    axes: Optional[np.ndarray] = field(default=None, compare=False)
    points: Optional[np.ndarray] = field(default=None, compare=False)
    end: Optional[np.ndarray] = field(default=None, compare=False)

    def __post_init__(self) -> None:
        n = len(self.lower)
        if len(self.upper) != n or n == 0:
            raise ValueError(f"arm {self.name}: lower/upper must be equal, non-empty lengths")
        if any(lo >= hi for lo, hi in zip(self.lower, self.upper)):
            raise ValueError(f"arm {self.name}: every lower limit must be below its upper limit")
        has_dh = self.dh is not None
        has_axis = self.axes is not None or self.points is not None or self.end is not None
        if has_dh == has_axis:
            raise ValueError(f"arm {self.name}: give either dh or (axes, points, end), not both/neither")
        if has_dh:
            if np.shape(self.dh) != (n, 4):
                raise ValueError(f"arm {self.name}: dh must be ({n}, 4), got {np.shape(self.dh)}")
        else:
            if (self.axes is None or self.points is None or self.end is None
                    or np.shape(self.axes) != (n, 3) or np.shape(self.points) != (n, 3)
                    or np.shape(self.end) != (3,)):
                raise ValueError(f"arm {self.name}: axes/points must be ({n}, 3) and end (3,)")
            norms = np.linalg.norm(self.axes, axis=1)
            if np.any(np.abs(norms - 1.0) > 1e-12):
                raise ValueError(f"arm {self.name}: joint axes must be unit vectors")

    @property
    def n_joints(self) -> int:
        return len(self.lower)

    @property
    def form(self) -> str:
        return "dh" if self.dh is not None else "axis"

    def limits(self) -> tuple[np.ndarray, np.ndarray]:
        return np.asarray(self.lower, dtype=np.float64), np.asarray(self.upper, dtype=np.float64)

    def within_limits(self, q: np.ndarray, tol: float = 0.0) -> np.ndarray:
        """(B,) bool: every joint of each row is inside [lower - tol, upper + tol]."""
        lo, hi = self.limits()
        q = np.asarray(q)
        return np.all((q >= lo - tol) & (q <= hi + tol), axis=-1)


def dh_transform(theta: float, d: float, a: float, alpha: float) -> np.ndarray:
    """4x4 Rz(theta) Tz(d) Tx(a) Rx(alpha) (Tsai eq. 3)."""
    ct, st, ca, sa = math.cos(theta), math.sin(theta), math.cos(alpha), math.sin(alpha)
    return np.array([[ct, -st * ca, st * sa, a * ct],
                     [st, ct * ca, -ct * sa, a * st],
                     [0.0, sa, ca, d],
                     [0.0, 0.0, 0.0, 1.0]])


def rodrigues(axis: np.ndarray, angle: float) -> np.ndarray:
    """3x3 rotation about a unit axis (Revez eq. in 3.1, normalising first as he does)."""
    u = np.asarray(axis, dtype=np.float64)
    u = u / np.linalg.norm(u)
    ux = np.array([[0.0, -u[2], u[1]], [u[2], 0.0, -u[0]], [-u[1], u[0], 0.0]])
    c, s = math.cos(angle), math.sin(angle)
    return c * np.eye(3) + s * ux + (1.0 - c) * np.outer(u, u)


def to_axis_form(spec: ArmSpec) -> ArmSpec:
    """The same arm as joint axes + points + end point at q = 0 (exact up to rounding)."""
    if spec.form == "axis":
        return spec
    frame = np.eye(4)
    axes, points = [], []
    for offset, d, a, alpha in np.asarray(spec.dh, dtype=np.float64):
        axes.append(frame[:3, 2].copy())
        points.append(frame[:3, 3].copy())
        frame = frame @ dh_transform(offset, d, a, alpha)
    axes_arr = np.array(axes)
    axes_arr /= np.linalg.norm(axes_arr, axis=1, keepdims=True)
    return ArmSpec(name=spec.name + "_axis", lower=spec.lower, upper=spec.upper,
                   axes=axes_arr, points=np.array(points), end=frame[:3, 3].copy())


# --- Tsai Table 1 (mm, deg in the paper) ------------------------------------------------------
_TSAI7_DH_MM_DEG = [  # offset deg, d mm, a mm, alpha deg
    (-90.0, 0.0, 0.0, -90.0),
    (-90.0, 0.0, 0.0, -90.0),
    (0.0, 250.0, 0.0, 90.0),
    (0.0, 0.0, 0.0, -90.0),
    (90.0, 254.0, 0.0, 90.0),
    (90.0, -20.0, 197.0, 90.0),
    (0.0, 1.5, 0.0, 0.0),
]
# Contract limits (deg, on q not theta): humanoid-arm-like; the elbow (q4) flexes one way.
TSAI7_LIMITS_DEG = [(-170, 170), (-100, 100), (-170, 170), (-150, 0),
                    (-170, 170), (-90, 90), (-170, 170)]

TSAI7 = ArmSpec(
    name="tsai7",
    lower=tuple(lo * DEG for lo, _ in TSAI7_LIMITS_DEG),
    upper=tuple(hi * DEG for _, hi in TSAI7_LIMITS_DEG),
    dh=np.array([(o * DEG, d / 1000.0, a / 1000.0, al * DEG) for o, d, a, al in _TSAI7_DH_MM_DEG]),
)
TSAI7_AXIS = to_axis_form(TSAI7)


# --- Revez's arms -------------------------------------------------------------------------------
# Revez's thesis describes an arm only as joint axes (normalised, Rodrigues rotations) and the
# points downstream of them, with joint angles drawn at random; it gives no geometry. We fix one:
# n joints spaced along x, links of length 1/n (reach 1 m for every n so distances compare across
# n), axes alternating z (yaw) and y (pitch) so every joint moves the end point, and full-turn
# limits [-pi, pi] (his random angles and his periodic sin^2(delta/2) loss).

def revez_arm(n: int) -> ArmSpec:
    """Revez-style 3D arm of n = 1..7 joints (axes z, y, z, y, ...; links 1/n m along x)."""
    if not 1 <= n <= 7:
        raise ValueError(f"revez_arm: n must be 1..7, got {n}")
    link = 1.0 / n
    axes = np.array([(0.0, 0.0, 1.0) if i % 2 == 0 else (0.0, 1.0, 0.0) for i in range(n)])
    points = np.array([(i * link, 0.0, 0.0) for i in range(n)])
    return ArmSpec(name=f"revez{n}", lower=(-math.pi,) * n, upper=(math.pi,) * n,
                   axes=axes, points=points, end=np.array([n * link, 0.0, 0.0]))


def planar(n: int) -> ArmSpec:
    """Planar arm of n >= 1 joints: every axis z, links 1/n m along x, limits [-pi, pi]."""
    if n < 1:
        raise ValueError(f"planar: n must be >= 1, got {n}")
    link = 1.0 / n
    return ArmSpec(name=f"planar{n}", lower=(-math.pi,) * n, upper=(math.pi,) * n,
                   axes=np.tile([0.0, 0.0, 1.0], (n, 1)),
                   points=np.array([(i * link, 0.0, 0.0) for i in range(n)]),
                   end=np.array([1.0, 0.0, 0.0]))


ARMS = {"tsai7": TSAI7}


def get_arm(name: str) -> ArmSpec:
    """tsai7 | revezN (N = 1..7) | planarN."""
    if name in ARMS:
        return ARMS[name]
    for prefix, make in (("revez", revez_arm), ("planar", planar)):
        if name.startswith(prefix) and name[len(prefix):].isdigit():
            return make(int(name[len(prefix):]))
    raise ValueError(f"unknown arm {name!r}: tsai7, revez1..revez7 or planarN")
