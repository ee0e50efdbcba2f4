"""The control binary cross-compiled for 64-bit Arm Linux boards (preset
aarch64, docs/deploy.md), run here under qemu-aarch64: its self-test (NN
kernels against the golden vectors, the ASMC against the model equations),
then the closed loop against the NATIVE simulator over the UDP CAN bus with
the native run's tracking bounds. Prints the binary's size and its per-tick
compute under qemu (figures, not gates). Skips, saying why, where the cross
toolchain or qemu-user is missing.
"""

from __future__ import annotations

import subprocess

import numpy as np
import pytest

import armloop.closed_loop as closed_loop
from armloop import deploy
from closed_loop_support import assert_tracks_sines1_within_the_papers_error, run
from deploy_support import assert_self_test_passed, build_cross_preset


def report(line: str) -> None:
    """Prints a figure and appends it to build/aarch64/deploy_figures.txt
    (pytest shows prints only with -s)."""
    print("\n" + line)
    with open(deploy.preset_dir("aarch64") / "deploy_figures.txt", "a", encoding="utf-8") as out:
        out.write(line + "\n")


@pytest.fixture(scope="module")
def aarch64_firmware():
    why = deploy.aarch64_tools_missing()
    if why:
        pytest.skip(f"aarch64 cross build not possible here: {why}")
    build_cross_preset("aarch64")
    binary = deploy.aarch64_firmware()
    assert binary.exists()
    return binary


def test_binary_is_aarch64_with_the_portable_nn_path(aarch64_firmware):
    header = aarch64_firmware.read_bytes()[:20]
    assert header[:4] == b"\x7fELF" and header[18] == 183, "not an EM_AARCH64 ELF"
    size = subprocess.run(["aarch64-linux-gnu-size", str(aarch64_firmware)],
                          capture_output=True, text=True, check=True).stdout.split("\n")[1].split()
    report(f"[deploy] aarch64 armloop_firmware: file {aarch64_firmware.stat().st_size} B, "
          f"text {size[0]} data {size[1]} bss {size[2]} (aarch64-linux-gnu-size)")
    # The x86 vector objects compile to nothing for Arm: no AVX symbol in the binary.
    syms = subprocess.run(["aarch64-linux-gnu-nm", str(aarch64_firmware)],
                          capture_output=True, text=True, check=True).stdout
    assert "armloop_nn_rnn_f32_step" in syms  # symbols are there, so the check below means something
    assert "avx" not in syms.lower(), [s for s in syms.splitlines() if "avx" in s.lower()][:5]


def test_self_test_passes_under_qemu(aarch64_firmware):
    proc = subprocess.run(deploy.qemu_command(aarch64_firmware) + ["--self-test"],
                          capture_output=True, text=True, timeout=300)
    report(proc.stdout.rstrip())
    lines = assert_self_test_passed(proc)
    assert "(NN kernels: portable)" in lines[0]
    assert "5 of 5 checks passed" in lines[-1]


@pytest.mark.usefixtures("multicast", "build_dir")
def test_closed_loop_under_qemu_meets_the_native_bounds(aarch64_firmware, tmp_path, monkeypatch):
    native = closed_loop.firmware_command

    def under_qemu(cfg):
        # The same flags the native run gets, only the binary differs.
        return deploy.qemu_command(aarch64_firmware) + native(cfg)[1:]

    monkeypatch.setattr(closed_loop, "firmware_command", under_qemu)
    res = run(tmp_path, "qemu_track", trajectory="sines:1")
    log = (res.out_dir / "firmware.log").read_text()
    assert log.startswith("qemu-aarch64 "), log[:200]
    m = res.metrics
    t = assert_tracks_sines1_within_the_papers_error(res)
    compute, control = t["compute_us"], t["control_us"]
    report(f"[deploy] aarch64 under qemu-aarch64, ASMC, lockstep: per-tick compute "
          f"p50 {np.percentile(compute, 50):.1f} us, p99 {np.percentile(compute, 99):.1f} us "
          f"(control_step p50 {np.percentile(control, 50):.1f} us); avg RMSE {m['avg_rmse_deg']:.5f} deg, "
          f"wall {m['orchestrator_wall_s']:.1f} s for 10 s of arm time")
