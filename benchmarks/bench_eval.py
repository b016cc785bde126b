#!/usr/bin/env python3
"""Benchmark of the C trajectory evaluator: native ns per call, Cortex-M7 sizes.

    python3 benchmarks/bench_eval.py [AXIS.toml] [--json] [--calls N]

For the axis (default examples/lab_flywheel.toml) this renders the generated
headers in coeffs and lut mode, builds firmware/core natively with -O2 in
double and float (`make -C firmware lib`, the library of the tests), and times
emtraj_traj_eval() in C (tests/emtraj_traj_ctypes.c: a loop over
precomputed times, so ctypes is outside the timing) for random times in
[0, tf] and for consecutive 1 kHz ticks; the figure is the median of 5 runs.
It then cross-compiles for the Teensy 4.1's Cortex-M7 (`make -C firmware arm`,
arm-none-eabi-gcc -mcpu=cortex-m7 -mfpu=fpv5-d16 -mfloat-abi=hard -O2) and
reports arm-none-eabi-size of the evaluator's object and of a minimal linked
program with and without it (the difference is the evaluator, the table and
the libm functions it pulls in), and the table's own size from the symbol table.
Targets: <= 100 ns per call natively; <= 16 KB of flash for core in coeffs mode.
"""
from __future__ import annotations

import argparse
import ctypes
import json
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path
from statistics import median

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
FIRMWARE = ROOT / "firmware"
sys.path.insert(0, str(ROOT / "host"))

from emtraj import codegen  # noqa: E402
from emtraj.planners.axisfile import load_axis  # noqa: E402

NS_TARGET = 100.0
FLASH_TARGET = 16 * 1024


def make(*args, **variables) -> str:
    cmd = ["make", "-s", "-C", str(FIRMWARE), *args] + [f"{k}={v}" for k, v in variables.items()]
    res = subprocess.run(cmd, capture_output=True, text=True)
    if res.returncode != 0:
        raise SystemExit(f"{' '.join(cmd)} failed:\n{res.stdout}{res.stderr}")
    return res.stdout


