"""Tsai Table 2: how well each joint is explained by the target, and by the target
plus the other joints.

Tsai does not say how the coefficients were computed. We use the multiple
correlation coefficient of a linear least-squares regression with intercept:
R = sqrt(R^2), R^2 = 1 - SS_res / SS_tot, i.e. the correlation between the joint
and its best linear prediction. R_xyz regresses joint j on (x, y, z);
R_xyz&joints on (x, y, z) and the other n-1 joints; improvement is the
difference (Tsai's third row).
"""

from __future__ import annotations

import numpy as np

# Tsai Table 2 (joint index 0..6).
PAPER_TABLE2 = {
    "R_xyz": (0.98, 0.965, 0.513, 0.905, 0.841, 0.745, 0.407),
    "R_xyz&joints": (0.999, 0.978, 0.742, 0.993, 0.953, 0.945, 0.825),
    "improvement": (0.019, 0.013, 0.229, 0.088, 0.112, 0.2, 0.418),
}


def multiple_correlation(y: np.ndarray, X: np.ndarray) -> float:
    """R of the linear regression of y (N,) on the columns of X (N, k), with intercept."""
    y = np.asarray(y, dtype=np.float64)
    X = np.asarray(X, dtype=np.float64)
    if X.ndim != 2 or y.ndim != 1 or len(X) != len(y):
        raise ValueError(f"multiple_correlation: y (N,) and X (N, k), got {y.shape}, {X.shape}")
    if len(y) <= X.shape[1] + 1:
        raise ValueError(f"multiple_correlation: need more than {X.shape[1] + 1} samples, got {len(y)}")
    ss_tot = float(np.sum((y - y.mean()) ** 2))
    if ss_tot == 0.0:
        return float("nan")  # a constant joint has no variance to explain
    A = np.column_stack([np.ones(len(y)), X])
    coef, *_ = np.linalg.lstsq(A, y, rcond=None)
    ss_res = float(np.sum((y - A @ coef) ** 2))
    return float(np.sqrt(max(0.0, 1.0 - ss_res / ss_tot)))


def joint_correlations(p: np.ndarray, q: np.ndarray) -> dict:
    """{"R_xyz": [...], "R_xyz&joints": [...], "improvement": [...]} per joint index."""
    p = np.asarray(p, dtype=np.float64)
    q = np.asarray(q, dtype=np.float64)
    n = q.shape[1]
    r_xyz, r_all = [], []
    for j in range(n):
        others = np.delete(q, j, axis=1)
        r_xyz.append(multiple_correlation(q[:, j], p))
        r_all.append(multiple_correlation(q[:, j], np.column_stack([p, others])))
    return {"R_xyz": r_xyz, "R_xyz&joints": r_all,
            "improvement": [b - a for a, b in zip(r_xyz, r_all)]}
