"""Time a 50-point sweep (emtraj sweep) and a 6-move cycle (emtraj cycle) on the lab flywheel,
with the C engine and the Python reference, in one run (target: under 0.5 s each with C).

    python3 benchmarks/bench_sweep.py [--repeat N] [--skip-python]

The sweep (examples/lab_flywheel.toml's move) plans 4 profiles at 50 durations and refines the
least-energy duration of both optima; the cycle splits 14 s among 6 moves (5 distinct
displacements) and 3 dwells without regeneration (the lab drive's accounting).  Times are
wall-clock medians over N repeats (the Python reference once: its dissipative planner takes
0.05-1.5 s per plan), with this process's CPU time beside them: on a machine shared with other
work the wall time grows, the CPU time much less, and the target is judged on the CPU time.
"""
from __future__ import annotations

import argparse
import statistics
import time

from pathlib import Path

from emtraj.planners.axisfile import load_axis
from emtraj.axis.config import tomllib
from emtraj.rig.cycle import allocate, cycle_from_dict
from emtraj.planners.duration import sweep

LAB = Path(__file__).resolve().parents[1] / "examples" / "lab_flywheel.toml"
# six moves, three dwells, 14 s, on the lab flywheel's motor, drive and limits
STEPS = [{"to": 230.0}, {"dwell": 0.3}, {"to": 100.0}, {"to": 180.0}, {"dwell": 0.2}, {"to": 40.0},
         {"to": 120.0}, {"to": 0.0}, {"dwell": 0.3}]
CYCLE_TIME = 14.0


def timed(fn, repeat):
    """(median wall time, median CPU time of this process, s; the last result)."""
    wall, cpu, out = [], [], None
    for _ in range(repeat):
        t0, c0 = time.perf_counter(), time.process_time()
        out = fn()
        wall.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
    return (statistics.median(wall), statistics.median(cpu)), out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5, help="repeats of the C runs (median)")
    ap.add_argument("--skip-python", action="store_true", help="time the C engine only")
    args = ap.parse_args()
    lab = load_axis(LAB)
    data = {k: v for k, v in tomllib.loads(LAB.read_text()).items() if k != "move"}
    data["cycle"] = {"start": 0.0, "cycle_time": CYCLE_TIME, "step": STEPS}
    cycle = cycle_from_dict(data)
    engines = [("c", args.repeat)] + ([] if args.skip_python else [("python", 1)])
    print(f"{'wall (CPU) time':<34} {'C engine':>20} {'Python':>20}")
    rows = {}
    for engine, repeat in engines:
        t_sw, sw = timed(lambda: sweep(lab.motor, lab.limits, lab.move.start, lab.move.end, points=50,
                                       engine=engine, tau_a=lab.tau_a), repeat)
        t_cy, al = timed(lambda: allocate(cycle, engine=engine), repeat)
        rows[engine] = (t_sw, sw, t_cy, al)
    def show(t):
        return f"{t[0]:.3f} s ({t[1]:.3f} s)"

    c_sw, c_cy = rows["c"][0][1], rows["c"][2][1]  # CPU: the verdict holds on a busy machine too
    py = (show(rows["python"][0]), show(rows["python"][2])) if "python" in rows else ("-", "-")
    print(f"{'sweep, 50 durations x 4 profiles':<34} {show(rows['c'][0]):>20} {py[0]:>20}")
    print(f"{'cycle, 6 moves, 3 dwells':<34} {show(rows['c'][2]):>20} {py[1]:>20}")
    for engine, (_, sw, _, al) in rows.items():
        least = sw.least["optimal dissipative"]
        print(f"[{engine}] sweep: least Ê {least.duration:.6g} s, {1e3 * least.energy:.4f} mJ; cycle: "
              f"{1e3 * al.total:.4f} mJ in {al.plans} plans, saving {al.saving(al.equal):.2f} % vs equal "
              "durations, "
              f"{al.saving(al.slack):.2f} % vs t_min + equal slack")
    print(f"target: under 0.5 s each with the C engine (CPU time): "
          f"sweep {'met' if c_sw < 0.5 else 'MISSED'}, cycle {'met' if c_cy < 0.5 else 'MISSED'}")


if __name__ == "__main__":
    main()
