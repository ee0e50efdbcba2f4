"""The IK networks of the study (Tsai et al. 2021, section 3.2), in torch.

Every network maps a target position to joint angles. All of them work in
normalised units (the target z-scored, every joint z-scored with the training
set's statistics; `IKModel` holds those and speaks metres and radians) and
share one interface:

    net.teacher_forward(p, teacher) -> (B, n)  training: the ground-truth joints
        `teacher` (B, n, joint order) feed the joint functions (HNN inputs,
        RNN / attention inputs: teacher forcing, Tsai Figs. 3 and 6);
    net.infer(p) -> (B, n)  inference: every joint function sees the joints the
        network itself predicted before it (Tsai Figs. 4 and 7).

Joint order: the dependency models output joint `order[k]` at step k, so the
greedy order search (armloop.ik.order, Tsai Algorithm 1) can reorder them.
Outputs are always returned in joint-index order.

Architectures (width N is the sweep parameter; parameter counts grow ~N^2):
  * `MLP`: the single-MLP baseline, 3 -> N -> ... -> n (`depth` hidden layers, ReLU).
  * `HNN`: one MLP per stage; a stage is a group of joints (a single joint for
    Tsai's HNN, several for the first stage of Algorithm 1's candidates) and
    sees the target plus every joint of the earlier stages.
  * `RNN`: a GRU over the joint index. Initial state = a dense map of the target
    (Tsai Fig. 5: "the coordinate of target point as the initial state"); the
    input at step k is the previous joint (a start flag at step 0) and a one-hot
    of k (ours: it lets the one shared output head know which joint it emits).
  * `RNNSA`: the same GRU, then 4-head masked (causal) self-attention over its
    outputs with a per-head dimension of N/4; the GRU output and the attention
    output are concatenated before the head (Tsai Fig. 8).
  * `SAO`: self-attention only: the step inputs embedded to N, then 2 identical
    layers of two residual blocks, x + MHSA(x) (masked, 4 heads) and
    x + FF([x, f(target)]) with FF = dense, batch norm, ReLU, dense, batch norm
    (Tsai Fig. 9, section 3.2 D).

Masking: the output for step k depends only on the target and the joints of
steps < k, in training and in inference (tested by perturbing later inputs).
Batch norm in SAO keeps separate statistics per step (`StepBatchNorm`) so that
even in training mode no statistic mixes a step with a later one.
"""

from __future__ import annotations

import math
from typing import Optional, Sequence

import torch
from torch import nn

ARCHITECTURES = ("mlp", "hnn", "rnn", "rnn_sa", "sao")
JOINT_DEPENDENCY = ("hnn", "rnn", "rnn_sa", "sao")
LABELS = {"mlp": "single MLP", "hnn": "HNN", "rnn": "RNN", "rnn_sa": "RNN & SA", "sao": "SAO"}


def mlp(in_dim: int, out_dim: int, width: int, depth: int = 2) -> nn.Sequential:
    """`depth` hidden ReLU layers of `width`, linear output."""
    if depth < 1 or width < 1:
        raise ValueError(f"mlp: depth and width must be >= 1, got {depth}, {width}")
    layers: list[nn.Module] = []
    d = in_dim
    for _ in range(depth):
        layers += [nn.Linear(d, width), nn.ReLU()]
        d = width
    layers.append(nn.Linear(d, out_dim))
    return nn.Sequential(*layers)


def _check_order(order: Sequence[int], n: int) -> tuple:
    order = tuple(int(i) for i in order)
    if sorted(order) != list(range(n)):
        raise ValueError(f"order must be a permutation of 0..{n - 1}, got {order}")
    return order


class IKNet(nn.Module):
    """Base class: `teacher_forward` and `infer` in normalised units, joint-index order."""

    n_joints: int

    def teacher_forward(self, p: torch.Tensor, teacher: torch.Tensor) -> torch.Tensor:
        raise NotImplementedError

    def infer(self, p: torch.Tensor) -> torch.Tensor:
        raise NotImplementedError

    def forward(self, p: torch.Tensor, teacher: Optional[torch.Tensor] = None) -> torch.Tensor:
        return self.infer(p) if teacher is None else self.teacher_forward(p, teacher)

    def n_parameters(self) -> int:
        return sum(p.numel() for p in self.parameters())


class MLP(IKNet):
    def __init__(self, n_joints: int, width: int, depth: int = 2):
        super().__init__()
        self.n_joints = n_joints
        self.net = mlp(3, n_joints, width, depth)

    def teacher_forward(self, p, teacher):
        return self.net(p)

    def infer(self, p):
        return self.net(p)


