#!/usr/bin/env python3
"""Planning latency per planner case, next to the paper's Table 2 (a script, not a test).

    python3 benchmarks/bench_plan.py [--problems N] [--repeat R] [--referee K]

Regenerative rows: the two cases of Table 2 (paper's numerical axis, 44 rad,
0.20 s without and 0.185 s with the velocity limit), each planned R times,
plus N seeded random problems grouped by the case the planner chose.
Dissipative rows: the same two paper cases.  The referee (CasADi + IPOPT,
optional extra) is timed K times on each paper case.
"""
from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "host"))

import numpy as np  # noqa: E402

from emtraj.dissip import plan_dissipative  # noqa: E402
from emtraj.model import Motor  # noqa: E402
from emtraj.profile import MAX_LAMBDA_TF  # noqa: E402
from emtraj.randomcases import random_problem  # noqa: E402
from emtraj.regen import plan_regenerative  # noqa: E402
from emtraj.trajectory import Limits, Move  # noqa: E402

MOTOR = Motor(7.2e-5, 1e-3, 0.0, 5.0, 0.27)
LIMITS = Limits(100 * math.pi, 1e4, 1.5e6)
PAPER_MS = {("regen", False): 1.73, ("regen", True): 5.87, ("dissip", False): 23.3, ("dissip", True): 47.3}
PAPER_ICLOCS_S = {("regen", False): 224.6, ("regen", True): 1786.6, ("dissip", False): 34.2, ("dissip", True): 30.8}


def timed(fn, repeat):
    out = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        out.append(time.perf_counter() - t0)
    return np.array(out)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--problems", type=int, default=1000)
    ap.add_argument("--repeat", type=int, default=200)
    ap.add_argument("--referee", type=int, default=2)
    args = ap.parse_args()
    rows = []
    for planner, fn, rep in (("regen", plan_regenerative, args.repeat),
                             ("dissip", plan_dissipative, max(3, args.repeat // 40))):
        for vlim, tf in ((False, 0.20), (True, 0.185)):
            mv = Move(0.0, 44.0, tf)
            t = timed(lambda: fn(MOTOR, LIMITS, mv), rep)
            ref = None
            if args.referee:
                try:
                    from emtraj.referee import solve_referee
                    ref = np.median(timed(lambda: solve_referee(MOTOR, LIMITS, mv, planner == "regen"),
                                          args.referee))
                except Exception as exc:  # casadi missing
                    print(f"referee skipped: {exc}", file=sys.stderr)
            rows.append((f"{planner}, paper case, vlim {'on' if vlim else 'off'}", len(t), np.median(t),
                         np.percentile(t, 99), PAPER_MS[(planner, vlim)], ref, PAPER_ICLOCS_S[(planner, vlim)]))
    by_case = {}
    for seed in range(args.problems):
        p = random_problem(seed)
        if p.motor.coefficients.lam * p.move.duration > MAX_LAMBDA_TF:
            continue
        t0 = time.perf_counter()
        tr = plan_regenerative(p.motor, p.limits, p.move)
        by_case.setdefault(tr.case, []).append(time.perf_counter() - t0)
    for case, ts in sorted(by_case.items()):
        ts = np.array(ts)
        rows.append((f"regen, random: {case}", len(ts), np.median(ts), np.percentile(ts, 99), None, None, None))
    allt = np.concatenate([np.array(v) for v in by_case.values()])
    rows.append(("regen, random: all cases", len(allt), np.median(allt), np.percentile(allt, 99), None, None, None))
    print("| case | n | median ms | p99 ms | paper mean ms (MATLAB) | referee s | ratio | paper ICLOCS2 s |")
    print("|---|---|---|---|---|---|---|---|")
    for name, n, med, p99, paper, ref, icl in rows:
        ratio = f"{ref / med:,.0f}x" if ref else ""
        print(f"| {name} | {n} | {1e3 * med:.3f} | {1e3 * p99:.3f} | {paper if paper else ''} | "
              f"{f'{ref:.2f}' if ref else ''} | {ratio} | {icl if icl else ''} |")


if __name__ == "__main__":
    main()
