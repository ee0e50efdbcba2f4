"""Decodes a CAN capture (candump -L format) with the project DBC and prints
a summary: frames per message type and node, and every frame that is not a
protocol message. Exit 0 when every frame decoded and the closed loop's
traffic is there, 1 otherwise (2: the file cannot be read).

    .venv/bin/python tests/hil/decode_capture.py capture.log [--summary summary.json]

The decoding is armloop.can_protocol's (cantools over
firmware/can/odrive_cansimple.dbc), the same the dataset builder uses on a
real arm's logs; python-can reads the candump -L file.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections import Counter
from pathlib import Path

import can

from armloop import can_protocol

# What a closed loop always puts on the bus (docs/design.md): the drives'
# cyclic frames and the firmware's torque commands and state requests.
# Sim_Sync is left out: realtime runs have none.
REQUIRED = ("Heartbeat", "Get_Encoder_Estimates", "Set_Input_Torque", "Set_Axis_State")
MAX_LISTED_ERRORS = 20


def summarise(path: Path) -> dict:
    by_message: Counter = Counter()
    by_node: Counter = Counter()
    errors: list[str] = []
    error_count = 0
    frames = 0
    for msg in can.LogReader(str(path)):
        frames += 1
        try:
            node, name, _ = can_protocol.decode(msg)
        except can_protocol.DecodeError as e:
            error_count += 1
            if len(errors) < MAX_LISTED_ERRORS:
                errors.append(f"frame {frames} (t={msg.timestamp:.6f}, id 0x{msg.arbitration_id:X}): {e}")
            continue
        label = f"{name} (request)" if msg.is_remote_frame else name
        by_message[label] += 1
        by_node[f"{label} node {node}"] += 1
    missing = [name for name in REQUIRED if by_message[name] == 0]
    return {
        "capture": str(path),
        "frames": frames,
        "decoded": frames - error_count,
        "decode_errors": error_count,
        "first_errors": errors,
        "per_message": dict(sorted(by_message.items())),
        "per_node": dict(sorted(by_node.items())),
        "missing_messages": missing,
        "ok": frames > 0 and error_count == 0 and not missing,
    }


def print_summary(s: dict) -> None:
    print(f"capture {s['capture']}: {s['frames']} frames, {s['decoded']} decoded, "
          f"{s['decode_errors']} decode errors")
    width = max((len(k) for k in s["per_message"]), default=10)
    for name, count in s["per_message"].items():
        print(f"  {name:<{width}}  {count:>9}")
    for line in s["first_errors"]:
        print(f"  decode error: {line}")
    if s["missing_messages"]:
        print(f"  missing (a closed loop always sends them): {', '.join(s['missing_messages'])}")
    print("capture decode: " + ("OK" if s["ok"] else "FAILED"))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("capture", type=Path, help="candump -L log")
    parser.add_argument("--summary", type=Path, help="also write the summary as JSON here")
    args = parser.parse_args(argv)
    if not args.capture.is_file():
        print(f"decode_capture: no capture file {args.capture}", file=sys.stderr)
        return 2
    try:
        s = summarise(args.capture)
    except (ValueError, OSError) as e:     # python-can's reader on a line that is not candump -L
        print(f"decode_capture: cannot read {args.capture} as a candump -L log: {e}", file=sys.stderr)
        return 2
    print_summary(s)
    if args.summary:
        args.summary.write_text(json.dumps(s, indent=2) + "\n")
    return 0 if s["ok"] else 1


if __name__ == "__main__":
    sys.exit(main())
