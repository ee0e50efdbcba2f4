"""armloop.can_protocol: the DBC through cantools, with node offsets and
Sim_Sync, and clear errors for frames that are not protocol messages."""

from __future__ import annotations

import can
import pytest

from armloop import can_protocol as cp


def test_database_is_loaded_once():
    assert cp.database() is cp.database()


@pytest.mark.parametrize(
    ("name", "signals"),
    [
        ("Heartbeat", {"Axis_Error": 0x02000000, "Axis_State": 8, "Procedure_Result": 1, "Trajectory_Done_Flag": 1}),
        ("Estop", {}),
        ("Get_Error", {"Active_Errors": 0xDEADBEEF, "Disarm_Reason": 0x40}),
        ("Set_Axis_State", {"Axis_Requested_State": 8}),
        ("Get_Encoder_Estimates", {"Pos_Estimate": 1.5, "Vel_Estimate": -2.25}),
        ("Set_Controller_Mode", {"Control_Mode": 1, "Input_Mode": 1}),
        ("Set_Input_Torque", {"Input_Torque": -0.125}),
        ("Clear_Errors", {"Identify": 1}),
        ("Get_Torques", {"Torque_Target": 0.5, "Torque_Estimate": -0.5}),
    ],
)
@pytest.mark.parametrize("node_id", [0, 1, cp.MAX_NODE_ID])
def test_round_trip_with_node_offset(name, signals, node_id):
    msg = cp.encode(node_id, name, signals)
    assert not msg.is_extended_id and not msg.is_remote_frame
    assert msg.arbitration_id == cp.database().get_message_by_name(name).frame_id + (node_id << 5)
    assert cp.decode(msg) == (node_id, name, signals)


def test_sim_sync_belongs_to_no_node():
    msg = cp.encode(0, "Sim_Sync", {"Step": 42})
    assert msg.arbitration_id == 0x080
    assert cp.decode(msg) == (0, "Sim_Sync", {"Step": 42})
    with pytest.raises(ValueError, match="belongs to no node"):
        cp.encode(4, "Sim_Sync", {"Step": 1})


def test_bytes_match_the_hand_derived_layout():
    # The same golden bytes as the C++ codec's tests (little-endian float32).
    msg = cp.encode(1, "Get_Encoder_Estimates", {"Pos_Estimate": 1.5, "Vel_Estimate": -2.25})
    assert msg.arbitration_id == 0x029
    assert bytes(msg.data) == bytes.fromhex("0000c03f000010c0")


def test_request_is_an_rtr_frame_with_the_dbc_length():
    msg = cp.request(2, "Get_Torques")
    assert msg.is_remote_frame and msg.dlc == 8 and msg.arbitration_id == (2 << 5) | 0x1C
    assert cp.decode(msg) == (2, "Get_Torques", {})
    with pytest.raises(ValueError, match="cannot be requested"):
        cp.request(2, "Set_Input_Torque")


def test_encode_checks_its_inputs():
    with pytest.raises(ValueError, match="node_id"):
        cp.encode(cp.MAX_NODE_ID + 1, "Estop", {})
    with pytest.raises(KeyError, match="no CAN message 'Set_Torque'"):
        cp.encode(1, "Set_Torque", {"Input_Torque": 1.0})
    with pytest.raises(Exception, match="Identify"):
        cp.encode(1, "Clear_Errors", {"Identify": 2})  # outside the DBC range 0..1
    with pytest.raises(Exception, match="Vel_Estimate"):
        cp.encode(1, "Get_Encoder_Estimates", {"Pos_Estimate": 1.0})  # a signal missing


def frame(arbitration_id, data=b"", **kwargs):
    return can.Message(arbitration_id=arbitration_id, is_extended_id=kwargs.pop("is_extended_id", False),
                       data=data, **kwargs)


@pytest.mark.parametrize(
    ("msg", "error", "text"),
    [
        (frame(0x18DAF110, bytes(8), is_extended_id=True), cp.UnknownMessageError, "extended id"),
        (frame(0x004, bytes(8), is_error_frame=True), cp.UnknownMessageError, "error frame"),
        (frame(0x024, bytes(4)), cp.UnknownMessageError, r"id 0x024 \(node 1, cmd 0x04\)"),
        (frame(0x029, bytes(7)), cp.WrongLengthError, "Get_Encoder_Estimates from node 1 has 7 bytes"),
        (frame(0x080, bytes(8)), cp.WrongLengthError, "Sim_Sync"),
        (frame(0x02E, is_remote_frame=True, dlc=4), cp.UnknownMessageError, "not a queried message"),
    ],
)
def test_decode_explains_what_is_not_a_protocol_frame(msg, error, text):
    with pytest.raises(error, match=text):
        cp.decode(msg)
    assert issubclass(error, cp.DecodeError) and issubclass(error, ValueError)
