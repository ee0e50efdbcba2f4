"""The Python integer reference of the NN runtime (docs/nn_runtime.md).

Every function here is the arithmetic of that page, written out in numpy
int64: the exporter runs it to make the golden vectors that the C kernels in
firmware/nn/src must reproduce bit for bit (head accumulators) or to double
rounding (torque). If this file and the page disagree, the page is the
contract; change both, and the C side, together.

Conventions:
  - integer arrays are int64 here whatever their C type (int8 / int16 /
    int32); the range checks that C relies on (an int32 accumulator never
    overflows) are asserted, so an export that would overflow in C fails here
    instead (OverflowError);
  - the step functions take a leading batch dimension ((B, n) arrays), so
    several sequences stream at once; B = 1 is the firmware's case;
  - matrix-vector products are evaluated as float64 products (torch, one thread, or numpy) of the
    integer operands: every partial sum is an integer below
    in_features * 127 * 128 < 2^53, so the float64 result is the exact
    integer whatever the summation order (asserted by `_check_exact`).

The float reference `run_f32` mirrors the f32 path (normalisation in double,
network in float32 or float64) for cross-checks of the C f32 runtime and of
torch.
"""

from __future__ import annotations

import math
from typing import Any, Mapping

import numpy as np

INT8_MIN, INT8_MAX = -128, 127
INT16_MIN, INT16_MAX = -32768, 32767
INT32_MIN, INT32_MAX = -(2**31), 2**31 - 1

S_H = 1.0 / 128.0  # fixed scale of the int8 hidden state
Q11 = 2048  # gate pre-activations and LSTM cell: Q4.11
Q15 = 32768  # gate outputs: Q0.15
TABLE_SIZE = 513


# ---- integer primitives ----------------------------------------------------

def _i64(v) -> np.ndarray:
    a = np.asarray(v)
    if a.dtype.kind not in "iu":
        raise TypeError(f"integer array expected, got dtype {a.dtype}")
    return a if a.dtype == np.int64 else a.astype(np.int64)


def rshift_round(v, r) -> np.ndarray:
    """(v + (1 << (r - 1))) >> r, r >= 1: round half up, arithmetic shift."""
    v = _i64(v)
    r = _i64(r)
    if np.any(r < 1) or np.any(r > 62):
        raise ValueError(f"rshift_round: shift {r} outside 1..62")
    return (v + np.left_shift(np.int64(1), r - 1)) >> r


def sat8(v) -> np.ndarray:
    return np.clip(_i64(v), INT8_MIN, INT8_MAX)


def sat16(v) -> np.ndarray:
    return np.clip(_i64(v), INT16_MIN, INT16_MAX)


def check_int32(v, what: str = "value") -> np.ndarray:
    v = _i64(v)
    if v.size and (v.min() < INT32_MIN or v.max() > INT32_MAX):
        raise OverflowError(f"{what} leaves int32 (range {v.min()}..{v.max()}): the C runtime would overflow")
    return v


def requantize(acc, mult, shift) -> np.ndarray:
    """rshift_round((int64) acc * mult, 31 - shift), not saturated (the caller saturates).

    acc int32, mult int32 in [2^30, 2^31) or 0, shift int32 with 1 <= 31 - shift <= 62
    (broadcast: per-row mult/shift against (..., rows) acc)."""
    acc = check_int32(acc, "requantize accumulator")
    mult = _i64(mult)
    shift = _i64(shift)
    if np.any((mult != 0) & ((mult < 2**30) | (mult > INT32_MAX))):
        raise ValueError("requantize: multiplier outside [2^30, 2^31) and not 0")
    return rshift_round(acc * mult, 31 - shift)


def quantize_multiplier(m: float) -> tuple[int, int]:
    """(mult, shift) of a real multiplier m >= 0 (docs/nn_runtime.md, requantize).

    m = f * 2^e (frexp, f in [0.5, 1)); mult = round(f * 2^31) (half even; 2^31 -> 2^30 with
    e + 1); shift = e. 31 - e > 62: effectively zero -> (0, 0). m == 0 -> (0, 0) as well.
    31 - e < 1 (m >= 2^30): ValueError (an export error)."""
    m = float(m)
    if not math.isfinite(m) or m < 0.0:
        raise ValueError(f"real multiplier must be finite and >= 0, got {m!r}")
    if m == 0.0:
        return 0, 0
    f, e = math.frexp(m)
    mult = round(f * 2.0**31)  # exact product; Python's round is half even
    if mult == 2**31:
        mult = 2**30
        e += 1
    if 31 - e > 62:
        return 0, 0
    if 31 - e < 1:
        raise ValueError(f"real multiplier {m!r} >= 2^30 cannot be requantised (31 - shift < 1)")
    return int(mult), int(e)


