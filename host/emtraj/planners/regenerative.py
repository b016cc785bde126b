"""The regenerative planner (paper section 3): minimum of the integral of P.

Everything is solved in the move frame (positive displacement D from 0, see
`emtraj.axis.model`).  With regeneration the cost is time-reversal symmetric, so
the optimum is antisymmetric in acceleration about tf/2 (docs/errata.md): the
second half is the mirror image of the first and the central optimal arc has
zero acceleration at its centre.

The optimal arc (Eq. 17-19) is written about its centre s = 0, where a = 0:

    a(s) = j_m S1(s),  v(s) = v_m + j_m C2(s),  p(s) = D/2 + v_m s + j_m S3(s)

(S1, C2, S3 as in `emtraj.motion.arcs`, with k = lambda; for lambda h > 300 j_m and the basis are
held scaled by e^{E}, E = lambda h, `arcs.basis`: `RegenSolution.jm` is j_m e^{E} and
`RegenSolution.scale` is E, so that stiff arcs neither overflow nor underflow).  Every case of Fig. 3 then
reduces to one unknown and a scalar root (scipy brentq):

A. Paper structure (Fig. 2a): constrained start of length t* (jerk ramp,
   then constant alim when t* >= t1 = alim/jlim: Eqs. 25/26 with the errata's
   swap), then the optimal arc on [t*, tf - t*].  With h = tf/2 - t*:
   a(-h) = a*  gives  j_m = -a*/S1(h);  v(-h) = v*  gives v_m = v* - j_m C2(h);
   the residual is the position at the centre minus D/2 (Eq. 23/27).
   Without a jerk limit the start is an acceleration step to alim (or, with no
   acceleration limit either, Eq. 21 itself: t* = 0 and the acceleration
   steps at both ends, because the jerk is unbounded).

A+v. Velocity limit (Fig. 2b, section 3.3): the optimal arc is split at its
   centre by a cruise at vlim.  Unknown h, the half-arc length: velocity
   continuity v* + a* tanh(lambda h/2)/lambda = vlim gives t* in closed form;
   the residual is the displacement (Eq. 32, with the cruise of Eq. 35).

B. Braked entry (not in the paper).  The optimal arc's jerk is
   lambda^2 (v - v_K) and is largest in magnitude at the arc's ends; close to
   t_min structure A would need more than jlim there.  The start then brakes
   the acceleration at -jlim before entering the arc: [+j ta, (alim tp),
   -j tb] -> arc.  The family is written by r, minus the arc's end jerk over
   jlim: j_m cosh(lambda h) = -r jlim, so the arc is entered at acceleration
   c jlim with c = r tanh(lambda h)/lambda, and the ramps follow in closed
   form from c and the remaining time; the residual in h is again the
   position (or displacement, with a cruise).
   - r = 1: the jerk is continuous (= -jlim) at the junction (structure B
     proper); as h -> 0 this becomes the minimum-time double-S.
   - r = 0: j_m = 0, the "arc" is a cruise: the double-S of duration tf.
   - r < 0 (no cruise): the -jlim ramp takes the acceleration past zero, the
     velocity overshoots (its peak, where the ramp crosses a = 0, must stay
     within vlim) and the arc is entered with a < 0 and dips between its ends.
     Near t_min this is often the optimum (the referee's profiles have this
     form): 0.03 % below the double-S on an axis with lambda tf = 39 at 1.017
     t_min, where the family in r >= 0 had nothing cheaper than the double-S.
   - r = -1 and beyond: a +jlim piece td before the arc, which the arc
     continues in jerk: [+j, (alim), -j, +j td] -> arc with end jerk +jlim.
   The member is chosen by the family's optimality condition (`braked_entry`,
   docs/method.md): the energy moves with the entry's switch times only, as the
   switching function G (the integral of g = 2 R a + 2 Q (D/2 - p) - mu (T - t)
   from the switch to the junction, g vanishing on the arc) at each; along r the
   stationary point is the root of G at the start of the -jlim ramp
   (`entry_switching`), along td (when the best r is -1) the root of the slope
   (`td_slope`).  The ends of the family within the limits (by bisection) are
   candidates too.  With a cruise at vlim (B+v) only r in (0, 1] is a member: the root of
   the energy's slope in r (`cruise_slope`), or a bounded 1-D minimisation of the
   closed-form energy where that root has no bracket (`braked_entry_cruise`).

The planner tries A, then A+v if the peak velocity exceeds vlim, then B (and
B+v) if the arc's jerk exceeds jlim; `profile.finish` checks the result, and a braked
entry gives way to the double-S where that is cheaper (`fallback.settle`, rule 1).  The
solution (`RegenSolution`) goes with the trajectory in `PlanMeta.solution`: the
dissipative planner starts from it.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace

from scipy.optimize import brentq, minimize_scalar

from ..axis.limits import Limits, Move
from ..axis.model import Motor
from ..errors import PlannerError
from ..motion.arcs import Arc, ArcKind
from ..motion.profile import (ArcFns, Segment, chain_arcs, chain_end, check_rate, finish, hold_trajectory,
                              mirror_arc, require_feasible, to_world)
from ..motion.trajectory import PlanMeta, Trajectory, arcs_energy, switch_times
from .fallback import settle

# Halvings that locate an end of the braked-entry family (`fitting_end`): 2^-32 ~ 2e-10 of the
# bracket (in r, of at most 2; in td, of at most tf/4).
BISECTIONS = 32
# Of which the first COARSE_BISECTIONS (2^-12 ~ 2.4e-4 of the bracket) are always made, the rest
# only where the end may be the optimum (`fitting_end`'s refine).
COARSE_BISECTIONS = 12
# Tolerance of the root in r of the braked entry's switching function (`stationary_r`): the
# energy is flat to second order there, so 1e-10 fixes it to ~1e-15 relative.
R_XTOL = 1e-10
# The probes that bracket the root of the cruise family's slope from r = 1/2 (`stationary_cruise`):
# r = x_k towards 0 (x_k = 0.5 * 0.75^k, k = 1 .. 10, down to 0.028: the family stops solving
# well above r = 0, so the steps are gentle) and 1 - x_k towards 1 (x_k = 0.5 * 0.25^k, k = 1 .. 6,
# up to 1 - 1.2e-4: the optimum is often close to r = 1, where the slope vanishes).
CRUISE_PROBES = {False: (10, 0.75), True: (6, 0.25)}  # towards r = 1?: (probes, ratio)


def fitting_end(probe, inside, outside, refine=None):
    """The last point from `inside` (fits) towards `outside` (does not) that fits, by
    BISECTIONS halvings of the bracket: the end of a family's members within the limits.
    With `refine`, the halvings stop after COARSE_BISECTIONS unless refine(the end so far) is
    true (the end may be the family's optimum: it is cheaper than the member the search
    started from; where it is not, the energy rises towards that end, so its exact place
    does not matter).

    probe(x) is (fits, margin, reach): whether the member x fits, its margin to the limits
    (`RegenSolver.member_margin`, >= 0 where it fits, None where it does not solve) and its
    residual at the shortest arc (`RegenSolver.reach`: the member stops solving where that
    changes sign).  The halvings are those of a plain bisection, but a midpoint is tested
    only where the place of the family's end is not known yet: the end is held in a bracket
    [p_in, p_out] (p_in fits, p_out does not), which each probe narrows, at the root of the
    fit function (the lesser of the margin and the reach over the reach at `inside`)
    interpolated between the bracket's ends (regula falsi, the Illinois way: the end kept
    twice has its value halved), or at the midpoint where that is not known at p_out.  A
    midpoint on p_in's side fits and one on p_out's side does not, so where the members that
    fit form an interval the end is the bisection's to the bit, after a few probes instead
    of one per halving."""
    d = 1.0 if outside > inside else -1.0  # the direction from inside to outside
    reach_in = probe(inside)[2]

    def fit_value(x):  # (fits, the fit function or None: see above)
        fits, margin, reach = probe(x)
        value = reach / reach_in if reach_in != 0.0 and math.isfinite(reach / reach_in) else None
        if margin is not None:
            value = margin if value is None else min(margin, value)
        if value is not None and (value >= 0.0) != fits:  # no root of it there
            value = None
        return fits, value

    p_in, m_in = inside, fit_value(inside)[1]
    p_out, m_out = outside, fit_value(outside)[1]
    kept = 0  # the bracket's end kept by the last probes: +1 p_in, -1 p_out (Illinois)
    for i in range(BISECTIONS):
        if i == COARSE_BISECTIONS and refine is not None and not refine(inside):
            break
        mid = 0.5 * (inside + outside)
        while d * (mid - p_in) > 0.0 and d * (p_out - mid) > 0.0:  # the end not known there
            x = mid
            if m_in is not None and m_out is not None and m_in > m_out:
                x = p_in + (p_out - p_in) * (m_in / (m_in - m_out))
                if not (d * (x - p_in) > 0.0 and d * (p_out - x) > 0.0):
                    x = mid
            fits, m = fit_value(x)
            if fits:
                p_in, m_in = x, m
                if kept == -1 and m_out is not None:
                    m_out *= 0.5
                kept = -1
            else:
                p_out, m_out = x, m
                if kept == 1 and m_in is not None:
                    m_in *= 0.5
                kept = 1
        inside, outside = (mid, outside) if d * (mid - p_in) <= 0.0 else (inside, mid)
    return inside


def _brentq(f, lo, hi, scale, xtol=1e-30):
    """brentq to xtol scale plus (almost) machine precision on the unknown, with a clear
    failure."""
    try:
        return brentq(f, lo, hi, xtol=xtol * scale, rtol=8.9e-16, maxiter=200)
    except ValueError as exc:  # no sign change: the structure does not apply
        raise _NoRoot(str(exc)) from exc


class _NoRoot(Exception):
    pass


# The xtol of a braked-entry member's roots in h, over tf (`warm_root`).  Where a member's arc
# vanishes (h ~ 1e-11 tf, the family's end in td) its residual is rounding noise over a bracket
# ~1e-14 tf wide, which the relative tolerance alone would halve ~40 times down to ~1e-26 tf;
# elsewhere (h >~ 1e-2 tf) the relative tolerance is the tighter.
MEMBER_XTOL = 1e-17
# The xtol of the ramps' end in h, over tf: it bounds the arc the residual's root searches (h
# beyond it, a ramp is negative), and the members' roots lie well inside it or within 1e-12 tf
# of it; its warm start (the previous member's end, on a line of slope -1/2 in h) lands within
# rounding of it, so the first bracket is the root.
RAMPS_XTOL = 1e-13

# Secant steps from the previous member's root before a member's solve gives up its warm start
# (`warm_root`) and takes the cold root over the whole bracket.
WARM_STEPS = 4


class _Traced:
    """f, remembering its first two evaluations at distinct points: the chord through them
    (over the warm start's Newton step, or the cold root's bracket) is the slope the next
    member's solve starts with.  (The last evaluations, within rounding of the root, would
    give a slope of rounding noise.)"""

    def __init__(self, f):
        self.f, self.first = f, []

    def __call__(self, x):
        y = self.f(x)
        if len(self.first) < 2 and (not self.first or self.first[0][0] != x):
            self.first.append((x, y))
        return y

    def slope(self):
        """The chord's slope through the first two evaluations, or None."""
        if len(self.first) < 2:
            return None
        (x0, y0), (x1, y1) = self.first
        s = (y1 - y0) / (x1 - x0)
        return s if math.isfinite(s) and s != 0.0 else None


