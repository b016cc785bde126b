"""The C planner engine (firmware/plan) behind emtraj.plan(): its binding, its parity with the
Python reference, and a Ruckig-style scale test.

* The arc table the C writes has firmware/core's emtraj_arc_t layout in a double build
  (compiled offsets of both headers, and the ctypes mirror).
* Parity, through the public path (`emtraj.planners.plan_move(..., engine=...)`): the same
  refusals (exception class and message), the same family (or energies tied to 1e-9), the C's
  energy within 1e-9 relative of the Python reference's or cheaper, boundary conditions and
  limits to 1e-9 (`Trajectory.violations`, in Python, on the C's arcs), and the C's own exact
  energies equal to the Python integrals of the same arcs.
* Scale: seeded random problems (`randomcases.bench_problem(seed)`: hobby motors to kW servos,
  hoists, F = 0, C = 0, both directions, each limit on or off, tf/t_min - 1 log-uniform from
  1e-4 to 19) planned by the C engine both ways it plans today (the regenerative optimum and
  the double-S of the exact duration).  Every one must hold its boundary conditions and limits
  to 1e-9 and the optimum must cost no more than the double-S (1e-12 relative).  A failure
  names the seed and the axis.
"""
from __future__ import annotations

import ctypes
import json
import math
import shutil
import subprocess
import sys
import time
from dataclasses import replace

import pytest

from conftest import EXAMPLES, LAB_LIMITS, LAB_MOTOR, NUMERICAL_LIMITS, NUMERICAL_MOTOR, ROOT

from emtraj.planners import cengine as cplan
from emtraj.planners.axisfile import load_axis
from emtraj.errors import EmtrajError
from emtraj.planners import C_PLANNERS, plan, plan_move
from emtraj.verify.randomcases import bench_problem, random_problem
from emtraj.axis.limits import Limits, Move
from emtraj.motion.trajectory import arcs_energy

TOL = 1e-9  # boundary conditions, limits, energies (relative)
TIE = 1e-9  # two families whose energies differ by less than this are the same optimum


@pytest.fixture(scope="module", autouse=True)
def _engine():
    """The C engine must be built (pip install builds it); otherwise every test here fails with
    the binding's own message."""
    cplan.engine()


def test_library_is_current():
    """In a source checkout the library must be built from the sources in the tree (the parity
    tests below are about the C that is there)."""
    stale = cplan.stale_sources(cplan.library_path())
    assert not stale, (f"the C engine is older than {', '.join(stale)}: rebuild it "
                       f"(python3 setup.py build_ext --inplace, or pip install -e .)")


# -- the arc layout ------------------------------------------------------------------------------

LAYOUT_C = r"""
#include <stddef.h>
#include <stdio.h>
#include "emtraj_plan.h"
#include "emtraj_traj.h"
#define F(T, f) printf(#f " %zu %zu\n", offsetof(T, f), sizeof(((T *)0)->f))
int main(void) {
    printf("size %zu %zu\n", sizeof(emtraj_plan_arc_t), sizeof(emtraj_arc_t));
    F(emtraj_plan_arc_t, t0); F(emtraj_plan_arc_t, tmid); F(emtraj_plan_arc_t, duration);
    F(emtraj_plan_arc_t, k); F(emtraj_plan_arc_t, p); F(emtraj_plan_arc_t, v);
    F(emtraj_plan_arc_t, a); F(emtraj_plan_arc_t, j); F(emtraj_plan_arc_t, kind);
    F(emtraj_arc_t, t0); F(emtraj_arc_t, tmid); F(emtraj_arc_t, duration);
    F(emtraj_arc_t, k); F(emtraj_arc_t, p); F(emtraj_arc_t, v);
    F(emtraj_arc_t, a); F(emtraj_arc_t, j); F(emtraj_arc_t, kind);
    return 0;
}
"""


