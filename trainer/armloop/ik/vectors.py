"""Writes the shared FK/Jacobian vectors for the tsai7 arm (issue 4 contract):
tests/data/ik/tsai7_fk_vectors.csv, read by the firmware FK test.

    python -m armloop.ik.vectors [--out PATH]

Header q1..q7,x,y,z,J11..J17,J21..J27,J31..J37 (q rad, xyz m, J = d(xyz)/dq row-major
3x7, m/rad), every value printed with %.17g (round-trips float64 exactly). 64 rows:
zero pose, each joint alone at each limit, all-lower / all-upper, two alternating
corners, 8 seeded random near-corner rows, then seeded uniform rows in the limits.
Computed in plain Python floats in a fixed order (fk_jacobian_scalar), so the file is
the same bytes on every machine; tests/python/test_ik_kinematics.py checks it against
the torch kinematics (1e-15) and regenerates it byte for byte.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np

from armloop.ik.arms import TSAI7, ArmSpec

SEED = 20260404
N_ROWS = 64


def vector_joint_rows(spec: ArmSpec = TSAI7, n_rows: int = N_ROWS, seed: int = SEED) -> np.ndarray:
    lo, hi = spec.limits()
    n = spec.n_joints
    rows = [np.zeros(n)]
    for i in range(n):
        for bound in (lo, hi):
            r = np.zeros(n)
            r[i] = bound[i]
            rows.append(r)
    rows += [lo.copy(), hi.copy()]
    alt = np.arange(n) % 2 == 0
    rows += [np.where(alt, lo, hi), np.where(alt, hi, lo)]
    rng = np.random.default_rng(seed)
    for _ in range(8):  # near-corner: each joint at 90-100% of a randomly chosen limit
        pick_hi = rng.random(n) < 0.5
        frac = 0.9 + 0.1 * rng.random(n)
        rows.append(np.where(pick_hi, hi, lo) * frac)
    while len(rows) < n_rows:
        rows.append(lo + (hi - lo) * rng.random(n))
    q = np.array(rows[:n_rows])
    assert np.all(spec.within_limits(q)), "vector rows must lie in the joint limits"
    return q


def header(n: int = 7) -> list[str]:
    return ([f"q{i + 1}" for i in range(n)] + ["x", "y", "z"]
            + [f"J{r + 1}{c + 1}" for r in range(3) for c in range(n)])


def fk_jacobian_scalar(spec: ArmSpec, q_row) -> tuple[list, list]:
    """Tsai eq. 3-4 and the Jacobian columns z_{i-1} x (p - o_{i-1}) in plain Python floats, a
    fixed operation order (no BLAS, no SIMD): the file is byte-identical on any IEEE machine
    with the same libm. Returns (p [3], J [3][n])."""
    r = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]
    o = [0.0, 0.0, 0.0]
    frames = []
    for qi, (offset, d, a, alpha) in zip(q_row, spec.dh.tolist()):
        frames.append(([r[0][2], r[1][2], r[2][2]], list(o)))
        th = float(qi) + offset
        ct, st, ca, sa = math.cos(th), math.sin(th), math.cos(alpha), math.sin(alpha)
        loc_r = [[ct, -st * ca, st * sa], [st, ct * ca, -ct * sa], [0.0, sa, ca]]
        loc_t = [a * ct, a * st, d]
        o = [o[i] + (r[i][0] * loc_t[0] + r[i][1] * loc_t[1] + r[i][2] * loc_t[2]) for i in range(3)]
        r = [[r[i][0] * loc_r[0][j] + r[i][1] * loc_r[1][j] + r[i][2] * loc_r[2][j] for j in range(3)]
             for i in range(3)]
    cols = []
    for z, oi in frames:
        v = [o[0] - oi[0], o[1] - oi[1], o[2] - oi[2]]
        cols.append([z[1] * v[2] - z[2] * v[1], z[2] * v[0] - z[0] * v[2], z[0] * v[1] - z[1] * v[0]])
    return o, [[c[k] for c in cols] for k in range(3)]


def write_vectors(path: Path, spec: ArmSpec = TSAI7) -> Path:
    q = vector_joint_rows(spec)
    rows = []
    for qr in q:
        p, jac = fk_jacobian_scalar(spec, qr)
        rows.append([*qr.tolist(), *p, *(v for row in jac for v in row)])
    data = np.array(rows)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    lines = [",".join(header(spec.n_joints))]
    lines += [",".join(format(float(v), ".17g") for v in row) for row in data]
    path.write_text("\n".join(lines) + "\n")
    return path


def default_path() -> Path:
    return Path(__file__).resolve().parents[3] / "tests" / "data" / "ik" / "tsai7_fk_vectors.csv"


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=default_path())
    args = ap.parse_args(argv)
    print(write_vectors(args.out))


if __name__ == "__main__":
    main()
