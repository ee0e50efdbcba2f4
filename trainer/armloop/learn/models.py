"""The paper's recurrent inverse-dynamics network (Patel et al., section 3.2).

    sequenceInputLayer(6) -> lstmLayer(200) | gruLayer(200) -> fullyConnectedLayer(50)
      -> dropoutLayer(0.5) -> fullyConnectedLayer(2) -> regressionLayer

Input: [q1, q2, dq1, dq2, qdd1, qdd2] per time step; output: the joint torques
[tau1, tau2] (N m) per time step. The z-score statistics (eq. 28) live in the
model as float32 buffers, set from the training set, so a saved model carries
its own normalisation: forward() takes raw features and returns torque in N m;
inside, the network sees normalised inputs and predicts normalised torque.

Contract (the C exporter reads these names): `rnn` (torch.nn.LSTM or
torch.nn.GRU, one layer, batch_first, hidden 200; `weight_ih_l0`,
`weight_hh_l0`, `bias_ih_l0`, `bias_hh_l0` in PyTorch's gate order: LSTM
i, f, g, o; GRU r, z, n), `fc` (Linear 200 -> 50), `dropout`, `head` (Linear
50 -> 2), buffers `input_mean`, `input_std` (6,), `output_mean`,
`output_std` (2,).

Initialisation is MATLAB's for that layer stack, which is what the paper ran:
Glorot (xavier_uniform) input weights of the recurrent layer and Glorot
weights of both fully connected layers (the paper: "Glorot is used as an
input weight initializer for recurrent and fully connected layers"),
orthogonal recurrent weights (MATLAB's RecurrentWeightsInitializer default),
zero biases except the LSTM forget gate's, which starts at 1 (MATLAB's
'unit-forget-gate'). PyTorch has two bias vectors per layer where MATLAB has
one; the forget-gate 1 goes into bias_ih, bias_hh stays 0, so their sum is
MATLAB's bias.
"""

from __future__ import annotations

import subprocess
from pathlib import Path
from typing import Any, Optional, Union

import torch
from torch import nn

FORMAT = "armloop-inverse-dynamics-rnn/1"
CELLS = ("lstm", "gru")

# LSTM state is (h, c), GRU state is h; each (num_layers=1, B, hidden).
State = Union[torch.Tensor, tuple[torch.Tensor, torch.Tensor], None]


