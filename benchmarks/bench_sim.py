#!/usr/bin/env python3
"""Firmware benchmarks: controller tick cost natively, simulation speed, Cortex-M7 size of core.

    python3 benchmarks/bench_sim.py [--ticks N] [--runs N] [--json]

1. ns per controller tick, native gcc -O2, float (the Teensy's precision) and double:
   `emtraj_ctrl_step` alone (references precomputed), and a whole tick with the trajectory
   evaluation (`emtraj_traj_eval` on the committed gen/, the lab axis) in front of it.
2. Simulated seconds per wall second of the native closed loop (`emtraj_sim`, 10 exact plant
   sub-steps and 10 meter samples per tick, no log), through emtraj.rig.sim's build.
3. Cortex-M7 (arm-none-eabi-gcc -mcpu=cortex-m7 -mfpu=fpv5-d16 -mfloat-abi=hard -O2
   -DEMTRAJ_FLOAT) .text/.data/.bss of each core object, and of the generated lab table.

    python3 benchmarks/bench_sim.py --periods [AXIS.toml]

instead measures what chose the period rule (emtraj.rig.control.PERIOD_RATIO, docs/method.md, "Fast
axes"): the axis' optimum (default examples/servo_400w.toml) in the closed loop at control
periods tau_m / r, with La = 0 and with the axis' [plant] inductance, measurement noise off (it
changes the figures by 0.01 %), one run each: the measured E and E-hat against the plan, in %.
About a minute on 2 cores.
"""
from __future__ import annotations

import argparse
import json
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "host"))

CORE = ROOT / "firmware" / "core"
GEN = ROOT / "gen"

BENCH_C = r"""
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
#include "emtraj_params.h"
#include "emtraj_trajectory.h"
#include "emtraj_ctrl_params.h"
#include "emtraj_traj.h"

static double now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

#define NREF 2300
int main(int argc, char **argv)
{
    long n = argc > 1 ? atol(argv[1]) : 10000000L, k;
    static emtraj_ref_t refs[NREF];
    emtraj_ctrl_config_t cfg;
    emtraj_ctrl_t c;
    volatile emtraj_real sink = 0;
    double t0, t_step, t_tick;
    emtraj_ctrl_config_from_params(&cfg);
    cfg.following_error_limit = EMTRAJ_R(1e9);
    cfg.max_encoder_step = EMTRAJ_R(1e9);
    for (k = 0; k < NREF; k++)
        emtraj_traj_eval(&emtraj_trajectory, (emtraj_real)k * EMTRAJ_R(1e-3), &refs[k]);
    emtraj_ctrl_init(&c, &cfg);
    emtraj_ctrl_arm(&c, EMTRAJ_R(1e9));
    emtraj_ctrl_start(&c);
    t0 = now();
    for (k = 0; k < n; k++) {
        const emtraj_ref_t *r = &refs[k % NREF];
        sink += emtraj_ctrl_step(&c, r, r->pos + (emtraj_real)(k & 7) * EMTRAJ_R(1e-3));
    }
    t_step = now() - t0;
    emtraj_ctrl_reset(&c);
    emtraj_ctrl_arm(&c, EMTRAJ_R(1e9));
    emtraj_ctrl_start(&c);
    t0 = now();
    for (k = 0; k < n; k++) {
        emtraj_ref_t r;
        emtraj_traj_eval(&emtraj_trajectory, (emtraj_real)(k % NREF) * EMTRAJ_R(1e-3), &r);
        sink += emtraj_ctrl_step(&c, &r, r.pos + (emtraj_real)(k & 7) * EMTRAJ_R(1e-3));
    }
    t_tick = now() - t0;
    printf("%.6g %.6g %d\n", 1e9 * t_step / (double)n, 1e9 * t_tick / (double)n, (int)emtraj_ctrl_state(&c));
    return sink == 12345.0f;
}
"""


def tick_cost(ticks: int) -> dict:
    out = {}
    with tempfile.TemporaryDirectory() as d:
        src = Path(d) / "bench.c"
        src.write_text(BENCH_C)
        for prec, flags in (("float", ["-DEMTRAJ_FLOAT"]), ("double", [])):
            exe = Path(d) / f"bench_{prec}"
            subprocess.run(["gcc", "-std=c99", "-O2", "-Wall", "-Wextra", *flags, f"-I{CORE}", f"-I{GEN}", "-o",
                            str(exe), str(src), str(CORE / "emtraj_ctrl.c"), str(CORE / "emtraj_traj.c"), "-lm"],
                           check=True)
            res = subprocess.run([str(exe), str(ticks)], capture_output=True, text=True, check=True).stdout.split()
            out[prec] = {"ctrl_step_ns": float(res[0]), "tick_with_eval_ns": float(res[1])}
    return out


def sim_speed(runs: int) -> dict:
    from emtraj.planners.axisfile import load_axis
    from emtraj.rig.control import controller_settings, plant_settings
    from emtraj.planners import plan
    from emtraj.rig.sim import build_simulator, generate, run_simulator, sim_arguments
    axis = load_axis(ROOT / "examples" / "lab_flywheel.toml")
    traj = plan(axis, regenerative=True)
    with tempfile.TemporaryDirectory() as d:
        generate(axis, traj, d)
        exe = build_simulator(d, "float", cache_dir=Path(d) / "cache")
        args = sim_arguments(controller_settings(axis), plant_settings(axis), hold=0.1)
        t0 = time.perf_counter()
        rows = run_simulator(exe, args, runs, 1)
        wall = time.perf_counter() - t0
    simulated = runs * (traj.duration + 0.1)
    return {"runs": runs, "simulated_s": simulated, "wall_s": wall, "sim_s_per_wall_s": simulated / wall,
            "ticks_per_run": rows[0]["ticks"]}


