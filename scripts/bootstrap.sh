#!/usr/bin/env bash
# Idempotent set-up for a fresh Debian 12 machine (run as root, or with the
# packages already present). Two layers, each skipped when already done:
#   1. apt packages (only the missing ones are installed)
#   2. the project venv in .venv with the pinned Python dependencies
#      (re-synced only when trainer/requirements.lock or pyproject changes)
# Everything the user runs goes through ./armloop, which calls this first;
# the CMake build is the CLI's job (armloop/build.py), incremental with ninja.
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
VENV="${ARMLOOP_VENV:-$ROOT/.venv}"
QUIET="${ARMLOOP_QUIET:-0}"

say() { [ "$QUIET" = 1 ] || echo "[armloop setup] $*" >&2; }

# Prints, one a line, those of the named Debian packages not installed.
missing_packages() {
  local pkg
  for pkg in "$@"; do
    if ! dpkg-query -W -f='${Status}' "$pkg" 2>/dev/null | grep -q "install ok installed"; then
      echo "$pkg"
    fi
  done
}

APT_PACKAGES=(
  build-essential cmake ninja-build pkg-config git
  libeigen3-dev libode-dev libgtest-dev
  python3 python3-venv python3-dev libglib2.0-0
  openjdk-17-jdk-headless
  iproute2 util-linux can-utils
)

ensure_apt() {
  local missing
  mapfile -t missing < <(missing_packages "${APT_PACKAGES[@]}")
  [ ${#missing[@]} -eq 0 ] && return 0
  if [ "$(id -u)" != 0 ]; then
    echo "[armloop setup] missing Debian packages: ${missing[*]}" >&2
    echo "[armloop setup] run as root, or: sudo apt-get install -y ${missing[*]}" >&2
    exit 1
  fi
  say "installing Debian packages: ${missing[*]}"
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -qq
  apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
}

venv_stamp_value() {
  cat "$ROOT/trainer/requirements.lock" "$ROOT/trainer/pyproject.toml" | sha256sum | cut -d' ' -f1
}

ensure_venv() {
  local stamp="$VENV/.armloop-stamp" want
  want="$(venv_stamp_value)"
  if [ -x "$VENV/bin/python" ] && [ -f "$stamp" ] && [ "$(cat "$stamp")" = "$want" ]; then
    return 0
  fi
  say "creating the project venv in $VENV (pinned: trainer/requirements.lock)"
  [ -x "$VENV/bin/python" ] || /usr/bin/python3 -m venv "$VENV"
  local log="$VENV/pip-install.log"
  if ! {
    "$VENV/bin/python" -m pip install --disable-pip-version-check --upgrade pip &&
      "$VENV/bin/python" -m pip install --disable-pip-version-check -r "$ROOT/trainer/requirements.lock" &&
      "$VENV/bin/python" -m pip install --disable-pip-version-check --no-deps -e "$ROOT/trainer"
  } >"$log" 2>&1; then
    tail -n 40 "$log" >&2
    echo "[armloop setup] pip install failed (full log: $log)" >&2
    exit 1
  fi
  echo "$want" >"$stamp"
}

# Cross and bare-metal toolchains (docs/deploy.md): only for `armloop test`
# and `armloop build --preset aarch64|baremetal`, so the demo never pays for
# them. The arm64 libraries come from Debian multiarch; qemu-user runs the
# aarch64 binary here.
CROSS_PACKAGES=(
  g++-aarch64-linux-gnu qemu-user
  gcc-arm-none-eabi libnewlib-arm-none-eabi libstdc++-arm-none-eabi-newlib
  liblcm-dev:arm64 libstdc++6:arm64
)

ensure_cross() {
  local missing
  mapfile -t missing < <(missing_packages "${CROSS_PACKAGES[@]}")
  [ ${#missing[@]} -eq 0 ] && return 0
  if [ "$(id -u)" != 0 ]; then
    echo "[armloop setup] missing cross packages: ${missing[*]} (tests that need them skip)" >&2
    return 0
  fi
  say "installing the cross toolchains: ${missing[*]}"
  export DEBIAN_FRONTEND=noninteractive
  dpkg --print-foreign-architectures | grep -qx arm64 || dpkg --add-architecture arm64
  apt-get update -qq
  # --no-remove: an arm64 library must never replace a host package.
  apt-get install -y -qq --no-install-recommends --no-remove "${missing[@]}" >/dev/null
}

case "${1:-venv}" in
  apt) ensure_apt ;;
  venv) ensure_apt; ensure_venv ;;
  cross) ensure_cross ;;
  *) echo "usage: bootstrap.sh [apt|venv|cross]" >&2; exit 2 ;;
esac
