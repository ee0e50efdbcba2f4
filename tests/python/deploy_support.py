"""Helpers for the cross-build tests (test_deploy_*.py): building a cross preset,
and the firmware self-test verdict (also used by test_firmware_self_test.py)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

from armloop import deploy

BUILD_TIMEOUT_S = 900
SELF_TEST_CHECKS = 5   # lines `armloop_firmware --self-test` prints as PASS/FAIL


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


def assert_self_test_passed(proc: subprocess.CompletedProcess) -> list[str]:
    """A finished `armloop_firmware --self-test` exited 0 with every check
    PASS; returns its stdout lines."""
    assert proc.returncode == 0, proc.stdout + proc.stderr
    lines = proc.stdout.splitlines()
    checks = [line for line in lines if line.startswith(("PASS", "FAIL"))]
    assert len(checks) == SELF_TEST_CHECKS and all(line.startswith("PASS") for line in checks), checks
    return lines
