#!/usr/bin/env bash
# Build the Teensy 4.1 sketch against the real PJRC Teensy 4 core, SPI and QuadEncoder, link it
# with the core's linker script and print the memory use as Teensyduino's size report does.
#
# A MANUAL check, not run by the tests or CI (they have no internet and no Teensy core): the
# tests compile the sketch only against declaration-only stubs of the Teensyduino API.  Run it
# before calling a firmware change done.  You need arm-none-eabi-gcc (Debian: gcc-arm-none-eabi
# libnewlib-arm-none-eabi) and three checkouts, none of which goes into this repository:
#
#   PJRC's core        github.com/PaulStoffregen/cores                  (its teensy4/ folder)
#   SPI                github.com/PaulStoffregen/SPI
#   QuadEncoder        github.com/mjs513/Teensy-4.x-Quad-Encoder-Library
#
#   scripts/build_teensy_real_core.sh --cores DIR --spi DIR --quadencoder DIR \
#       [--gen DIR] [--out DIR] [--jobs N]
#
# or the same through TEENSY_CORES, TEENSY_SPI, TEENSY_QUADENCODER, EMTRAJ_GEN, TEENSY_BUILD_DIR
# and JOBS (default 2).
# --cores takes the checkout or its teensy4/ folder.  --gen is the folder of the generated
# headers (default gen/; any `emtraj gen AXIS --out DIR`, or the identification excitation, see
# docs/firmware.md).  Everything is built under --out (default /tmp/emtraj-teensy41-build); the
# core's archive is reused while its flags and files are unchanged.
# EMTRAJ_EXTRA_CFLAGS adds flags to this repository's sources (e.g. -DEMTRAJ_TABLE_ATTR= puts the
# generated tables back into RAM, to see what EMTRAJ_TABLE_ATTR saves).
#
# The flags are Teensyduino's for a Teensy 4.1 at its default settings (boards.txt and the core's
# Makefile: "Faster" = -O2, USB Serial, 600 MHz, US English): -mthumb -mcpu=cortex-m7
# -mfloat-abi=hard -mfpu=fpv5-d16, -ffunction-sections -fdata-sections, -D__IMXRT1062__
# -DARDUINO_TEENSY41 -DTEENSYDUINO=159 -DARDUINO=10813 -DF_CPU=600000000 -DUSB_SERIAL
# -DLAYOUT_US_ENGLISH, gnu++17 for C++, and the link -Wl,--gc-sections,--relax with
# teensy4/imxrt1062_t41.ld.  Our own sources (firmware/core, the sketch folder's .c) also get the
# project's warnings as errors; the sketch's .ino is compiled as C++ the way PlatformIO and
# arduino-cli do once they have prepended Arduino.h (it includes it itself and declares before use).
#
# The size report (the arithmetic of PJRC's teensy_size, on the ELF's section headers):
#   FLASH  code = .text.code + .text.itcm + .ARM.exidx, data = .text.progmem + .data (the
#          initial values of RAM1's variables live in flash too), headers = .text.headers +
#          .text.csf; free = 8,126,464 B (7936 KiB) - all of it;
#   RAM1   (the 512 KiB FlexRAM shared by ITCM and DTCM): ITCM = .text.itcm + .ARM.exidx in
#          32 KiB banks, DTCM = .data + .bss; free for the stack = 512 KiB - both;
#   RAM2   (OCRAM, DMAMEM) = .bss.dma; free for malloc = 512 KiB - it.
# Exit status 1 when anything overflows (as teensy_size fails the Arduino build), 2 on bad usage.
set -euo pipefail

ROOT="$(cd "$(dirname "$0")/.." && pwd)"
CORES="${TEENSY_CORES:-}"
SPI_DIR="${TEENSY_SPI:-}"
QENC_DIR="${TEENSY_QUADENCODER:-}"
GEN="${EMTRAJ_GEN:-$ROOT/gen}"
OUT="${TEENSY_BUILD_DIR:-/tmp/emtraj-teensy41-build}"
JOBS="${JOBS:-2}"

