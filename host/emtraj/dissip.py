"""The dissipative planner (paper section 4): minimum of the integral of max(P, 0).

Negative power is burnt in a brake resistor, so braking is free while the
motor generates.  The optimum (Fig. 4a) is, in the move frame:

    constrained start (t*)  ->  optimal arc (Eq. 17)  ->  coast (zero torque)
    ->  constrained braking (jerk down, -alim if reached, jerk up to a = 0 at tf)

Derivations (the paper's section 4.1 is partly garbled; ERRATA.md):

* Coast arc.  Zero power means zero torque (the paper's Bolzano argument:
  current reaches zero before the voltage can), I a + F v + C = 0, so
  a' = -(F/I) a and v = c1 exp(-F t/I) - C/F (Eq. 42): in the arc family of
  `emtraj.arcs` it is k = F/I with j = -k a.  For F = 0 it is the constant
  deceleration a = -C/I (k = 0, j = 0).
* Switch time t_m (Eqs. 37-40).  On the optimal arc written from its start,
  a = P z + M/z and v = (P z - M/z)/lambda + v0 with z = exp(lambda s),
  P = (a* + j0/lambda)/2, M = (a* - j0/lambda)/2, v0 = v* - j0/lambda^2.
  Then z tau = alpha1 z^2 + alpha2 z + alpha3 with alpha1 = P (I + F/lambda),
  alpha2 = F v0 + C, alpha3 = M (I - F/lambda) (Eq. 39 up to the factor 2Q/lambda).
  The switch is the smallest root z > 1 (s > 0): the first time the torque
  reaches zero after the start; a later root would follow a stretch of
  negative torque, where power would be burnt.  The root is polished by
  Newton steps on the stable arc evaluation (tau' = I j + F a).  For F = 0,
  tau is linear in s.  Acceleration is continuous into the coast because
  I a + F v + C = 0 holds on both sides of t_m.
* Braking piece (replaces the garbled Eq. 45).  From the coast state
  (a_so < 0, v_so) with T_b = tf - t_so left: jerk -jlim for tb1, -alim for
  tb2 if reached, +jlim for tb3 up to a = 0 at tf.  Without the plateau,
  tb3 = tb1 - a_so/jlim and tb1 + tb3 = T_b give tb1 = (T_b + a_so/jlim)/2;
  with it, tb1 = (alim + a_so)/jlim, tb3 = alim/jlim, tb2 = T_b - tb1 - tb3.
  Its displacement and velocity change follow from `profile.chain_end`.
* Continuity conditions (Eqs. 46-47): at tf the velocity is zero and the
  position is D.  Given the coast length sigma they fix the two remaining
  unknowns (t*, j0); scipy.optimize.root (hybr, xtol 1e-13) solves them from the
  regenerative optimum as the first guess, each member warm-starting the next.
* Eq. 48: sigma is chosen by scipy's bounded scalar minimiser on the exact
  energy.  sigma < 0 continues the family smoothly past sigma = 0: the arc
  is left at t_m + sigma, before the torque reaches zero, straight into
  braking (no coast) -- a structure the paper does not name.
* Velocity limit (Fig. 4b, section 4.2): the arc ends at vlim with zero
  acceleration (as in section 3.3), then the cruise, then a second optimal
  arc that leaves vlim with zero acceleration and the same jerk (the costate
  p1 is constant, so both arcs share the particular velocity of Eq. 17: this
  is the paper's "Eq. 31 with t_o*"), until the torque is zero; then the
  coast and the braking piece.  Unknowns t*, the cruise time and sigma; the
  same two conditions and the same 1-D minimisation.  The referee shows this
  structure on the numerical case at 0.185 s (its jerk between cruise and
  coast is ~ -2e5 rad/s^3, well inside jlim: an arc, not a jerk ramp).

When the regenerative optimum never has negative power it is also the
dissipative optimum (the cost is the same function there, and it is the
minimum of a lower bound), and it is returned.
"""
from __future__ import annotations

import math

import numpy as np
from scipy.optimize import minimize, minimize_scalar, root

