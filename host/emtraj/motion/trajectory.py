"""Trajectory: the list of typed arcs that crosses from planning to code generation.

With regeneration the energy of each arc is integrated in closed form
(`Arc.regen_energy`: the even basis integrals of `arcs.arc_integrals`).
Without regeneration, max(P, 0) is integrated per arc with Gauss-Legendre quadrature on sub-intervals
short enough (k * length <= 1/2) that the rule is exact to rounding: on an arc
P is a combination of exp(+-k s), exp(+-2 k s) and polynomials of degree <= 4,
and a 16-point rule integrates exp(2 k s) over such an interval with a relative
error below 1e-30.  Without regeneration the cost max(P, 0) has kinks where P
changes sign, and every sign change is found in closed form, so none can be
missed however narrow the dip (`exp_arc_factor_roots`, `poly_positive_energy`):

P = tau w, with the torque tau = I a + F v + C and w = v + (Ra/kt^2) tau = v_a/kt,
in the move frame, and P changes sign only where tau or w does.  On an arc with
k > 0, with z = e^{k s} and the centred state (v_c, a_c, j_c) at s = 0,

    a(s) = A z + B/z,   v(s) = v0 + (A z - B/z)/k,
    A = (a_c + j_c/k)/2,  B = (a_c - j_c/k)/2,  v0 = v_c - j_c/k^2

(the cosh/sinh basis of `emtraj.motion.arcs` written in exponentials), so

    z tau = A (I + F/k) z^2 + (F v0 + C) z + B (I - F/k)
    z w   = (A/k + kr A (I + F/k)) z^2 + (v0 + kr (F v0 + C)) z + (kr B (I - F/k) - B/k)

with kr = Ra/kt^2: two quadratics in z > 0, so tau and w have at most two sign
changes each on an arc.  They are solved in sigma = (z - 1)/(+-k) rather than in z
itself (`exp_arc_factor_roots`: near z = 1, on arcs with a small k h, the plain z form
cancels).  Those inside the arc are polished by
brentq on tau or w from the stable evaluation `Arc.state` (the closed-form
coefficients can lose digits to cancellation in A or B; the root of the centred
evaluation cannot): the bracket grows from 1e-12 of the arc about the
closed-form root by x8 until the factor changes sign.  A root with no sign
change in reach (a double root: tau or w touches zero) stays as a cut, which
does no harm.  On k = 0 arcs tau and w are quadratics in s (closed form,
`poly_positive_energy`).  Each positive piece is integrated with the same
rule.  Both accountings are therefore exact to ~1e-13 relative, which the test
suite checks against scipy.integrate.quad.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import brentq

from ..axis.limits import Limits, Move
from ..axis.model import Motor
from .arcs import ENERGY_MAX_KH, ZERO_POWER_KINDS, Arc, ArcKind, real_quadratic_roots

GL_NODES, GL_WEIGHTS = np.polynomial.legendre.leggauss(16)
# Sub-interval criterion for the quadrature: k * length <= GL_MAX_KL.
GL_MAX_KL = 0.5
# Polishing a closed-form root of tau or w (module doc): the first half-width of the bracket,
# relative to the arc's duration, and its growth factor.
ROOT_BRACKET_START = 1e-12
ROOT_BRACKET_GROWTH = 8.0


@dataclass
class Samples:
    t: np.ndarray  # s
    pos: np.ndarray  # rad
    vel: np.ndarray  # rad/s
    acc: np.ndarray  # rad/s^2
    jerk: np.ndarray  # rad/s^3


def switch_times(arcs) -> list[float]:
    """The times at which one arc kind gives way to the next (not the joins between the pieces
    of one arc, `Arc.span`)."""
    return [a.t0 for prev, a in zip(arcs, arcs[1:]) if a.kind != prev.kind]


@dataclass(frozen=True)
class PlanMeta:
    """What the planner reports about a trajectory beside its arcs and its `case` text (which is
    for people: read these fields, never parse the case).  The planner's name is
    `Trajectory.planner`."""

    engine: str | None = None  # "c" or "python": the engine that planned it (None: not planned by plan())
    solve_time_s: float | None = None  # s, the engine's own time (the C call alone, or the Python planner)
    family: str | None = None  # the dissipative structure family of the member returned
    fallback: str | None = None  # why the planner's own structures gave way to a baseline; None if they did not
    optimal_by_bound: bool = False  # a fallback that reaches the regenerative bound: the optimum after all
    solution: object | None = None  # the regenerative planner's solution record (its structure and unknowns)

    @property
    def is_fallback(self) -> bool:
        return self.fallback is not None


@dataclass
class Trajectory:
    """A planned rest-to-rest move.  `arcs` tile [0, duration] in order; `meta` is what the
    planner reports about it.  The energies are cached privately (`energy`, `set_energies`)."""

    arcs: list[Arc]
    motor: Motor
    limits: Limits
    move: Move
    planner: str  # "regenerative", "dissipative", "trapezoid", "double-s"
    case: str  # human-readable planner case
    tmin: float  # s
    switch_times: list[float] = field(default_factory=list)
    meta: PlanMeta = field(default_factory=PlanMeta)

    def __post_init__(self):
        self._frame = PowerFrame(self.motor, self.move.direction)
        self._energy = {}  # "regen" / "no_regen" -> J (energy())

    def power_at(self, vel, acc):
        """P, W, for world-frame velocity and acceleration of this move."""
        return self._frame.power_at(vel, acc)

    @property
    def duration(self) -> float:
        return self.move.duration

    @property
    def structure(self) -> list[str]:
        """The arc kinds in order; the pieces a stiff arc is cut into (`Arc.span`) count once."""
        return [a.kind for i, a in enumerate(self.arcs) if i == 0 or a.kind != self.arcs[i - 1].kind]

    # -- evaluation ---------------------------------------------------------
    def sample(self, t) -> Samples:
        """Vectorised evaluation; before 0 the start state, after tf the end (hold)."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        out = [np.empty_like(t) for _ in range(4)]
        if not self.arcs:
            out[0][:] = self.move.start
            for o in out[1:]:
                o[:] = 0.0
            return Samples(t, *out)
        tc = np.clip(t, 0.0, self.duration)
        starts = np.array([a.t0 for a in self.arcs])
        idx = np.clip(np.searchsorted(starts, tc, side="right") - 1, 0, len(self.arcs) - 1)
        for i, arc in enumerate(self.arcs):
            m = idx == i
            if m.any():
                vals = arc.state_v(tc[m] - arc.t_mid)
                for o, val in zip(out, vals):
                    o[m] = val
        held = (t < 0.0) | (t > self.duration)
        if held.any():
            out[0][t < 0.0] = self.move.start
            out[0][t > self.duration] = self.move.end
            for o in out[1:]:
                o[held] = 0.0
        return Samples(t, *out)

    def power(self, t) -> np.ndarray:
        s = self.sample(t)
        return self.power_at(s.vel, s.acc)

    # -- energy -------------------------------------------------------------
    def power_roots(self, arc: Arc) -> list[float]:
        """The local times inside an arc where P may change sign (`PowerFrame.power_roots`)."""
        return self._frame.power_roots(arc)

    def energy(self, regenerative: bool) -> float:
        """Electric energy, J: the integral of P (regenerative) or of max(P, 0) (`arcs_energy`)."""
        key = "regen" if regenerative else "no_regen"
        if key not in self._energy:
            self._energy[key] = self._frame.energy(self.arcs, regenerative)
        return self._energy[key]

    def set_energies(self, regen: float, no_regen: float) -> None:
        """Record the energies, J (with and without regeneration), when they are known exactly
        already (the C engine computes them with the plan): `energy` then returns them."""
        self._energy = {"regen": regen, "no_regen": no_regen}

    # -- peaks and checks ---------------------------------------------------
    def peaks(self, ends=None) -> dict:
        """Exact peaks of |v|, |a|, |j| (`arcs_peaks`); `ends`, the arcs' (start, end) states if
        the caller has them already."""
        return arcs_peaks(self.arcs, ends)

    def violations(self, tol: float = 1e-9, check_limits: bool = True) -> list[str]:
        """Boundary conditions and limits, relative to the move and the limits.

        Baselines that ignore the limits by design (the trapezoid) are checked
        with check_limits=False: boundary conditions and continuity only.
        """
        errs = []
        d = abs(self.move.distance)
        if not self.arcs:
            return errs if d == 0.0 else ["no arcs for a non-zero move"]
        scale_p = max(d, 1e-300)
        t_prev = 0.0
        ends = [(a.start_state(), a.end_state()) for a in self.arcs]  # once: reused below
        first, last = ends[0][0], ends[-1][1]
        pk = self.peaks(ends)
        vscale = max(pk["velocity"], d / self.duration)
        if abs(first[0] - self.move.start) > tol * scale_p:
            errs.append(f"start position off by {first[0] - self.move.start:.3g} rad")
        if abs(last[0] - self.move.end) > tol * scale_p:
            errs.append(f"end position off by {last[0] - self.move.end:.3g} rad")
        if abs(first[1]) > tol * vscale or abs(last[1]) > tol * vscale:
            errs.append(f"end velocities {first[1]:.3g}, {last[1]:.3g} rad/s are not zero")
        jerk_limited = math.isfinite(self.limits.jerk) and self.planner != "trapezoid"
        ascale = max(pk["acceleration"], 1e-300)
        if jerk_limited and (abs(first[2]) > tol * ascale or abs(last[2]) > tol * ascale):
            errs.append(f"end accelerations {first[2]:.3g}, {last[2]:.3g} rad/s^2 are not zero")
        # continuity between arcs (position, velocity; acceleration when jerk is limited)
        for i, (prev, nxt) in enumerate(zip(self.arcs[:-1], self.arcs[1:])):
            if abs(prev.t1 - nxt.t0) > 1e-12 * self.duration:
                errs.append(f"gap between arcs at t={prev.t1:.6g} s")
            e, s0 = ends[i][1], ends[i + 1][0]
            if abs(e[0] - s0[0]) > tol * scale_p or abs(e[1] - s0[1]) > tol * vscale:
                errs.append(f"discontinuity at t={nxt.t0:.6g} s")
            if jerk_limited and abs(e[2] - s0[2]) > tol * ascale:
                errs.append(f"acceleration jump at t={nxt.t0:.6g} s")
            t_prev = nxt.t0
        if abs(self.arcs[-1].t1 - self.duration) > 1e-12 * self.duration or self.arcs[0].t0 != 0.0 or t_prev < 0:
            errs.append("arcs do not tile [0, duration]")
        if any(a.duration < 0 for a in self.arcs):
            errs.append("negative arc duration")
        # zero-power arcs: the coast has zero torque, the short zero voltage (move frame)
        if any(a.kind in ZERO_POWER_KINDS for a in self.arcs):
            m, sd = self._frame.motor, self._frame.sign
            states = [st for pair in ends for st in pair]
            tq_scale = max(abs(float(m.torque(sd * st[1], sd * st[2]))) for st in states)
            va_scale = max(abs(float(m.voltage(sd * st[1], sd * st[2]))) for st in states)
            for arc, pair in zip(self.arcs, ends):
                for st in pair:
                    if arc.kind == ArcKind.COAST:
                        tq = float(m.torque(sd * st[1], sd * st[2]))
                        if abs(tq) > tol * max(tq_scale, 1e-300):
                            errs.append(f"coast arc at t={arc.t0:.6g} s has torque {tq:.3g} N m, not zero")
                    elif arc.kind == ArcKind.SHORT:
                        va = float(m.voltage(sd * st[1], sd * st[2]))
                        if abs(va) > tol * max(va_scale, 1e-300):
                            errs.append(f"short arc at t={arc.t0:.6g} s has voltage {va:.3g} V, not zero")
        if not check_limits:
            return errs
        for name in ("velocity", "acceleration", "jerk"):
            lim = getattr(self.limits, name)
            if math.isfinite(lim) and pk[name] > lim * (1.0 + tol):
                errs.append(f"{name} {pk[name]:.10g} exceeds the limit {lim:.10g}")
        return errs



