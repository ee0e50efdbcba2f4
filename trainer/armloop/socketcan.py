"""Whether SocketCAN can be used here, and if not, why (tests skip with it)."""

from __future__ import annotations

import socket
from pathlib import Path


def unavailable_reason(interface: str = "vcan0") -> str | None:
    """None when `interface` is a usable CAN interface, else the reason."""
    if not hasattr(socket, "AF_CAN"):
        return "this Python has no AF_CAN support"
    try:
        s = socket.socket(socket.AF_CAN, socket.SOCK_RAW, socket.CAN_RAW)
    except OSError as e:
        return f"this kernel has no AF_CAN (SocketCAN) support: {e.strerror}"
    try:
        if not Path(f"/sys/class/net/{interface}").exists():
            return f"no CAN interface '{interface}' (create one: ip link add {interface} type vcan)"
        try:
            s.bind((interface,))
        except OSError as e:
            return f"cannot bind to '{interface}': {e.strerror}"
    finally:
        s.close()
    return None