@pytest.mark.skipif(shutil.which("gcc") is None, reason="gcc is not installed")
def test_arc_layout_equals_firmware_core_in_a_double_build(tmp_path):
    src = tmp_path / "layout.c"
    src.write_text(LAYOUT_C)
    exe = tmp_path / "layout"
    subprocess.run(["gcc", "-std=c99", "-Wall", "-Wextra", "-Werror", "-I", str(ROOT / "firmware" / "plan"),
                    "-I", str(ROOT / "firmware" / "core"), str(src), "-o", str(exe)], check=True)
    lines = subprocess.run([str(exe)], check=True, capture_output=True, text=True).stdout.split("\n")
    size_plan, size_core = map(int, lines[0].split()[1:])
    rows = [ln.split() for ln in lines[1:] if ln]
    plan_rows, core_rows = rows[:9], rows[9:]
    assert size_plan == size_core == cplan.ctypes.sizeof(cplan.CArc)
    assert plan_rows == core_rows  # field for field: name, offset, size
    for name, off, size in plan_rows:
        field = getattr(cplan.CArc, name)
        assert (field.offset, field.size) == (int(off), int(size)), name


def test_arc_kind_codes_are_the_generated_enum():
    """EMTRAJ_PLAN_ARC_* in the header, in the order of motion.arcs.ARC_KINDS (the generated enum)."""
    from emtraj.motion.arcs import ARC_KINDS
    header = (ROOT / "firmware" / "plan" / "emtraj_plan.h").read_text()
    for code, name in enumerate(ARC_KINDS):
        assert f"#define EMTRAJ_PLAN_ARC_{name.upper()} {code}" in header, name
    assert "short" in ARC_KINDS and ARC_KINDS.index("short") == 8


# -- the binding -----------------------------------------------------------------------------------

def _defines(header: str) -> dict:
    import re
    return {m.group(1): m.group(2) for m in re.finditer(r"^#define (EMTRAJ_\w+) (\S+)", header, re.M)}


def test_binding_constants_are_the_header_s():
    d = _defines((ROOT / "firmware" / "plan" / "emtraj_plan.h").read_text())
    assert int(d["EMTRAJ_PLAN_ABI_VERSION"]) == cplan.ABI_VERSION
    assert int(d["EMTRAJ_PLAN_MAX_ARCS"]) == cplan.MAX_ARCS
    assert int(d["EMTRAJ_PLAN_WORKSPACE_BYTES"]) == cplan.WORKSPACE_BYTES == ctypes.sizeof(cplan.CWorkspace)
    assert int(d["EMTRAJ_PLAN_TEXT"]) == cplan.TEXT
    assert int(d["EMTRAJ_PLAN_OK"]) == cplan.STATUS_OK
    for name, code in cplan.PROFILE_CODES.items():
        assert int(d["EMTRAJ_PROFILE_" + name.upper().replace("-", "_")]) == code
    statuses = {int(v): k for k, v in d.items() if k.startswith("EMTRAJ_PLAN_E_")}
    assert sorted(statuses) == sorted(cplan.STATUS_ERRORS)
    for code, (name, _) in cplan.STATUS_ERRORS.items():
        assert statuses[code] == "EMTRAJ_PLAN_E_" + name.upper().replace(" ", "_"), code


def test_abi_version_is_checked(monkeypatch):
    eng = cplan.engine()
    assert eng.lib.emtraj_plan_abi_version() == cplan.ABI_VERSION
    header = (ROOT / "firmware" / "plan" / "emtraj_plan.h").read_text()
    assert f"#define EMTRAJ_PLAN_ABI_VERSION {cplan.ABI_VERSION}\n" in header
    abi = cplan.ABI_VERSION
    monkeypatch.setattr(cplan, "ABI_VERSION", abi + 1)
    with pytest.raises(EmtrajError, match=rf"ABI version {abi}, this emtraj expects {abi + 1}: the library is stale"):
        cplan._Engine(eng.path)


