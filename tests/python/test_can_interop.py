"""The C++ UDP CAN bus and python-can's udp_multicast interface are one bus.

armloop_can_probe (the C++ backend and codec) and python-can + cantools
(the project DBC) exchange frames over 239.74.163.2:43113 and must agree on
every byte and every decoded value; can.Logger records the bus.
"""

from __future__ import annotations

import math
import select
import socket
import struct
import subprocess
import time

import can
import pytest

from armloop import can_protocol as cp

# The probe prints the C++ codec's struct members; these are their DBC signals.
CPP_FIELD_TO_SIGNAL = {
    "Heartbeat": {"axis_error": "Axis_Error", "axis_state": "Axis_State",
                  "procedure_result": "Procedure_Result", "trajectory_done": "Trajectory_Done_Flag"},
    "Estop": {},
    "Get_Error": {"active_errors": "Active_Errors", "disarm_reason": "Disarm_Reason"},
    "Set_Axis_State": {"requested_state": "Axis_Requested_State"},
    "Get_Encoder_Estimates": {"pos_rev": "Pos_Estimate", "vel_rev_s": "Vel_Estimate"},
    "Set_Controller_Mode": {"control_mode": "Control_Mode", "input_mode": "Input_Mode"},
    "Set_Input_Torque": {"torque_nm": "Input_Torque"},
    "Clear_Errors": {"identify": "Identify"},
    "Get_Torques": {"target_nm": "Torque_Target", "estimate_nm": "Torque_Estimate"},
    "Sim_Sync": {"step": "Step"},
}

# One frame of every message, bytes derived by hand (little-endian, float32).
PROBE_FRAMES = [
    "041#0000000208010100",  # node 2 Heartbeat: ESTOP_REQUESTED, CLOSED_LOOP, result 1, done
    "022#",                  # node 1 Estop
    "003#04030201D0C0B0A0",  # node 0 Get_Error
    "0A7#08000000",          # node 5 Set_Axis_State CLOSED_LOOP_CONTROL
    "029#0000C03F000010C0",  # node 1 Get_Encoder_Estimates 1.5, -2.25
    "06B#0100000001000000",  # node 3 Set_Controller_Mode TORQUE, PASSTHROUGH
    "7EE#0000003F",          # node 63 Set_Input_Torque 0.5
    "038#01",                # node 1 Clear_Errors identify
    "03C#0000003F000000BF",  # node 1 Get_Torques 0.5, -0.5
    "080#2A000000",          # Sim_Sync step 42
    "03C#R8",                # node 1 requests Get_Torques
]



@pytest.fixture
def bus(multicast):
    bus = cp.open_udp_bus()
    yield bus
    bus.shutdown()


def parse_value(text: str):
    try:
        return int(text, 0)
    except ValueError:
        return float(text)


def as_float32(value: float) -> float:
    return struct.unpack("<f", struct.pack("<f", value))[0]


def parse_probe_line(line: str) -> tuple[str, dict | None]:
    """'(ts) bus 029#...  [ok] node=1 Name k=v' -> ('029#...', decoded or None)."""
    head, _, decoded_text = line.partition("  ")
    frame_text = head.split()[2]
    tokens = decoded_text.split()
    if not tokens:
        return frame_text, None
    decoded = {"status": tokens[0].strip("[]"), "words": [], "fields": {}}
    for token in tokens[1:]:
        key, eq, value = token.partition("=")
        if eq:
            decoded["fields"][key] = parse_value(value)
        else:
            decoded["words"].append(token)
    return frame_text, decoded


def frame_lines(stdout: str) -> list[str]:
    return [line for line in stdout.splitlines() if line.startswith("(")]


def counters(stdout: str) -> dict[str, int]:
    last = stdout.strip().splitlines()[-1]
    assert last.startswith("counters "), stdout
    return {k: int(v) for k, v in (item.split("=") for item in last.split()[1:])}


def frame_text_of(msg: can.Message) -> str:
    ident = f"{msg.arbitration_id:08X}" if msg.is_extended_id else f"{msg.arbitration_id:03X}"
    if msg.is_remote_frame:
        return f"{ident}#R{msg.dlc if msg.dlc else ''}"
    return f"{ident}#{bytes(msg.data).hex().upper()}"


def assert_same_decoding(decoded: dict, node_id: int, name: str, signals: dict, is_request: bool):
    """The C++ codec's reading (probe --decode) equals cantools'."""
    assert decoded["status"] == "ok", decoded
    fields = dict(decoded["fields"])
    if name == "Sim_Sync":
        assert "node" not in fields
    else:
        assert fields.pop("node") == node_id
    if is_request:
        assert decoded["words"] == ["request", name]
        return
    assert decoded["words"] == [name]
    mapping = CPP_FIELD_TO_SIGNAL[name]
    # %.9g round-trips a float32 exactly: back in float32, the values are equal
    # (NaN included: the codec passes non-finite values through).
    cpp = {mapping[k]: as_float32(v) if isinstance(v, float) else v for k, v in fields.items()}
    assert cpp.keys() == signals.keys()
    for key, value in signals.items():
        assert cpp[key] == value or (math.isnan(cpp[key]) and math.isnan(value)), (key, cpp[key], value)


def receive(bus: can.BusABC, count: int, timeout: float = 5.0) -> list[can.Message]:
    received, deadline = [], time.monotonic() + timeout
    while len(received) < count and time.monotonic() < deadline:
        msg = bus.recv(timeout=0.2)
        if msg is not None:
            received.append(msg)
    return received