class PowerFrame:
    """The electric power of a motor moving one way, and its exact integrals over arcs (module
    doc).  Power is evaluated in the move frame, where C has its move-frame sign (Coulomb
    opposes the motion, gravity keeps its world sign: model.py); arcs are in the world frame."""

    def __init__(self, motor: Motor, direction: int):
        self.sign = float(direction)  # +1 or -1: world = sign * move frame
        self.motor = motor.in_move_frame(direction)  # the motor with its move-frame C

    def power_at(self, vel, acc):
        """P, W, for world-frame velocity and acceleration."""
        return self.motor.power(self.sign * vel, self.sign * acc)

    def _arc_pieces(self, arc: Arc):
        """Sub-intervals of an arc (local times from the midpoint) for exact quadrature."""
        n = max(1, math.ceil(arc.k * arc.duration / GL_MAX_KL))
        return np.linspace(-0.5 * arc.duration, 0.5 * arc.duration, n + 1)

    def _arc_power(self, arc: Arc, s):
        _, v, a, _ = arc.state_v(s)
        return self.power_at(v, a)

    def _arc_regen_energy(self, arc: Arc) -> float:
        """Closed form (Arc.regen_energy) in the move frame, where C has its move-frame sign."""
        a = arc if self.sign > 0 else Arc(arc.kind, arc.t0, arc.duration, arc.k, -arc.p, -arc.v, -arc.a, -arc.j)
        return a.regen_energy(self.motor.coefficients)

    def _integrate(self, arc: Arc, lo: float, hi: float) -> float:
        if hi <= lo:
            return 0.0
        mid, half = 0.5 * (lo + hi), 0.5 * (hi - lo)
        return half * float(GL_WEIGHTS @ self._arc_power(arc, mid + half * GL_NODES))

    def _poly_positive_energy(self, arc: Arc) -> float:
        d = self.sign
        return poly_positive_energy(self.motor, d * arc.v, d * arc.a, d * arc.j, 0.5 * arc.duration)

    def power_roots(self, arc: Arc) -> list[float]:
        """The local times inside an arc where P may change sign: the roots of the torque and
        of w = v_a/kt, in closed form (module doc), polished when k > 0."""
        h = 0.5 * arc.duration
        d, m = self.sign, self.motor
        if arc.k == 0.0:
            return sorted(r for rs in poly_factor_roots(m, d * arc.v, d * arc.a, d * arc.j, h) for r in rs)
        if arc.k * h > ENERGY_MAX_KH:  # z^2 = e^{2 k s} would overflow: piece by piece
            pieces = arc.span(arc.kind, arc.t0, -h, arc.duration)
            return [piece.t_mid - arc.t_mid + s for piece in pieces for s in self.power_roots(piece)]
        kr = m.resistance / m.torque_constant ** 2

        def tau(s):
            _, v, a, _ = arc.state(s)
            return float(m.torque(d * v, d * a))

        def w(s):
            _, v, a, _ = arc.state(s)
            return d * v + kr * float(m.torque(d * v, d * a))

        roots = []
        for factor, guesses in zip((tau, w), exp_arc_factor_roots(m, d * arc.v, d * arc.a, d * arc.j, arc.k, h)):
            roots += [polish_root(factor, s, -h, h) for s in guesses]
        return sorted(roots)

    def energy(self, arcs, regenerative: bool) -> float:
        """Electric energy of the arcs, J: the integral of P (regenerative) or of max(P, 0)."""
        total = 0.0
        for arc in arcs:
            if regenerative:
                total += self._arc_regen_energy(arc)
                continue
            if arc.kind in ZERO_POWER_KINDS:
                continue  # zero torque or zero voltage, so P = 0 exactly (checked in violations)
            if arc.k == 0.0:
                total += self._poly_positive_energy(arc)
                continue
            cuts = np.unique(np.concatenate([self._arc_pieces(arc), self.power_roots(arc)]))
            for lo, hi in zip(cuts[:-1], cuts[1:]):
                mid = 0.5 * (lo + hi)
                if self.power_at(*arc.state(mid)[1:3]) > 0.0:
                    total += self._integrate(arc, lo, hi)
        return total


