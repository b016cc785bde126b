"""The C regenerative planner (firmware/plan, `emtraj_plan()` with EMTRAJ_PROFILE_REGENERATIVE)
against the Python reference (`emtraj.planners.regenerative.plan_regenerative`), problem by problem.

The library is built with `make -C firmware/plan lib` and called through a minimal ctypes
declaration of the public header (this file's own: the test holds the C to the Python, not to
the binding).  For each problem both engines plan the same move:

* the same refusals (the C's status is an error and its reason is the Python exception's text);
* the same structure family ("A", "A+v", "B", "B+v") and the same case name;
* energies within 1e-9 relative, both accountings;
* the same arcs: the same count and kinds, and every arc's start time, duration, rate and
  midpoint state within ARC_TOL of the Python's (time over tf, position over D, v, a, j over
  the profile's peaks).  The one exception is a braked entry ("B", "B+v") whose energy is flat
  around its minimum: the minimiser over the family's parameter then settles wherever rounding
  steers it (the two engines' root finders differ in the last bit, and so may their arc
  bases; the energy is flat to second order), so two members with the same energy to about 1e-13 and different arcs are
  both the optimum.  Such a problem passes when its energies agree to FLAT_TIE, and its energy
  without regeneration (which moves with the member) equals the Python integral of the C's
  own arcs; it is counted as "flat" (or "arcs to 1e-9" when its arcs still agree to that).

The counts by tolerance (arcs to 1e-12, to 1e-9, flat) are printed (pytest -s).  The default
run covers the paper's cases both ways, F = 0, a hoist, stiff axes (lambda tf to 2e4), no
limits, each limit alone and in pairs, near t_min (1.001-1.05 t_min), the 200 problems of
`randomcases.random_problem` and the first 300 of `randomcases.bench_problem` (`emtraj
bench`'s generator); the slow set runs all 2,000 bench problems.
"""
from __future__ import annotations

import ctypes
import math
import re
import subprocess
from collections import Counter
from dataclasses import replace
from pathlib import Path

import pytest

from emtraj.motion.arcs import Arc
from emtraj.planners.axisfile import load_axis
from emtraj.rig.cycle import is_cycle_file
from emtraj.errors import EmtrajError
from emtraj.axis.model import Motor
from emtraj.verify.randomcases import bench_problem, random_problem
from emtraj.planners.regenerative import plan_regenerative
from emtraj.motion.tmin import tmin
from emtraj.axis.limits import Limits, Move
from emtraj.motion.trajectory import Trajectory

ROOT = Path(__file__).resolve().parents[2]
PLAN_DIR = ROOT / "firmware" / "plan"
HEADER = PLAN_DIR / "emtraj_plan.h"

ARC_TOL = 1e-9      # arcs equal (relative, see the module doc)
ENERGY_TOL = 1e-9   # energies (relative)
FLAT_TIE = 1e-12    # a braked entry's members whose energies agree to this are the same optimum
BENCH_DEFAULT = 300
BENCH_SLOW = 2000

KINDS = ("hold", "jerk_up", "jerk_down", "accel", "decel", "optimal", "cruise", "coast", "short")


# -- the library, through a minimal declaration of emtraj_plan.h -------------------------------------

def _define(name: str) -> str:
    m = re.search(rf"^#define {name} (\S+)", HEADER.read_text(), re.M)
    assert m, f"{name} is not in {HEADER}"
    return m.group(1)


class _Motor(ctypes.Structure):
    _fields_ = [(n, ctypes.c_double) for n in ("inertia", "viscous_friction", "constant_torque",
                                                "resistance", "torque_constant", "gravity_torque")]


class _Limits(ctypes.Structure):
    _fields_ = [(n, ctypes.c_double) for n in ("velocity", "acceleration", "jerk")]


class _Move(ctypes.Structure):
    _fields_ = [(n, ctypes.c_double) for n in ("start", "end", "duration")]