usage() {
    sed -n '2,/^set -euo/p' "$0" | sed '$d' | sed 's/^# \{0,1\}//'
    exit 0
}
die() { echo "build_teensy_real_core: $*" >&2; exit 2; }

while [ $# -gt 0 ]; do
    case "$1" in
        --cores) CORES="$2"; shift 2 ;;
        --spi) SPI_DIR="$2"; shift 2 ;;
        --quadencoder) QENC_DIR="$2"; shift 2 ;;
        --gen) GEN="$2"; shift 2 ;;
        --out) OUT="$2"; shift 2 ;;
        --jobs) JOBS="$2"; shift 2 ;;
        -h|--help) usage ;;
        *) die "unknown argument $1 (see --help)" ;;
    esac
done
[ -n "$CORES" ] && [ -n "$SPI_DIR" ] && [ -n "$QENC_DIR" ] \
    || die "give --cores, --spi and --quadencoder (or TEENSY_CORES, TEENSY_SPI, TEENSY_QUADENCODER)"
[ -d "$CORES/teensy4" ] && CORES="$CORES/teensy4"
[ -f "$CORES/imxrt1062_t41.ld" ] || die "$CORES is not PJRC's teensy4 core (no imxrt1062_t41.ld)"
[ -f "$SPI_DIR/SPI.cpp" ] || die "$SPI_DIR has no SPI.cpp"
[ -f "$QENC_DIR/QuadEncoder.cpp" ] || die "$QENC_DIR has no QuadEncoder.cpp"
[ -f "$GEN/emtraj_trajectory.h" ] && [ -f "$GEN/emtraj_params.h" ] \
    || die "$GEN has no generated headers (emtraj gen AXIS --out $GEN)"
case "$JOBS" in ''|*[!0-9]*|0) die "--jobs must be a positive integer" ;; esac
CORES="$(cd "$CORES" && pwd)"; SPI_DIR="$(cd "$SPI_DIR" && pwd)"
QENC_DIR="$(cd "$QENC_DIR" && pwd)"; GEN="$(cd "$GEN" && pwd)"

CC="${ARM_CC:-arm-none-eabi-gcc}"
CXX="${ARM_CXX:-arm-none-eabi-g++}"
AR="${ARM_AR:-arm-none-eabi-ar}"
SIZE="${ARM_SIZE:-arm-none-eabi-size}"
OBJCOPY="${ARM_OBJCOPY:-arm-none-eabi-objcopy}"
command -v "$CC" >/dev/null || die "$CC is not on PATH (Debian: apt-get install gcc-arm-none-eabi libnewlib-arm-none-eabi)"

SKETCH="$ROOT/firmware/teensy41/emtraj_teensy41"
CORE_LIB="$ROOT/firmware/core"
PLAN_LIB="$ROOT/firmware/plan"  # the on-target planner of the sketch's `plan` command
CPU="-mthumb -mcpu=cortex-m7 -mfloat-abi=hard -mfpu=fpv5-d16"
DEFS="-D__IMXRT1062__ -DARDUINO_TEENSY41 -DTEENSYDUINO=159 -DARDUINO=10813 -DF_CPU=600000000"
DEFS="$DEFS -DUSB_SERIAL -DLAYOUT_US_ENGLISH"
COMMON="-g -O2 -Wall -ffunction-sections -fdata-sections -nostdlib -MMD $CPU $DEFS"
CXXONLY="-std=gnu++17 -fno-exceptions -fpermissive -fno-rtti -fno-threadsafe-statics -felide-constructors"
CXXONLY="$CXXONLY -Wno-error=narrowing"
# Our sources: the project's warnings (what platformio.ini's build_src_flags give), as errors in C.
# The precision is whatever firmware/core's headers select; EMTRAJ_EXTRA_CFLAGS adds flags.
OUR_C="-std=c99 -pedantic -Wextra -Wdouble-promotion -Werror ${EMTRAJ_EXTRA_CFLAGS:-}"
OUR_CXX="-Wextra -Wdouble-promotion ${EMTRAJ_EXTRA_CFLAGS:-}"
INC_FW="-I$CORES -I$SPI_DIR -I$QENC_DIR"
INC_OURS="-I$CORE_LIB -I$PLAN_LIB -I$GEN -I$SKETCH"

