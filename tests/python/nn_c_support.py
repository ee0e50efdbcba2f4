"""Compiling the C NN runtime (firmware/nn/src) into test harnesses, and
reading arrays back out of generated headers (test_nn_export.py,
test_ik_seed_export.py).

ARMLOOP_NN_SRC (a directory of .c files) replaces firmware/nn/src, for trying
another runtime against the same headers.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from armloop import paths

NN_INCLUDE = paths.REPO_ROOT / "firmware" / "nn" / "include"
NN_SRC = Path(os.environ.get("ARMLOOP_NN_SRC", paths.REPO_ROOT / "firmware" / "nn" / "src"))
CFLAGS = ["-std=c99", "-O2", "-Wall", "-Wextra", "-Wpedantic", "-Werror"]
VARIANTS = {"default": [], "portable": ["-DARMLOOP_NN_PORTABLE"], "native": ["-march=native"]}

_ARRAY_RE = r"(?:static )?const \w+ {name}(?:\[[^\]=;]*\])+ = \{{(.*?)\}};"
_RUNTIME_OBJECTS: dict[str, list[Path]] = {}


def c_array(text: str, name: str, dtype=float) -> np.ndarray:
    """The values of one `static const T name[...] = {...};` of a generated header."""
    m = re.search(_ARRAY_RE.format(name=re.escape(name)), text, re.S)
    assert m, f"{name} not in header"
    toks = [t.strip() for t in m.group(1).replace("{", " ").replace("}", " ").split(",")]
    toks = [t for t in toks if t]
    if dtype is float:
        return np.array([float(t.rstrip("f")) for t in toks], dtype=np.float64)
    return np.array([int(t) for t in toks], dtype=np.int64)


def runtime_sources() -> list[Path]:
    srcs = sorted(NN_SRC.glob("*.c"))
    if not srcs:
        pytest.skip(f"the C runtime is not there yet ({NN_SRC} has no .c files)")
    return srcs


def gcc() -> str:
    path = shutil.which("gcc")
    if not path:
        pytest.skip("no gcc on this machine")
    return path


def compile_c(cmd: list[str]) -> None:
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, f"compile failed:\n{' '.join(cmd)}\n{proc.stderr[-6000:]}"


def runtime_objects(out: Path, variant: str) -> list[Path]:
    """firmware/nn/src/*.c compiled once per variant into OUT/runtime_<variant>
    (the same flags as the harness)."""
    d = out / f"runtime_{variant}"
    key = str(d)
    if key not in _RUNTIME_OBJECTS:
        d.mkdir(parents=True, exist_ok=True)
        objs = []
        for src in runtime_sources():
            obj = d / (src.stem + ".o")
            compile_c([gcc(), *CFLAGS, "-I", str(NN_INCLUDE), "-I", str(NN_SRC), *VARIANTS[variant], "-c", str(src),
                       "-o", str(obj)])
            objs.append(obj)
        _RUNTIME_OBJECTS[key] = objs
    return _RUNTIME_OBJECTS[key]
