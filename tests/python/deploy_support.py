"""Helpers for the cross-build tests (test_deploy_*.py): building a cross preset."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

from armloop import deploy

BUILD_TIMEOUT_S = 900


def build_cross_preset(preset: str) -> Path:
    """Configures (once) and builds build/<preset> the way `./armloop build
    --preset <preset>` does; fails the calling test with the log's tail."""
    build = deploy.preset_dir(preset)
    root = str(deploy.paths.REPO_ROOT)
    if not (build / "build.ninja").exists():
        subprocess.run(["cmake", "--preset", preset, f"-DARMLOOP_PYTHON={sys.executable}"],
                       cwd=root, check=True, capture_output=True, text=True, timeout=BUILD_TIMEOUT_S)
    proc = subprocess.run(["cmake", "--build", "--preset", preset], cwd=root,
                          capture_output=True, text=True, timeout=BUILD_TIMEOUT_S)
    assert proc.returncode == 0, proc.stdout[-6000:] + proc.stderr[-6000:]
    return build