mkdir -p "$OUT/core" "$OUT/libs" "$OUT/ours"
LOG="$OUT/build.log"
: >"$LOG"

# compile SRC OBJ FLAGS...: one object; the command and its output go to the log, a failure stops.
compile() {
    local src="$1" obj="$2"; shift 2
    local drv="$CC"
    case "$src" in *.cpp|*.ino) drv="$CXX" ;; esac
    case "$src" in *.ino) set -- "$@" -x c++ ;; esac
    case "$src" in *.S) set -- "$@" -x assembler-with-cpp ;; esac
    if ! "$drv" -c "$@" "$src" -o "$obj" >"$obj.log" 2>&1; then
        { echo "== FAILED: $drv -c $* $src"; cat "$obj.log"; } >>"$LOG"
        echo "build_teensy_real_core: compile error in $src:" >&2
        grep -E "error|warning" "$obj.log" | head -20 >&2 || cat "$obj.log" >&2
        return 1
    fi
    if [ -s "$obj.log" ]; then { echo "== $src"; cat "$obj.log"; } >>"$LOG"; fi
}

# run_jobs: compile the queued "src|obj|flags" lines, JOBS at a time.
run_jobs() {
    local fail=0 n=0 line src obj flags
    while IFS='|' read -r src obj flags; do
        # shellcheck disable=SC2086
        compile "$src" "$obj" $flags &
        n=$((n + 1))
        if [ "$n" -ge "$JOBS" ]; then wait -n || fail=1; n=$((n - 1)); fi
    done
    while [ "$n" -gt 0 ]; do wait -n || fail=1; n=$((n - 1)); done
    return $fail
}

