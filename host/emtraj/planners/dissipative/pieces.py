"""The pieces every dissipative structure is built from (move frame): the constrained start,
the zero-torque switch (Eqs. 37-40) and the jerk-limited exit, the optimal arcs fixed by their
centre, the prefixes ("arc", "braked", "cruise"), the suffixes ("brake", "short", "arc2"), the
ramp down to zero torque, the member energy and the limit check.  `DissipSolver` holds them
for one move; docs/method.md ("The dissipative structure families") has the derivations."""
from __future__ import annotations

import math
from typing import NamedTuple

from ...axis.limits import Limits
from ...axis.model import Motor
from ...motion.arcs import (BRAKING_KINDS, ZERO_POWER_KINDS, Arc, ArcKind, arc_from_start, decay_state,
                            log_positive_quadratic_roots, real_quadratic_roots)
from ...motion.profile import Segment, chain_arcs, chain_end
from ...motion.trajectory import arcs_energy, arcs_peaks, poly_positive_energy
from ..regenerative import RegenSolver


class Infeasible(Exception):
    pass


class Candidate(NamedTuple):
    """A solved member offered to the planner's choice (`plan_dissipative`)."""

    energy: float  # J: the integral of max(P, 0)
    arcs: list  # the member's arcs (move frame)
    family: str  # its structure's name, "prefix/suffix" or a member's ("ramp/brake", ...)

NUMERIC_ERRORS = (ArithmeticError, ValueError)
# The margin (times vlim, rad/s) by which a start at vlim must brake past rest before the
# braking time is ruled out (`DissipSolver.brakes_past_rest`): far above the solve's tolerance.
BRAKE_SKIP_TOL = 1e-6


def _state_after(k, p, v, a, j, s):
    """State s after a start state on an arc of rate k (probe arc centred at the start)."""
    return Arc(ArcKind.OPTIMAL, 0.0, 0.0, k, p, v, a, j).state(s)


