"""The C exporter end to end: armloop.learn.intref (the integer reference of
docs/nn_runtime.md), armloop.learn.quantize, armloop.learn.export, and the C runtime
(firmware/nn/src) run through tests/nn/nn_harness.c on the exported headers.

What must hold (docs/nn_runtime.md):
  * s8: the head's int32 accumulators of every step bit-exact against the integer
    reference, in the default build, the portable path (-DARMLOOP_NN_PORTABLE) and the
    vector paths (-march=native); tau to double rounding (1e-9 relative);
  * f32: tau within F32_RTOL / F32_ATOL_NORM of torch (see below);
  * sigmoid_q15 / tanh_q15 bit-exact over all 65536 inputs, and the committed
    activation_tables.c equal to intref.activation_table_c_source().

f32 tolerance, derived: C and torch both run float32, but sum the 206-term gate dot
products in different orders (and the vector paths use FMA and their own expf/tanhf),
normalise the input in double vs float32, and carry those differences through the
recurrence. Per gate pre-activation that is a few float32 ulps (~1e-7 relative); the
LSTM/GRU recurrence is contracting, so over the 64 vector steps the normalised output y
moves by ~1e-7..1e-6 (measured: numpy float32 vs torch <= 4e-7 of output_std on
paper-size models, the C runtime vs torch ~1e-7). The check is, per joint j,
    |tau_c - tau_torch| <= F32_ATOL_NORM * output_std_j + F32_RTOL * |tau_torch|
with F32_ATOL_NORM = 2e-5 (about 170 float32 ulps of a unit output; 2e-4 N m for a
10 N m output_std) and F32_RTOL = 1e-5: 20x and more above what was measured, far below
any control-relevant torque.

ARMLOOP_NN_SRC (a directory of .c files) replaces firmware/nn/src, for trying another
runtime against the same headers.
"""

from __future__ import annotations

import hashlib
import json
import re
import shutil
import subprocess
from fractions import Fraction
from pathlib import Path

import numpy as np
import pytest

from armloop import paths
from armloop.learn import intref, quantize
from nn_c_support import (CFLAGS, NN_INCLUDE, NN_SRC, VARIANTS, c_array, compile_c, gcc, runtime_objects,
                          runtime_sources)

torch = pytest.importorskip("torch")
from armloop.learn import export  # noqa: E402  (needs torch)
from armloop.learn.models import InverseDynamicsRNN, save_model  # noqa: E402

REPO = paths.REPO_ROOT
HARNESS = REPO / "tests" / "nn" / "nn_harness.c"
MODELS_DIR = REPO / "firmware" / "models"
SHIPPED = ("twolink_lstm_f32", "twolink_lstm_s8", "twolink_gru_f32", "twolink_gru_s8")

F32_ATOL_NORM = 2e-5
F32_RTOL = 1e-5
S8_TAU_RTOL = 1e-9
FIXED_COMMIT = "0000000000000000000000000000000000000000"


# ---------------------------------------------------------------- helpers

def small_model(cell: str, hidden: int = 16, fc: int = 8, seed: int = 0, normalised: bool = True):
    torch.manual_seed(seed)
    m = InverseDynamicsRNN(cell, hidden=hidden, fc=fc).eval()
    if normalised:  # realistic normalisation: the two-link arm's ranges
        m.set_normalisation([-1.5, 0.1, 0.0, 0.0, 0.0, 0.0], [0.5, 0.6, 1.5, 1.8, 4.0, 5.0],
                            [12.0, -3.0], [25.0, 9.0])
    return m


def compile_harness(out: Path, header_dir: Path | None = None, prefix: str | None = None,
                    variant: str = "default", vectors: bool = True) -> Path:
    """Builds the harness (model mode when prefix is given) against the runtime; returns the
    binary. Equivalent to one `gcc -std=c99 -O2 -Wall -Wextra -Werror firmware/nn/src/*.c
    tests/nn/nn_harness.c -lm -DMODEL_HEADER=... <variant flags>`, with the runtime's
    objects reused across models."""
    exe = out / f"harness_{prefix or 'act'}_{variant}{'' if vectors else '_stdin'}"
    cmd = [gcc(), *CFLAGS, "-I", str(NN_INCLUDE), "-I", str(NN_SRC)]
    if prefix is not None:
        cmd += ["-I", str(header_dir), f'-DMODEL_HEADER="{prefix}.h"', f"-DNN_PREFIX={prefix}",
                f"-DNN_S8={1 if prefix.endswith('_s8') else 0}"]
        if vectors:
            cmd.append(f'-DVECTORS_HEADER="{prefix}_vectors.h"')
    objs = runtime_objects(out, variant)
    compile_c(cmd + VARIANTS[variant] + [str(HARNESS), *map(str, objs), "-lm", "-o", str(exe)])
    return exe


