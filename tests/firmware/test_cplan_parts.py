"""The C planner's building blocks (firmware/plan) against the Python reference.

Runs the cmocka tests (plain and under ASan + UBSan), then loads the engine's shared library
(`make -C firmware/plan lib`) with ctypes and compares its internal blocks with the Python
functions they mirror at thousands of random points: the arc basis and arc states (bit for
bit: the same formulas in the same order, on the same libm), the closed-form regenerative
energy, the exact integral of max(P, 0), t_min, and the double-S and trapezoid through
`emtraj_plan()` (arcs, energies, case names).

The integral of max(P, 0) on k > 0 arcs is where the two may differ by more than rounding:
both find the sign changes of P in closed form, but a reference that brackets them by
sampling misses a dip narrower than a sample step.  Every case beyond 1e-12 must be one where
the C agrees with an independent dense integral and the Python does not.
"""
from __future__ import annotations

import ctypes
import math
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from emtraj.motion import arcs as A
from emtraj.planners.baselines import plan_double_s, plan_trapezoid
from emtraj.errors import EmtrajError
from emtraj.axis.model import Motor
from emtraj.verify.randomcases import random_problem
from emtraj.planners.regenerative import plan_regenerative
from emtraj.motion.tmin import tmin as py_tmin
from emtraj.axis.limits import Limits, Move
from emtraj.motion.trajectory import Trajectory

from ep_structs import KINDS, CArc, CCoef, CLimits, CMotor, CMove, EpArc

ROOT = Path(__file__).resolve().parents[2]
PLAN = ROOT / "firmware" / "plan"
LIB = PLAN / "build" / "libemtraj_plan.so"

pytestmark = pytest.mark.skipif(shutil.which("gcc") is None or shutil.which("make") is None,
                                reason="needs gcc and make")


def _header_int(name: str) -> int:
    for line in (PLAN / "emtraj_plan.h").read_text().splitlines():
        parts = line.split()
        if len(parts) >= 3 and parts[0] == "#define" and parts[1] == name:
            return int(float(parts[2]))
    raise KeyError(name)


TEXT = _header_int("EMTRAJ_PLAN_TEXT")
MAX_ARCS = _header_int("EMTRAJ_PLAN_MAX_ARCS")


class CResult(ctypes.Structure):
    _fields_ = [("status", ctypes.c_int), ("n_arcs", ctypes.c_uint32), ("tmin", ctypes.c_double),
                ("energy_regen", ctypes.c_double), ("energy_no_regen", ctypes.c_double),
                ("lam", ctypes.c_double), ("fallback", ctypes.c_int),
                ("planner", ctypes.c_char * 24), ("family", ctypes.c_char * 48),
                ("case_name", ctypes.c_char * TEXT), ("reason", ctypes.c_char * TEXT)]


D4 = ctypes.c_double * 4


