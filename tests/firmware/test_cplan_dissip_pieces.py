"""The C dissipative planner's geometry (firmware/plan/emtraj_plan_dissip_pieces.c) against
the Python reference (emtraj.planners.dissipative.DissipSolver and the member builders), through ctypes.

The test library (`make -C firmware/plan pieces-lib`) holds the engine's blocks and thin
wrappers (firmware/tests/dissip_pieces_ctypes.c).  On random axes -- the seeded random
problems and the bench's, the example axes, F = 0, C > 0, hoists lowering (C' < 0), no jerk
limit, no acceleration limit, stiff lambda tf up to 2e4 -- each piece is evaluated on both
sides at random unknowns around the regenerative solution's values and at the points a real
Python search visits (recorded from Family.build): the same members infeasible, and where
both build one, the residuals, the arcs (count, kind, every field), the shortest piece, the
energy, peak_ok, the braking cost and the coast start, compared relative to the move's scales
(D, D/tf, ... for the states, tf for the times).  The formulas and their order are the same,
so with arc states equal to Python's bit for bit nearly everything agrees bit for bit (every
member to 1e-13).  Where the engine's arc basis is only within a few ulp of arcs.py's, a few
members in a thousand sit on an exact branch boundary and come out differently (check_tally).
The exceptions to bit parity otherwise: the driven-rise members' coast to
vlim, a brentq root (scipy's and the C Brent take different steps: the arcs then differ by a
few 1e-16), and the energy of the same arcs where the integral of max(P, 0) is rounding
(1e-28 J against 0, relative to the move's kinetic energy scale) -- the bounds leave room
for those.  The slow variant runs the 2,000 bench problems and 200 random ones.
"""
from __future__ import annotations

import ctypes
import math
import shutil
import subprocess
from collections import Counter
from pathlib import Path

import numpy as np
import pytest

from emtraj.planners import dissipative as dissip
from emtraj.planners.dissipative import families, hoist, ramps
from emtraj.planners.axisfile import load_axis
from emtraj.planners.dissipative.pieces import DissipSolver, Infeasible
from emtraj.errors import EmtrajError
from emtraj.axis.model import Motor
from emtraj.verify.randomcases import bench_problem, random_problem
from emtraj.planners.regenerative import plan_regenerative
from emtraj.axis.limits import Limits, Move

from ep_structs import KINDS, CLimits, CMotor, EpArc

ROOT = Path(__file__).resolve().parents[2]
PLAN = ROOT / "firmware" / "plan"
LIB = PLAN / "build" / "libdissip_pieces_test.so"

pytestmark = pytest.mark.skipif(shutil.which("gcc") is None or shutil.which("make") is None,
                                reason="needs gcc and make")

PREFIXES = ["arc", "braked", "cruise"]
SUFFIXES = ["brake", "short", "arc2"]
NUMERIC = (Infeasible, ArithmeticError, ValueError)
CAP = 256


D3 = ctypes.c_double * 3
D2 = ctypes.c_double * 2
D4 = ctypes.c_double * 4
ARCS = EpArc * CAP


@pytest.fixture(scope="module")
def lib():
    subprocess.run(["make", "-s", "-C", str(PLAN), "pieces-lib"], check=True)
    L = ctypes.CDLL(str(LIB))
    P, d, i, sz = ctypes.c_void_p, ctypes.c_double, ctypes.c_int, ctypes.c_size_t
    dp, ip, szp = ctypes.POINTER(d), ctypes.POINTER(i), ctypes.POINTER(sz)
    arcp = ctypes.POINTER(EpArc)
    L.dpt_solver_size.restype = sz
    L.dpt_init.argtypes = [P, ctypes.POINTER(CMotor), ctypes.POINTER(CLimits), d, d]
    L.dpt_set_a_ref.argtypes = [P, d]
    L.dpt_fields.argtypes = [P, dp]
    L.dpt_start_guess.argtypes = [P, d, d, d, d, d]
    L.dpt_start_guess.restype = d
    L.dpt_start.argtypes = [P, d, dp, dp]
    L.dpt_start.restype = sz
    L.dpt_braked_c.argtypes = [P, d, d]
    L.dpt_braked_c.restype = d
    L.dpt_cruise_start.argtypes = [P, d]
    L.dpt_cruise_start.restype = d
    L.dpt_ramp_no_coast_guess.argtypes = [P, d, dp]
    L.dpt_sigma_at_vlim.argtypes = [P, dp]
    L.dpt_family.argtypes = [P, i, dp, i, d, i, d, d, arcp, sz, szp, dp, ip, dp, dp, dp]
    L.dpt_build.argtypes = [P, i, dp, dp, arcp, sz, szp, dp, ip, dp]
    for name in ("dpt_energy", "dpt_peak_velocity", "dpt_braking_cost"):
        getattr(L, name).argtypes = [P, arcp, sz]
        getattr(L, name).restype = d
    L.dpt_peak_ok.argtypes = [P, arcp, sz]
    L.dpt_coast_start.argtypes = [arcp, sz]
    L.dpt_coast_start.restype = d
    return L


