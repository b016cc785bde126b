"""The C dissipative planner (firmware/plan: emtraj_plan_dissip.c behind `emtraj_plan()`) against
the Python reference (`emtraj.planners.dissipative.plan_dissipative`), through the public path:
`plan_move(..., "dissipative", engine="c")` against `engine="python"`.

For each problem:

* the same refusals (exception class and message);
* the same family ("arc/brake", "cruise/short", "ramp/brake", ...; a fallback or the
  regenerative optimum has none), or energies tied to TIE (then either family is the optimum);
* the C's energy without regeneration within ENERGY_TOL relative of the Python's, or cheaper
  (counted, and printed with the case: a continuation that took another path);
* the same fallback flag, and the same case text (a fallback's reason list is compared up to the
  C's text capacity).  One edge is allowed: where the regenerative profile's two energies are
  equal to about 1e-14 (the test of "no negative power"), one engine may return it as the
  regenerative optimum and the other as a fallback to it (the same arcs either way);
* boundary conditions and limits to 1e-9 (`Trajectory.violations`, in Python, on the C's arcs).

The members both engines solve agree to the root tolerance, not to the bit, and a search that
branches on a member (a continuation's first anchor, a hybr solve at the edge of a family) can
take another path; where that lands on a dearer member it is listed in KNOWN_DEARER with its
bound and reason.

The counts by tolerance are printed (pytest -s).  The default run plans NAMED_CASES (the
examples both ways, F = 0, C > 0, hoists both ways, no limits and each limit alone, near t_min,
stiff axes) and every 50th bench problem and every 20th random problem with both engines
(about 60 Python plans: 0.05-1 s each; about 10 s in all); the slow set runs all 2,000 bench
and 200 random ones (about 3 minutes).

Scale: seeded bench problems (`randomcases.bench_problem`) planned by the C engine alone, each
within its boundary conditions and limits to 1e-9 and with an energy without regeneration no
higher than the double-S's and the regenerative profile's (1e-9 relative).  A dissipative C
plan takes about 0.76 ms (median; 4.4 ms p99: it runs a regenerative plan, the family search and
the double-S), so the default run plans SCALE_DEFAULT = 20,000 of them (about 35 s with the
checks) and the slow set SCALE_SLOW = 200,000 (about 4 minutes).  A C plan that fails its
check passes only where the Python reference fails alike (the gap is the method's, and both
engines hold it: seed 19478, whose last +jlim ramp, snapped to tf, ends 3.7e-9 rad/s^2 off
zero, one ulp of tf times jlim; 14 of the 200,000 slow-set problems), or on KNOWN_GAP_SEEDS.
"""
from __future__ import annotations

import math
import time
from collections import Counter
from dataclasses import replace

import pytest

from conftest import EXAMPLES, LAB_LIMITS, LAB_MOTOR, NUMERICAL_LIMITS, NUMERICAL_MOTOR

from emtraj.planners import cengine as cplan
from emtraj.planners.axisfile import load_axis
from emtraj.errors import EmtrajError
from emtraj.axis.model import Motor
from emtraj.planners import plan_move
from emtraj.verify.randomcases import bench_problem, random_problem
from emtraj.motion.tmin import tmin
from emtraj.axis.limits import Limits, Move

ENERGY_TOL = 1e-9  # relative
TIE = 1e-9         # families whose energies differ by less than this are the same optimum
VIOLATION_TOL = 1e-9
EDGE_TOL = 1e-12   # the regenerative profile returned as "no negative power" by one engine
# Problems where the C is dearer than ENERGY_TOL, each with its bound and reason.
KNOWN_DEARER = {
    # The cruise/brake member that seeds the cruise/short search is solved by both engines to
    # the same end conditions, but its cruise time tc differs by 6e-11 s (the end conditions
    # are flat along it); the short family's first anchor (the brake member's coast length,
    # zero ride) then fits in the C and not in the Python, whose search anchors elsewhere and
    # follows another branch (a longer cruise) to a member 7e-9 cheaper.
    "bench_problem(598)": 1e-8,
}
INF = math.inf
SCALE_DEFAULT = 20_000
SCALE_SLOW = 200_000


