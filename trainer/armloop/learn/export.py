"""`armloop export`: a trained InverseDynamicsRNN -> C headers for the firmware NN runtime.

Per model and precision one header and its golden vectors (default out dir firmware/models/):

    <name>_f32.h          float32 weights, armloop_nn_rnn_f32_model <name>_f32_model
    <name>_f32_vectors.h  a fixed raw input sequence and the torch float torques per step
    <name>_s8.h           int8 weights, int32 biases, multipliers, armloop_nn_rnn_s8_model <name>_s8_model
    <name>_s8_vectors.h   the same inputs, torch torques, and the integer reference's head
                          int32 accumulators and torques per step (intref.run_s8)

The struct types are those of firmware/nn/include/armloop_nn/armloop_nn.h, the arithmetic
that of docs/nn_runtime.md. Every symbol is prefixed `<name>_<prec>_`, every macro
`<NAME>_<PREC>_`, so all headers can share one translation unit. Aggregates are
initialised positionally (valid C99 and C++17). The files are deterministic: the same model,
data, command line and repository state give byte-identical headers (no timestamps).

Calibration (s8) and the golden vectors use the data set's training / held-out trajectories
when --dataset is given; otherwise a --calib .npz or deterministic synthetic inputs
(smooth pseudo-random sequences in the model's normalisation range), so an untrained model
exports too.
"""

from __future__ import annotations

import json
import math
import platform
import re
import shlex
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Optional, Sequence

import numpy as np

from armloop import paths
from armloop.learn import intref, quantize
from armloop.learn.provenance import sha256_file

PRECISIONS = ("f32", "s8")
DEFAULT_OUT_DIR = paths.REPO_ROOT / "firmware" / "models"
DEFAULT_VECTOR_STEPS = 64
SYNTH_SEED = 20240613
SYNTH_CAL_SEQUENCES = 8
SYNTH_CAL_STEPS = 2000
DT = 0.001
_NAME_RE = re.compile(r"^[a-z][a-z0-9_]*$")


class ExportError(Exception):
    """A user-facing export failure (bad model file, bad data, bad name)."""


# ---------------------------------------------------------------- inputs

@dataclass
class ExportData:
    """What calibration, accuracy and the vectors run on."""

    calibration: list[np.ndarray]  # raw (T, 6) sequences
    calibration_source: str
    test_inputs: list[np.ndarray] = field(default_factory=list)
    test_targets: list[np.ndarray] = field(default_factory=list)
    test_names: list[str] = field(default_factory=list)
    vector_input: Optional[np.ndarray] = None  # (steps, 6), float32-representable doubles
    vector_source: str = ""
    dataset_lines: list[str] = field(default_factory=list)
    dataset_sha256: Optional[str] = None


def _display_path(p: Path) -> str:
    p = Path(p).resolve()
    try:
        return p.relative_to(paths.REPO_ROOT).as_posix()
    except ValueError:
        return p.as_posix()


def load_model_file(path: Path):
    """(model, meta) of a model file, or ExportError with the reason."""
    from armloop.learn import models

    path = Path(path)
    if not path.exists():
        raise ExportError(f"{path}: no such model file")
    if not path.is_file():
        raise ExportError(f"{path}: not a file")
    try:
        model, meta = models.load_model(path)
    except ValueError as e:  # the loader's own format check
        raise ExportError(f"{path}: not an armloop model file ({e})") from None
    except Exception as e:  # torch.load raises many kinds (UnpicklingError, RuntimeError, KeyError, ...)
        raise ExportError(f"{path}: not a readable armloop model file ({type(e).__name__}: {e})") from None
    return model, dict(meta or {})


def untrained_model(cell: str, seed: int = 0, hidden: int = 200, fc: int = 50):
    """A freshly initialised InverseDynamicsRNN (torch.manual_seed(seed)) and its meta."""
    import torch

    from armloop.learn import models

    if cell not in models.CELLS:
        raise ExportError(f"cell must be one of {models.CELLS}, got {cell!r}")
    torch.manual_seed(seed)
    model = models.InverseDynamicsRNN(cell, hidden=hidden, fc=fc).eval()
    meta = {"untrained": True, "seed": seed,
            "init": f"InverseDynamicsRNN({cell!r}, hidden={hidden}, fc={fc}) after torch.manual_seed({seed}); "
                    "normalisation buffers at their defaults (mean 0, std 1)"}
    return model, meta


def synthetic_sequences(mean: np.ndarray, std: np.ndarray, n: int, steps: int, seed: int,
                        f_lo: float, f_hi: float, amplitude: float) -> list[np.ndarray]:
    """Smooth pseudo-random raw inputs: per feature mean + std * amplitude * (sum of 3
    sinusoids with weights summing to 1), deterministic in seed (numpy PCG64)."""
    rng = np.random.Generator(np.random.PCG64(seed))
    t = np.arange(steps, dtype=np.float64) * DT
    out = []
    for _ in range(n):
        x = np.empty((steps, mean.size))
        for k in range(mean.size):
            w = rng.uniform(0.2, 1.0, 3)
            w /= w.sum()
            f = rng.uniform(f_lo, f_hi, 3)
            ph = rng.uniform(0.0, 2.0 * math.pi, 3)
            s = (w[:, None] * np.sin(2.0 * math.pi * f[:, None] * t[None, :] + ph[:, None])).sum(0)
            x[:, k] = mean[k] + std[k] * amplitude * s
        out.append(x)
    return out