def warm_root(f, lo, hi, scale, hint, xtol):
    """The root of f on [lo, hi] (`_brentq` to xtol scale), started warm from
    hint = (x0, slope): the root of the member solved before along the search and the
    residual's slope there.  A Newton step with that slope, then up to WARM_STEPS secant steps,
    each within (lo, hi) and at least the root's relative tolerance long (so that a start on
    the root brackets it); the first two points of opposite signs bracket the root for
    `_brentq`.  Where none is found (or hint is None) the cold root on [lo, hi] is taken, so a
    warm start never does worse than it: the residuals are monotone in h (the members solved on
    the bench problems have one sign change on [lo, hi]), so a bracket inside (lo, hi) holds
    the cold root's root."""
    if hint is None or not lo < hint[0] < hi:
        return _brentq(f, lo, hi, scale, xtol)
    def step(x, dx):  # x + dx, but at least the root's relative tolerance away from x
        if math.isnan(dx):
            return dx
        floor = 2.0 * 8.9e-16 * abs(x)
        return x + (dx if abs(dx) >= floor else math.copysign(floor, dx))

    x_prev, slope = hint
    f_prev = f(x_prev)
    if f_prev == 0.0:
        return x_prev
    x = step(x_prev, -f_prev / slope)
    for _ in range(WARM_STEPS):
        if not lo < x < hi:
            break
        fx = f(x)
        if fx == 0.0:
            return x
        if not (math.isfinite(fx) and math.isfinite(f_prev)) or fx == f_prev:
            break
        if (fx < 0.0) != (f_prev < 0.0):
            return _brentq(f, min(x, x_prev), max(x, x_prev), scale, xtol)
        x, x_prev, f_prev = step(x, -fx * (x - x_prev) / (fx - f_prev)), x, fx
    return _brentq(f, lo, hi, scale, xtol)


