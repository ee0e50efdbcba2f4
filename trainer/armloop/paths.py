"""Where things are: the repository, the build tree and what the build makes."""

from __future__ import annotations

import os
import sys
from pathlib import Path

REPO_ROOT = Path(__file__).resolve().parents[2]
DBC_PATH = REPO_ROOT / "firmware" / "can" / "odrive_cansimple.dbc"


def build_dir(preset: str | None = None) -> Path:
    """The CMake build tree (ARMLOOP_BUILD_DIR overrides the preset's)."""
    override = os.environ.get("ARMLOOP_BUILD_DIR")
    if override:
        return Path(override).resolve()
    return REPO_ROOT / "build" / (preset or os.environ.get("ARMLOOP_PRESET", "release"))


def binary(name: str) -> Path:
    """Path of a built executable, e.g. binary('armloop_sim')."""
    candidates = {
        "armloop_firmware": build_dir() / "firmware" / "app" / "armloop_firmware",
        "armloop_sim": build_dir() / "sim" / "armloop_sim",
        "armloop_can_probe": build_dir() / "firmware" / "io" / "armloop_can_probe",
    }
    if name not in candidates:
        raise KeyError(f"unknown armloop binary {name!r}")
    return candidates[name]


def lcm_java_jar(preset: str | None = None) -> Path:
    """The Java classes of the LCM types (for lcm-spy; ARMLOOP_BUILD_JAVA)."""
    return build_dir(preset) / "lcm_types" / "armloop_lcm_types.jar"


def lcm_python_dir() -> Path:
    """Directory holding the lcm-gen Python bindings (package armloop_msgs)."""
    return build_dir() / "lcm_types" / "gen"


def import_lcm_types():
    """Imports and returns the generated armloop_msgs package (build first)."""
    path = str(lcm_python_dir())
    if not (lcm_python_dir() / "armloop_msgs").is_dir():
        raise FileNotFoundError(
            f"LCM Python bindings not found in {path}; build first (./armloop build)"
        )
    if path not in sys.path:
        sys.path.insert(0, path)
    import armloop_msgs  # noqa: PLC0415  (generated at build time)

    return armloop_msgs
