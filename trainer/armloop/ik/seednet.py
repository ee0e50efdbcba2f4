"""The IK seed network: target position (m) -> joint angles (rad), a chain of MLP
stages (one stage = a single MLP; several = an HNN, Tsai 3.2 A), trained on the
uniform-workspace set with consistent-branch labels (armloop.ik.data). Its job
is to land the firmware's LM refinement in the right basin, quickly (~1 us).

The forward pass is the firmware's arithmetic (firmware/nn/src/ik_seed.c):
normalisation in float64, layers in float32 with ReLU between them,
de-normalisation in float64, clamp to the joint limits; joints no stage writes
(q7 of tsai7, which does not move the end point) keep q_default.
"""

from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass
from typing import Optional, Sequence

import numpy as np
import torch
from torch import nn

from armloop.ik.arms import TSAI7, ArmSpec
from armloop.ik.kinematics import fk_position


class SeedStage(nn.Module):
    """One MLP: [x, y, z, q[input_joints]] -> q[output_joints]."""

    def __init__(self, input_joints: Sequence[int], output_joints: Sequence[int], hidden: Sequence[int]):
        super().__init__()
        self.input_joints = [int(j) for j in input_joints]
        self.output_joints = [int(j) for j in output_joints]
        n_in, n_out = 3 + len(self.input_joints), len(self.output_joints)
        widths = [n_in, *[int(h) for h in hidden], n_out]
        self.layers = nn.ModuleList(nn.Linear(a, b) for a, b in zip(widths[:-1], widths[1:]))
        self.register_buffer("input_mean", torch.zeros(n_in, dtype=torch.float64))
        self.register_buffer("input_inv_std", torch.ones(n_in, dtype=torch.float64))
        self.register_buffer("output_mean", torch.zeros(n_out, dtype=torch.float64))
        self.register_buffer("output_std", torch.ones(n_out, dtype=torch.float64))

    @property
    def n_inputs(self) -> int:
        return 3 + len(self.input_joints)

    def stage_input(self, target: torch.Tensor, q: torch.Tensor) -> torch.Tensor:
        parts = [target.double()]
        if self.input_joints:
            parts.append(q[:, self.input_joints].double())
        return torch.cat(parts, dim=1)

    def forward_normalised(self, v: torch.Tensor) -> torch.Tensor:
        """Normalised output y (float32) of the raw stage input v (float64)."""
        h = ((v - self.input_mean) * self.input_inv_std).float()
        for i, layer in enumerate(self.layers):
            h = layer(h)
            if i + 1 < len(self.layers):
                h = torch.relu(h)
        return h

    def hidden_activations(self, v: torch.Tensor) -> list[torch.Tensor]:
        """Post-ReLU outputs of every hidden layer (calibration of the s8 scales)."""
        h = ((v - self.input_mean) * self.input_inv_std).float()
        acts = []
        for layer in self.layers[:-1]:
            h = torch.relu(layer(h))
            acts.append(h)
        return acts


class IkSeedNet(nn.Module):
    def __init__(self, spec: ArmSpec, stages: Sequence[Sequence[int]], hidden: Sequence[int],
                 q_default: Optional[np.ndarray] = None):
        super().__init__()
        self.arm = spec.name
        self.n_joints = spec.n_joints
        self.hidden = [int(h) for h in hidden]
        self.stage_joints = [[int(j) for j in s] for s in stages]
        seen: list[int] = []
        mods = []
        for out_j in self.stage_joints:
            if not out_j or any(j in seen or not 0 <= j < spec.n_joints for j in out_j):
                raise ValueError(f"stages must write distinct joints in 0..{spec.n_joints - 1}: {stages}")
            mods.append(SeedStage(list(seen), out_j, hidden))
            seen += out_j
        self.stages = nn.ModuleList(mods)
        lo, hi = spec.limits()
        qd = np.zeros(spec.n_joints) if q_default is None else np.asarray(q_default, np.float64)
        self.register_buffer("q_default", torch.as_tensor(qd, dtype=torch.float64))
        self.register_buffer("q_lower", torch.as_tensor(lo, dtype=torch.float64))
        self.register_buffer("q_upper", torch.as_tensor(hi, dtype=torch.float64))

    def forward(self, target: torch.Tensor, teacher_q: Optional[torch.Tensor] = None) -> torch.Tensor:
        """q (B, n) float64. teacher_q: ground-truth joints fed to later stages (HNN training)."""
        b = target.shape[0]
        q = self.q_default.expand(b, -1).clone()
        for st in self.stages:
            src = q if teacher_q is None else teacher_q
            y = st.forward_normalised(st.stage_input(target, src))
            val = y.double() * st.output_std + st.output_mean
            q[:, st.output_joints] = torch.maximum(torch.minimum(val, self.q_upper[st.output_joints]),
                                                   self.q_lower[st.output_joints])
        return q

    def n_params(self) -> int:
        return sum(p.numel() for p in self.parameters())

    def describe(self) -> str:
        parts = []
        for st in self.stages:
            widths = [st.n_inputs] + [l.out_features for l in st.layers]
            parts.append("->".join(map(str, widths)) + f" (joints {[j + 1 for j in st.output_joints]})")
        return " | ".join(parts)