def arcs_energy(arcs, motor: Motor, regenerative: bool, direction: int = 1) -> float:
    """Electric energy, J, of arcs (world frame) driven by `motor` in `direction` (+1, -1): the
    integral of P (regenerative) or of max(P, 0), as Trajectory.energy, without a Trajectory."""
    return PowerFrame(motor, direction).energy(arcs, regenerative)


def arcs_peaks(arcs, ends=None) -> dict:
    """Exact peaks of |v|, |a|, |j| over arcs (ends of arcs and interior stationary points):
    {"velocity", "acceleration", "jerk"}.  `ends`, the arcs' (start, end) states if known."""
    pv = pa = pj = 0.0
    for i, arc in enumerate(arcs):
        pts = list(ends[i]) if ends is not None else [arc.start_state(), arc.end_state()]
        pts += [arc.state(s) for s in arc.interior_extrema()]
        for _, v, a, j in pts:
            pv, pa, pj = max(pv, abs(v)), max(pa, abs(a)), max(pj, abs(j))
    return {"velocity": pv, "acceleration": pa, "jerk": pj}



def poly_positive_energy(m: Motor, vc: float, ac: float, jc: float, h: float) -> float:
    """Exact integral of max(P, 0) over s in [-h, h] of a polynomial arc (k = 0), move frame.

    v = vc + ac s + jc s^2/2 and a = ac + jc s make tau = I a + F v + C and
    w = v + (Ra/kt^2) tau quadratics in s, and P = tau w.  The sign changes of P are
    the real roots of the two quadratics (closed form), which cut the arc into
    pieces of one sign; the positive ones are integrated exactly with the quartic's
    antiderivative (Horner).
    """
    (t0, t1, t2), (w0, w1, w2) = _poly_factors(m, vc, ac, jc)
    p = (t0 * w0, t0 * w1 + t1 * w0, t0 * w2 + t1 * w1 + t2 * w0, t1 * w2 + t2 * w1, t2 * w2)
    if not any(p):
        return 0.0
    tau_roots, w_roots = poly_factor_roots(m, vc, ac, jc, h)
    cuts = sorted([-h, h] + tau_roots + w_roots)

    def power(x):
        return (((p[4] * x + p[3]) * x + p[2]) * x + p[1]) * x + p[0]

    def anti(x):
        return x * (p[0] + x * (p[1] / 2.0 + x * (p[2] / 3.0 + x * (p[3] / 4.0 + x * p[4] / 5.0))))

    total = 0.0
    for lo, hi in zip(cuts[:-1], cuts[1:]):
        if hi > lo and power(0.5 * (lo + hi)) > 0.0:
            total += anti(hi) - anti(lo)
    return float(total)


