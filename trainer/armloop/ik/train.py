"""Training and evaluating the IK study's networks (Tsai et al. section 4.1).

What is the paper's: Adam, batch 4096, MAE loss on the joints, the five
learning rates 0.00025 .. 0.004 with the best one kept per model, the metric
(average distance between the target and the FK of the predicted joints).

What is ours, and why:
  * Epochs. Tsai trains 2000 epochs on a GPU; on one CPU thread of this
    2-core machine the whole report must fit in minutes, so a budget
    (armloop.ik.report.BUDGETS) fixes the epochs, and the learning rate decays
    by a half cosine to a tenth of its start (the usual remedy for a short
    schedule; `final_lr_fraction=1.0` gives the paper's constant rate, not
    compared here).
  * Loss on radians: the networks work in z-scored units, the loss is taken on
    the denormalised joints (rad), so every joint weighs by its angle, as an MAE
    on raw joint values does.
  * Model selection: the learning rate is picked on the distance error of a
    validation split (whole training trajectories held out), not on the test
    set; the test trajectories are only for the reported numbers.
  * Determinism: one torch thread, a seed for weights and batch order.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Optional, Sequence

import numpy as np
import torch

from armloop.ik import nets
from armloop.ik.arms import ArmSpec
from armloop.ik.kinematics import fk_position

PAPER_EPOCHS = 2000
PAPER_BATCH = 4096


@dataclass
class Split:
    """Targets p (N, 3) m and joints q (N, n) rad, float32 tensors."""

    p: torch.Tensor
    q: torch.Tensor

    def __post_init__(self):
        self.p = torch.as_tensor(np.asarray(self.p), dtype=torch.float32)
        self.q = torch.as_tensor(np.asarray(self.q), dtype=torch.float32)
        if self.p.ndim != 2 or self.p.shape[1] != 3 or self.q.ndim != 2 or len(self.q) != len(self.p):
            raise ValueError(f"split: p must be (N, 3) and q (N, n), got {tuple(self.p.shape)}, "
                             f"{tuple(self.q.shape)}")

    def __len__(self) -> int:
        return len(self.p)

    def subset(self, idx) -> "Split":
        return Split(self.p[idx], self.q[idx])


@dataclass
class StudyData:
    """The data of one study: the arm, training / validation / test splits and extra
    evaluation sets (name -> Split, e.g. uniform targets)."""

    spec: ArmSpec
    train: Split
    val: Split
    test: Split
    extra: dict = field(default_factory=dict)
    notes: dict = field(default_factory=dict)


@dataclass(frozen=True)
class TrainConfig:
    epochs: int = 100
    batch: int = PAPER_BATCH
    lr: float = 0.001
    loss: str = "mae"
    seed: int = 0
    final_lr_fraction: float = 0.1  # half-cosine decay to lr * this (1.0: constant, the paper's)


@dataclass
class Trained:
    arch: str
    width: int
    model: nets.IKModel
    params: int
    config: TrainConfig
    seconds: float
    final_loss: float
    errors_m: dict  # split name -> mean distance error (m)

    def summary(self) -> dict:
        return {"arch": self.arch, "width": self.width, "params": self.params, "lr": self.config.lr,
                "epochs": self.config.epochs, "batch": self.config.batch, "loss": self.config.loss,
                "seconds": round(self.seconds, 2), "final_loss": self.final_loss,
                "errors_mm": {k: v * 1000.0 for k, v in self.errors_m.items()}}


def make_model(net: nets.IKNet, train: Split) -> nets.IKModel:
    p_std = train.p.std(0).clamp_min(1e-6)
    q_std = train.q.std(0).clamp_min(1e-6)
    return nets.IKModel(net, train.p.mean(0), p_std, train.q.mean(0), q_std)


def fit(model: nets.IKModel, train: Split, cfg: TrainConfig) -> float:
    """Adam on the teacher-forced pass; returns the last epoch's mean loss."""
    loss_fn = nets.get_loss(cfg.loss)
    gen = torch.Generator().manual_seed(cfg.seed)
    opt = torch.optim.Adam(model.parameters(), lr=cfg.lr)
    n = len(train)
    batch = min(cfg.batch, n)
    steps_per_epoch = max(1, math.ceil(n / batch))
    total = cfg.epochs * steps_per_epoch
    step = 0
    last = float("nan")
    model.train()
    for _epoch in range(cfg.epochs):
        perm = torch.randperm(n, generator=gen)
        acc, count = 0.0, 0
        for s in range(steps_per_epoch):
            idx = perm[s * batch:(s + 1) * batch]
            if len(idx) < 2:  # batch norm needs two samples
                continue
            frac = step / max(1, total - 1)
            scale = cfg.final_lr_fraction + (1 - cfg.final_lr_fraction) * 0.5 * (1 + math.cos(math.pi * frac))
            for g in opt.param_groups:
                g["lr"] = cfg.lr * scale
            p, q = train.p[idx], train.q[idx]
            loss = loss_fn(model.teacher_forward(p, q), q)
            opt.zero_grad(set_to_none=True)
            loss.backward()
            opt.step()
            acc += float(loss.detach()) * len(idx)
            count += len(idx)
            step += 1
        last = acc / max(1, count)
    model.eval()
    return last


