"""`armloop_firmware --self-test` on this machine's native build (the same
check the aarch64 binary runs under qemu in test_deploy_aarch64.py): the NN
kernels of this host's fastest path against the golden vectors, the ASMC
against the equations of firmware/app/selftest/asmc_reference.py."""

from __future__ import annotations

import subprocess
import sys

import pytest

from armloop import paths
from deploy_support import assert_self_test_passed


@pytest.mark.usefixtures("build_dir")
def test_native_self_test_passes():
    binary = paths.binary("armloop_firmware")
    proc = subprocess.run([str(binary), "--self-test"], capture_output=True, text=True, timeout=120)
    print("\n" + proc.stdout)
    assert_self_test_passed(proc)


def test_asmc_reference_generator_writes_the_header_and_rejects_bad_usage(tmp_path):
    script = paths.REPO_ROOT / "firmware" / "app" / "selftest" / "asmc_reference.py"
    bad = subprocess.run([sys.executable, str(script)], capture_output=True, text=True)
    assert bad.returncode == 2 and "usage" in bad.stderr.lower()
    out = tmp_path / "ref.h"
    subprocess.run([sys.executable, str(script), str(out)], check=True)
    text = out.read_text()
    assert "#define ARMLOOP_ASMC_REF_STEPS 48" in text and text.count("{{") == 48
