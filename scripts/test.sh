#!/usr/bin/env bash
# Install what the test suite needs on a Debian machine, then run it.
#   Debian packages: gcc, g++ (the sketch on a simulated rig), libcmocka-dev (C unit tests), gcc-arm-none-eabi +
#   libnewlib-arm-none-eabi (Cortex-M7 cross-check), qemu-system-arm (the planner on an
#   emulated Cortex-M7, firmware/plan/qemu); installed with apt-get
#   when missing and running as root.
#   Python: this package with its [test] extra (pytest, hypothesis, casadi, matplotlib, tqdm).
# Extra arguments go to pytest (e.g. -m slow, -k regen).
set -euo pipefail
cd "$(dirname "$0")/.."
debs="gcc g++ make libcmocka-dev gcc-arm-none-eabi libnewlib-arm-none-eabi qemu-system-arm"
missing=""
for d in $debs; do dpkg -s "$d" >/dev/null 2>&1 || missing="$missing $d"; done
if [ -n "$missing" ]; then
    if [ "$(id -u)" = 0 ]; then
        apt-get update -qq
        DEBIAN_FRONTEND=noninteractive apt-get install -y -qq $missing
    else
        echo "scripts/test.sh: missing Debian packages:$missing (run: sudo apt-get install$missing)" >&2
        exit 1
    fi
fi
python3 -m pip install -q --disable-pip-version-check -e '.[test]'
exec python3 -m pytest "$@"