def quantize_multipliers(m) -> tuple[np.ndarray, np.ndarray]:
    """Vector form of quantize_multiplier: (mult, shift) int64 arrays."""
    pairs = [quantize_multiplier(v) for v in np.asarray(m, dtype=np.float64).ravel()]
    mult = np.array([p[0] for p in pairs], dtype=np.int64).reshape(np.shape(m))
    shift = np.array([p[1] for p in pairs], dtype=np.int64).reshape(np.shape(m))
    return mult, shift


# ---- activation tables -----------------------------------------------------

def _logistic(x: float) -> float:
    return 1.0 / (1.0 + math.exp(-x))


def _make_table(fn) -> np.ndarray:
    # T[j] = round_half_even(32767 * fn(-16 + j / 16)) in double (math = the C library's libm).
    return np.array([round(32767.0 * fn(-16.0 + j / 16.0)) for j in range(TABLE_SIZE)], dtype=np.int64)


SIGMOID_TABLE = _make_table(_logistic)
TANH_TABLE = _make_table(math.tanh)


def _interp(table: np.ndarray, v) -> np.ndarray:
    v = _i64(v)
    if v.size and (v.min() < INT16_MIN or v.max() > INT16_MAX):
        raise ValueError("activation input outside int16")
    u = v + 32768
    i = u >> 7
    f = u & 127
    t0 = table[i]
    return t0 + rshift_round((table[i + 1] - t0) * f, 7)


def sigmoid_q15(v) -> np.ndarray:
    """Q4.11 int16 in, Q0.15 out, by the 513-entry table (docs/nn_runtime.md)."""
    return _interp(SIGMOID_TABLE, v)


def tanh_q15(v) -> np.ndarray:
    return _interp(TANH_TABLE, v)


# All 65536 values, for the step functions (identical by construction to the functions above).
_ALL_Q11 = np.arange(INT16_MIN, INT16_MAX + 1, dtype=np.int64)
SIGMOID_LUT = sigmoid_q15(_ALL_Q11)
TANH_LUT = tanh_q15(_ALL_Q11)


def _sig(v: np.ndarray) -> np.ndarray:
    return SIGMOID_LUT[v + 32768]


def _tanh(v: np.ndarray) -> np.ndarray:
    return TANH_LUT[v + 32768]


def activation_table_c_source() -> str:
    """firmware/nn/src/activation_tables.c, the two tables as C literals."""
    out = [
        "/* GENERATED FILE - DO NOT EDIT.",
        " * Written by armloop.learn.intref.activation_table_c_source() (trainer/armloop/learn/intref.py).",
        " * Activation tables of docs/nn_runtime.md: 513 int16 entries,",
        " * T[j] = round_half_even(32767 * fn(-16 + j / 16)) in double, fn = logistic / tanh;",
        " * Q4.11 input v: u = v + 32768, i = u >> 7, f = u & 127,",
        " * y = T[i] + rshift_round((T[i+1] - T[i]) * f, 7) (Q0.15).",
        " */",
        "#include <stdint.h>",
        "",
        "extern const int16_t armloop_nn_sigmoid_table[513];",
        "extern const int16_t armloop_nn_tanh_table[513];",
        "",
    ]
    for name, table in (("armloop_nn_sigmoid_table", SIGMOID_TABLE), ("armloop_nn_tanh_table", TANH_TABLE)):
        out.append(f"const int16_t {name}[513] = {{")
        vals = [str(int(v)) for v in table]
        for k in range(0, len(vals), 12):
            out.append("  " + ", ".join(vals[k:k + 12]) + ",")
        out.append("};")
        out.append("")
    return "\n".join(out)


# ---- dense layers ----------------------------------------------------------

def _check_exact(in_features: int) -> None:
    if in_features * 127 * 128 >= 2**53:
        raise ValueError("layer too wide for the exact float64 product")


try:  # the exact float64 product runs through torch when it is there: one thread, no BLAS
    import torch as _torch  # thread pool spinning (numpy's OpenBLAS takes 10 ms a step on a busy host)
