"""Post-training int8 quantisation of an InverseDynamicsRNN (docs/nn_runtime.md, int8 path).

    q = quantize_model(model, calibration_inputs)   # list of (T, 6) raw feature arrays
    tau_s8, head_acc = intref.run_s8(q, x_raw)

Weights: per output row symmetric int8, s_w[c] = max_k |W[c,k]| / 127 (a zero row: 1),
W_q = clamp(round_half_even(W / s_w), -127, 127). Biases int32 at the scale of the
accumulator they join. Activation scales: s_x = 99.99th percentile of |z| over the
calibration inputs / 127; s_h = 1/128 fixed; s_fc = max |fc(h)| over the calibration
sequences run through the float model (zero state, whole sequences, eval mode) / 127.

One exporter-side rule the page leaves open (the C side never sees it, it only changes
which integers are written): a bias too large for its int32 accumulator (|b / (s_w s_in)| >
2^31 - 1 - in * 127 * 128, only possible for a row of near-zero weights) widens that row's
s_w to fit, instead of overflowing; such rows are counted in `QuantizedRNN.notes`.
"""

from __future__ import annotations

import contextlib
from dataclasses import dataclass, field
from typing import Iterable, Optional

import numpy as np

from armloop.learn import intref

INPUT_PERCENTILE = 99.99


@dataclass
class QuantizedRNN:
    """Every integer array and scale of the s8 network. Integer arrays are int64 numpy
    arrays holding values of the C type named in the comment."""

    cell: str
    input_size: int
    hidden_size: int
    fc_size: int
    output_size: int
    # normalisation (double)
    input_mean: np.ndarray
    input_inv_std: np.ndarray
    output_mean: np.ndarray
    output_std: np.ndarray
    # activation scales
    s_x: float
    s_fc: float
    s_h: float
    # recurrent layer: LSTM gates i, f, g, o (4H rows), GRU r, z, n (3H rows)
    w_ih: np.ndarray  # int8 [G*H][I]
    w_hh: np.ndarray  # int8 [G*H][H]
    s_wih: np.ndarray  # float64 [G*H]
    s_whh: np.ndarray  # float64 [G*H]
    b_ih: np.ndarray  # int32 [G*H]; LSTM: bias_ih + bias_hh, GRU: bias_ih (scale s_wih * s_x)
    b_hh: Optional[np.ndarray]  # int32 [G*H], GRU only (scale s_whh * s_h); None for LSTM
    ih_mult: np.ndarray  # int32 [G*H], to Q4.11
    ih_shift: np.ndarray
    hh_mult: np.ndarray
    hh_shift: np.ndarray
    # fc: s8 -> s8, s_in = s_h, s_out = s_fc
    fc_w: np.ndarray  # int8 [F][H]
    fc_s_w: np.ndarray
    fc_b: np.ndarray  # int32 [F]
    fc_mult: np.ndarray
    fc_shift: np.ndarray
    # head: s8 -> int32 accumulators
    head_w: np.ndarray  # int8 [O][F]
    head_s_w: np.ndarray
    head_b: np.ndarray  # int32 [O]
    head_out_scale: np.ndarray  # float64 [O], s_fc * s_w_head
    calibration: dict = field(default_factory=dict)
    notes: dict = field(default_factory=dict)

    @property
    def input_scale(self) -> float:
        return self.s_x

    @property
    def gates(self) -> int:
        return 4 if self.cell == "lstm" else 3


# ---- float arrays of a torch model ----------------------------------------

def model_arrays(model) -> dict:
    """The float32 tensors of an InverseDynamicsRNN as numpy (what the f32 header holds),
    plus the double normalisation constants."""
    def f32(t) -> np.ndarray:
        a = t.detach().cpu().numpy()
        if a.dtype != np.float32:
            a = a.astype(np.float32)
        a = np.ascontiguousarray(a)
        if not np.all(np.isfinite(a)):
            raise ValueError("model has non-finite parameters")
        return a

    rnn = model.rnn
    if getattr(rnn, "num_layers", 1) != 1 or getattr(rnn, "bidirectional", False):
        raise ValueError("only a one-layer unidirectional recurrent layer can be exported")
    cell = model.cell if hasattr(model, "cell") else ("lstm" if rnn.__class__.__name__ == "LSTM" else "gru")
    a = {
        "cell": cell,
        "w_ih": f32(rnn.weight_ih_l0),
        "w_hh": f32(rnn.weight_hh_l0),
        "b_ih": f32(rnn.bias_ih_l0),
        "b_hh": f32(rnn.bias_hh_l0),
        "fc_w": f32(model.fc.weight),
        "fc_b": f32(model.fc.bias),
        "head_w": f32(model.head.weight),
        "head_b": f32(model.head.bias),
    }
    a["lstm_bias"] = (a["b_ih"] + a["b_hh"]).astype(np.float32)  # summed in float32 (the f32 path)
    in_std = f32(model.input_std).astype(np.float64)
    out_std = f32(model.output_std).astype(np.float64)
    if np.any(in_std <= 0) or np.any(out_std <= 0):
        raise ValueError("model normalisation has a non-positive std")
    a["input_mean"] = f32(model.input_mean).astype(np.float64)
    a["input_std"] = in_std
    a["input_inv_std"] = 1.0 / in_std
    a["output_mean"] = f32(model.output_mean).astype(np.float64)
    a["output_std"] = out_std
    H = a["w_hh"].shape[1]
    G = 4 if cell == "lstm" else 3
    a["input_size"] = int(a["w_ih"].shape[1])
    a["hidden_size"] = int(H)
    a["fc_size"] = int(a["fc_w"].shape[0])
    a["output_size"] = int(a["head_w"].shape[0])
    if a["w_ih"].shape[0] != G * H or a["fc_w"].shape[1] != H or a["head_w"].shape[1] != a["fc_size"]:
        raise ValueError("inconsistent layer shapes")
    return a