@dataclass(frozen=True)
class RegenSolution:
    """One profile of the regenerative planner in the move frame (module doc): the start's
    segments, the optimal arc written about its centre, and the cruise at vlim."""

    structure: str  # "A", "A+v", "B" or "B+v" (module doc)
    ts: float  # s, length of the start (the pieces before the arc)
    h: float  # s, the arc's half length (centre to end; with a cruise, the half arc)
    jm: float  # rad/s^3, the arc's jerk coefficient j_m, times e^{E} when scaled
    scale: float  # E, the exponent the arc's basis is held scaled by (`arcs.basis`; 0: plain)
    vm: float  # rad/s, the velocity at the arc's centre (vlim with a cruise)
    segments: list[Segment]  # the start's constant-jerk pieces (`profile.chain_arcs`)
    cruise: float  # s, the cruise at vlim between the two half arcs (0: none)
    a_entry: float | None = None  # rad/s^2, the free start's step into the arc (Eq. 21), else None
    # a member of the braked-entry family (structures B, B+v: `RegenSolver.member_B`), else None
    pieces: tuple | None = None  # s, (ta, tp, tb, td): +jlim ramp, alim plateau, -jlim ramp, +jlim piece
    entry_ratio: float | None = None  # s, c: the acceleration entering the arc over jlim
    v_peak: float | None = None  # rad/s, the highest velocity of the entry and the arc
    a_low: float | None = None  # rad/s^2, the lowest acceleration (c jlim, or (c - td) jlim)
    residual: float | None = None  # rad, the position (or displacement) condition's residual

    @property
    def with_cruise(self) -> bool:
        """A cruise at vlim splits the arc (A+v, B+v)."""
        return self.structure.endswith("+v")

    @property
    def braked(self) -> bool:
        """The braked entry (B, B+v)."""
        return self.structure.startswith("B")