class HNN(IKNet):
    """Hierarchical network: stage s is an MLP from (target, joints of stages < s) to its group."""

    def __init__(self, n_joints: int, width: int, depth: int = 2,
                 stages: Optional[Sequence[Sequence[int]]] = None):
        super().__init__()
        self.n_joints = n_joints
        if stages is None:
            stages = [[j] for j in range(n_joints)]
        self.stages = [tuple(int(j) for j in g) for g in stages]
        flat = [j for g in self.stages for j in g]
        _check_order(flat, n_joints)
        if any(len(g) == 0 for g in self.stages):
            raise ValueError("HNN: empty stage")
        self.order = tuple(flat)
        self.register_buffer("inverse", torch.argsort(torch.tensor(flat)), persistent=False)
        nets, seen = [], 0
        for g in self.stages:
            nets.append(mlp(3 + seen, len(g), width, depth))
            seen += len(g)
        self.nets = nn.ModuleList(nets)

    def _run(self, p, teacher):
        outs, known = [], []  # known: inputs of the next stage (teacher or own outputs)
        for g, net in zip(self.stages, self.nets):
            y = net(torch.cat([p] + known, dim=1))
            outs.append(y)
            known.append(teacher[:, list(g)] if teacher is not None else y)
        return torch.cat(outs, dim=1)[:, self.inverse]

    def teacher_forward(self, p, teacher):
        return self._run(p, teacher)

    def infer(self, p):
        return self._run(p, None)


def causal_mask(n: int, device=None) -> torch.Tensor:
    """(n, n) bool, True where attention is forbidden (a step attending to a later one)."""
    return torch.triu(torch.ones(n, n, dtype=torch.bool, device=device), diagonal=1)


class _Sequential(IKNet):
    """Common part of the models that run over the joint index in `order`."""

    def __init__(self, n_joints: int, order: Optional[Sequence[int]]):
        super().__init__()
        self.n_joints = n_joints
        self.order = _check_order(order if order is not None else range(n_joints), n_joints)
        self.register_buffer("order_t", torch.tensor(self.order), persistent=False)
        self.register_buffer("inverse", torch.argsort(torch.tensor(self.order)), persistent=False)
        self.step_dim = 2 + n_joints  # previous joint, start flag, one-hot step

    def step_inputs(self, teacher: torch.Tensor) -> torch.Tensor:
        """(B, n, 2 + n): at step k the joint of step k-1 (0 and a start flag at k = 0)."""
        b, n = teacher.shape[0], self.n_joints
        seq = teacher[:, self.order_t]
        prev = torch.cat([torch.zeros(b, 1, dtype=seq.dtype, device=seq.device), seq[:, :-1]], dim=1)
        start = torch.zeros(b, n, dtype=seq.dtype, device=seq.device)
        start[:, 0] = 1.0
        onehot = torch.eye(n, dtype=seq.dtype, device=seq.device).expand(b, n, n)
        return torch.cat([prev[..., None], start[..., None], onehot], dim=2)

    def sequence(self, p: torch.Tensor, x: torch.Tensor) -> torch.Tensor:
        """(B, n) outputs in step order from the target and the step inputs."""
        raise NotImplementedError

    def teacher_forward(self, p, teacher):
        return self.sequence(p, self.step_inputs(teacher))[:, self.inverse]

    def infer(self, p):
        # Autoregressive: step k is fixed once the steps before it are; n passes of the
        # causal model give exactly the chained outputs (cheap for n = 7).
        cur = torch.zeros(p.shape[0], self.n_joints, dtype=p.dtype, device=p.device)
        for k in range(self.n_joints):
            out = self.teacher_forward(p, cur)
            j = self.order[k]
            cur = cur.clone()
            cur[:, j] = out[:, j]
        return cur


class RNN(_Sequential):
    def __init__(self, n_joints: int, width: int, order=None):
        super().__init__(n_joints, order)
        self.init = nn.Sequential(nn.Linear(3, width), nn.Tanh())
        self.gru = nn.GRU(self.step_dim, width, batch_first=True)
        self.head = mlp(width, 1, width, depth=1)

    def recurrent(self, p, x):
        h0 = self.init(p)[None]
        out, _ = self.gru(x, h0)
        return out

    def sequence(self, p, x):
        return self.head(self.recurrent(p, x))[..., 0]


class RNNSA(RNN):
    """GRU, then masked 4-head self-attention over its outputs; both concatenated."""

    HEADS = 4

    def __init__(self, n_joints: int, width: int, order=None):
        if width % self.HEADS:
            raise ValueError(f"rnn_sa: width must be a multiple of {self.HEADS}, got {width}")
        super().__init__(n_joints, width, order)
        # nn.MultiheadAttention splits embed_dim over the heads: N/4 per head (Tsai 3.2 C).
        self.attn = nn.MultiheadAttention(width, self.HEADS, batch_first=True)
        self.head = mlp(2 * width, 1, width, depth=1)
        self.register_buffer("mask", causal_mask(n_joints), persistent=False)

    def sequence(self, p, x):
        h = self.recurrent(p, x)
        a, _ = self.attn(h, h, h, attn_mask=self.mask, need_weights=False)
        return self.head(torch.cat([h, a], dim=2))[..., 0]