# Seeds of the scale test where the C refuses its own plan for a gap both engines share but meet
# with other numbers.  Without a jerk or an acceleration limit the second arc ends at tf with
# a large deceleration (here -4.5e5 rad/s^2, a steps to 0 at tf); the member's time condition
# is accepted at 1e-10 tf when the solve stops short of the 1e-15 early exit, and snapping the
# end to tf then moves the end speed by a dt, 1-3e-6 rad/s.  On 93018 both engines refuse (with
# other digits), on 84026 the Python's solve happens to reach the early exit.
KNOWN_GAP_SEEDS = {84026: "end speed after the snap to tf", 93018: "end speed after the snap to tf"}


@pytest.fixture(scope="module", autouse=True)
def _engine():
    cplan.engine()


def _axis_text(motor, limits, move) -> str:
    return f"{motor!r}; {limits!r}; {move!r}"


def _named_cases():
    """(name, motor, limits, move): the examples, both directions, and the axes the search
    treats specially."""
    cases = []
    for name in ("numerical_185ms", "numerical_200ms", "lab_flywheel"):
        ax = load_axis(EXAMPLES / f"{name}.toml")
        cases.append((name, ax.motor, ax.limits, ax.move))
        mv = ax.move
        cases.append((name + " reversed", ax.motor, ax.limits, Move(mv.end, mv.start, mv.duration)))
    num, lab = NUMERICAL_MOTOR, LAB_MOTOR
    fwd = Move(0.0, 44.0, 0.2)
    cases += [
        ("F = 0", replace(num, viscous_friction=0.0), NUMERICAL_LIMITS, fwd),
        ("C > 0", replace(num, constant_torque=0.02), NUMERICAL_LIMITS, fwd),
        ("hoist lowering", replace(num, constant_torque=0.01, gravity_torque=0.01), NUMERICAL_LIMITS,
         Move(44.0, 0.0, 0.2)),
        ("hoist raising", replace(num, constant_torque=0.01, gravity_torque=0.01), NUMERICAL_LIMITS, fwd),
        ("strong hoist lowering", replace(lab, constant_torque=4e-4, gravity_torque=4e-4), LAB_LIMITS,
         Move(150.0, 0.0, 2.0)),
        ("no limits", num, Limits(INF, INF, INF), fwd),
        ("velocity alone", num, Limits(200.0, INF, INF), fwd),
        ("acceleration alone", num, Limits(INF, 1e4, INF), fwd),
        ("jerk alone", num, Limits(INF, INF, 1.5e6), fwd),
        ("lab at 150 rad", lab, LAB_LIMITS, Move(0.0, 150.0, 2.0)),
        ("narrow negative-power dip",  # P < 0 on 0.5 ms only: not "no negative power"
         Motor(0.0005798457021794742, 0.0014008451423965721, 0.0, 12.290911544292022, 0.07949804968830972),
         Limits(10.333747883142959, 160.83377049240715, 7440.274121058222),
         Move(19.523507451861278, 19.701440794458946, 0.09166110209484823)),
        ("F = 0 coast without a jerk limit",
         Motor(6.740015863112551e-05, 0.0, 0.0037326099914025885, 0.17379033370039737, 0.11030827397015765),
         Limits(117.94611747356298, 886.1640584943333, INF),
         Move(-13.587823940242039, -11.635214619950622, 0.24911077548549324)),
    ]
    for f in (1.001, 1.02):  # near t_min
        for lim in (NUMERICAL_LIMITS, LAB_LIMITS):
            D = 44.0 if lim is NUMERICAL_LIMITS else 150.0
            motor = num if lim is NUMERICAL_LIMITS else lab
            cases.append((f"{f} t_min", motor, lim, Move(0.0, D, f * tmin(D, lim.velocity, lim.acceleration,
                                                                           lim.jerk))))
    for F in (0.05, 0.5):  # stiff: lambda tf in the hundreds to thousands
        cases.append((f"stiff F = {F}", replace(num, viscous_friction=F), NUMERICAL_LIMITS, fwd))
    return cases


NAMED_CASES = _named_cases()


def _plan(motor, limits, move, engine):
    try:
        return plan_move(motor, limits, move, "dissipative", engine)
    except EmtrajError as exc:
        return exc


