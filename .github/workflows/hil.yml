# Hardware-in-the-loop over vcan, for runners whose kernel has CAN support.
#
# GitHub's hosted Ubuntu runners ship the vcan module in
# linux-modules-extra-$(uname -r); the job loads it on the host and runs
# tests/hil/run_vcan.sh in a privileged Debian 12 container (the platform
# ./armloop bootstraps), where the script makes vcan0 in a network namespace
# of its own. On a self-hosted runner: `modprobe vcan` once, install can-utils,
# and run the same script as root.
name: hil

on:
  push:
  pull_request:
  workflow_dispatch:

jobs:
  vcan:
    runs-on: ubuntu-latest
    timeout-minutes: 90
    steps:
      - uses: actions/checkout@v4

      - name: vcan kernel module and can-utils on the runner
        run: |
          sudo apt-get update -qq
          sudo apt-get install -y -qq linux-modules-extra-$(uname -r) can-utils
          sudo modprobe vcan
          lsmod | grep -w vcan

      - name: closed-loop suite over SocketCAN (vcan0), candump capture decoded with the DBC
        run: |
          rc=0
          docker run --rm --privileged -v "$PWD:/src" -w /src debian:12 bash -c '
            set -e
            apt-get update -qq && apt-get install -y -qq --no-install-recommends ca-certificates sudo kmod >/dev/null
            ./armloop build
            tests/hil/run_vcan.sh --backend socketcan --out out/hil/socketcan
            tests/hil/run_vcan.sh --backend udp --out out/hil/udp
          ' || rc=$?
          if [ "$rc" = 77 ]; then
            echo "::error::run_vcan.sh skipped: this runner has no usable vcan (see the SKIP line above)"
            exit 1
          fi
          exit "$rc"

      - name: captures and summaries
        if: always()
        uses: actions/upload-artifact@v4
        with:
          name: hil-captures
          path: out/hil/
          if-no-files-found: ignore
