"""Time a 50-point sweep (emtraj sweep) and a 6-move cycle (emtraj cycle) on the lab flywheel,
with the C engine and the Python reference, in one run (target: under 0.5 s each with C).

    python3 benchmarks/bench_sweep.py [--repeat N] [--skip-python]

The sweep plans 4 profiles at 50 durations and refines the least-energy duration of both
optima; the cycle splits 14 s among 6 moves (5 distinct displacements) and 3 dwells without
regeneration (the lab drive's accounting).  Times are wall-clock medians over N repeats (the
Python reference once: its dissipative planner takes 0.05-1.5 s per plan).
"""
from __future__ import annotations

import argparse
import statistics
import time

from emtraj.cycle import allocate, cycle_from_dict
from emtraj.duration import sweep
from emtraj.model import Motor
from emtraj.trajectory import Limits

LAB_MOTOR = Motor(2.08e-6, 3.37e-7, 7.03e-5, 53.9, 5.18e-2)  # the lab flywheel (examples/lab_flywheel.toml)
LAB_LIMITS = Limits(130.0, 350.0, 8000.0)
AXIS = {"motor": {"inertia": 2.08e-6, "viscous_friction": 3.37e-7, "constant_torque": 7.03e-5,
                  "resistance": 53.9, "torque_constant": 5.18e-2},
        "drive": {"regenerative": False},
        "limits": {"velocity": 130.0, "acceleration": 350.0, "jerk": 8000.0}}
# six moves, three dwells, 14 s
STEPS = [{"to": 230.0}, {"dwell": 0.3}, {"to": 100.0}, {"to": 180.0}, {"dwell": 0.2}, {"to": 40.0},
         {"to": 120.0}, {"to": 0.0}, {"dwell": 0.3}]
CYCLE_TIME = 14.0


def timed(fn, repeat):
    times, out = [], None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5, help="repeats of the C runs (median)")
    ap.add_argument("--skip-python", action="store_true", help="time the C engine only")
    args = ap.parse_args()
    data = dict(AXIS, cycle={"start": 0.0, "cycle_time": CYCLE_TIME, "step": STEPS})
    cycle = cycle_from_dict(data)
    engines = [("c", args.repeat)] + ([] if args.skip_python else [("python", 1)])
    print(f"{'':<34} {'C engine':>12} {'Python':>12}")
    rows = {}
    for engine, repeat in engines:
        t_sw, sw = timed(lambda: sweep(LAB_MOTOR, LAB_LIMITS, 0.0, 230.0, points=50, engine=engine), repeat)
        t_cy, al = timed(lambda: allocate(cycle, engine=engine), repeat)
        rows[engine] = (t_sw, sw, t_cy, al)
    c_sw, c_cy = rows["c"][0], rows["c"][2]
    p_sw = rows["python"][0] if "python" in rows else float("nan")
    p_cy = rows["python"][2] if "python" in rows else float("nan")
    print(f"{'sweep, 50 durations x 4 profiles':<34} {c_sw:10.3f} s {p_sw:10.3f} s")
    print(f"{'cycle, 6 moves, 3 dwells':<34} {c_cy:10.3f} s {p_cy:10.3f} s")
    for engine, (_, sw, _, al) in rows.items():
        least = sw.least["optimal dissipative"]
        print(f"[{engine}] sweep: least Ê {least.duration:.6g} s, {1e3 * least.energy:.4f} mJ; cycle: "
              f"{1e3 * al.total:.4f} mJ in {al.plans} plans, saving {al.saving(al.equal):.2f} % vs equal durations, "
              f"{al.saving(al.slack):.2f} % vs t_min + equal slack")
    print(f"target: under 0.5 s each with the C engine: sweep {'met' if c_sw < 0.5 else 'MISSED'}, "
          f"cycle {'met' if c_cy < 0.5 else 'MISSED'}")


if __name__ == "__main__":
    main()