def start_dump(probe, *args) -> subprocess.Popen:
    """Starts `probe dump` and returns once it has joined the bus."""
    proc = subprocess.Popen([str(probe), "dump", *args], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    ready, _, _ = select.select([proc.stderr], [], [], 10)
    line = proc.stderr.readline() if ready else ""
    if "listening on" not in line:
        proc.kill()
        pytest.fail(f"probe dump did not start: {line!r} {proc.stderr.read()}")
    return proc


def test_python_can_receives_probe_frames_and_cantools_agrees_with_the_cpp_codec(probe, bus):
    sent = subprocess.run([str(probe), "send", "--decode", *PROBE_FRAMES],
                          capture_output=True, text=True, timeout=30)
    assert sent.returncode == 0, sent.stderr
    assert counters(sent.stdout)["tx_frames"] == len(PROBE_FRAMES)
    cpp_lines = frame_lines(sent.stdout)
    assert len(cpp_lines) == len(PROBE_FRAMES)

    received = receive(bus, len(PROBE_FRAMES))
    assert [frame_text_of(m) for m in received] == PROBE_FRAMES
    for msg, line in zip(received, cpp_lines):
        assert not msg.is_extended_id and not msg.is_fd and msg.channel is None
        frame_text, decoded = parse_probe_line(line)
        assert frame_text == frame_text_of(msg)
        node_id, name, signals = cp.decode(msg)
        assert_same_decoding(decoded, node_id, name, signals, msg.is_remote_frame)


def test_probe_decodes_frames_python_can_encoded_with_the_dbc(probe, bus):
    nan = float("nan")
    to_send = [
        (cp.encode(1, "Get_Encoder_Estimates", {"Pos_Estimate": 12.375, "Vel_Estimate": -0.001}), False),
        (cp.encode(2, "Heartbeat", {"Axis_Error": 0x41, "Axis_State": 1, "Procedure_Result": 0,
                                    "Trajectory_Done_Flag": 0}), False),
        (cp.encode(1, "Set_Input_Torque", {"Input_Torque": 0.3}), False),
        (cp.encode(0, "Sim_Sync", {"Step": 123456}), False),
        (cp.encode(3, "Get_Torques", {"Torque_Target": nan, "Torque_Estimate": 1e-3}), False),
        (cp.request(4, "Get_Encoder_Estimates"), True),
    ]
    proc = start_dump(probe, "--decode", "--count", str(len(to_send)), "--timeout", "15")
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as raw:  # a broken peer
        raw.setsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_TTL, 0)
        raw.sendto(b"\xc1 not msgpack", (cp.UDP_GROUP, cp.UDP_PORT))
    for msg, _ in to_send:
        bus.send(msg)
    stdout, stderr = proc.communicate(timeout=30)
    assert proc.returncode == 0, stderr

    lines = frame_lines(stdout)
    assert len(lines) == len(to_send)
    for (msg, is_request), line in zip(to_send, lines):
        frame_text, decoded = parse_probe_line(line)
        assert frame_text == frame_text_of(msg)
        node_id, name, signals = cp.decode(msg)
        assert_same_decoding(decoded, node_id, name, signals, is_request)
    c = counters(stdout)
    assert c["rx_frames"] == len(to_send)
    assert c["rx_malformed"] == 1


def test_probe_filters_like_candump(probe, bus):
    proc = start_dump(probe, "--filter", "029:7FF", "--count", "1", "--timeout", "15")
    bus.send(cp.encode(1, "Set_Input_Torque", {"Input_Torque": 1.0}))  # 0x02E: filtered out
    bus.send(cp.encode(1, "Get_Encoder_Estimates", {"Pos_Estimate": 1.0, "Vel_Estimate": 2.0}))
    stdout, stderr = proc.communicate(timeout=30)
    assert proc.returncode == 0, stderr
    assert [parse_probe_line(line)[0] for line in frame_lines(stdout)] == ["029#0000803F00000040"]
    assert counters(stdout)["rx_filtered"] == 1


def test_probe_dump_fails_when_the_count_is_not_reached(probe, multicast):
    proc = subprocess.run([str(probe), "dump", "--count", "1", "--timeout", "0.3"],
                          capture_output=True, text=True, timeout=30)
    assert proc.returncode == 1
    assert "stopped with 0 of 1 frames" in proc.stderr


@pytest.mark.parametrize("suffix", [".log", ".asc"])
def test_can_logger_records_the_bus(probe, bus, tmp_path, suffix):
    path = tmp_path / f"bus{suffix}"
    logger = can.Logger(str(path))
    seen = can.BufferedReader()
    notifier = can.Notifier(bus, [logger, seen])
    try:
        sent = subprocess.run([str(probe), "send", *PROBE_FRAMES], capture_output=True, text=True, timeout=30)
        assert sent.returncode == 0, sent.stderr
        deadline, count = time.monotonic() + 5, 0
        while count < len(PROBE_FRAMES) and time.monotonic() < deadline:
            count += seen.get_message(timeout=0.2) is not None
        assert count == len(PROBE_FRAMES)
    finally:
        notifier.stop()
        logger.stop()

    logged = list(can.LogReader(str(path)))
    expected = PROBE_FRAMES
    if suffix == ".log":  # python-can's candump-format writer keeps no DLC for RTR frames
        expected = [f.replace("#R8", "#R") for f in PROBE_FRAMES]
    assert [frame_text_of(m) for m in logged] == expected
    # A dataset built from the log decodes like the live bus.
    decoded = [cp.decode(m) for m in logged]
    assert decoded[4] == (1, "Get_Encoder_Estimates", {"Pos_Estimate": 1.5, "Vel_Estimate": -2.25})
    assert decoded[9] == (0, "Sim_Sync", {"Step": 42})