@torch.no_grad()
def predict(model: nets.IKModel, p: torch.Tensor, chunk: int = 16384) -> torch.Tensor:
    model.eval()
    return torch.cat([model(p[i:i + chunk]) for i in range(0, len(p), chunk)])


@torch.no_grad()
def distance_errors(model: nets.IKModel, spec: ArmSpec, split: Split) -> torch.Tensor:
    """(N,) distance (m) between each target and the FK of the predicted joints (float64 FK)."""
    q = predict(model, split.p).double()
    return torch.linalg.norm(fk_position(spec, q) - split.p.double(), dim=1)


def mean_distance_error(model, spec, split) -> float:
    return float(distance_errors(model, spec, split).mean())


@torch.no_grad()
def mean_angle_error_deg(model: nets.IKModel, split: Split) -> float:
    """Mean |wrapped joint error| (deg) over joints and samples (Revez's 5 deg criterion)."""
    d = predict(model, split.p) - split.q
    d = torch.atan2(torch.sin(d), torch.cos(d))
    return float(torch.rad2deg(d.abs()).mean())


def train_one(data: StudyData, arch: str, width: int, cfg: TrainConfig,
              order: Optional[Sequence[int]] = None, stages=None, depth: int = 2,
              eval_splits: Sequence[str] = ("val", "test")) -> Trained:
    """Build, train and evaluate one network (the errors are mean distance errors in m)."""
    torch.manual_seed(cfg.seed)
    n = data.train.q.shape[1]
    net = nets.build(arch, n, width, order=order, depth=depth, stages=stages)
    model = make_model(net, data.train)
    t0 = time.perf_counter()
    final = fit(model, data.train, cfg)
    seconds = time.perf_counter() - t0
    errors = {}
    for name in eval_splits:
        split = getattr(data, name, None) if name in ("train", "val", "test") else data.extra.get(name)
        if split is not None and len(split):
            errors[name] = mean_distance_error(model, data.spec, split)
    return Trained(arch, width, model, net.n_parameters(), cfg, seconds, final, errors)


def tsai_study_data(seed: int = 0, val_per_location: int = 2, n_uniform: int = 5000,
                    max_train: Optional[int] = None) -> StudyData:
    """Tsai 4.1's data (armloop.ik.data.reaching_demos): the 9 training locations' trajectories
    less `val_per_location` whole trajectories per location (validation), the 8 test locations'
    trajectories (test), and `n_uniform` targets of uniform joint samples ("uniform": across the
    whole workspace, far outside the demonstrations; a harder, out-of-distribution check).
    max_train: keep every k-th training sample so at most this many remain (tiny budgets)."""
    from armloop.ik.arms import TSAI7
    from armloop.ik.data import reaching_demos, uniform_joint_samples

    demos = reaching_demos(seed)
    val_mask = np.zeros(len(demos.q), dtype=bool)
    if val_per_location > 0:
        for loc in np.unique(demos.loc[demos.train]):
            trajs = np.unique(demos.traj[demos.train & (demos.loc == loc)])
            val_mask |= np.isin(demos.traj, trajs[-val_per_location:])
    train_mask = demos.train & ~val_mask
    test_mask = ~demos.train
    idx = np.nonzero(train_mask)[0]
    if max_train is not None and len(idx) > max_train:
        idx = idx[:: math.ceil(len(idx) / max_train)]
    uq, up = uniform_joint_samples(n_uniform, seed + 1)
    return StudyData(
        spec=TSAI7,
        train=Split(demos.p[idx], demos.q[idx]),
        val=Split(demos.p[val_mask], demos.q[val_mask]),
        test=Split(demos.p[test_mask], demos.q[test_mask]),
        extra={"uniform": Split(up, uq)},
        notes={"demos_seed": seed, "train_samples": int(len(idx)), "val_samples": int(val_mask.sum()),
               "test_samples": int(test_mask.sum()), "uniform_samples": n_uniform,
               "train_trajectories": int(len(np.unique(demos.traj[idx]))),
               "val_trajectories": int(len(np.unique(demos.traj[val_mask]))),
               "test_trajectories": int(len(np.unique(demos.traj[test_mask]))),
               "all_train_q": demos.q[demos.train], "all_train_p": demos.p[demos.train]})
