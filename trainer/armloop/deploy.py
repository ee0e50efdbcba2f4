"""Cross and bare-metal builds (docs/deploy.md): the toolchains they need,
installed on demand, and where their outputs are."""

from __future__ import annotations

import os
import shutil
import subprocess

from armloop import paths

CROSS_PRESETS = ("aarch64", "baremetal")
QEMU_AARCH64 = "qemu-aarch64"


def ensure_cross_tools() -> None:
    """scripts/bootstrap.sh cross: installs the cross compilers, qemu-user and
    the arm64 multiarch libraries when missing (a few dpkg queries when not).
    Never fatal: the tests that need them skip with the reason."""
    from armloop import netns

    # Inside the private namespace there is no network for apt: the caller
    # already ran this before re-executing there.
    if os.environ.get("ARMLOOP_NO_CROSS") == "1" or netns.in_private_netns():
        return
    script = paths.REPO_ROOT / "scripts" / "bootstrap.sh"
    subprocess.run(["bash", str(script), "cross"], check=False)


def aarch64_tools_missing() -> str | None:
    """Why the aarch64 build or its run under qemu cannot happen here (None: it can)."""
    for tool in ("aarch64-linux-gnu-g++", QEMU_AARCH64):
        if shutil.which(tool) is None:
            return f"'{tool}' not found (scripts/bootstrap.sh cross installs it)"
    if not os.path.exists("/usr/lib/aarch64-linux-gnu/liblcm.so"):
        return "no arm64 liblcm (dpkg --add-architecture arm64; apt-get install liblcm-dev:arm64)"
    if not os.path.exists("/usr/lib/aarch64-linux-gnu/libstdc++.so.6"):
        return "no arm64 libstdc++ to run under qemu (apt-get install libstdc++6:arm64)"
    return None


def baremetal_tools_missing() -> str | None:
    for tool in ("arm-none-eabi-g++", "arm-none-eabi-size", "arm-none-eabi-nm"):
        if shutil.which(tool) is None:
            return f"'{tool}' not found (scripts/bootstrap.sh cross installs gcc-arm-none-eabi)"
    if not os.path.isdir("/usr/lib/arm-none-eabi/include/c++"):
        return "no C++ library for arm-none-eabi (apt-get install libstdc++-arm-none-eabi-newlib)"
    return None


def preset_dir(preset: str):
    """build/<preset>: the cross presets always build there (ARMLOOP_BUILD_DIR
    names the native build the tests use, not these)."""
    return paths.REPO_ROOT / "build" / preset


def aarch64_firmware():
    return preset_dir("aarch64") / "firmware" / "app" / "armloop_firmware"


def qemu_command(binary) -> list[str]:
    """How to run an aarch64 binary here. No -L: the loader and libraries are
    the arm64 multiarch packages (see cmake/toolchains/aarch64-linux-gnu.cmake)."""
    return [QEMU_AARCH64, str(binary)]