except ImportError:  # pragma: no cover - the trainer always has torch
    _torch = None


class _Weights:
    """An integer weight matrix with its float64 copy for the exact product."""

    def __init__(self, w) -> None:
        self.w = _i64(w)
        if self.w.ndim != 2:
            raise ValueError(f"weight matrix must be 2-D, got shape {self.w.shape}")
        if self.w.size and np.abs(self.w).max() > 127:
            raise ValueError("int8 weight outside [-127, 127]")
        _check_exact(self.w.shape[1])
        self.wt = np.ascontiguousarray(self.w.astype(np.float64).T)
        self.wt_torch = None if _torch is None else _torch.from_numpy(self.wt)


def _weights(w) -> _Weights:
    return w if isinstance(w, _Weights) else _Weights(w)


def _matvec(x: np.ndarray, w) -> np.ndarray:
    """x (B, in) int8 values, w (out, in) int8 values -> (B, out) int64, exact (every partial
    sum is an integer < 2^53, so any summation order gives the same float64)."""
    w = _weights(w)
    x = _i64(x)
    if x.size and (x.min() < INT8_MIN or x.max() > INT8_MAX):
        raise ValueError("int8 activation outside [-128, 127]")
    xf = x.astype(np.float64)
    if w.wt_torch is not None:
        return (_torch.from_numpy(xf) @ w.wt_torch).numpy().astype(np.int64)
    return (xf @ w.wt).astype(np.int64)


class _OneThread:
    """torch intra-op threads off while a network streams (tiny products; threads only spin)."""

    def __enter__(self):
        self.n = _torch.get_num_threads() if _torch is not None else None
        if self.n is not None:
            _torch.set_num_threads(1)

    def __exit__(self, *exc):
        if self.n is not None:
            _torch.set_num_threads(self.n)


def dense_s8_s32(x_q, w_q, b_q) -> np.ndarray:
    """acc[c] = b_q[c] + sum_k W_q[c,k] x_q[k] (int32)."""
    x_q = np.atleast_2d(_i64(x_q))
    acc = _i64(b_q) + _matvec(x_q, w_q)
    return check_int32(acc, "dense accumulator")


def dense_s8(x_q, w_q, b_q, mult, shift) -> np.ndarray:
    """y_q[c] = sat8(requantize(acc[c], mult[c], shift[c]))."""
    return sat8(requantize(dense_s8_s32(x_q, w_q, b_q), mult, shift))


# ---- recurrent steps -------------------------------------------------------

def _p(params: Any, name: str) -> np.ndarray:
    return params[name] if isinstance(params, Mapping) else getattr(params, name)


def lstm_step_s8(p, x_q, h_q, c_q11) -> tuple[np.ndarray, np.ndarray]:
    """One LSTM step. p: w_ih (4H, I), w_hh (4H, H), b_ih (4H, bias_ih + bias_hh at
    s_wih * s_x), ih_mult, ih_shift, hh_mult, hh_shift (4H). x_q (B, I) int8, h_q (B, H) int8,
    c_q11 (B, H) int16. Returns (h_q, c_q11) new."""
    x_q = np.atleast_2d(_i64(x_q))
    h_q = np.atleast_2d(_i64(h_q))
    c = np.atleast_2d(_i64(c_q11))
    H = h_q.shape[1]
    ax = check_int32(_i64(_p(p, "b_ih")) + _matvec(x_q, _p(p, "w_ih")), "lstm ax")
    ah = check_int32(_matvec(h_q, _p(p, "w_hh")), "lstm ah")
    g = sat16(requantize(ax, _p(p, "ih_mult"), _p(p, "ih_shift"))
              + requantize(ah, _p(p, "hh_mult"), _p(p, "hh_shift")))
    i = _sig(g[:, 0:H])
    f = _sig(g[:, H:2 * H])
    gg = _tanh(g[:, 2 * H:3 * H])
    o = _sig(g[:, 3 * H:4 * H])
    c_new = sat16(rshift_round(f * c, 15) + rshift_round(i * gg, 19))
    h15 = rshift_round(o * _tanh(c_new), 15)
    h_new = sat8(rshift_round(h15, 8))
    return h_new, c_new


