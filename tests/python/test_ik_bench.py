"""`armloop bench --suite ik` smoke test: a handful of targets, every row of
the report is there (a solver that is missing here is skipped with its
reason, never silently dropped), and the firmware IK without a seed solves
them all. Timings are printed, never checked."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from armloop.ik_bench import ARMLOOP_ROWS, IKPY_ROW, RTB_ROW, run_ik_bench
from armloop.ik_firmware import ik_binary


def test_report_has_every_row(build_dir, tmp_path: Path):
    if not ik_binary().exists():
        pytest.fail(f"{ik_binary()} is not built (cmake --build {build_dir} --target armloop_ik)")
    report = run_ik_bench(tmp_path, n_targets=12, ikpy_targets=2, repeat=1)
    on_disk = json.loads((tmp_path / "ik.json").read_text())
    md = (tmp_path / "ik.md").read_text()
    names = [name for name, _, _ in ARMLOOP_ROWS] + [RTB_ROW, IKPY_ROW]
    assert [r["name"] for r in on_disk["rows"]] == names
    for row in report["rows"]:
        assert row["name"] in md
        if "skipped" in row:
            assert row["skipped"], row
            print(f"{row['name']}: skipped ({row['skipped']})")
            continue
        assert 0.0 <= row["solved_share"] <= 1.0
        assert row["time_us"]["p50"] > 0
    plain = next(r for r in report["rows"] if r["name"] == "armloop DLS, no seed")
    assert plain["solved_share"] == 1.0
    for row in report["rows"]:
        if row["name"] in (RTB_ROW, IKPY_ROW) and "skipped" in row:
            print(f"note: {row['name']} skipped: {row['skipped']}")
