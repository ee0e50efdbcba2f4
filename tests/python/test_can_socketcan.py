"""armloop_can_probe on SocketCAN (vcan0) against python-can's socketcan
interface. Runs where the kernel has AF_CAN and vcan0 exists
(ip link add dev vcan0 type vcan && ip link set up vcan0); skips with the
reason otherwise.
"""

from __future__ import annotations

import select
import subprocess

import can
import pytest

from armloop import can_protocol as cp
from armloop import socketcan

INTERFACE = "vcan0"


@pytest.fixture
def vcan():
    reason = socketcan.unavailable_reason(INTERFACE)
    if reason:
        pytest.skip(reason)
    bus = can.Bus(interface="socketcan", channel=INTERFACE)
    yield bus
    bus.shutdown()



def test_python_can_receives_probe_frames(vcan, probe):
    sent = subprocess.run([str(probe), "--bus", f"socketcan://{INTERFACE}", "send",
                           "029#0000C03F000010C0", "18DAF110#010203", "03C#R8"],
                          capture_output=True, text=True, timeout=30)
    assert sent.returncode == 0, sent.stderr
    received = [vcan.recv(timeout=2) for _ in range(3)]
    assert None not in received
    encoder, extended, request = received
    assert cp.decode(encoder) == (1, "Get_Encoder_Estimates", {"Pos_Estimate": 1.5, "Vel_Estimate": -2.25})
    assert extended.is_extended_id and extended.arbitration_id == 0x18DAF110
    assert bytes(extended.data) == b"\x01\x02\x03"
    assert request.is_remote_frame and request.dlc == 8 and cp.decode(request) == (1, "Get_Torques", {})


def test_probe_decodes_python_can_frames(vcan, probe):
    proc = subprocess.Popen([str(probe), "--bus", f"socketcan://{INTERFACE}", "dump", "--decode",
                             "--count", "2", "--timeout", "15"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    ready, _, _ = select.select([proc.stderr], [], [], 10)
    assert ready and "listening on" in proc.stderr.readline()
    vcan.send(cp.encode(2, "Set_Input_Torque", {"Input_Torque": 0.5}))
    vcan.send(cp.request(1, "Heartbeat"))
    stdout, stderr = proc.communicate(timeout=30)
    assert proc.returncode == 0, stderr
    lines = [line for line in stdout.splitlines() if line.startswith("(")]
    assert "04E#0000003F  [ok] node=2 Set_Input_Torque torque_nm=0.5" in lines[0]
    assert "001#R8  [ok] node=0 request Heartbeat" in lines[1]