@pytest.fixture(scope="module")
def lib():
    """The cmocka tests pass (plain and sanitized), and the shared library they build."""
    run = subprocess.run(["make", "-s", "-C", str(PLAN), "test", "test-asan", "lib"],
                         capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stdout[-3000:] + run.stderr[-3000:]
    out = run.stdout + run.stderr
    assert out.count("[  PASSED  ]") >= 2 and "[  FAILED  ]" not in out, out[-3000:]
    so = ctypes.CDLL(str(LIB))
    so.ep_basis.argtypes = [ctypes.c_double] * 3 + [D4]
    so.ep_arc_state.argtypes = [ctypes.POINTER(EpArc), ctypes.c_double, D4]
    so.ep_arc_regen_energy.argtypes = [ctypes.POINTER(EpArc), ctypes.POINTER(CCoef)]
    so.ep_arc_regen_energy.restype = ctypes.c_double
    so.ep_arc_positive_energy.argtypes = [ctypes.POINTER(EpArc), ctypes.POINTER(CMotor)]
    so.ep_arc_positive_energy.restype = ctypes.c_double
    so.ep_tmin.argtypes = [ctypes.c_double] * 4
    so.ep_tmin.restype = ctypes.c_double
    so.emtraj_plan.argtypes = [ctypes.POINTER(CMotor), ctypes.POINTER(CLimits), ctypes.POINTER(CMove),
                               ctypes.c_int, ctypes.c_void_p, ctypes.c_void_p, ctypes.POINTER(CArc),
                               ctypes.c_uint32, ctypes.POINTER(CResult)]
    so.emtraj_plan_abi_version.restype = ctypes.c_int
    assert so.emtraj_plan_abi_version() == _header_int("EMTRAJ_PLAN_ABI_VERSION")
    return so


def c_motor(m: Motor) -> CMotor:
    return CMotor(m.inertia, m.viscous_friction, m.constant_torque, m.resistance, m.torque_constant,
                  m.gravity_torque)


def c_arc(arc: A.Arc) -> EpArc:
    return EpArc(KINDS.index(arc.kind), arc.t0, arc.duration, arc.k, arc.p, arc.v, arc.a, arc.j, arc.scale)


def rel(a, b, scale):
    return abs(a - b) / scale if scale > 0 else abs(a - b)


def test_basis_and_state_bit_identical(lib):
    rng = np.random.default_rng(11)
    out = D4()
    mismatches = 0
    for _ in range(4000):
        k = 0.0 if rng.uniform() < 0.15 else float(10 ** rng.uniform(-3, 3))
        h = float(10 ** rng.uniform(-4, 1))
        E = A.centre_scale(k, h)  # stiff ones held scaled
        s = float(rng.uniform(-h, h))
        lib.ep_basis(k, s, E, out)
        mismatches += list(out) != list(A.basis(k, s, E))
        arc = A.Arc("optimal", 0.0, 2 * h, k, *(float(x) for x in rng.normal(0, 10, 4)), E)
        lib.ep_arc_state(ctypes.byref(c_arc(arc)), s, out)
        mismatches += list(out) != list(arc.state(s))
    assert mismatches == 0


def _planned_arcs(n):
    """Move-frame arcs of regenerative plans of random problems, and their motors."""
    out = []
    for seed in range(n):
        pb = random_problem(seed)
        try:
            traj = plan_regenerative(pb.motor, pb.limits, pb.move)
        except EmtrajError:
            continue
        d = pb.move.direction
        m = pb.motor.in_move_frame(d)
        out += [(m, A.Arc(a.kind, a.t0, a.duration, a.k, d * a.p, d * a.v, d * a.a, d * a.j))
                for a in traj.arcs]
    return out


def _random_arcs(n, rng):
    """Synthetic arcs: random motors and centre states, k d up to 40."""
    out = []
    for _ in range(n):
        m = Motor(float(10 ** rng.uniform(-6, -3)),
                  0.0 if rng.uniform() < 0.1 else float(10 ** rng.uniform(-7, -3)),
                  float(rng.uniform(-1e-3, 1e-2)), float(10 ** rng.uniform(-1, 2)),
                  float(10 ** rng.uniform(-2, 0)))
        k = 0.0 if rng.uniform() < 0.2 else float(10 ** rng.uniform(-2, 3))
        d = float(10 ** rng.uniform(-3, 0))
        if k * d > 40.0:
            d = 40.0 / k * float(rng.uniform(0.01, 1.0))
        kind = "optimal" if k > 0 else str(rng.choice(["jerk_up", "accel", "cruise"]))
        out.append((m, A.Arc(kind, 0.0, d, k, *(float(x) for x in rng.normal(0, [1, 10, 100, 1000])))))
    return out


def _dense_positive(m: Motor, arc: A.Arc, n=400001):
    s = np.linspace(-0.5 * arc.duration, 0.5 * arc.duration, n)
    _, v, a, _ = arc.state_v(s)
    P = m.power(v, a)
    return float(np.trapezoid(np.maximum(P, 0.0), s)), float(np.trapezoid(np.abs(P), s))


def test_energies_match_the_reference(lib):
    rng = np.random.default_rng(5)
    cases = _planned_arcs(150) + _random_arcs(2500, rng)
    assert len(cases) > 3000
    worst_regen = worst_pos = 0.0
    missed_by_python = 0
    for m, arc in cases:
        cm, ca, c = c_motor(m), c_arc(arc), m.coefficients
        scale = abs(arc.regen_energy(c)) + 1e-300
        e_c = lib.ep_arc_regen_energy(ctypes.byref(ca), ctypes.byref(CCoef(c.R, c.Q, c.alpha, c.beta,
                                                                            c.gamma, c.delta)))
        worst_regen = max(worst_regen, rel(e_c, arc.regen_energy(c), scale))
        tr = Trajectory([arc], m, Limits(), Move(0.0, 1.0, arc.duration), "x", "x", 0.0)
        p_py = tr.energy(False)
        p_c = lib.ep_arc_positive_energy(ctypes.byref(ca), ctypes.byref(cm))
        pscale = max(abs(p_py), abs(tr.energy(True)), 1e-300)
        err = rel(p_c, p_py, pscale)
        if err > 1e-12:
            # the reference's sampling missed a sign change: the dense integral decides
            dense, abs_int = _dense_positive(m, arc)
            assert rel(p_c, dense, abs_int) < 1e-8, (m, arc, p_c, p_py, dense)
            assert rel(p_py, dense, abs_int) > 1e-8, (m, arc, p_c, p_py, dense)
            missed_by_python += 1
        else:
            worst_pos = max(worst_pos, err)
    assert worst_regen < 1e-12, worst_regen
    assert worst_pos < 1e-12, worst_pos
    assert missed_by_python < 0.03 * len(cases)


def test_narrow_dip_is_found(lib):
    """A negative-power dip 1/125 of the arc wide, narrower than a sampling step of 1/48
    (firmware/tests/test_plan.c builds the same arc and checks it against Simpson): the C
    and the reference both count it, as the dense integral does."""
    m = Motor(2.08e-6, 3.37e-7, 2e-3, 53.9, 5.18e-2)
    kr = m.resistance / m.torque_constant ** 2
    k, d, s_dip, hw, cw = 4.0, 0.1, 0.013, 4e-4, 4000.0
    w0, w1, w2 = cw * (s_dip ** 2 - hw ** 2), -2 * cw * s_dip, 2 * cw
    v = a = j = 0.0
    for _ in range(50):  # the centre state whose w = v + kr tau has those coefficients
        t0 = m.inertia * a + m.viscous_friction * v + m.constant_torque
        t1 = m.inertia * j + m.viscous_friction * a
        t2 = m.inertia * k * k * a + m.viscous_friction * j
        v, a, j = w0 - kr * t0, w1 - kr * t1, w2 - kr * t2
    arc = A.Arc("optimal", 0.0, d, k, 0.0, v, a, j)
    tr = Trajectory([arc], m, Limits(), Move(0.0, 1.0, d), "x", "x", 0.0)
    dense, abs_int = _dense_positive(m, arc)
    s = np.linspace(-0.5 * d, 0.5 * d, 400001)
    _, vs, acs, _ = arc.state_v(s)
    assert float(np.trapezoid(np.minimum(m.power(vs, acs), 0.0), s)) < -1e-7 * abs_int  # it matters
    p_c = lib.ep_arc_positive_energy(ctypes.byref(c_arc(arc)), ctypes.byref(c_motor(m)))
    assert rel(p_c, dense, abs_int) < 1e-10
    assert rel(tr.energy(False), dense, abs_int) < 1e-10


def test_narrow_dip_of_a_planned_move(lib):
    """A regenerative optimum with P < 0 only on 0.0471-0.0476 s of 0.0917 s (down to -1.9 mW
    against a peak of 18 W): the C's integral of max(P, 0) exceeds that of P by the dip's
    area, as a dense integral says (a sampling scan missed it)."""
    m = Motor(0.0005798457021794742, 0.0014008451423965721, 0.0, 12.290911544292022, 0.07949804968830972)
    lim = Limits(10.333747883142959, 160.83377049240715, 7440.274121058222)
    mv = Move(19.523507451861278, 19.701440794458946, 0.09166110209484823)
    st, res, arcs = _plan_c(lib, m, lim, mv, 0)
    assert st == 0, res.reason
    world = [A.Arc(KINDS[a.kind], a.t0, a.duration, a.k, a.p, a.v, a.a, a.j) for a in arcs[:res.n_arcs]]
    traj = Trajectory(world, m, lim, mv, "regenerative", "", 0.0)
    t = np.linspace(0.0, mv.duration, 400001)
    P = traj.power(t)
    dip = float(np.trapezoid(np.maximum(P, 0.0), t) - np.trapezoid(P, t))
    assert 5e-7 < dip < 7e-7
    assert res.energy_no_regen - res.energy_regen == pytest.approx(dip, rel=1e-4)


def test_tiny_rate_arc(lib):
    """k h = 3.7e-7: in the z = e^{k s} form of the two factors the coefficients cancel
    (j_c/k^2 ~ 2e15 v_c) and a root of w can be lost; the C (sigma form) keeps it."""
    m = Motor(0.00019155645004827331, 1.417421503702842e-05, 0.009808824435238884,
              0.561640494033579, 0.5695682078059873)
    arc = A.Arc("optimal", 0.0, 0.3995372913510707, 1.857291633999426e-06, 0.0,
                0.25303775671971634, 25.880910402454287, -5936.938071497456)
    dense, abs_int = _dense_positive(m, arc)
    p_c = lib.ep_arc_positive_energy(ctypes.byref(c_arc(arc)), ctypes.byref(c_motor(m)))
    assert rel(p_c, dense, abs_int) < 1e-9


def test_tmin_matches(lib):
    rng = np.random.default_rng(3)
    worst = 0.0
    for _ in range(3000):
        D = float(10 ** rng.uniform(-3, 3)) * float(rng.choice([-1, 1]))
        lims = [float(10 ** rng.uniform(-1, 5)) if rng.uniform() < 0.7 else math.inf for _ in range(3)]
        ref = py_tmin(D, *lims)
        got = lib.ep_tmin(D, *lims)
        worst = max(worst, rel(got, ref, abs(ref)) if ref else abs(got))
    assert worst < 1e-15, worst


def _plan_c(lib, m, lim, mv, profile):
    arcs = (CArc * MAX_ARCS)()
    res = CResult()
    c_lim = CLimits(lim.velocity, lim.acceleration, lim.jerk)
    ws = (ctypes.c_double * (_header_int("EMTRAJ_PLAN_WORKSPACE_BYTES") // 8))()  # the planner's scratch
    st = lib.emtraj_plan(ctypes.byref(c_motor(m)), ctypes.byref(c_lim),
                         ctypes.byref(CMove(mv.start, mv.end, mv.duration)), profile, None, ws, arcs,
                         MAX_ARCS, ctypes.byref(res))
    return st, res, arcs


def test_baselines_match_through_the_entry_point(lib):
    """The double-S and the trapezoid of random problems: the same arcs, energies and names."""
    worst_e = worst_arc = 0.0
    planned = 0
    for seed in range(300):
        pb = random_problem(seed)
        for profile, plan in ((2, plan_double_s), (3, plan_trapezoid)):
            try:
                ref = plan(pb.motor, pb.limits, pb.move)
            except EmtrajError as exc:
                st, res, _ = _plan_c(lib, pb.motor, pb.limits, pb.move, profile)
                assert st != 0 and res.reason.decode() == str(exc), (seed, profile)
                continue
            st, res, arcs = _plan_c(lib, pb.motor, pb.limits, pb.move, profile)
            assert st == 0, (seed, profile, res.reason)
            planned += 1
            assert res.case_name.decode() == ref.case
            assert res.planner.decode() == ref.planner
            assert res.n_arcs == len(ref.arcs)
            for ca, pa in zip(arcs[:res.n_arcs], ref.arcs):
                assert KINDS[ca.kind] == pa.kind
                for f in ("t0", "duration", "k", "p", "v", "a", "j"):
                    worst_arc = max(worst_arc, rel(getattr(ca, f), getattr(pa, f),
                                                   max(abs(getattr(pa, f)), 1e-300)))
            for got, want in ((res.energy_regen, ref.energy(True)), (res.energy_no_regen, ref.energy(False))):
                worst_e = max(worst_e, rel(got, want, max(abs(want), 1e-300)))
            assert res.tmin == pytest.approx(ref.tmin, rel=1e-15, abs=0.0)
    assert planned > 500
    assert worst_arc < 1e-12, worst_arc
    assert worst_e < 1e-12, worst_e


def test_refusals_match(lib):
    """require_feasible and check_rate: the same status and the same message as Python."""
    m = Motor(2.08e-6, 3.37e-7, 7.03e-5, 53.9, 5.18e-2)
    lim = Limits(130.0, 350.0, 8000.0)
    mv = Move(0.0, 230.0, 2.0)
    st, res, _ = _plan_c(lib, m, lim, mv, 0)
    with pytest.raises(EmtrajError) as exc:
        plan_regenerative(m, lim, mv)
    assert st == 2 and res.reason.decode() == str(exc.value)
    assert res.tmin == py_tmin(230.0, 130.0, 350.0, 8000.0)
    stiff = Motor(1e-6, 1.0, 0.0, 1.0, 1.0)
    mv = Move(0.0, 1.0, 10.0)
    st, res, _ = _plan_c(lib, stiff, Limits(), mv, 0)
    with pytest.raises(EmtrajError) as exc:
        plan_regenerative(stiff, Limits(), mv)
    assert st == 3 and res.reason.decode() == str(exc.value)