class RegenSolver:
    """The regenerative optimum for one axis, limits and move (move frame)."""

    def __init__(self, motor: Motor, limits: Limits, D: float, tf: float):
        self.motor, self.limits = motor, limits
        self.coef = motor.coefficients
        self.lam = self.coef.lam
        self.fn = ArcFns(self.lam)
        self.vlim, self.alim, self.jlim = limits.velocity, limits.acceleration, limits.jerk
        self.D, self.tf = D, tf
        self.t1 = self.alim / self.jlim if math.isfinite(self.jlim) else 0.0
        # the warm starts of the braked entry's member solves (`solve_member`, `_warm_root`): per
        # family (with a cruise or not) and root (the ramps' end, the residual), (root, slope,
        # s, (s, root) of the member before) of the member solved last
        self.hints = {}

    # -- structure A ---------------------------------------------------------
    def start_state(self, ts):
        """(a*, v*, p*) at the end of the constrained start of length ts (Eqs. 25-26, 28, 30)."""
        t1, jl, al = self.t1, self.jlim, self.alim
        if math.isinf(jl):  # acceleration step to alim at t = 0
            return al, al * ts, 0.5 * al * ts * ts
        if ts <= t1 or math.isinf(al):
            return jl * ts, 0.5 * jl * ts * ts, jl * ts ** 3 / 6.0
        dt = ts - t1
        # after the ramp (t1, jlim t1^2/2, jlim t1^3/6), constant alim for dt
        v1 = 0.5 * al * t1  # = jlim t1^2 / 2 (0 without a jerk limit)
        p1 = al * t1 * t1 / 6.0
        return al, v1 + al * dt, p1 + v1 * dt + 0.5 * al * dt * dt

    def start_segments(self, ts):
        t1, jl, al = self.t1, self.jlim, self.alim
        if math.isinf(jl):
            return [Segment(ArcKind.ACCEL, ts, 0.0, al)]
        if ts <= t1 or math.isinf(al):
            return [Segment(ArcKind.JERK_UP, ts, jl)]
        return [Segment(ArcKind.JERK_UP, t1, jl), Segment(ArcKind.ACCEL, ts - t1, 0.0)]

    def residual_A(self, ts):
        h = 0.5 * self.tf - ts
        a, v, p = self.start_state(ts)
        if h <= 0.0:
            return p - 0.5 * self.D
        E = self.fn.scale(h)
        jm = -a / self.fn.S1(h, E)
        vm = v - jm * self.fn.C2(h, E)
        return p + vm * h + jm * self.fn.S3(h, E) - 0.5 * self.D

    def solve_A(self):
        tf = self.tf
        if math.isinf(self.jlim) and math.isinf(self.alim):
            return self.free_start()
        if math.isinf(self.jlim):
            free = self.free_start()
            if abs(free.a_entry) <= self.alim:
                return free
        ts = _brentq(self.residual_A, 0.0, 0.5 * tf, tf)
        h = 0.5 * tf - ts
        a, v, _ = self.start_state(ts)
        E = self.fn.scale(h)
        jm = -a / self.fn.S1(h, E)
        return RegenSolution("A", ts, h, jm, E, v - jm * self.fn.C2(h, E), self.start_segments(ts), 0.0)

    def free_start(self):
        """Eq. 21: no jerk (and no acceleration) limit active; a steps at the ends."""
        h = 0.5 * self.tf
        E = self.fn.scale(h)
        jm = 0.5 * self.D / (self.fn.S3(h, E) - h * self.fn.C2(h, E))
        vm = -jm * self.fn.C2(h, E)
        return RegenSolution("A", 0.0, h, jm, E, vm, [], 0.0, a_entry=-jm * self.fn.S1(h, E))

    # -- structure A with a cruise at vlim ----------------------------------
    def ts_for_cruise(self, h):
        """t* with v* + a* T2(h) = vlim (velocity continuity into the half arc)."""
        T2, vl, jl, al, t1 = self.fn.T2(h), self.vlim, self.jlim, self.alim, self.t1
        if math.isinf(jl):
            return vl / al - T2
        ts = -T2 + math.sqrt(T2 * T2 + 2.0 * vl / jl)
        if ts <= t1 or math.isinf(al):
            return ts
        return vl / al + 0.5 * t1 - T2

    def residual_Av(self, h):
        ts = self.ts_for_cruise(h)
        a, _, p = self.start_state(ts)
        E = self.fn.scale(h)
        jm = -a / self.fn.S1(h, E) if h > 0.0 else 0.0
        tc = self.tf - 2.0 * ts - 2.0 * h
        return 2.0 * (p + self.vlim * h + jm * self.fn.S3(h, E)) + self.vlim * tc - self.D

    def residual_free_v(self, h):
        E = self.fn.scale(h)
        jm = -self.vlim / self.fn.C2(h, E)
        return 2.0 * (self.vlim * h + jm * self.fn.S3(h, E)) + self.vlim * (self.tf - 2.0 * h) - self.D

    def solve_Av(self):
        tf = self.tf
        if math.isinf(self.alim) or (math.isinf(self.jlim) and self._free_cruise_ok()):
            if math.isinf(self.jlim):
                h = _brentq(self.residual_free_v, 1e-9 * tf, 0.5 * tf, tf)
                E = self.fn.scale(h)
                jm = -self.vlim / self.fn.C2(h, E)
                return RegenSolution("A+v", 0.0, h, jm, E, self.vlim, [], tf - 2.0 * h)
        h = _brentq(self.residual_Av, 0.0, 0.5 * tf, tf)
        ts = self.ts_for_cruise(h)
        a, _, _ = self.start_state(ts)
        E = self.fn.scale(h)
        jm = -a / self.fn.S1(h, E)
        tc = tf - 2.0 * ts - 2.0 * h
        if ts < 0.0 or tc < -1e-12 * tf:
            raise _NoRoot("cruise structure does not fit")
        return RegenSolution("A+v", ts, h, jm, E, self.vlim, self.start_segments(ts), max(tc, 0.0))

    def _free_cruise_ok(self):
        """Without a jerk limit: is the free-start cruise within alim?"""
        try:
            h = _brentq(self.residual_free_v, 1e-9 * self.tf, 0.5 * self.tf, self.tf)
        except _NoRoot:
            return False
        E = self.fn.scale(h)
        jm = -self.vlim / self.fn.C2(h, E)
        return abs(jm * self.fn.S1(h, E)) <= self.alim

    # -- structure B: braked entry (jerk-saturated, or the family G between B and the double-S)
    def entry_ratio_B(self, h):
        """c = a_entry/jlim when the junction jerk is exactly -jlim: tanh(lambda h)/lambda."""
        E = self.fn.scale(h)
        return self.fn.S1(h, E) / self.fn.cosh(h, E)

    def piece_B(self, c, T1, td=0.0):
        """[+j ta, alim tp, -j tb, +j td] of total T1 ending at acceleration c jlim."""
        ta, tb, tp = 0.5 * (T1 + c) - td, 0.5 * (T1 - c), 0.0
        if self.jlim * ta > self.alim:
            ta, tb = self.t1, self.t1 + td - c
            tp = T1 - ta - tb - td
        return ta, tp, tb, td

    def piece_B_to_velocity(self, c, v):
        """[+j ta, alim tp, -j tb] ending at acceleration c jlim and velocity v.

        Without the plateau, tb = ta - c and v = jlim (ta^2 - c^2/2).
        """
        jl, al = self.jlim, self.alim
        ta = math.sqrt(max(v / jl + 0.5 * c * c, 0.0))
        tb, tp = ta - c, 0.0
        if jl * ta > al:
            ta, tb = self.t1, self.t1 - c
            tp = (v - 0.5 * al * self.t1 - 0.5 * jl * (self.t1 ** 2 - c * c)) / al
        return ta, tp, tb, 0.0

    def segments_B(self, ta, tp, tb, td):
        return [Segment(ArcKind.JERK_UP, ta, self.jlim), Segment(ArcKind.ACCEL, tp, 0.0),
                Segment(ArcKind.JERK_DOWN, tb, -self.jlim), Segment(ArcKind.JERK_UP, td, self.jlim)]

    def member_B(self, h, r, cruise, td=0.0):
        """The solution of the braked-entry family for half-arc h, end-jerk ratio r and
        final +jlim piece td (r = 1, td = 0: the jerk-continuous junction of structure B),
        with its residual.

        r is minus the arc's jerk at its ends over jlim: j_m cosh(lambda h) = -r jlim, so
        the entry acceleration is c jlim with c = r tanh(lambda h)/lambda (module doc)."""
        c = r * self.entry_ratio_B(h)
        E = self.fn.scale(h)
        jm = -c * self.jlim / self.fn.S1(h, E) if h > 0.0 else 0.0
        if cruise:
            pieces = self.piece_B_to_velocity(c, self.vlim + jm * self.fn.C2(h, E))
            segments = self.segments_B(*pieces)
            p, v, _ = chain_end(segments)
            tc = self.tf - 2.0 * (sum(pieces) + h)
            res = 2.0 * (p + self.vlim * h + jm * self.fn.S3(h, E)) + self.vlim * tc - self.D
            vm = self.vlim
        else:
            pieces = self.piece_B(c, 0.5 * self.tf - h, td)
            segments = self.segments_B(*pieces)
            p, v, _ = chain_end(segments)
            vm, tc = v - jm * self.fn.C2(h, E), 0.0
            res = p + vm * h + jm * self.fn.S3(h, E) - 0.5 * self.D
        # the entry's peak velocity: where its -jlim piece crosses a = 0 when it ends at
        # a_b < 0, v_b + a_b^2/(2 jlim) (c < 0, or td > 0); else the arc's centre
        _, v_b, a_b = chain_end(segments[:3])
        v_peak = v_b + 0.5 * a_b * a_b / self.jlim if a_b < 0.0 else max(v, vm)
        return RegenSolution("B+v" if cruise else "B", sum(pieces), h, jm, E, vm, segments, tc,
                             pieces=pieces, entry_ratio=c, v_peak=v_peak, a_low=min(c, c - td) * self.jlim,
                             residual=res)

    def solve_member(self, r, cruise, td=0.0):
        """Root in h of the braked-entry family for end-jerk ratio r and final +jlim piece td
        (`member_B`).  Both roots (the ramps' end, then the residual) start warm from the
        member solved before in the same family (`warm_root`, `hints`)."""
        tf = self.tf

        def ramps(h):  # the shorter of ta, tb: both must fit
            ta, _, tb, _ = self.member_B(h, r, cruise, td).pieces
            return min(ta, tb)

        lo = 1e-12 * tf
        hmax = 0.5 * tf
        if ramps(hmax) < 0.0:  # shorten the arc until they do
            hmax = self._warm_root(ramps, lo, hmax, (cruise, "ramps"), r - td / tf, RAMPS_XTOL)
        h = self._warm_root(lambda h: self.member_B(h, r, cruise, td).residual, lo, hmax,
                            (cruise, "residual"), r - td / tf, MEMBER_XTOL)
        sol = self.member_B(h, r, cruise, td)
        if min(sol.pieces) < -1e-12 * tf or sol.cruise < -1e-12 * tf:
            raise _NoRoot("braked entry does not fit")
        return replace(sol, cruise=max(sol.cruise, 0.0),
                       segments=self.segments_B(*(max(x, 0.0) for x in sol.pieces)))

    def _warm_root(self, f, lo, hi, key, s, xtol):
        """`warm_root` (to xtol tf) from hints[key] for the member at s along the search (s = r - td/tf: the
        family in td continues the one in r past r = -1): started at the root extrapolated
        linearly along the search from the two members solved last (where s is within twice
        their distance of the last), else at the last one's root, with its slope.  hints[key]
        then holds this root, the chord's slope of this solve (`_Traced`; the hint's slope
        where that has none), s, and the last member's (s, root)."""
        traced, hint = _Traced(f), self.hints.get(key)
        start = None
        if hint is not None:
            x1, slope, s1, prev = hint
            x_start = x1
            if prev is not None:
                s0, x0 = prev
                if s1 != s0 and abs(s - s1) <= 2.0 * abs(s1 - s0):
                    x_start = x1 + (x1 - x0) * ((s - s1) / (s1 - s0))
            start = (x_start, slope)
        x = warm_root(traced, lo, hi, self.tf, start, xtol)
        slope = traced.slope()
        if slope is None and hint is not None:
            slope = hint[1]
        self.hints[key] = None if slope is None else (x, slope, s, None if hint is None else (hint[2], hint[0]))
        return x

    def member_margin(self, sol):
        """How far a member without a cruise is within the velocity and acceleration limits
        `member_ok` checks, the lesser of (limit - value)/limit over them (< 0 outside; inf
        without either limit): where a family's members stop fitting, the root that
        `fitting_end` interpolates.  (The arc's end jerk is |r| jlim, within the limit by
        construction on the searches' |r| <= 1.)"""
        slack = 1.0 + 1e-12
        terms = [(self.vlim * slack, max(sol.vm, sol.v_peak)), (self.alim * slack, -sol.a_low)]
        return min(((lim - val) / lim for lim, val in terms if not math.isinf(lim)), default=math.inf)

    def reach(self, r, td=0.0):
        """The residual of the member (r, td) without a cruise at the shortest arc its solve
        tries (h = 1e-12 tf): the root in h stops existing where this changes sign (the arc
        shrinks to nothing), so `fitting_end` interpolates its root too."""
        return self.member_B(1e-12 * self.tf, r, False, td).residual

    def member_ok(self, sol):
        """Within the limits: the arc's end jerk, the velocity (at the arc's centre, or the
        entry's peak where it overshoots) and the lowest acceleration (c jlim at the arc's
        ends, or (c - td) jlim before the last +jlim piece)."""
        return (self.arc_jerk_ok(sol) and sol.vm <= self.vlim * (1.0 + 1e-12)
                and sol.v_peak <= self.vlim * (1.0 + 1e-12)
                and -sol.a_low <= self.alim * (1.0 + 1e-12))

    def solve_B(self):
        """Braked entry: the cheaper of the best member without a cruise (`braked_entry`) and
        with a cruise at vlim (`braked_entry_cruise`)."""
        cands = [c for c in (self.braked_entry(), self.braked_entry_cruise()) if c is not None]
        if not cands:
            raise _NoRoot("no braked-entry structure fits")
        return min(cands, key=lambda c: c[0])[1]

    def braked_entry(self):
        """(energy, solution) of the best braked entry without a cruise, or None.

        The family runs in r over [-1, 1] (`member_B`): from the arc entered with a < 0 and
        end jerk +jlim (the entry overshoots in velocity and the arc dips), through the
        double-S (r = 0), to the jerk-continuous junction of structure B (r = 1).  The
        members within the limits form an interval about r = 0; its ends, where one does
        not fit, are found by bisection (`fitting_end`: the entry's velocity peak meets
        vlim, or its lowest acceleration -alim; refined past COARSE_BISECTIONS only where
        the end is cheaper than the anchor).  The two ends and the stationary point between
        them, the root of the switching function (`stationary_r`, xtol 1e-10: the energy is
        flat to second order there, so this fixes it to ~1e-15 relative), are the
        candidates.  Where the best is r = -1, the family goes on in td, a +jlim piece
        before the arc, which the arc continues in jerk: the same bisection for the longest
        td that fits (at most tf/4: ta, tb >= 0; refined only while the energy still falls
        there), the root of the slope on [0, td_end] (`stationary_td`, xtol 1e-10 tf), and
        its end."""
        solved = {}  # (r, td) -> (the member within the limits or None, its margin or None)

        def probe(r, td=0.0):  # (fits, margin, reach) of the member (`fitting_end`)
            if (r, td) not in solved:
                try:
                    sol = self.solve_member(r, False, td)
                except _NoRoot:
                    sol = None
                margin = None if sol is None else self.member_margin(sol)
                solved[(r, td)] = (sol if sol is not None and self.member_ok(sol) else None, margin)
            return solved[(r, td)][0] is not None, solved[(r, td)][1], self.reach(r, td)

        def member(r, td=0.0):  # the member within the limits, or None
            probe(r, td)
            return solved[(r, td)][0]

        anchor = next((r for r in (0.0, 1.0) if member(r) is not None), None)
        if anchor is None:
            return None
        e_anchor = self.energy(member(anchor))
        penalty = e_anchor + 10.0 * abs(e_anchor) + 1.0  # above every member (E < 0 with gravity's help)
        energies = {}

        def cost(r, td=0.0):  # the energy, or the penalty where no member fits
            if (r, td) not in energies:
                sol = member(r, td)
                energies[(r, td)] = self.energy(sol) if sol is not None else penalty
            return energies[(r, td)]

        def r_end(outside):
            if member(outside) is not None:
                return outside
            return fitting_end(probe, anchor, outside, refine=lambda r: cost(r) < e_anchor)

        r_lo, r_hi = r_end(-1.0), r_end(1.0)
        cands = [(cost(r), r, 0.0) for r in (r_lo, r_hi)]
        r_opt = self.stationary_r(r_lo, r_hi) if r_hi > r_lo else None
        if r_opt is not None:
            cands.append((cost(r_opt), r_opt, 0.0))
        e, r, td = min(cands)
        if r_lo == -1.0 and r < -1.0 + 1e-6:  # on along td
            td_hi = 0.25 * self.tf
            if member(-1.0, td_hi) is None:  # refined only while the energy still falls there
                td_hi = fitting_end(lambda td: probe(-1.0, td), 0.0, td_hi,
                                    refine=lambda td: self.td_slope(member(-1.0, td)) < 0.0)
            td_opt = self.stationary_td(td_hi)
            cands += [(cost(-1.0, td), -1.0, td) for td in ([] if td_opt is None else [td_opt]) + [td_hi]]
            e, r, td = min(cands)
        return (e, member(r, td)) if e < penalty else None

    def entry_switching(self, sol, r):
        """The switching function G at the start of the member's -jlim piece (no cruise): the
        optimality condition of the family in r (module doc, "The braked entry's optimum").

        G(t) = integral from t to the junction ts of g, g(t) = 2 R a + 2 Q (D/2 - p) - mu (T - t),
        T = tf/2, with mu = 2 Q v(ts) + 2 R r jlim, the multiplier that makes g vanish on the arc
        (its jerk at ts is -r jlim).  Each constant-jerk piece integrates in closed form."""
        R, Q = self.coef.R, self.coef.Q
        segments = sol.segments
        _, v_s, _ = chain_end(segments)
        mu = 2.0 * Q * v_s + 2.0 * R * r * self.jlim
        p, v, a = chain_end(segments[:2])
        t = sol.pieces[0] + sol.pieces[1]
        total = 0.0
        for _, d, j, _ in segments[2:]:
            g, p, v, a, t = self.g_piece(mu, d, j, p, v, a, t)
            total += g
        return total

    def g_piece(self, mu, d, j, p, v, a, t):
        """The integral of g = 2 R a + 2 Q (D/2 - p) - mu (T - t) (`entry_switching`) over one
        constant-jerk piece (duration d, jerk j) entered at time t in the state (p, v, a), in
        closed form; returns it and the state (p, v, a, t) at the piece's end."""
        R, Q, T, half_D = self.coef.R, self.coef.Q, 0.5 * self.tf, 0.5 * self.D
        int_p = d * (p + d * (0.5 * v + d * (a / 6.0 + d * j / 24.0)))
        dv = d * (a + 0.5 * d * j)
        g = 2.0 * R * dv + 2.0 * Q * (half_D * d - int_p) - mu * (d * (T - t - 0.5 * d))
        return g, p + d * (v + d * (0.5 * a + d * j / 6.0)), v + dv, a + d * j, t + d

    def td_slope(self, sol):
        """The derivative of the energy along the family in td at r = -1 (over 2 jlim; its sign
        and its zero are what the search needs), by the switching function: the energy moves
        with the three switch times of the entry, t1 = ta, t2 = ta + tp, t3 = t2 + tb, as
        dE/dtd ~ t1' G(t1) + t2' G(t2) - 2 t3' G(t3) (the jerk steps by -jlim at t1 and t2, by
        +2 jlim at t3; none at the junction), each t_k' = dt_k/dtd + dt_k/dh h' with the half arc
        h following the position condition, h' = -res_td/res_h (module doc).  The pieces'
        derivatives come from `piece_B`'s closed forms, the residual's from the entry's state
        (lengthening piece k by e moves the entry's end by e (a_k + u_k rho, v_k + a_k rho +
        u_k rho^2/2) in (v, p), rho the time after piece k)."""
        R, Q, jl, r = self.coef.R, self.coef.Q, self.jlim, -1.0
        h, E = sol.h, sol.scale
        ch, S1, C2, S3 = (self.fn.cosh(h, E), self.fn.S1(h, E), self.fn.C2(h, E), self.fn.S3(h, E))
        tau = S1 / ch
        sech2 = 1.0 / (ch * ch) if E == 0.0 else 0.0
        W = (S3 - h * C2) / ch
        dW = -tau * (h + self.lam * self.lam * W)
        # d(piece)/d(c, T1, td), piece_B's two branches
        if sol.pieces[1] != 0.0:
            dpieces = ((0.0, 0.0, 0.0), (1.0, 1.0, -2.0), (-1.0, 0.0, 1.0), (0.0, 0.0, 1.0))
        else:
            dpieces = ((0.5, 0.5, -1.0), (0.0, 0.0, 0.0), (-0.5, 0.5, 0.0), (0.0, 0.0, 1.0))
        dc_dh = r * sech2
        d_h = [dc * dc_dh - dT1 for dc, dT1, _ in dpieces]
        d_td = [dtd for _, _, dtd in dpieces]
        # the entry's states at the pieces' ends, and the integrals of g over each piece
        ts = sum(sol.pieces)
        _, v_e, _ = chain_end(sol.segments)
        mu = 2.0 * Q * v_e + 2.0 * R * r * jl
        p = v = a = t = 0.0
        res_h, res_td, integrals = v_e - r * jl * dW, 0.0, []
        for k, (_, d, j, _) in enumerate(sol.segments):
            g, p, v, a, t = self.g_piece(mu, d, j, p, v, a, t)
            integrals.append(g)
            rho = ts - t
            dres = v + a * rho + 0.5 * j * rho * rho + h * (a + j * rho)
            res_h += dres * d_h[k]
            res_td += dres * d_td[k]
        dh = -res_td / res_h
        G1 = integrals[1] + integrals[2] + integrals[3]
        G2 = integrals[2] + integrals[3]
        G3 = integrals[3]
        t1 = d_td[0] + d_h[0] * dh
        t2 = t1 + d_td[1] + d_h[1] * dh
        t3 = t2 + d_td[2] + d_h[2] * dh
        return 0.5 * (t1 * G1 + t2 * G2) - t3 * G3

    def cruise_slope(self, sol, r):
        """The derivative of the energy along the family with a cruise (B+v) in r, over 2 (its
        sign and its zero are what the search needs).  With mu = 2 Q vlim, g vanishes on the
        cruise and is 2 R j_m (t - t_c) on the half arc (t_c its end), so the energy moves with
        the entry's switch times (G at ta and ta + tp, jlim each) and with the half arc itself:
        2 R j_m (j_m' (h C2 - S3) - j_m t_c' (C2 - h S1)); dE/dr = L_r + L_h h',
        h' = -res_r/res_h (module doc; the pieces' derivatives from piece_B_to_velocity)."""
        R, Q, jl = self.coef.R, self.coef.Q, self.jlim
        h, E, lam2 = sol.h, sol.scale, self.lam * self.lam
        ch, S1, C2, S3 = (self.fn.cosh(h, E), self.fn.S1(h, E), self.fn.C2(h, E), self.fn.S3(h, E))
        tau = S1 / ch
        sech2 = 1.0 / (ch * ch) if E == 0.0 else 0.0
        c_h, c_r = r * sech2, tau
        v_h, v_r = -r * jl * S1 * sech2, -jl * C2 / ch
        ta, tp, c = sol.pieces[0], sol.pieces[1], r * tau  # c: the entry ratio
        if tp != 0.0 or self.jlim * ta > self.alim:  # after an alim plateau
            dta, dtp, dtb = (0.0, 0.0), (jl * c / self.alim, 1.0 / self.alim), (-1.0, 0.0)
        else:  # d/d(c, v)
            dta = (c / (2.0 * ta), 1.0 / (2.0 * jl * ta))
            dtp, dtb = (0.0, 0.0), (dta[0] - 1.0, dta[1])
        dpieces = (dta, dtp, dtb)
        d_h = [dc * c_h + dv * v_h for dc, dv in dpieces]
        d_r = [dc * c_r + dv * v_r for dc, dv in dpieces]
        ts = sum(sol.pieces)
        mu = 2.0 * Q * self.vlim
        p = v = a = t = 0.0
        jm = sol.jm
        res_h, res_r, integrals = 2.0 * jm * (C2 - lam2 * tau * S3), -2.0 * jl * S3 / ch, []
        for k, (_, d, j, _) in enumerate(sol.segments[:3]):
            g, p, v, a, t = self.g_piece(mu, d, j, p, v, a, t)
            integrals.append(g)
            rho = ts - t
            dres = 2.0 * (v + a * rho + 0.5 * j * rho * rho) - 2.0 * self.vlim
            res_h += dres * d_h[k]
            res_r += dres * d_r[k]
        G1, G2 = integrals[1] + integrals[2], integrals[2]
        decay = math.exp(-E) if E > 0.0 else 1.0
        arc = (2.0 * R * decay * jm * ((-jl / ch) * (h * C2 - S3) - jm * (d_r[0] + d_r[1] + d_r[2]) * (C2 - h * S1)),
               2.0 * R * decay * jm * ((-jm * lam2 * tau) * (h * C2 - S3) - jm * (d_h[0] + d_h[1] + d_h[2] + 1.0) * (C2 - h * S1)))
        L_r = jl * (d_r[0] * G1 + (d_r[0] + d_r[1]) * G2) + arc[0]
        L_h = jl * (d_h[0] * G1 + (d_h[0] + d_h[1]) * G2) + arc[1]
        return L_r - L_h * res_r / res_h

    def stationary_td(self, td_hi):
        """The td in (0, td_hi) where the family's energy at r = -1 is stationary: the root of
        `td_slope` (brentq, xtol R_XTOL tf), or None (no sign change, or a member that does not
        solve)."""
        def slope(td):
            return self.td_slope(self.solve_member(-1.0, False, td))

        try:
            s_lo, s_hi = slope(0.0), slope(td_hi)
            if not (s_lo < 0.0 < s_hi or s_hi < 0.0 < s_lo):
                return None
            return brentq(slope, 0.0, td_hi, xtol=R_XTOL * self.tf, rtol=8.9e-16, maxiter=200)
        except (_NoRoot, ValueError, RuntimeError):
            return None

    def stationary_r(self, r_lo, r_hi):
        """The r in (r_lo, r_hi) where the family's energy is stationary: the root of
        `entry_switching` (brentq, xtol R_XTOL), or None when it keeps its sign over the
        interval (the minimum is at an end) or a member on the way does not solve."""
        def switching(r):
            return self.entry_switching(self.solve_member(r, False), r)

        try:
            s_lo, s_hi = switching(r_lo), switching(r_hi)
            if not (s_lo < 0.0 < s_hi or s_hi < 0.0 < s_lo):
                return None
            return brentq(switching, r_lo, r_hi, xtol=R_XTOL, rtol=8.9e-16, maxiter=200)
        except (_NoRoot, ValueError, RuntimeError):
            return None

    def braked_entry_cruise(self):
        """(energy, solution) of the best braked entry with a cruise at vlim, or None: the
        jerk-continuous junction (r = 1), which must fit, and the root of the energy's slope
        in r (`stationary_cruise`), or where that has no bracket a bounded 1-D minimisation of
        the energy over r in [0, 1].  For r < 0 the half arc would fall from above vlim
        to it; r = 0 is no member (the arc is the cruise)."""
        try:
            sol_B = self.solve_member(1.0, True)
        except _NoRoot:
            return None
        if not self.member_ok(sol_B):
            return None
        e_B = self.energy(sol_B)
        penalty = e_B + 10.0 * abs(e_B) + 1.0  # above every member (E < 0 with gravity's help)

        def cost(r):
            try:
                sol = self.solve_member(r, True)
            except _NoRoot:
                return penalty
            return self.energy(sol) if self.member_ok(sol) else penalty

        cands = [(e_B, sol_B)]
        r_opt = self.stationary_cruise()
        if r_opt is not None:  # the root of the slope, when it fits
            sol = self.solve_member(r_opt, True)
            if self.member_ok(sol):
                cands.append((self.energy(sol), sol))
                return min(cands, key=lambda c: c[0])
        # no bracket of the slope's root: the bounded minimisation of the energy
        res = minimize_scalar(cost, bounds=(0.0, 1.0), method="bounded", options={"xatol": 1e-10})
        if res.fun < penalty:
            sol = self.solve_member(res.x, True)
            cands.append((self.energy(sol), sol))
        return min(cands, key=lambda c: c[0])

    def stationary_cruise(self):
        """The r in (0, 1) where the energy of the family with a cruise is stationary: the root
        of `cruise_slope` (brentq, xtol R_XTOL), bracketed from r = 1/2 by CRUISE_PROBES
        towards the side the energy falls to (1 - x_k above, x_k below), or None (no
        bracket, or a member that does not solve).  The slope vanishes at r = 1 itself (the
        jerk-continuous junction), so the bracket stops short of it."""
        def slope(r):
            return self.cruise_slope(self.solve_member(r, True), r)

        try:
            lo = hi = 0.5
            s_mid = slope(0.5)
            if s_mid == 0.0:
                return 0.5
            x, found = 0.5, False
            probes, ratio = CRUISE_PROBES[s_mid < 0.0]
            for _ in range(probes):
                x *= ratio
                if s_mid < 0.0:  # the energy falls towards r = 1
                    if slope(1.0 - x) > 0.0:
                        hi, found = 1.0 - x, True
                        break
                elif slope(x) < 0.0:
                    lo, found = x, True
                    break
                else:
                    hi = x
            if not found:
                return None
            return brentq(slope, lo, hi, xtol=R_XTOL, rtol=8.9e-16, maxiter=200)
        except (_NoRoot, ValueError, RuntimeError):
            return None

    def energy(self, sol):
        """Regenerative energy of a move-frame solution (for the 1-D minimisation)."""
        return arcs_energy(self.arcs(sol), self.motor, True)

    # -- driver ----------------------------------------------------------------
    def arc_jerk_ok(self, sol):
        if math.isinf(self.jlim):
            return True
        return abs(sol.jm) * self.fn.cosh(sol.h, sol.scale) <= self.jlim * (1.0 + 1e-12)

    def solve(self):
        sol = self.solve_A()
        if sol.vm > self.vlim:
            try:
                sol = self.solve_Av()
            except _NoRoot:
                sol = None
        if sol is None or not self.arc_jerk_ok(sol):
            sol = self.solve_B()
        return sol

    def arcs(self, sol):
        """Move-frame arcs of a solution (first half, centre, mirrored second half)."""
        tf, D, lam = self.tf, self.D, self.lam
        first = chain_arcs(sol.segments)
        ts, h, jm, vm, E = sol.ts, sol.h, sol.jm, sol.vm, sol.scale
        if sol.cruise <= 0.0 and not sol.with_cruise:
            whole = Arc(ArcKind.OPTIMAL, ts, 2.0 * h, lam, 0.5 * D, vm, 0.0, jm, E)
            centre = whole.span(ArcKind.OPTIMAL, ts, -h, 2.0 * h) if h > 0 else []
            half = first
        else:
            # half arc ending at the cruise: anchor state (pc, vlim, 0, jm) at its end
            pc = 0.5 * D - 0.5 * sol.cruise * vm
            probe = Arc(ArcKind.OPTIMAL, ts, h, lam, pc, vm, 0.0, jm, E)
            half = first + (probe.span(ArcKind.OPTIMAL, ts, -h, h) if h > 0 else [])
            centre = ([Arc(ArcKind.CRUISE, ts + h, sol.cruise, 0.0, 0.5 * D, vm, 0.0, 0.0)]
                      if sol.cruise > 0 else [])
        second = [mirror_arc(a, tf, D) for a in reversed(half)]
        return half + centre + second


