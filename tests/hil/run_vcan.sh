#!/usr/bin/env bash
# Hardware-in-the-loop over a virtual CAN bus: the closed-loop test suite
# with the firmware and the simulated drives on SocketCAN (vcan0), candump
# capturing the bus, and the capture decoded with the project DBC afterwards.
#
#   tests/hil/run_vcan.sh [--backend socketcan|udp] [--out DIR] [-- PYTEST_ARGS...]
#
#   --backend socketcan  (default) vcan0 in a private network namespace;
#                        needs a kernel with CAN support (vcan, AF_CAN).
#   --backend udp        the same suite over the UDP CAN backend, in a private
#                        network namespace; python-can records one extra
#                        closed loop in candump -L format for the decoder.
#   PYTEST_ARGS          passed to pytest (e.g. -k tracks to run a subset).
#
# Exit status: 0 passed; 1 failed (tests, or the capture did not decode);
# 2 usage; 77 skipped (prints "SKIP: <reason>"): no CAN support in this
# kernel, or not root. A skip is never reported as a pass.
#
# Uses ARMLOOP_BUILD_DIR when set, else builds the release preset first.
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
SKIP=77
BACKEND=socketcan
OUT="$ROOT/out/hil"
PYTEST_ARGS=()
IFACE=vcan0

usage() { sed -n "2,19p" "$0" | sed "s/^# \{0,1\}//" >&2; exit "${1:-2}"; }
skip() { echo "SKIP: $*"; exit "$SKIP"; }
say() { echo "[hil] $*"; }

while [ $# -gt 0 ]; do
  case "$1" in
    --backend) BACKEND="${2:-}"; shift 2 || usage ;;
    --backend=*) BACKEND="${1#*=}"; shift ;;
    --out) OUT="${2:-}"; shift 2 || usage ;;
    --out=*) OUT="${1#*=}"; shift ;;
    --) shift; PYTEST_ARGS=("$@"); break ;;
    -h|--help) usage 0 ;;
    *) echo "run_vcan.sh: unknown argument '$1'" >&2; usage ;;
  esac
done
case "$BACKEND" in socketcan|udp) ;; *) echo "run_vcan.sh: --backend must be socketcan or udp, got '$BACKEND'" >&2; exit 2 ;; esac
mkdir -p "$OUT"
OUT="$(cd "$OUT" && pwd)"

# 1. A private network namespace: vcan0 and multicast exist only in it, so
#    nothing leaves this machine and no host interface is touched.
if [ "${ARMLOOP_HIL_NETNS:-}" != 1 ]; then
  [ "$(id -u)" = 0 ] || skip "needs root (unshare -n for a private network namespace, ip link add for vcan0)"
  command -v unshare >/dev/null && command -v ip >/dev/null || skip "needs unshare (util-linux) and ip (iproute2)"
  export ARMLOOP_HIL_NETNS=1
  exec unshare -n bash "$0" --backend "$BACKEND" --out "$OUT" -- ${PYTEST_ARGS[@]+"${PYTEST_ARGS[@]}"}
fi
ip link set lo up
ip link set lo multicast on
ip route add 224.0.0.0/4 dev lo
export ARMLOOP_IN_NETNS=1   # what armloop.netns sets: do not re-enter another namespace

PY="$ROOT/.venv/bin/python"

# 2. The bus.
if [ "$BACKEND" = socketcan ]; then
  modprobe_err=""   # a kernel with vcan built in needs no module
  if command -v modprobe >/dev/null; then
    modprobe_err="$(modprobe vcan 2>&1)" || true
  else
    modprobe_err="modprobe not found (kmod)"
  fi
  if ! add_err="$(ip link add dev "$IFACE" type vcan 2>&1)"; then
    skip "this kernel cannot create a vcan interface (no CAN support): ip link add: ${add_err}${modprobe_err:+; modprobe vcan: $modprobe_err}"
  fi
  ip link set up "$IFACE"
  if [ -x "$PY" ]; then
    reason="$("$PY" -c 'import sys; from armloop.socketcan import unavailable_reason as r; print(r(sys.argv[1]) or "")' "$IFACE")"
    [ -z "$reason" ] || skip "$reason"
  fi
  command -v candump >/dev/null || { echo "run_vcan.sh: candump not found: apt-get install can-utils" >&2; exit 1; }
  say "vcan0 up in a private network namespace"
fi

# 3. The build (after the skip checks: a machine that cannot run this builds nothing).
if [ -z "${ARMLOOP_BUILD_DIR:-}" ]; then
  "$ROOT/armloop" build
fi
[ -x "$PY" ] || { echo "run_vcan.sh: no project venv at $ROOT/.venv (run ./armloop build)" >&2; exit 1; }

# 4. The suite, with the bus captured; then the capture decoded with the DBC.
cd "$ROOT"
SUITE=(tests/python/test_closed_loop*.py)   # the closed-loop suite, every file of it
status=0
CAPTURE="$OUT/capture.log"
rm -f "$CAPTURE"
if [ "$BACKEND" = socketcan ]; then
  candump -L "$IFACE" > "$CAPTURE" &
  candump_pid=$!
  trap 'kill "$candump_pid" 2>/dev/null || true' EXIT
  sleep 0.5
  say "closed-loop suite over socketcan://$IFACE (candump -L -> $CAPTURE)"
  ARMLOOP_TEST_BUS=socketcan ARMLOOP_TEST_CAN_INTERFACE="$IFACE" \
    "$PY" -m pytest -q -rs "${SUITE[@]}" ${PYTEST_ARGS[@]+"${PYTEST_ARGS[@]}"} || status=1
  kill "$candump_pid" 2>/dev/null || true
  wait "$candump_pid" 2>/dev/null || true
  trap - EXIT
else
  say "closed-loop suite over the UDP CAN backend (private network namespace)"
  ARMLOOP_TEST_BUS=udp "$PY" -m pytest -q -rs "${SUITE[@]}" ${PYTEST_ARGS[@]+"${PYTEST_ARGS[@]}"} || status=1
  say "one more closed loop recorded by python-can (candump -L format) -> $CAPTURE"
  "$PY" tests/hil/capture_udp.py "$OUT" || status=1
fi

say "decoding $CAPTURE with firmware/can/odrive_cansimple.dbc"
"$PY" tests/hil/decode_capture.py "$CAPTURE" --summary "$OUT/capture_summary.json" || status=1

if [ "$status" = 0 ]; then say "PASS ($BACKEND)"; else say "FAIL ($BACKEND)"; fi
exit "$status"