def test_missing_library_names_the_fix(monkeypatch):
    monkeypatch.setattr(cplan, "_ENGINE", None)
    monkeypatch.setattr(cplan, "library_path", lambda: None)
    axis = load_axis(EXAMPLES / "numerical_200ms.toml")
    with pytest.raises(EmtrajError, match=r"not built .*C compiler.*--engine python"):
        plan(axis, engine="c")
    assert plan(axis, engine="python").meta.engine == "python"  # the reference still plans


def test_default_engine_and_meta():
    axis = load_axis(EXAMPLES / "numerical_185ms.toml")
    tr = plan(axis)
    assert tr.meta.engine == "c" and tr.planner == "regenerative"
    assert 0.0 < tr.meta.solve_time_s < 0.05
    # the energies are the engine's own (those of the library's energy function on its arcs)
    assert (tr.energy(True), tr.energy(False)) == cplan.energies_c(tr)
    assert isinstance(tr.meta.family, str) and tr.meta.family
    assert tr.meta.fallback is None and not tr.meta.optimal_by_bound
    for profile in ("double-s", "trapezoid"):
        b = plan(axis, profile=profile)
        assert (b.meta.engine, b.planner) == ("c", profile)
    lab = load_axis(EXAMPLES / "lab_flywheel.toml")  # a dissipative drive
    assert plan(lab, profile="double-s").meta.engine == "c"
    tr = plan(lab)
    assert (tr.meta.engine, tr.planner, tr.meta.fallback) == ("c", "dissipative", None)
    assert plan(lab, engine="python").meta.engine == "python"


def test_tmin_and_energies_of_the_library():
    from emtraj.motion.tmin import tmin
    for lim in (NUMERICAL_LIMITS, LAB_LIMITS, Limits(math.inf, 350.0, math.inf), Limits(130.0, math.inf, 8000.0)):
        for D in (0.01, 1.0, 44.0, 230.0):
            assert cplan.tmin_c(D, lim) == pytest.approx(tmin(D, lim.velocity, lim.acceleration, lim.jerk),
                                                         rel=1e-14)
    tr = plan_move(LAB_MOTOR, LAB_LIMITS, Move(0.0, 230.0, 2.3), "regenerative", "python")
    er, en = cplan.energies_c(tr)
    assert er == pytest.approx(tr.energy(True), rel=1e-12)
    assert en == pytest.approx(tr.energy(False), rel=1e-9)


# -- parity -------------------------------------------------------------------------------------------

def _axis_text(motor, limits, move) -> str:
    fin = lambda x: repr(x) if math.isfinite(x) else "no limit"  # noqa: E731
    return (f"Motor(inertia={motor.inertia!r}, viscous_friction={motor.viscous_friction!r}, "
            f"constant_torque={motor.constant_torque!r}, resistance={motor.resistance!r}, "
            f"torque_constant={motor.torque_constant!r}, gravity_torque={motor.gravity_torque!r}); "
            f"limits velocity {fin(limits.velocity)}, acceleration {fin(limits.acceleration)}, "
            f"jerk {fin(limits.jerk)}; Move({move.start!r}, {move.end!r}, {move.duration!r})")


def _family(traj) -> str | None:
    """The structure family the Python reference chose (regen: its solution's structure)."""
    if traj.meta.family is not None:
        return traj.meta.family
    sol = traj.meta.solution
    return sol.structure if sol is not None else None


def _fresh_energies(traj):
    """The Python integrals of a trajectory's arcs (not the engine's cached values)."""
    return tuple(arcs_energy(traj.arcs, traj.motor, regen, traj.move.direction) for regen in (True, False))