class CSolver:
    """The C solver of one move (an opaque buffer) and its wrappers."""

    def __init__(self, lib, motor: Motor, limits: Limits, D: float, tf: float):
        self.lib = lib
        self.buf = ctypes.create_string_buffer(lib.dpt_solver_size())
        m = CMotor(motor.inertia, motor.viscous_friction, motor.constant_torque, motor.resistance,
                   motor.torque_constant, motor.gravity_torque)
        lib.dpt_init(self.buf, ctypes.byref(m), ctypes.byref(CLimits(limits.velocity, limits.acceleration,
                                                                      limits.jerk)), D, tf)

    def _arcs(self, out, n):
        return [(KINDS[out[i].kind], out[i].t0, out[i].duration, out[i].k, out[i].p, out[i].v,
                 out[i].a, out[i].j, out[i].scale) for i in range(n)]

    def family(self, prefix, x, length, suffix, T2, sigma2, want=True):
        out, n, res, nres, dmin, tpva, ref = ARCS(), ctypes.c_size_t(), D3(), ctypes.c_int(), \
            ctypes.c_double(), D4(), D2()
        rc = self.lib.dpt_family(self.buf, PREFIXES.index(prefix), D2(*x), 0 if length[0] == "sigma" else 1,
                                 length[1], SUFFIXES.index(suffix), T2, sigma2, out, CAP if want else 0,
                                 ctypes.byref(n), res, ctypes.byref(nres), ctypes.byref(dmin), tpva, ref)
        assert rc != -1, "arc capacity"
        if rc:
            return None
        return (self._arcs(out, n.value) if want else None, list(res[:nres.value]), dmin.value,
                tuple(tpva), tuple(ref))

    def build(self, member, params, z, want=True):
        out, n, res, nres, dmin = ARCS(), ctypes.c_size_t(), D3(), ctypes.c_int(), ctypes.c_double()
        pp = (ctypes.c_double * 4)(*(list(params) + [0.0] * (4 - len(params))))
        rc = self.lib.dpt_build(self.buf, member, pp, (ctypes.c_double * len(z))(*z), out, CAP if want else 0,
                                ctypes.byref(n), res, ctypes.byref(nres), ctypes.byref(dmin))
        assert rc != -1, "arc capacity"
        if rc:
            return None
        return (self._arcs(out, n.value) if want else None, list(res[:nres.value]), dmin.value)

    def c_arcs(self, arcs):
        out = ARCS()
        for i, a in enumerate(arcs):
            out[i] = EpArc(KINDS.index(a[0]), *a[1:])
        return out, len(arcs)

    def energy(self, arcs):
        return self.lib.dpt_energy(self.buf, *self.c_arcs(arcs))

    def peak_ok(self, arcs):
        return bool(self.lib.dpt_peak_ok(self.buf, *self.c_arcs(arcs)))

    def braking_cost(self, arcs):
        return self.lib.dpt_braking_cost(self.buf, *self.c_arcs(arcs))

    def peak_velocity(self, arcs):
        return self.lib.dpt_peak_velocity(self.buf, *self.c_arcs(arcs))

    def coast_start(self, arcs):
        return self.lib.dpt_coast_start(*self.c_arcs(arcs))


def py_tuple(a):
    return (a.kind, a.t0, a.duration, a.k, a.p, a.v, a.a, a.j, a.scale)


