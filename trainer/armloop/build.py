"""Configuring and building the C++ tree from the CLI (fast when up to date)."""

from __future__ import annotations

import os
import subprocess
import sys

from armloop import paths


def ensure_built(preset: str = "release", quiet: bool = True) -> None:
    """Configures (once) and builds the CMake preset; raises SystemExit with
    the build log on failure."""
    build = paths.REPO_ROOT / "build" / preset
    if not (build / "build.ninja").exists():
        print(f"[armloop] configuring and building {build} (the first build takes a few minutes)",
              file=sys.stderr, flush=True)
        _run(
            ["cmake", "--preset", preset, f"-DARMLOOP_PYTHON={sys.executable}"],
            quiet,
            "configure",
        )
    _run(
        ["cmake", "--build", "--preset", preset, "--", f"-j{os.cpu_count() or 2}"],
        quiet,
        "build",
    )


def _run(cmd: list[str], quiet: bool, what: str) -> None:
    proc = subprocess.run(cmd, cwd=paths.REPO_ROOT, capture_output=quiet, text=True)
    if proc.returncode != 0:
        if quiet:
            sys.stderr.write(proc.stdout[-20000:])
            sys.stderr.write(proc.stderr[-20000:])
        raise SystemExit(f"[armloop] {what} failed: {' '.join(cmd)}")