def compare(motor, limits, move, planner, where=""):
    """Plan with both engines; assert parity; return the tolerance class of the agreement:
    "refused alike", "equal to 1e-12", "within 1e-9", "C cheaper"."""
    tag = f"{planner} {where}: {_axis_text(motor, limits, move)}"
    outs = {}
    for eng in ("python", "c"):
        try:
            outs[eng] = plan_move(motor, limits, move, planner, eng)
        except EmtrajError as exc:
            outs[eng] = exc
    py, c = outs["python"], outs["c"]
    if isinstance(py, Exception) or isinstance(c, Exception):
        assert type(py) is type(c), f"{tag}: python {py!r}, C {c!r}"
        assert str(py) == str(c), f"{tag}: messages differ"
        return "refused alike"
    assert c.meta.engine == "c" and py.meta.engine == "python"
    assert c.planner == py.planner, tag
    assert c.tmin == pytest.approx(py.tmin, rel=1e-12, abs=0.0), tag
    assert abs(c.duration - move.duration) == 0.0
    errs = c.violations(TOL, check_limits=planner != "trapezoid")
    assert not errs, f"{tag}: {errs}"
    # the engine's exact energies are the integrals of its arcs
    fr, fn = _fresh_energies(c)
    scale = max(abs(fr), abs(fn), 1e-300)
    assert abs(c.energy(True) - fr) <= TOL * scale, f"{tag}: C regen energy {c.energy(True)!r}, Python {fr!r}"
    assert abs(c.energy(False) - fn) <= TOL * scale, f"{tag}: C no-regen energy {c.energy(False)!r}, Python {fn!r}"
    regen = planner != "dissipative"
    ec, ep = c.energy(regen), py.energy(regen)
    scale = max(abs(ep), 1e-300)
    fam_c, fam_p = c.meta.family, _family(py)
    assert ec <= ep + TOL * scale, f"{tag}: C {ec!r} J above the Python reference {ep!r} J " \
                                   f"({(ec - ep) / scale:.3g} relative; families {fam_c!r}, {fam_p!r})"
    if planner in ("regenerative", "dissipative") and fam_p is not None:
        assert fam_c == fam_p or abs(ec - ep) <= TIE * scale, \
            f"{tag}: family {fam_c!r} (C) against {fam_p!r} (Python), energies {ec!r}, {ep!r}"
    if planner not in ("regenerative", "dissipative"):  # a baseline is one profile: both energies agree
        for acc in (True, False):
            a, b = c.energy(acc), py.energy(acc)
            assert abs(a - b) <= TOL * max(abs(b), 1e-300), f"{tag}: {'regen' if acc else 'no-regen'} {a!r}, {b!r}"
    if ec < ep - TOL * scale:
        return "C cheaper"
    return "equal to 1e-12" if abs(ec - ep) <= 1e-12 * scale else "within 1e-9"


GRAVITY_MOTOR = replace(LAB_MOTOR, constant_torque=4e-4, gravity_torque=3e-4)
STIFF_MOTOR = replace(NUMERICAL_MOTOR, viscous_friction=0.4)  # lambda ~ 2.6e3 1/s

NAMED = {
    # (motor, limits, move)
    "numerical 0.20 s": (NUMERICAL_MOTOR, NUMERICAL_LIMITS, Move(0.0, 44.0, 0.20)),
    "numerical 0.185 s": (NUMERICAL_MOTOR, NUMERICAL_LIMITS, Move(0.0, 44.0, 0.185)),
    "numerical, negative": (NUMERICAL_MOTOR, NUMERICAL_LIMITS, Move(10.0, -34.0, 0.20)),
    "lab": (LAB_MOTOR, LAB_LIMITS, Move(0.0, 230.0, 2.3)),
    "lab, negative": (LAB_MOTOR, LAB_LIMITS, Move(230.0, 0.0, 2.3)),
    "no limits": (NUMERICAL_MOTOR, Limits(), Move(0.0, 44.0, 0.3)),
    "velocity limit alone": (LAB_MOTOR, Limits(130.0, math.inf, math.inf), Move(0.0, 230.0, 2.3)),
    "acceleration limit alone": (LAB_MOTOR, Limits(math.inf, 350.0, math.inf), Move(0.0, 230.0, 2.3)),
    "jerk limit alone": (LAB_MOTOR, Limits(math.inf, math.inf, 8000.0), Move(0.0, 230.0, 2.3)),
    "F = 0": (replace(NUMERICAL_MOTOR, viscous_friction=0.0), NUMERICAL_LIMITS, Move(0.0, 44.0, 0.25)),
    "F = 0, C > 0": (replace(LAB_MOTOR, viscous_friction=0.0), LAB_LIMITS, Move(0.0, 230.0, 2.3)),
    "hoist up": (GRAVITY_MOTOR, LAB_LIMITS, Move(0.0, 200.0, 2.3)),
    "hoist down": (GRAVITY_MOTOR, LAB_LIMITS, Move(200.0, 0.0, 2.3)),
    "stiff": (STIFF_MOTOR, NUMERICAL_LIMITS, Move(0.0, 44.0, 0.5)),
    "zero length": (LAB_MOTOR, LAB_LIMITS, Move(3.0, 3.0, 1.0)),
    "zero length, hoist": (GRAVITY_MOTOR, LAB_LIMITS, Move(0.0, 0.0, 2.0)),
    # refusals (and the near-t_min moves, below)
    "lambda tf out of range": (replace(NUMERICAL_MOTOR, viscous_friction=1.0), NUMERICAL_LIMITS,
                               Move(0.0, 44.0, 5.0)),
}