class Tally:
    """Relative differences by tolerance, and feasibility disagreements (with examples)."""

    BUCKETS = (0.0, 1e-15, 1e-13, 1e-12, 1e-10, 1e-9, math.inf)

    def __init__(self):
        self.hist = Counter()
        self.worst = {}
        self.disagree = []
        self.both = Counter()
        self.cur = 0.0  # the largest difference of the member being compared
        self.members = Counter()  # members built on both sides, by their largest difference
        self.boundary = []  # members whose largest difference is beyond 1e-9 (see test doc)
        self.guess_boundary = []  # start guesses on the side of a_entry = alim
        self.problems = 0

    def rel(self, what, c, p, scale):
        r = self._rel(what, c, p, scale)
        self.cur = max(self.cur, r)
        return r

    def _rel(self, what, c, p, scale):
        if c == p or (math.isnan(c) and math.isnan(p)):
            r = 0.0
        elif math.isinf(c) or math.isinf(p) or math.isnan(c) or math.isnan(p):
            r = math.inf
        else:
            r = abs(c - p) / max(abs(p), abs(c), scale, 1e-300)
        for b in self.BUCKETS:
            if r <= b:
                self.hist[(what, b)] += 1
                break
        if r > self.worst.get(what, (-1.0,))[0]:
            self.worst[what] = (r, c, p)
        return r

    def summary(self):
        whats = sorted({w for w, _ in self.hist})
        lines = []
        for w in whats:
            counts = [self.hist[(w, b)] for b in self.BUCKETS]
            lines.append(f"{w:14s} " + " ".join(f"{c:7d}" for c in counts)
                         + f"   worst {self.worst[w][0]:.2e}")
        return "\n".join(lines)


def compare_arcs(tally, what, ca, pa, D, tf):
    """Arc by arc; a different count or kind is a different member (a boundary case, below)."""
    if len(ca) != len(pa) or any(c[0] != p[0] for c, p in zip(ca, pa)):
        tally.disagree.append((what, "arcs", [c[0] for c in ca], [p[0] for p in pa]))
        return False
    scales = (tf, tf, 1.0 / tf, D, D / tf, D / tf ** 2, D / tf ** 3, 1.0)
    for c, p in zip(ca, pa):
        for i, sc in enumerate(scales):
            tally.rel("arc field", c[1 + i], p[1 + i], sc)
    return True


