"""IK seed network end to end: torch model -> int8 (seed_intref) -> C headers
(seed_export) -> compiled into tests/nn/ik_seed_harness.c with the firmware/nn
runtime -> the same joint angles as torch (f32, within tolerance) and as the
integer reference (s8, bit-exact accumulators). Also the committed
firmware/models/tsai7_ik_* headers, when they exist."""

from __future__ import annotations

import subprocess
from pathlib import Path

import numpy as np
import pytest
import torch

from armloop import paths
from armloop.ik import seed_export, seed_intref
from armloop.ik.arms import TSAI7
from armloop.ik.data import uniform_joint_samples
from armloop.ik.seednet import IkSeedNet, fit_normalisation, predict
from nn_c_support import CFLAGS, NN_INCLUDE, NN_SRC, VARIANTS, c_array, compile_c, gcc, runtime_objects

REPO = paths.REPO_ROOT
HARNESS = REPO / "tests" / "nn" / "ik_seed_harness.c"
MODELS = REPO / "firmware" / "models"
F32_ATOL = 2e-5  # rad, times output_std; float32 layers vs torch's summation order


def compile_harness(out: Path, header_dir: Path, prefix: str, variant: str = "default") -> Path:
    exe = out / f"ik_seed_{prefix}_{variant}"
    objs = runtime_objects(out.parent, variant)
    compile_c([gcc(), *CFLAGS, *VARIANTS[variant], "-I", str(NN_INCLUDE), "-I", str(NN_SRC), "-I", str(header_dir),
          f'-DSEED_HEADER="{prefix}.h"', f'-DSEED_VECTORS="{prefix}_vectors.h"', f"-DSEED_PREFIX={prefix}",
          f"-DSEED_S8={1 if prefix.endswith('_s8') else 0}", str(HARNESS), *map(str, objs), "-lm", "-o", str(exe)])
    return exe


