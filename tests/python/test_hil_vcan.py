"""tests/hil/run_vcan.sh, the hardware-in-the-loop script, run for real.

This machine's kernel has no AF_CAN, so the SocketCAN mode must end in a
skip (exit 77 and the reason), never a pass; where vcan works it must pass.
The UDP mode runs here: a subset of the closed-loop suite inside the
script's own namespace, then a recorded closed loop decoded with the DBC.
"""

from __future__ import annotations

import json
import os
import socket
import subprocess
import sys
from pathlib import Path

import pytest

from armloop import paths

REPO = paths.REPO_ROOT
SCRIPT = REPO / "tests" / "hil" / "run_vcan.sh"
DECODER = REPO / "tests" / "hil" / "decode_capture.py"
SKIP_CODE = 77
SUBSET = ["--", "-k", "tracks_a_smooth or metrics_json_has"]


def kernel_lacks_af_can() -> bool:
    try:
        socket.socket(socket.AF_CAN, socket.SOCK_RAW, socket.CAN_RAW).close()
    except (OSError, AttributeError):
        return True
    return False


def run_script(tmp_path: Path, build_dir: Path, *args: str) -> subprocess.CompletedProcess:
    env = dict(os.environ, ARMLOOP_BUILD_DIR=str(build_dir))
    env.pop("ARMLOOP_HIL_NETNS", None)
    return subprocess.run(["bash", str(SCRIPT), "--out", str(tmp_path / "hil"), *args],
                          capture_output=True, text=True, timeout=900, env=env)


def summary(tmp_path: Path) -> dict:
    return json.loads((tmp_path / "hil" / "capture_summary.json").read_text())


def test_socketcan_mode_skips_with_the_reason_where_the_kernel_has_no_can(tmp_path, build_dir):
    out = run_script(tmp_path, build_dir, *SUBSET)
    text = out.stdout + out.stderr
    print(text[-3000:])
    if os.geteuid() != 0:
        assert out.returncode == SKIP_CODE and "SKIP: needs root" in out.stdout, text
    elif kernel_lacks_af_can():
        assert out.returncode == SKIP_CODE, text
        assert "SKIP: " in out.stdout and "no CAN support" in out.stdout, text
        assert "PASS" not in text
    else:
        assert out.returncode == 0, text
        s = summary(tmp_path)
        assert s["decode_errors"] == 0 and s["per_message"]["Set_Input_Torque"] > 1000, s


def test_udp_mode_runs_the_suite_in_a_namespace_and_decodes_the_capture(tmp_path, build_dir):
    if os.geteuid() != 0:
        pytest.skip("run_vcan.sh needs root for its private network namespace")
    out = run_script(tmp_path, build_dir, "--backend", "udp", *SUBSET)
    text = out.stdout + out.stderr
    print(text[-3000:])
    assert out.returncode == 0, text
    assert "2 passed" in text and "PASS (udp)" in text, text
    s = summary(tmp_path)
    assert s["ok"] and s["decode_errors"] == 0, s
    for name in ("Heartbeat", "Get_Encoder_Estimates", "Set_Input_Torque", "Sim_Sync"):
        assert s["per_message"][name] > 0, s
    # 3 s lockstep at 1 kHz, two drives: ~6000 torque frames; python-can may drop a few.
    assert s["per_message"]["Set_Input_Torque"] > 1000, s
    assert s["per_node"]["Set_Input_Torque node 0"] > 500 and s["per_node"]["Set_Input_Torque node 1"] > 500, s


GOOD_FRAMES = [
    "(1.000000) vcan0 001#0000000008000000",   # Heartbeat node 0, CLOSED_LOOP_CONTROL
    "(1.000100) vcan0 007#08000000",           # Set_Axis_State node 0
    "(1.000200) vcan0 029#0000C03F000010C0",   # Get_Encoder_Estimates node 1
    "(1.000300) vcan0 04E#0000003F",           # Set_Input_Torque node 2
    "(1.000350) vcan0 002#",                   # Estop node 0 (no data), as candump prints it
    "(1.000370) vcan0 03C#R8",                 # RTR: node 1 asks for Get_Torques, DLC 8
]


def decode(tmp_path: Path, lines: list[str]) -> tuple[int, str, dict]:
    capture = tmp_path / "capture.log"
    capture.write_text("\n".join(lines) + "\n")
    out = subprocess.run([sys.executable, str(DECODER), str(capture), "--summary", str(tmp_path / "s.json")],
                         capture_output=True, text=True, timeout=60)
    return out.returncode, out.stdout + out.stderr, json.loads((tmp_path / "s.json").read_text())


def test_the_decoder_counts_every_message_type(tmp_path):
    rc, text, s = decode(tmp_path, GOOD_FRAMES)
    assert rc == 0, text
    assert s["frames"] == 6 and s["decode_errors"] == 0
    assert s["per_node"]["Get_Encoder_Estimates node 1"] == 1 and s["per_node"]["Set_Input_Torque node 2"] == 1
    assert s["per_message"]["Estop"] == 1 and s["per_node"]["Get_Torques (request) node 1"] == 1


def test_the_decoder_fails_on_frames_the_dbc_does_not_describe(tmp_path):
    rc, text, s = decode(tmp_path, GOOD_FRAMES + [
        "(1.000400) vcan0 03F#0102030405060708",   # node 1, command 0x1F: not CAN Simple
        "(1.000500) vcan0 029#000000",             # encoder estimate cut to 3 bytes
    ])
    assert rc == 1, text
    assert s["decode_errors"] == 2 and not s["ok"]
    assert "not in odrive_cansimple.dbc" in text and "the DBC says 8" in text, text


def test_the_decoder_fails_when_the_loop_traffic_is_missing(tmp_path):
    rc, text, s = decode(tmp_path, GOOD_FRAMES[2:])
    assert rc == 1 and s["missing_messages"] == ["Heartbeat", "Set_Axis_State"], text