from .arcs import Arc, arc_from_start, decay_state as _decay_after
from .model import Motor
from .profile import chain_arcs, chain_end, check_rate, finish, hold_trajectory, require_feasible, to_world
from .regen import RegenSolver, plan_regenerative
from .trajectory import Limits, Move, Trajectory, poly_positive_energy


class _Infeasible(Exception):
    pass


def _real_roots(c2, c1, c0):
    """Real roots of c2 x^2 + c1 x + c0 (numerically stable form; linear if c2 = 0)."""
    if c2 == 0.0:
        return [-c0 / c1] if c1 != 0.0 else []
    disc = c1 * c1 - 4.0 * c2 * c0
    if disc < 0.0:
        return []
    q = -0.5 * (c1 + math.copysign(math.sqrt(disc), c1))
    roots = [q / c2]
    if q != 0.0:
        roots.append(c0 / q)
    return roots


def _state_after(k, p, v, a, j, s):
    """State s after a start state on an arc of rate k (probe arc centred at the start)."""
    return Arc("", 0.0, 0.0, k, p, v, a, j).state(s)


class DissipSolver:
    def __init__(self, motor: Motor, limits: Limits, D: float, tf: float):
        self.motor, self.limits, self.D, self.tf = motor, limits, D, tf
        self.regen = RegenSolver(motor, limits, D, tf)
        self.lam = self.regen.lam
        self.I, self.F, self.C = motor.inertia, motor.viscous_friction, motor.constant_torque
        self.mu = self.F / self.I
        self.vlim, self.alim, self.jlim = limits.velocity, limits.acceleration, limits.jerk
        self.t1 = self.alim / self.jlim if math.isfinite(self.jlim) else 0.0

    # -- pieces ---------------------------------------------------------------
    a_ref = math.inf  # reference start acceleration without both limits (set by start_guess)

    def start_guess(self, regen_sol):
        """First guess of ts from the regenerative optimum (see `start`)."""
        a_entry = regen_sol.get("a_entry")
        if math.isinf(self.jlim) and math.isinf(self.alim):
            self.a_ref = abs(a_entry) if a_entry else self.D / self.tf ** 2
            return 0.0
        if math.isinf(self.jlim) and a_entry is not None and math.isfinite(self.alim) and a_entry < self.alim:
            return 0.1 * self.tf * math.log(max(a_entry, 1e-300) / self.alim)
        return regen_sol["ts"]

    def start(self, ts):
        """Constrained start: segments and end state (a, v, p) for the parameter ts.

        With a jerk limit, ts is t* of the regenerative planner (ramp, then alim).
        Without one the acceleration steps at t = 0: for ts >= 0 to alim, held for
        ts; for ts < 0 to alim exp(10 ts/tf) < alim with no plateau (the arc starts
        at t = 0), a smooth continuation so that the root finder can cross ts = 0.
        """
        if math.isinf(self.jlim) and (ts < 0.0 or math.isinf(self.alim)):
            ref = self.alim if math.isfinite(self.alim) else self.a_ref
            return [], (ref * math.exp(10.0 * ts / self.tf), 0.0, 0.0)
        return self.regen.start_segments(ts), self.regen.start_state(ts)

    def torque(self, v, a):
        return self.I * a + self.F * v + self.C

    def switch_time(self, arc_start_state, s_max):
        """First s in (0, s_max] where the torque on the arc is zero (Eqs. 37-40), or None."""
        p0, v0, a0, j0 = arc_start_state
        arc = Arc("optimal", 0.0, 0.0, self.lam, p0, v0, a0, j0)  # midpoint state = start state
        I, F, C, lam = self.I, self.F, self.C, self.lam
        if self.torque(v0, a0) <= 0.0:
            return 0.0
        if lam * s_max < 1e-3:  # tau is (nearly) quadratic in s: use the Taylor form
            c2, c1, c0 = 0.5 * (I * lam * lam * a0 + F * j0), I * j0 + F * a0, self.torque(v0, a0)
            cands = [r for r in _real_roots(c2, c1, c0) if r > 0.0]
        else:
            P, M = 0.5 * (a0 + j0 / lam), 0.5 * (a0 - j0 / lam)
            vv = v0 - j0 / lam ** 2
            al1, al2, al3 = P * (I + F / lam), F * vv + C, M * (I - F / lam)
            cands = [math.log(z) / lam for z in _real_roots(al1, al2, al3) if z > 1.0]
        cands = sorted(s for s in cands if 0.0 < s <= s_max * (1 + 1e-9))
        if not cands:
            return None
        s = cands[0]
        for _ in range(4):  # Newton polish on the stable evaluation
            _, v, a, j = arc.state(s)
            d = I * j + F * a
            if d == 0.0:
                break
            s -= self.torque(v, a) / d
        return s

    def braking_segments(self, a_so, T_b):
        jl, al = self.jlim, self.alim
        if math.isinf(jl):
            return [("decel", T_b, 0.0, -al)]
        tb1 = 0.5 * (T_b + a_so / jl)
        tb3 = T_b - tb1
        tb2 = 0.0
        if a_so - jl * tb1 < -al:
            tb1, tb3 = (al + a_so) / jl, self.t1
            tb2 = T_b - tb1 - tb3
        return [("jerk_down", tb1, -jl, None), ("decel", tb2, 0.0, None), ("jerk_up", tb3, jl, None)]

    # -- a member of the family: (t*, j0) given sigma -------------------------
    def build(self, ts, j0, sigma, want_arcs=True):
        """Arcs (move frame, if want_arcs) and end residuals for start length ts,
        arc jerk j0 and coast sigma."""
        tf = self.tf
        segs, (a, v, p) = self.start(ts)
        ts = sum(d for _, d, _, _ in segs)  # the arc starts where the start piece ends
        arcs = chain_arcs(segs) if want_arcs else None
        s_max = tf - ts
        tm = self.switch_time((p, v, a, j0), s_max)
        if tm is None:
            raise _Infeasible("torque never reaches zero")
        s_end = tm + min(sigma, 0.0)
        if s_end < 0.0:
            raise _Infeasible("arc shorter than zero")
        if want_arcs and s_end > 0:
            arcs.append(arc_from_start("optimal", ts, s_end, self.lam, p, v, a, j0))
        t = ts + s_end
        pe, ve, ae, _ = _state_after(self.lam, p, v, a, j0, s_end)
        if sigma > 0.0:
            if want_arcs:
                arcs.append(arc_from_start("coast", t, sigma, self.mu, pe, ve, ae, -self.mu * ae))
            pe, ve, ae, _ = _decay_after(self.mu, pe, ve, ae, sigma)
            t += sigma
        T_b = tf - t
        if T_b < 0.0:
            raise _Infeasible("no time left to brake")
        bsegs = self.braking_segments(ae, T_b)
        pf, vf, af = chain_end(bsegs, pe, ve, ae)
        if want_arcs:
            arcs += chain_arcs(bsegs, t, pe, ve, ae)
        durations = [d for _, d, _, _ in segs + bsegs] + [s_end, sigma if sigma > 0 else 0.0]
        return arcs, (vf, pf - self.D), min(durations)

    def solve_member(self, sigma, guess):
        vscale = self.D / self.tf

        def F(x):
            try:
                _, (rv, rp), _ = self.build(float(x[0]) * self.tf, float(x[1]) * self.jscale, sigma, False)
            except (_Infeasible, ArithmeticError, ValueError):
                return [1e3, 1e3]
            return [rv / vscale, rp / self.D]

        sol = root(F, [guess[0] / self.tf, guess[1] / self.jscale], method="hybr",
                   options={"xtol": 1e-13})
        if not sol.success or max(abs(r) for r in sol.fun) > 1e-10:
            raise _Infeasible(sol.message)
        ts, j0 = float(sol.x[0]) * self.tf, float(sol.x[1]) * self.jscale
        try:
            arcs, _, dmin = self.build(ts, j0, sigma)
        except (ArithmeticError, ValueError) as exc:
            raise _Infeasible(str(exc)) from None
        if dmin < -1e-12 * self.tf or (ts < 0.0 and math.isfinite(self.jlim)):
            raise _Infeasible("negative piece duration")
        return arcs, (ts, j0)

    def energy(self, arcs):
        """Integral of max(P, 0) of a member (move frame), by pieces: the optimal arcs end
        at or before the switch, so their torque and velocity are positive and P > 0
        (closed form of Arc.regen_energy); coasts cost nothing; polynomial pieces are
        integrated exactly between the roots of P.  (The returned trajectory's energy
        is recomputed by the general Trajectory.energy.)"""
        coef = self.motor.coefficients
        total = 0.0
        for arc in arcs:
            if arc.kind == "coast" or arc.duration <= 0.0:
                continue
            if arc.k == 0.0:
                total += poly_positive_energy(self.motor, arc.v, arc.a, arc.j, 0.5 * arc.duration)
            else:
                total += arc.regen_energy(coef)
        return total

    def peak_ok(self, arcs):
        traj = Trajectory(arcs, self.motor, self.limits, Move(0.0, self.D, self.tf), "dissipative", "", 0.0)
        pk = traj.peaks()
        return (pk["velocity"] <= self.vlim * (1 + 1e-12) and pk["jerk"] <= self.jlim * (1 + 1e-9)
                and pk["acceleration"] <= self.alim * (1 + 1e-12))

    def solve_coast(self, regen_sol):
        """Eq. 48 over sigma, the coast length (negative: leave the arc before t_m)."""
        ts0 = self.start_guess(regen_sol)
        h = regen_sol["h"]
        j00 = regen_sol["jm"] * math.cosh(self.lam * h)  # jerk at the regenerative arc's start
        self.jscale = max(abs(j00), 1e-300)
        return self.minimise(self.family_cost((ts0, j00)), -0.5 * self.tf, self.tf)

    def family_cost(self, cold_guess):
        """Energy of the member at sigma (inf when none fits), by continuation along sigma.

        Each solved member's unknowns seed its neighbours: a new sigma starts from the
        nearest solved one; when that fails, the gap is halved (up to 3 times) so
        that the root finder follows the family instead of jumping branches.
        """
        solved = {}  # sigma -> unknowns
        self.members = {}

        def solve(sigma, depth=0):
            near = sorted(solved, key=lambda s: abs(s - sigma))[:2]
            for g in [solved[s] for s in near] + [cold_guess]:
                try:
                    arcs, g2 = self.solve_member(sigma, g)
                    solved[sigma] = g2
                    return arcs
                except _Infeasible:
                    continue
            if near and depth < 3:
                mid = 0.5 * (sigma + near[0])
                if solve(mid, depth + 1) is not None:
                    return solve(sigma, depth + 1)
            return None

        def cost(sigma):
            arcs = solve(sigma)
            if arcs is None or not self.peak_ok(arcs):
                return math.inf
            e = self.energy(arcs)
            self.members[sigma] = (e, arcs)
            return e

        return cost

    def minimise(self, cost, lo, hi):
        """Eq. 48: bounded 1-D minimisation (scipy, xatol 1e-6 tf: the energy is flat to
        second order at its minimum, so ~1e-12 relative) of the energy over sigma.

        A first feasible member anchors the search; infeasible sigmas cost a penalty
        that grows with the distance to it, so the minimiser is led back.
        """
        tf = self.tf
        anchor = None
        for frac in (0.0, 0.1, 0.2, 0.05, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, -0.05):
            e = cost(frac * tf)
            if math.isfinite(e):
                anchor = (frac * tf, e)
                break
        if anchor is None:
            raise _Infeasible("no member of the coast family fits")
        big = 10.0 * anchor[1] + 1e-300

        def penalised(sig):
            e = cost(sig)
            return e if math.isfinite(e) else big * (1.0 + abs(sig - anchor[0]) / tf)

        minimize_scalar(penalised, bounds=(lo, hi), method="bounded", options={"xatol": 1e-6 * tf})
        return min(self.members.values(), key=lambda m: m[0])[1]