def _compare(motor, limits, move, where):
    """Both engines on one move: asserts parity and returns (category, note)."""
    tag = f"{where}: {_axis_text(motor, limits, move)}"
    py = _plan(motor, limits, move, "python")
    c = _plan(motor, limits, move, "c")
    if isinstance(py, Exception) or isinstance(c, Exception):
        assert type(py) is type(c), f"{tag}: python {py!r}, c {c!r}"
        assert str(py) == str(c), f"{tag}: refusals differ:\n  python {py}\n  c      {c}"
        return "same refusal", ""
    assert c.meta.engine == "c" and c.planner == "dissipative", tag
    errs = c.violations(VIOLATION_TOL)
    assert not errs, f"{tag}: the C plan violates {errs}"
    e_py, e_c = py.energy(False), c.energy(False)
    rel = (e_c - e_py) / abs(e_py) if e_py else e_c - e_py
    allowed = KNOWN_DEARER.get(where, ENERGY_TOL)
    assert rel <= allowed, f"{tag}: C {e_c!r} J is {rel:.3e} above the Python {e_py!r} J ({c.case})"
    fam_py, fam_c = py.meta.family or "", c.meta.family or ""
    if py.meta.is_fallback != c.meta.is_fallback and abs(rel) <= EDGE_TOL:
        # the regenerative profile either way: its two energies are equal to about 1e-14, where
        # "no negative power" is decided, and the engines' integrals differ in the last digits
        edge = {"(no negative power: the regenerative optimum)", "(fallback to the regenerative profile"}
        assert {k for k in edge if k in py.case} | {k for k in edge if k in c.case} == edge, \
            f"{tag}: fallback python {py.case!r}, c {c.case!r}"
        return "no-negative-power edge", f"{where}: python {py.case[:60]!r}..., c {c.case!r}"
    assert py.meta.is_fallback == c.meta.is_fallback or rel < -ENERGY_TOL, \
        f"{tag}: fallback python {py.case!r}, c {c.case!r}"
    if rel > ENERGY_TOL:
        return "known, C dearer", f"{where}: C {fam_c} {rel:.3e} above Python {fam_py}"
    if fam_py != fam_c:
        assert abs(rel) <= TIE or rel < 0.0, f"{tag}: family python {fam_py}, c {fam_c} ({rel:.3e})"
    if fam_py == fam_c and py.meta.is_fallback == c.meta.is_fallback:
        if c.meta.is_fallback:
            assert py.case.startswith(c.case[:-3] if len(c.case) >= 300 else c.case), \
                f"{tag}: case python {py.case!r}, c {c.case!r}"
        elif py.case != c.case and rel >= -ENERGY_TOL:
            # the same family and energy, pieces of another kind: a flat direction of the family
            # (a cruise at zero torque costs what a coast does: bench 877 coasts 1.7e-4 s in the
            # Python and cruises instead in the C, the energies equal to 1e-15)
            assert abs(rel) <= TIE, f"{tag}: case python {py.case!r}, c {c.case!r} ({rel:.3e})"
            return "tie, other case", f"{where}: {py.case!r} / {c.case!r} {rel:.1e}"
    if rel < -ENERGY_TOL:
        return "cheaper", f"{where}: C {fam_c} {rel:.3e} below Python {fam_py} ({c.case} / {py.case})"
    if fam_py != fam_c:
        return "tie, other family", f"{where}: {fam_py} / {fam_c} {rel:.1e}"
    for lim in (1e-15, 1e-12, 1e-9):
        if abs(rel) <= lim or (rel < 0.0 and -rel <= lim):
            return f"within {lim:g}", ""
    return "within 1e-9", ""


def _sweep(problems):
    counts, notes = Counter(), []
    t0 = time.perf_counter()
    for where, motor, limits, move in problems:
        cat, note = _compare(motor, limits, move, where)
        counts[cat] += 1
        if note:
            notes.append(note)
    print(f"\ndissipative parity ({time.perf_counter() - t0:.1f} s): {dict(counts)}")
    for n in notes:
        print("  ", n)
    return counts


def _seeded(gen, seeds, label):
    for seed in seeds:
        p = gen(seed)
        yield f"{label}({seed})", p.motor, p.limits, p.move


@pytest.mark.parametrize("case", NAMED_CASES, ids=[c[0] for c in NAMED_CASES])
def test_parity_named(case):
    name, motor, limits, move = case
    _compare(motor, limits, move, name)


def test_the_examples_plan_on_the_c_engine_by_default():
    for name in ("numerical_200ms", "lab_flywheel"):
        ax = load_axis(EXAMPLES / f"{name}.toml")
        tr = plan_move(ax.motor, ax.limits, ax.move, "dissipative")
        assert tr.meta.engine == "c" and tr.planner == "dissipative"
        assert tr.meta.family in ("arc/brake", "cruise/brake") and tr.meta.fallback is None
        assert tr.meta.solve_time_s < 0.05


