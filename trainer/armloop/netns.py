"""Keeping multicast on this machine.

LCM (udpm) and the UDP CAN bus use IP multicast. The test suite and the demo
run inside a private network namespace when they can: `unshare -n` (root),
then loopback up with multicast on and a 224.0.0.0/4 route on lo, so no
datagram can leave the machine whatever the TTL. When that is impossible
they say so and fall back to TTL 0 on the host's loopback.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys

ENV_MARK = "ARMLOOP_IN_NETNS"
_SETUP = (
    "ip link set lo up && ip link set lo multicast on && "
    "ip route add 224.0.0.0/4 dev lo"
)


def in_private_netns() -> bool:
    return os.environ.get(ENV_MARK) == "1"


def can_unshare() -> tuple[bool, str]:
    """Whether `unshare -n` works here, and why not when it does not."""
    if os.geteuid() != 0:
        return False, "not root (unshare -n needs CAP_SYS_ADMIN)"
    for tool in ("unshare", "ip"):
        if shutil.which(tool) is None:
            return False, f"'{tool}' not found"
    probe = subprocess.run(
        ["unshare", "-n", "sh", "-c", _SETUP], capture_output=True, text=True
    )
    if probe.returncode != 0:
        return False, f"unshare -n failed: {probe.stderr.strip() or probe.returncode}"
    return True, ""


def multicast_route_ok() -> tuple[bool, str]:
    """Whether a multicast route exists in the current namespace."""
    out = subprocess.run(
        ["ip", "route", "get", "239.74.163.2"], capture_output=True, text=True
    )
    if out.returncode != 0:
        return False, f"no route to 239.74.163.2: {out.stderr.strip()}"
    return True, out.stdout.strip()


def reexec_in_private_netns(argv: list[str] | None = None, quiet: bool = False) -> None:
    """Re-runs this process inside a fresh network namespace (never returns
    when it can); returns when it cannot, after saying why."""
    if in_private_netns():
        return
    ok, why = can_unshare()
    if not ok:
        print(
            f"[armloop] cannot create a private network namespace ({why}); "
            "multicast stays on this host through TTL 0 on loopback",
            file=sys.stderr,
        )
        return
    argv = argv if argv is not None else [sys.executable, *sys.argv]
    if not quiet:
        print("[armloop] running inside a private network namespace (unshare -n)", file=sys.stderr)
    env = dict(os.environ, **{ENV_MARK: "1"})
    script = _SETUP + ' && exec "$@"'
    os.execvpe("unshare", ["unshare", "-n", "sh", "-c", script, "sh", *argv], env)