@dataclass
class SeedTrainConfig:
    hidden: tuple = (64, 64, 64)
    stages: tuple = ((0, 1, 2, 3, 4, 5),)   # joint indices per stage; q7 (index 6) keeps q_default
    epochs: int = 60
    batch: int = 512
    lr: float = 3e-3
    fk_weight: float = 3.0        # weight of |FK(q) - p| / 1 cm beside the joint L1 (normalised)
    seed: int = 0


def fit_normalisation(model: IkSeedNet, p: np.ndarray, q: np.ndarray) -> None:
    tp = torch.as_tensor(p, dtype=torch.float64)
    tq = torch.as_tensor(q, dtype=torch.float64)
    for st in model.stages:
        v = st.stage_input(tp, tq)
        st.input_mean.copy_(v.mean(0))
        st.input_inv_std.copy_(1.0 / v.std(0).clamp_min(1e-6))
        y = tq[:, st.output_joints]
        st.output_mean.copy_(y.mean(0))
        st.output_std.copy_(y.std(0).clamp_min(1e-6))


def train_seed(p: np.ndarray, q: np.ndarray, cfg: SeedTrainConfig, spec: ArmSpec = TSAI7,
               log=print) -> tuple[IkSeedNet, dict]:
    """Adam, cosine learning-rate decay, fixed epochs (deterministic: one torch thread, seeded)."""
    torch.set_num_threads(1)
    torch.manual_seed(cfg.seed)
    model = IkSeedNet(spec, cfg.stages, cfg.hidden)
    fit_normalisation(model, p, q)
    tp = torch.as_tensor(p, dtype=torch.float64)
    tq = torch.as_tensor(q, dtype=torch.float64)
    opt = torch.optim.Adam(model.parameters(), lr=cfg.lr)
    n = len(tp)
    steps = cfg.epochs * math.ceil(n / cfg.batch)
    sched = torch.optim.lr_scheduler.OneCycleLR(opt, max_lr=cfg.lr, total_steps=steps, pct_start=0.05)
    gen = torch.Generator().manual_seed(cfg.seed)
    t0 = time.perf_counter()
    history = []
    for epoch in range(cfg.epochs):
        perm = torch.randperm(n, generator=gen)
        tot = 0.0
        for s in range(0, n, cfg.batch):
            idx = perm[s:s + cfg.batch]
            tgt, lab = tp[idx], tq[idx]
            loss = 0.0
            q_pred = model.q_default.expand(len(idx), -1).clone()
            for st in model.stages:
                y = st.forward_normalised(st.stage_input(tgt, lab))  # teacher forcing (HNN training)
                y_true = ((lab[:, st.output_joints] - st.output_mean) / st.output_std).float()
                loss = loss + (y - y_true).abs().mean()
                q_pred[:, st.output_joints] = y.double() * st.output_std + st.output_mean
            if cfg.fk_weight > 0:
                dist = (fk_position(spec, q_pred) - tgt).norm(dim=1)
                loss = loss + cfg.fk_weight * (dist / 0.01).mean().float()
            opt.zero_grad()
            loss.backward()
            opt.step()
            sched.step()
            tot += float(loss.detach()) * len(idx)
        history.append(tot / n)
        if log and (epoch % 10 == 0 or epoch == cfg.epochs - 1):
            log(f"[ik-seed] epoch {epoch + 1}/{cfg.epochs} loss {tot / n:.4f} ({time.perf_counter() - t0:.0f} s)")
    model.eval()
    return model, {"loss_history": history, "train_seconds": time.perf_counter() - t0,
                   "config": asdict(cfg), "n_params": model.n_params(), "architecture": model.describe()}


def distance_errors_m(spec: ArmSpec, q: np.ndarray, p: np.ndarray) -> np.ndarray:
    return (fk_position(spec, torch.as_tensor(q, dtype=torch.float64))
            - torch.as_tensor(p, dtype=torch.float64)).norm(dim=1).numpy()


def error_summary_mm(err_m: np.ndarray) -> dict:
    e = np.asarray(err_m) * 1e3
    return {"mean_mm": float(e.mean()), "median_mm": float(np.median(e)), "p90_mm": float(np.percentile(e, 90)),
            "p99_mm": float(np.percentile(e, 99)), "max_mm": float(e.max()), "n": int(e.size)}


@torch.no_grad()
def predict(model: IkSeedNet, p: np.ndarray) -> np.ndarray:
    return model(torch.as_tensor(np.asarray(p, np.float64))).numpy()