def exp_arc_factor_roots(m: Motor, vc: float, ac: float, jc: float, k: float, h: float):
    """The roots in s in (-h, h) of the torque tau and of w = v + (Ra/kt^2) tau on an arc with
    rate k > 0 and centred state (vc, ac, jc), move frame: ([tau roots], [w roots]).

    On the arc every linear function of (v, a) is f(s) = f0 + f1 S1(s) + f2 C2(s), with f0,
    f1, f2 its value and first two derivatives at the midpoint, and z f is a quadratic in
    z = e^{k s} (module doc): its real roots are every sign change of the two factors, so of
    P = tau w.  The quadratic is solved in sigma = (z - 1)/kappa for kappa = +k (the roots
    with s >= 0) and kappa = -k (s <= 0): with S1 = (z - 1/z)/(2 kappa) and
    C2 = (z - 1)^2/(2 kappa^2 z),

        2 z f = (f2 + kappa f1) sigma^2 + 2 (f1 + kappa f0) sigma + 2 f0,  s = log1p(kappa sigma)/kappa,

    which keeps the roots to rounding when k h is small (z near 1, where the plain z form
    loses eps/(k h) of h to cancellation) as well as when it is large.  The C engine
    (firmware/plan/emtraj_plan_energy.c) solves the same quadratics."""
    kr = m.resistance / m.torque_constant ** 2
    I, F, C = m.inertia, m.viscous_friction, m.constant_torque
    tau = (I * ac + F * vc + C, I * jc + F * ac, I * k * k * ac + F * jc)
    w = (vc + kr * tau[0], ac + kr * tau[1], jc + kr * tau[2])
    out = []
    for f0, f1, f2 in (tau, w):
        roots = []
        for kappa in (k, -k):
            c2, c1, c0 = f2 + kappa * f1, 2.0 * (f1 + kappa * f0), 2.0 * f0
            big = max(abs(c2), abs(c1), abs(c0))
            if not 0.0 < big < math.inf:
                continue
            for sig in real_quadratic_roots(c2 / big, c1 / big, c0 / big):  # scaled: no overflow
                ks = kappa * sig
                if ks >= 0.0:
                    s = math.log1p(ks) / kappa
                    if -h < s < h:
                        roots.append(s)
        out.append(roots)
    return out