class DissipCruiseSolver(DissipSolver):
    """Fig. 4b: start -> arc to vlim (a = 0) -> cruise -> ramp to the coast -> coast -> braking."""

    def build(self, ts, tc, sigma, want_arcs=True):
        tf, vl = self.tf, self.vlim
        segs, (a, v, p) = self.start(ts)
        ts = sum(d for _, d, _, _ in segs)
        if v >= vl or a <= 0.0:
            raise _Infeasible("start reaches vlim")
        h = 2.0 * math.atanh(min(self.lam * (vl - v) / a, 1.0 - 1e-16)) / self.lam if self.lam > 0 \
            else 2.0 * (vl - v) / a
        fn = self.regen.fn
        jm = -a / fn.S1(h)
        arcs = chain_arcs(segs)
        # half arc ending at (vlim, a = 0, jerk jm): start state from the end state
        probe = Arc("optimal", 0.0, 0.0, self.lam, 0.0, vl, 0.0, jm)
        p_rel, v_s, a_s, j_s = probe.state(-h)
        opt = arc_from_start("optimal", ts, h, self.lam, p, v, a, j_s)
        arcs.append(opt)
        t = ts + h
        pe = opt.end_state()[0]
        if tc < 0.0:
            raise _Infeasible("negative cruise")
        if tc > 0.0:
            arcs.append(Arc("cruise", t, tc, 0.0, pe + 0.5 * vl * tc, vl, 0.0, 0.0))
        t += tc
        pc = pe + vl * tc
        # second optimal arc: leaves vlim with a = 0 and the same jerk jm as the first
        # one ends with (same costate p1, so the same particular velocity K), until the
        # torque reaches zero (t_m, Eqs. 37-40), then the coast (sigma < 0: braking
        # starts before the torque reaches zero).
        tm2 = self.switch_time((pc, vl, 0.0, jm), tf - t)
        if tm2 is None:
            raise _Infeasible("torque never reaches zero after the cruise")
        s_end = tm2 + min(sigma, 0.0)
        if s_end < 0.0:
            raise _Infeasible("second arc shorter than zero")
        if s_end > 0.0:
            opt2 = arc_from_start("optimal", t, s_end, self.lam, pc, vl, 0.0, jm)
            arcs.append(opt2)
            pc, vc, ac, _ = opt2.end_state()
        else:
            vc, ac = vl, 0.0
        t += s_end
        if sigma > 0.0:
            coast = arc_from_start("coast", t, sigma, self.mu, pc, vc, ac, -self.mu * ac)
            arcs.append(coast)
            t += sigma
            pc, vc, ac, _ = coast.end_state()
        T_b = tf - t
        if T_b < 0.0:
            raise _Infeasible("no time left to brake")
        bsegs = self.braking_segments(ac, T_b)
        pf, vf, af = chain_end(bsegs, pc, vc, ac)
        arcs += chain_arcs(bsegs, t, pc, vc, ac)
        durations = [d for _, d, _, _ in segs + bsegs] + [h, tc, s_end]
        return arcs, (vf, pf - self.D), min(durations)

    def solve_coast(self, regen_sol):
        ts0 = self.start_guess(regen_sol)
        tc0 = regen_sol["cruise"] if regen_sol["cruise"] > 0 else 0.05 * self.tf
        self.jscale = self.tf  # second unknown is the cruise time: scale by tf
        return self.minimise(self.family_cost((ts0, tc0)), -0.25 * self.tf, self.tf)