class StepBatchNorm(nn.Module):
    """Batch norm over (B, steps, F) with statistics per step and feature."""

    def __init__(self, steps: int, features: int):
        super().__init__()
        self.bn = nn.BatchNorm1d(steps * features)

    def forward(self, x):
        b, t, f = x.shape
        return self.bn(x.reshape(b, t * f)).reshape(b, t, f)


class _SAOLayer(nn.Module):
    def __init__(self, steps: int, width: int, heads: int):
        super().__init__()
        self.attn = nn.MultiheadAttention(width, heads, batch_first=True)
        self.ff1 = nn.Linear(2 * width, width)
        self.bn1 = StepBatchNorm(steps, width)
        self.ff2 = nn.Linear(width, width)
        self.bn2 = StepBatchNorm(steps, width)

    def forward(self, x, target_features, mask):
        a, _ = self.attn(x, x, x, attn_mask=mask, need_weights=False)
        x = x + a
        f = target_features[:, None, :].expand(-1, x.shape[1], -1)
        y = torch.relu(self.bn1(self.ff1(torch.cat([x, f], dim=2))))
        return x + self.bn2(self.ff2(y))


class SAO(_Sequential):
    HEADS = 4
    LAYERS = 2

    def __init__(self, n_joints: int, width: int, order=None):
        if width % self.HEADS:
            raise ValueError(f"sao: width must be a multiple of {self.HEADS}, got {width}")
        super().__init__(n_joints, order)
        self.embed = nn.Linear(self.step_dim, width)
        self.target = nn.Sequential(nn.Linear(3, width), nn.ReLU())
        self.layers = nn.ModuleList(_SAOLayer(n_joints, width, self.HEADS) for _ in range(self.LAYERS))
        self.head = nn.Linear(width, 1)
        self.register_buffer("mask", causal_mask(n_joints), persistent=False)

    def sequence(self, p, x):
        f = self.target(p)
        h = self.embed(x)
        for layer in self.layers:
            h = layer(h, f, self.mask)
        return self.head(h)[..., 0]


def build(arch: str, n_joints: int, width: int, order: Optional[Sequence[int]] = None,
          depth: int = 2, stages=None) -> IKNet:
    """One of ARCHITECTURES at width N (order: joint output order; stages: HNN groups)."""
    if arch == "mlp":
        return MLP(n_joints, width, depth)
    if arch == "hnn":
        if stages is None and order is not None:
            stages = [[j] for j in _check_order(order, n_joints)]
        return HNN(n_joints, width, depth, stages)
    if arch == "rnn":
        return RNN(n_joints, width, order)
    if arch == "rnn_sa":
        return RNNSA(n_joints, width, order)
    if arch == "sao":
        return SAO(n_joints, width, order)
    raise ValueError(f"unknown architecture {arch!r}: one of {', '.join(ARCHITECTURES)}")


# --- losses -----------------------------------------------------------------------------------

def mae_loss(q_pred: torch.Tensor, q_true: torch.Tensor) -> torch.Tensor:
    """Tsai: mean absolute joint error (rad)."""
    return (q_pred - q_true).abs().mean()


def sin2_loss(q_pred: torch.Tensor, q_true: torch.Tensor) -> torch.Tensor:
    """Revez eq. 5.13: mean sin^2(delta/2); 0 at delta = 0 (mod 2 pi), 1 at delta = pi."""
    return torch.sin(0.5 * (q_pred - q_true)).pow(2).mean()


LOSSES = {"mae": mae_loss, "sin2": sin2_loss}


def get_loss(name: str):
    if name not in LOSSES:
        raise ValueError(f"unknown loss {name!r}: mae (Tsai) or sin2 (Revez)")
    return LOSSES[name]


def sin2_of_degrees(deg: float) -> float:
    """The sin^2 loss of a constant error of `deg` degrees (Revez's 5 deg ~ 1.9e-3)."""
    return math.sin(math.radians(deg) / 2.0) ** 2


class IKModel(nn.Module):
    """A network plus its normalisation: target (m) -> joints (rad)."""

    def __init__(self, net: IKNet, p_mean, p_std, q_mean, q_std):
        super().__init__()
        self.net = net
        for name, v in (("p_mean", p_mean), ("p_std", p_std), ("q_mean", q_mean), ("q_std", q_std)):
            self.register_buffer(name, torch.as_tensor(v, dtype=torch.float32).clone())

    def norm_p(self, p):
        return (p - self.p_mean) / self.p_std

    def norm_q(self, q):
        return (q - self.q_mean) / self.q_std

    def denorm_q(self, qn):
        return qn * self.q_std + self.q_mean

    def teacher_forward(self, p, q_true):
        """Training pass (rad): every joint function sees the ground-truth joints."""
        return self.denorm_q(self.net.teacher_forward(self.norm_p(p), self.norm_q(q_true)))

    def forward(self, p):
        """Inference (rad), chained on the network's own outputs."""
        return self.denorm_q(self.net.infer(self.norm_p(p)))
