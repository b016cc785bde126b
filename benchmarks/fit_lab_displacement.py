#!/usr/bin/env python3
"""The lab flywheel's displacement, fitted to the paper's measured Table 4 (a script, not a test).

    python3 benchmarks/fit_lab_displacement.py [--json]

The paper gives the lab axis (Table 3, with kt = 5.18e-2 N m/A), the limits (130 rad/s,
350 rad/s^2, 8000 rad/s^3) and the duration (2.3 s) of its five tests, but not the
displacement.  It measured eight energies of optimal profiles: E (the integral of P) and
E-hat (the integral of max(P, 0)) of tests 1-4, the regenerative optimum (optreg, tests 1-2)
and the dissipative optimum (optdis, tests 3-4), each with and without the velocity limit.

Which of each pair has the limit is read two ways:

- "table": tests 1 and 3 (the check marks of Table 4's v_lim row);
- "captions": tests 2 and 4 (the captions of Figs. 10-13: "test 1: regeneration without
  velocity limit", "test 2: regeneration with velocity limit", and so on).

For each reading the script plans the four optima from Table 3's model at a displacement D,
takes the relative residuals r = E_planned(D) / E_measured - 1 of the eight energies, and
finds the D that minimises sum(r^2): a 2.5 rad grid from 150 to 245 rad (past
247 rad the move is shorter than t_min with the velocity limit), then a bounded scalar
minimisation around the best grid point.  It prints D, the RMS and the largest residual, and
the residual of each test, for both readings.

Two checks separate the readings, whatever the displacement:

- the regenerative optimum minimises E, so adding the velocity limit can only raise its E;
- the dissipative optimum minimises E-hat, so adding the limit can only raise its E-hat.

The measured test 2 costs more E than test 1 (29.49 against 29.03 mJ, with sigma 0.08-0.10 mJ
over 100 runs, i.e. standard errors of 0.01 mJ), and the measured test 4 more E-hat than test 3
(34.68 against 34.58 mJ): both say that the limit is on tests 2 and 4.

The script then puts the trapezoid (test 5, tau_a = 0.2) beside its measurement at the fitted
D, and finds the displacement at which the trapezoid alone would match its measured E and
E-hat.

Table 4 also gives err, the measured energy against the paper's own prediction (all
positive).  Read as measured / predicted - 1, it gives the paper's predicted energies; the
script fits those too (`--target predicted`), as a check that does not depend on the rig's
measurement bias.
"""
from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "host"))

import numpy as np  # noqa: E402
from scipy.optimize import brentq, minimize_scalar  # noqa: E402

from emtraj.rig.demo import PAPER_TABLE4  # noqa: E402  (test -> type, E, sigma, E-hat, sigma-hat, err_E, err_E-hat)
from emtraj.axis.model import Motor  # noqa: E402
from emtraj.planners import DEFAULT_TAU_A, plan_move  # noqa: E402
from emtraj.axis.limits import Limits, Move  # noqa: E402

# Table 3, with kt = 5.18e-2 N m/A (the printed 5.18e-4 contradicts Table 4's energies).
LAB_MOTOR = Motor(inertia=2.08e-6, viscous_friction=3.37e-7, constant_torque=7.03e-5, resistance=53.9,
                  torque_constant=5.18e-2)
VLIM = 130.0  # rad/s, Eq. 56
ALIM = 350.0  # rad/s^2
JLIM = 8000.0  # rad/s^3
DURATION = 2.3  # s, every test of Table 4

# Which optimal tests have the velocity limit, under each reading (module doc).
READINGS = {"table": (1, 3), "captions": (2, 4)}
OPTIMAL_TESTS = (1, 2, 3, 4)
D_GRID = np.arange(150.0, 245.0 + 1e-9, 2.5)  # rad: the coarse search (2.3 s is below t_min past 247 rad)


def paper_energies(target: str = "measured") -> dict:
    """test -> (E, E-hat) in mJ: as measured, or the paper's prediction recovered from err."""
    out = {}
    for test, (_kind, e, _s, eh, _sh, err_e, err_eh) in PAPER_TABLE4.items():
        if target == "measured":
            out[test] = (e, eh)
        elif target == "predicted":
            out[test] = (e / (1.0 + err_e / 100.0), eh / (1.0 + err_eh / 100.0))
        else:
            raise ValueError(f"unknown target {target!r}")
    return out