def run_harness(exe: Path, mode: str = "vectors", stdin: str | None = None, extra=()) -> tuple[dict, list]:
    proc = subprocess.run([str(exe), mode, *extra], input=stdin, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, f"{exe.name} {mode}: rc {proc.returncode}\n{proc.stderr[-3000:]}"
    head, rows = {}, []
    for ln in proc.stdout.splitlines():
        if ln[:1].isalpha():
            k, _, v = ln.partition(" ")
            head[k] = v
        else:
            rows.append(ln.split())
    return head, rows


def check_pair(header_dir: Path, prefix: str, out: Path, variants=tuple(VARIANTS)) -> dict:
    s8 = prefix.endswith("_s8")
    vec = (header_dir / f"{prefix}_vectors.h").read_text()
    text = (header_dir / f"{prefix}.h").read_text()
    n_j = int(c_array(text, f"{prefix}_q_default").size)
    q_torch = c_array(vec, f"{prefix}_vectors_q_torch").reshape(-1, n_j)
    measured = {}
    for variant in variants:
        exe = compile_harness(out, header_dir, prefix, variant)
        head, rows = run_harness(exe)
        assert head["validate"] == "0", head
        status = np.array([int(r[1]) for r in rows])
        q = np.array([[float(v) for v in r[2:2 + n_j]] for r in rows])
        assert q.shape == q_torch.shape and np.all(status == 0)
        if s8:
            acc = np.array([[int(v) for v in r[2 + n_j:]] for r in rows])
            acc_ref = c_array(vec, f"{prefix}_vectors_acc", int).reshape(acc.shape)
            bad = np.argwhere(acc != acc_ref)
            assert bad.size == 0, f"{prefix} ({variant}): accumulators differ at {bad[:3].tolist()}"
            q_ref = c_array(vec, f"{prefix}_vectors_q").reshape(q.shape)
            assert np.array_equal(q.astype(np.float32), q_ref.astype(np.float32)), f"{prefix} ({variant}): q"
            measured[variant] = float(np.abs(q - q_torch).max())
        else:
            std = np.ones(n_j)
            for s in range(8):
                name = f"{prefix}_s{s}_output_std"
                if name not in text:
                    break
                oj = c_array(text, f"{prefix}_s{s}_output_joints", int)
                std[oj] = c_array(text, name)
            err = np.abs(q - q_torch)
            tol = F32_ATOL * std[None, :] + 1e-6 * np.abs(q_torch)
            assert np.all(err <= tol), f"{prefix} ({variant}): f32 vs torch {err.max():.3g} rad"
            measured[variant] = float(err.max())
    return measured


def small_seed(stages, hidden=(16, 12), seed=0) -> IkSeedNet:
    torch.manual_seed(seed)
    m = IkSeedNet(TSAI7, stages, hidden)
    q, p = uniform_joint_samples(2000, 5)
    fit_normalisation(m, p, q)
    return m.eval()


@pytest.fixture(scope="module")
def exported(tmp_path_factory):
    """A 2-stage HNN (joints 1-3, then 4-6 from them) with random weights, exported."""
    d = tmp_path_factory.mktemp("ikseed")
    m = small_seed([(0, 1, 2), (3, 4, 5)])
    _, p = uniform_joint_samples(500, 6)
    qs = seed_intref.quantize_seed(m, p)
    targets = np.concatenate([p[:20], [[0.0, 0.0, 3.0]]])  # one far outside the calibration range
    files = seed_export.write_headers(d, "tiny_ik", m, qs, targets, ["test banner"], ["test banner s8"], ["v"])
    return d, m, qs, targets, files


def test_hnn_headers_run_in_c(exported, tmp_path):
    d = exported[0]
    check_pair(d, "tiny_ik_f32", tmp_path)
    check_pair(d, "tiny_ik_s8", tmp_path)


def test_export_is_deterministic(exported, tmp_path):
    d, m, qs, targets, files = exported
    again = seed_export.write_headers(tmp_path, "tiny_ik", m, qs, targets, ["test banner"], ["test banner s8"], ["v"])
    for name, path in files.items():
        assert path.read_bytes() == again[name].read_bytes(), name


def test_s8_reference_tracks_the_float_model(exported):
    _, m, qs, _, _ = exported
    _, p = uniform_joint_samples(1000, 7)
    q_f = predict(m, p)
    q_s8, acc = seed_intref.run_s8(qs, p)
    assert acc.shape == (1000, 6)
    # int8 over two stages: within a few percent of each joint's spread
    spread = q_f.std(0)[:6]
    assert np.all(np.abs(q_s8 - q_f)[:, :6].mean(0) < 0.05 * spread + 1e-3)
    assert np.all(q_s8[:, 6] == 0.0)  # q7 keeps q_default
    assert np.all(TSAI7.within_limits(q_s8))


def test_bad_target_gives_bad_input_and_the_default(exported, tmp_path):
    d = exported[0]
    for prefix in ("tiny_ik_f32", "tiny_ik_s8"):
        exe = compile_harness(tmp_path, d, prefix)
        _, rows = run_harness(exe, "stdin", "nan 0 0\n0.1 0.2 inf\n0.1 -0.3 0.2\n")
        assert [int(r[1]) for r in rows] == [1, 1, 0], prefix
        assert all(float(v) == 0.0 for v in rows[0][2:9])


def test_committed_tsai7_headers(tmp_path):
    if not (MODELS / "tsai7_ik_f32.h").exists():
        pytest.skip("firmware/models/tsai7_ik_*.h not generated yet (armloop ik-seed --out DIR)")
    f32 = check_pair(MODELS, "tsai7_ik_f32", tmp_path)
    s8 = check_pair(MODELS, "tsai7_ik_s8", tmp_path)
    print(f"tsai7 seed: f32 max |q_C - q_torch| {f32} rad; s8 max |q_C - q_torch| {s8} rad")
    exe = compile_harness(tmp_path, MODELS, "tsai7_ik_f32")
    text = (MODELS / "tsai7_ik_f32.h").read_text()
    assert "#define TSAI7_IK_F32_TRAINED 1" in text and "measured accuracy" in text
    for prefix in ("tsai7_ik_f32", "tsai7_ik_s8"):  # a figure, never a gate
        head, _ = run_harness(compile_harness(tmp_path, MODELS, prefix, "native"), "bench", extra=("20000",))
        print(f"{prefix}: {head['ns_per_run']} ns per seed median round, {head['ns_per_run_min']} fastest "
              f"(path {head['path']}, -march=native)")
    del exe


def test_ik_seed_cli_is_deterministic(tmp_path):
    """`armloop ik-seed` end to end on a tiny budget, twice: identical headers, a banner that
    says what made them, and C that agrees with them."""
    import sys

    hdr = tmp_path / "headers"
    names = ("tsai7_ik_f32.h", "tsai7_ik_s8.h", "tsai7_ik_f32_vectors.h", "tsai7_ik_s8_vectors.h")
    first = {}
    for k in range(2):  # the same command line twice (the run dir is not in the banner)
        cmd = [sys.executable, "-m", "armloop", "ik-seed", "--out", str(tmp_path / f"run{k}"), "--header-dir",
               str(hdr), "--n-train", "1500", "--n-eval", "500", "--epochs", "2", "--hidden", "8"]
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=600, cwd=REPO)
        assert proc.returncode == 0, proc.stderr[-3000:]
        if k == 0:
            first = {n: (hdr / n).read_bytes() for n in names}
    for name in names:
        assert (hdr / name).read_bytes() == first[name], name
    outs = [hdr]
    banner = (outs[0] / "tsai7_ik_s8.h").read_text().split("*/")[0]
    for needle in ("uniform_workspace_targets(n=1500, seed=1)", "uniform_joint_samples(n=500, seed=2)",
                   "git commit:", "measured accuracy", "s8 (integer reference", "quantisation:", "--hidden 8"):
        assert needle in banner, needle
    check_pair(outs[0], "tsai7_ik_s8", tmp_path, variants=("default",))
    assert (tmp_path / "run1" / "metrics.json").exists()
    proc = subprocess.run([sys.executable, "-m", "armloop", "ik-seed", "--out", str(tmp_path / "bad"),
                           "--stages", "1-7"], capture_output=True, text=True, timeout=120, cwd=REPO)
    assert proc.returncode == 2 and "q7" in proc.stderr