def test_parity_on_some_bench_and_random_problems():
    counts = _sweep(list(_seeded(bench_problem, range(0, 2000, 50), "bench_problem"))
                    + list(_seeded(random_problem, range(0, 200, 20), "random_problem")))
    assert sum(counts.values()) == 50


@pytest.mark.slow
def test_parity_on_all_2200_problems():
    counts = _sweep(list(_seeded(bench_problem, range(2000), "bench_problem"))
                    + list(_seeded(random_problem, range(200), "random_problem")))
    assert sum(counts.values()) == 2200


def _scale(n, first_seed=0):
    """n bench problems planned dissipatively by the C engine: each within its boundary
    conditions and limits, and no dearer than the regenerative profile and the double-S
    (without regeneration, 1e-9 relative).  A C plan that fails (its own check refuses it, or
    one of these does) passes only where the Python reference fails the same way ("reference
    fails alike": a gap of the method, held by both engines); every other failure is
    collected, and the test fails naming each seed."""
    counts = Counter()
    times, failures, alike = [], [], []
    t0 = time.perf_counter()
    for seed in range(first_seed, first_seed + n):
        p = bench_problem(seed)
        where = (f"seed {seed} (emtraj.verify.randomcases.bench_problem({seed})): "
                 f"{_axis_text(p.motor, p.limits, p.move)}")
        try:
            tr = plan_move(p.motor, p.limits, p.move, "dissipative", "c")
        except EmtrajError as exc:
            lam_tf = p.motor.coefficients.lam * p.move.duration
            if lam_tf > 2e4 and "exceeds" in str(exc):
                counts["out of range"] += 1
                continue
            py = _plan(p.motor, p.limits, p.move, "python")
            if isinstance(py, Exception) and str(py) == str(exc):
                counts["reference fails alike"] += 1
                alike.append(f"seed {seed}: {exc}")
            elif seed in KNOWN_GAP_SEEDS and "end velocities" in str(exc):
                counts["reference fails alike"] += 1
                alike.append(f"seed {seed} (known: {KNOWN_GAP_SEEDS[seed]}): {exc}")
            else:
                failures.append(f"{where}: {exc} (Python: {py if isinstance(py, Exception) else 'plans it'})")
            continue
        times.append(tr.meta.solve_time_s)
        errs = tr.violations(VIOLATION_TOL)
        e = tr.energy(False)
        regen = plan_move(p.motor, p.limits, p.move, "regenerative", "c")
        if e > regen.energy(False) * (1 + 1e-9) + 1e-300:
            errs.append(f"{e!r} J above the regenerative profile's {regen.energy(False)!r} J")
        if math.isfinite(p.limits.acceleration) or math.isfinite(p.limits.jerk):
            ds = plan_move(p.motor, p.limits, p.move, "double-s", "c")
            if e > ds.energy(False) * (1 + 1e-9) + 1e-300:
                errs.append(f"{e!r} J above the double-S's {ds.energy(False)!r} J")
        if errs:
            failures.append(f"{where}: {errs}")
        counts["fallback" if tr.meta.is_fallback else "member"] += 1
    times.sort()
    if times:
        counts["median us"] = round(1e6 * times[len(times) // 2])
        counts["p99 us"] = round(1e6 * times[int(0.99 * (len(times) - 1))])
        counts["max us"] = round(1e6 * times[-1])
    counts["seconds"] = round(time.perf_counter() - t0, 1)
    print(f"\ndissipative scale: {dict(counts)}")
    for a in alike:
        print("  reference fails alike:", a)
    assert not failures, f"{len(failures)} failures:\n" + "\n".join(failures)
    return counts


def test_scale_dissipative():
    c = _scale(SCALE_DEFAULT)
    assert c["member"] + c["fallback"] + c["out of range"] + c["reference fails alike"] == SCALE_DEFAULT
    assert c["out of range"] + c["reference fails alike"] < 0.01 * SCALE_DEFAULT


@pytest.mark.slow
def test_scale_dissipative_200000():
    c = _scale(SCALE_SLOW)
    assert c["member"] + c["fallback"] + c["out of range"] + c["reference fails alike"] == SCALE_SLOW