class DissipShortSolver(DissipSolver):
    """Free braking down to the zero-voltage arc, then a second optimal arc (not in the paper).

    start -> arc1 -> coast (sigma) -> -jlim ramp (-> -alim plateau) -> short (sigma2)
    -> arc2 -> +jlim ramp to a = 0 at tf.

    Braking costs nothing while P < 0, i.e. while the voltage stays positive during
    negative torque: a >= a_short(v) = -(mu2 v + C/I), mu2 = (F + kt^2/Ra)/I, the
    deceleration of the shorted motor (v_a = 0).  Below a speed where that bound is
    tighter than alim, the cheapest braking rides it: the zero-voltage ("short") arc,
    in the arc family with k = mu2, j = -mu2 a, P = 0 exactly.  When the plugging
    region (v_a < 0, P > 0) must be entered to stop in time, the motor follows a
    second optimal arc; the costate p1 is constant, so it shares the particular
    velocity K of arc1: its jerk is lambda^2 (v - K) = lambda^2 (v - v*) + j0.  The
    final +jlim ramp brings the acceleration to zero at tf.  The referee shows this
    structure on axes with high Ra/kt^2 (copper losses dominate at low speed).

    Unknowns (t*, j0, T2 = arc2 length) from v(tf) = 0, p(tf) = D and the time;
    the two free lengths (sigma, sigma2) by a 2-D Nelder-Mead minimisation of the
    exact energy (the analogue of Eq. 48).
    """

    def __init__(self, motor, limits, D, tf):
        super().__init__(motor, limits, D, tf)
        self.mu2 = (self.F + motor.torque_constant ** 2 / motor.resistance) / self.I
        self.c_short = self.C / self.I

    def a_short(self, v):
        return -(self.mu2 * v + self.c_short)

    def build(self, ts, j0, T2, sigma, sigma2, want_arcs=True):
        tf, jl, al = self.tf, self.jlim, self.alim
        segs, (a, v, p) = self.start(ts)
        ts = sum(d for _, d, _, _ in segs)
        arcs = chain_arcs(segs) if want_arcs else None
        v_star = v
        tm = self.switch_time((p, v, a, j0), tf - ts)
        if tm is None:
            raise _Infeasible("torque never reaches zero")
        s_end = tm + min(sigma, 0.0)
        if s_end < 0.0:
            raise _Infeasible("arc shorter than zero")
        if want_arcs and s_end > 0:
            arcs.append(arc_from_start("optimal", ts, s_end, self.lam, p, v, a, j0))
        t = ts + s_end
        p, v, a, _ = _state_after(self.lam, p, v, a, j0, s_end)
        if sigma > 0.0:
            if want_arcs:
                arcs.append(arc_from_start("coast", t, sigma, self.mu, p, v, a, -self.mu * a))
            p, v, a, _ = _decay_after(self.mu, p, v, a, sigma)
            t += sigma
        if a < self.a_short(v):
            raise _Infeasible("coast ends below the short-circuit deceleration")
        brake = []
        v_sw = (al - self.c_short) / self.mu2  # below this speed the short brakes less than alim
        if math.isinf(jl):
            # the acceleration steps: to -alim while the short would brake harder, else onto the short
            if v > v_sw:
                brake.append(("decel", (v - v_sw) / al, 0.0, -al))
        else:
            # -jlim until the acceleration meets -alim or the short-circuit bound
            c2, c1, c0 = -0.5 * self.mu2 * jl, self.mu2 * a - jl, a - self.a_short(v)
            hits = [r for r in _real_roots(c2, c1, c0) if r >= 0.0]
            t_short = min(hits) if hits else math.inf
            t_alim = (al + a) / jl
            if t_alim < t_short:
                brake.append(("jerk_down", t_alim, -jl, None))
                v_plateau = v + a * t_alim - 0.5 * jl * t_alim ** 2
                brake.append(("decel", max(v_plateau - v_sw, 0.0) / al, 0.0, None))
            else:
                brake.append(("jerk_down", t_short, -jl, None))
        if want_arcs:
            arcs += chain_arcs(brake, t, p, v, a)
        p, v, a = chain_end(brake, p, v, a)
        t += sum(d for _, d, _, _ in brake)
        a = self.a_short(v)
        if sigma2 > 0.0:
            if want_arcs:
                arcs.append(arc_from_start("short", t, sigma2, self.mu2, p, v, a, -self.mu2 * a))
            p, v, a, _ = _decay_after(self.mu2, p, v, a, sigma2)
            t += sigma2
        j2 = self.lam ** 2 * (v - v_star) + j0
        if T2 < 0.0:
            raise _Infeasible("negative second arc")
        if want_arcs and T2 > 0.0:
            arcs.append(arc_from_start("optimal", t, T2, self.lam, p, v, a, j2))
        p, v, a, _ = _state_after(self.lam, p, v, a, j2, T2)
        t += T2
        t_e = -a / jl if math.isfinite(jl) else 0.0  # without a jerk limit a steps to 0 at tf
        end = [("jerk_up", t_e, jl, None)] if t_e > 0.0 else []
        if want_arcs:
            arcs += chain_arcs(end, t, p, v, a)
        pf, vf, _ = chain_end(end, p, v, a)
        t += t_e
        dmin = min([d for _, d, _, _ in segs + brake] + [s_end, t_e])
        return arcs, (vf, pf - self.D, t - tf), dmin

    def solve_member(self, sigma, sigma2, guess):
        vscale, tf = self.D / self.tf, self.tf

        def F(x):
            try:
                _, (rv, rp, rt), _ = self.build(float(x[0]) * tf, float(x[1]) * self.jscale,
                                                float(x[2]) * tf, sigma, sigma2, False)
            except (_Infeasible, ArithmeticError, ValueError):
                return [1e3, 1e3, 1e3]
            return [rv / vscale, rp / self.D, rt / tf]

        sol = root(F, [guess[0] / tf, guess[1] / self.jscale, guess[2] / tf], method="hybr",
                   options={"xtol": 1e-13})
        if not sol.success or max(abs(r) for r in sol.fun) > 1e-10:
            raise _Infeasible(sol.message)
        x = (float(sol.x[0]) * tf, float(sol.x[1]) * self.jscale, float(sol.x[2]) * tf)
        try:
            arcs, _, dmin = self.build(*x, sigma, sigma2)
        except (ArithmeticError, ValueError) as exc:
            raise _Infeasible(str(exc)) from None
        if dmin < -1e-12 * tf or (x[0] < 0.0 and math.isfinite(self.jlim)):
            raise _Infeasible("negative piece duration")
        return arcs, x

    def energy(self, arcs):
        """As DissipSolver.energy, with the zero-voltage arcs (P = 0) and the second arc,
        whose power changes sign near the end, by the general exact integration."""
        coef = self.motor.coefficients
        total, rest = 0.0, []
        seen_short = False
        for arc in arcs:
            if arc.duration <= 0.0 or arc.kind in ("coast", "short"):
                seen_short = seen_short or arc.kind == "short"
                continue
            if arc.k == 0.0:
                total += poly_positive_energy(self.motor, arc.v, arc.a, arc.j, 0.5 * arc.duration)
            elif not seen_short and arc is not arcs[-2]:
                total += arc.regen_energy(coef)
            else:
                rest.append(arc)
        if rest:
            total += Trajectory(rest, self.motor, self.limits, Move(0.0, self.D, self.tf),
                                "dissipative", "", 0.0).energy(False)
        return total

    def solve_short(self, seed_arcs_guess, sigma0):
        """2-D minimisation over (sigma, sigma2), continuation from the seed member."""
        tf = self.tf
        solved = {}
        members = []

        def cost(x):
            sigma, sigma2 = float(x[0]), abs(float(x[1]))
            near = sorted(solved, key=lambda k: (k[0] - sigma) ** 2 + (k[1] - sigma2) ** 2)[:2]
            for g in [solved[k] for k in near] + [seed_arcs_guess]:
                try:
                    arcs, g2 = self.solve_member(sigma, sigma2, g)
                except _Infeasible:
                    continue
                solved[(sigma, sigma2)] = g2
                if not self.peak_ok(arcs):
                    return math.inf
                e = self.energy(arcs)
                members.append((e, arcs))
                return e
            return math.inf

        start = None
        for s2 in (0.0, 0.02 * tf, 0.05 * tf, 0.1 * tf):
            e = cost((sigma0, s2))
            if math.isfinite(e):
                start = (sigma0, s2, e)
                break
        if start is None:
            raise _Infeasible("no member of the short-brake family fits")
        big = 10.0 * start[2] + 1e-300
        minimize(lambda x: min(cost(x), big), [start[0], start[1] + 0.02 * tf], method="Nelder-Mead",
                 options={"xatol": 1e-6 * tf, "fatol": 1e-12 * start[2], "maxiter": 200,
                          "initial_simplex": [[start[0], start[1]], [start[0] + 0.05 * tf, start[1]],
                                              [start[0], start[1] + 0.05 * tf]]})
        return min(members, key=lambda m: m[0])[1]