PERIOD_RATIOS = (0.125, 0.25, 0.5, 1.0, 2.0, 4.0, 8.0)  # T = tau_m / r


def period_sweep(axis_path: Path, ratios=PERIOD_RATIOS) -> dict:
    """Measured E and E-hat against the plan (%) at T = tau_m / r, La = 0 and the axis' La."""
    import copy
    from emtraj.planners.axisfile import load_axis
    from emtraj.rig.control import plant_constants
    from emtraj.planners import plan
    from emtraj.rig.sim import simulate
    axis = load_axis(axis_path)
    _, tau = plant_constants(axis.motor)
    traj = plan(axis)
    inductances = (0.0, axis.section("plant")["inductance"])
    rows = []
    with tempfile.TemporaryDirectory() as d:
        for r in ratios:
            row = {"ratio": r, "period_s": tau / r}
            for la in inductances:
                ax = copy.deepcopy(axis)
                ax.section("controller")["period"] = tau / r
                pl = ax.section("plant")
                pl["inductance"], pl["voltage_noise"], pl["current_noise"] = la, 0.0, 0.0
                rep = simulate(ax, runs=1, plot=False, traj=traj, cache_dir=Path(d))
                row[f"La={la:g}"] = {"E_pct": rep["error_pct"]["energy_regen"],
                                     "Ehat_pct": rep["error_pct"]["energy_no_regen"], "faults": len(rep["faults"])}
            rows.append(row)
    return {"axis": str(axis_path), "tau_m_s": tau, "inductances_H": inductances, "rows": rows}


def arm_sizes() -> dict:
    if shutil.which("arm-none-eabi-gcc") is None:
        return {"skipped": "arm-none-eabi-gcc is not installed"}
    flags = ["-mcpu=cortex-m7", "-mfpu=fpv5-d16", "-mfloat-abi=hard", "-mthumb", "-O2", "-Wall", "-Wextra", "-Werror",
             "-Wdouble-promotion", "-DEMTRAJ_FLOAT", "-std=c99", f"-I{CORE}", f"-I{GEN}",
             f"-I{ROOT / 'firmware' / 'plan'}"]  # core/emtraj_move.c includes the planner's header
    out = {}
    with tempfile.TemporaryDirectory() as d:
        objs = []
        srcs = sorted(CORE.glob("*.c")) + [ROOT / "firmware" / "teensy41" / "emtraj_teensy41" / "emtraj_glue.c"]
        for src in srcs:
            obj = Path(d) / (src.stem + ".o")
            subprocess.run(["arm-none-eabi-gcc", *flags, "-c", str(src), "-o", str(obj)], check=True)
            objs.append(obj)
        text = subprocess.run(["arm-none-eabi-size", *map(str, objs)], capture_output=True, text=True,
                              check=True).stdout
    for line in text.splitlines()[1:]:
        f = line.split()
        out[Path(f[5]).stem] = {"text": int(f[0]), "data": int(f[1]), "bss": int(f[2])}
    out["core_total_text"] = sum(v["text"] for k, v in out.items() if k != "emtraj_glue")
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--ticks", type=int, default=10_000_000)
    ap.add_argument("--runs", type=int, default=100)
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--periods", nargs="?", const=str(ROOT / "examples" / "servo_400w.toml"), default=None,
                    metavar="AXIS", help="measure E and E-hat against the control period instead (module doc)")
    a = ap.parse_args(argv)
    if a.periods is not None:
        res = period_sweep(Path(a.periods))
        if a.json:
            print(json.dumps(res, indent=2))
            return 0
        print(f"{res['axis']}: tau_m = I Ra/(kt^2 + Ra F) = {1e3 * res['tau_m_s']:.4g} ms; measured against the "
              "plan, noise off")
        head = "".join(f" | La {1e3 * la:g} mH: E, E-hat (%)" for la in res["inductances_H"])
        print(f"T = tau_m / r | T (us){head}")
        for row in res["rows"]:
            cells = "".join(f" | {c['E_pct']:+.2f}, {c['Ehat_pct']:+.2f}{' FAULT' if c['faults'] else ''}"
                            for k, c in row.items() if k.startswith("La="))
            print(f"r = {row['ratio']:<9g} | {1e6 * row['period_s']:7.2f}{cells}")
        return 0
    res = {"tick": tick_cost(a.ticks), "sim": sim_speed(a.runs), "cortex_m7": arm_sizes()}
    if a.json:
        print(json.dumps(res, indent=2))
        return 0
    for prec, r in res["tick"].items():
        print(f"native tick ({prec:6s}): emtraj_ctrl_step {r['ctrl_step_ns']:6.1f} ns, "
              f"with emtraj_traj_eval {r['tick_with_eval_ns']:6.1f} ns")
    s = res["sim"]
    print(f"closed-loop simulation: {s['runs']} runs x {s['simulated_s'] / s['runs']:.2f} s in {s['wall_s']:.3f} s "
          f"wall = {s['sim_s_per_wall_s']:.0f} simulated s per wall s")
    m = res["cortex_m7"]
    if "skipped" in m:
        print(f"Cortex-M7 sizes: {m['skipped']}")
    else:
        for k, v in m.items():
            if k != "core_total_text":
                print(f"Cortex-M7 {k + '.o':20s} text {v['text']:6d}  data {v['data']:4d}  bss {v['bss']:4d}")
        print(f"Cortex-M7 core total text {m['core_total_text']} bytes (emtraj_glue.o: the generated lab table + glue)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