class InverseDynamicsRNN(nn.Module):
    def __init__(self, cell: str = "lstm", input_size: int = 6, hidden: int = 200, fc: int = 50,
                 dropout: float = 0.5, outputs: int = 2) -> None:
        super().__init__()
        if cell not in CELLS:
            raise ValueError(f"cell must be one of {CELLS}, got {cell!r}")
        self.cell = cell
        self.sizes = {"input_size": input_size, "hidden": hidden, "fc": fc, "dropout": dropout,
                      "outputs": outputs}
        rnn_cls = nn.LSTM if cell == "lstm" else nn.GRU
        self.rnn = rnn_cls(input_size, hidden, num_layers=1, batch_first=True)
        self.fc = nn.Linear(hidden, fc)
        self.dropout = nn.Dropout(dropout)
        # No activation between fc and head: the paper's MATLAB stack is
        # fullyConnected(50) -> dropout(0.5) -> fullyConnected(2) with no
        # nonlinearity in between, so fc and head compose to one affine map
        # (dropout aside). Kept as published; the nonlinearity is all in the cell.
        self.head = nn.Linear(fc, outputs)
        self.register_buffer("input_mean", torch.zeros(input_size, dtype=torch.float32))
        self.register_buffer("input_std", torch.ones(input_size, dtype=torch.float32))
        self.register_buffer("output_mean", torch.zeros(outputs, dtype=torch.float32))
        self.register_buffer("output_std", torch.ones(outputs, dtype=torch.float32))
        self.reset_parameters()

    def reset_parameters(self) -> None:
        h = self.rnn.hidden_size
        with torch.no_grad():
            nn.init.xavier_uniform_(self.rnn.weight_ih_l0)
            nn.init.orthogonal_(self.rnn.weight_hh_l0)
            self.rnn.bias_ih_l0.zero_()
            self.rnn.bias_hh_l0.zero_()
            if self.cell == "lstm":
                self.rnn.bias_ih_l0[h:2 * h] = 1.0  # gate order i, f, g, o
            for layer in (self.fc, self.head):
                nn.init.xavier_uniform_(layer.weight)
                layer.bias.zero_()

    # -- normalisation -------------------------------------------------
    def set_normalisation(self, input_mean, input_std, output_mean, output_std) -> None:
        """Stores z-score statistics (any array-like); a zero std becomes 1."""
        for name, value in (("input_mean", input_mean), ("input_std", input_std),
                            ("output_mean", output_mean), ("output_std", output_std)):
            buf = getattr(self, name)
            v = torch.as_tensor(value, dtype=torch.float32).reshape(buf.shape)
            if name.endswith("std"):
                v = torch.where(v > 0, v, torch.ones_like(v))
            buf.copy_(v)

    def fit_normalisation(self, features, targets) -> None:
        """Sets the statistics from (N, 6) features and (N, 2) targets (float64 arithmetic)."""
        x = torch.as_tensor(features, dtype=torch.float64)
        y = torch.as_tensor(targets, dtype=torch.float64)
        self.set_normalisation(x.mean(0), x.std(0, unbiased=False), y.mean(0), y.std(0, unbiased=False))

    def normalise_input(self, x_raw: torch.Tensor) -> torch.Tensor:
        return (x_raw - self.input_mean) / self.input_std

    def normalise_output(self, tau: torch.Tensor) -> torch.Tensor:
        return (tau - self.output_mean) / self.output_std

    def denormalise_output(self, y: torch.Tensor) -> torch.Tensor:
        return y * self.output_std + self.output_mean

    # -- the network ---------------------------------------------------
    def forward_normalised(self, x: torch.Tensor, state: State = None) -> tuple[torch.Tensor, State]:
        """Normalised (B, T, 6) in, normalised torque (B, T, 2) out: what training fits."""
        h, state = self.rnn(x, state)
        return self.head(self.dropout(self.fc(h))), state

    def forward(self, x_raw: torch.Tensor, state: State = None) -> tuple[torch.Tensor, State]:
        """Raw features (B, T, 6) -> torque (B, T, 2) in N m, and the state after the last step.
        state None is the zero state, as the firmware starts every tracking run."""
        y, state = self.forward_normalised(self.normalise_input(x_raw), state)
        return self.denormalise_output(y), state

    def step(self, x_raw: torch.Tensor, state: State = None) -> tuple[torch.Tensor, State]:
        """One tick: raw features (B, 6) -> torque (B, 2), the next state."""
        tau, state = self.forward(x_raw.unsqueeze(1), state)
        return tau.squeeze(1), state

    def zero_state(self, batch: int = 1, device=None) -> State:
        h = torch.zeros(1, batch, self.rnn.hidden_size, device=device)
        return (h, torch.zeros_like(h)) if self.cell == "lstm" else h


def git_commit() -> Optional[str]:
    """HEAD of the repository and whether tracked files differ ("<sha>" or "<sha>-dirty");
    read-only (no optional index locks)."""
    repo = Path(__file__).resolve().parents[3]
    env = {"GIT_OPTIONAL_LOCKS": "0", "PATH": "/usr/bin:/bin:/usr/local/bin"}
    try:
        sha = subprocess.run(["git", "rev-parse", "HEAD"], cwd=repo, env=env, capture_output=True,
                             text=True, timeout=10, check=True).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=repo, env=env,
                               capture_output=True, text=True, timeout=10).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return None
    return sha + ("-dirty" if dirty else "")


def model_payload(model: InverseDynamicsRNN, meta: dict) -> dict[str, Any]:
    return {"format": FORMAT, "cell": model.cell, "sizes": dict(model.sizes),
            "state_dict": {k: v.detach().cpu().clone() for k, v in model.state_dict().items()},
            "meta": {"torch_version": str(torch.__version__), **meta}}


def save_model(model: InverseDynamicsRNN, path: Path, meta: Optional[dict] = None) -> Path:
    """Writes a torch file: format, cell, sizes, state_dict (CPU tensors) and meta (config,
    dataset_sha256, seed, torch_version, git_commit, metrics, ... whatever the caller has)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    meta = dict(meta or {})
    meta.setdefault("git_commit", git_commit())
    tmp = path.with_name(path.name + ".tmp")
    torch.save(model_payload(model, meta), tmp)
    tmp.replace(path)
    return path


def model_from_payload(payload: dict) -> InverseDynamicsRNN:
    if payload.get("format") != FORMAT:
        raise ValueError(f"not an armloop model file (format {payload.get('format')!r}, expected {FORMAT!r})")
    model = InverseDynamicsRNN(payload["cell"], **payload["sizes"])
    model.load_state_dict(payload["state_dict"])
    return model


def load_model(path: Path, map_location: str = "cpu") -> tuple[InverseDynamicsRNN, dict]:
    """(model in eval mode, meta). Reads model files and training checkpoints alike."""
    payload = torch.load(Path(path), map_location=map_location, weights_only=True)
    model = model_from_payload(payload)
    model.eval()
    return model, payload["meta"]
