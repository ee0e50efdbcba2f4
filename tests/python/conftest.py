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
def udp_bus() -> None:
    """For tests that reach into the UDP CAN bus itself (raw datagrams, python-can's
    udp_multicast): they skip when the suite runs over SocketCAN (ARMLOOP_TEST_BUS)."""
    from closed_loop_support import TEST_BUS

    if TEST_BUS != "udp":
        pytest.skip(f"talks to the UDP CAN bus directly; this run uses ARMLOOP_TEST_BUS={TEST_BUS}")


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


@pytest.fixture
def one_torch_thread():
    """Torch on one thread for the test (restored after): results then do not
    depend on the core count (it changes the order of float reductions), and
    small training runs do not fight the rest of the suite for the CPUs."""
    import torch

    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(threads)
