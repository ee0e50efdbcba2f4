"""int8 quantisation and the Python integer reference of the IK seed network
(firmware/nn/src/ik_seed.c; armloop_nn.h, "IK seed network").

The arithmetic is the NN runtime's (docs/nn_runtime.md) and reuses its code:
per-row symmetric int8 weights and int32 biases (`quantize.quantize_rows`),
requantisation multipliers (`intref.quantize_multipliers`), the input
quantisation floor(z / s_x + 0.5) (`intref.quantize_input`) and the exact dense
layers (`intref.dense_s8_s32`, `intref.requantize`, `intref.sat8`). What is new:
ReLU between layers (max(0, y_q) on the int8 output, zero point 0), the stage
chain, and an int16 stage input: int8 would put the target on a ~6 mm grid
(the s8 seed's median error doubled), int16 on a ~0.02 mm one; the first
layer sums int8 weights x int16 inputs in int32 (3..35 terms, far from
overflow).

Scales, per stage: s_x = the 99.99th percentile of |z| over the calibration
targets / 32767; each hidden layer's output scale = max of its post-ReLU float
activation over the calibration targets / 127; the last layer gives int32
accumulators, y = acc * (s_in * s_w[c]).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import torch

from armloop.learn import intref, quantize

INPUT_Q_MAX = 32767  # the stage input is int16

from armloop.ik.seednet import IkSeedNet


@dataclass
class QuantizedLayer:
    w_q: np.ndarray        # int8 values [out][in]
    s_w: np.ndarray        # float64 [out]
    b_q: np.ndarray        # int32 values [out]
    s_in: float
    s_out: float | None    # hidden layers: the requantised output scale; last: None
    mult: np.ndarray | None
    shift: np.ndarray | None


@dataclass
class QuantizedStage:
    input_joints: list
    output_joints: list
    input_mean: np.ndarray
    input_inv_std: np.ndarray
    output_mean: np.ndarray
    output_std: np.ndarray
    input_scale: float
    layers: list
    out_scale: np.ndarray  # [n_outputs] s_in_last * s_w_last

    @property
    def n_inputs(self) -> int:
        return 3 + len(self.input_joints)


@dataclass
class QuantizedSeed:
    n_joints: int
    q_default: np.ndarray
    q_lower: np.ndarray
    q_upper: np.ndarray
    stages: list
    calibration: dict = field(default_factory=dict)


def _f32(t: torch.Tensor) -> np.ndarray:
    return t.detach().cpu().numpy().astype(np.float32)


@torch.no_grad()
def quantize_seed(model: IkSeedNet, calib_targets: np.ndarray, act_percentile: float = 100.0) -> QuantizedSeed:
    """The integer network of a float seed net, calibrated on (N, 3) targets (the stage inputs
    of later stages come from the float model's own chained predictions). Hidden output scale:
    the act_percentile-th percentile of the post-ReLU activation (100: the max) / 127."""
    model = model.eval()
    tp = torch.as_tensor(np.asarray(calib_targets, np.float64))
    q_float = model(tp)
    stages, cal = [], {"targets": int(len(tp)), "stages": []}
    for st in model.stages:
        v = st.stage_input(tp, q_float)
        z = ((v - st.input_mean) * st.input_inv_std).numpy()
        p = float(np.percentile(np.abs(z), quantize.INPUT_PERCENTILE))
        s_x = (p if p > 0 else 1.0) / INPUT_Q_MAX
        acts = st.hidden_activations(v)
        s_in = s_x
        layers = []
        scales = []
        for i, lin in enumerate(st.layers):
            w, b = _f32(lin.weight).astype(np.float64), _f32(lin.bias).astype(np.float64)
            w_q, s_w, b_q, _ = quantize.quantize_rows(w, b, s_in)
            if i == 0 and np.abs(b_q).max() > intref.INT32_MAX - w.shape[1] * 127 * 32768:
                raise OverflowError("first-layer bias does not fit its int32 accumulator (int16 input)")
            if i + 1 < len(st.layers):
                a_max = float(np.percentile(acts[i].numpy(), act_percentile)) if act_percentile < 100 \
                    else float(acts[i].max())
                s_out = (a_max if a_max > 0 else 1.0) / 127.0
                mult, shift = intref.quantize_multipliers(s_in * s_w / s_out)
                layers.append(QuantizedLayer(w_q, s_w, b_q, s_in, s_out, mult, shift))
                scales.append(s_out)
                s_in = s_out
            else:
                layers.append(QuantizedLayer(w_q, s_w, b_q, s_in, None, None, None))
        last = layers[-1]
        stages.append(QuantizedStage(
            input_joints=list(st.input_joints), output_joints=list(st.output_joints),
            input_mean=st.input_mean.numpy().copy(), input_inv_std=st.input_inv_std.numpy().copy(),
            output_mean=st.output_mean.numpy().copy(), output_std=st.output_std.numpy().copy(),
            input_scale=s_x, layers=layers, out_scale=last.s_in * last.s_w))
        cal["stages"].append({"z_abs_p": p, "s_x": s_x, "hidden_scales": scales, "act_percentile": act_percentile})
    return QuantizedSeed(n_joints=model.n_joints, q_default=model.q_default.numpy().copy(),
                         q_lower=model.q_lower.numpy().copy(), q_upper=model.q_upper.numpy().copy(),
                         stages=stages, calibration=cal)


def quantize_input16(st: QuantizedStage, v: np.ndarray) -> np.ndarray:
    """z = (v - mean) * inv_std (double), x_q = clamp(floor(z / s_x + 0.5), -32768, 32767): the C
    runtime's operation order (intref.quantize_input with an int16 range)."""
    v = np.asarray(v, dtype=np.float64)
    if not np.all(np.isfinite(v)):
        raise ValueError("non-finite target (the C runtime answers ARMLOOP_NN_BAD_INPUT)")
    z = (v - np.asarray(st.input_mean, np.float64)) * np.asarray(st.input_inv_std, np.float64)
    return np.clip(np.floor(z / float(st.input_scale) + 0.5), -32768, INPUT_Q_MAX).astype(np.int64)


def run_s8(qs: QuantizedSeed, targets) -> tuple[np.ndarray, np.ndarray]:
    """(q (B, n) float64 before the firmware's float cast, last-layer accumulators (B, sum n_out)
    int64) of the integer network, exactly the C arithmetic. targets (B, 3), taken as float32
    (the C API's input type)."""
    t = np.asarray(np.asarray(targets, np.float32), np.float64)
    if t.ndim != 2 or t.shape[1] != 3:
        raise ValueError(f"targets must be (B, 3), got {t.shape}")
    b = t.shape[0]
    q = np.tile(qs.q_default, (b, 1))
    accs = []
    for st in qs.stages:
        v = np.concatenate([t, q[:, st.input_joints]], axis=1) if st.input_joints else t
        x16 = quantize_input16(st, v)
        first = st.layers[0]
        acc = intref.check_int32(first.b_q + x16 @ first.w_q.T, "first-layer accumulator")  # exact int64
        for prev, layer in zip(st.layers[:-1], st.layers[1:]):
            h = np.maximum(intref.sat8(intref.requantize(acc, prev.mult, prev.shift)), 0)
            acc = intref.dense_s8_s32(h, layer.w_q, layer.b_q)
        val = acc.astype(np.float64) * st.out_scale * st.output_std + st.output_mean
        oj = st.output_joints
        q[:, oj] = np.minimum(np.maximum(val, qs.q_lower[oj]), qs.q_upper[oj])
        accs.append(acc)
    return q, np.concatenate(accs, axis=1)
