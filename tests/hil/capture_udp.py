"""One closed loop over the UDP CAN bus with python-can recording it in
candump -L format: the UDP backend's counterpart of candump on vcan0, so
tests/hil/run_vcan.sh --backend udp decodes a capture the same way.

    .venv/bin/python tests/hil/capture_udp.py OUT_DIR

Needs a multicast route (run_vcan.sh runs it inside its private namespace).
Writes OUT_DIR/capture.log and the run's files in OUT_DIR/capture_run/.
"""

from __future__ import annotations

import sys
from pathlib import Path

from armloop import can_protocol
from armloop.closed_loop import ClosedLoop, RunConfig


def capture(out_dir: Path, duration_s: float = 3.0) -> int:
    out_dir.mkdir(parents=True, exist_ok=True)
    cfg = RunConfig(out_dir=out_dir / "capture_run", trajectory="sines:1", duration_s=duration_s)
    # The .log suffix selects the candump -L writer; channel as candump names it.
    with can_protocol.recording_udp_bus(cfg.can_port, out_dir / "capture.log", channel="udp0"):
        with ClosedLoop(cfg) as loop:
            rcs = loop.wait()
    if rcs != (0, 0):
        print(f"capture_udp: closed loop failed (firmware, sim rc = {rcs}); see {cfg.out_dir}", file=sys.stderr)
        return 1
    print(f"capture_udp: wrote {out_dir / 'capture.log'}")
    return 0


if __name__ == "__main__":
    if len(sys.argv) != 2:
        print(__doc__, file=sys.stderr)
        sys.exit(2)
    sys.exit(capture(Path(sys.argv[1])))