def polish_root(f, s: float, lo: float, hi: float) -> float:
    """The root of f next to its estimate s in [lo, hi], by brentq on the nearest bracket: the
    half-width grows from ROOT_BRACKET_START (hi - lo) by ROOT_BRACKET_GROWTH until f changes
    sign on one side of s.  Without a sign change in reach (f touches zero), s itself."""
    fs = f(s)
    if fs == 0.0:
        return s
    span = hi - lo
    half = ROOT_BRACKET_START * span
    while True:
        a, b = max(lo, s - half), min(hi, s + half)
        fa, fb = f(a), f(b)
        if fa * fs < 0.0:
            return brentq(f, a, s, xtol=1e-15 * span, rtol=8.9e-16)
        if fs * fb < 0.0:
            return brentq(f, s, b, xtol=1e-15 * span, rtol=8.9e-16)
        if a == lo and b == hi:
            return s
        half *= ROOT_BRACKET_GROWTH


def _poly_factors(m: Motor, vc: float, ac: float, jc: float):
    """Coefficients (c0, c1, c2) in s of tau and of w = v + (Ra/kt^2) tau on a k = 0 arc."""
    kr = m.resistance / m.torque_constant ** 2
    t0 = m.inertia * ac + m.viscous_friction * vc + m.constant_torque
    t1 = m.inertia * jc + m.viscous_friction * ac
    t2 = 0.5 * m.viscous_friction * jc
    return (t0, t1, t2), (vc + kr * t0, ac + kr * t1, 0.5 * jc + kr * t2)


def poly_factor_roots(m: Motor, vc: float, ac: float, jc: float, h: float):
    """The roots in s in (-h, h) of tau and of w on a k = 0 arc (quadratics in s), move frame:
    ([tau roots], [w roots])."""
    return [[r for r in real_quadratic_roots(c2, c1, c0) if -h < r < h]
            for c0, c1, c2 in _poly_factors(m, vc, ac, jc)]
