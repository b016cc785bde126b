#!/usr/bin/env python3
"""Planning latency of the C engine, the Python reference and the referee, next to the paper's
Table 2 (a script, not a test).

    python3 benchmarks/bench_plan.py [--problems N] [--dissipative M] [--repeat R]
        [--bench-repeat RB] [--bench-repeat-dissipative RD] [--referee K]
        [--c-dissipative D [--c-repeat RC]]

Rows, each with and without the velocity limit:

* the paper's cases (the numerical axis of Table 1, 44 rad: 0.20 s, where the velocity limit is
  inactive, and 0.185 s, where it is active), planned R times on each engine, both ways;
* N seeded bench problems (`emtraj.verify.randomcases.bench_problem(seed)`, seeds 0..N-1), each
  planned RB times in a row on each engine (the C engine first), regenerative, and the first M
  of them RD times dissipative (the Python reference takes 0.05-1 s a plan), grouped by whether
  the velocity limit is active in the plan.  A problem's time is the median of its RB (RD) plans;
  the rows' statistics are over the problems.  Beside them, the median over the problems of
  each problem's first ("cold") plan on that engine: the C engine's first plan of a problem runs
  right after the Python engine planned the previous one, with the caches cold.

Three times per plan:

* the engine's own (`Trajectory.meta.solve_time_s`).  C: the time of `emtraj_plan()` alone,
  taken inside the library with the monotonic clock (the input checks, the solve, the world
  arcs, the profile check and both exact energies; not the ctypes call).  Python: the
  planner's call (the solve and the arcs; no energy);
* the whole `emtraj.planners.plan_move()` call: the engine's time plus the binding (C: one
  ctypes call and the conversion of its result to a Trajectory) or the Python planner's wrapping;
* that call followed by both energies (`Trajectory.energy(True)` and `(False)`).  The C engine
  computes both exact energies inside its own time, the Python reference only when they are
  asked for, so this is the time that compares the same work.

The referee (CasADi + IPOPT, the optional `verify` extra) is timed K times on each paper case.
The ratios are of medians measured in this one run.

With --c-dissipative D, a table first: bench problems 0..D-1 planned dissipative on the C engine
alone (no Python run in between), each problem's fastest of RC plans, by whether the velocity
limit is active in the plan; the whole bench (D = 2000, RC = 6) takes about 10 s.
"""
from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "host"))

import numpy as np  # noqa: E402

from emtraj.errors import EmtrajError  # noqa: E402
from emtraj.axis.model import Motor  # noqa: E402
from emtraj.planners import C_PLANNERS, plan_move  # noqa: E402
from emtraj.motion.profile import MAX_LAMBDA_TF  # noqa: E402
from emtraj.verify.oracle import velocity_limit_active  # noqa: E402
from emtraj.verify.randomcases import bench_problem  # noqa: E402
from emtraj.axis.limits import Limits, Move  # noqa: E402

MOTOR = Motor(7.2e-5, 1e-3, 0.0, 5.0, 0.27)
LIMITS = Limits(100 * math.pi, 1e4, 1.5e6)
# Table 2 of the paper: mean times, MATLAB on a Ryzen 4500U (proposed method, ms; ICLOCS2, s)
PAPER_MS = {("regenerative", False): 1.73, ("regenerative", True): 5.87,
            ("dissipative", False): 23.3, ("dissipative", True): 47.3}
PAPER_ICLOCS_S = {("regenerative", False): 224.6, ("regenerative", True): 1786.6,
                  ("dissipative", False): 34.2, ("dissipative", True): 30.8}
# Targets on this machine: the regenerative optimum's engine median and whole plan() call, the
# dissipative optimum's engine median and p99, and the C against the Python engine and the referee
TARGET_ENGINE_S = 20e-6
TARGET_CALL_S = 100e-6
TARGET_DISSIP_MEDIAN_S = 1e-3
TARGET_DISSIP_P99_S = 10e-3
TARGET_OVER_PYTHON = 50.0
TARGET_OVER_REFEREE = 500.0


def timed_plan(motor, limits, move, planner, engine):
    """(trajectory, engine time, whole-call time, call and both energies time), s."""
    t0 = time.perf_counter()
    tr = plan_move(motor, limits, move, planner, engine)
    t1 = time.perf_counter()
    tr.energy(True), tr.energy(False)
    return tr, tr.meta.solve_time_s, t1 - t0, time.perf_counter() - t0


def timed_plans(motor, limits, move, planner, engine, repeat):
    """(engine times, whole-call times, with-energies times) of `repeat` plans, s."""
    out = [timed_plan(motor, limits, move, planner, engine)[1:] for _ in range(repeat)]
    return tuple(np.array(x) for x in zip(*out))


def timed_repeats(motor, limits, move, planner, engine, repeat):
    """(the first plan's trajectory, the medians of `repeat` plans' three times, the first plan's
    three times), s."""
    runs = [timed_plan(motor, limits, move, planner, engine) for _ in range(max(1, repeat))]
    medians = tuple(float(np.median([r[i] for r in runs])) for i in (1, 2, 3))
    return runs[0][0], medians, runs[0][1:]


