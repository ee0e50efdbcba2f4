"""Shared pytest fixtures. Tests that need multicast (LCM udpm, the UDP CAN
bus) use `multicast`: it skips, with the reason printed, when no multicast
route exists (./armloop test runs pytest inside a private netns that has one).
"""

from __future__ import annotations

import pytest

from armloop import netns, paths


@pytest.fixture(scope="session")
def multicast() -> None:
    ok, why = netns.multicast_route_ok()
    if not ok:
        pytest.skip(f"needs a multicast route (run through ./armloop test): {why}")


@pytest.fixture(scope="session")
def build_dir():
    d = paths.build_dir()
    if not (d / "build.ninja").exists():
        pytest.fail(f"no build tree at {d}; run ./armloop build first")
    return d


@pytest.fixture(scope="session")
def lcm_types():
    return paths.import_lcm_types()


@pytest.fixture(scope="session")
def probe(build_dir):
    """armloop_can_probe: the C++ CAN layer as a command-line peer."""
    path = paths.binary("armloop_can_probe")
    if not path.exists():
        pytest.fail(f"{path} is not built (cmake --build {build_dir} --target armloop_can_probe)")
    return path