def gru_step_s8(p, x_q, h15) -> np.ndarray:
    """One GRU step. p: w_ih (3H, I), w_hh (3H, H), b_ih (3H, at s_wih * s_x), b_hh (3H, at
    s_whh * s_h), ih_mult, ih_shift, hh_mult, hh_shift (3H). x_q (B, I) int8, h15 (B, H) int16
    Q0.15. Returns h15 new."""
    x_q = np.atleast_2d(_i64(x_q))
    h15 = np.atleast_2d(_i64(h15))
    H = h15.shape[1]
    h_q = sat8(rshift_round(h15, 8))
    ax = check_int32(_i64(_p(p, "b_ih")) + _matvec(x_q, _p(p, "w_ih")), "gru ax")
    ah = check_int32(_i64(_p(p, "b_hh")) + _matvec(h_q, _p(p, "w_hh")), "gru ah")
    gx = requantize(ax, _p(p, "ih_mult"), _p(p, "ih_shift"))  # not saturated
    gh = requantize(ah, _p(p, "hh_mult"), _p(p, "hh_shift"))
    r = _sig(sat16(gx[:, 0:H] + gh[:, 0:H]))
    z = _sig(sat16(gx[:, H:2 * H] + gh[:, H:2 * H]))
    n = _tanh(sat16(gx[:, 2 * H:3 * H] + rshift_round(r * sat16(gh[:, 2 * H:3 * H]), 15)))
    return np.clip(n + rshift_round(z * (h15 - n), 15), -32767, 32767)


# ---- the whole s8 network --------------------------------------------------

def quantize_input(q, x_raw) -> np.ndarray:
    """z = (x - mean) * inv_std (double), v = z / s_x, x_q = clamp(floor(v + 0.5), -128, 127)."""
    x = np.asarray(x_raw, dtype=np.float64)
    if not np.all(np.isfinite(x)):
        raise ValueError("non-finite input (the C runtime answers ARMLOOP_NN_BAD_INPUT)")
    z = (x - np.asarray(q.input_mean, dtype=np.float64)) * np.asarray(q.input_inv_std, dtype=np.float64)
    v = z / float(q.input_scale)
    return np.clip(np.floor(v + 0.5), INT8_MIN, INT8_MAX).astype(np.int64)


def rnn_params_s8(q) -> dict:
    d = {"w_ih": q.w_ih, "w_hh": q.w_hh, "b_ih": q.b_ih, "ih_mult": q.ih_mult, "ih_shift": q.ih_shift,
         "hh_mult": q.hh_mult, "hh_shift": q.hh_shift}
    if q.cell == "gru":
        d["b_hh"] = q.b_hh
    return {k: (_Weights(v) if k.startswith("w_") else _i64(v)) for k, v in d.items()}


def run_s8(q, x_raw, return_trace: bool = False):
    """The s8 network streamed over a sequence from the zero state.

    q: a QuantizedRNN (armloop.learn.quantize) or anything with its attributes. x_raw (T, 6)
    or (B, T, 6) raw features. Returns (tau (.., T, 2) float64 N m, head_acc (.., T, 2) int32);
    with return_trace also a dict of per-step x_q, the recurrent state and the fc output."""
    x = np.asarray(x_raw, dtype=np.float64)
    single = x.ndim == 2
    if single:
        x = x[None]
    B, T, _ = x.shape
    H = int(q.hidden_size)
    if q.cell not in ("lstm", "gru"):
        raise ValueError(f"unknown cell {q.cell!r}")
    p = rnn_params_s8(q)
    fc_w, fc_b = _Weights(q.fc_w), _i64(q.fc_b)
    fc_mult, fc_shift = _i64(q.fc_mult), _i64(q.fc_shift)
    head_w, head_b = _Weights(q.head_w), _i64(q.head_b)
    out_scale = np.asarray(q.head_out_scale, dtype=np.float64)
    out_std = np.asarray(q.output_std, dtype=np.float64)
    out_mean = np.asarray(q.output_mean, dtype=np.float64)

    x_q_all = quantize_input(q, x)
    acc_all = np.empty((B, T, head_w.w.shape[0]), dtype=np.int64)
    trace = {"x_q": x_q_all}
    if return_trace:
        trace.update(h_q=np.empty((B, T, H), np.int64), fc_q=np.empty((B, T, fc_w.w.shape[0]), np.int64))
        trace["c_q11" if q.cell == "lstm" else "h15"] = np.empty((B, T, H), np.int64)
    h_q = np.zeros((B, H), np.int64)  # LSTM state h_q (GRU: formed from h15 each step)
    c = np.zeros((B, H), np.int64)    # LSTM cell, Q4.11
    h15 = np.zeros((B, H), np.int64)  # GRU state, Q0.15
    with _OneThread():
        for t in range(T):
            if q.cell == "lstm":
                h_q, c = lstm_step_s8(p, x_q_all[:, t], h_q, c)
            else:
                h15 = gru_step_s8(p, x_q_all[:, t], h15)
                h_q = sat8(rshift_round(h15, 8))
            y_q = dense_s8(h_q, fc_w, fc_b, fc_mult, fc_shift)
            acc_all[:, t] = dense_s8_s32(y_q, head_w, head_b)
            if return_trace:
                trace["h_q"][:, t] = h_q
                trace["fc_q"][:, t] = y_q
                if q.cell == "lstm":
                    trace["c_q11"][:, t] = c
                else:
                    trace["h15"][:, t] = h15
    tau = acc_all.astype(np.float64) * out_scale * out_std + out_mean
    acc_all = acc_all.astype(np.int32)
    if single:
        tau, acc_all = tau[0], acc_all[0]
        trace = {k: v[0] for k, v in trace.items()}
    return (tau, acc_all, trace) if return_trace else (tau, acc_all)