def stats(x):
    return (float(np.median(x)), float(np.percentile(x, 99)), float(np.max(x))) if len(x) else None


def fmt(x):
    if x is None:
        return ""
    return f"{1e6 * x:.1f} us" if x < 1e-3 else f"{1e3 * x:.2f} ms" if x < 1.0 else f"{x:.2f} s"


def ratio(a, b):
    return f"{a / b:,.0f}x" if a and b else ""


def c_dissipative_table(n, repeat):
    """The C engine's own time of the dissipative optimum on bench problems 0..n-1, the fastest of
    `repeat` plans each (the C engine alone, so no other engine's run evicts its caches), by whether
    the velocity limit is active in the plan; printed as a table before the main rows."""
    groups = {False: [], True: []}
    for seed in range(n):
        p = bench_problem(seed)
        if p.motor.coefficients.lam * p.move.duration > MAX_LAMBDA_TF:
            continue
        best, tr = math.inf, None
        for _ in range(repeat):
            try:
                tr = plan_move(p.motor, p.limits, p.move, "dissipative", "c")
            except EmtrajError:
                tr = None
                break
            best = min(best, tr.meta.solve_time_s)
        if tr is None:
            continue
        groups[velocity_limit_active(tr)].append(best)
    results = {vl: (len(ts), stats(np.array(ts))) for vl, ts in groups.items() if ts}
    print(f"| bench problems 0..{n - 1}, dissipative, C engine alone (fastest of {repeat}) | n | median | p99 | max |")
    print("|---|---:|---:|---:|---:|")
    for vl, (count, (med, p99, mx)) in sorted(results.items()):
        print(f"| velocity limit {'active' if vl else 'inactive'} | {count:,} | {fmt(med)} | {fmt(p99)} | {fmt(mx)} |")
    print()
    for vl, (_, (med, p99, _)) in sorted(results.items()):
        ok = med <= TARGET_DISSIP_MEDIAN_S and p99 <= TARGET_DISSIP_P99_S
        print(f"dissipative, bench problems 0..{n - 1} on the C engine alone, vlim {'on' if vl else 'off'}: "
              f"engine median {fmt(med)} (target <= {fmt(TARGET_DISSIP_MEDIAN_S)}), p99 {fmt(p99)} "
              f"(<= {fmt(TARGET_DISSIP_P99_S)}): {'targets met' if ok else 'TARGET MISSED'}")
    print()


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--problems", type=int, default=1000)
    ap.add_argument("--dissipative", type=int, default=100, metavar="M",
                    help="bench problems also planned dissipative on both engines (default 100)")
    ap.add_argument("--repeat", type=int, default=200, help="plans of each paper case (default 200)")
    ap.add_argument("--bench-repeat", type=int, default=5, metavar="RB",
                    help="plans of each bench problem in a row on each engine, regenerative; its time is "
                         "their median (default 5)")
    ap.add_argument("--bench-repeat-dissipative", type=int, default=1, metavar="RD",
                    help="the same for the dissipative plans (default 1)")
    ap.add_argument("--referee", type=int, default=2)
    ap.add_argument("--c-dissipative", type=int, default=0, metavar="D",
                    help="also plan bench problems 0..D-1 dissipative on the C engine alone, the fastest of "
                         "--c-repeat plans each, by whether the velocity limit is active (default 0: off)")
    ap.add_argument("--c-repeat", type=int, default=6, metavar="RC",
                    help="plans of each problem for --c-dissipative (default 6)")
    args = ap.parse_args()
    if args.c_dissipative > 0:
        c_dissipative_table(args.c_dissipative, args.c_repeat)
    # (name, planner, vlim, engine, n, engine stats, call stats, with-energies stats, first-call engine median)
    rows = []
    referee = {}
    for planner in ("regenerative", "dissipative"):
        for vlim, tf in ((False, 0.20), (True, 0.185)):
            mv = Move(0.0, 44.0, tf)
            for engine in ("c", "python"):
                if engine == "c" and planner not in C_PLANNERS:
                    continue
                rep = args.repeat if planner == "regenerative" else max(3, args.repeat // (10 if engine == "c" else 40))
                plan_move(MOTOR, LIMITS, mv, planner, engine)  # warm-up (imports, buffers)
                e, c, w = timed_plans(MOTOR, LIMITS, mv, planner, engine, rep)
                rows.append(("paper case", planner, vlim, engine, len(e), stats(e), stats(c), stats(w), None))
            if args.referee:
                try:
                    from emtraj.verify.referee import solve_referee
                    ts = [solve_referee(MOTOR, LIMITS, mv, planner == "regenerative").solve_time_s
                          for _ in range(args.referee)]
                    referee[(planner, vlim)] = float(np.median(ts))
                except EmtrajError as exc:  # casadi missing
                    print(f"referee skipped: {exc}", file=sys.stderr)
                    args.referee = 0
    # (planner, vlim, engine) -> (engine, call and with-energies times: each problem's median; the
    # engine time of each problem's first plan)
    times = {}
    for seed in range(args.problems):
        p = bench_problem(seed)
        if p.motor.coefficients.lam * p.move.duration > MAX_LAMBDA_TF:
            continue
        for planner in ("regenerative", "dissipative") if seed < args.dissipative else ("regenerative",):
            vl = None
            for engine in ("c", "python"):
                if engine == "c" and planner not in C_PLANNERS:
                    continue
                rep = args.bench_repeat if planner == "regenerative" else args.bench_repeat_dissipative
                tr, medians, first = timed_repeats(p.motor, p.limits, p.move, planner, engine, rep)
                if vl is None:
                    vl = velocity_limit_active(tr)
                for acc, t in zip(times.setdefault((planner, vl, engine), ([], [], [], [])), (*medians, first[0])):
                    acc.append(t)
    for (planner, vl, engine), ts in sorted(times.items()):
        n = args.problems if planner == "regenerative" else min(args.dissipative, args.problems)
        rows.append((f"bench problems 0..{n - 1}", planner, vl, engine, len(ts[0]),
                     *(stats(np.array(t)) for t in ts[:3]), float(np.median(ts[3]))))

    print("| problems | planner | vlim active | engine | n | engine median | p99 | max | plan() median | p99 "
          "| max | with energies median | p99 | max | paper (MATLAB) | referee | paper ICLOCS2 "
          "| engine median, first plan |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for name, planner, vl, engine, n, es, cs, ws, cold in rows:
        key = (planner, vl)
        ref = referee.get(key) if name == "paper case" else None
        print(f"| {name} | {planner} | {'yes' if vl else 'no'} | {engine} | {n} | {fmt(es[0])} | {fmt(es[1])} | "
              f"{fmt(es[2])} | {fmt(cs[0])} | {fmt(cs[1])} | {fmt(cs[2])} | {fmt(ws[0])} | {fmt(ws[1])} | "
              f"{fmt(ws[2])} | {PAPER_MS[key]:g} ms | {fmt(ref)} | "
              f"{PAPER_ICLOCS_S[key]:g} s | {fmt(cold)} |")
    print()
    print("| problems | planner | vlim active | C engine median | C plan() median | Python / C (engine) | "
          "Python / C (plan()) | Python / C (with energies) | referee / C | paper / C | "
          "Python / C (engine, first plan) |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    verdicts = []
    by = {(r[0], r[1], r[2], r[3]): r for r in rows}
    for (name, planner, vl, engine), r in by.items():
        if engine != "c":
            continue
        py = by.get((name, planner, vl, "python"))
        ce, cc = r[5][0], r[6][0]
        ref = referee.get((planner, vl)) if name == "paper case" else None
        print(f"| {name} | {planner} | {'yes' if vl else 'no'} | {fmt(ce)} | {fmt(cc)} | "
              f"{ratio(py[5][0], ce) if py else ''} | {ratio(py[6][0], cc) if py else ''} | "
              f"{ratio(py[7][0], r[7][0]) if py else ''} | {ratio(ref, ce)} | "
              f"{ratio(PAPER_MS[(planner, vl)] * 1e-3, ce)} | "
              f"{ratio(py[8], r[8]) if py and r[8] is not None else ''} |")
        verdicts.append((planner, f"{name}, vlim {'on' if vl else 'off'}", r[5], cc, py[5][0] / ce if py else None,
                         py[7][0] / r[7][0] if py else None, ref / ce if ref else None))
    print()
    for planner, name, es, cc, over_py, over_py_e, over_ref in verdicts:
        ce = es[0]
        if planner == "regenerative":
            ok = [ce <= TARGET_ENGINE_S, cc <= TARGET_CALL_S]
            txt = (f"{planner}, {name}: engine median {fmt(ce)} (target <= {fmt(TARGET_ENGINE_S)}), plan() "
                   f"{fmt(cc)} (<= {fmt(TARGET_CALL_S)})")
        else:
            ok = [ce <= TARGET_DISSIP_MEDIAN_S, es[1] <= TARGET_DISSIP_P99_S]
            txt = (f"{planner}, {name}: engine median {fmt(ce)} (target <= {fmt(TARGET_DISSIP_MEDIAN_S)}), p99 "
                   f"{fmt(es[1])} (<= {fmt(TARGET_DISSIP_P99_S)})")
        if over_py is not None:
            ok.append(over_py >= TARGET_OVER_PYTHON)
            txt += (f", {over_py:,.0f}x Python's engine time (>= {TARGET_OVER_PYTHON:g}x; {over_py_e:,.0f}x with "
                    f"both energies)")
        if over_ref is not None:
            ok.append(over_ref >= TARGET_OVER_REFEREE)
            txt += f", {over_ref:,.0f}x the referee (>= {TARGET_OVER_REFEREE:g}x)"
        print(txt + (": targets met" if all(ok) else ": TARGET MISSED"))


if __name__ == "__main__":
    main()