def bench_lib(lib_path: Path, times: np.ndarray, calls: int) -> float:
    lib = ctypes.CDLL(str(lib_path))
    dp = np.ctypeslib.ndpointer(dtype=np.float64, flags="C_CONTIGUOUS")
    lib.emtraj_test_bench.argtypes = [dp, ctypes.c_size_t, ctypes.c_size_t]
    lib.emtraj_test_bench.restype = ctypes.c_double
    t = np.ascontiguousarray(times, dtype=np.float64)
    reps = max(1, calls // len(t))
    lib.emtraj_test_bench(t, len(t), max(1, reps // 10))  # warm up
    return median(lib.emtraj_test_bench(t, len(t), reps) for _ in range(5))


def arm_sizes(gen: Path, build: Path) -> dict:
    out = make("arm", GEN=gen, BUILD=build)
    sizes = {}
    for line in out.splitlines():
        f = line.split()
        if len(f) == 6 and f[0].isdigit():
            sizes[Path(f[5]).name] = {"text": int(f[0]), "data": int(f[1]), "bss": int(f[2])}
    table = 0
    nm = shutil.which("arm-none-eabi-nm")
    if nm:
        res = subprocess.run([nm, "-S", str(build / "arm" / "traj_float.elf")], capture_output=True, text=True)
        for line in res.stdout.splitlines():
            f = line.split()
            if len(f) == 4 and f[3].startswith("emtraj_trajectory"):
                table += int(f[1], 16)
    sizes["table_float_bytes"] = table
    return sizes


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("axis", nargs="?", default=str(ROOT / "examples" / "lab_flywheel.toml"))
    ap.add_argument("--json", action="store_true", help="print one JSON object")
    ap.add_argument("--calls", type=int, default=2_000_000, help="calls per timing run")
    args = ap.parse_args(argv)
    axis = load_axis(args.axis)
    traj, note = codegen.plan_for_gen(axis)
    period = axis.sections["controller"]["period"]
    rng = np.random.default_rng(0)
    rand_t = rng.uniform(0.0, traj.duration, 4096)
    ticks = np.arange(0.0, traj.duration, period)
    result = {"axis": str(args.axis), "planner": traj.planner, "structure": traj.structure,
              "note": note, "native_ns_per_call": {}, "arm": {}}
    have_arm = shutil.which("arm-none-eabi-gcc") is not None
    with tempfile.TemporaryDirectory(prefix="emtraj_bench_") as tmp:
        tmp = Path(tmp)
        for mode in ("coeffs", "lut"):
            gen = tmp / mode / "gen"
            codegen.write(gen, codegen.render(axis, traj, mode, note=note))
            for prec in ("double", "float"):
                lib = tmp / mode / f"lib_{prec}.so"
                make("lib", PREC=prec, GEN=gen, LIB=lib, BUILD=tmp / "build", OPT="-O2")
                result["native_ns_per_call"][f"{mode}/{prec}"] = {
                    "random_t": bench_lib(lib, rand_t, args.calls),
                    "ticks_1kHz": bench_lib(lib, ticks, args.calls)}
            if have_arm:
                result["arm"][mode] = arm_sizes(gen, tmp / f"arm_{mode}")
    ns = result["native_ns_per_call"]
    worst = max(v for d in ns.values() for v in d.values())
    checks = {"ns_per_call <= 100": worst <= NS_TARGET}
    if have_arm:
        c = result["arm"]["coeffs"]
        core = c["emtraj_traj_float.o"]
        linked = (c["traj_float.elf"]["text"] + c["traj_float.elf"]["data"]
                  - c["baseline_float.elf"]["text"] - c["baseline_float.elf"]["data"])
        result["arm"]["coeffs_flash_core_table_libm_float"] = linked
        checks["core coeffs flash <= 16 KB"] = core["text"] + core["data"] <= FLASH_TARGET and linked <= FLASH_TARGET
    result["targets_met"] = checks
    if args.json:
        print(json.dumps(result, indent=2))
        return 0 if all(checks.values()) else 1
    print(f"{args.axis}: {traj.planner}, {len(traj.arcs)} arcs ({' '.join(traj.structure)})"
          + (f"\n  note: {note}" if note else ""))
    print("native emtraj_traj_eval, ns per call (median of 5; gcc -O2, this host):")
    for key, d in ns.items():
        print(f"  {key:14s} random t {d['random_t']:6.1f}   1 kHz ticks {d['ticks_1kHz']:6.1f}")
    if have_arm:
        print("Cortex-M7 (arm-none-eabi-gcc -mcpu=cortex-m7 -mfpu=fpv5-d16 -mfloat-abi=hard -O2), bytes:")
        for mode in ("coeffs", "lut"):
            s = result["arm"][mode]
            for name in ("emtraj_traj_float.o", "emtraj_traj_double.o"):
                v = s[name]
                print(f"  {mode:6s} {name:22s} .text {v['text']:6d} .data {v['data']:4d} .bss {v['bss']:4d}")
            for prec in ("float", "double"):
                a, b = s[f"traj_{prec}.elf"], s[f"baseline_{prec}.elf"]
                print(f"  {mode:6s} linked {prec:6s} core + table + libm: .text {a['text'] - b['text']:6d} "
                      f".data {a['data'] - b['data']:4d} .bss {a['bss'] - b['bss']:4d}")
            print(f"  {mode:6s} table (float): {s['table_float_bytes']} bytes")
    else:
        print("arm-none-eabi-gcc not found: no Cortex-M7 sizes (apt-get install gcc-arm-none-eabi libnewlib-arm-none-eabi)")
    for k, ok in checks.items():
        print(f"target {k}: {'met' if ok else 'NOT MET'}")
    return 0 if all(checks.values()) else 1


if __name__ == "__main__":
    sys.exit(main())
