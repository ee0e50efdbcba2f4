"""Running the whole suite: ctest, then pytest, with skips explained.

ctest only says a test was skipped; GoogleTest printed why. The reasons are
read back from ctest's log so a skip is never silent."""

from __future__ import annotations

import os
import re
import subprocess
import sys

from armloop import paths

_BLOCK = re.compile(r"^\d+/\d+ Test: (?P<name>\S+)\n(?P<body>.*?)^<end of output>", re.M | re.S)
_SKIP = re.compile(r": Skipped\n(?P<reason>.*?)\n\[  SKIPPED \]", re.S)


def ctest_skip_reasons(log_text: str) -> list[tuple[str, str]]:
    """(test name, reason) for every GoogleTest skip in a ctest LastTest.log."""
    out = []
    for block in _BLOCK.finditer(log_text):
        skip = _SKIP.search(block.group("body"))
        if skip:
            out.append((block.group("name"), " ".join(skip.group("reason").split())))
    return out


def run_ctest(preset: str = "release") -> int:
    rc = subprocess.run(
        ["ctest", "--preset", preset, "-j", str(os.cpu_count() or 2), "--progress"],
        cwd=paths.REPO_ROOT,
    ).returncode
    log = paths.build_dir(preset) / "Testing" / "Temporary" / "LastTest.log"
    if log.exists():
        for name, reason in ctest_skip_reasons(log.read_text(errors="replace")):
            print(f"SKIPPED {name}: {reason}")
    return rc


def run_pytest(extra_args: list[str]) -> int:
    return subprocess.run(
        [sys.executable, "-m", "pytest", "-ra", str(paths.REPO_ROOT / "tests" / "python"), *extra_args],
        cwd=paths.REPO_ROOT,
    ).returncode
