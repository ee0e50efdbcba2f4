"""IK data sets for the tsai7 arm (issue 4), all seeded; docs/ik.md describes them.

* `reaching_demos(seed)`: human-demonstration-like reaching (Tsai 4.1): grasp a
  bottle on a table from an initial pose; 9 training bottle locations x 20
  trajectories and 8 other test locations x 1. Natural variation in path (via-point
  lift and sideways bow), speed (duration and velocity-profile skew) and posture
  (a per-trajectory preferred posture the redundancy resolution is pulled toward).
* `uniform_joint_samples(n, seed)`: q uniform in the joint limits -> FK positions.
* `uniform_workspace_targets(n, seed)`: the seed network's set: targets p = FK(q
  uniform), labels q* from the posture-biased IK started at one rest pose, so the
  labels are one consistent branch (a single-valued p -> q map), not the random q.

Frame (Tsai Table 1 at q = 0): shoulder at the origin, the arm hangs along -y
(down), +z is forward (the elbow, q4 < 0, flexes the hand toward +z), +x is out to
the arm's side. Every returned q is inside the limits and p = FK(q) exactly
(float64), whatever the path target was.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

from armloop.ik.arms import DEG, TSAI7, ArmSpec
from armloop.ik.kinematics import fk_position
from armloop.ik.solve import dls_ik

# --- the reaching scene (m, deg) ------------------------------------------------------------
TABLE_GRASP_Y = -0.30      # grasp height: bottle middle, ~8 cm above a table 38 cm below the shoulder
TRAIN_X = (-0.12, 0.02, 0.16)
TRAIN_Z = (0.38, 0.46, 0.54)
TEST_XZ = ((-0.05, 0.42), (0.09, 0.42), (-0.05, 0.50), (0.09, 0.50),   # cell centres
           (0.02, 0.34), (0.20, 0.46), (-0.16, 0.46), (0.02, 0.58))   # beyond the training edges
INITIAL_POSE_DEG = (0.0, 5.0, 0.0, -100.0, 0.0, 0.0, 0.0)   # hand resting near the body
PREFERRED_POSTURE_DEG = (15.0, -25.0, 0.0, -60.0, 0.0, 0.0, 0.0)
# posture-noise std per joint (deg) and null-space weights: q3 (upper-arm roll) and q6 (wrist)
# are held near their preference (Tsai Fig. 13: two joints barely move in the demonstrations).
POSTURE_STD_DEG = (8.0, 8.0, 3.0, 8.0, 10.0, 3.0, 0.0)
POSTURE_WEIGHT = (1.0, 1.0, 4.0, 1.0, 1.0, 4.0, 0.0)
SAMPLE_HZ = 50.0
N_TRAIN_TRAJ_PER_LOC = 20
N_TEST_TRAJ_PER_LOC = 1


def bottle_locations() -> tuple[np.ndarray, np.ndarray]:
    """(9,3) training and (8,3) test grasp points (m)."""
    train = np.array([(x, TABLE_GRASP_Y, z) for z in TRAIN_Z for x in TRAIN_X])
    test = np.array([(x, TABLE_GRASP_Y, z) for x, z in TEST_XZ])
    return train, test


@dataclass
class ReachingDemos:
    q: np.ndarray          # (N, 7) rad
    p: np.ndarray          # (N, 3) m, = FK(q)
    t_s: np.ndarray        # (N,) time since the trajectory's start, s
    traj: np.ndarray       # (N,) trajectory id 0..n_traj-1
    loc: np.ndarray        # (N,) bottle location id: 0..8 train, 9..16 test
    train: np.ndarray      # (N,) bool: from a training location
    locations: np.ndarray  # (17, 3) grasp points, train then test
    path_err_m: np.ndarray  # (N,) |p - path target|: how closely the IK tracked the path
    seed: int

    def split(self, train: bool) -> tuple[np.ndarray, np.ndarray]:
        m = self.train if train else ~self.train
        return self.q[m], self.p[m]

    @property
    def n_traj(self) -> int:
        return int(self.traj.max()) + 1


def _min_jerk(s: np.ndarray) -> np.ndarray:
    return s ** 3 * (10.0 - 15.0 * s + 6.0 * s ** 2)


def reaching_demos(seed: int = 0, spec: ArmSpec = TSAI7) -> ReachingDemos:
    """Tsai 4.1-like demonstrations. Per trajectory (rng = default_rng(seed)):
    bottle placement jitter N(0, 1 cm) in x/z; initial pose INITIAL_POSE_DEG + N(0, 3 deg);
    duration U(0.9, 1.6) s sampled at 50 Hz; velocity-profile skew u -> u^k, k ~ U(0.8, 1.25);
    minimum-jerk Cartesian path from the initial hand point to the grasp point plus a
    bump 16 s^2 (1-s)^2 times a via offset (lift U(3, 10) cm up, N(0, 3 cm) sideways and
    forward); preferred posture PREFERRED_POSTURE_DEG + N(0, POSTURE_STD_DEG); q7 (no effect on
    the end point) turns min-jerk from its start to a grasp value N(0, 25 deg). Each sample's
    q is the posture-biased DLS solution warm-started from the previous sample."""
    if spec.n_joints != 7:
        raise ValueError("reaching_demos is defined for the 7-DOF tsai7 arm")
    rng = np.random.default_rng(seed)
    train_locs, test_locs = bottle_locations()
    locations = np.concatenate([train_locs, test_locs])
    plan = [(i, True) for i in range(9) for _ in range(N_TRAIN_TRAJ_PER_LOC)]
    plan += [(9 + i, False) for i in range(8) for _ in range(N_TEST_TRAJ_PER_LOC)]
    lo, hi = spec.limits()
    n_traj = len(plan)

    goal = np.empty((n_traj, 3))
    q_start = np.empty((n_traj, 7))
    q_pref = np.empty((n_traj, 7))
    q7_goal = np.empty(n_traj)
    dur = np.empty(n_traj)
    skew = np.empty(n_traj)
    via = np.empty((n_traj, 3))
    for j, (loc, _) in enumerate(plan):
        g = locations[loc].copy()
        g[[0, 2]] += rng.normal(0.0, 0.01, 2)
        goal[j] = g
        q_start[j] = np.clip((np.array(INITIAL_POSE_DEG) + rng.normal(0.0, 3.0, 7)) * DEG, lo, hi)
        q_pref[j] = np.clip((np.array(PREFERRED_POSTURE_DEG)
                             + rng.normal(0.0, 1.0, 7) * np.array(POSTURE_STD_DEG)) * DEG, lo, hi)
        q7_goal[j] = np.clip(rng.normal(0.0, 25.0) * DEG, lo[6], hi[6])
        dur[j] = rng.uniform(0.9, 1.6)
        skew[j] = rng.uniform(0.8, 1.25)
        via[j] = (rng.normal(0.0, 0.03), rng.uniform(0.03, 0.10), rng.normal(0.0, 0.03))

    q_now = torch.from_numpy(q_start)
    start_pt = fk_position(spec, q_now).numpy()
    n_steps = np.floor(dur * SAMPLE_HZ).astype(int) + 1
    w = torch.as_tensor(POSTURE_WEIGHT, dtype=torch.float64)
    qp = torch.from_numpy(q_pref)
    rows_q, rows_target, rows_j, rows_t = [], [], [], []
    for k in range(int(n_steps.max())):
        live = k < n_steps
        u = np.minimum(k / (n_steps - 1), 1.0) ** skew
        s = _min_jerk(u)
        bump = 16.0 * u ** 2 * (1.0 - u) ** 2
        target = start_pt + (goal - start_pt) * s[:, None] + via * bump[:, None]
        if k == 0:
            q_k = q_now
        else:
            q_k = dls_ik(spec, torch.from_numpy(target), q_now, q_pref=qp, w_pref=w,
                         posture_gain=0.05, iters=8, damping=0.01, max_step=0.1).q
        q_k = q_k.clone()
        q_k[:, 6] = torch.from_numpy(q_start[:, 6] + (q7_goal - q_start[:, 6]) * s)
        q_now = torch.where(torch.from_numpy(live)[:, None], q_k, q_now)
        idx = np.nonzero(live)[0]
        rows_q.append(q_now.numpy()[idx])
        rows_target.append(target[idx])
        rows_j.append(idx)
        rows_t.append(np.full(len(idx), k / SAMPLE_HZ))

    traj = np.concatenate(rows_j)
    order = np.lexsort((np.concatenate(rows_t), traj))
    q = np.concatenate(rows_q)[order]
    target = np.concatenate(rows_target)[order]
    traj = traj[order]
    t_s = np.concatenate(rows_t)[order]
    q = np.clip(q, lo, hi)
    p = fk_position(spec, torch.from_numpy(q)).numpy()
    loc = np.array([plan[j][0] for j in traj])
    is_train = np.array([plan[j][1] for j in traj])
    return ReachingDemos(q=q, p=p, t_s=t_s, traj=traj, loc=loc, train=is_train,
                         locations=locations, path_err_m=np.linalg.norm(p - target, axis=1),
                         seed=seed)


def uniform_joint_samples(n: int, seed: int, spec: ArmSpec = TSAI7) -> tuple[np.ndarray, np.ndarray]:
    """(q (n, dof) uniform in the limits, p (n, 3) = FK(q)), float64, rng = default_rng(seed)."""
    if n <= 0:
        raise ValueError(f"uniform_joint_samples: n must be positive, got {n}")
    lo, hi = spec.limits()
    q = lo + (hi - lo) * np.random.default_rng(seed).random((n, spec.n_joints))
    return q, fk_position(spec, torch.from_numpy(q)).numpy()


REST_POSE_DEG = (0.0, -30.0, 0.0, -60.0, 0.0, 0.0, 0.0)


@dataclass
class WorkspaceTargets:
    p: np.ndarray        # (M, 3) targets (= FK of uniform q), m
    q: np.ndarray        # (M, 7) IK labels (rad), |FK(q) - p| <= tol
    n_drawn: int         # targets drawn
    err_m: np.ndarray    # (M,) |FK(q) - p|
    from_rest: np.ndarray  # (M,) bool: label from the rest-pose branch (else: the filled-in ones)

    @property
    def n_filled(self) -> int:
        return int(np.count_nonzero(~self.from_rest))


def uniform_workspace_targets(n: int, seed: int, spec: ArmSpec = TSAI7, tol_m: float = 1e-4,
                              iters: int = 150, chunk: int = 50_000, fill_missed: bool = True) -> WorkspaceTargets:
    """Targets across the workspace with (as far as possible) single-valued labels:
    p = FK(q_uniform(seed)); label = posture-biased DLS from REST_POSE_DEG pulled toward
    REST_POSE_DEG (one consistent branch), then a polish without the pull; q7 = its rest value.
    Targets that branch misses by > tol_m (behind the body, at the limits: ~7 %) are, with
    fill_missed, labelled from their own sampled q instead, pulled toward the rest pose in the
    null space of the task (or, where that pull loses the target, the sampled q itself: an exact
    label), so nothing is dropped; without fill_missed they are dropped (n_drawn - len(p)).
    The sampled q7 is never a label: q7 does not move the end point."""
    q_all, p_all = uniform_joint_samples(n, seed, spec)
    rest = torch.as_tensor(np.array(REST_POSE_DEG[: spec.n_joints]) * DEG, dtype=torch.float64)
    keep_p, keep_q, keep_e, keep_r = [], [], [], []
    for s in range(0, n, chunk):
        tgt = torch.from_numpy(p_all[s:s + chunk])
        q0 = rest.expand(len(tgt), -1).clone()
        res = dls_ik(spec, tgt, q0, q_pref=rest, posture_gain=0.05, iters=iters,
                     damping=0.01, max_step=0.2)
        # polish without the posture pull so labels sit on the target
        res = dls_ik(spec, tgt, res.q, iters=10, damping=1e-4, max_step=0.05)
        q_lab, err = res.q.numpy().copy(), res.err_m.numpy().copy()
        ok = err <= tol_m
        from_rest = ok.copy()
        if fill_missed and not ok.all():
            miss = np.nonzero(~ok)[0]
            t_m = tgt[miss]
            alt = dls_ik(spec, t_m, torch.from_numpy(q_all[s:s + chunk][miss]), q_pref=rest, posture_gain=0.05,
                         iters=iters, damping=0.01, max_step=0.05)
            alt = dls_ik(spec, t_m, alt.q, iters=10, damping=1e-4, max_step=0.05)
            alt_q, alt_e = alt.q.numpy(), alt.err_m.numpy()
            stuck = alt_e > tol_m  # the pull lost the target: the sampled q itself is an exact label
            alt_q[stuck], alt_e[stuck] = q_all[s:s + chunk][miss][stuck], 0.0
            q_lab[miss], err[miss] = alt_q, alt_e
            ok = err <= tol_m
        if spec.name == "tsai7":  # q7 has a zero Jacobian column: keep it exactly at the rest value
            q_lab[:, 6] = rest[6].item()
        keep_p.append(p_all[s:s + chunk][ok])
        keep_q.append(q_lab[ok])
        keep_e.append(err[ok])
        keep_r.append(from_rest[ok])
    return WorkspaceTargets(p=np.concatenate(keep_p), q=np.concatenate(keep_q), n_drawn=n,
                            err_m=np.concatenate(keep_e), from_rest=np.concatenate(keep_r))


def plot_joint_distribution(q: np.ndarray, p: np.ndarray, out_path, title: str = "") -> None:
    """Tsai Figure 13: top row a histogram of each joint (deg), bottom row a 3D scatter of the
    end points coloured by that joint's value."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    n = q.shape[1]
    fig = plt.figure(figsize=(3.0 * n, 6.2))
    step = max(1, len(q) // 4000)
    for i in range(n):
        ax = fig.add_subplot(2, n, i + 1)
        ax.hist(np.degrees(q[:, i]), bins=40, color="tab:blue")
        ax.set_title(f"joint {i} (q{i + 1}), deg", fontsize=9)
        ax3 = fig.add_subplot(2, n, n + i + 1, projection="3d")
        sc = ax3.scatter(p[::step, 0], p[::step, 2], p[::step, 1], c=np.degrees(q[::step, i]),
                         s=2, cmap="viridis")
        ax3.set_xlabel("x"), ax3.set_ylabel("z (fwd)"), ax3.set_zlabel("y (up)")
        ax3.tick_params(labelsize=6)
        fig.colorbar(sc, ax=ax3, shrink=0.5, pad=0.12)
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(out_path, dpi=110)
    plt.close(fig)
