"""The control core for a Cortex-M7 with FPU (preset baremetal,
firmware/baremetal, docs/deploy.md): it builds freestanding, no image links
an allocator or exception support, and the size table is printed. Skips,
saying why, where arm-none-eabi-gcc is missing.
"""

from __future__ import annotations

import re
import subprocess

import pytest

from armloop import deploy
from deploy_support import build_cross_preset

HEAP_SYMBOLS = {"malloc", "free", "calloc", "realloc", "_malloc_r", "_free_r", "_sbrk", "_sbrk_r",
                "_Znwj", "_Znaj", "__cxa_allocate_exception", "__cxa_throw"}


@pytest.fixture(scope="module")
def baremetal_build():
    why = deploy.baremetal_tools_missing()
    if why:
        pytest.skip(f"bare-metal build not possible here: {why}")
    return build_cross_preset("baremetal")


def images(build):
    return sorted((build / "firmware" / "baremetal").glob("armloop_mcu_*.elf"))


def test_every_model_has_an_image_for_cortex_m7(baremetal_build):
    names = {p.stem.removeprefix("armloop_mcu_") for p in images(baremetal_build)}
    models = {p.stem for p in (deploy.paths.REPO_ROOT / "firmware" / "models").glob("*.h")
              if re.fullmatch(r"[a-z0-9]+_(lstm|gru|ik)_(f32|s8)", p.stem)}
    assert "asmc" in names and models <= names, (names, models)
    assert any("_ik_" in m for m in models), models  # the IK seed nets are among them
    for elf in images(baremetal_build):
        attrs = subprocess.run(["arm-none-eabi-readelf", "-A", str(elf)],
                               capture_output=True, text=True, check=True).stdout
        assert "Tag_CPU_name: \"7E-M\"" in attrs or "Cortex-M7" in attrs or "v7E-M" in attrs, attrs
        assert "Tag_ABI_VFP_args: VFP registers" in attrs, f"{elf.name} is not hard-float"


def test_no_image_links_a_heap_or_exceptions(baremetal_build):
    for elf in images(baremetal_build):
        out = subprocess.run(["arm-none-eabi-nm", "--defined-only", str(elf)],
                             capture_output=True, text=True, check=True).stdout
        defined = {line.split()[-1] for line in out.splitlines() if line.strip()}
        assert not (defined & HEAP_SYMBOLS), f"{elf.name}: {sorted(defined & HEAP_SYMBOLS)}"
        # The tick itself is in every image (not optimised away), and so is the IK seed in its images.
        assert any("control_step" in s for s in defined), elf.name
        if "_ik_" in elf.name:
            precision = elf.stem.rsplit("_", 1)[1]
            assert f"armloop_nn_ik_seed_{precision}_run" in defined, elf.name


def test_size_table(baremetal_build):
    table = (baremetal_build / "footprint.txt").read_text()
    print("\n" + table)
    rows = [line for line in table.splitlines() if ": text " in line]
    assert len(rows) == len(images(baremetal_build))
    for row in rows:
        text, data, bss = map(int, re.search(r"text (\d+) data (\d+) bss (\d+)", row).groups())
        assert text > 0 and bss >= 0
