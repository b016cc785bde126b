#!/usr/bin/env python3
"""The cost floor of Eq. 48 in CPython, against a 3 ms plan (a script, not a test).

    python3 benchmarks/bench_floor.py [--repeat R]

The Python reference plans with scipy's root finders and bounded scalar minimiser: each evaluation of
Eq. 48's cost is a member, whose two unknowns (t*, c) a root solve (hybr) fits to the end
conditions.  For the paper's two numerical cases this prints, for the paper's own family
(Fig. 4a: the arc, the coast and the braking piece, "arc/brake"; Fig. 4b with the velocity
limit, "cruise/brake"):

- one evaluation of the end conditions (us), and a warm member solve (ms, evaluations);
- the evaluations the bounded scalar minimiser takes over T_b to xatol 1e-6 tf on that
  family's cost, counted from the family's optimum bracket, and the floor they imply:
  that many warm member solves, with no failed solve and no other family;
- what the family costs in the planner (anchors, continuation, infeasible probes), and
  the whole plan (every family).

The floor is the paper's section 4.2 alone, solved with scipy's root finder and bounded
minimiser.  When it is above 3 ms, that budget is out of reach of the method in CPython,
whatever the search does (the reason the engine is in C: firmware/plan).
"""
from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "host"))

import numpy as np  # noqa: E402
from scipy.optimize import minimize_scalar  # noqa: E402

import emtraj.planners.dissipative as dissip  # noqa: E402
from emtraj.planners.dissipative.families import Family, cruise_start  # noqa: E402
from emtraj.planners.dissipative.pieces import DissipSolver  # noqa: E402
from emtraj.planners.dissipative.search import LENGTH_XTOL  # noqa: E402
from emtraj.axis.model import Motor  # noqa: E402
from emtraj.planners.regenerative import plan_regenerative  # noqa: E402
from emtraj.axis.limits import Limits, Move  # noqa: E402

MOTOR = Motor(7.2e-5, 1e-3, 0.0, 5.0, 0.27)  # the paper's numerical axis (Table 1)
TARGET_MS = 3.0  # ms per dissipative plan: the budget this floor is measured against
PAPER_MS = {False: 23.3, True: 47.3}  # the paper's MATLAB means (Table 2)


class Counted(Family):
    """A family that counts the evaluations of its end conditions."""

    evaluations = 0

    def build(self, x, params, want_arcs=True):
        Counted.evaluations += 1
        return super().build(x, params, want_arcs)


def best_of(fn, repeat):
    best = math.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def case(vlim_on: bool, repeat: int):
    tf = 0.185 if vlim_on else 0.20
    limits = Limits(100 * math.pi if vlim_on else math.inf, 1e4, 1.5e6)
    move = Move(0.0, 44.0, tf)
    sol = plan_regenerative(MOTOR, limits, move).meta.solution
    solver = DissipSolver(MOTOR, limits, 44.0, tf)
    ts0 = solver.start_guess(sol)
    # the paper's structure: Fig. 4a (arc, coast, brake) or, with vlim, Fig. 4b (the cruise)
    if vlim_on:
        prefix, guess = "cruise", (cruise_start(solver, ts0), sol.cruise if sol.cruise > 0 else 0.05 * tf)
    else:
        prefix, guess = "arc", (ts0, sol.h)
    starts = [(f * tf,) for f in dissip.ANCHOR_COASTS[:5]]  # the planner's first coast lengths

    # the family as the planner solves it (anchors at coast lengths, then Eq. 48 over T_b)
    def family_run():
        Counted.evaluations = 0
        fam = Counted(solver, prefix, "brake", (tf, tf))
        e, _, x, T_b = fam.minimise(guess, starts)
        return fam, e, x, T_b, Counted.evaluations

    t_family, (fam, e, x, T_b, n_family) = best_of(family_run, repeat)

    # one evaluation, and a warm solve next to the optimum
    fam.by_sigma = False
    n = 2000
    t0 = time.perf_counter()
    for _ in range(n):
        fam.build(x, (T_b,), False)
    t_eval = (time.perf_counter() - t0) / n
    Counted.evaluations = 0
    k = 50
    t0 = time.perf_counter()
    for i in range(k):
        fam.solve_member((T_b * (1.0 + 1e-4 * (i + 1)),), x)
    t_warm, n_warm = (time.perf_counter() - t0) / k, Counted.evaluations / k

    # Brent's evaluations over T_b on the family's own cost, in a bracket of +-10 % about the
    # optimum (every member warm from its neighbour: the best case; over all of (0, tf), as
    # the planner searches, Brent takes more)
    cost = fam.cost_function(guess, {(T_b,): x})
    lo, hi = 0.9 * T_b, min(1.1 * T_b, tf)
    with np.errstate(invalid="ignore"):  # a T_b past the family's end costs inf (no member)
        res = minimize_scalar(lambda t: cost([t]), bounds=(lo, hi), method="bounded",
                              options={"xatol": LENGTH_XTOL * tf})
    floor = res.nfev * t_warm

    t_plan, _ = best_of(lambda: dissip.plan_dissipative(MOTOR, limits, move), repeat)
    return {"case": f"paper case {tf} s, vlim {'on' if vlim_on else 'off'} ({prefix}/brake)", "eval_us": 1e6 * t_eval,
            "warm_ms": 1e3 * t_warm, "warm_n": n_warm, "brent_n": res.nfev, "floor_ms": 1e3 * floor,
            "family_ms": 1e3 * t_family, "family_n": n_family, "members": len(fam.members),
            "plan_ms": 1e3 * t_plan, "paper_ms": PAPER_MS[vlim_on], "energy": e}


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5, help="best of R runs for the family and the plan")
    args = ap.parse_args()
    rows = [case(v, args.repeat) for v in (False, True)]
    print("| case | one evaluation us | warm member solve ms (evaluations) | Brent's evaluations of Eq. 48 "
          "| floor ms | the family in the planner ms (evaluations, members) | whole plan ms "
          "| paper MATLAB ms | target ms |")
    print("|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['case']} | {r['eval_us']:.1f} | {r['warm_ms']:.2f} ({r['warm_n']:.1f}) | {r['brent_n']} "
              f"| {r['floor_ms']:.1f} | {r['family_ms']:.1f} ({r['family_n']}, {r['members']}) "
              f"| {r['plan_ms']:.1f} | {r['paper_ms']} | {TARGET_MS} |")
    print()
    print("floor = Brent's evaluations x one warm member solve: the paper's section 4.2 alone, with no "
          "failed solve and no other family.")


if __name__ == "__main__":
    main()
