"""ODrive CAN Simple messages for host tools, with the project DBC as the
only description of the byte layouts (the firmware's C code is generated from
the same file).

The DBC describes node 0 (ids 0x00-0x1F); node n uses id + (n << 5). The
helpers here add that offset, so callers speak in (node_id, message name,
signals). Sim_Sync (id 0x080) is armloop's lockstep clock, not ODrive, and
belongs to no node (node_id 0).

Datasets are built from CAN logs with `decode`, so it raises a clear
`DecodeError` subclass for anything that is not a protocol frame instead of
guessing.
"""

from __future__ import annotations

import functools
import threading
from contextlib import contextmanager
from pathlib import Path
from typing import Any, Iterator

import can
import cantools

from armloop import paths

NODE_SHIFT = 5
CMD_MASK = 0x1F
MAX_NODE_ID = 0x3F
SIM_SYNC_ID = 0x080
SIM_SYNC = "Sim_Sync"
# ODrive answers an RTR frame with these messages (the others are commands).
REQUESTABLE = frozenset({"Heartbeat", "Get_Error", "Get_Encoder_Estimates", "Get_Torques"})

UDP_GROUP = "239.74.163.2"
UDP_PORT = 43113


class DecodeError(ValueError):
    """A frame that is not an ODrive CAN Simple / Sim_Sync message."""


class UnknownMessageError(DecodeError):
    """Extended id, error frame, id the DBC lacks, or RTR of a command."""


class WrongLengthError(DecodeError):
    """The DLC differs from the DBC length of the message."""


@functools.cache
def database() -> cantools.database.can.Database:
    """The project DBC, parsed once per process."""
    return cantools.database.load_file(str(paths.DBC_PATH))


def _message(name: str) -> cantools.database.can.Message:
    try:
        return database().get_message_by_name(name)
    except KeyError:
        known = ", ".join(m.name for m in database().messages)
        raise KeyError(f"no CAN message {name!r} in {paths.DBC_PATH.name} (known: {known})") from None


def _frame_id(node_id: int, name: str) -> int:
    message = _message(name)
    if message.frame_id == SIM_SYNC_ID:
        if node_id != 0:
            raise ValueError(f"{SIM_SYNC} belongs to no node; pass node_id=0, not {node_id}")
        return SIM_SYNC_ID
    if not 0 <= node_id <= MAX_NODE_ID:
        raise ValueError(f"node_id must be 0..{MAX_NODE_ID}, got {node_id}")
    return message.frame_id + (node_id << NODE_SHIFT)


def decode(msg: can.Message) -> tuple[int, str, dict[str, Any]]:
    """Decodes a frame into (node_id, message_name, signals).

    Signals are raw numbers (no choice names), as the firmware sees them.
    An RTR request decodes to its message name with no signals; tell it
    from a data frame by msg.is_remote_frame. Raises UnknownMessageError or
    WrongLengthError for frames that are not protocol messages.
    """
    if msg.is_error_frame:
        raise UnknownMessageError(f"error frame (id 0x{msg.arbitration_id:X}) carries no message")
    if msg.is_extended_id:
        raise UnknownMessageError(f"extended id 0x{msg.arbitration_id:08X} is not CAN Simple")
    if msg.arbitration_id == SIM_SYNC_ID:
        node_id, template_id = 0, SIM_SYNC_ID
    else:
        node_id = msg.arbitration_id >> NODE_SHIFT
        template_id = msg.arbitration_id & CMD_MASK
    try:
        message = database().get_message_by_frame_id(template_id)
    except KeyError:
        raise UnknownMessageError(
            f"id 0x{msg.arbitration_id:03X} (node {node_id}, cmd 0x{template_id:02X}) is not in "
            f"{paths.DBC_PATH.name}"
        ) from None
    if msg.is_remote_frame:
        if message.name not in REQUESTABLE:
            raise UnknownMessageError(f"RTR frame for {message.name}, which is not a queried message")
        return node_id, message.name, {}
    if msg.dlc != message.length or len(msg.data) != message.length:
        raise WrongLengthError(
            f"{message.name} from node {node_id} has {len(msg.data)} bytes, the DBC says {message.length}"
        )
    signals = message.decode(bytes(msg.data), decode_choices=False)
    return node_id, message.name, dict(signals)


def encode(node_id: int, message_name: str, signals: dict[str, Any]) -> can.Message:
    """An 11-bit data frame of `message_name` for `node_id` (0 for Sim_Sync).

    Every signal must be given and within its DBC range (cantools strict
    mode), so a typo fails here rather than on the bus.
    """
    frame_id = _frame_id(node_id, message_name)
    data = _message(message_name).encode(signals, strict=True)
    return can.Message(arbitration_id=frame_id, is_extended_id=False, data=data)


def request(node_id: int, message_name: str) -> can.Message:
    """An RTR frame asking `node_id` for one of the REQUESTABLE messages.

    Its DLC is the message's DBC length, as ODrive's tools send it.
    """
    if message_name not in REQUESTABLE:
        raise ValueError(f"{message_name} cannot be requested; requestable: {sorted(REQUESTABLE)}")
    return can.Message(
        arbitration_id=_frame_id(node_id, message_name),
        is_extended_id=False,
        is_remote_frame=True,
        dlc=_message(message_name).length,
    )


def open_udp_bus(channel: str = UDP_GROUP, port: int = UDP_PORT) -> can.BusABC:
    """The firmware/simulator bus as a python-can bus (udp_multicast).

    TTL 0 keeps datagrams on this machine, as the C++ side does; classic CAN
    only (fd=False), because the firmware refuses CAN FD frames.
    """
    return can.Bus(interface="udp_multicast", channel=channel, port=port, hop_limit=0, fd=False)


@contextmanager
def recording_udp_bus(port: int, log_path: Path, **logger_kwargs: Any) -> Iterator[None]:
    """Records every frame on the UDP bus at `port` into a can.Logger at
    `log_path` (python-can picks the format from the suffix; `logger_kwargs`
    go to its writer) for the duration of the block, from a background thread."""
    bus = open_udp_bus(port=port)
    logger = can.Logger(str(log_path), **logger_kwargs)
    stop = threading.Event()

    def record() -> None:
        while not stop.is_set():
            msg = bus.recv(timeout=0.05)
            if msg is not None:
                logger.on_message_received(msg)

    recorder = threading.Thread(target=record)
    recorder.start()
    try:
        yield
    finally:
        stop.set()
        recorder.join()
        logger.stop()
        bus.shutdown()