def _near_tmin(motor, limits, move, factor):
    from emtraj.motion.tmin import tmin
    tm = tmin(abs(move.distance), limits.velocity, limits.acceleration, limits.jerk)
    return motor, limits, Move(move.start, move.end, tm * factor)


NAMED["near t_min"] = _near_tmin(NUMERICAL_MOTOR, NUMERICAL_LIMITS, Move(0.0, 44.0, 1.0), 1.0 + 1e-6)
NAMED["near t_min, 1.017"] = _near_tmin(NUMERICAL_MOTOR, NUMERICAL_LIMITS, Move(0.0, 44.0, 1.0), 1.017)
NAMED["lab near t_min"] = _near_tmin(LAB_MOTOR, LAB_LIMITS, Move(0.0, 230.0, 1.0), 1.0 + 1e-9)
NAMED["at t_min"] = _near_tmin(NUMERICAL_MOTOR, NUMERICAL_LIMITS, Move(0.0, 44.0, 1.0), 1.0)


@pytest.mark.parametrize("planner", C_PLANNERS)
@pytest.mark.parametrize("name", sorted(NAMED))
def test_parity_named(name, planner):
    motor, limits, move = NAMED[name]
    verdict = compare(motor, limits, move, planner, name)
    refused = name == "at t_min" or (name == "lambda tf out of range" and planner in ("regenerative", "dissipative")) or (
        planner == "double-s" and not (math.isfinite(limits.acceleration) or math.isfinite(limits.jerk)))
    assert (verdict == "refused alike") == refused, (name, verdict)


def test_parity_refusals_have_the_same_message():
    """Infeasible moves and unplannable inputs: the same exception and the same words."""
    lab = (LAB_MOTOR, LAB_LIMITS)
    for planner in C_PLANNERS:
        for move in (Move(0.0, 230.0, 0.5), Move(0.0, -230.0, 0.5)):
            assert compare(*lab, move, planner) == "refused alike"
    # a double-S needs an acceleration or a jerk limit
    assert compare(LAB_MOTOR, Limits(130.0, math.inf, math.inf), Move(0.0, 230.0, 2.3), "double-s") == \
        "refused alike"
    # tau_a out of (0, 0.5]
    for tau in (0.0, 0.7):
        outs = []
        for eng in ("python", "c"):
            with pytest.raises(EmtrajError) as exc:
                plan_move(LAB_MOTOR, LAB_LIMITS, Move(0.0, 230.0, 2.3), "trapezoid", eng, tau_a=tau)
            outs.append((type(exc.value), str(exc.value)))
        assert outs[0] == outs[1]


# The 200 random test problems and the 2,000 bench problems (the slow set has all 2,200).
RANDOM_SEEDS = range(200)
BENCH_SEEDS = range(2000)
DEFAULT_RANDOM = RANDOM_SEEDS[::4]  # 50
DEFAULT_BENCH = BENCH_SEEDS[::8]  # 250