def planned_energies(displacement: float, reading: str, motor: Motor = LAB_MOTOR) -> dict:
    """test -> (E, E-hat, peak velocity) in mJ, mJ, rad/s, planned at this displacement."""
    move = Move(0.0, displacement, DURATION)
    out = {}
    for test in OPTIMAL_TESTS:
        kind = PAPER_TABLE4[test][0]
        limits = Limits(VLIM if test in READINGS[reading] else math.inf, ALIM, JLIM)
        traj = plan_move(motor, limits, move, "regenerative" if kind == "optreg" else "dissipative")
        out[test] = (1e3 * traj.energy(True), 1e3 * traj.energy(False), traj.peaks()["velocity"])
    return out


def trapezoid_energies(displacement: float, tau_a: float = DEFAULT_TAU_A, motor: Motor = LAB_MOTOR):
    """(E, E-hat, peak velocity) of test 5's trapezoid, in mJ, mJ, rad/s (it ignores the limits)."""
    traj = plan_move(motor, Limits(), Move(0.0, displacement, DURATION), "trapezoid", tau_a=tau_a)
    return 1e3 * traj.energy(True), 1e3 * traj.energy(False), traj.peaks()["velocity"]


def residuals(displacement: float, reading: str, target: str = "measured") -> dict:
    """test -> (r_E, r_E-hat): planned / paper - 1, for the optimal tests."""
    paper = paper_energies(target)
    planned = planned_energies(displacement, reading)
    return {t: (planned[t][0] / paper[t][0] - 1.0, planned[t][1] / paper[t][1] - 1.0) for t in OPTIMAL_TESTS}


def cost(displacement: float, reading: str, target: str = "measured") -> float:
    """sum of the squared relative residuals of the eight optimal energies."""
    return float(sum(re * re + rh * rh for re, rh in residuals(displacement, reading, target).values()))


def fit(reading: str, target: str = "measured") -> dict:
    """The least-squares displacement for one reading (module doc), with its residuals."""
    costs = [cost(d, reading, target) for d in D_GRID]
    i = int(np.argmin(costs))
    lo, hi = D_GRID[max(i - 1, 0)], D_GRID[min(i + 1, len(D_GRID) - 1)]
    res = minimize_scalar(cost, bounds=(lo, hi), args=(reading, target), method="bounded",
                          options={"xatol": 1e-4})
    d = float(res.x)
    r = residuals(d, reading, target)
    flat = [x for pair in r.values() for x in pair]
    planned = planned_energies(d, reading)
    return {"reading": reading, "target": target, "vlim_tests": list(READINGS[reading]),
            "displacement_rad": d, "rms_residual_pct": 100.0 * math.sqrt(np.mean(np.square(flat))),
            "max_abs_residual_pct": 100.0 * max(abs(x) for x in flat),
            "tests": {t: {"E_planned_mJ": planned[t][0], "Ehat_planned_mJ": planned[t][1],
                          "peak_velocity": planned[t][2], "E_residual_pct": 100.0 * r[t][0],
                          "Ehat_residual_pct": 100.0 * r[t][1]} for t in OPTIMAL_TESTS}}


def ordering_checks(target: str = "measured") -> dict:
    """The two facts that tell the readings apart (module doc): differences in mJ, test 2 - 1 on E
    and test 4 - 3 on E-hat.  Positive means the limit is on tests 2 and 4."""
    p = paper_energies(target)
    return {"optreg_E_2_minus_1_mJ": p[2][0] - p[1][0], "optdis_Ehat_4_minus_3_mJ": p[4][1] - p[3][1]}