class _Arc(ctypes.Structure):
    _fields_ = [(n, ctypes.c_double) for n in ("t0", "tmid", "duration", "k", "p", "v", "a", "j")] + [
        ("kind", ctypes.c_uint8)]


def _result_type(text: int):
    class _Result(ctypes.Structure):
        _fields_ = [("status", ctypes.c_int), ("n_arcs", ctypes.c_uint32), ("tmin", ctypes.c_double),
                    ("energy_regen", ctypes.c_double), ("energy_no_regen", ctypes.c_double),
                    ("lam", ctypes.c_double), ("fallback", ctypes.c_int), ("planner", ctypes.c_char * 24),
                    ("family", ctypes.c_char * 48), ("case_name", ctypes.c_char * text),
                    ("reason", ctypes.c_char * text)]
    return _Result


class CEngine:
    def __init__(self):
        out = subprocess.run(["make", "-C", str(PLAN_DIR), "lib"], capture_output=True, text=True)
        assert out.returncode == 0, f"make -C firmware/plan lib failed:\n{out.stdout}\n{out.stderr}"
        libs = sorted((PLAN_DIR / "build").rglob("libemtraj_plan.so"))
        assert libs, "make -C firmware/plan lib built no libemtraj_plan.so under firmware/plan/build"
        self.lib = ctypes.CDLL(str(libs[0]))
        self.lib.emtraj_plan_abi_version.restype = ctypes.c_int
        assert self.lib.emtraj_plan_abi_version() == int(_define("EMTRAJ_PLAN_ABI_VERSION"))
        self.Result = _result_type(int(_define("EMTRAJ_PLAN_TEXT")))
        self.max_arcs = int(_define("EMTRAJ_PLAN_MAX_ARCS"))
        self.profile = int(_define("EMTRAJ_PROFILE_REGENERATIVE"))
        self.lib.emtraj_plan.restype = ctypes.c_int
        self.lib.emtraj_plan.argtypes = [
            ctypes.POINTER(_Motor), ctypes.POINTER(_Limits), ctypes.POINTER(_Move), ctypes.c_int,
            ctypes.c_void_p, ctypes.c_void_p, ctypes.POINTER(_Arc), ctypes.c_uint32,
            ctypes.POINTER(self.Result)]
        self.arcs = (_Arc * self.max_arcs)()
        # the planner's scratch, aligned as a double
        self.ws = (ctypes.c_double * (int(_define("EMTRAJ_PLAN_WORKSPACE_BYTES")) // 8))()

    def plan(self, motor: Motor, limits: Limits, move: Move):
        res = self.Result()
        st = self.lib.emtraj_plan(
            ctypes.byref(_Motor(motor.inertia, motor.viscous_friction, motor.constant_torque,
                                motor.resistance, motor.torque_constant, motor.gravity_torque)),
            ctypes.byref(_Limits(limits.velocity, limits.acceleration, limits.jerk)),
            ctypes.byref(_Move(move.start, move.end, move.duration)), self.profile, None, self.ws,
            self.arcs, self.max_arcs, ctypes.byref(res))
        assert st == res.status
        arcs = [(KINDS[a.kind], a.t0, a.duration, a.k, a.p, a.v, a.a, a.j) for a in self.arcs[:res.n_arcs]]
        return res, arcs


@pytest.fixture(scope="module")
def engine():
    return CEngine()


# -- one problem ------------------------------------------------------------------------------------

def _axis_text(motor, limits, move) -> str:
    return (f"{motor}; {limits}; {move}")


def _arc_error(py_arcs, c_arcs, move, pk) -> float:
    """The largest difference between the two arc tables (module doc's scales)."""
    tf, D = move.duration, max(abs(move.distance), 1e-300)
    vs, as_, js = (max(pk[n], 1e-300) for n in ("velocity", "acceleration", "jerk"))
    err = 0.0
    for a, c in zip(py_arcs, c_arcs):
        kind, t0, dur, k, p, v, acc, j = c
        err = max(err, abs(a.t0 - t0) / tf, abs(a.duration - dur) / tf,
                  abs(a.k - k) / max(abs(a.k), 1e-300) if a.k or k else 0.0,
                  abs(a.p - p) / D, abs(a.v - v) / vs, abs(a.a - acc) / as_, abs(a.j - j) / js)
    return err


def compare(engine, name, motor, limits, move) -> str:
    """Plan both ways and assert parity; returns the agreement class for the counts."""
    where = f"{name}: {_axis_text(motor, limits, move)}"
    res, c_arcs = engine.plan(motor, limits, move)
    try:
        traj = plan_regenerative(motor, limits, move)
    except EmtrajError as exc:
        assert res.status != 0, f"Python refuses ({exc}) but the C plans: {where}"
        assert res.reason.decode() == str(exc), where
        return "refused by both"
    assert res.status == 0, f"C refuses ({res.reason.decode()}) but the Python plans: {where}"
    assert res.case_name.decode() == traj.case, where
    sol = traj.meta.solution
    if sol is not None:
        assert res.family.decode() == sol.structure, where
    e_py, e_c = traj.energy(True), res.energy_regen
    gap = abs(e_c - e_py) / max(abs(e_py), 1e-300)
    assert gap <= ENERGY_TOL, f"regenerative energy {e_c!r} against {e_py!r} ({gap:.3g}): {where}"
    assert len(c_arcs) == len(traj.arcs), f"{len(c_arcs)} arcs against {len(traj.arcs)}: {where}"
    assert [c[0] for c in c_arcs] == [a.kind for a in traj.arcs], where
    err = _arc_error(traj.arcs, c_arcs, move, traj.peaks())
    braked = sol is not None and sol.braked
    if err <= 1e-12 or (err <= ARC_TOL and not braked):
        en_py = traj.energy(False)
        assert abs(res.energy_no_regen - en_py) <= ENERGY_TOL * max(abs(en_py), 1e-300), where
        return "arcs to 1e-12" if err <= 1e-12 else "arcs to 1e-9"
    # a braked entry's flat minimum: another member of the same energy (module doc), whose
    # energy without regeneration is its own (it moves with the member, to first order),
    # checked against the Python integral of its arcs
    assert braked and gap <= FLAT_TIE, f"arcs differ by {err:.3g} (energies by {gap:.3g}): {where}"
    c_traj = Trajectory([Arc(*c) for c in c_arcs], motor, limits, move, "regenerative", traj.case, traj.tmin)
    en_c = c_traj.energy(False)
    assert abs(res.energy_no_regen - en_c) <= ENERGY_TOL * max(abs(en_c), 1e-300), where
    assert not c_traj.violations(ENERGY_TOL), where
    return "arcs to 1e-9" if err <= ARC_TOL else "flat"


def run(engine, problems, label):
    counts = Counter(compare(engine, *p) for p in problems)
    print(f"\n{label}: {len(problems)} problems, " + ", ".join(f"{k} {v}" for k, v in sorted(counts.items())))
    return counts


# -- problem sets ---------------------------------------------------------------------------------------

NUMERICAL = (Motor(7.2e-5, 1e-3, 0.0, 5.0, 0.27), Limits(100 * math.pi, 1e4, 1.5e6), 44.0)
LAB = (Motor(2.08e-6, 3.37e-7, 7.03e-5, 53.9, 5.18e-2), Limits(130.0, 350.0, 8000.0), 230.0)

# Near t_min (1.017 t_min) the double-S used to come out 0.03 % above the optimum.
NEAR_TMIN = ("near t_min, 1.017 t_min",
             Motor(5.65335153201822e-06, 2.6334224193314943e-05, 0.0, 0.481732514553654, 0.07340516425870913),
             Limits(106.14768473095043, 9918.300530597739, 26765.155106203063),
             Move(-2.8284689044392195, -31.477034295668908, 0.40256315916704893))


def _stiff_motor(m: Motor, lam_tf: float, tf: float) -> Motor:
    """m with the viscous friction for which lambda tf = lam_tf (Q = lambda^2 R, Q = F + F^2 kr)."""
    kr = m.resistance / m.torque_constant ** 2
    Q = (lam_tf / tf) ** 2 * m.inertia ** 2 * kr
    return replace(m, viscous_friction=(-1.0 + math.sqrt(1.0 + 4.0 * kr * Q)) / (2.0 * kr))


def special_problems(slow=False):
    out = []
    for f in sorted((ROOT / "examples").glob("*.toml")):
        if is_cycle_file(f):
            continue  # a machine cycle ([cycle] in place of [move]), not one move
        ax = load_axis(f)
        mv = ax.move
        out += [(f.stem, ax.motor, ax.limits, mv),
                (f"{f.stem} reversed", ax.motor, ax.limits, Move(mv.end, mv.start, mv.duration))]
    out.append(NEAR_TMIN)
    for name, (m, lim, D) in (("numerical", NUMERICAL), ("lab", LAB)):
        tm = tmin(D, lim.velocity, lim.acceleration, lim.jerk)
        hoist = replace(m, constant_torque=0.02, gravity_torque=0.015)
        for d in (+1, -1):
            def mv(tf, d=d, D=D):
                return Move(1.0, 1.0 + d * D, tf)
            tag = f"{name} {'+' if d > 0 else '-'}"
            out += [(f"{tag} {r} t_min", m, lim, mv(r * tm))
                    for r in (1.001, 1.003, 1.01, 1.02, 1.05, 1.2, 2.0, 5.0)]
            out += [(f"{tag} F = 0 {r} t_min", replace(m, viscous_friction=0.0), lim, mv(r * tm))
                    for r in (1.01, 1.3)]
            out += [(f"{tag} hoist {r} t_min", hoist, lim, mv(r * tm)) for r in (1.02, 1.5)]
            out.append((f"{tag} no limits", m, Limits(), mv(0.2)))
            for key, one in (("velocity", Limits(velocity=lim.velocity)),
                             ("acceleration", Limits(acceleration=lim.acceleration)),
                             ("jerk", Limits(jerk=lim.jerk)),
                             ("velocity+acceleration", Limits(lim.velocity, lim.acceleration)),
                             ("velocity+jerk", Limits(velocity=lim.velocity, jerk=lim.jerk)),
                             ("acceleration+jerk", Limits(acceleration=lim.acceleration, jerk=lim.jerk))):
                t = tmin(D, one.velocity, one.acceleration, one.jerk)
                out += [(f"{tag} {key} only {r} t_min", m, one, mv(r * t)) for r in (1.01, 1.1, 2.0)]
            for lam_tf in (1e2, 1e3, 5e3, 1.99e4):
                for r in (1.01, 2.0):
                    # past lambda tf = 1e3 the Python reference takes seconds (its quadrature
                    # over hundreds of pieces): one of each in the default run, all when slow
                    if lam_tf > 1e3 and not slow and (name, d, r) != ("numerical", +1, 1.01):
                        continue
                    out.append((f"{tag} stiff lambda tf {lam_tf:g}, {r} t_min",
                                _stiff_motor(m, lam_tf, r * tm), lim, mv(r * tm)))
            # refusals and the hold
            out += [(f"{tag} at t_min", m, lim, mv(tm)),
                    (f"{tag} lambda tf 3e4", _stiff_motor(m, 3e4, 2.0 * tm), lim, mv(2.0 * tm)),
                    (f"{tag} zero length", hoist, lim, Move(1.0, 1.0, 0.5))]
    return out


def _problem(p):
    return (f"seed {p.seed}", p.motor, p.limits, p.move)


# -- tests ----------------------------------------------------------------------------------------------

def test_paper_cases_and_special_axes(engine):
    counts = run(engine, special_problems(), "special")
    assert counts["refused by both"] >= 4  # the refusals above are exercised


def test_near_tmin_braked_entry_is_not_the_double_s(engine):
    """At 1.017 t_min the braked entry with a velocity overshoot is 0.03 % below the double-S
    of the exact duration; both engines find it (the same energy) instead of the double-S."""
    name, motor, limits, move = NEAR_TMIN
    assert compare(engine, name, motor, limits, move) != "refused by both"
    from emtraj.planners.baselines import plan_double_s
    res, _ = engine.plan(motor, limits, move)
    assert res.family.decode() == "B" and "double-S" not in res.case_name.decode()
    e_ds = plan_double_s(motor, limits, move).energy(True)
    assert res.energy_regen < e_ds * (1.0 - 2.5e-4)
    assert plan_regenerative(motor, limits, move).energy(True) == pytest.approx(res.energy_regen, rel=1e-12)


def test_random_problems(engine):
    run(engine, [_problem(random_problem(s)) for s in range(200)], "random_problem 0-199")


def test_bench_problems(engine):
    run(engine, [_problem(bench_problem(s)) for s in range(BENCH_DEFAULT)],
        f"bench_problem 0-{BENCH_DEFAULT - 1}")


class _PlanArc(ctypes.Structure):  # ep_arc_t of emtraj_plan_internal.h
    _fields_ = [("kind", ctypes.c_int)] + [(n, ctypes.c_double) for n in (
        "t0", "duration", "k", "p", "v", "a", "j", "scale")]


def test_no_member_is_the_python_refusal(engine):
    """Below t_min (which emtraj_plan() refuses before planning) no structure fits: the move-frame
    planner itself (ep_plan_regenerative, exported by the library) fails with the Python's
    PlannerError text, from a root without a sign change or from the braked entry."""
    from emtraj.planners.regenerative import RegenSolver, _NoRoot
    text = int(_define("EMTRAJ_PLAN_TEXT"))

    class _Out(ctypes.Structure):  # ep_out_t
        _fields_ = [("arcs", ctypes.POINTER(_PlanArc)), ("cap", ctypes.c_size_t), ("n", ctypes.c_size_t),
                    ("family", ctypes.c_char * 48), ("case_name", ctypes.c_char * text),
                    ("fallback", ctypes.c_int)]

    fn = engine.lib.ep_plan_regenerative
    fn.restype = ctypes.c_int
    no_member = int(_define("EMTRAJ_PLAN_E_NO_MEMBER"))
    motor, limits, D = NUMERICAL
    seen = set()
    for lim in (limits, Limits(acceleration=limits.acceleration)):
        for r in (0.5, 0.9, 0.999):
            tf = r * tmin(D, lim.velocity, lim.acceleration, lim.jerk)
            with pytest.raises(_NoRoot) as exc:
                RegenSolver(motor, lim, D, tf).solve()
            expected = f"regenerative planner found no profile structure for this move ({exc.value})"
            buf = (_PlanArc * 64)()
            out = _Out(buf, 64, 0)
            reason = ctypes.create_string_buffer(text)
            st = fn(ctypes.byref(_Motor(motor.inertia, motor.viscous_friction, motor.constant_torque,
                                        motor.resistance, motor.torque_constant, motor.gravity_torque)),
                    ctypes.byref(_Limits(lim.velocity, lim.acceleration, lim.jerk)), ctypes.c_double(D),
                    ctypes.c_double(tf), ctypes.byref(out), reason, ctypes.c_size_t(text))
            assert (st, reason.value.decode(), out.n) == (no_member, expected, 0), (lim, r)
            seen.add(str(exc.value))
    assert seen == {"f(a) and f(b) must have different signs", "no braked-entry structure fits"}


@pytest.mark.slow
def test_special_axes_all_stiff(engine):
    run(engine, special_problems(slow=True), "special with every stiff axis")


@pytest.mark.slow
def test_bench_problems_all(engine):
    run(engine, [_problem(bench_problem(s)) for s in range(BENCH_DEFAULT, BENCH_SLOW)],
        f"bench_problem {BENCH_DEFAULT}-{BENCH_SLOW - 1}")