# The sweeps plan every C planner but the dissipative one, whose Python reference takes 0.05-1 s a
# plan: its parity over the bench and random problems is tests/planners/test_cplan_dissip.py's.
SWEPT = tuple(p for p in C_PLANNERS if p != "dissipative")


def _sweep(problems, planners=SWEPT):
    """compare() on every problem and planner; prints the counts by tolerance class (and the
    problems where the C is cheaper), then fails with every disagreement found."""
    counts, failures = {}, []
    for where, p in problems:
        for planner in planners:
            try:
                v = compare(p.motor, p.limits, p.move, planner, where)
            except AssertionError as exc:
                v = "DISAGREE"
                failures.append(str(exc).split("\n")[0])
            counts.setdefault(planner, {}).setdefault(v, []).append(where)
    lines = []
    for planner, by in counts.items():
        lines.append(f"{planner}: " + ", ".join(f"{k} {len(v)}" for k, v in sorted(by.items())))
        if "C cheaper" in by:
            lines.append(f"  C cheaper: {', '.join(by['C cheaper'])}")
    print("\nparity counts by tolerance\n" + "\n".join(lines))
    assert not failures, f"{len(failures)} disagreements:\n" + "\n".join(failures)
    return counts


def _problems(random_seeds, bench_seeds):
    return ([(f"random_problem({s})", random_problem(s)) for s in random_seeds]
            + [(f"bench_problem({s})", bench_problem(s)) for s in bench_seeds])


def test_parity_on_random_and_bench_problems():
    counts = _sweep(_problems(DEFAULT_RANDOM, DEFAULT_BENCH))
    n = len(DEFAULT_RANDOM) + len(DEFAULT_BENCH)
    for planner in SWEPT:
        assert sum(len(v) for v in counts[planner].values()) == n


@pytest.mark.slow
def test_parity_on_all_2200_problems():
    counts = _sweep(_problems(RANDOM_SEEDS, BENCH_SEEDS))
    for planner in SWEPT:
        assert sum(len(v) for v in counts[planner].values()) == 2200


# -- scale ----------------------------------------------------------------------------------------------

SCALE_FIRST_SEED = 0
SCALE_DEFAULT = 20_000
SCALE_SLOW = 200_000