class DissipSolver:
    """The pieces shared by every family (move frame: positive distance D from 0)."""

    def __init__(self, motor: Motor, limits: Limits, D: float, tf: float):
        self.motor, self.limits, self.D, self.tf = motor, limits, D, tf
        # the start acceleration scale without both limits (rad/s^2; set by start_guess)
        self.a_ref = math.inf
        self.regen = RegenSolver(motor, limits, D, tf)
        self.lam = self.regen.lam
        self.I, self.F, self.C = motor.inertia, motor.viscous_friction, motor.constant_torque
        self.mu = self.F / self.I
        self.mu2 = (self.F + motor.torque_constant ** 2 / motor.resistance) / self.I
        self.vlim, self.alim, self.jlim = limits.velocity, limits.acceleration, limits.jerk
        self.t1 = self.alim / self.jlim if math.isfinite(self.jlim) else 0.0

    def torque(self, v, a):
        return self.I * a + self.F * v + self.C

    def a_short(self, v):
        """Deceleration of the shorted motor (v_a = 0): the most that braking gets for free."""
        return -(self.mu2 * v + self.C / self.I)

    # -- the start piece ------------------------------------------------------
    def start_guess(self, regen_sol):
        """First guess of ts from the regenerative optimum (see `start`)."""
        a_entry = regen_sol.a_entry
        if a_entry is None and regen_sol.h > 0.0 and regen_sol.jm:
            # the regenerative arc's start (about its centre: a(-h) = -j_m S1(h))
            a_entry = abs(regen_sol.jm * self.regen.fn.S1(regen_sol.h, regen_sol.scale))
        if math.isinf(self.jlim) and math.isinf(self.alim):
            self.a_ref = abs(a_entry) if a_entry else self.D / self.tf ** 2
            return 0.0
        if math.isinf(self.jlim) and a_entry is not None and math.isfinite(self.alim) and a_entry < self.alim:
            return 0.1 * self.tf * math.log(max(a_entry, 1e-300) / self.alim)
        return regen_sol.ts

    def start(self, ts):
        """Constrained start: segments and end state (a, v, p) for the parameter ts.

        With a jerk limit, ts is t* of the regenerative planner (ramp, then alim).
        Without one the acceleration steps at t = 0: for ts >= 0 to alim, held for
        ts; for ts < 0 (or without alim) to ref exp(10 ts/tf) with no plateau, a
        smooth continuation so that the root finder can cross ts = 0.
        """
        if math.isinf(self.jlim) and (ts < 0.0 or math.isinf(self.alim)):
            ref = self.alim if math.isfinite(self.alim) else self.a_ref
            return [], (ref * math.exp(10.0 * ts / self.tf), 0.0, 0.0)
        return self.regen.start_segments(ts), self.regen.start_state(ts)

    # -- switch time (Eqs. 37-40) ---------------------------------------------
    def switch_time(self, arc, s0, s_max):
        """(s, j): the first s in (0, s_max] after local time s0 where the torque is zero
        (Eqs. 37-40), and the arc's jerk there (from the last Newton step), or None.

        `arc` is an optimal arc held by its state (p, v, a, j[, E]) at its local time 0 (a
        probe: Arc(ArcKind.OPTIMAL, 0, 0, lambda, *centre)), and it starts at s0 (s0 = 0: the start
        state itself; s0 < 0: centred where a = 0, which stays well conditioned on stiff arcs,
        lambda T >> 1; a and j held times e^{E}, `arcs.basis`).  With z = exp(lambda s),
        a = P z + M / z, P = (a_c + j_c/lambda)/2, M = (a_c - j_c/lambda)/2, and
        v = v_c - j_c/lambda^2 + (P z - M/z)/lambda, so z tau = alpha1 z^2 + alpha2 z + alpha3.
        With the scale, z = e^{E} w and P, M, alpha1, alpha3 held times e^{E}:
        alpha1 w^2 + alpha2 w + alpha3 e^{-2E} = 0, solved for log w.
        """
        ac, jc, E = arc.a, arc.j, arc.scale
        I, F, C, lam = self.I, self.F, self.C, self.lam
        _, v0, a0, j0 = arc.state(s0)
        if self.torque(v0, a0) <= 0.0:
            # the torque is not positive at the arc start (e.g. gravity along the move,
            # C' < 0): the arc-then-coast structure does not apply
            raise Infeasible("no positive torque at the start of the arc")
        if lam * s_max < 1e-3:  # tau is (nearly) quadratic in s: use the Taylor form about s0
            c2, c1, c0 = 0.5 * (I * lam * lam * a0 + F * j0), I * j0 + F * a0, self.torque(v0, a0)
            cands = [r for r in real_quadratic_roots(c2, c1, c0) if r > 0.0]
        else:
            P, M = 0.5 * (ac + jc / lam), 0.5 * (ac - jc / lam)
            vv = arc.v - jc * math.exp(-E) / lam ** 2
            al1, al2, al3 = P * (I + F / lam), F * vv + C, M * (I - F / lam)
            cands = [(lw + E) / lam - s0 for lw in log_positive_quadratic_roots(al1, al2, al3, -2.0 * E)]
        cands = sorted(s for s in cands if 0.0 < s <= s_max * (1 + 1e-9))
        if not cands:
            return None
        s = cands[0]
        for _ in range(4):  # Newton polish on the stable evaluation (quadratic: 1-2 steps)
            _, v, a, j = arc.state(s0 + s)
            d = I * j + F * a
            if d == 0.0:
                break
            step = self.torque(v, a) / d
            s -= step
            if abs(step) <= 1e-15 * abs(s):
                break
        return s, j

    def jerk_limited_exit(self, probe, s0, tm):
        """Where an optimal arc whose jerk at the switch is beyond -jlim leaves for a -jlim
        ramp down to zero torque: (s_e, r), the arc left s_e after its start (s0), where its
        jerk reaches -jlim (a jerk-continuous junction, as the braked entry's at the other
        end), and the ramp's length r to tau = 0; None when the arc's jerk is beyond jlim at
        its centre already.  About the centre (a = 0) j = j_c cosh(lambda s), held times
        e^{E}: lambda s_e = acosh(e^L), L = log(jlim/|j_c|) + E.  On the ramp
        tau(r) = tau_e + (F a_e - I jlim) r - F jlim r^2/2, one positive root (tau_e > 0).
        Without it a stiff arc (lambda |a_m| > jlim at the switch, a_m = -(F v + C)/I) has
        no member with a coast at all (test_dissip's "jerk-limited exit onto the coast": 3.9 %
        above the referee)."""
        jc, E = probe.j, probe.scale
        if jc >= 0.0:
            return None
        L = math.log(self.jlim / -jc) + E
        if L <= 0.0:
            return None
        s_e = (L + math.log1p(math.sqrt(-math.expm1(-2.0 * L)))) / self.lam - s0
        if not 0.0 < s_e < tm:
            return None
        _, v, a, _ = probe.state(s0 + s_e)
        roots = [r for r in real_quadratic_roots(-0.5 * self.F * self.jlim, self.F * a - self.I * self.jlim,
                                                 self.torque(v, a)) if r > 0.0]
        return (s_e, min(roots)) if roots else None

    def arc_to_switch(self, arcs, t, centre, s0, length, s_max):
        """Optimal arc (`centre`, starting at its local time s0: see `switch_time`) to the
        zero-torque switch t_m, then the coast.

        length = ("sigma", sigma): a coast of length sigma; ("brake", t_b): the coast ends
        at t_b (sigma = t_b - t_m).  For sigma < 0 the arc is left before the switch, at
        t_m + sigma.  When the arc's jerk at the switch is beyond -jlim it is left where the
        jerk reaches -jlim instead, for a -jlim ramp to zero torque (`jerk_limited_exit`),
        and t_m is the ramp's end.  Returns (t, p, v, a, durations)."""
        probe = Arc(ArcKind.OPTIMAL, 0.0, 0.0, self.lam, *centre)
        switch = self.switch_time(probe, s0, s_max)
        if switch is None:
            raise Infeasible("torque never reaches zero")
        tm, j_m = switch
        s_exit, ramp = tm, 0.0
        if j_m < -self.jlim:
            exit_ = self.jerk_limited_exit(probe, s0, tm)
            if exit_ is not None:
                s_exit, ramp = exit_
        # the coast starts at s_exit + ramp; a negative sigma leaves before that, the ramp cut
        # short (straight into braking, whose jerk_down continues it) or the arc left early
        sigma = length[1] if length[0] == "sigma" else length[1] - (t + s_exit + ramp)
        s_end = s_exit + min(sigma + ramp, 0.0)
        ramp = min(max(ramp + sigma, 0.0), ramp)
        if s_end < 0.0:
            raise Infeasible("arc shorter than zero")
        if arcs is not None and s_end > 0.0:
            arcs += probe.span(ArcKind.OPTIMAL, t, s0, s_end)
        t += s_end
        p, v, a, _ = probe.state(s0 + s_end)
        if ramp > 0.0:
            segs = [Segment(ArcKind.JERK_DOWN, ramp, -self.jlim)]
            if arcs is not None:
                arcs += chain_arcs(segs, t, p, v, a)
            p, v, a = chain_end(segs, p, v, a)
            t += ramp
        if sigma > 0.0:
            if arcs is not None:
                arcs.append(arc_from_start(ArcKind.COAST, t, sigma, self.mu, p, v, a, -self.mu * a))
            p, v, a, _ = decay_state(self.mu, p, v, a, sigma)
            t += sigma
        return t, p, v, a, [s_end]

    # -- prefixes ---------------------------------------------------------------
    def arc_centre(self, ts, c):
        """The optimal arc after start(t*) whose acceleration reaches zero c after its start:
        (start segments, t0, centre state (p_c, v_c, 0, j_c)).  About that centre
        a = j_c S1(s), v = v_c + j_c C2(s), p = p_c + v_c s + j_c S3(s) (as in structure A),
        so a(-c) = a* gives j_c = -a*/S1(c), with no cancellation however stiff the arc
        (for lambda c > 300 held scaled, j_c e^{E}: `centre_after`)."""
        segs, (a, v, p) = self.start(ts)
        if c <= 0.0 or a <= 0.0:
            raise Infeasible("the arc does not bring the acceleration down to zero")
        E = self.regen.fn.scale(c)
        jc = -a / self.regen.fn.S1(c, E)
        return segs, sum(seg.duration for seg in segs), self.centre_after(p, v, jc, c, E)

    def centre_after(self, p, v, jc, c, E=0.0):
        """The state (p_c, v_c, 0, j_c, E) where an optimal arc's acceleration is zero, c after
        the point (p, v) of the arc: about it v = v_c + j_c C2(s), p = p_c + v_c s + j_c S3(s).
        j_c is held times e^{E} (`arcs.basis`): on a stiff arc its value is below double's range."""
        fn = self.regen.fn
        vc = v - jc * fn.C2(c, E)
        return (p + vc * c + jc * fn.S3(c, E), vc, 0.0, jc, E)

    @staticmethod
    def costate(centre):
        """(v_ref, j_ref) of an arc's centre state: the point a second arc's jerk refers to."""
        return centre[1], centre[3] * math.exp(-centre[4])

    def prefix_arc(self, x, length, arcs):
        """start(t*) -> optimal arc, a = 0 after c -> switch -> coast.  x = (t*, c).

        The arc is fixed by the time c at which its acceleration reaches zero rather than
        by its start jerk j0 = -lambda a*/tanh(lambda c): with lambda c >> 1 the end state
        would depend on j0 to far below its rounding."""
        segs, t0, centre = self.arc_centre(*x)
        if arcs is not None:
            arcs += chain_arcs(segs)
        t, p2, v2, a2, durs = self.arc_to_switch(arcs, t0, centre, -x[1], length, self.tf - t0)
        return t, p2, v2, a2, self.costate(centre), [seg.duration for seg in segs] + durs

    def braked_entry(self, c):
        """The acceleration at which the braked entry's arc starts when its acceleration
        reaches zero c later: about that centre a = j_c S1(s), j = j_c cosh(lambda s), and
        j(-c) = -jlim gives j_c = -jlim/cosh(lambda c), a(-c) = jlim tanh(lambda c)/lambda.
        Returns (a(-c), j_c, E), j_c held times e^{E} (`centre_after`)."""
        lc = self.lam * c
        E = self.regen.fn.scale(c)
        return ((self.jlim * math.tanh(lc) / self.lam if lc > 0.0 else self.jlim * c),
                -self.jlim / self.regen.fn.cosh(c, E), E)

    def braked_c(self, a_star, tb):
        """Inverse of `braked_entry`: the c of the arc entered at a* - jlim tb (a guess)."""
        a_e = max(a_star - self.jlim * tb, 1e-3 * a_star)
        r = self.lam * a_e / self.jlim
        return math.atanh(min(r, 1.0 - 1e-9)) / self.lam if r > 0.0 else a_e / self.jlim

    def prefix_braked(self, x, length, arcs):
        """Braked entry (the regenerative structure B as a prefix): start(t*), then -jlim
        down to the optimal arc with the same jerk (a jerk-continuous junction) -> switch ->
        coast.  Near t_min the arc's jerk lambda^2 (v - K) would exceed jlim at its start;
        the -jlim ramp takes that part.  x = (t*, c): the arc is fixed by the time c to its
        a = 0 (`braked_entry`), which sets the ramp's length; from its start (a, -jlim) the
        arc would be lost to rounding on stiff axes (lambda tf >> 1), as in `arc_centre`."""
        ts, c = x
        if c <= 0.0:
            raise Infeasible("the arc does not bring the acceleration down to zero")
        segs, (a, _, _) = self.start(ts)
        a_e, jc, E = self.braked_entry(c)
        tb = (a - a_e) / self.jlim
        if tb < 0.0:
            raise Infeasible("negative braking ramp")
        segs = segs + [Segment(ArcKind.JERK_DOWN, tb, -self.jlim)]
        p, v, _ = chain_end(segs)
        t0 = sum(seg.duration for seg in segs)
        if arcs is not None:
            arcs += chain_arcs(segs)
        centre = self.centre_after(p, v, jc, c, E)
        t, p2, v2, a2, durs = self.arc_to_switch(arcs, t0, centre, -c, length, self.tf - t0)
        return t, p2, v2, a2, self.costate(centre), [seg.duration for seg in segs] + durs

    def prefix_cruise(self, x, length, arcs):
        """start(t*) -> arc to vlim (a = 0) -> cruise tc -> second arc -> switch -> coast.

        The second arc leaves vlim with a = 0 and the jerk jm the first one ends with:
        the same costate p1, so the same particular velocity K (section 4.2, "Eq. 31
        with t_o*").  x = (t*, tc)."""
        ts, tc = x
        tf, vl, lam = self.tf, self.vlim, self.lam
        segs, (a, v, p) = self.start(ts)
        t0 = sum(seg.duration for seg in segs)
        if v >= vl or a <= 0.0:
            raise Infeasible("start reaches vlim")
        if lam * (vl - v) >= a:  # tanh(lambda h/2) = lambda (vl - v)/a has no root
            raise Infeasible("the arc cannot level off at vlim")
        h = 2.0 * math.atanh(lam * (vl - v) / a) / lam if lam > 0 else 2.0 * (vl - v) / a
        E = self.regen.fn.scale(h)
        jm = -a / self.regen.fn.S1(h, E)
        # the arc about its end (a = 0 at vlim), as in `arc_centre`: stable however stiff
        pe = p + vl * h + jm * self.regen.fn.S3(h, E)
        if arcs is not None:
            arcs += chain_arcs(segs)
            arcs += Arc(ArcKind.OPTIMAL, 0.0, 0.0, lam, pe, vl, 0.0, jm, E).span(ArcKind.OPTIMAL, t0, -h, h)
        if tc < 0.0:
            raise Infeasible("negative cruise")
        t = t0 + h
        if arcs is not None and tc > 0.0:
            arcs.append(Arc(ArcKind.CRUISE, t, tc, 0.0, pe + 0.5 * vl * tc, vl, 0.0, 0.0))
        t += tc
        centre = (pe + vl * tc, vl, 0.0, jm, E)  # the second arc's, where it leaves vlim
        if math.isinf(self.jlim) or self.torque(vl, 0.0) == 0.0:
            # without a jerk limit the acceleration steps from the cruise onto the coast
            # (zero torque) at once: the referee's optimum, no second arc.  With F = C = 0
            # the cruise is at zero torque already, a coast itself, and no arc can leave it
            # (test_dissip's "cruise at zero torque, F = C = 0": the arc family coasted just
            # below vlim, 0.25 % dearer)
            sigma = length[1] if length[0] == "sigma" else length[1] - t
            if sigma < 0.0:
                raise Infeasible("the coast would start before the cruise ends")
            p2, a2 = centre[0], -(self.F * vl + self.C) / self.I
            if arcs is not None and sigma > 0.0:
                arcs.append(arc_from_start(ArcKind.COAST, t, sigma, self.mu, p2, vl, a2, -self.mu * a2))
            p2, v2, a2, _ = decay_state(self.mu, p2, vl, a2, sigma)
            durs = [seg.duration for seg in segs] + [h, tc, sigma]
            return t + sigma, p2, v2, a2, self.costate(centre), durs
        t, p2, v2, a2, durs = self.arc_to_switch(arcs, t, centre, 0.0, length, tf - t)
        return t, p2, v2, a2, self.costate(centre), [seg.duration for seg in segs] + [h, tc] + durs

    # -- suffixes ---------------------------------------------------------------
    def braking_segments(self, a_so, T_b):
        """The braking piece from the acceleration a_so over T_b: -jlim for tb1, -alim for tb2
        if reached, +jlim for tb3 to a = 0 (without the plateau tb1 = (T_b + a_so/jlim)/2; with
        it tb1 = (alim + a_so)/jlim, tb3 = alim/jlim); without a jerk limit -alim over T_b."""
        jl, al = self.jlim, self.alim
        if math.isinf(jl):
            return [Segment(ArcKind.DECEL, T_b, 0.0, -al)]
        tb1 = 0.5 * (T_b + a_so / jl)
        tb3 = T_b - tb1
        tb2 = 0.0
        if a_so - jl * tb1 < -al:
            tb1, tb3 = (al + a_so) / jl, self.t1
            tb2 = T_b - tb1 - tb3
        return [Segment(ArcKind.JERK_DOWN, tb1, -jl), Segment(ArcKind.DECEL, tb2, 0.0),
                Segment(ArcKind.JERK_UP, tb3, jl)]

    def brakes_past_rest(self, T_b) -> bool:
        """True when the braking piece over T_b would stop a start at vlim with a = 0 before
        tf, so that no member of the cruise family ends in it: that member's piece starts at
        v_b <= vlim (the second arc leaves vlim with a = 0, the jerk falling) with a_so <= 0, and
        the piece's speed change dv(a_so, T_b) has the slope tb1 >= 0 in a_so (with and
        without the -alim plateau), so v_b + dv(a_so, T_b) <= vlim + dv(0, T_b), which must
        not be negative.  dv(0, T_b) is -jlim T_b^2/4 (no plateau), -alim (T_b - alim/jlim)
        (plateau) or -alim T_b (no jerk limit); the margin BRAKE_SKIP_TOL vlim covers the
        solve's tolerance."""
        jl, al, vl = self.jlim, self.alim, self.vlim
        if not math.isfinite(vl) or (math.isinf(jl) and math.isinf(al)):
            return False
        if math.isinf(jl):
            dv = -al * T_b
        elif 0.5 * jl * T_b > al:
            dv = -al * (T_b - self.t1)
        else:
            dv = -0.25 * jl * T_b * T_b
        return vl + dv < -BRAKE_SKIP_TOL * vl

    def suffix_brake(self, t, p, v, a, ref, y, sigma2, arcs):
        """The constrained braking piece (replaces Eq. 45) over the time left."""
        T_b = self.tf - t
        if T_b < 0.0:
            raise Infeasible("no time left to brake")
        bsegs = self.braking_segments(a, T_b)
        pf, vf, _ = chain_end(bsegs, p, v, a)
        if arcs is not None:
            arcs += chain_arcs(bsegs, t, p, v, a)
        return (vf, pf - self.D), [seg.duration for seg in bsegs]

    def tangent_entry(self, v, a, a_t):
        """-jlim [, -alim], then +jlim up to the short-circuit bound, met where its jerk is
        +jlim (a = a_t = -jlim/mu2, v_t from a_short(v_t) = a_t): the entry when meeting the
        bound head-on would need a steeper jerk than jlim (the referee's approach on fast,
        low-resistance axes).  With u the down ramp and w = u + c the up ramp (c =
        (a_t - a)/jlim), the speed lost is 2 a u - jlim u^2 + a c + jlim c^2/2."""
        jl, al = self.jlim, self.alim
        if not (math.isfinite(v) and math.isfinite(a)):
            raise Infeasible("no tangent entry to the short-circuit bound")
        v_t = (-a_t - self.C / self.I) / self.mu2
        if v_t <= 0.0 or v_t >= v:
            raise Infeasible("the short-circuit bound cannot be met within jlim")
        c = (a_t - a) / jl
        roots = [u for u in real_quadratic_roots(-jl, 2.0 * a, a * c + 0.5 * jl * c * c - (v_t - v))
                 if u >= max(0.0, -c)]
        if roots and a - jl * min(roots) >= -al:
            u = min(roots)
            return [Segment(ArcKind.JERK_DOWN, u, -jl), Segment(ArcKind.JERK_UP, u + c, jl)]
        if math.isinf(al):
            raise Infeasible("no tangent entry to the short-circuit bound")
        u, w = (al + a) / jl, (a_t + al) / jl  # with the -alim plateau tp
        dv = a * u - 0.5 * jl * u * u - al * w + 0.5 * jl * w * w
        tp = (dv - (v_t - v)) / al
        if u < 0.0 or w < 0.0 or tp < 0.0:
            raise Infeasible("no tangent entry to the short-circuit bound")
        return [Segment(ArcKind.JERK_DOWN, u, -jl), Segment(ArcKind.DECEL, tp, 0.0),
                Segment(ArcKind.JERK_UP, w, jl)]

    def suffix_short(self, t, p, v, a, ref, y, sigma2, arcs):
        """Braking to the short-circuit bound, the zero-voltage arc (sigma2), the second
        optimal arc (T2 = y[0], jerk lambda^2 (v - v_ref) + j_ref), the +jlim ramp."""
        jl, al = self.jlim, self.alim
        if a < self.a_short(v):
            raise Infeasible("already below the short-circuit deceleration")
        brake = []
        v_sw = (al - self.C / self.I) / self.mu2  # below this speed the short brakes less than alim
        if math.isinf(jl):  # the acceleration steps: to -alim while the short brakes harder
            if v > v_sw:
                brake.append(Segment(ArcKind.DECEL, (v - v_sw) / al, 0.0, -al))
        else:  # -jlim until the acceleration meets -alim or the short-circuit bound
            hits = [r for r in real_quadratic_roots(-0.5 * self.mu2 * jl, self.mu2 * a - jl, a - self.a_short(v))
                    if r >= 0.0]
            t_short = min(hits) if hits else math.inf
            t_alim = (al + a) / jl
            if t_alim < t_short:
                brake.append(Segment(ArcKind.JERK_DOWN, t_alim, -jl))
                v_plateau = v + a * t_alim - 0.5 * jl * t_alim ** 2
                brake.append(Segment(ArcKind.DECEL, max(v_plateau - v_sw, 0.0) / al, 0.0))
            else:
                brake.append(Segment(ArcKind.JERK_DOWN, t_short, -jl))
            a_follow = -jl / self.mu2  # the short arc's jerk -mu2 a stays within jlim above this
            if self.a_short(chain_end(brake, p, v, a)[1]) < a_follow * (1 + 1e-12):
                brake = self.tangent_entry(v, a, a_follow)
        if arcs is not None:
            arcs += chain_arcs(brake, t, p, v, a)
        p, v, a = chain_end(brake, p, v, a)
        t += sum(seg.duration for seg in brake)
        a = self.a_short(v)
        if sigma2 > 0.0:
            if arcs is not None:
                arcs.append(arc_from_start(ArcKind.SHORT, t, sigma2, self.mu2, p, v, a, -self.mu2 * a))
            p, v, a, _ = decay_state(self.mu2, p, v, a, sigma2)
            t += sigma2
        res, durs = self.second_arc_to_stop(t, p, v, a, ref, y[0], arcs)
        return res, [seg.duration for seg in brake] + durs

    def second_arc_to_stop(self, t, p, v, a, ref, T2, arcs):
        """The second optimal arc (jerk lambda^2 (v - v_ref) + j_ref: the first arc's
        costate) for T2 -- or, when it reaches -alim first, the arc to -alim and the rest
        of T2 at -alim (the mirror of the start) -- and the +jlim ramp to a = 0 at tf.
        Residuals (v, p, t) at the end."""
        jl, al, lam = self.jlim, self.alim, self.lam
        if T2 < 0.0:
            raise Infeasible("negative second arc")
        # ref = (None, j2): the jerk itself, when no earlier arc fixes the costate ("rise/short")
        j2 = ref[1] if ref[0] is None else lam ** 2 * (v - ref[0]) + ref[1]
        s_arc = T2
        if math.isfinite(al):  # a = P z + M / z = -alim, z = exp(lambda s); linear for lambda = 0
            if lam * T2 < 1e-3:
                hits = real_quadratic_roots(0.5 * lam * lam * a, j2, a + al)
            else:
                P, M = 0.5 * (a + j2 / lam), 0.5 * (a - j2 / lam)
                hits = [math.log(z) / lam for z in real_quadratic_roots(P, al, M) if z > 0.0]
            hits = [h for h in hits if 0.0 < h < T2]
            if hits:
                s_arc = min(hits)
                for _ in range(3):  # Newton polish on the exact arc: the Taylor form drops
                    # lambda^2 j2 s^3/6 (5e-8 alim past the limit on test_dissip's "cruise,
                    # zero-voltage ride, second arc to -alim")
                    _, _, a_h, j_h = _state_after(lam, p, v, a, j2, s_arc)
                    if j_h == 0.0:
                        break
                    step = (a_h + al) / j_h
                    s_arc -= step
                    if abs(step) <= 1e-15 * s_arc:
                        break
                s_arc = min(s_arc, T2)
        if arcs is not None and s_arc > 0.0:
            arcs.append(arc_from_start(ArcKind.OPTIMAL, t, s_arc, lam, p, v, a, j2))
        p, v, a, _ = _state_after(lam, p, v, a, j2, s_arc)
        t += s_arc
        if s_arc < T2:
            plateau = [Segment(ArcKind.DECEL, T2 - s_arc, 0.0, -al)]
            if arcs is not None:
                arcs += chain_arcs(plateau, t, p, v, a)
            p, v, a = chain_end(plateau, p, v, a)
            t += T2 - s_arc
        t_e = -a / jl if math.isfinite(jl) else 0.0  # without a jerk limit a steps to 0 at tf
        if t_e < 0.0:
            raise Infeasible("the second arc ends decelerating upwards")
        end = [Segment(ArcKind.JERK_UP, t_e, jl)] if t_e > 0.0 else []
        if arcs is not None:
            arcs += chain_arcs(end, t, p, v, a)
        pf, vf, _ = chain_end(end, p, v, a)
        return (vf, pf - self.D, t + t_e - self.tf), [t_e]

    def suffix_arc2(self, t, p, v, a, ref, y, sigma2, arcs):
        """From the coast straight onto the second optimal arc (braking where its power is
        negative is free), then the +jlim ramp: the regenerative optimum's second half after
        a coast.  The optimum when the regenerative profile has little negative power."""
        return self.second_arc_to_stop(t, p, v, a, ref, y[0], arcs)

    # -- energy and checks ----------------------------------------------------
    def energy(self, arcs):
        """Integral of max(P, 0) of a member (move frame), by pieces: optimal arcs before
        the first coast or short end at or before the switch, so their torque and velocity
        are positive and P > 0 (closed form of Arc.regen_energy; `driving` checks it, since
        on a hoist lowering an arc can generate); coasts and shorts cost nothing; polynomial
        pieces are integrated exactly between the roots of P; later optimal arcs, whose power
        may change sign, by the general exact integration.
        (The returned trajectory's energy is recomputed by Trajectory.energy.)"""
        coef = self.motor.coefficients
        total, rest, braking = 0.0, [], False
        for arc in arcs:
            if arc.kind in BRAKING_KINDS:
                braking = True
            if arc.duration <= 0.0 or arc.kind in ZERO_POWER_KINDS:
                continue
            if arc.k == 0.0:
                total += poly_positive_energy(self.motor, arc.v, arc.a, arc.j, 0.5 * arc.duration)
            elif not braking and self.driving(arc):
                total += arc.regen_energy(coef)
            else:
                rest.append(arc)
        if rest:
            total += arcs_energy(rest, self.motor, False)
        return total

    def driving(self, arc):
        """Torque and speed >= 0 all over an optimal arc, so that P = tau v + (Ra/kt^2) tau^2
        >= 0 on it.  tau = I a + F v + C = alpha1 e^x + alpha2 + alpha3 e^-x has one
        stationary point, where tau' = I j + F a = 0: tanh(k s) = -k (I J + F A)/(I A k^2 + F J)
        about the arc's midpoint state (A, J); it and the ends bound tau (the ends bound v,
        which is monotone between the stationary points of `interior_extrema`)."""
        I, F, k, h = self.I, self.F, arc.k, 0.5 * arc.duration
        pts = [-h, h] + arc.interior_extrema()
        den = I * arc.a * k * k + F * arc.j
        if den != 0.0:
            r = -k * (I * arc.j + F * arc.a) / den
            if abs(r) < 1.0 and abs(math.atanh(r)) < k * h:
                pts.append(math.atanh(r) / k)
        tol = 1e-9 * (I * abs(arc.a) + F * abs(arc.v) + abs(self.C)) + 1e-300
        for s_ in pts:
            _, v, a, _ = arc.state(s_)
            if self.torque(v, a) < -tol or v < -1e-9 * abs(arc.v):
                return False
        return True

    def peak_ok(self, arcs):
        """The member's arcs keep the velocity, acceleration and jerk limits (to rounding)."""
        pk = arcs_peaks(arcs)
        return (pk["velocity"] <= self.vlim * (1 + 1e-12) and pk["jerk"] <= self.jlim * (1 + 1e-9)
                and pk["acceleration"] <= self.alim * (1 + 1e-12))