def trapezoid_match(displacement: float, target: str = "measured") -> dict:
    """Test 5 at the fitted displacement, and the displacements at which the trapezoid alone fits."""
    e, eh, vpk = trapezoid_energies(displacement)
    pe, peh = paper_energies(target)[5]
    d_e = brentq(lambda d: trapezoid_energies(d)[0] - pe, 100.0, 400.0, xtol=1e-6)
    d_eh = brentq(lambda d: trapezoid_energies(d)[1] - peh, 100.0, 400.0, xtol=1e-6)
    return {"E_planned_mJ": e, "Ehat_planned_mJ": eh, "peak_velocity": vpk,
            "E_residual_pct": 100.0 * (e / pe - 1.0), "Ehat_residual_pct": 100.0 * (eh / peh - 1.0),
            "displacement_fitting_E_rad": d_e, "displacement_fitting_Ehat_rad": d_eh}


def report(target: str) -> dict:
    fits = {name: fit(name, target) for name in READINGS}
    best = min(fits.values(), key=lambda f: f["rms_residual_pct"])
    return {"target": target, "fits": fits, "ordering": ordering_checks(target),
            "trapezoid": trapezoid_match(best["displacement_rad"], target), "best_reading": best["reading"]}


def print_report(rep: dict) -> None:
    what = ("Table 4's measured energies" if rep["target"] == "measured"
            else "the paper's predictions (Table 4's measured energies / (1 + err))")
    print(f"Least-squares displacement against {what}, optimal tests 1-4 (8 energies):")
    for f in rep["fits"].values():
        print(f"\n  reading '{f['reading']}': v_lim on tests {f['vlim_tests'][0]} and {f['vlim_tests'][1]}:"
              f" D = {f['displacement_rad']:.2f} rad ({f['displacement_rad'] / (2 * math.pi):.3f} turns), residual RMS {f['rms_residual_pct']:.2f} %,"
              f" largest {f['max_abs_residual_pct']:.2f} %")
        print("    test  type     E plan  E paper   r_E %  Eh plan Eh paper  r_Eh %   peak v   (Eh: E-hat)")
        paper = paper_energies(rep["target"])
        for t, row in f["tests"].items():
            print(f"    {t:>4}  {PAPER_TABLE4[t][0]:<6} {row['E_planned_mJ']:8.2f} {paper[t][0]:8.2f} "
                  f"{row['E_residual_pct']:+7.2f} {row['Ehat_planned_mJ']:8.2f} {paper[t][1]:8.2f} "
                  f"{row['Ehat_residual_pct']:+7.2f} {row['peak_velocity']:8.1f}")
    o = rep["ordering"]
    print(f"\n  test 2 - test 1 on E (optreg): {o['optreg_E_2_minus_1_mJ']:+.2f} mJ; "
          f"test 4 - test 3 on E-hat (optdis): {o['optdis_Ehat_4_minus_3_mJ']:+.2f} mJ "
          "(a velocity limit can only raise the cost an optimum minimises: positive = v_lim on tests 2 and 4)")
    tr = rep["trapezoid"]
    pe, peh = paper_energies(rep["target"])[5]
    best = rep["fits"][rep["best_reading"]]
    print(f"\n  test 5, trapezoid tau_a = {DEFAULT_TAU_A}, at D = {best['displacement_rad']:.2f} rad: "
          f"E {tr['E_planned_mJ']:.2f} against {pe:.2f} mJ ({tr['E_residual_pct']:+.1f} %), "
          f"E-hat {tr['Ehat_planned_mJ']:.2f} against {peh:.2f} mJ ({tr['Ehat_residual_pct']:+.1f} %); "
          f"the trapezoid alone would fit E at D = {tr['displacement_fitting_E_rad']:.1f} rad and E-hat at "
          f"D = {tr['displacement_fitting_Ehat_rad']:.1f} rad")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--target", choices=("measured", "predicted", "both"), default="both",
                    help="fit the measured energies, the paper's predictions, or both (default)")
    ap.add_argument("--json", action="store_true", help="print one JSON object")
    args = ap.parse_args(argv)
    targets = ("measured", "predicted") if args.target == "both" else (args.target,)
    reps = [report(t) for t in targets]
    if args.json:
        print(json.dumps(reps if len(reps) > 1 else reps[0], indent=2))
        return 0
    for i, rep in enumerate(reps):
        if i:
            print()
        print_report(rep)
    return 0


if __name__ == "__main__":
    sys.exit(main())