# ---- per-row weight quantisation ------------------------------------------

def quantize_rows(w: np.ndarray, b: Optional[np.ndarray], s_in: float) -> tuple[np.ndarray, np.ndarray, Optional[np.ndarray], int]:
    """(W_q int8 values, s_w float64 per row, b_q int32 values or None, rows widened for the bias)."""
    w = np.asarray(w, dtype=np.float64)
    rows, n_in = w.shape
    s_w = np.max(np.abs(w), axis=1) / 127.0
    s_w = np.where(s_w > 0, s_w, 1.0)
    widened = 0
    b_q = None
    if b is not None:
        b = np.asarray(b, dtype=np.float64)
        limit = float(intref.INT32_MAX - n_in * 127 * 128)
        need = np.abs(b) / (s_in * limit)
        wide = need > s_w
        widened = int(np.count_nonzero(wide))
        s_w = np.where(wide, need * (1.0 + 1e-12), s_w)
        b_q = np.rint(b / (s_w * s_in)).astype(np.int64)
        if np.any(np.abs(b_q) > limit):
            raise OverflowError("bias does not fit its int32 accumulator")
    w_q = np.clip(np.rint(w / s_w[:, None]), -127, 127).astype(np.int64)
    return w_q, s_w, b_q, widened


def _gate_multipliers(s_w: np.ndarray, s_in: float) -> tuple[np.ndarray, np.ndarray]:
    return intref.quantize_multipliers(s_w * s_in * intref.Q11)


# ---- calibration -----------------------------------------------------------

def _as_sequences(inputs) -> list[np.ndarray]:
    if isinstance(inputs, np.ndarray):
        inputs = [inputs] if inputs.ndim == 2 else list(inputs)
    seqs = [np.asarray(x, dtype=np.float64) for x in inputs]
    for s in seqs:
        if s.ndim != 2 or s.shape[0] < 1:
            raise ValueError(f"calibration sequence must be (T, features), got shape {s.shape}")
        if not np.all(np.isfinite(s)):
            raise ValueError("calibration input is not finite")
    if not seqs:
        raise ValueError("no calibration inputs")
    return seqs


@contextlib.contextmanager
def torch_one_thread():
    """torch's CPU LSTM/GRU steps are tiny; extra intra-op threads only spin (and on a busy
    host cost 40x). Deterministic too."""
    import torch

    n = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        yield
    finally:
        torch.set_num_threads(n)


def float_fc_outputs(model, sequences: list[np.ndarray]) -> list[np.ndarray]:
    """fc(h) of the float model per step (zero state per sequence), float64 numpy."""
    import torch

    outs = []
    model = model.eval()
    with torch.no_grad(), torch_one_thread():
        for s in sequences:
            x = torch.as_tensor(s, dtype=torch.float32)[None]
            h, _ = model.rnn(model.normalise_input(x))
            outs.append(model.fc(h)[0].double().numpy())
    return outs


def torch_predict(model, sequences: Iterable[np.ndarray]) -> list[np.ndarray]:
    """tau (T, 2) of the torch float model per sequence, from the zero state."""
    import torch

    model = model.eval()
    res = []
    with torch.no_grad(), torch_one_thread():
        for s in sequences:
            tau, _ = model(torch.as_tensor(np.asarray(s, dtype=np.float64), dtype=torch.float32)[None])
            res.append(tau[0].double().numpy())
    return res


def calibrate(model, inputs, arrays: Optional[dict] = None) -> dict:
    seqs = _as_sequences(inputs)
    a = arrays or model_arrays(model)
    z = np.concatenate([(s - a["input_mean"]) * a["input_inv_std"] for s in seqs])
    p = float(np.percentile(np.abs(z), INPUT_PERCENTILE))
    fc = float_fc_outputs(model, seqs)
    fc_max = float(max(np.max(np.abs(f)) for f in fc))
    return {"sequences": len(seqs), "samples": int(z.shape[0]), "z_percentile": INPUT_PERCENTILE,
            "z_abs_p": p, "z_abs_max": float(np.max(np.abs(z))), "fc_abs_max": fc_max,
            "s_x": (p if p > 0 else 1.0) / 127.0, "s_fc": (fc_max if fc_max > 0 else 1.0) / 127.0}


