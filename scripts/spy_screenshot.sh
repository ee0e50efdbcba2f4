#!/usr/bin/env bash
# Reproduces docs/lcm-spy.png: `armloop spy --demo` (lcm-spy beside realtime
# closed loops, one private network namespace) on a virtual X display, with
# ARMLOOP_STATUS opened in lcm-spy's decoded view, captured after a few
# seconds.
#
#   scripts/spy_screenshot.sh [OUT.png]      (default docs/lcm-spy.png; run as root)
#
# The X tools it needs (xvfb, xdotool, x11-apps, imagemagick) are installed
# here when missing; they are not part of ./armloop's bootstrap.
# Uses ARMLOOP_BUILD_DIR when set, else the release build (built if needed).
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
OUT="${1:-$ROOT/docs/lcm-spy.png}"
case "$OUT" in /*) ;; *) OUT="$PWD/$OUT" ;; esac
SETTLE_S="${SPY_SETTLE_S:-1}"     # seconds of traffic before the views open
GEOMETRY=1400x860x24

say() { echo "[spy_screenshot] $*" >&2; }

need=()
for pair in Xvfb:xvfb xdotool:xdotool xwd:x11-apps convert:imagemagick; do
  command -v "${pair%%:*}" >/dev/null || need+=("${pair#*:}")
done
if [ ${#need[@]} -gt 0 ]; then
  [ "$(id -u)" = 0 ] || { say "missing ${need[*]}: apt-get install -y ${need[*]} (as root)"; exit 1; }
  say "installing ${need[*]} (only for this screenshot)"
  DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends "${need[@]}" >/dev/null
fi

# Multicast stays in a private network namespace (as ./armloop demo does).
if [ "${ARMLOOP_IN_NETNS:-}" != 1 ]; then
  [ "$(id -u)" = 0 ] || { say "needs root for unshare -n"; exit 1; }
  export ARMLOOP_IN_NETNS=1
  exec unshare -n bash "$0" "$OUT"
fi
ip link set lo up
ip link set lo multicast on
ip route add 224.0.0.0/4 dev lo 2>/dev/null || true

[ -n "${ARMLOOP_BUILD_DIR:-}" ] || "$ROOT/armloop" build
PY="$ROOT/.venv/bin/python"
WORK="$(mktemp -d)"
pids=()
cleanup() {
  local i   # newest first: armloop spy ends its runs on TERM, then the display goes
  for (( i=${#pids[@]}-1; i>=0; i-- )); do kill "${pids[$i]}" 2>/dev/null || true; done
  wait 2>/dev/null || true
  rm -rf "$WORK"
}
trap cleanup EXIT

display=":$(( 90 + RANDOM % 100 ))"
Xvfb "$display" -screen 0 "$GEOMETRY" -nolisten tcp >"$WORK/xvfb.log" 2>&1 &
pids+=($!)
export DISPLAY="$display"
for _ in $(seq 50); do xdpyinfo >/dev/null 2>&1 && break; sleep 0.1; done 2>/dev/null || sleep 2

cd "$ROOT"
"$PY" -m armloop spy --demo --duration 10 --out "$WORK/runs" >"$WORK/spy.log" 2>&1 &
pids+=($!)

say "waiting for the lcm-spy window"
win=""
for _ in $(seq 120); do
  win="$(xdotool search --name "LCM Spy" 2>/dev/null | head -1)" && [ -n "$win" ] && break
  sleep 0.25
done
[ -n "$win" ] || { say "no lcm-spy window; its log:"; cat "$WORK/spy.log" >&2; exit 1; }
# No window manager under Xvfb: windows sit exactly where they are put.
xdotool windowmove "$win" 0 0 windowsize "$win" 1400 110
for _ in $(seq 100); do [ -f "$WORK/runs/config.json" ] && break; sleep 0.1; done   # the first run is up
sleep "$SETTLE_S"
xdotool windowmove "$win" 0 0 windowsize "$win" 1400 110   # again: Swing may have re-applied its own size
sleep 0.3

place() {   # place NAME X Y W H: a window by its exact title (lcm-spy names viewers by channel)
  local id
  id="$(xdotool search --name "^$1\$" 2>/dev/null | head -1)" || true
  if [ -n "$id" ]; then xdotool windowmove "$id" "$2" "$3" windowsize "$id" "$4" "$5"; fi
}
# The channel table is sorted by name; double-clicking a row opens its
# decoded view (ARMLOOP_SIM_TRUTH is row 0, ARMLOOP_STATUS row 1); each view
# is put where it belongs by its title.
for y in 27 43; do   # row centres below the 18 px header, rows 16 px
  xdotool mousemove --window "$win" 300 "$y" click --repeat 2 --delay 80 1
  sleep 1
  place ARMLOOP_STATUS 0 120 640 740
  place ARMLOOP_SIM_TRUTH 650 120 750 330
done
sleep 0.5
# A chart from the status view: a left click on a field's row opens one
# (titled by the field), a right click adds a field to it on an axis of its own.
status="$(xdotool search --name '^ARMLOOP_STATUS$' | head -1)"
xdotool mousemove --window "$status" 150 115 sleep 0.3 click 1        # q[0]
sleep 1
place 'q\[0\]' 650 460 750 400
xdotool mousemove --window "$status" 150 379 sleep 0.3 click 3        # tau_command[0]
sleep "${SPY_CHART_S:-1.5}"   # the picture at t ~ 7 s of a 10 s run (disturbance at 5 s)
mkdir -p "$(dirname "$OUT")"
xwd -root -silent | convert xwd:- -strip "png:$OUT"
say "wrote $OUT"