def down_to_zero_torque(s: DissipSolver, segs, v, a):
    """After the constant-jerk pieces `segs` (ending at v, a with positive torque): -jlim until
    the torque I (a - jlim t) + F (v + a t - jlim t^2/2) + C is zero (a quadratic in t), or,
    without a jerk limit, a step onto the coast's acceleration -(F v + C)/I; where that would
    be below -alim, down to -alim and held there until the torque is zero.  Returns
    (pieces, p, v, a) at zero torque."""
    jl, al = s.jlim, s.alim
    if s.torque(v, a) <= 0.0:
        raise Infeasible("the ramp never reaches zero torque")
    if math.isinf(jl):  # the step onto the coast
        p, v, _ = chain_end(segs)
        if -(s.F * v + s.C) / s.I >= -al:
            return segs, p, v, -(s.F * v + s.C) / s.I
        down, a_hold = [], -al  # the step to -alim, held below
    else:
        roots = [r for r in real_quadratic_roots(-0.5 * s.F * jl, s.F * a - s.I * jl, s.torque(v, a)) if r >= 0.0]
        if not roots:
            raise Infeasible("the ramp never reaches zero torque")
        if a - jl * min(roots) >= -al:
            segs = segs + [Segment(ArcKind.JERK_DOWN, min(roots), -jl)]
            return (segs,) + chain_end(segs)
        down, a_hold = [Segment(ArcKind.JERK_DOWN, (a + al) / jl, -jl)], None
    # the coast would brake harder than alim (friction: -(F v + C)/I < -alim): hold -alim, the
    # torque -I alim + F v + C falling with v, until it is zero at v_c = (I alim - C)/F, where
    # the coast starts at -alim (test_dissip's "-alim held until the coast brakes within alim":
    # alim, a step to -alim, the hold, the coast)
    _, v, _ = chain_end(segs + down)
    if s.F <= 0.0 or s.torque(v, -al) <= 0.0:
        raise Infeasible("the ramp never reaches zero torque within alim")
    segs = segs + down + [Segment(ArcKind.DECEL, (v - (s.I * al - s.C) / s.F) / al, 0.0, a_hold)]
    return (segs,) + chain_end(segs)