def quantize_model(model, calibration_inputs, arrays: Optional[dict] = None) -> QuantizedRNN:
    """Quantises a float model; calibration_inputs: a list of raw (T, 6) feature sequences
    (the training trajectories when there is a data set)."""
    a = arrays or model_arrays(model)
    cal = calibrate(model, calibration_inputs, a)
    return quantize_arrays(a, cal["s_x"], cal["s_fc"], calibration=cal)


def quantize_arrays(a: dict, s_x: float, s_fc: float, calibration: Optional[dict] = None) -> QuantizedRNN:
    """The integer network from float arrays (model_arrays) and the two calibrated scales."""
    cell = a["cell"]
    s_h = intref.S_H
    notes = {"bias_widened_rows": {}}
    if cell == "lstm":
        w_ih, s_wih, b_ih, n1 = quantize_rows(a["w_ih"], a["b_ih"].astype(np.float64) + a["b_hh"].astype(np.float64), s_x)
        w_hh, s_whh, _, n2 = quantize_rows(a["w_hh"], None, s_h)
        b_hh = None
    elif cell == "gru":
        w_ih, s_wih, b_ih, n1 = quantize_rows(a["w_ih"], a["b_ih"], s_x)
        w_hh, s_whh, b_hh, n2 = quantize_rows(a["w_hh"], a["b_hh"], s_h)
    else:
        raise ValueError(f"unknown cell {cell!r}")
    ih_mult, ih_shift = _gate_multipliers(s_wih, s_x)
    hh_mult, hh_shift = _gate_multipliers(s_whh, s_h)
    fc_w, fc_s_w, fc_b, n3 = quantize_rows(a["fc_w"], a["fc_b"], s_h)
    fc_mult, fc_shift = intref.quantize_multipliers(s_h * fc_s_w / s_fc)
    head_w, head_s_w, head_b, n4 = quantize_rows(a["head_w"], a["head_b"], s_fc)
    notes["bias_widened_rows"] = {"rnn_ih": n1, "rnn_hh": n2, "fc": n3, "head": n4}
    return QuantizedRNN(
        cell=cell, input_size=a["input_size"], hidden_size=a["hidden_size"], fc_size=a["fc_size"],
        output_size=a["output_size"], input_mean=a["input_mean"], input_inv_std=a["input_inv_std"],
        output_mean=a["output_mean"], output_std=a["output_std"], s_x=float(s_x), s_fc=float(s_fc), s_h=s_h,
        w_ih=w_ih, w_hh=w_hh, s_wih=s_wih, s_whh=s_whh, b_ih=b_ih, b_hh=b_hh, ih_mult=ih_mult,
        ih_shift=ih_shift, hh_mult=hh_mult, hh_shift=hh_shift, fc_w=fc_w, fc_s_w=fc_s_w, fc_b=fc_b,
        fc_mult=fc_mult, fc_shift=fc_shift, head_w=head_w, head_s_w=head_s_w, head_b=head_b,
        head_out_scale=s_fc * head_s_w, calibration=dict(calibration or {}), notes=notes)


# ---- accuracy ---------------------------------------------------------------

def torque_metrics(pred: list[np.ndarray], target: list[np.ndarray]) -> dict:
    """Per joint over all samples pooled (as armloop.learn.evaluate): RMSE (N m), variance
    explained 1 - SSE / SST (SST about the pooled mean target), max |err| (N m)."""
    p = np.concatenate([np.asarray(x, np.float64) for x in pred])
    y = np.concatenate([np.asarray(x, np.float64) for x in target])
    err = p - y
    sse = np.sum(err**2, axis=0)
    sst = np.sum((y - y.mean(axis=0)) ** 2, axis=0)
    ve = [float(1.0 - a / b) if b > 0 else float("nan") for a, b in zip(sse, sst)]
    return {"rmse": [float(v) for v in np.sqrt(sse / y.shape[0])], "variance_explained": ve,
            "max_abs": [float(v) for v in np.max(np.abs(err), axis=0)], "samples": int(y.shape[0])}


def run_s8_sequences(q: QuantizedRNN, sequences: list[np.ndarray]) -> list[np.ndarray]:
    """tau of the integer reference per sequence (batched over equal lengths)."""
    out: list[Optional[np.ndarray]] = [None] * len(sequences)
    by_len: dict[int, list[int]] = {}
    for i, s in enumerate(sequences):
        by_len.setdefault(len(s), []).append(i)
    for _, idx in sorted(by_len.items()):
        tau, _ = intref.run_s8(q, np.stack([np.asarray(sequences[i], np.float64) for i in idx]))
        for k, i in enumerate(idx):
            out[i] = tau[k]
    return out  # type: ignore[return-value]


def quantisation_error(model, q: QuantizedRNN, sequences: list[np.ndarray]) -> dict:
    """s8 (integer reference) against the torch float model on the same sequences:
    RMSE and max |tau_s8 - tau_torch| per joint, N m."""
    t_f = torch_predict(model, sequences)
    t_q = run_s8_sequences(q, sequences)
    m = torque_metrics(t_q, t_f)
    return {"rmse_vs_torch": m["rmse"], "max_abs_vs_torch": m["max_abs"], "samples": m["samples"]}