def plan_regenerative(motor: Motor, limits: Limits, move: Move) -> Trajectory:
    """The minimum of the integral of P under the limits (section 3)."""
    tm = require_feasible(limits, move)
    D = abs(move.distance)
    if D == 0.0:
        return hold_trajectory(motor, limits, move, "regenerative")
    check_rate(motor.coefficients.lam, move.duration)
    solver = RegenSolver(motor.in_move_frame(move.direction), limits, D, move.duration)
    try:
        sol = solver.solve()
    except _NoRoot as exc:
        raise PlannerError(f"regenerative planner found no profile structure for this move ({exc})") from exc
    arcs = to_world(solver.arcs(sol), move)
    traj = Trajectory(arcs, motor, limits, move, "regenerative", _case_name(sol, solver), tm,
                      switch_times=switch_times(arcs), meta=PlanMeta(solution=sol))
    # a braked entry gives way to the double-S where that is cheaper (the fallback policy)
    return settle("regenerative", finish(traj))


def _case_name(sol, solver) -> str:
    active = []
    if sol.segments:
        kinds = {seg.kind for seg in sol.segments if seg.duration > 0}
        if ArcKind.JERK_UP in kinds:
            active.append("jerk")
        if ArcKind.ACCEL in kinds:
            active.append("acceleration")
    if sol.with_cruise:
        active.append("velocity")
    name = "+".join(active) if active else "unconstrained"
    if sol.braked:
        name += " (jerk-saturated entry)"
    return name