def _scale(n, first_seed=SCALE_FIRST_SEED, python_checked=None):
    """Plan n problems with the C engine, regenerative and double-S; return the counts.  Every
    plan is checked by the C before it returns; `python_checked` of them (evenly spaced; all by
    default) are checked again here, in Python (Trajectory.violations on the returned arcs)."""
    python_checked = n if python_checked is None else python_checked
    every = max(1, n // python_checked)
    counts = {"planned": 0, "out of range": 0, "no double-S": 0, "checked in Python": 0}
    t0 = time.perf_counter()
    for i in range(n):
        seed = first_seed + i
        p = bench_problem(seed)
        where = f"seed {seed} (emtraj.verify.randomcases.bench_problem({seed})): {_axis_text(p.motor, p.limits, p.move)}"
        try:
            opt = plan_move(p.motor, p.limits, p.move, "regenerative", "c")
        except EmtrajError as exc:
            lam_tf = p.motor.coefficients.lam * p.move.duration
            assert lam_tf > 2e4 and "exceeds" in str(exc), f"{where}: {exc}"
            counts["out of range"] += 1
            continue
        plans = [opt]
        if math.isfinite(p.limits.acceleration) or math.isfinite(p.limits.jerk):
            ds = plan_move(p.motor, p.limits, p.move, "double-s", "c")
            e_opt, e_ds = opt.energy(True), ds.energy(True)
            assert e_opt <= e_ds + 1e-12 * abs(e_ds), f"{where}: optimum {e_opt!r} J above the double-S {e_ds!r} J"
            plans.append(ds)
        else:  # a velocity limit alone: no double-S
            counts["no double-S"] += 1
        if i % every == 0:
            for tr in plans:
                errs = tr.violations(TOL)
                assert not errs, f"{where}: {tr.planner}: {errs}"
            counts["checked in Python"] += 1
        counts["planned"] += 1
    counts["seconds"] = time.perf_counter() - t0
    print(f"\nscale: {counts}")
    return counts


def test_scale_20000_problems():
    c = _scale(SCALE_DEFAULT)  # about 10 s on this machine
    assert c["planned"] + c["out of range"] == SCALE_DEFAULT == c["checked in Python"] + c["out of range"]
    assert c["out of range"] < 0.01 * SCALE_DEFAULT


@pytest.mark.slow
def test_scale_200000_problems():
    c = _scale(SCALE_SLOW)
    assert c["planned"] + c["out of range"] == SCALE_SLOW == c["checked in Python"] + c["out of range"]


# -- the command line ---------------------------------------------------------------------------------

def run(*args):
    return subprocess.run([sys.executable, "-m", "emtraj", *map(str, args)], capture_output=True, text=True)


@pytest.mark.parametrize("engine", ["c", "python"])
def test_plan_json_names_the_engine(engine):
    r = run("plan", EXAMPLES / "numerical_185ms.toml", "--json", "--engine", engine)
    assert r.returncode == 0, r.stderr
    d = json.loads(r.stdout)
    assert d["engine"] == engine
    assert d["energy_regen_J"] == pytest.approx(14.6538912367, rel=1e-9)
    assert 0.0 < d["solve_time_s"] < (0.01 if engine == "c" else 1.0)


def test_plan_default_engine_and_dissipative_on_c():
    r = run("plan", EXAMPLES / "numerical_200ms.toml", "--json")
    assert r.returncode == 0 and json.loads(r.stdout)["engine"] == "c"
    r = run("plan", EXAMPLES / "lab_flywheel.toml", "--json")
    assert r.returncode == 0 and json.loads(r.stdout)["engine"] == "c"  # dissipative, on the C too
    r = run("plan", EXAMPLES / "lab_flywheel.toml", "--json", "--engine", "python")
    assert r.returncode == 0 and json.loads(r.stdout)["engine"] == "python"
    r = run("plan", EXAMPLES / "lab_flywheel.toml", "--engine", "rust")
    assert r.returncode == 2


def test_plan_text_names_the_engine():
    r = run("plan", EXAMPLES / "numerical_200ms.toml", "--engine", "python")
    assert r.returncode == 0 and "by the Python engine" in r.stdout
    r = run("plan", EXAMPLES / "numerical_200ms.toml")
    assert r.returncode == 0 and "by the C engine" in r.stdout


def test_verify_takes_the_engine():
    pytest.importorskip("casadi")
    r = run("verify", EXAMPLES / "numerical_200ms.toml", "--engine", "c", "--intervals", "60", "--tolerance",
            "100", "--json")
    assert r.returncode == 0, r.stderr
    d = json.loads(r.stdout)
    assert d["regenerative"]["planner"]["engine"] == "c"
    assert d["dissipative"]["planner"]["energy_J"] > 0.0  # planned by the C engine too


def test_bench_takes_the_engine(tmp_path):
    r = run("bench", "--problems", "4", "--referee", "0", "--jobs", "1", "--quiet", "--engine", "python",
            "--compare", "2", "--out", tmp_path, "--json")
    assert r.returncode == 0, r.stderr
    d = json.loads(r.stdout)
    assert d["engines"]["main"] == "python"
    assert {row["engine"] for row in d["engines"]["rows"]} == {"c", "python"}
    records = json.loads((tmp_path / "bench.json").read_text())["records"]
    assert [r["regenerative"]["engine"] for r in records] == ["python"] * 4
    compared = [r["seed"] for r in records if "engines" in r]
    assert compared == [0, 2]  # evenly spaced
    assert all(r["engines"]["regenerative"]["c"]["status"] == "ok" for r in records if "engines" in r)
    assert sum(q["paired"] for q in d["engines"]["ratios"] if q["planner"] == "regenerative") == 2