def plan_dissipative(motor: Motor, limits: Limits, move: Move) -> Trajectory:
    """The minimum of the integral of max(P, 0) under the limits (section 4)."""
    tm = require_feasible(limits, move)
    D = abs(move.distance)
    if D == 0.0:
        return hold_trajectory(motor, limits, move, "dissipative")
    check_rate(motor.coefficients.lam, move.duration)
    regen = plan_regenerative(motor, limits, move)
    if regen.energy(False) <= regen.energy(True) * (1 + 1e-14) + 1e-300:
        # no negative power anywhere: the regenerative optimum is also this one
        traj = Trajectory(list(regen.arcs), motor, limits, move, "dissipative",
                          regen.case + " (no negative power: the regenerative optimum)", tm,
                          switch_times=list(regen.switch_times))
        return finish(traj)
    unlimited = math.isinf(limits.jerk) and math.isinf(limits.acceleration)
    mframe = motor.in_move_frame(move.direction)
    solver = DissipSolver(mframe, limits, D, move.duration)
    sol = regen.info["solution"]
    candidates, why = [], []
    # without both limits the paper's braking piece is undefined: only the short family applies
    solvers = [] if unlimited else [solver] + ([DissipCruiseSolver(mframe, limits, D, move.duration)]
                                               if math.isfinite(limits.velocity) else [])
    for s in solvers:  # without and with the cruise at vlim: keep the cheaper
        try:
            arcs = s.solve_coast(sol)
            candidates.append((s.energy(arcs), arcs))
        except _Infeasible as exc:
            why.append(str(exc))
    if True:
        try:  # free braking to the zero-voltage arc, then a second arc (DissipShortSolver)
            arcs = _solve_short(mframe, limits, D, move.duration, sol, solver)
            candidates.append((DissipShortSolver(mframe, limits, D, move.duration).energy(arcs), arcs))
        except _Infeasible as exc:
            why.append(str(exc))
    if not candidates:
        # Known gap (issue 3): the coast family does not cover this move.
        return _fallback(regen, "no coast structure fits: " + "; ".join(why))
    arcs = [a for a in min(candidates, key=lambda c: c[0])[1] if a.duration > 0.0]
    last = arcs[-1]
    if last.t1 != move.duration:  # the time condition holds to the root tolerance: snap the end
        arcs[-1] = arc_from_start(last.kind, last.t0, move.duration - last.t0, last.k, *last.start_state())
    arcs = to_world(arcs, move)
    traj = Trajectory(arcs, motor, limits, move, "dissipative", _case(arcs), tm,
                      switch_times=[a.t0 for a in arcs[1:]])
    traj = finish(traj)
    if traj.energy(False) > regen.energy(False):
        # never worse than the regenerative profile on a dissipative drive
        return _fallback(regen, "the best coast member costs more")
    return traj