def _source_logs(meta: dict) -> list[str]:
    """The source log hashes of a data set's meta: source.logs [{log, sha256}], or any
    entries carrying log_sha256 (collect-style), deduplicated, in order."""
    src = meta.get("source")
    pairs = [(e.get("log"), e.get("sha256")) for e in ((src.get("logs") if isinstance(src, dict) else None) or [])
             if isinstance(e, dict)]
    pairs += [(e.get("log"), e.get("log_sha256")) for e in meta.get("trajectories") or [] if isinstance(e, dict)]
    return [f"{log} sha256 {digest}" for log, digest in dict.fromkeys(p for p in pairs if p[1])]


def _vector_from(x: np.ndarray, steps: int) -> tuple[np.ndarray, int]:
    n = x.shape[0]
    if n < steps:
        raise ExportError(f"held-out trajectory has {n} samples, fewer than --vector-steps {steps}")
    start = min(n // 2, n - steps)
    return np.asarray(x[start:start + steps], np.float32).astype(np.float64), start


def _load_calib_npz(path: Path) -> list[np.ndarray]:
    path = Path(path)
    try:
        with np.load(path, allow_pickle=False) as z:
            keys = set(z.files)
            if "x" in keys or "features" in keys:
                x = np.asarray(z["x" if "x" in keys else "features"], np.float64)
            elif {"q", "dq", "qdd"} <= keys:
                x = np.concatenate([np.asarray(z[k], np.float64) for k in ("q", "dq", "qdd")], axis=-1)
            else:
                raise ExportError(f"{path}: needs an array x / features (T, 6) or (B, T, 6), or q, dq, qdd; "
                                  f"has {sorted(keys)}")
    except ExportError:
        raise
    except Exception as e:
        raise ExportError(f"{path}: not a readable .npz ({type(e).__name__}: {e})") from None
    seqs = [x] if x.ndim == 2 else list(x)
    if not seqs or any(s.ndim != 2 or s.shape[1] != 6 or s.shape[0] < 1 for s in seqs):
        raise ExportError(f"{path}: calibration inputs must be (T, 6) or (B, T, 6), got {x.shape}")
    if not all(np.all(np.isfinite(s)) for s in seqs):
        raise ExportError(f"{path}: calibration inputs are not finite")
    return seqs


def prepare_data(arrays: dict, dataset: Optional[Path] = None, calib: Optional[Path] = None,
                 vector_steps: int = DEFAULT_VECTOR_STEPS) -> ExportData:
    mean, std = arrays["input_mean"], arrays["input_std"]
    if vector_steps < 1:
        raise ExportError("--vector-steps must be >= 1")
    if dataset is not None and calib is not None:
        raise ExportError("give --dataset or --calib, not both (with a data set, calibration uses its training split)")
    if dataset is not None:
        from armloop.learn import dataset as dataset_mod

        try:
            ds = dataset_mod.load_dataset(dataset, verify=True)
        except (dataset_mod.DatasetError, KeyError, ValueError, OSError) as e:
            raise ExportError(f"dataset: {e}") from None
        if not ds.train:
            raise ExportError(f"dataset {dataset}: no training trajectories to calibrate on")
        meta = ds.meta
        d = ExportData(calibration=[t.features() for t in ds.train],
                       calibration_source=f"training trajectories of the data set ({len(ds.train)}, "
                                          f"{sum(len(t) for t in ds.train)} samples)")
        d.dataset_sha256 = meta.get("dataset_sha256")
        d.dataset_lines = [f"dataset: {_display_path(Path(dataset))}",
                           f"dataset_sha256: {d.dataset_sha256 or '(not in dataset.json)'}",
                           f"dataset format: {meta.get('format', '(none)')}, "
                           f"{len(ds.train)} train + {len(ds.test)} test trajectories"]
        src = meta.get("source")
        if isinstance(src, dict) and src.get("manifest_sha256"):
            d.dataset_lines.append(f"collect manifest sha256: {src['manifest_sha256']}")
        elif isinstance(src, str):
            d.dataset_lines.append(f"dataset source: {src}")
        logs = _source_logs(meta)
        if logs:
            d.dataset_lines.append(f"source logs ({len(logs)}):")
            d.dataset_lines.extend("  " + s for s in logs)
        else:
            d.dataset_lines.append("source logs: (none in the dataset meta)")
        if ds.test:
            d.test_inputs = [t.features() for t in ds.test]
            d.test_targets = [t.targets() for t in ds.test]
            d.test_names = [t.name for t in ds.test]
            d.vector_input, start = _vector_from(d.test_inputs[0], vector_steps)
            d.vector_source = (f"held-out trajectory {ds.test[0].name}, samples {start}..{start + vector_steps - 1} "
                               f"(rounded to float32)")
        else:
            d.vector_input, start = _vector_from(d.calibration[0], vector_steps)
            d.vector_source = (f"training trajectory {ds.train[0].name} (the data set has no held-out split), "
                               f"samples {start}..{start + vector_steps - 1} (rounded to float32)")
        return d
    if calib is not None:
        d = ExportData(calibration=_load_calib_npz(calib),
                       calibration_source=f"{_display_path(Path(calib))} (sha256 {sha256_file(Path(calib))})")
    else:
        d = ExportData(calibration=synthetic_sequences(mean, std, SYNTH_CAL_SEQUENCES, SYNTH_CAL_STEPS, SYNTH_SEED,
                                                       0.2, 3.0, 2.0),
                       calibration_source=f"synthetic: {SYNTH_CAL_SEQUENCES} x {SYNTH_CAL_STEPS} steps of smooth "
                                          f"pseudo-random inputs, mean +- 2 std (seed {SYNTH_SEED})")
    d.dataset_lines = ["dataset: none given (no accuracy on held-out data)"]
    d.vector_input = np.asarray(
        synthetic_sequences(mean, std, 1, vector_steps, SYNTH_SEED + 1, 2.0, 20.0, 3.0)[0],
        np.float32).astype(np.float64)
    d.vector_source = (f"synthetic: smooth pseudo-random sequence, mean +- 3 std, 2..20 Hz (seed {SYNTH_SEED + 1}), "
                       f"rounded to float32")
    return d


# ---------------------------------------------------------------- C formatting

def c_f32(v: float) -> str:
    """float32 literal: %.9g (round-trips every float32) with the f suffix (no double rounding)."""
    v = float(np.float32(v))
    if not math.isfinite(v):
        raise ExportError("non-finite float in the model")
    s = "%.9g" % v
    if not any(ch in s for ch in ".e"):
        s += ".0"
    return s + "f"


def c_f64(v: float) -> str:
    """double literal: %.17g (round-trips every double)."""
    v = float(v)
    if not math.isfinite(v):
        raise ExportError("non-finite double in the model")
    s = "%.17g" % v
    if not any(ch in s for ch in ".e"):
        s += ".0"
    return s


def c_int(v: int) -> str:
    v = int(v)
    if v == intref.INT32_MIN:
        return "(-2147483647 - 1)"
    return str(v)


def _body(values: Sequence[str], per_line: int, indent: str = "  ") -> list[str]:
    return [indent + ", ".join(values[k:k + per_line]) + "," for k in range(0, len(values), per_line)]


def c_array(ctype: str, name: str, dims: str, values, fmt, per_line: int, comment: str = "") -> list[str]:
    vals = [fmt(v) for v in np.asarray(values).ravel()]
    lines = [f"/* {comment} */"] if comment else []
    lines.append(f"static const {ctype} {name}[{dims}] = {{")
    lines.extend(_body(vals, per_line))
    lines.append("};")
    return lines


def c_array2(ctype: str, name: str, rows: int, cols: int, values, fmt, comment: str = "") -> list[str]:
    a = np.asarray(values).reshape(rows, cols)
    lines = [f"/* {comment} */"] if comment else []
    lines.append(f"static const {ctype} {name}[{rows}][{cols}] = {{")
    for r in range(rows):
        lines.append("  {" + ", ".join(fmt(v) for v in a[r]) + "},")
    lines.append("};")
    return lines


def _comment_safe(s: str) -> str:
    return str(s).replace("*/", "* /").replace("/*", "/ *")


def _banner(title: str, lines: list[str]) -> list[str]:
    out = ["/*", f" * {title}", " *"]
    for ln in lines:
        out.append((" * " + _comment_safe(ln)).rstrip())
    out.append(" */")
    return out


# ---------------------------------------------------------------- provenance

def _training_lines(meta: dict) -> list[str]:
    if meta.get("untrained"):
        return ["training: UNTRAINED (initialisation only, not fitted to any data; not for control)",
                f"initialisation: {meta.get('init', '(unknown)')}",
                f"seed: {meta.get('seed')}"]
    lines = []
    cfg = meta.get("config", meta.get("train_config"))
    lines.append("training config: " + (json.dumps(cfg, sort_keys=True, default=str) if cfg is not None
                                        else "(none in the model meta)"))
    lines.append(f"seed: {meta.get('seed', '(none in the model meta)')}")
    for key, label in (("dataset_sha256", "trained on dataset_sha256"), ("git_commit", "trained at git commit"),
                       ("torch_version", "trained with torch")):
        if meta.get(key) is not None:
            lines.append(f"{label}: {meta[key]}")
    for key in ("epoch", "best_epoch", "val_loss"):
        if meta.get(key) is not None:
            lines.append(f"{key}: {meta[key]}")
    if meta.get("train_trajectories"):
        lines.append(f"train trajectories: {len(meta['train_trajectories'])}")
    if meta.get("metrics") is not None:
        lines.append("training metrics (from the model meta): " + json.dumps(meta["metrics"], sort_keys=True,
                                                                               default=str))
    return lines


def _is_trained(meta: dict) -> bool:
    return not meta.get("untrained", False)


def _accuracy_lines(title: str, m: dict, joints: int) -> list[str]:
    rmse = ", ".join(f"joint {j + 1} {m['rmse'][j]:.6g}" for j in range(joints))
    ve = ", ".join(f"joint {j + 1} {100.0 * m['variance_explained'][j]:.4f} %" for j in range(joints))
    return [f"{title}:", f"  torque RMSE (N m): {rmse}", f"  variance explained: {ve}",
            f"  over {m['samples']} samples"]


@dataclass
class ExportResult:
    files: dict[str, Path]
    qmodel: Optional[quantize.QuantizedRNN]
    report: dict


def export_model(model, meta: dict, out_dir: Path = DEFAULT_OUT_DIR, name: Optional[str] = None,
                 precisions: Sequence[str] = PRECISIONS, dataset: Optional[Path] = None,
                 calib: Optional[Path] = None, vector_steps: int = DEFAULT_VECTOR_STEPS,
                 command: Optional[str] = None, model_path: Optional[Path] = None,
                 git_commit: Optional[str] = "auto") -> ExportResult:
    """Writes the headers; returns their paths, the QuantizedRNN (s8) and the measured numbers."""
    from armloop.learn import models as models_mod
    import torch

    arrays = quantize.model_arrays(model)
    cell = arrays["cell"]
    name = name or f"twolink_{cell}"
    if not _NAME_RE.match(name):
        raise ExportError(f"model name {name!r} must be a lower-case C identifier ([a-z][a-z0-9_]*)")
    precisions = list(dict.fromkeys(precisions))
    for p in precisions:
        if p not in PRECISIONS:
            raise ExportError(f"precision must be one of {PRECISIONS}, got {p!r}")
    data = prepare_data(arrays, dataset, calib, vector_steps)
    if git_commit == "auto":
        git_commit = models_mod.git_commit()
    command = command or "(Python API: armloop.learn.export.export_model)"

    common = [f"command: {command}",
              f"model: {model_path_line(model_path)}",
              f"network: {cell.upper()}-{arrays['hidden_size']} -> FC-{arrays['fc_size']} -> head "
              f"{arrays['output_size']} (input {arrays['input_size']})",
              *_training_lines(meta),
              *data.dataset_lines]
    if dataset is None and isinstance(meta.get("dataset_source"), dict):
        logs = _source_logs({"source": meta["dataset_source"]})
        if logs:
            common.append(f"source logs of the training data (from the model meta, {len(logs)}):")
            common.extend("  " + s for s in logs)
    if (data.dataset_sha256 and meta.get("dataset_sha256") and meta["dataset_sha256"] != data.dataset_sha256):
        common.append(f"WARNING: the model was trained on dataset_sha256 {meta['dataset_sha256']}, not on this "
                      "data set: the accuracy below is on other data")
    common += [f"exported at git commit: {git_commit or '(unknown: not a git checkout)'}",
               f"exporter: torch {torch.__version__}, numpy {np.__version__}, python {platform.python_version()}"]

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    files: dict[str, Path] = {}
    report: dict[str, Any] = {"name": name, "cell": cell, "calibration_source": data.calibration_source}

    x_vec = data.vector_input
    tau_torch_vec = quantize.torch_predict(model, [x_vec])[0]
    have_test = bool(data.test_inputs)
    torch_test = quantize.torch_predict(model, data.test_inputs) if have_test else []

    qmodel = None
    for prec in precisions:
        prefix = f"{name}_{prec}"
        acc_lines: list[str] = []
        if prec == "f32":
            if have_test:
                m = quantize.torque_metrics(torch_test, data.test_targets)
                report["f32_test"] = m
                acc_lines = _accuracy_lines(f"measured accuracy, f32 (torch float32) on the held-out test trajectories "
                                            f"({', '.join(data.test_names)})", m, arrays["output_size"])
            else:
                acc_lines = ["measured accuracy, f32: not measured (no data set with held-out trajectories)"]
            header = render_f32_header(prefix, arrays, _banner_lines(prefix, common, acc_lines), _is_trained(meta))
            vec = render_vectors_header(prefix, "f32", x_vec, tau_torch_vec, None, None, None,
                                        _vector_banner(prefix, common, data.vector_source))
        else:
            qmodel = quantize.quantize_model(model, data.calibration, arrays)
            cal = qmodel.calibration
            q_lines = [f"quantisation: int8 per-row symmetric weights, int32 biases (docs/nn_runtime.md)",
                       f"calibration: {data.calibration_source}",
                       f"  s_x = {cal['z_abs_p']:.9g} / 127 = {qmodel.s_x:.9g} (the {cal['z_percentile']}th "
                       f"percentile of |z|; max |z| {cal['z_abs_max']:.6g})",
                       f"  s_fc = {cal['fc_abs_max']:.9g} / 127 = {qmodel.s_fc:.9g} (max |fc(h)| of the float model)",
                       f"  s_h = 1/128"]
            widened = {k: v for k, v in qmodel.notes.get("bias_widened_rows", {}).items() if v}
            if widened:
                q_lines.append(f"  rows whose s_w was widened to fit the bias in int32: {widened}")
            if have_test:
                s8_test = quantize.run_s8_sequences(qmodel, data.test_inputs)
                m = quantize.torque_metrics(s8_test, data.test_targets)
                d = quantize.torque_metrics(s8_test, torch_test)
                report["s8_test"] = m
                report["s8_vs_torch"] = d
                acc_lines = _accuracy_lines(f"measured accuracy, s8 (integer reference intref.run_s8) on the held-out "
                                            f"test trajectories ({', '.join(data.test_names)})", m, arrays["output_size"])
                where = "the held-out test trajectories"
            else:
                seqs = data.calibration
                d = quantize.torque_metrics(quantize.run_s8_sequences(qmodel, seqs), quantize.torch_predict(model, seqs))
                report["s8_vs_torch"] = d
                acc_lines = ["measured accuracy, s8: not measured (no data set with held-out trajectories)"]
                where = "the calibration inputs"
            acc_lines += [f"s8 vs torch float on {where}: max |tau_s8 - tau_torch| (N m): "
                          + ", ".join(f"joint {j + 1} {d['max_abs'][j]:.6g}" for j in range(arrays["output_size"])),
                          "  RMSE (N m): " + ", ".join(f"joint {j + 1} {d['rmse'][j]:.6g}"
                                                       for j in range(arrays["output_size"]))]
            header = render_s8_header(prefix, qmodel, _banner_lines(prefix, common, q_lines + acc_lines),
                                      _is_trained(meta))
            tau_q, acc_q, tr = intref.run_s8(qmodel, x_vec, return_trace=True)
            vec = render_vectors_header(prefix, "s8", x_vec, tau_torch_vec, tau_q, acc_q, tr["x_q"],
                                        _vector_banner(prefix, common, data.vector_source))
        for fname, text in ((f"{prefix}.h", header), (f"{prefix}_vectors.h", vec)):
            path = out_dir / fname
            _write_if_changed(path, text)
            files[fname] = path
    return ExportResult(files=files, qmodel=qmodel, report=report)


def model_path_line(model_path: Optional[Path]) -> str:
    if model_path is None:
        return "(in memory, no model file)"
    return f"{_display_path(Path(model_path))} (sha256 {sha256_file(Path(model_path))})"


def _write_if_changed(path: Path, text: str) -> None:
    data = text.encode()
    if path.exists() and path.read_bytes() == data:
        return
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_bytes(data)
    tmp.replace(path)


def _banner_lines(prefix: str, common: list[str], extra: list[str]) -> list[str]:
    return common + extra


def _vector_banner(prefix: str, common: list[str], source: str) -> list[str]:
    return [f"golden test vectors of {prefix}.h (tests/python/test_nn_export.py runs them through the C runtime)",
            f"input: {source}", *common]


TITLE = "GENERATED FILE - DO NOT EDIT. Generated by `armloop export` (trainer/armloop/learn/export.py)."


# ---------------------------------------------------------------- headers

def _guard(prefix: str, suffix: str = "") -> str:
    return (prefix + suffix + "_H").upper()


def _dims(P: str, a_in: int, hidden: int, fc: int, out: int, gates: int, cell: str, trained: bool) -> list[str]:
    return [f"#define {P}_INPUT_SIZE {a_in}",
            f"#define {P}_HIDDEN_SIZE {hidden}",
            f"#define {P}_FC_SIZE {fc}",
            f"#define {P}_OUTPUT_SIZE {out}",
            f"#define {P}_GATES {gates}",
            f"#define {P}_GATE_ROWS ({P}_GATES * {P}_HIDDEN_SIZE)",
            f"#define {P}_CELL ARMLOOP_NN_CELL_{cell.upper()}",
            f"#define {P}_TRAINED {1 if trained else 0}"]


def _norm_arrays(p: str, P: str, mean, inv_std, out_mean, out_std) -> list[str]:
    L: list[str] = []
    L += c_array("double", f"{p}_input_mean", f"{P}_INPUT_SIZE", mean, c_f64, 6,
                 "z = (x - input_mean) * input_inv_std; features q1, q2, dq1, dq2, qdd1, qdd2")
    L += c_array("double", f"{p}_input_inv_std", f"{P}_INPUT_SIZE", inv_std, c_f64, 6, "1 / input_std, in double")
    L += c_array("double", f"{p}_output_mean", f"{P}_OUTPUT_SIZE", out_mean, c_f64, 6,
                 "tau = y * output_std + output_mean, N m")
    L += c_array("double", f"{p}_output_std", f"{P}_OUTPUT_SIZE", out_std, c_f64, 6)
    return L


def render_f32_header(prefix: str, a: dict, banner: list[str], trained: bool) -> str:
    p, P = prefix, prefix.upper()
    cell, H, I, F, O = a["cell"], a["hidden_size"], a["input_size"], a["fc_size"], a["output_size"]
    gates = 4 if cell == "lstm" else 3
    order = "i, f, g, o" if cell == "lstm" else "r, z, n"
    L = _banner(TITLE, banner)
    L += [f"#ifndef {_guard(p)}", f"#define {_guard(p)}", "", '#include "armloop_nn/armloop_nn.h"', ""]
    L += _dims(P, I, H, F, O, gates, cell, trained) + [""]
    L += _norm_arrays(p, P, a["input_mean"], a["input_inv_std"], a["output_mean"], a["output_std"]) + [""]
    L += c_array("float", f"{p}_{cell}_weight_ih", f"{P}_GATE_ROWS * {P}_INPUT_SIZE", a["w_ih"], c_f32, 8,
                 f"[{gates}H][I] row-major, gates {order}") + [""]
    L += c_array("float", f"{p}_{cell}_weight_hh", f"{P}_GATE_ROWS * {P}_HIDDEN_SIZE", a["w_hh"], c_f32, 8,
                 f"[{gates}H][H] row-major") + [""]
    if cell == "lstm":
        L += c_array("float", f"{p}_lstm_bias", f"{P}_GATE_ROWS", a["lstm_bias"], c_f32, 8,
                     "bias_ih + bias_hh, summed in float32") + [""]
        L += [f"static const armloop_nn_lstm_f32_params {p}_lstm = {{",
              f"  {P}_INPUT_SIZE, {P}_HIDDEN_SIZE, {p}_lstm_weight_ih, {p}_lstm_weight_hh, {p}_lstm_bias}};", ""]
    else:
        L += c_array("float", f"{p}_gru_bias_ih", f"{P}_GATE_ROWS", a["b_ih"], c_f32, 8) + [""]
        L += c_array("float", f"{p}_gru_bias_hh", f"{P}_GATE_ROWS", a["b_hh"], c_f32, 8) + [""]
        L += [f"static const armloop_nn_gru_f32_params {p}_gru = {{",
              f"  {P}_INPUT_SIZE, {P}_HIDDEN_SIZE, {p}_gru_weight_ih, {p}_gru_weight_hh, {p}_gru_bias_ih, "
              f"{p}_gru_bias_hh}};", ""]
    L += c_array("float", f"{p}_fc_weight", f"{P}_FC_SIZE * {P}_HIDDEN_SIZE", a["fc_w"], c_f32, 8, "[F][H]") + [""]
    L += c_array("float", f"{p}_fc_bias", f"{P}_FC_SIZE", a["fc_b"], c_f32, 8) + [""]
    L += c_array("float", f"{p}_head_weight", f"{P}_OUTPUT_SIZE * {P}_FC_SIZE", a["head_w"], c_f32, 8, "[O][F]") + [""]
    L += c_array("float", f"{p}_head_bias", f"{P}_OUTPUT_SIZE", a["head_b"], c_f32, 8) + [""]
    lstm_ptr, gru_ptr = (f"&{p}_lstm", "NULL") if cell == "lstm" else ("NULL", f"&{p}_gru")
    L += [f"static const armloop_nn_rnn_f32_model {p}_model = {{",
          f'  "{p}",',
          f"  {P}_CELL,",
          f"  {P}_INPUT_SIZE, {P}_HIDDEN_SIZE, {P}_FC_SIZE, {P}_OUTPUT_SIZE,",
          f"  {p}_input_mean, {p}_input_inv_std, {p}_output_mean, {p}_output_std,",
          f"  {lstm_ptr}, {gru_ptr},",
          f"  {{{P}_HIDDEN_SIZE, {P}_FC_SIZE, {p}_fc_weight, {p}_fc_bias}},",
          f"  {{{P}_FC_SIZE, {P}_OUTPUT_SIZE, {p}_head_weight, {p}_head_bias}}}};",
          "", f"#endif /* {_guard(p)} */", ""]
    return "\n".join(L)


def render_s8_header(prefix: str, q: quantize.QuantizedRNN, banner: list[str], trained: bool) -> str:
    p, P = prefix, prefix.upper()
    cell, H, I, F, O = q.cell, q.hidden_size, q.input_size, q.fc_size, q.output_size
    gates = q.gates
    order = "i, f, g, o" if cell == "lstm" else "r, z, n"
    L = _banner(TITLE, banner)
    L += [f"#ifndef {_guard(p)}", f"#define {_guard(p)}", "", '#include "armloop_nn/armloop_nn.h"', ""]
    L += _dims(P, I, H, F, O, gates, cell, trained)
    L += [f"#define {P}_INPUT_SCALE {c_f64(q.s_x)} /* s_x */",
          f"#define {P}_HIDDEN_SCALE {c_f64(q.s_h)} /* s_h */",
          f"#define {P}_FC_SCALE {c_f64(q.s_fc)} /* s_fc */", ""]
    L += _norm_arrays(p, P, q.input_mean, q.input_inv_std, q.output_mean, q.output_std) + [""]
    L += c_array("double", f"{p}_head_out_scale", f"{P}_OUTPUT_SIZE", q.head_out_scale, c_f64, 6,
                 "s_fc * s_w_head[c]: y = acc * head_out_scale") + [""]
    rows = f"{P}_GATE_ROWS"
    L += c_array("int8_t", f"{p}_{cell}_weight_ih", f"{rows} * {P}_INPUT_SIZE", q.w_ih, c_int, 24,
                 f"[{gates}H][I] row-major, gates {order}, scale s_wih[c]") + [""]
    L += c_array("int8_t", f"{p}_{cell}_weight_hh", f"{rows} * {P}_HIDDEN_SIZE", q.w_hh, c_int, 24,
                 f"[{gates}H][H] row-major, scale s_whh[c]") + [""]
    if cell == "lstm":
        L += c_array("int32_t", f"{p}_lstm_bias", rows, q.b_ih, c_int, 10,
                     "bias_ih + bias_hh at scale s_wih[c] * s_x") + [""]
    else:
        L += c_array("int32_t", f"{p}_gru_bias_ih", rows, q.b_ih, c_int, 10, "scale s_wih[c] * s_x") + [""]
        L += c_array("int32_t", f"{p}_gru_bias_hh", rows, q.b_hh, c_int, 10, "scale s_whh[c] * s_h") + [""]
    L += c_array("int32_t", f"{p}_{cell}_ih_multiplier", rows, q.ih_mult, c_int, 10,
                 "real multiplier s_wih[c] * s_x * 2048 (to Q4.11)") + [""]
    L += c_array("int32_t", f"{p}_{cell}_ih_shift", rows, q.ih_shift, c_int, 20) + [""]
    L += c_array("int32_t", f"{p}_{cell}_hh_multiplier", rows, q.hh_mult, c_int, 10,
                 "real multiplier s_whh[c] * s_h * 2048 (to Q4.11)") + [""]
    L += c_array("int32_t", f"{p}_{cell}_hh_shift", rows, q.hh_shift, c_int, 20) + [""]
    if cell == "lstm":
        L += [f"static const armloop_nn_lstm_s8_params {p}_lstm = {{",
              f"  {P}_INPUT_SIZE, {P}_HIDDEN_SIZE, {p}_lstm_weight_ih, {p}_lstm_weight_hh, {p}_lstm_bias,",
              f"  {p}_lstm_ih_multiplier, {p}_lstm_ih_shift, {p}_lstm_hh_multiplier, {p}_lstm_hh_shift}};", ""]
    else:
        L += [f"static const armloop_nn_gru_s8_params {p}_gru = {{",
              f"  {P}_INPUT_SIZE, {P}_HIDDEN_SIZE, {p}_gru_weight_ih, {p}_gru_weight_hh, {p}_gru_bias_ih, "
              f"{p}_gru_bias_hh,",
              f"  {p}_gru_ih_multiplier, {p}_gru_ih_shift, {p}_gru_hh_multiplier, {p}_gru_hh_shift}};", ""]
    L += c_array("int8_t", f"{p}_fc_weight", f"{P}_FC_SIZE * {P}_HIDDEN_SIZE", q.fc_w, c_int, 24,
                 "[F][H], scale s_w_fc[c]") + [""]
    L += c_array("int32_t", f"{p}_fc_bias", f"{P}_FC_SIZE", q.fc_b, c_int, 10, "scale s_w_fc[c] * s_h") + [""]
    L += c_array("int32_t", f"{p}_fc_multiplier", f"{P}_FC_SIZE", q.fc_mult, c_int, 10,
                 "real multiplier s_h * s_w_fc[c] / s_fc") + [""]
    L += c_array("int32_t", f"{p}_fc_shift", f"{P}_FC_SIZE", q.fc_shift, c_int, 20) + [""]
    L += c_array("int8_t", f"{p}_head_weight", f"{P}_OUTPUT_SIZE * {P}_FC_SIZE", q.head_w, c_int, 24,
                 "[O][F], scale s_w_head[c]") + [""]
    L += c_array("int32_t", f"{p}_head_bias", f"{P}_OUTPUT_SIZE", q.head_b, c_int, 10,
                 "scale s_w_head[c] * s_fc; the head has no requantisation (multiplier, shift NULL)") + [""]
    lstm_ptr, gru_ptr = (f"&{p}_lstm", "NULL") if cell == "lstm" else ("NULL", f"&{p}_gru")
    L += [f"static const armloop_nn_rnn_s8_model {p}_model = {{",
          f'  "{p}",',
          f"  {P}_CELL,",
          f"  {P}_INPUT_SIZE, {P}_HIDDEN_SIZE, {P}_FC_SIZE, {P}_OUTPUT_SIZE,",
          f"  {p}_input_mean, {p}_input_inv_std, {p}_output_mean, {p}_output_std,",
          f"  {P}_INPUT_SCALE, {p}_head_out_scale,",
          f"  {lstm_ptr}, {gru_ptr},",
          f"  {{{P}_HIDDEN_SIZE, {P}_FC_SIZE, {p}_fc_weight, {p}_fc_bias, {p}_fc_multiplier, {p}_fc_shift}},",
          f"  {{{P}_FC_SIZE, {P}_OUTPUT_SIZE, {p}_head_weight, {p}_head_bias, NULL, NULL}}}};",
          "", f"#endif /* {_guard(p)} */", ""]
    return "\n".join(L)


def render_vectors_header(prefix: str, prec: str, x, tau_torch, tau_ref, head_acc, x_q, banner: list[str]) -> str:
    p, P = prefix + "_vectors", (prefix + "_vectors").upper()
    x = np.asarray(x, np.float64)
    T, n_in = x.shape
    n_out = np.asarray(tau_torch).shape[1]
    L = _banner(TITLE, banner)
    L += [f"#ifndef {_guard(p)}", f"#define {_guard(p)}", "", "#include <stdint.h>", "",
          f"#define {P}_STEPS {T}", f"#define {P}_INPUT_SIZE {n_in}", f"#define {P}_OUTPUT_SIZE {n_out}", ""]
    L += c_array2("double", f"{p}_input", T, n_in, x, c_f64,
                  "raw features per step (float32-representable), state reset before step 0") + [""]
    L += c_array2("double", f"{p}_tau_torch", T, n_out, tau_torch, c_f64,
                  "torch float32 model, N m (f32 runtime: within tolerance, not bit-exact)") + [""]
    if prec == "s8":
        L += c_array2("int8_t", f"{p}_input_q", T, n_in, x_q, c_int, "quantised input x_q (diagnostic)") + [""]
        L += c_array2("int32_t", f"{p}_head_acc", T, n_out, head_acc, c_int,
                      "head int32 accumulators of the integer reference: bit-exact") + [""]
        L += c_array2("double", f"{p}_tau", T, n_out, tau_ref, c_f64,
                      "torque of the integer reference, N m (acc * head_out_scale * output_std + output_mean)") + [""]
    L += [f"#endif /* {_guard(p)} */", ""]
    return "\n".join(L)


# ---------------------------------------------------------------- CLI entry

def command_line(model_path: Optional[Path], untrained: Optional[str], seed: int, hidden: int, fc: int,
                 dataset: Optional[Path], calib: Optional[Path], name: Optional[str], out_dir: Optional[Path],
                 precisions: Sequence[str], vector_steps: int) -> str:
    """The `armloop export` command line, canonical (from the parsed options, defaults left
    out), so the banner does not depend on how the command was spelled."""
    argv = ["armloop", "export"]
    if model_path is not None:
        argv.append(str(model_path))
    if untrained is not None:
        argv += ["--untrained", untrained]
        if seed != 0:
            argv += ["--seed", str(seed)]
        if hidden != 200:
            argv += ["--hidden", str(hidden)]
        if fc != 50:
            argv += ["--fc", str(fc)]
    for opt, val in (("--dataset", dataset), ("--calib", calib), ("--name", name), ("--out-dir", out_dir)):
        if val is not None:
            argv += [opt, str(val)]
    if list(precisions) != list(PRECISIONS):
        for p in precisions:
            argv += ["--precision", p]
    if vector_steps != DEFAULT_VECTOR_STEPS:
        argv += ["--vector-steps", str(vector_steps)]
    return shlex.join(argv)


def run_cli(model_path: Optional[Path], untrained: Optional[str], seed: int, hidden: int, fc: int,
            dataset: Optional[Path], calib: Optional[Path], name: Optional[str], out_dir: Optional[Path],
            precisions: Sequence[str], vector_steps: int, console=None) -> ExportResult:
    """`armloop export` (cli.py): out_dir None is firmware/models."""
    command = command_line(model_path, untrained, seed, hidden, fc, dataset, calib, name, out_dir, precisions,
                           vector_steps)
    if (model_path is None) == (untrained is None):
        raise ExportError("give a MODEL file or --untrained lstm|gru (one of them)")
    if model_path is not None:
        model, meta = load_model_file(model_path)
    else:
        model, meta = untrained_model(untrained, seed=seed, hidden=hidden, fc=fc)
    res = export_model(model, meta, out_dir=out_dir or DEFAULT_OUT_DIR, name=name, precisions=precisions,
                       dataset=dataset, calib=calib, vector_steps=vector_steps, command=command,
                       model_path=model_path)
    if console is not None:
        for fname, path in res.files.items():
            console.print(f"[armloop] wrote {_display_path(path)} ({path.stat().st_size} bytes)", markup=False, highlight=False)
        r = res.report
        for key, label in (("f32_test", "f32 (torch) on held-out"), ("s8_test", "s8 (integer ref) on held-out"),
                           ("s8_vs_torch", "s8 vs torch")):
            if key in r:
                m = r[key]
                ve = (f", VE {['%.3f%%' % (100.0 * v) for v in m['variance_explained']]}" if key != "s8_vs_torch"
                      else "")
                console.print(f"[armloop] {label}: RMSE {['%.4g' % v for v in m['rmse']]} N m, "
                              f"max |err| {['%.4g' % v for v in m['max_abs']]} N m{ve}", markup=False, highlight=False)
    return res
