"""`armloop ik`: the compiled firmware IK over the CLI. Targets are FK
positions of random q within the limits (reachable by construction), so
every one must be solved to 0.1 mm; a target beyond the reach gets the
unreachable status with a finite closest reach; a malformed CSV fails with
its line number."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from armloop import paths
from armloop.ik_firmware import ik_binary, read_rows, write_targets


@pytest.fixture(scope="module")
def ik_tool(build_dir):
    if not ik_binary().exists():
        pytest.fail(f"{ik_binary()} is not built (cmake --build {build_dir} --target armloop_ik)")
    return ik_binary()


def run_cli(*args: str) -> subprocess.CompletedProcess:
    env = dict(os.environ, ARMLOOP_BUILD_DIR=str(paths.build_dir()))  # never rebuild another tree
    return subprocess.run([sys.executable, "-m", "armloop", "ik", *args], capture_output=True, text=True,
                          env=env, cwd=paths.REPO_ROOT, timeout=120)


def test_fk_targets_are_solved_to_a_tenth_of_a_millimetre(ik_tool, tmp_path: Path):
    import torch

    from armloop.ik.arms import TSAI7
    from armloop.ik.data import uniform_joint_samples
    from armloop.ik.kinematics import fk_position

    _, p = uniform_joint_samples(300, seed=314)
    write_targets(tmp_path / "targets.csv", p)
    proc = run_cli("--arm", "tsai7", "--targets", str(tmp_path / "targets.csv"), "--out", str(tmp_path / "out.csv"))
    assert proc.returncode == 0, proc.stderr
    rows = read_rows(tmp_path / "out.csv", 7)
    assert len(rows) == 300
    assert np.all(rows.status == "converged"), np.unique(rows.status, return_counts=True)
    assert np.all(rows.err_m <= 1e-4)
    lo, hi = TSAI7.limits()
    assert np.all((rows.q >= lo) & (rows.q <= hi))
    # The trainer's own FK (torch, float64) confirms the firmware's answer.
    reached = fk_position(TSAI7, torch.from_numpy(rows.q)).numpy()
    assert np.max(np.linalg.norm(reached - p, axis=1)) <= 1e-4 + 1e-12
    assert np.all(rows.time_us > 0) and np.all(rows.iters >= 1)


def test_unreachable_target_gets_the_status_and_a_finite_closest_reach(ik_tool, tmp_path: Path):
    write_targets(tmp_path / "targets.csv", np.array([[1.5, 0.2, -0.3], [0.0, -0.701, -0.02]]))
    proc = run_cli("--targets", str(tmp_path / "targets.csv"), "--out", str(tmp_path / "out.csv"))
    assert proc.returncode == 0, proc.stderr
    rows = read_rows(tmp_path / "out.csv", 7)
    assert list(rows.status) == ["unreachable", "converged"]
    assert np.all(np.isfinite(rows.q)) and np.all(np.isfinite(rows.reach_m))
    far = np.linalg.norm([1.5, 0.2, -0.3])
    # the closest reach: the arm stretched towards it, at most 0.7035 m out
    assert far - 0.7036 <= rows.err_m[0] <= far - 0.6
    assert np.linalg.norm(rows.reach_m[0] - np.array([1.5, 0.2, -0.3])) == pytest.approx(rows.err_m[0], abs=1e-9)


def test_nan_target_is_invalid_input(ik_tool, tmp_path: Path):
    (tmp_path / "targets.csv").write_text("x,y,z\nnan,0,0\n0.1,0.0,-0.5\n")
    proc = run_cli("--targets", str(tmp_path / "targets.csv"), "--out", str(tmp_path / "out.csv"))
    assert proc.returncode == 0, proc.stderr
    rows = read_rows(tmp_path / "out.csv", 7)
    assert rows.status[0] == "invalid_input"
    assert rows.status[1] in ("converged", "not_converged")


@pytest.mark.parametrize("text, where", [
    ("x,y,z\n0.1,0.2,0.3\n0.1,abc,0.3\n", ":3:"),
    ("x,y,z\n0.1,0.2\n", ":2:"),
    ("a,b,c\n0.1,0.2,0.3\n", ":1:"),
    ("", ":1:"),
])
def test_malformed_csv_fails_with_the_line(ik_tool, tmp_path: Path, text: str, where: str):
    (tmp_path / "bad.csv").write_text(text)
    proc = run_cli("--targets", str(tmp_path / "bad.csv"), "--out", str(tmp_path / "out.csv"))
    assert proc.returncode != 0
    assert f"bad.csv{where}" in proc.stderr, proc.stderr


def test_bad_arguments_fail_clearly(ik_tool, tmp_path: Path):
    write_targets(tmp_path / "t.csv", np.zeros((1, 3)))
    proc = run_cli("--arm", "tsai9", "--targets", str(tmp_path / "t.csv"), "--out", str(tmp_path / "o.csv"))
    assert proc.returncode != 0 and "--arm" in proc.stderr
    proc = run_cli("--seed", "nets", "--targets", str(tmp_path / "t.csv"), "--out", str(tmp_path / "o.csv"))
    assert proc.returncode != 0 and "--seed" in proc.stderr


@pytest.mark.parametrize("seed", ["net", "net-s8"])
def test_net_seeded_solves_too(ik_tool, tmp_path: Path, seed: str):
    from armloop.ik.data import uniform_joint_samples

    _, p = uniform_joint_samples(100, seed=2718)
    write_targets(tmp_path / "targets.csv", p)
    proc = run_cli("--seed", seed, "--targets", str(tmp_path / "targets.csv"), "--out", str(tmp_path / "out.csv"))
    if proc.returncode != 0 and "no tsai7 seed net" in proc.stderr:
        pytest.skip(f"this build has no tsai7 seed net: {proc.stderr.strip()}")
    assert proc.returncode == 0, proc.stderr
    rows = read_rows(tmp_path / "out.csv", 7)
    assert np.all(rows.net_seeded)
    assert np.all(rows.status == "converged") and np.all(rows.err_m <= 1e-4)