def problems(n_random=60, n_bench=40):
    """(label, motor, limits, move): random and bench problems, the examples, and edge axes."""
    out = []
    for seed in range(n_random):
        p = random_problem(seed)
        out.append((f"random {seed}", p.motor, p.limits, p.move))
    for seed in range(n_bench):
        p = bench_problem(seed)
        out.append((f"bench {seed}", p.motor, p.limits, p.move))
    for path in sorted((ROOT / "examples").glob("*.toml")):
        try:
            ax = load_axis(path)
            out.append((path.stem, ax.motor, ax.limits, ax.move))
        except (EmtrajError, AttributeError, TypeError):
            continue
    rng = np.random.default_rng(15)
    for i in range(40):  # edge axes: F = 0, C > 0, hoists lowering, no jerk / no acceleration limit
        p = random_problem(1000 + i)
        m, lim = p.motor, p.limits
        kind = i % 5
        if kind == 0:
            m = Motor(m.inertia, 0.0, max(m.constant_torque, 1e-3 * m.torque_constant), m.resistance,
                      m.torque_constant)
        elif kind == 1:  # a hoist lowering: C' = C - 2G < 0 in the move frame (direction -1)
            C = max(m.constant_torque, 1e-2 * m.torque_constant)
            m = Motor(m.inertia, m.viscous_friction, C, m.resistance, m.torque_constant, 0.9 * C)
            lim = Limits(lim.velocity if math.isfinite(lim.velocity) else 200.0, lim.acceleration, lim.jerk)
            p = random_problem(1000 + i)
            mv = p.move
            D = abs(mv.distance)
            out.append((f"hoist {i}", m, lim, Move(mv.start, mv.start - D, mv.duration * 1.5)))
            continue
        elif kind == 2:
            lim = Limits(lim.velocity, lim.acceleration if math.isfinite(lim.acceleration) else 500.0,
                         math.inf)
        elif kind == 3:
            lim = Limits(lim.velocity, math.inf, lim.jerk if math.isfinite(lim.jerk) else 1e5)
        else:  # stiff: lambda tf up to 2e4 (the viscous friction raised)
            lam_tf = 50.0 * (1.95e4 / 50.0) ** ((i // 5) / 7.0)  # 50 .. 1.95e4, log-spaced
            m = Motor(m.inertia, m.viscous_friction, m.constant_torque, m.resistance, m.torque_constant,
                      m.gravity_torque)
            # Q = F + F^2 Ra/kt^2 = (lam tf / tf)^2 R: solve for F
            from emtraj.motion.tmin import tmin as _tmin
            tf = p.move.duration
            R = m.inertia ** 2 * m.resistance / m.torque_constant ** 2
            Q = (lam_tf / tf) ** 2 * R
            k = m.resistance / m.torque_constant ** 2
            F = (-1.0 + math.sqrt(1.0 + 4.0 * k * Q)) / (2.0 * k)
            m = Motor(m.inertia, F, m.constant_torque, m.resistance, m.torque_constant, m.gravity_torque)
            del _tmin
        out.append((f"edge{kind} {i}", m, lim, p.move))
    return out


def setup(lib, motor, limits, move):
    """(Python solver, C solver, regen solution) or None when the move is refused."""
    try:
        regen = plan_regenerative(motor, limits, move)
    except EmtrajError:
        return None
    if not math.isfinite(regen.energy(False)):
        return None
    frame = motor.in_move_frame(move.direction)
    D, tf = abs(move.distance), move.duration
    py = DissipSolver(frame, limits, D, tf)
    c = CSolver(lib, frame, limits, D, tf)
    return py, c, regen.meta.solution


def py_family(s, prefix, x, length, suffix, T2, sigma2, want=True):
    arcs = [] if want else None
    try:
        t, p, v, a, ref, durs = families.PREFIXES[prefix](s, list(x), length, arcs)
        res, durs2 = families.SUFFIXES[suffix](s, t, p, v, a, ref, (T2,), sigma2, arcs)
    except NUMERIC:
        return None
    return ([py_tuple(a) for a in arcs] if want else None, list(res), min(durs + durs2), (t, p, v, a), ref)


def patch_member_solvers(isolated, free):
    """isolated_member and free_length_member replaced where the member builders call them
    (ramps, hoist); the saved originals for `restore_member_solvers`."""
    saved = [(m, m.isolated_member, m.free_length_member) for m in (ramps, hoist)]
    for m, _, _ in saved:
        m.isolated_member, m.free_length_member = isolated, free
    return saved


def restore_member_solvers(saved):
    for m, isolated, free in saved:
        m.isolated_member, m.free_length_member = isolated, free


def captured_builds(s):
    """The member builds of the ramp and hoist builders, captured from their calls of
    isolated_member / free_length_member: [(name, C member id, C params, build(z, arcs))]."""
    got = []

    def isolated(_s, build, _guesses, family):
        got.append(("isolated", family, build))
        return []

    def free(_s, build_at, _guesses_at, _anchors, _lo, _hi, _scale, family, _unknown_scale=None):
        got.append(("free", family, build_at))
        return []

    saved = patch_member_solvers(isolated, free)
    try:
        try:
            ramps.ramp_members(s, [])
            ramps.ramp_members(s, [], to_vlim=True)
        except NUMERIC:
            pass
        hoist.rise_members(s, [])
        hoist.driven_rise_members(s, [])
        hoist.driven_arc_rise_member(s, [], [])
        for mode in ("cruise", "no cruise", "at vlim"):
            hoist.rise_short_member(s, lambda T2: [], mode)
    finally:
        restore_member_solvers(saved)
    return got


def _free_var(fn, name, depth=0):
    """A closure variable of fn or of the closures it holds (the rise/short member's sigma_v)."""
    if depth > 3 or not getattr(fn, "__closure__", None):
        return None
    for var, cell in zip(fn.__code__.co_freevars, fn.__closure__):
        if var == name:
            return cell.cell_contents
    for cell in fn.__closure__:
        if callable(cell.cell_contents):
            found = _free_var(cell.cell_contents, name, depth + 1)
            if found is not None:
                return found
    return None


def py_build(build, z, want=True):
    arcs = [] if want else None
    try:
        res, dmin = build(list(z), arcs)
    except NUMERIC:
        return None
    return ([py_tuple(a) for a in arcs] if want else None, list(res), dmin)


def check_member(tally, ctx, what, c_out, p_out, s, cs, D, tf):
    """Feasibility, residuals, arcs, shortest piece, energy, peak_ok of one member."""
    tally.cur = 0.0
    _check_member(tally, ctx, what, c_out, p_out, s, cs, D, tf)
    if c_out is not None and p_out is not None:
        for b in Tally.BUCKETS:
            if tally.cur <= b:
                tally.members[b] += 1
                break
        if tally.cur > 1e-9:
            tally.boundary.append((ctx, what, tally.cur))


def _check_member(tally, ctx, what, c_out, p_out, s, cs, D, tf):
    if (c_out is None) != (p_out is None):
        tally.disagree.append((ctx, what, "C infeasible" if c_out is None else "Python infeasible"))
        return
    if c_out is None:
        tally.both["infeasible"] += 1
        return
    tally.both["built"] += 1
    ca, cres, cdmin = c_out[:3]
    pa, pres, pdmin = p_out[:3]
    assert len(cres) == len(pres), f"{ctx} {what}: residual count"
    for r_c, r_p, sc in zip(cres, pres, (D / tf, D, tf)):
        tally.rel("residual", r_c, r_p, sc)
    tally.rel("shortest", cdmin, pdmin, tf)
    if ca is None:
        return
    if not compare_arcs(tally, f"{ctx} {what}", ca, pa, D, tf):
        return
    from emtraj.motion.arcs import Arc
    parcs = [Arc(*a) for a in pa]
    if len(pa) and len(pa) <= CAP:
        try:  # Python's cost: peak_ok, then the energy; a numeric error in either is no member
            ok_p = s.peak_ok(parcs)
        except NUMERIC:
            ok_p = False
        ok_c = cs.peak_ok(pa)
        if ok_p != ok_c:
            tally.disagree.append((ctx, what, f"peak_ok C {ok_c} Python {ok_p}"))
        if not ok_p:
            return
        tally.both["peak ok"] += 1
        e_c = cs.energy(pa)  # both on the same (Python) arcs: the energy function itself
        # relative to the move's kinetic energy scale I (D/tf)^2 as a floor: where the power's
        # positive part is a tangency (1e-37 J against 1e-8), both integrals are rounding
        tally.rel("energy", e_c, float(s.energy(parcs)), 1e-300 + s.I * (D / tf) ** 2 * 1e-15)
        tally.rel("braking cost", cs.braking_cost(pa), dissip._braking_cost(s, parcs), 0.0)
        tally.rel("coast start", cs.coast_start(pa), dissip._coast_start(parcs), tf)
        tally.rel("peak velocity", cs.peak_velocity(pa), dissip._peak_velocity(parcs), D / tf)


MEMBER_IDS = {"ramp/brake": 0, "step/brake": 0, "ramp-cruise/brake": 1, "step-cruise/brake": 1,
              "rise/brake": 2, "driven-rise/brake": 3, "driven-arc-rise/brake": 4}


def run_points(lib, probs, n_family, n_member, seed, record=None):
    tally = Tally()
    rng = np.random.default_rng(seed)
    n_probs = 0
    for label, motor, limits, move in probs:
        got = setup(lib, motor, limits, move)
        if got is None:
            continue
        n_probs += 1
        tally.problems += 1
        s, cs, sol = got
        D, tf = s.D, s.tf
        # the solver's constants and the start guess
        f = (ctypes.c_double * 10)()
        lib.dpt_fields(cs.buf, f)
        for name, val in zip(("lam", "I", "F", "C", "mu", "mu2", "vlim", "alim", "jlim", "t1"), f):
            tally.rel("constants", val, getattr(s, name), 0.0)
        a_entry = sol.a_entry
        ts0 = s.start_guess(sol)
        ts0_c = lib.dpt_start_guess(cs.buf, sol.ts, sol.h, sol.jm or 0.0,
                                    sol.scale, math.nan if a_entry is None else a_entry)
        if tally.rel("start guess", ts0_c, ts0, tf) > 1e-9:
            # without a jerk limit the guess jumps where the entry acceleration, recomputed from
            # the regenerative arc, equals alim (it does to rounding when that start holds alim)
            tally.guess_boundary.append((label, ts0_c, ts0))
        lib.dpt_set_a_ref(cs.buf, s.a_ref)
        h0 = sol.h if sol.h > 0.0 else 0.25 * tf
        tc0 = sol.cruise if sol.cruise > 0 else 0.05 * tf
        ts_scale = abs(ts0) if ts0 != 0.0 else 0.05 * tf
        # start, braked_c, cruise_start, the no-coast guess
        for _ in range(4):
            ts = ts0 + ts_scale * rng.normal(0.0, 0.5)
            segs, avp = (ctypes.c_double * 8)(), D3()
            ns = lib.dpt_start(cs.buf, ts, segs, avp)
            try:
                psegs, pavp = s.start(ts)
            except NUMERIC:
                continue
            assert ns == len(psegs), f"{label}: start segments"
            for i, (k, d, j, aj) in enumerate(psegs):
                assert KINDS[int(segs[4 * i])] == k
                tally.rel("start", segs[4 * i + 1], d, tf)
                tally.rel("start", segs[4 * i + 2], j, 0.0)
                if aj is None:
                    assert math.isnan(segs[4 * i + 3])
                else:
                    tally.rel("start", segs[4 * i + 3], aj, 0.0)
            for x_c, x_p in zip(avp, pavp):
                tally.rel("start", x_c, x_p, 0.0)
            if math.isfinite(s.jlim):
                tb = 0.1 * s.t1 * float(rng.uniform(0.0, 5.0))
                tally.rel("braked_c", lib.dpt_braked_c(cs.buf, pavp[0], tb), s.braked_c(pavp[0], tb), 0.0)
            g = D2()
            ok_c = lib.dpt_ramp_no_coast_guess(cs.buf, ts, g)
            try:
                gp = ramps.ramp_no_coast_guess(s, ts)
            except NUMERIC:
                gp = None
            if gp is not None:
                if bool(ok_c) != bool(gp):
                    tally.disagree.append((label, "ramp_no_coast_guess", f"C {ok_c} Python {gp}"))
                elif gp:
                    tally.rel("guess", g[0], gp[0][0], tf)
                    tally.rel("guess", g[1], gp[0][1], tf)
        if math.isfinite(s.vlim):
            tally.rel("cruise start", lib.dpt_cruise_start(cs.buf, ts0), families.cruise_start(s, ts0), tf)
        # families: random unknowns about the regenerative solution's
        for _ in range(n_family):
            prefix = PREFIXES[rng.integers(3)]
            if prefix == "braked" and math.isinf(s.jlim):
                continue
            if prefix == "cruise" and math.isinf(s.vlim):
                continue
            ts = ts0 + ts_scale * rng.normal(0.0, 0.3)
            second = (h0 if prefix != "cruise" else tc0) * float(np.exp(rng.normal(0.0, 0.7)))
            if prefix == "braked":
                second = float(rng.uniform(0.0, 1.0)) * h0 if rng.uniform() < 0.5 else second
            length = ("sigma", tf * float(rng.uniform(-0.2, 0.8))) if rng.uniform() < 0.5 \
                else ("brake", tf * float(rng.uniform(0.0, 1.0)))
            suffix = SUFFIXES[rng.integers(3)]
            T2 = tf * float(rng.uniform(0.0, 0.4))
            sigma2 = tf * float(rng.uniform(0.0, 0.2)) if rng.uniform() < 0.7 else 0.0
            want = bool(rng.uniform() < 0.7)
            args = (prefix, (ts, second), length, suffix, T2, sigma2, want)
            p_out = py_family(s, *args)
            c_out = cs.family(*args)
            check_member(tally, label, f"{prefix}/{suffix}", c_out, p_out, s, cs, D, tf)
            if c_out is not None and p_out is not None:
                for x_c, x_p, sc in zip(c_out[3], p_out[3], (tf, D, D / tf, D / tf ** 2)):
                    tally.rel("prefix state", x_c, x_p, sc)
                tally.rel("costate", c_out[4][0], p_out[4][0], D / tf)
                tally.rel("costate", c_out[4][1], p_out[4][1], D / tf ** 3)
        # the members outside the families
        builds = captured_builds(s)
        ta = 0.25 * tf
        for kind, family, build in builds:
            if kind == "isolated":
                member = MEMBER_IDS[family]
                params = (s.vlim,) if member == 1 else ()
                for _ in range(n_member):
                    if member in (0, 3):
                        z = (ts0 + ts_scale * rng.normal(0.0, 0.3), tf * float(rng.uniform(0.0, 0.6)))
                    elif member == 1:
                        z = (tf * float(rng.uniform(-0.05, 0.8)), tf * float(rng.uniform(0.0, 0.6)))
                    else:
                        z = (ta * float(rng.uniform(-0.1, 1.5)), tf * float(rng.uniform(-0.05, 0.6)))
                    want = bool(rng.uniform() < 0.7)
                    check_member(tally, label, family, cs.build(member, params, z, want),
                                 py_build(build, z, want), s, cs, D, tf)
            elif family == "driven-arc-rise/brake":
                for _ in range(n_member):
                    c = tf * float(rng.uniform(0.01, 0.4))
                    z = (ts0 + ts_scale * rng.normal(0.0, 0.3), tf * float(rng.uniform(0.0, 0.6)))
                    want = bool(rng.uniform() < 0.7)
                    check_member(tally, label, family, cs.build(4, (c,), z, want),
                                 py_build(build(c), z, want), s, cs, D, tf)
            elif family == "ramp-cruise/brake":
                for _ in range(n_member):
                    V = s.D / tf * float(rng.uniform(1.0, 3.0))
                    z = (tf * float(rng.uniform(-0.05, 0.8)), tf * float(rng.uniform(0.0, 0.6)))
                    want = bool(rng.uniform() < 0.7)
                    check_member(tally, label, family, cs.build(1, (V,), z, want),
                                 py_build(build(V), z, want), s, cs, D, tf)
            elif family.startswith("rise/short"):
                mode = {"rise/short": 0, "rise/short (no cruise)": 1, "rise/short (at vlim)": 2}[family]
                ride = min(hoist.SHORT_RIDE / s.mu2, 0.2 * tf)
                sigma_v = 0.0
                if mode == 2:
                    sv = ctypes.c_double()
                    rc = lib.dpt_sigma_at_vlim(cs.buf, ctypes.byref(sv))
                    sigma_v = _free_var(build, "sigma_v")
                    if rc != 0:
                        tally.disagree.append((label, "sigma_v", "C none, Python has one"))
                        continue
                    tally.rel("sigma_v", sv.value, sigma_v, tf)
                v0 = max(-s.C / (s.I * s.mu2), 1e-9 * s.D / tf)
                for _ in range(n_member):
                    T2 = tf * float(rng.uniform(0.001, 0.3))
                    j2 = -2.0 * v0 / T2 ** 2 * float(np.exp(rng.normal(0.0, 0.5)))
                    first = ta * float(rng.uniform(-0.05, 1.5))
                    mid = tf * float(rng.uniform(-0.05, 0.8)) if mode == 0 else ride * float(rng.uniform(-0.05, 2))
                    want = bool(rng.uniform() < 0.7)
                    check_member(tally, label, family, cs.build(5, (mode, T2, ride, sigma_v), (first, mid, j2), want),
                                 py_build(build(T2), (first, mid, j2), want), s, cs, D, tf)
        if record is not None:
            record(label, s, cs, sol)
    return tally, n_probs


def recorded_search(lib, tally, probs, limit=200):
    """The points a real Python search visits: Family.build's calls recorded on a plan."""
    calls = []
    orig = families.Family.build

    def rec(self, x, params, want_arcs=True):
        if len(calls) < limit:
            calls.append((self.prefix, self.suffix, self.by_sigma, tuple(x), tuple(params)))
        return orig(self, x, params, want_arcs)

    for label, motor, limits, move in probs:
        got = setup(lib, motor, limits, move)
        if got is None:
            continue
        s, cs, sol = got
        calls.clear()
        families.Family.build = rec
        try:
            dissip.plan_dissipative(motor, limits, move)
        except EmtrajError:
            pass
        finally:
            families.Family.build = orig
        s.start_guess(sol)
        lib.dpt_set_a_ref(cs.buf, s.a_ref)
        for prefix, suffix, by_sigma, x, params in calls:
            first, sigma2 = params if len(params) == 2 else (params[0], 0.0)
            length = ("sigma", first) if by_sigma else ("brake", s.tf - first)
            T2 = x[2] if len(x) > 2 else 0.0
            args = (prefix, x[:2], length, suffix, T2, sigma2, True)
            tally.both["searched"] += 1
            check_member(tally, label, f"searched {prefix}/{suffix}", cs.family(*args), py_family(s, *args),
                         s, cs, s.D, s.tf)


# Bench problems whose optimum is a member outside the families (one of each, and the hold at
# -alim of down_to_zero_torque, the jerk-limited exit, the stiff ramp-cruise).
MEMBER_SEEDS = (909, 798, 1370, 1776, 1479, 1825, 671, 345, 1576)
RISE_SHORT_MODES = {"rise/short": 0, "rise/short (no cruise)": 1, "rise/short (at vlim)": 2}


def recorded_members(lib, tally, seeds, limit=150):
    """The points a real Python plan visits in the member builders (hybr's evaluations),
    recorded by wrapping the builds handed to isolated_member / free_length_member."""
    calls, per_family = [], Counter()
    o_iso, o_free = ramps.isolated_member, ramps.free_length_member

    def tag(build, family, x):
        def rec(z, arcs):
            if per_family[family] < limit:
                per_family[family] += 1
                calls.append((family, x, tuple(float(v) for v in z), build))
            return build(z, arcs)
        return rec

    def iso(s_, build, guesses, family):
        return o_iso(s_, tag(build, family, None), guesses, family)

    def free(s_, build_at, guesses_at, anchors, lo, hi, scale, family, unknown_scale=None):
        return o_free(s_, lambda x: tag(build_at(x), family, float(x)), guesses_at, anchors, lo, hi, scale,
                      family, unknown_scale)

    for seed in seeds:
        p = bench_problem(seed)
        got = setup(lib, p.motor, p.limits, p.move)
        if got is None:
            continue
        s, cs, sol = got
        calls.clear()
        per_family.clear()
        saved = patch_member_solvers(iso, free)
        try:
            dissip.plan_dissipative(p.motor, p.limits, p.move)
        finally:
            restore_member_solvers(saved)
        s.start_guess(sol)
        lib.dpt_set_a_ref(cs.buf, s.a_ref)
        ride = min(hoist.SHORT_RIDE / s.mu2, 0.2 * s.tf)
        for family, x, z, build in calls:
            if family in RISE_SHORT_MODES:
                mode = RISE_SHORT_MODES[family]
                sigma_v = _free_var(build, "sigma_v") if mode == 2 else 0.0
                member, params = 5, (mode, x, ride, sigma_v)
            elif family in ("ramp-cruise/brake", "step-cruise/brake"):
                member, params = 1, (s.vlim if x is None else x,)
            elif family == "driven-arc-rise/brake":
                member, params = 4, (x,)
            else:
                member, params = MEMBER_IDS[family], ()
            tally.both["searched member"] += 1
            tally.both["member " + family] += 1
            check_member(tally, f"bench {seed}", f"searched {family}", cs.build(member, params, z),
                         py_build(build, z), s, cs, s.D, s.tf)


def check_tally(tally):
    """Every member agrees to 1e-12 where the C arc states equal Python's bit for bit; where the
    engine's arc basis is only within a few ulp of arcs.py's, a member that sits on an exact
    boundary of a branch (a root at the end of its interval, a = -alim to rounding where the
    second arc starts, an entry acceleration equal to alim) may come out on the other side: a
    different member, or none.  Those are counted and printed, and must stay rare."""
    print("members by largest difference: " + ", ".join(
        f"<= {b:g}: {tally.members[b]}" for b in Tally.BUCKETS))
    for d in tally.disagree[:20] + tally.boundary[:20]:
        print("boundary:", d)
    compared = sum(tally.members.values()) + len(tally.disagree)
    odd = len(tally.disagree) + len(tally.boundary)
    assert odd <= max(3, 2e-3 * compared), (tally.disagree[:10], tally.boundary[:10])
    print(f"start guesses across a_entry = alim: {len(tally.guess_boundary)} of {tally.problems}")
    assert len(tally.guess_boundary) <= max(3, 0.05 * tally.problems), tally.guess_boundary[:10]
    close = sum(n for b, n in tally.members.items() if b <= 1e-12)
    assert close >= 0.995 * sum(tally.members.values())


def test_pieces_match_python(lib):
    probs = problems()
    tally, n_probs = run_points(lib, probs, n_family=40, n_member=6, seed=1)
    recorded_search(lib, tally, [p for p in probs if p[0].startswith("random")][:12]
                    + [p for p in probs if p[0].split()[0] in ("edge0", "edge2", "edge3", "hoist")][::3])
    recorded_members(lib, tally, MEMBER_SEEDS)
    print({k: v for k, v in tally.both.items() if k.startswith("member ")})
    print(f"\n{n_probs} problems; members built on both sides {tally.both['built']} "
          f"({tally.both['peak ok']} within the limits), infeasible on both {tally.both['infeasible']}, "
          f"disagreements {len(tally.disagree)}; {tally.both['searched']} points from Python searches")
    print("field          exact  <=1e-15 <=1e-13 <=1e-12 <=1e-10  <=1e-9  worse")
    print(tally.summary())
    for d in tally.disagree[:20]:
        print("disagreement:", d)
    assert n_probs > 120
    assert tally.both["built"] > 3000 and tally.both["peak ok"] > 1000 and tally.both["searched"] > 1000
    assert sum(1 for k in tally.both if k.startswith("member ")) >= 8  # every builder visited
    check_tally(tally)


@pytest.mark.slow
def test_pieces_match_python_many(lib):
    """The same on the 2,000 bench problems and 200 random ones (about 40 s)."""
    probs = problems(200, 2000)
    tally, n_probs = run_points(lib, probs, n_family=40, n_member=6, seed=2)
    print(f"\n{n_probs} problems; members built on both sides {tally.both['built']} "
          f"({tally.both['peak ok']} within the limits), infeasible on both {tally.both['infeasible']}, "
          f"disagreements {len(tally.disagree)}")
    print(tally.summary())
    for d in tally.disagree[:20]:
        print("disagreement:", d)
    check_tally(tally)