# ---- the float reference ---------------------------------------------------

def _sigmoid_f(v: np.ndarray) -> np.ndarray:
    one = v.dtype.type(1.0)
    return one / (one + np.exp(-v))


def run_f32(a: Mapping[str, Any], x_raw, dtype=np.float32) -> np.ndarray:
    """The f32 path in numpy (docs/nn_runtime.md, float32 path), streamed from the zero state.

    a: the arrays of armloop.learn.quantize.model_arrays (cell, w_ih, w_hh, b_ih, b_hh,
    lstm_bias, fc_w, fc_b, head_w, head_b, input_mean, input_inv_std, output_mean,
    output_std). Normalisation in double, the network in `dtype` (float32: the C runtime's
    arithmetic up to summation order; float64: a higher-precision reference),
    de-normalisation in double. x_raw (T, 6) or (B, T, 6) -> tau float64."""
    x = np.asarray(x_raw, dtype=np.float64)
    single = x.ndim == 2
    if single:
        x = x[None]
    B, T, _ = x.shape
    dt = np.dtype(dtype).type
    z_all = ((x - np.asarray(a["input_mean"], np.float64)) * np.asarray(a["input_inv_std"], np.float64)).astype(dt)
    w_ih = np.asarray(a["w_ih"]).astype(dt)
    w_hh = np.asarray(a["w_hh"]).astype(dt)
    fc_w, fc_b = np.asarray(a["fc_w"]).astype(dt), np.asarray(a["fc_b"]).astype(dt)
    head_w, head_b = np.asarray(a["head_w"]).astype(dt), np.asarray(a["head_b"]).astype(dt)
    H = w_hh.shape[1]
    h = np.zeros((B, H), dt)
    c = np.zeros((B, H), dt)
    y_all = np.empty((B, T, head_w.shape[0]), dt)
    if a["cell"] == "lstm":
        bias = np.asarray(a["lstm_bias"]).astype(dt)
    else:
        b_ih = np.asarray(a["b_ih"]).astype(dt)
        b_hh = np.asarray(a["b_hh"]).astype(dt)
    for t in range(T):
        zt = z_all[:, t]
        if a["cell"] == "lstm":
            g = zt @ w_ih.T + bias + h @ w_hh.T
            i = _sigmoid_f(g[:, 0:H])
            f = _sigmoid_f(g[:, H:2 * H])
            gg = np.tanh(g[:, 2 * H:3 * H])
            o = _sigmoid_f(g[:, 3 * H:4 * H])
            c = f * c + i * gg
            h = o * np.tanh(c)
        else:
            gx = zt @ w_ih.T + b_ih
            gh = h @ w_hh.T + b_hh
            r = _sigmoid_f(gx[:, 0:H] + gh[:, 0:H])
            zg = _sigmoid_f(gx[:, H:2 * H] + gh[:, H:2 * H])
            n = np.tanh(gx[:, 2 * H:3 * H] + r * gh[:, 2 * H:3 * H])
            h = (dt(1.0) - zg) * n + zg * h
        y_all[:, t] = (h @ fc_w.T + fc_b) @ head_w.T + head_b
    tau = y_all.astype(np.float64) * np.asarray(a["output_std"], np.float64) + np.asarray(a["output_mean"], np.float64)
    return tau[0] if single else tau