def run_harness(exe: Path, mode: str = "vectors", stdin: str | None = None) -> dict:
    proc = subprocess.run([str(exe), mode], input=stdin, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, f"{exe.name} {mode} failed ({proc.returncode}):\n{proc.stderr[-4000:]}"
    lines = proc.stdout.splitlines()
    head = {}
    while lines and lines[0][:1].isalpha():
        k, _, v = lines.pop(0).partition(" ")
        head[k] = v
    rows = [ln.split() for ln in lines]
    return {"head": head, "rows": rows}


def parse_steps(res: dict, s8: bool, outputs: int):
    rows = res["rows"]
    status = np.array([int(r[1]) for r in rows])
    if s8:
        acc = np.array([[int(v) for v in r[2:2 + outputs]] for r in rows], dtype=np.int64)
        tau = np.array([[float(v) for v in r[2 + outputs:2 + 2 * outputs]] for r in rows])
        return status, acc, tau
    tau = np.array([[float(v) for v in r[2:2 + outputs]] for r in rows])
    return status, None, tau


def rows_text(x: np.ndarray) -> str:
    return "\n".join(" ".join(repr(float(v)) for v in row) for row in np.asarray(x, np.float64)) + "\n"


def f32_tolerance(tau_torch: np.ndarray, output_std: np.ndarray) -> np.ndarray:
    return F32_ATOL_NORM * output_std[None, :] + F32_RTOL * np.abs(tau_torch)


def check_header_pair(header_dir: Path, prefix: str, build_dir: Path, variants=tuple(VARIANTS)) -> dict:
    """Compiles and runs the harness on <prefix>.h + vectors for each variant; asserts the
    contract; returns what was measured."""
    text = (header_dir / f"{prefix}.h").read_text()
    vec = (header_dir / f"{prefix}_vectors.h").read_text()
    s8 = prefix.endswith("_s8")
    out_std = c_array(text, f"{prefix}_output_std")
    n_out = out_std.size
    tau_torch = c_array(vec, f"{prefix}_vectors_tau_torch").reshape(-1, n_out)
    measured = {}
    for variant in variants:
        exe = compile_harness(build_dir, header_dir, prefix, variant)
        res = run_harness(exe)
        assert res["head"].get("validate") == "0", f"{prefix} ({variant}): validate -> {res['head']}"
        if variant == "portable":
            assert res["head"].get("path") == "portable", res["head"]
        status, acc, tau = parse_steps(res, s8, n_out)
        assert len(status) == tau_torch.shape[0] and np.all(status == 0), f"{prefix} ({variant}): status {status}"
        if s8:
            acc_ref = c_array(vec, f"{prefix}_vectors_head_acc", int).reshape(-1, n_out)
            tau_ref = c_array(vec, f"{prefix}_vectors_tau").reshape(-1, n_out)
            bad = np.argwhere(acc != acc_ref)
            assert bad.size == 0, (f"{prefix} ({variant}, path {res['head'].get('path')}): head accumulators differ "
                                   f"from the integer reference first at step {bad[0][0]}: C {acc[bad[0][0]]} vs "
                                   f"ref {acc_ref[bad[0][0]]} ({len(bad)} values differ)")
            np.testing.assert_allclose(tau, tau_ref, rtol=S8_TAU_RTOL, atol=1e-12,
                                       err_msg=f"{prefix} ({variant}): tau vs the integer reference")
            measured[variant] = {"path": res["head"].get("path"), "max_abs_vs_torch": float(np.abs(tau - tau_torch).max())}
        else:
            err = np.abs(tau - tau_torch)
            tol = f32_tolerance(tau_torch, out_std)
            worst = np.unravel_index(np.argmax(err / tol), err.shape)
            assert np.all(err <= tol), (f"{prefix} ({variant}): f32 tau vs torch {err[worst]:.3g} N m at step "
                                        f"{worst[0]} joint {worst[1] + 1} > tolerance {tol[worst]:.3g}")
            measured[variant] = {"path": res["head"].get("path"), "max_abs_vs_torch": float(err.max()),
                                 "max_err_over_std": float((err / out_std[None, :]).max())}
    return measured


# ---------------------------------------------------------------- integer primitives

def test_rshift_round_is_round_half_up():
    v = np.array([-5, -4, -3, -2, -1, 0, 1, 2, 3, 4, 5])
    # v / 2 rounded half up: -2.5 -> -2, -1.5 -> -1, -0.5 -> 0, 0.5 -> 1, 1.5 -> 2, 2.5 -> 3
    assert intref.rshift_round(v, 1).tolist() == [-2, -2, -1, -1, 0, 0, 1, 1, 2, 2, 3]
    assert intref.rshift_round(np.array([-384, -383, -385, 384, 383, 385]), 8).tolist() == [-1, -1, -2, 2, 1, 2]
    big = np.array([-(2**62), 2**62 - 1])
    assert intref.rshift_round(big, 62).tolist() == [-1, 1]
    for r in (0, 63):
        with pytest.raises(ValueError):
            intref.rshift_round(np.array([1]), r)


def _requant_exact(acc: int, mult: int, shift: int) -> int:
    r = 31 - shift
    return int(np.floor(Fraction(acc * mult, 2**r) + Fraction(1, 2)))


def test_requantize_edge_cases():
    # ties round half up (towards +inf), negatives too
    assert intref.requantize(1, 2**30, 0).item() == 1      # 0.5 -> 1
    assert intref.requantize(-1, 2**30, 0).item() == 0     # -0.5 -> 0
    assert intref.requantize(-3, 2**30, 0).item() == -1    # -1.5 -> -1
    assert intref.requantize(3, 2**30, 0).item() == 2      # 1.5 -> 2
    # mult = 0 (the effectively-zero multiplier) gives 0 for every accumulator
    acc = np.array([intref.INT32_MIN, -1, 0, 1, intref.INT32_MAX])
    assert intref.requantize(acc, 0, 0).tolist() == [0] * 5
    # shift range: 31 - shift in 1..62
    assert intref.requantize(5, 2**30, 30).item() == 5 * 2**30 // 2  # r = 1: x * 2^30 / 2
    assert intref.requantize(intref.INT32_MAX, 2**31 - 1, -31).item() == 1  # r = 62: (2^31-1)^2 / 2^62 -> 1
    assert intref.requantize(intref.INT32_MAX, 2**30, -31).item() == 0      # r = 62: ~0.25 -> 0
    assert intref.requantize(intref.INT32_MIN, 2**31 - 1, -31).item() == _requant_exact(intref.INT32_MIN, 2**31 - 1, -31)
    for shift in (31, -32):
        with pytest.raises(ValueError):
            intref.requantize(1, 2**30, shift)
    with pytest.raises(ValueError):
        intref.requantize(1, 2**30 - 1, 0)  # mult below [2^30, 2^31)
    with pytest.raises(OverflowError):
        intref.requantize(2**31, 2**30, 0)  # acc must be int32
    # extremes do not overflow int64 and match exact rational rounding
    rng = np.random.default_rng(1)
    accs = np.concatenate([rng.integers(intref.INT32_MIN, intref.INT32_MAX, 300, endpoint=True),
                           [intref.INT32_MIN, intref.INT32_MAX, -1, 0, 1]])
    for a in accs:
        mult = int(rng.integers(2**30, 2**31))
        shift = int(rng.integers(-31, 31))
        assert intref.requantize(int(a), mult, shift).item() == _requant_exact(int(a), mult, shift)


def test_quantize_multiplier():
    assert intref.quantize_multiplier(1.0) == (2**30, 1)
    assert intref.quantize_multiplier(0.5) == (2**30, 0)
    assert intref.quantize_multiplier(0.0) == (0, 0)
    # f * 2^31 rounding up to 2^31 becomes 2^30 with e + 1
    assert intref.quantize_multiplier(1.0 - 2.0**-40) == (2**30, 1)
    # smallest representable: 31 - e = 62; below: effectively zero
    assert intref.quantize_multiplier(2.0**-32) == (2**30, -31)
    assert intref.quantize_multiplier(2.0**-33) == (0, 0)
    assert intref.quantize_multiplier(2.0**30 * 0.99) [1] == 30
    for bad in (2.0**30, -1.0, float("nan"), float("inf")):
        with pytest.raises(ValueError):
            intref.quantize_multiplier(bad)
    rng = np.random.default_rng(2)
    for m in np.exp(rng.uniform(np.log(1e-8), np.log(1e4), 200)):
        mult, shift = intref.quantize_multiplier(m)
        assert 2**30 <= mult < 2**31 and 1 <= 31 - shift <= 62
        assert abs(mult * 2.0**(shift - 31) - m) <= m * 2.0**-30
        acc = int(rng.integers(-2**20, 2**20))
        assert abs(intref.requantize(acc, mult, shift).item() - acc * m) <= 0.5 + abs(acc * m) * 2.0**-29


def test_saturation():
    assert intref.sat8(np.array([-1000, -129, -128, 0, 127, 128, 1000])).tolist() == [-128, -128, -128, 0, 127, 127, 127]
    assert intref.sat16(np.array([-40000, -32769, -32768, 32767, 32768])).tolist() == [-32768, -32768, -32768, 32767, 32767]


def test_activation_tables():
    s, t = intref.SIGMOID_TABLE, intref.TANH_TABLE
    assert s.size == t.size == 513
    assert s[0] == 0 and s[256] == 16384 and s[512] == 32767  # 32767 / 2 = 16383.5 -> half even 16384
    assert t[0] == -32767 and t[256] == 0 and t[512] == 32767
    assert np.all(np.diff(s) >= 0) and np.all(np.diff(t) >= 0)
    v = np.arange(-32768, 32768)
    ys, yt = intref.sigmoid_q15(v), intref.tanh_q15(v)
    assert ys.min() >= 0 and ys.max() <= 32767 and yt.min() >= -32767 and yt.max() <= 32767
    x = v / 2048.0
    assert np.abs(ys / 32768 - 1 / (1 + np.exp(-x))).max() < 2e-3
    assert np.abs(yt / 32768 - np.tanh(x)).max() < 4e-3
    # grid points are the table itself
    grid = np.arange(0, 65536, 128) - 32768
    assert np.array_equal(intref.sigmoid_q15(grid), s[:512]) and np.array_equal(intref.tanh_q15(grid), t[:512])


def test_activation_table_c_source_matches_committed_file():
    src = intref.activation_table_c_source()
    assert np.array_equal(c_array(src, "armloop_nn_sigmoid_table", int), intref.SIGMOID_TABLE)
    assert np.array_equal(c_array(src, "armloop_nn_tanh_table", int), intref.TANH_TABLE)
    committed = NN_SRC / "activation_tables.c"
    if not committed.exists():
        pytest.skip(f"{committed} is not there yet")
    text = committed.read_text()
    assert np.array_equal(c_array(text, "armloop_nn_sigmoid_table", int), intref.SIGMOID_TABLE), \
        "activation_tables.c: sigmoid table differs from intref (regenerate it from activation_table_c_source())"
    assert np.array_equal(c_array(text, "armloop_nn_tanh_table", int), intref.TANH_TABLE), \
        "activation_tables.c: tanh table differs from intref (regenerate it from activation_table_c_source())"


def test_exact_float_matvec_equals_int64():
    rng = np.random.default_rng(3)
    w = rng.integers(-127, 128, (37, 206))
    x = rng.integers(-128, 128, (5, 206))
    assert np.array_equal(intref._matvec(x, w), x.astype(np.int64) @ w.astype(np.int64).T)


# ---------------------------------------------------------------- quantisation

def test_quantize_rows():
    w = np.array([[127.0, 2.5, -2.5, 3.5, 0.4], [0.0] * 5, [-63.5, 0.25, 0.75, 1.25, -1.25]])
    w_q, s_w, b_q, widened = quantize.quantize_rows(w, np.array([1.0, 2.0, -0.375]), s_in=0.5)
    assert s_w.tolist() == [1.0, 1.0, 0.5]          # max |W| / 127; a zero row gets 1
    assert w_q[0].tolist() == [127, 2, -2, 4, 0]    # round half even
    assert w_q[1].tolist() == [0] * 5
    assert w_q[2].tolist() == [-127, 0, 2, 2, -2]   # 0.5 -> 0, 1.5 -> 2, 2.5 -> 2, -2.5 -> -2
    assert b_q.tolist() == [2, 4, -2]               # b / (s_w s_in): -0.375 / 0.25 = -1.5 -> -2
    assert widened == 0
    # a bias too large for the accumulator widens the row's scale instead of overflowing
    w_q, s_w, b_q, widened = quantize.quantize_rows(np.array([[1e-12, -1e-12]]), np.array([10.0]), s_in=1e-3)
    assert widened == 1 and abs(b_q[0]) <= 2**31 - 1 - 2 * 127 * 128


def test_dense_s8_matches_float():
    rng = np.random.default_rng(4)
    w = rng.normal(size=(20, 30)) * 0.1
    b = rng.normal(size=20) * 0.05
    s_in, s_out = 1 / 128, 0.01
    w_q, s_w, b_q, _ = quantize.quantize_rows(w, b, s_in)
    mult, shift = intref.quantize_multipliers(s_in * s_w / s_out)
    x_q = rng.integers(-128, 128, (4, 30))
    y = intref.dense_s8(x_q, w_q, b_q, mult, shift)
    exact = np.clip((x_q * s_in) @ (w_q * s_w[:, None]).T + b_q * s_w * s_in, -128 * s_out, 127 * s_out) / s_out
    assert np.abs(y - exact).max() <= 0.5 + 1e-6


@pytest.mark.parametrize("cell", ["lstm", "gru"])
def test_s8_reference_tracks_torch(cell):
    m = small_model(cell, hidden=32, fc=16)
    a = quantize.model_arrays(m)
    cal = export.synthetic_sequences(a["input_mean"], a["input_std"], 4, 1500, 7, 0.2, 3.0, 2.0)
    q = quantize.quantize_model(m, cal)
    err = quantize.quantisation_error(m, q, cal[:2])
    # The floor is the int8 hidden state (s_h = 1/128) carried through fc and head: measured
    # ~0.005 output_std RMSE on untrained models; output_std here is (25, 9) N m.
    assert err["rmse_vs_torch"][0] < 0.01 * 25.0 and err["rmse_vs_torch"][1] < 0.01 * 9.0, err
    # the float references agree with torch to float32 precision
    tau_t = quantize.torch_predict(m, cal[:1])[0]
    assert np.abs(intref.run_f32(a, cal[0], np.float64) - tau_t).max() < 1e-4
    assert np.abs(intref.run_f32(a, cal[0], np.float32) - tau_t).max() < 1e-4
    # batched run = per-sequence runs
    tau_b, acc_b = intref.run_s8(q, np.stack(cal[:2]))
    tau_0, acc_0 = intref.run_s8(q, cal[0])
    assert np.array_equal(acc_b[0], acc_0) and np.array_equal(tau_b[0], tau_0)


def test_input_quantisation_and_bad_input():
    m = small_model("lstm")
    q = quantize.quantize_arrays(quantize.model_arrays(m), s_x=0.02, s_fc=0.01)
    # z = (x - mean) * inv_std; v = z / s_x; floor(v + 0.5), clamped
    x = q.input_mean + np.array([0.0, 0.01, -0.01, 0.03, 10.0, -10.0]) / q.input_inv_std
    xq = intref.quantize_input(q, x[None])[0]
    z = (x - q.input_mean) * q.input_inv_std
    assert xq.tolist() == np.clip(np.floor(z / 0.02 + 0.5), -128, 127).tolist()
    assert xq[4] == 127 and xq[5] == -128
    with pytest.raises(ValueError):
        intref.run_s8(q, np.full((3, 6), np.nan))


# ---------------------------------------------------------------- export (Python side)

def _export(model, out: Path, name: str, **kw):
    kw.setdefault("git_commit", FIXED_COMMIT)
    kw.setdefault("command", f"armloop export (test) --name {name}")
    return export.export_model(model, {"untrained": True, "seed": 0, "init": "test"}, out_dir=out, name=name, **kw)


def test_export_deterministic_and_prefixed(tmp_path):
    files = {}
    for sub in ("a", "b"):
        res = _export(small_model("gru"), tmp_path / sub, "unit_gru")
        files[sub] = {k: p.read_bytes() for k, p in res.files.items()}
    assert files["a"] == files["b"], "same inputs must give byte-identical headers"
    assert sorted(files["a"]) == ["unit_gru_f32.h", "unit_gru_f32_vectors.h", "unit_gru_s8.h", "unit_gru_s8_vectors.h"]
    for fname, blob in files["a"].items():
        text = blob.decode()
        assert "GENERATED FILE - DO NOT EDIT" in text and "armloop export" in text
        assert "UNTRAINED" in text and f"exported at git commit: {FIXED_COMMIT}" in text
        prefix = fname[:-2] if not fname.endswith("_vectors.h") else fname[:-len("_vectors.h")] + "_vectors"
        for sym in re.findall(r"static const [\w ]+?\b(\w+)\s*(?:\[|=)", text):
            assert sym.startswith(prefix + "_"), f"{fname}: symbol {sym} lacks the prefix {prefix}_"
        for mac in re.findall(r"#define (\w+)", text):
            assert mac.startswith(prefix.upper() + "_"), f"{fname}: macro {mac} lacks the prefix"
    s8 = files["a"]["unit_gru_s8.h"].decode()
    assert '#include "armloop_nn/armloop_nn.h"' in s8
    assert "static const armloop_nn_rnn_s8_model unit_gru_s8_model = {" in s8
    assert "static const armloop_nn_rnn_f32_model unit_gru_f32_model = {" in files["a"]["unit_gru_f32.h"].decode()
    assert "max |tau_s8 - tau_torch|" in s8


def test_export_float_literals_round_trip(tmp_path):
    m = small_model("lstm")
    res = _export(m, tmp_path, "rt_lstm", precisions=["f32"])
    text = res.files["rt_lstm_f32.h"].read_text()
    a = quantize.model_arrays(m)
    for name, key in (("lstm_weight_ih", "w_ih"), ("lstm_weight_hh", "w_hh"), ("lstm_bias", "lstm_bias"),
                      ("fc_weight", "fc_w"), ("head_bias", "head_b")):
        got = c_array(text, f"rt_lstm_f32_{name}").astype(np.float32)
        assert np.array_equal(got, a[key].ravel()), name
    assert np.array_equal(c_array(text, "rt_lstm_f32_input_inv_std"), 1.0 / a["input_std"])


def test_export_s8_arrays_match_quantized_model(tmp_path):
    res = _export(small_model("lstm"), tmp_path, "qa_lstm", precisions=["s8"])
    q = res.qmodel
    text = res.files["qa_lstm_s8.h"].read_text()
    for name, arr in (("lstm_weight_ih", q.w_ih), ("lstm_weight_hh", q.w_hh), ("lstm_bias", q.b_ih),
                      ("lstm_ih_multiplier", q.ih_mult), ("lstm_hh_shift", q.hh_shift), ("fc_weight", q.fc_w),
                      ("fc_multiplier", q.fc_mult), ("head_bias", q.head_b)):
        assert np.array_equal(c_array(text, f"qa_lstm_s8_{name}", int), np.asarray(arr).ravel()), name
    vec = res.files["qa_lstm_s8_vectors.h"].read_text()
    x = c_array(vec, "qa_lstm_s8_vectors_input").reshape(-1, 6)
    tau, acc = intref.run_s8(q, x)
    assert np.array_equal(c_array(vec, "qa_lstm_s8_vectors_head_acc", int).reshape(-1, 2), acc)
    assert np.array_equal(c_array(vec, "qa_lstm_s8_vectors_tau").reshape(-1, 2), tau)


def _write_dataset(root: Path) -> Path:
    """A tiny data set in armloop.learn.dataset's format (load_dataset verifies its sha256)."""
    root.mkdir(parents=True)
    rng = np.random.default_rng(5)
    entries, h = [], hashlib.sha256()
    for i, split in enumerate(["train", "train", "test"]):
        n = 600
        t = np.arange(n) * 1e-3
        q = np.stack([-1.5 + 0.4 * np.sin(2 * t + i), 0.3 * np.cos(3 * t + i)], 1)
        dq = np.gradient(q, t, axis=0)
        qdd = np.gradient(dq, t, axis=0)
        tau = np.stack([20 * q[:, 0] + 2 * qdd[:, 0], 5 * q[:, 1] + qdd[:, 1]], 1) + rng.normal(0, 0.1, (n, 2))
        name = f"traj{i}"
        np.savez(root / f"{name}.npz", t=t, q=q, dq=dq, qdd=qdd, tau=tau)
        h.update((root / f"{name}.npz").read_bytes())
        entries.append({"name": name, "split": split, "samples": n, "file": f"{name}.npz",
                        "log": f"logs/{split}/{name}.blf", "log_sha256": f"{i:064x}"})
    meta = {"format": "armloop-dataset-1", "dt": 1e-3, "trajectories": entries, "dataset_sha256": h.hexdigest(),
            "source": {"manifest": None, "manifest_sha256": None,
                       "logs": [{"log": e["log"], "sha256": e["log_sha256"]} for e in entries]}}
    (root / "dataset.json").write_text(json.dumps(meta))
    return root


def test_export_with_dataset(tmp_path):
    ds = _write_dataset(tmp_path / "ds")
    m = small_model("lstm")
    res = _export(m, tmp_path / "out", "ds_lstm", dataset=ds, vector_steps=32)
    s8 = res.files["ds_lstm_s8.h"].read_text()
    f32 = res.files["ds_lstm_f32.h"].read_text()
    meta = json.loads((ds / "dataset.json").read_text())
    for text in (s8, f32):
        assert f"dataset_sha256: {meta['dataset_sha256']}" in text
        assert "logs/test/traj2.blf sha256 " + f"{2:064x}" in text
        assert "torque RMSE (N m): joint 1" in text and "variance explained" in text
    assert "integer reference" in s8 and "torch float32" in f32
    vec = res.files["ds_lstm_s8_vectors.h"].read_text()
    assert "held-out trajectory traj2, samples 300..331" in vec
    x = c_array(vec, "ds_lstm_s8_vectors_input").reshape(-1, 6)
    with np.load(ds / "traj2.npz") as z:
        feats = np.concatenate([z["q"], z["dq"], z["qdd"]], 1)
    assert np.array_equal(x, feats[300:332].astype(np.float32).astype(np.float64))
    assert res.report["s8_test"]["samples"] == 600 and "s8_vs_torch" in res.report


def test_export_calib_npz_and_errors(tmp_path):
    m = small_model("gru")
    a = quantize.model_arrays(m)
    seqs = export.synthetic_sequences(a["input_mean"], a["input_std"], 2, 500, 11, 0.5, 2.0, 1.5)
    np.savez(tmp_path / "cal.npz", x=np.stack(seqs))
    res = _export(m, tmp_path / "out", "cal_gru", calib=tmp_path / "cal.npz", precisions=["s8"])
    assert res.qmodel.calibration["sequences"] == 2
    assert "cal.npz (sha256 " in res.files["cal_gru_s8.h"].read_text()
    np.savez(tmp_path / "bad.npz", y=np.zeros(3))
    with pytest.raises(export.ExportError, match="needs an array"):
        _export(m, tmp_path / "out", "cal_gru", calib=tmp_path / "bad.npz")
    with pytest.raises(export.ExportError, match="C identifier"):
        _export(m, tmp_path / "out", "Bad-Name")
    with pytest.raises(export.ExportError, match="no such model file"):
        export.load_model_file(tmp_path / "missing.pt")
    (tmp_path / "garbage.pt").write_bytes(b"not a torch file")
    with pytest.raises(export.ExportError, match="not a readable armloop model file"):
        export.load_model_file(tmp_path / "garbage.pt")
    torch.save({"format": "something else"}, tmp_path / "other.pt")
    with pytest.raises(export.ExportError, match="not an armloop model file"):
        export.load_model_file(tmp_path / "other.pt")
    with pytest.raises(export.ExportError, match="not both"):
        _export(m, tmp_path / "out", "cal_gru", calib=tmp_path / "cal.npz", dataset=tmp_path)


def test_export_cli(tmp_path):
    from typer.testing import CliRunner

    from armloop.cli import app

    runner = CliRunner()
    r = runner.invoke(app, ["export", str(tmp_path / "missing.pt"), "--out-dir", str(tmp_path)])
    try:
        output = r.output + (r.stderr or "")
    except ValueError:  # older click: stderr mixed into output
        output = r.output
    assert r.exit_code == 1 and "no such model file" in output, output
    model_path = save_model(small_model("lstm"), tmp_path / "m.pt", {"config": {"epochs": 1}, "seed": 3})
    r = runner.invoke(app, ["export", str(model_path), "--out-dir", str(tmp_path / "out"), "--name", "cli_lstm",
                            "--precision", "s8", "--vector-steps", "16"])
    assert r.exit_code == 0, r.output
    text = (tmp_path / "out" / "cli_lstm_s8.h").read_text()
    assert "command: armloop export" in text and '"epochs": 1' in text and "seed: 3" in text
    assert "m.pt (sha256 " in text and "UNTRAINED" not in text
    assert "#define CLI_LSTM_S8_TRAINED 1" in text
    assert not (tmp_path / "out" / "cli_lstm_f32.h").exists()


# ---------------------------------------------------------------- the C runtime

@pytest.fixture(scope="module")
def build_dir(tmp_path_factory):
    runtime_sources()
    return tmp_path_factory.mktemp("nn_build")


def test_activation_functions_bit_exact(build_dir):
    v = np.arange(-32768, 32768)
    for variant in ("default", "native"):
        res = run_harness(compile_harness(build_dir, variant=variant), "act")
        got = np.array(res["rows"], dtype=np.int64)
        assert got.shape == (65536, 3) and np.array_equal(got[:, 0], v)
        for col, ref, what in ((1, intref.sigmoid_q15(v), "sigmoid_q15"), (2, intref.tanh_q15(v), "tanh_q15")):
            bad = np.nonzero(got[:, col] != ref)[0]
            assert bad.size == 0, f"{what} ({variant}) differs at v = {v[bad[0]]}: C {got[bad[0], col]} vs {ref[bad[0]]}"


@pytest.fixture(scope="module")
def exported(tmp_path_factory):
    """Untrained models exported into a temporary directory: small and paper-size."""
    out = tmp_path_factory.mktemp("nn_export")
    res = {}
    for cell in ("lstm", "gru"):
        res[f"small_{cell}"] = _export(small_model(cell, seed=1), out, f"small_{cell}")
        torch.manual_seed(0)
        res[f"paper_{cell}"] = _export(InverseDynamicsRNN(cell).eval(), out, f"paper_{cell}")
    return out, res


@pytest.mark.parametrize("prec", ["s8", "f32"])
@pytest.mark.parametrize("model", ["small_lstm", "small_gru", "paper_lstm", "paper_gru"])
def test_exported_headers_run_in_c(build_dir, exported, model, prec):
    out, _ = exported
    check_header_pair(out, f"{model}_{prec}", build_dir)


@pytest.mark.parametrize("cell", ["lstm", "gru"])
def test_s8_stream_edge_cases_in_c(build_dir, exported, cell):
    """A longer stream with out-of-range inputs (x_q clamps, saturated gates) and a NaN
    step (BAD_INPUT, zeros, state untouched), bit-exact against the integer reference."""
    out, res = exported
    q = res[f"small_{cell}"].qmodel
    a_std = 1.0 / q.input_inv_std
    rng = np.random.default_rng(12)
    x = export.synthetic_sequences(q.input_mean, a_std, 1, 400, 99, 1.0, 40.0, 4.0)[0]
    x[50:60] += 50.0 * a_std  # far outside the calibrated range
    x[200:210] -= 50.0 * a_std
    x += rng.normal(0, 0.05, x.shape) * a_std
    x_nan = np.insert(x, 120, np.nan, axis=0)
    x_nan[120, 1:] = 0.0
    tau_ref, acc_ref = intref.run_s8(q, x)
    for variant in VARIANTS:
        exe = compile_harness(build_dir, out, f"small_{cell}_s8", variant, vectors=False)
        status, acc, tau = parse_steps(run_harness(exe, "stdin", rows_text(x_nan)), True, 2)
        assert status[120] == 1 and np.all(tau[120] == 0.0), "a NaN input must give BAD_INPUT and zero torque"
        keep = np.arange(len(status)) != 120
        assert np.all(status[keep] == 0)
        assert np.array_equal(acc[keep], acc_ref), f"{cell} ({variant}): head accumulators differ from intref"
        np.testing.assert_allclose(tau[keep], tau_ref, rtol=S8_TAU_RTOL, atol=1e-12)


def _committed() -> list[str]:
    if not MODELS_DIR.is_dir():
        return []
    # RNN models only: the IK seed headers (armloop_nn_ik_seed_*) have their own harness
    # (tests/python/test_ik_seed_export.py)
    return sorted(p.name[:-2] for p in MODELS_DIR.glob("*.h")
                  if p.name.endswith(("_s8.h", "_f32.h")) and (MODELS_DIR / (p.name[:-2] + "_vectors.h")).exists()
                  and "armloop_nn_rnn_" in p.read_text())


@pytest.mark.parametrize("prefix", _committed() or ["(none committed)"])
def test_committed_model_headers(build_dir, prefix):
    if prefix == "(none committed)":
        pytest.skip(f"no model headers in {MODELS_DIR} yet")
    check_header_pair(MODELS_DIR, prefix, build_dir)


# The four shipped models: trained, with their golden vectors beside them.
def test_shipped_models_present():
    missing = [p for p in SHIPPED if not ((MODELS_DIR / f"{p}.h").exists() and (MODELS_DIR / f"{p}_vectors.h").exists())]
    assert not missing, f"firmware/models/ lacks the shipped model headers {missing} (armloop export)"
    untrained = [p for p in SHIPPED if f"#define {p.upper()}_TRAINED 1" not in (MODELS_DIR / f"{p}.h").read_text()]
    assert not untrained, f"firmware/models/: {untrained} are untrained placeholders (export the trained models)"


def test_headers_compile_as_cxx17(exported, tmp_path):
    """The firmware is C++17 with -Wconversion: the headers must compile there too."""
    gxx = shutil.which("g++")
    if not gxx:
        pytest.skip("no g++")
    out, _ = exported
    src = tmp_path / "tu.cpp"
    src.write_text("".join(f'#include "{n}.h"\n' for n in ("small_lstm_f32", "small_lstm_s8", "small_gru_f32",
                                                          "small_gru_s8", "small_lstm_s8_vectors"))
                   + "int main() { return small_lstm_s8_model.hidden_size + small_gru_f32_model.fc_size"
                     " + (int)sizeof(small_lstm_s8_vectors_input) == 0; }\n")
    cmd = [gxx, "-std=c++17", "-Wall", "-Wextra", "-Wpedantic", "-Wshadow", "-Wconversion", "-Werror",
           "-I", str(NN_INCLUDE), "-I", str(out), "-c", str(src), "-o", str(tmp_path / "tu.o")]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-4000:]