def _fallback(regen: Trajectory, why: str) -> Trajectory:
    """The regenerative optimum, returned by the dissipative planner and flagged as such.

    It is feasible and never a wrong profile, but not the dissipative optimum: the
    case says '(regenerative profile: ...)' and info['fallback'] is True.
    """
    traj = Trajectory(list(regen.arcs), regen.motor, regen.limits, regen.move, "dissipative",
                      f"{regen.case} (regenerative profile: {why})", regen.tmin,
                      switch_times=list(regen.switch_times))
    traj.info["fallback"] = True
    return finish(traj)


def _case(arcs) -> str:
    kinds = [a.kind for a in arcs]
    parts = []
    if "coast" in kinds:
        parts.append("coast")
    else:
        parts.append("no coast")
    if "short" in kinds:
        parts.append("zero-voltage braking, second arc")
    if "cruise" in kinds:
        parts.append("velocity")
    return "dissipative: " + ", ".join(parts)


def _solve_short(mframe, limits, D, tf, regen_sol, coast_solver):
    """Seed the short-brake family from the best coast member (or the regenerative optimum)."""
    short = DissipShortSolver(mframe, limits, D, tf)
    ts0 = short.start_guess(regen_sol)
    j00 = regen_sol["jm"] * math.cosh(short.lam * regen_sol["h"])
    short.jscale = max(abs(j00), 1e-300)
    sigma0, guess = 0.3 * tf, (ts0, j00, 0.02 * tf)
    members = getattr(coast_solver, "members", None)
    if members:
        best_sigma = min(members, key=lambda k: members[k][0])
        arcs = members[best_sigma][1]
        opt = next((a for a in arcs if a.kind == "optimal"), None)
        if opt is not None:
            guess = (opt.t0, opt.start_state()[3], 0.02 * tf)
            sigma0 = max(best_sigma, 0.0)
    return short.solve_short(guess, sigma0)