# 1. the core (teensy4/*.c, *.cpp, *.S), archived as Arduino does; reused while unchanged
core_srcs=$(cd "$CORES" && ls ./*.c ./*.cpp ./*.S 2>/dev/null | sed 's|^\./||' | sort)
stamp=$( { echo "$CC $CXX $COMMON $CXXONLY"; "$CC" --version | head -1;
           (cd "$CORES" && ls -l --time-style=+%s $core_srcs ./*.h ./*.ld); } | sha256sum | cut -c1-16)
if [ -f "$OUT/core/core.a" ] && [ "$(cat "$OUT/core/stamp" 2>/dev/null)" = "$stamp" ]; then
    echo "core: reused $OUT/core/core.a"
else
    echo "core: compiling $(echo "$core_srcs" | wc -l) files of $CORES"
    rm -f "$OUT/core/"*.o "$OUT/core/core.a"
    for f in $core_srcs; do
        case "$f" in *.cpp) fl="$COMMON $CXXONLY" ;; *) fl="$COMMON" ;; esac
        echo "$CORES/$f|$OUT/core/${f%.*}.o|$fl -I$CORES"
    done | run_jobs || { echo "build_teensy_real_core: the core does not build (see $LOG)" >&2; exit 1; }
    "$AR" rcs "$OUT/core/core.a" "$OUT/core/"*.o
    echo "$stamp" >"$OUT/core/stamp"
fi

# 2. the libraries, 3. firmware/core (library.json: its *.c), 4. the sketch (its .c and the .ino)
rm -f "$OUT/libs/"*.o "$OUT/ours/"*.o
{
    echo "$SPI_DIR/SPI.cpp|$OUT/libs/SPI.o|$COMMON $CXXONLY $INC_FW"
    echo "$QENC_DIR/QuadEncoder.cpp|$OUT/libs/QuadEncoder.o|$COMMON $CXXONLY $INC_FW"
    for f in "$CORE_LIB"/*.c "$SKETCH"/*.c; do
        b=$(basename "$f" .c)
        echo "$f|$OUT/ours/$b.o|$COMMON $OUR_C $INC_OURS"
    done
    # the planner with its own flag (firmware/plan/Makefile): no fused multiply-add
    for f in "$PLAN_LIB"/*.c; do
        echo "$f|$OUT/ours/$(basename "$f" .c).o|$COMMON $OUR_C -ffp-contract=off $INC_OURS"
    done
    for f in "$SKETCH"/*.ino; do
        echo "$f|$OUT/ours/$(basename "$f" .ino).ino.o|$COMMON $CXXONLY $OUR_CXX $INC_FW $INC_OURS"
    done
} | run_jobs || { echo "build_teensy_real_core: the firmware does not build (see $LOG)" >&2; exit 1; }
# warnings located in this repository's files (the framework's headers have their own)
ours_warnings=$(cat "$OUT"/ours/*.log 2>/dev/null | grep "^$ROOT/.*warning:" || true)
warnings=$(printf '%s' "$ours_warnings" | grep -c "warning:" || true)
[ -n "$ours_warnings" ] && printf '%s\n' "$ours_warnings" >&2

# 5. link as Teensyduino does (-O2 build: the link also gets -O2), then the .hex
ELF="$OUT/emtraj_teensy41.elf"
if ! "$CC" -O2 -Wl,--gc-sections,--relax $CPU "-T$CORES/imxrt1062_t41.ld" -o "$ELF" \
        "$OUT"/ours/*.o "$OUT"/libs/*.o "$OUT/core/core.a" -L"$OUT" -lm -lstdc++ >"$OUT/link.log" 2>&1; then
    cat "$OUT/link.log" >&2
    echo "build_teensy_real_core: the link failed" >&2
    exit 1
fi
"$OBJCOPY" -O ihex -R .eeprom "$ELF" "$OUT/emtraj_teensy41.hex"

# 6. the size report
"$SIZE" -A "$ELF" | awk -v gen="$GEN" -v warnings="$warnings" -v elf="$ELF" '
    NF >= 2 && $2 ~ /^[0-9]+$/ { s[$1] = $2 }
    END {
        code = s[".text.code"] + s[".text.itcm"] + s[".ARM.exidx"]
        data = s[".text.progmem"] + s[".data"]
        headers = s[".text.headers"] + s[".text.csf"]
        flash_free = 8126464 - (code + data + headers)
        itcm = s[".text.itcm"] + s[".ARM.exidx"]
        itcm_banks = int((itcm + 32767) / 32768)
        dtcm = s[".data"] + s[".bss"]
        ram1_free = 524288 - itcm_banks * 32768 - dtcm
        ram2 = s[".bss.dma"]
        printf "built %s (generated headers: %s; %d compiler warnings in this repository)\n", elf, gen, warnings
        printf "FLASH: code %d, data %d (of which tables in flash, .text.progmem: %d), headers %d; free %d B\n",
               code, data, s[".text.progmem"], headers, flash_free
        printf "ITCM:  %d B of code in %d x 32 KiB (%d B)\n", itcm, itcm_banks, itcm_banks * 32768
        printf "DTCM:  %d B (.data %d + .bss %d); RAM1 free for the stack %d B\n",
               dtcm, s[".data"], s[".bss"], ram1_free
        printf "RAM2:  %d B (DMAMEM); free for malloc %d B\n", ram2, 524288 - ram2
        bad = 0
        if (flash_free < 0) { print "build_teensy_real_core: FLASH overflows" > "/dev/stderr"; bad = 1 }
        if (ram1_free <= 0) { print "build_teensy_real_core: RAM1 (ITCM + DTCM) overflows" > "/dev/stderr"; bad = 1 }
        if (ram2 > 524288) { print "build_teensy_real_core: RAM2 overflows" > "/dev/stderr"; bad = 1 }
        exit bad
    }'
