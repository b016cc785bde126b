"""The dissipative planner (paper section 4): minimum of the integral of max(P, 0).

Negative power is burnt in a brake resistor, so braking is free while the
motor generates.  The optimum (Fig. 4a) is, in the move frame:

    constrained start (t*)  ->  optimal arc (Eq. 17)  ->  coast (zero torque)
    ->  constrained braking (jerk down, -alim if reached, jerk up to a = 0 at tf)

Derivations (the paper's section 4.1 is partly garbled; docs/errata.md):

* Coast arc.  Zero power means zero torque (the paper's Bolzano argument:
  current reaches zero before the voltage can), I a + F v + C = 0, so
  a' = -(F/I) a and v = c1 exp(-F t/I) - C/F (Eq. 42): in the arc family of
  `emtraj.motion.arcs` it is k = F/I with j = -k a.  For F = 0 it is the constant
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
* Eq. 48: the free length is chosen by scipy's bounded scalar minimiser on the
  exact energy.  sigma < 0 continues the family smoothly past sigma = 0: the arc
  is left at t_m + sigma, before the torque reaches zero, straight into
  braking (no coast) -- a structure the paper does not name.  The search runs
  over the braking time T_b = tf - t_brake rather than sigma: along sigma the
  family ends where the arc and the coast no longer fit in tf, while the
  optimum of a low-friction axis is often past that point -- a short, fast arc
  (at ~ jlim, near the double-S start) and a coast over most of the move.  The
  family is entered both from the regenerative arc (sigma = 0) and from the
  double-S's start (`double_s_phases`), and the minimiser follows it between.
* Velocity limit (Fig. 4b, section 4.2): the arc ends at vlim with zero
  acceleration (as in section 3.3), then the cruise, then a second optimal
  arc that leaves vlim with zero acceleration and the same jerk (the costate
  p1 is constant, so both arcs share the particular velocity of Eq. 17: this
  is the paper's "Eq. 31 with t_o*"), until the torque is zero; then the
  coast and the braking piece.  Unknowns t*, the cruise time and sigma; the
  same two conditions and the same 1-D minimisation.  The referee shows this
  structure on the numerical case at 0.185 s (its jerk between cruise and
  coast is ~ -2e5 rad/s^3, well inside jlim: an arc, not a jerk ramp).

* Zero-voltage braking and a second arc (not in the paper).  Braking is free
  while P < 0, i.e. while a >= a_short(v) = -(mu2 v + C/I), mu2 = (F + kt^2/Ra)/I,
  the deceleration of the shorted motor (v_a = 0).  When the stop needs more,
  the motor would plug (v_a < 0, P > 0).  The optimum then brakes at -jlim (and
  -alim) down to that bound, rides the zero-voltage ("short") arc (k = mu2,
  j = -mu2 a, P = 0 exactly), and ends on a second optimal arc that shares the
  particular velocity K of the first (the costate p1 is constant: its jerk is
  lambda^2 (v - v_ref) + j_ref), then a +jlim ramp to a = 0 at tf.  The referee
  finds this on high-resistance axes, where the paper's braking piece is
  10-30 % above the optimum.  Riding the bound needs jerk -mu2 a, so it can be
  followed only above a_t = -jlim/mu2; when the head-on entry would meet it
  below that, the stop goes -jlim [, -alim], then +jlim, and meets the bound
  tangentially at a_t (`tangent_entry`, closed form) -- the referee's approach
  on fast low-resistance axes and on the lab axis at 150 rad.

* Jerk-limited exit (not in the paper).  On a stiff arc the jerk at the switch is about
  lambda |a_m|, a_m = -(F v + C)/I, and can exceed jlim: the arc then leaves where its jerk
  is -jlim (a jerk-continuous junction, the mirror of the braked entry below) for a -jlim
  ramp to zero torque (`DissipSolver.jerk_limited_exit`).  And where friction alone brakes
  harder than alim (-(F v + C)/I < -alim) a ramp to zero torque holds -alim until the
  torque is zero at v_c = (I alim - C)/F, where the coast starts (`_down_to_zero_torque`).

Every structure is a family = prefix x suffix:

  prefix "arc":    start(t*) -> optimal arc, a = 0 after c -> [coast]   unknowns t*, c
  prefix "braked": start(t*) -> -jlim -> optimal arc (jerk -jlim), a = 0 after c
                   -> [coast]                                           unknowns t*, c
  prefix "cruise": start(t*) -> arc to vlim -> cruise tc -> second arc
                   -> [coast]                                           unknowns t*, tc
  suffix "brake":  the constrained braking piece                        no unknown
  suffix "short":  braking to the short arc (sigma2) -> arc (T2) -> +jlim ramp
                                                                        unknown T2
  suffix "arc2":   the second arc straight after the coast (T2) -> +jlim ramp
                                                                        unknown T2
  (the second arc of "short" and "arc2" holds -alim once it reaches it, for the rest of T2)

and two isolated members, "ramp/brake": start(t*) -> -jlim to zero torque -> coast
-> braking over T_b, unknowns (t*, T_b), no free length (the braked entry whose arc
has shrunk to nothing; near t_min on fast axes it is the optimum), and
"ramp-cruise/brake": the double-S's acceleration to vlim -> cruise tc -> -jlim to zero
torque -> coast -> braking over T_b, unknowns (tc, T_b) (without a jerk limit the ramp is a
step onto the coast: "step/brake", "step-cruise/brake"; on axes too stiff for the arc to turn
the jerk ramps' corners also with a free cruise speed below vlim, `_ramp_cruise_member`);
and, when gravity does the work
(C' < 0), "rise/brake" (`_rise_members`), "driven-rise/brake" (`_driven_rise_members`: the
motor drives before the free fall; "driven-arc-rise/brake" with an optimal arc down to zero
torque) and "rise/short" (`_rise_short_member`: the stop rides the zero-voltage bound towards
the speed at which the shorted motor holds the load; "no cruise" and "at vlim" with the ride's
length an unknown).  When the free fall is faster than alim the rise holds alim instead.

The unknowns come from the end conditions (v = 0 and p = D at tf, and the
time for "short") by scipy.optimize.root (hybr, xtol 1e-13), each member
seeding its neighbours (continuation); the free lengths -- T_b for "brake",
(sigma, sigma2) for "short" -- by Eq. 48: a bounded scalar minimisation (1-D) or
Powell's cycle of line searches (2-D, `_descend_plane`) of the exact energy.  The
cheapest feasible member of all families wins.  Families are skipped when they cannot
matter: "short" when the jerk is limited and the best "brake" member spends less than
SHORT_GAIN_MIN of its energy braking (and "braked/short" when no "braked/brake" member fits), "cruise" when
the best "arc" member stays CRUISE_MARGIN below vlim, and "braked" unless the
regenerative optimum has a braked entry or the best "arc" member starts with a jerk
near jlim (BRAKED_ENTRY_JERK).

When the regenerative optimum never has negative power it is also the
dissipative optimum (the cost is the same function there, and it is the
minimum of a lower bound), and it is returned.  When no family fits, or the
best member costs more than a feasible baseline, the cheaper of the
regenerative profile and the double-S is returned, flagged in `case` and
`info["fallback"]`; `info["family"]` names the family of a planned member.
"""
from __future__ import annotations

import math

import numpy as np
from scipy.optimize import brentq, minimize, minimize_scalar, root

from ...axis.limits import Limits, Move
from ...axis.model import Motor
from ...motion.arcs import (Arc, arc_from_start, decay_state as _decay_after, log_positive_quadratic_roots,
                            real_quadratic_roots)
from ...motion.profile import chain_arcs, chain_end, check_rate, finish, hold_trajectory, require_feasible, to_world
from ...motion.tmin import accel_phase_time
from ...motion.trajectory import Trajectory, poly_positive_energy, switch_times
from ..baselines import accel_ramps, double_s_phases, plan_double_s
from ..regenerative import RegenSolver, plan_regenerative


class _Infeasible(Exception):
    pass


# The member solve (hybr): the step tolerance, and the evaluation budget; a failed solve
# is the costly case (scipy's default budget is 200 (n + 1)), and a member that does not
# converge from its neighbour within the warm budget is reached by halving the gap instead.
ROOT_XTOL = 1e-13
# A solve stops once the end conditions (v, p, t: relative to D/tf, D, tf) are met to
# ROOT_FTOL: a few ulps, where hybr's step test alone goes on for 5-15 evaluations
# hunting in the rounding.  The time is held to 1e-15: the last piece absorbs its error
# (`plan_dissipative`), and on a +jlim ramp that moves the final acceleration by jlim dt.
ROOT_FTOL = (1e-13, 1e-13, 1e-15)
ROOT_MAXFEV = 100
ROOT_MAXFEV_WARM = 40  # from a solved neighbour (converged ones take 10-20; failures are the cost)
# The scaled residuals F returns where the member is not defined.  A solve whose guess and
# the points of hybr's first Jacobian are all undefined is given up at once: its Jacobian is
# zero, so hybr can only wander (of 1,384 such solves on 53 bench and paper problems, 2 ended
# at a member, 15 evaluations each on average).
INFEASIBLE_RESIDUAL = 1e3
# The free lengths' tolerance, relative to tf: the energy is flat to second order at its
# minimum, so ~1e-12 relative (1e-4 would save 5-25 % of the time for ~1e-8 of energy).
LENGTH_XTOL = 1e-6
_NUMERIC = (ArithmeticError, ValueError)


def _hybr(F, z0, maxfev):
    """scipy's hybr on the scaled end conditions F(z) from z0: (z, message), z None unless
    every residual is within 1e-10.  The end conditions are what counts: hybr's own test
    is on the step, and can report no progress at a solution ("not <=" also rejects NaN).

    F is a member build (tens of microseconds), and scipy evaluates it at z0 twice (its
    shape check, then hybrd's first call): the last evaluation is kept.  Its first n + 1
    distinct points are z0 and the forward-difference Jacobian's (z0 + h_j e_j); when F is
    undefined (INFEASIBLE_RESIDUAL) at all of them, the solve is given up there."""
    last = [None, None]
    tol_v, tol_p, tol_t = ROOT_FTOL
    n = len(z0)
    start = [0, True]  # distinct evaluations so far, all undefined

    def cached(z):
        key = tuple(z)
        if key != last[0]:
            r = F(z)
            last[0], last[1] = key, r
            if abs(r[0]) <= tol_v and abs(r[1]) <= tol_p and (len(r) < 3 or abs(r[2]) <= tol_t):
                raise _Solved(np.array(z))
            if start[0] <= n:
                start[0] += 1
                start[1] = start[1] and all(ri == INFEASIBLE_RESIDUAL for ri in r)
                if start[0] == n + 1 and start[1]:
                    raise _Undefined()
        return last[1]

    try:
        sol = root(cached, z0, method="hybr", options={"xtol": ROOT_XTOL, "maxfev": maxfev})
    except _Solved as done:
        return done.z, "solved"
    except _Undefined:
        return None, "the member is not defined around the guess"
    if not max(abs(r) for r in sol.fun) <= 1e-10:
        return None, sol.message
    return sol.x, sol.message


class _Solved(Exception):
    def __init__(self, z):
        self.z = z


class _Undefined(Exception):
    """hybr's first points are all undefined (_hybr)."""


def _state_after(k, p, v, a, j, s):
    """State s after a start state on an arc of rate k (probe arc centred at the start)."""
    return Arc("", 0.0, 0.0, k, p, v, a, j).state(s)


class DissipSolver:
    """The pieces shared by every family (move frame: positive distance D from 0)."""

    a_ref = math.inf  # start acceleration scale without both limits (set by start_guess)

    def __init__(self, motor: Motor, limits: Limits, D: float, tf: float):
        self.motor, self.limits, self.D, self.tf = motor, limits, D, tf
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
        a_entry = regen_sol.get("a_entry")
        if a_entry is None and regen_sol.get("h", 0.0) > 0.0 and regen_sol.get("jm"):
            # the regenerative arc's start (about its centre: a(-h) = -j_m S1(h))
            a_entry = abs(regen_sol["jm"] * self.regen.fn.S1(regen_sol["h"], regen_sol["scale"]))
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
        probe: Arc("optimal", 0, 0, lambda, *centre)), and it starts at s0 (s0 = 0: the start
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
            raise _Infeasible("no positive torque at the start of the arc")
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
        probe = Arc("optimal", 0.0, 0.0, self.lam, *centre)
        switch = self.switch_time(probe, s0, s_max)
        if switch is None:
            raise _Infeasible("torque never reaches zero")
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
            raise _Infeasible("arc shorter than zero")
        if arcs is not None and s_end > 0.0:
            arcs += probe.span("optimal", t, s0, s_end)
        t += s_end
        p, v, a, _ = probe.state(s0 + s_end)
        if ramp > 0.0:
            segs = [("jerk_down", ramp, -self.jlim, None)]
            if arcs is not None:
                arcs += chain_arcs(segs, t, p, v, a)
            p, v, a = chain_end(segs, p, v, a)
            t += ramp
        if sigma > 0.0:
            if arcs is not None:
                arcs.append(arc_from_start("coast", t, sigma, self.mu, p, v, a, -self.mu * a))
            p, v, a, _ = _decay_after(self.mu, p, v, a, sigma)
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
            raise _Infeasible("the arc does not bring the acceleration down to zero")
        E = self.regen.fn.scale(c)
        jc = -a / self.regen.fn.S1(c, E)
        return segs, sum(d for _, d, _, _ in segs), self.centre_after(p, v, jc, c, E)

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
        return t, p2, v2, a2, self.costate(centre), [d for _, d, _, _ in segs] + durs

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
            raise _Infeasible("the arc does not bring the acceleration down to zero")
        segs, (a, _, _) = self.start(ts)
        a_e, jc, E = self.braked_entry(c)
        tb = (a - a_e) / self.jlim
        if tb < 0.0:
            raise _Infeasible("negative braking ramp")
        segs = segs + [("jerk_down", tb, -self.jlim, None)]
        p, v, _ = chain_end(segs)
        t0 = sum(d for _, d, _, _ in segs)
        if arcs is not None:
            arcs += chain_arcs(segs)
        centre = self.centre_after(p, v, jc, c, E)
        t, p2, v2, a2, durs = self.arc_to_switch(arcs, t0, centre, -c, length, self.tf - t0)
        return t, p2, v2, a2, self.costate(centre), [d for _, d, _, _ in segs] + durs

    def prefix_cruise(self, x, length, arcs):
        """start(t*) -> arc to vlim (a = 0) -> cruise tc -> second arc -> switch -> coast.

        The second arc leaves vlim with a = 0 and the jerk jm the first one ends with:
        the same costate p1, so the same particular velocity K (section 4.2, "Eq. 31
        with t_o*").  x = (t*, tc)."""
        ts, tc = x
        tf, vl, lam = self.tf, self.vlim, self.lam
        segs, (a, v, p) = self.start(ts)
        t0 = sum(d for _, d, _, _ in segs)
        if v >= vl or a <= 0.0:
            raise _Infeasible("start reaches vlim")
        if lam * (vl - v) >= a:  # tanh(lambda h/2) = lambda (vl - v)/a has no root
            raise _Infeasible("the arc cannot level off at vlim")
        h = 2.0 * math.atanh(lam * (vl - v) / a) / lam if lam > 0 else 2.0 * (vl - v) / a
        E = self.regen.fn.scale(h)
        jm = -a / self.regen.fn.S1(h, E)
        # the arc about its end (a = 0 at vlim), as in `arc_centre`: stable however stiff
        pe = p + vl * h + jm * self.regen.fn.S3(h, E)
        if arcs is not None:
            arcs += chain_arcs(segs)
            arcs += Arc("optimal", 0.0, 0.0, lam, pe, vl, 0.0, jm, E).span("optimal", t0, -h, h)
        if tc < 0.0:
            raise _Infeasible("negative cruise")
        t = t0 + h
        if arcs is not None and tc > 0.0:
            arcs.append(Arc("cruise", t, tc, 0.0, pe + 0.5 * vl * tc, vl, 0.0, 0.0))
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
                raise _Infeasible("the coast would start before the cruise ends")
            p2, a2 = centre[0], -(self.F * vl + self.C) / self.I
            if arcs is not None and sigma > 0.0:
                arcs.append(arc_from_start("coast", t, sigma, self.mu, p2, vl, a2, -self.mu * a2))
            p2, v2, a2, _ = _decay_after(self.mu, p2, vl, a2, sigma)
            return t + sigma, p2, v2, a2, self.costate(centre), [d for _, d, _, _ in segs] + [h, tc, sigma]
        t, p2, v2, a2, durs = self.arc_to_switch(arcs, t, centre, 0.0, length, tf - t)
        return t, p2, v2, a2, self.costate(centre), [d for _, d, _, _ in segs] + [h, tc] + durs

    # -- suffixes ---------------------------------------------------------------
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

    def suffix_brake(self, t, p, v, a, ref, y, sigma2, arcs):
        """The constrained braking piece (replaces Eq. 45) over the time left."""
        T_b = self.tf - t
        if T_b < 0.0:
            raise _Infeasible("no time left to brake")
        bsegs = self.braking_segments(a, T_b)
        pf, vf, _ = chain_end(bsegs, p, v, a)
        if arcs is not None:
            arcs += chain_arcs(bsegs, t, p, v, a)
        return (vf, pf - self.D), [d for _, d, _, _ in bsegs]

    def tangent_entry(self, v, a, a_t):
        """-jlim [, -alim], then +jlim up to the short-circuit bound, met where its jerk is
        +jlim (a = a_t = -jlim/mu2, v_t from a_short(v_t) = a_t): the entry when meeting the
        bound head-on would need a steeper jerk than jlim (the referee's approach on fast,
        low-resistance axes).  With u the down ramp and w = u + c the up ramp (c =
        (a_t - a)/jlim), the speed lost is 2 a u - jlim u^2 + a c + jlim c^2/2."""
        jl, al = self.jlim, self.alim
        if not (math.isfinite(v) and math.isfinite(a)):
            raise _Infeasible("no tangent entry to the short-circuit bound")
        v_t = (-a_t - self.C / self.I) / self.mu2
        if v_t <= 0.0 or v_t >= v:
            raise _Infeasible("the short-circuit bound cannot be met within jlim")
        c = (a_t - a) / jl
        roots = [u for u in real_quadratic_roots(-jl, 2.0 * a, a * c + 0.5 * jl * c * c - (v_t - v))
                 if u >= max(0.0, -c)]
        if roots and a - jl * min(roots) >= -al:
            u = min(roots)
            return [("jerk_down", u, -jl, None), ("jerk_up", u + c, jl, None)]
        if math.isinf(al):
            raise _Infeasible("no tangent entry to the short-circuit bound")
        u, w = (al + a) / jl, (a_t + al) / jl  # with the -alim plateau tp
        dv = a * u - 0.5 * jl * u * u - al * w + 0.5 * jl * w * w
        tp = (dv - (v_t - v)) / al
        if u < 0.0 or w < 0.0 or tp < 0.0:
            raise _Infeasible("no tangent entry to the short-circuit bound")
        return [("jerk_down", u, -jl, None), ("decel", tp, 0.0, None), ("jerk_up", w, jl, None)]

    def suffix_short(self, t, p, v, a, ref, y, sigma2, arcs):
        """Braking to the short-circuit bound, the zero-voltage arc (sigma2), the second
        optimal arc (T2 = y[0], jerk lambda^2 (v - v_ref) + j_ref), the +jlim ramp."""
        jl, al = self.jlim, self.alim
        if a < self.a_short(v):
            raise _Infeasible("already below the short-circuit deceleration")
        brake = []
        v_sw = (al - self.C / self.I) / self.mu2  # below this speed the short brakes less than alim
        if math.isinf(jl):  # the acceleration steps: to -alim while the short brakes harder
            if v > v_sw:
                brake.append(("decel", (v - v_sw) / al, 0.0, -al))
        else:  # -jlim until the acceleration meets -alim or the short-circuit bound
            hits = [r for r in real_quadratic_roots(-0.5 * self.mu2 * jl, self.mu2 * a - jl, a - self.a_short(v))
                    if r >= 0.0]
            t_short = min(hits) if hits else math.inf
            t_alim = (al + a) / jl
            if t_alim < t_short:
                brake.append(("jerk_down", t_alim, -jl, None))
                v_plateau = v + a * t_alim - 0.5 * jl * t_alim ** 2
                brake.append(("decel", max(v_plateau - v_sw, 0.0) / al, 0.0, None))
            else:
                brake.append(("jerk_down", t_short, -jl, None))
            a_follow = -jl / self.mu2  # the short arc's jerk -mu2 a stays within jlim above this
            if self.a_short(chain_end(brake, p, v, a)[1]) < a_follow * (1 + 1e-12):
                brake = self.tangent_entry(v, a, a_follow)
        if arcs is not None:
            arcs += chain_arcs(brake, t, p, v, a)
        p, v, a = chain_end(brake, p, v, a)
        t += sum(d for _, d, _, _ in brake)
        a = self.a_short(v)
        if sigma2 > 0.0:
            if arcs is not None:
                arcs.append(arc_from_start("short", t, sigma2, self.mu2, p, v, a, -self.mu2 * a))
            p, v, a, _ = _decay_after(self.mu2, p, v, a, sigma2)
            t += sigma2
        res, durs = self.second_arc_to_stop(t, p, v, a, ref, y[0], arcs)
        return res, [d for _, d, _, _ in brake] + durs

    def second_arc_to_stop(self, t, p, v, a, ref, T2, arcs):
        """The second optimal arc (jerk lambda^2 (v - v_ref) + j_ref: the first arc's
        costate) for T2 -- or, when it reaches -alim first, the arc to -alim and the rest
        of T2 at -alim (the mirror of the start) -- and the +jlim ramp to a = 0 at tf.
        Residuals (v, p, t) at the end."""
        jl, al, lam = self.jlim, self.alim, self.lam
        if T2 < 0.0:
            raise _Infeasible("negative second arc")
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
            arcs.append(arc_from_start("optimal", t, s_arc, lam, p, v, a, j2))
        p, v, a, _ = _state_after(lam, p, v, a, j2, s_arc)
        t += s_arc
        if s_arc < T2:
            plateau = [("decel", T2 - s_arc, 0.0, -al)]
            if arcs is not None:
                arcs += chain_arcs(plateau, t, p, v, a)
            p, v, a = chain_end(plateau, p, v, a)
            t += T2 - s_arc
        t_e = -a / jl if math.isfinite(jl) else 0.0  # without a jerk limit a steps to 0 at tf
        if t_e < 0.0:
            raise _Infeasible("the second arc ends decelerating upwards")
        end = [("jerk_up", t_e, jl, None)] if t_e > 0.0 else []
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
            if arc.kind in ("coast", "jerk_down", "decel", "short"):
                braking = True
            if arc.duration <= 0.0 or arc.kind in ("coast", "short"):
                continue
            if arc.k == 0.0:
                total += poly_positive_energy(self.motor, arc.v, arc.a, arc.j, 0.5 * arc.duration)
            elif not braking and self.driving(arc):
                total += arc.regen_energy(coef)
            else:
                rest.append(arc)
        if rest:
            total += Trajectory(rest, self.motor, self.limits, Move(0.0, self.D, self.tf),
                                "dissipative", "", 0.0).energy(False)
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
        traj = Trajectory(arcs, self.motor, self.limits, Move(0.0, self.D, self.tf), "dissipative", "", 0.0)
        pk = traj.peaks()
        return (pk["velocity"] <= self.vlim * (1 + 1e-12) and pk["jerk"] <= self.jlim * (1 + 1e-9)
                and pk["acceleration"] <= self.alim * (1 + 1e-12))


def _predict(solved, q1, params):
    """The unknowns at params from the nearest solved member q1: extrapolated along the
    line through q1 and the solved member nearest to it (a secant predictor: an error
    second order in the step, not first), when params lies within twice that gap of q1
    (further, a straight line is no guide); else q1's own."""
    x1 = solved[q1]
    if len(solved) < 2:
        return x1
    q2 = min((q for q in solved if q != q1), key=lambda q: sum((a - b) ** 2 for a, b in zip(q, q1)))
    d = [a - b for a, b in zip(q1, q2)]
    dd = sum(c * c for c in d)
    step = [a - b for a, b in zip(params, q1)]
    if dd == 0.0 or sum(c * c for c in step) > 4.0 * dd:
        return x1
    u = sum(a * b for a, b in zip(step, d)) / dd
    return [a + u * (a - b) for a, b in zip(x1, solved[q2])]


class Family:
    """One structure (prefix x suffix) and its minimisation over the free lengths."""

    def __init__(self, solver: DissipSolver, prefix: str, suffix: str, scales):
        self.s, self.prefix, self.suffix = solver, prefix, suffix
        self.scales = scales  # of the unknowns, for the root finder
        self.members = {}  # params -> (energy, arcs, unknowns, braking time T_b)
        self.by_sigma = False  # the first free length: the coast sigma, or T_b = tf - t_brake
        self._prefix = getattr(solver, "prefix_" + prefix)
        self._suffix = getattr(solver, "suffix_" + suffix)

    def build(self, x, params, want_arcs=True):
        s = self.s
        first, sigma2 = params if len(params) == 2 else (params[0], 0.0)
        length = ("sigma", first) if self.by_sigma else ("brake", s.tf - first)
        arcs = [] if want_arcs else None
        t, p, v, a, ref, durs = self._prefix(x[:2], length, arcs)
        res, durs2 = self._suffix(t, p, v, a, ref, x[2:], sigma2, arcs)
        self.last_T_b = s.tf - t
        return arcs, res, min(durs + durs2)

    def solve_member(self, params, guess, maxfev=None):
        s, tf = self.s, self.s.tf
        res_scale = [s.D / tf, s.D, tf]

        def F(z):
            x = [float(zi) * sc for zi, sc in zip(z, self.scales)]
            try:
                _, res, _ = self.build(x, params, False)
            except (_Infeasible,) + _NUMERIC:
                return [INFEASIBLE_RESIDUAL] * len(z)
            return [r / rs for r, rs in zip(res, res_scale)]

        z, message = _hybr(F, [g / sc for g, sc in zip(guess, self.scales)], maxfev or ROOT_MAXFEV)
        if z is None:
            raise _Infeasible(message)
        x = [float(zi) * sc for zi, sc in zip(z, self.scales)]
        try:
            arcs, _, dmin = self.build(x, params)
        except _NUMERIC as exc:
            raise _Infeasible(str(exc)) from None
        if dmin < -1e-12 * tf:
            raise _Infeasible("negative piece duration")
        return arcs, x

    def cost_function(self, cold_guess, solved=None, thorough=True):
        """Energy of the member at params (inf when none fits), by continuation: each
        solved member seeds its neighbours; when that fails the gap is halved (3 times)
        so that the root finder follows the family instead of jumping branches.  With
        thorough=False only the nearest solved member seeds it (for `_descend`, whose steps
        are short: a failure there is the family's end, and costs one warm solve)."""
        solved = {} if solved is None else solved

        def solve(params, depth=0):
            near = [min(solved, key=lambda q: sum((a - b) ** 2 for a, b in zip(q, params)))] if solved else []
            # from the nearest solved member, then from the cold guess (a failure of both
            # means the member is past the family's end, or too far: halve the gap)
            guesses = [(_predict(solved, near[0], params), ROOT_MAXFEV_WARM)] if near else []
            if not thorough:
                depth = 1 if near else 0  # no cold guess, no halving (below)
            # The cold guess before the first halving and after the last: from the gaps between
            # it rarely meets the family where the neighbour did not (13 times in 1,300 tries on
            # seeds 0-29, a quarter of all evaluations), but where the continuation has run out
            # it can land on a cheaper branch (random_problem(163) is 0.45 % dearer without it).
            # (past the solved members, the gap is halved before the cold guess is tried)
            deferred = cost.past and depth == 0 and near
            cold = [(cold_guess, ROOT_MAXFEV)] if depth in (0, 3) and not deferred else []
            for g, budget in guesses + cold:
                try:
                    arcs, x = self.solve_member(params, g, budget)
                except _Infeasible:
                    continue
                solved[params] = x
                return arcs
            if near and depth < 3 and thorough:
                mid = tuple(0.5 * (a + b) for a, b in zip(params, near[0]))
                if solve(mid, depth + 1) is not None:
                    return solve(params, depth + 1)
            return None

        def cost(params):
            params = tuple(float(p) for p in params)
            cost.unsolved = False
            try:
                arcs = solve(params)
                cost.unsolved = arcs is None
                if arcs is None or not self.s.peak_ok(arcs):
                    return math.inf
                e = self.s.energy(arcs)
            except _NUMERIC:
                return math.inf
            if not math.isfinite(e):
                return math.inf
            self.members[(self.by_sigma, params)] = (e, arcs, solved[params], self.last_T_b)
            return e

        cost.unsolved = False
        cost.past = False  # the length lies beyond every solved member (set by minimise's penalised)
        return cost

    def minimise(self, cold_guess, starts, by_braking_time=True, direct=()):
        """Eq. 48: bounded scalar minimisation over the braking time T_b (xatol 1e-6 tf:
        the energy is flat to second order at its minimum, so ~1e-12 relative), or
        Powell's cycle over the two lengths of "short" (`_descend_plane`; scipy's Powell
        where that is cut off or cornered).

        The anchor, a first feasible member, is found with the coast length sigma as the
        free length: sigma = 0 is the regenerative arc cut at its switch, close to the cold
        guess (for the "cruise" prefix every start that fits is an anchor).  The search then
        runs over T_b, which covers the whole family (a fast arc with a long coast as well as
        a slow one), where sigma would leave it once the arc and the coast no longer fit in tf.  `direct` adds anchors solved in T_b
        directly, [(T_b params, guess)] (the fast start of the double-S: the other end of
        the family).  Infeasible members cost a penalty that grows with the distance to
        the anchor.  Returns (energy, arcs, unknowns, T_b)."""
        tf = self.s.tf
        self.by_sigma = True
        solved = {}
        cost = self.cost_function(cold_guess, solved)
        anchors = []  # (params of the search, energy)
        for st in starts:
            e = cost(st)
            if math.isfinite(e):
                _, _, x, T_b = self.members[(True, tuple(float(q) for q in st))]
                anchors.append(((T_b,) + tuple(st[1:]) if by_braking_time else tuple(st), e, x))
                # the first member that fits anchors the search; the cruise family's first is
                # its member with no coast, and that part of the family need not continue to
                # the long coasts: each start that fits anchors it (test_dissip's "cruise, step
                # onto a long coast, no jerk limit")
                if not (by_braking_time and self.prefix == "cruise"):
                    break
        if by_braking_time:
            self.by_sigma = False
            solved = {a[0]: a[2] for a in anchors}
            cost = self.cost_function(cold_guess, solved)
            for params, guess in direct:
                try:
                    solved[tuple(params)] = self.solve_member(tuple(params), guess)[1]
                except _Infeasible:
                    continue
                e = cost(params)
                if math.isfinite(e):
                    anchors.append((tuple(params), e, solved[tuple(params)]))
        if not anchors:
            raise _Infeasible(f"no member of the {self.prefix}/{self.suffix} family fits")
        anchor = min(anchors, key=lambda a: a[1])
        big = 10.0 * anchor[1] + 1e-300
        # With one free length, the feasible interval as the search has found it: a length whose
        # member is not solved although it lies beyond every solved one (the family ends there,
        # or the continuation cannot reach past it) bounds it, and a later length at or past
        # that bound costs the penalty without a solve.  The bounded minimiser probes past the
        # family's end again and again as it narrows in (the optimum is often at the end), each
        # probe a failed continuation; so for a length beyond every solved member the cold
        # guess waits for the last halving of the gap (cost.past).
        unsolved = [-math.inf, math.inf]

        def penalised(params):
            params = np.atleast_1d(params)
            if len(params) == 2:
                params = (params[0], abs(params[1]))
            dist = math.sqrt(sum((a - b) ** 2 for a, b in zip(params, anchor[0]))) / tf
            if len(params) == 1 and not unsolved[0] < params[0] < unsolved[1]:
                return big * (1.0 + dist)
            if len(params) == 1:
                lengths = [q[0] for q in solved]
                lo, hi = min(lengths, default=math.inf), max(lengths, default=-math.inf)
                cost.past = not lo <= params[0] <= hi
            e = cost(params)
            cost.past = False
            if len(params) == 1 and cost.unsolved:
                lengths = [q[0] for q in solved]
                if params[0] > max(lengths, default=-math.inf):
                    unsolved[1] = min(unsolved[1], float(params[0]))
                elif params[0] < min(lengths, default=math.inf):
                    unsolved[0] = max(unsolved[0], float(params[0]))
            return e if math.isfinite(e) else big * (1.0 + dist)

        if len(anchor[0]) == 1:
            minimize_scalar(lambda s_: penalised([s_]), bounds=(0.0, tf), method="bounded",
                            options={"xatol": LENGTH_XTOL * tf})
        else:
            bounds = [(0.0, tf) if by_braking_time else (-0.5 * tf, tf),
                      (0.0, min(tf, max(SHORT_RIDE_MAX / self.s.mu2, anchor[0][1])))]
            walk = self.cost_function(cold_guess, solved, thorough=False)
            found = _descend_plane(walk, anchor[0], anchor[1], bounds, tf)
            if found is None or found[2]:
                # cut off from the family, or in a corner of it: Powell (bounded line searches
                # along each length over the whole box, then conjugate directions), each
                # member by the thorough search (bench 139: the corner at sigma2 = 0 is 1.7 %
                # above the optimum, at sigma2 = 0.05 tf, which no member along sigma2 leads to)
                minimize(penalised, list(anchor[0]), method="Powell", bounds=bounds,
                         options={"xtol": LENGTH_XTOL, "ftol": PLANE_FTOL, "maxfev": 400})
        return min(self.members.values(), key=lambda m: m[0])


# The longest zero-voltage ride searched, in time constants 1/mu2 of the shorted motor: the
# speed on it has decayed by e^-40 (or reached zero, when C > 0) long before.
SHORT_RIDE_MAX = 40.0


# The short family only saves energy spent while braking (plugging near the stop): with a
# jerk limit it is skipped when that is below this fraction of the best coast member's
# energy.  A cost heuristic, not a bound (the prefix changes too); at 0.3 % it skips the
# short families on the paper's axes (0.24-0.27 % there, where they gain nothing: the
# +jlim ramp that ends the stop cannot ride the zero-voltage bound).  Without a jerk limit
# the family is always solved: the stop at -alim plugs at its end (P > 0 below
# v = kr |tau|), and the acceleration can step onto the zero-voltage bound instead; that
# recovers about half of the braking cost (an F = 0 axis spent 0.26 % of its energy there
# and came out 0.12 % above the referee), on 74 of the 452 bench and random problems without
# a jerk limit by up to 0.24 %.
SHORT_GAIN_MIN = 3e-3


# The braked-entry families are solved when the regenerative optimum has a braked entry, or
# when the best "arc" member's arc starts with a jerk this close to jlim (or none fits).
BRAKED_ENTRY_JERK = 0.9

# The cruise families are solved only when the best arc member comes this close to vlim:
# an optimum further inside never touches the limit.
CRUISE_MARGIN = 1e-3
# When the arc cannot level off at vlim from the regenerative start, the cruise family's
# first guess starts it at this many times lambda (vlim - v*), the least start acceleration
# from which it can (`_cruise_start`).
CRUISE_ENTRY = 1.25


# The braking times (fractions of tf) of the anchors tried when no family anchors at any
# coast length (`_families`).
RESCUE_T_B = (1e-3, 1e-2, 0.1)


def _cruise_start(solver: DissipSolver, ts0: float) -> float:
    """The cruise family's first guess of t*: the regenerative one, ts0, or, when the arc
    cannot level off at vlim from it (a* <= lambda (vlim - v*)), the start with
    a* = CRUISE_ENTRY lambda (vlim - v*).

    The arc levels off at vlim only from a* > lambda (vlim - v*) (`prefix_cruise`); from a
    start below that every member near the guess is infeasible, and the root finder cannot
    move (test_dissip's "cruise, long coast, instant stop, vlim alone": the regenerative arc's
    a* is 0.88 lambda vlim; "cruise from a jerk-limited start": 0.93).
    a* and v* grow with t* (`start`: the ramp, then alim; without a jerk limit ref exp(10
    t*/tf) for t* < 0, then alim held for t*), so the margin is monotone: a root by brentq."""
    lam, vl, tf = solver.lam, solver.vlim, solver.tf

    def margin(ts, entry=CRUISE_ENTRY):
        _, (a, v, _) = solver.start(ts)
        return a - entry * lam * (vl - v)

    if margin(ts0, 1.0) >= 0.0:
        return ts0  # it levels off (the paper's 0.185 s case: 1.07; moving it costs 10 %)
    lo, step = ts0, 1e-3 * tf
    while margin(lo + step) < 0.0:
        lo, step = lo + step, 2.0 * step
        if lo > tf:
            return ts0
    return brentq(margin, lo, lo + step, xtol=1e-9 * tf)


def _peak_velocity(solver: DissipSolver, arcs) -> float:
    return Trajectory(arcs, solver.motor, solver.limits, Move(0.0, solver.D, solver.tf), "dissipative",
                      "", 0.0).peaks()["velocity"]


def _braking_cost(solver: DissipSolver, arcs) -> float:
    """max(P, 0) spent in the final braking piece (the jerk pieces after the last arc/coast;
    by kind: with F = 0 the coast is polynomial too)."""
    tail = []
    for arc in reversed(arcs):
        if arc.kind not in ("jerk_down", "decel", "jerk_up"):
            break
        tail.append(arc)
    return sum(poly_positive_energy(solver.motor, a.v, a.a, a.j, 0.5 * a.duration) for a in tail)


def _coast_start(arcs) -> float:
    """Where the coast begins (the end of the last optimal arc before it), or where braking does."""
    t = 0.0
    for arc in arcs:
        if arc.kind in ("coast", "jerk_down", "decel", "short"):
            return arc.t0
        t = arc.t1
    return t


def _families(solver: DissipSolver, regen_sol, e_baseline=math.inf):
    """Every applicable family, solved; [(energy, arcs, name)] and the reasons for the others."""
    tf, lim = solver.tf, solver.limits
    ts0 = solver.start_guess(regen_sol)
    c0 = regen_sol["h"] if regen_sol["h"] > 0.0 else 0.25 * tf  # the regen arc: a = 0 at its centre
    tc0 = regen_sol["cruise"] if regen_sol["cruise"] > 0 else 0.05 * tf
    unlimited = math.isinf(lim.jerk) and math.isinf(lim.acceleration)
    prefixes = [("arc", (ts0, c0), (tf, tf))]
    if math.isfinite(lim.jerk):
        if regen_sol["structure"].startswith("B"):
            ta_b, tp_b = regen_sol["pieces"][:2]
            prefixes.append(("braked", (ta_b + tp_b, regen_sol["h"]), (tf, tf)))
        else:
            a_s = solver.start(ts0)[1][0]
            prefixes.append(("braked", (ts0, solver.braked_c(a_s, 0.1 * solver.t1)), (tf, tf)))
    if math.isfinite(lim.velocity):
        prefixes.append(("cruise", (_cruise_start(solver, ts0), tc0), (tf, tf)))
    out, why = [], []
    direct = {name: () for name, _, _ in prefixes}
    fracs = (0.0, 0.1, 0.2, 0.05, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, -0.05)
    if not unlimited:
        v_ds, tj, tp, ta = double_s_phases(lim, solver.D, tf)
        # the fast start of the double-S: its ramp and plateau, then an arc that brings the
        # acceleration down at ~ jlim, or a few times the arc's own rate lambda a* (slower,
        # and the arc's cosh part would turn it back up: the other end of the family from
        # the regenerative arc, a short arc and a long coast)
        a_pk = min(lim.jerk * tj, lim.acceleration) if tj > 0.0 else lim.acceleration
        rates = sorted({min(0.99 * lim.jerk, f * solver.lam * a_pk) for f in (1.5, 3.0)}
                       | {0.99 * lim.jerk} - {math.inf})
        direct = {"arc": [((ta,), (tj + tp, a_pk / r)) for r in rates if r > 0.0],
                  "braked": [((ta,), (tj + tp, solver.braked_c(a_pk, 0.5 * tj)))],
                  "cruise": [((ta,), (tj + tp, max(tf - 2.0 * ta, 0.0)))]}
        if math.isfinite(lim.jerk) or math.isfinite(lim.acceleration):
            out += _ramp_members(solver, [(tj + tp, ta)] + _ramp_no_coast_guess(solver, tj + tp))
            out += _ramp_cruise_member(solver)
            if math.isfinite(lim.velocity):
                ta_v = accel_phase_time(lim.velocity, lim.acceleration, lim.jerk)
                tv = max(tf - 2.0 * ta_v, 0.0)  # the cruise, shortened to leave room for a coast
                out += _ramp_members(solver, [(f * tv, ta_v) for f in (0.9, 0.75, 0.5, 0.25)], to_vlim=True)
    if solver.C < 0.0:  # gravity does the work (a hoist lowering); with or without limits
        a_c = min(-solver.C / solver.I, lim.acceleration)  # the free fall's, or alim (`_rise`)
        if unlimited:  # no double-S: its speed and acceleration time from the mean speed
            v_ds, tj, tp, ta = 1.5 * solver.D / tf, 0.0, 0.0, 0.1 * tf
        out += _rise_members(solver, [(f * v_ds / a_c, ta) for f in (1.0, 0.5, 0.1)])
        v0 = max(-solver.C / (solver.I * solver.mu2), 1e-9 * v_ds)  # the short's holding speed

        def rise_guesses(T2):  # coast to ~ the double-S speed, a cruise over most of tf
            return [(f * v_ds / a_c, (1.0 - f * v_ds / a_c / tf) * 0.8 * tf, -2.0 * v0 / T2 ** 2)
                    for f in (1.0, 0.5)]
        out += _rise_short_member(solver, rise_guesses)
        ride = min(1.0 / solver.mu2, 0.05 * tf)  # a few time constants of the short

        def no_cruise_guesses(T2):  # the rise over a third to half of tf, then the stop
            return [(f * tf, ride, -2.0 * v0 / T2 ** 2) for f in (0.4, 0.3, 0.2)]
        out += _rise_short_member(solver, no_cruise_guesses, "no cruise")

        def at_vlim_guesses(T2):  # a cruise at vlim over most of what is left
            return [(f * tf, ride, -2.0 * v0 / T2 ** 2) for f in (0.6, 0.4, 0.2)]
        out += _rise_short_member(solver, at_vlim_guesses, "at vlim")
        if math.isfinite(lim.velocity) and not unlimited:
            t_stop = accel_phase_time(lim.velocity, lim.acceleration, lim.jerk)  # from vlim
            from_vlim = [(f * tf, t_stop) for f in (0.1, 0.05, 0.2)]  # T_b: the quickest stop
            out += _driven_rise_members(solver, [(tj + tp, f * ta) for f in (1.0, 0.5)] + from_vlim)
            out += _driven_arc_rise_member(solver, from_vlim, [f * tf for f in (0.1, 0.05, 0.2, 0.3)])
    arc_j0 = None  # the arc's start jerk in the best "arc" member
    for name, guess, scales in prefixes:
        if (name == "braked" and not regen_sol["structure"].startswith("B") and arc_j0 is not None
                and abs(arc_j0) < BRAKED_ENTRY_JERK * lim.jerk):
            continue
        if name == "cruise" and out and regen_sol["cruise"] <= 0.0:
            v_peak = max(_peak_velocity(solver, arcs) for _, arcs, _ in out)
            if v_peak < (1.0 - CRUISE_MARGIN) * lim.velocity:
                continue
        best = None
        if not unlimited:  # without both limits the paper's braking piece is undefined
            fam = Family(solver, name, "brake", scales)
            try:
                e, arcs, x, T_b = fam.minimise(guess, [(f * tf,) for f in fracs], direct=direct[name])
                out.append((e, arcs, f"{name}/brake"))
                best = (x, max(tf - T_b - _coast_start(arcs), 0.0), T_b)  # its coast length
                if name == "arc":
                    a_s = solver.start(x[0])[1][0]
                    lc = solver.lam * x[1]
                    arc_j0 = -a_s / x[1] * (lc / math.tanh(lc) if lc > 0.0 else 1.0)
                if math.isfinite(lim.jerk) and _braking_cost(solver, arcs) < SHORT_GAIN_MIN * e:
                    continue  # braking is (almost) free already: the short family cannot gain
            except _Infeasible as exc:
                why.append(str(exc))
                if name == "braked":
                    continue  # no braked entry fits: nor does it before the short (never seen to)
        fam = Family(solver, name, "short", tuple(scales) + (tf,))
        # the short arc decays at mu2: its length is a few 1/mu2 (or the old fractions of tf)
        s2s = sorted({min(c / solver.mu2, 0.1 * tf) for c in (0.5, 1.0, 2.0)} | {0.0, 0.02 * tf, 0.05 * tf})
        if best:
            cold, sig0 = [tuple(best[0]) + (0.5 * best[2],)], best[1]
        else:
            # no braking member to start from: the second arc over 0.02 tf, or, when no
            # member fits from that, over the shorted motor's time constant (without jerk
            # and acceleration limits the stop is that quick: test_dissip's "cruise, long
            # coast, instant stop, vlim alone")
            cold, sig0 = [tuple(guess) + (T2,) for T2 in (0.02 * tf, min(0.02 * tf, 1.0 / solver.mu2))], 0.3 * tf
        s2_short = min(0.5 / solver.mu2, 0.02 * tf)
        starts = [(sig0, s2) for s2 in s2s] + [(f * tf, s2_short) for f in fracs]
        for g in dict.fromkeys(cold):
            try:
                e, arcs, _, _ = fam.minimise(g, starts, by_braking_time=False)
                out.append((e, arcs, f"{name}/short"))
                break
            except _Infeasible as exc:
                why.append(str(exc))
    if not out and not unlimited:
        # no anchor fitted at any coast length: on a long move with lambda tf >> 1 the braking
        # piece after a coast of a given length can take far too much speed, and no member is
        # near the cold guess; one of a given braking time is (test_dissip's "long arc anchored by
        # its braking time": the arc over the whole move, a coast over 0.5 % of it and
        # T_b = 5e-4 tf; it was a fallback, 0.47 % above the referee).  Tried only here, as it
        # costs up to 3 cold solves per family.
        for name, guess, scales in prefixes:
            fam = Family(solver, name, "brake", scales)
            try:
                e, arcs, _, _ = fam.minimise(guess, [], direct=[((f * tf,), guess) for f in RESCUE_T_B])
                out.append((e, arcs, f"{name}/brake"))
            except _Infeasible as exc:
                why.append(str(exc))
    if not out or min(e for e, _, _ in out) >= e_baseline:
        # nothing beats the regenerative profile: its negative power is small (or none of
        # the structures above fits); its second half after a coast is the candidate left
        for name, guess, scales in prefixes:
            if name == "braked":
                continue
            fam = Family(solver, name, "arc2", tuple(scales) + (tf,))
            try:
                e, arcs, _, _ = fam.minimise(tuple(guess) + (max(0.5 * tf - ts0, 0.05 * tf),),
                                             [(f * tf,) for f in fracs])
                out.append((e, arcs, f"{name}/arc2"))
            except _Infeasible as exc:
                why.append(str(exc))
    return out, why


def _descend(cost, x0, e0, lo, hi, scale):
    """The line search of `_descend_plane`: Eq. 48 along one line x in [lo, hi], from a
    member x0 that fits (energy e0): downhill from x0 by continuation, in steps of
    DESCENT_STEP scale that double while the energy falls (up to DESCENT_STEP_MAX scale) and
    halve where no member fits, until the energy rises again -- then scipy's bounded scalar
    minimiser inside that bracket (xatol LENGTH_XTOL scale) -- or until the step is below
    LENGTH_XTOL scale: the family ends there (or at lo, hi), and its cheapest member is the
    last one that fits.

    A family is often narrow (a few 1e-3 tf) and its optimum at its end, where the members
    past it are costly failures: a bounded minimiser on all of [lo, hi] probes far outside
    it, each probe a failed continuation.  Here every member is solved from its neighbour
    a short step away.  (As the search over the one free length of the "brake" families it
    lost members on other branches, docs/method.md: those keep the bounded minimiser.)
    cost(x) is inf where no member fits.  Returns the cheapest (x, energy) seen, or None when
    no member within DESCENT_STEP scale of x0 follows from it (the search is then the caller's)."""
    tol, seen = LENGTH_XTOL * scale, {x0: e0}

    def f(x):
        if x not in seen:
            seen[x] = cost(x)
        return seen[x]

    def clip(x):
        return min(max(x, lo), hi)

    def first_member(d):  # the first member that fits on side d, at most DESCENT_STEP scale away
        step = DESCENT_STEP * scale
        while step >= tol:
            x = clip(x0 + d * step)
            if x == x0:
                break
            if math.isfinite(f(x)):
                return x, step
            step *= 0.5
        return x0, 0.0  # the bound or the family's end is within tol of x0

    (xp, hp), (xm, hm) = first_member(1.0), first_member(-1.0)
    if xp == xm == x0:
        return None  # no neighbour follows from x0 (or it is at a bound, and none inside)
    if f(xp) >= e0 and f(xm) >= e0:  # uphill (or the end) on both sides: the minimum is between
        a, b = xm, xp
    else:
        d, x, step = (1.0, xp, hp) if f(xp) < f(xm) else (-1.0, xm, hm)
        a, ex = x0, f(x)  # a: the member before x
        while True:
            step = min(2.0 * step, DESCENT_STEP_MAX * scale)
            while True:
                y = clip(x + d * step)
                if y == x or math.isfinite(f(y)) or step < tol:
                    break
                step *= 0.5
            if y == x or not math.isfinite(f(y)):
                return x, ex  # at the bound, or the family's end: x is its cheapest member
            if f(y) >= ex:
                break
            a, x, ex = x, y, f(y)
        a, b = (a, y) if d > 0 else (y, a)
    if b - a <= tol:
        return min(seen.items(), key=lambda kv: kv[1])
    x_best = min(seen, key=seen.get)
    big = 10.0 * e0 + 1e-300  # no member: dearer than any, and more so away from the best one

    def penalised(x):
        e = f(x)
        return e if math.isfinite(e) else big * (1.0 + abs(x - x_best) / scale)

    minimize_scalar(penalised, bounds=(a, b), method="bounded", options={"xatol": tol})
    return min(seen.items(), key=lambda kv: kv[1])


def _descend_plane(cost, p0, e0, bounds, scale):
    """Eq. 48 on two free lengths p = (x, y) in the box `bounds`, from a member p0 that
    fits: Powell's cycle -- a line search along each length, then one along the cycle's
    net move -- with `_descend` as the line search, until a cycle gains less than
    PLANE_FTOL (relative).  scipy's Powell searches each line over the whole box, where
    most probes are past the family's end (failed continuations, over half its cost);
    `_descend` walks from the current member.  The cheapest (p, energy), or None when
    no member follows from p0 along either length.  (p, energy, blocked): blocked when in
    the last cycle no member followed along one of the lengths -- a corner of the family,
    where a line along a length cannot leave it (the caller's search takes over)."""
    p, e = tuple(p0), e0
    for cycle in range(PLANE_CYCLES):
        p_start, e_start, blocked = p, e, False
        for d in ((1.0, 0.0), (0.0, 1.0)):
            found = _descend_line(cost, p, e, d, bounds, scale)
            if found is None and cycle == 0 and d[1] == 1.0 and p == tuple(p0):
                return None
            blocked |= found is None
            if found is not None and found[1] < e:
                p, e = found
        move = (p[0] - p_start[0], p[1] - p_start[1])
        norm = math.hypot(*move)
        if norm > 0.0:
            found = _descend_line(cost, p, e, (move[0] / norm, move[1] / norm), bounds, scale)
            if found is not None and found[1] < e:
                p, e = found
        if not e_start - e > PLANE_FTOL * abs(e_start):
            break
    return p, e, blocked


def _descend_line(cost, p, e, d, bounds, scale):
    """`_descend` from p along the unit direction d, inside the box: (point, energy) or None."""
    lo, hi = -math.inf, math.inf
    for pi, di, (bl, bh) in zip(p, d, bounds):
        if di != 0.0:
            t1, t2 = (bl - pi) / di, (bh - pi) / di
            lo, hi = max(lo, min(t1, t2)), min(hi, max(t1, t2))
    found = _descend(lambda t: cost((p[0] + t * d[0], p[1] + t * d[1])), 0.0, e, min(lo, 0.0), max(hi, 0.0), scale)
    if found is None:
        return None
    t, e_t = found
    return (p[0] + t * d[0], p[1] + t * d[1]), e_t


# `_descend_plane`: at most this many cycles, stopping when one gains less than PLANE_FTOL
# (relative; scipy Powell's ftol, as before).
PLANE_CYCLES = 20
PLANE_FTOL = 1e-8

# `_descend`'s first step and its largest, relative to the length's scale (tf).
DESCENT_STEP = 1e-3
DESCENT_STEP_MAX = 0.1


def _free_length_member(s: DissipSolver, build_at, guesses_at, anchors, lo, hi, scale, family,
                        unknown_scale=None):
    """A member outside the families with one free length x: for each x, the unknowns by
    `_solve_unknowns` on build_at(x) (continuation: from the nearest solved x first, then
    guesses_at(x); each unknown scaled by unknown_scale(guess), tf by default), and x by
    Eq. 48: the bounded scalar minimiser over (lo, hi) (xatol LENGTH_XTOL scale) from the
    first of `anchors` that fits; infeasible lengths cost ten times the anchor's energy,
    growing with the distance to it.  [(energy, arcs, family)] of the best seen, or []."""
    solved, best = {}, []
    unknown_scale = unknown_scale or (lambda g: (s.tf,) * len(g))

    def cost(x):
        x = float(x)
        build = build_at(x)
        near = sorted(solved, key=lambda q: abs(q - x))[:1]
        for g in [solved[q] for q in near] + list(guesses_at(x)):
            found = _solve_unknowns(s, build, g, unknown_scale(g))
            if found is not None:
                solved[x] = found[1]
                e = s.energy(found[0])
                if math.isfinite(e) and (not best or e < best[0][0]):
                    best[:] = [(e, found[0], family)]
                return e
        return math.inf

    for anchor in anchors:
        e = cost(anchor)
        if math.isfinite(e):
            break
    else:
        return []
    big = 10.0 * e + 1e-300
    minimize_scalar(lambda x: (lambda e: e if math.isfinite(e) else big * (1.0 + abs(x - anchor) / scale))(cost(x)),
                    bounds=(lo, hi), method="bounded", options={"xatol": LENGTH_XTOL * scale})
    return best


def _solve_unknowns(s: DissipSolver, build, guess, scale):
    """hybr on the end conditions of a member outside the families: build(z, arcs) ->
    (residuals (v, p[, t]) at tf, shortest piece), from `guess`, each unknown scaled by
    `scale`.  (arcs, z) when the residuals meet 1e-10 of (D/tf, D, tf) and the member keeps
    its limits, else None."""
    tf = s.tf
    res_scale = (s.D / tf, s.D, tf)

    def F(w):
        try:
            res, _ = build([float(wi) * sc for wi, sc in zip(w, scale)], None)
        except (_Infeasible,) + _NUMERIC:
            return [INFEASIBLE_RESIDUAL] * len(w)
        return [r / rs for r, rs in zip(res, res_scale)]

    w, _ = _hybr(F, [g / sc for g, sc in zip(guess, scale)], ROOT_MAXFEV)
    if w is None:
        return None
    z = [float(wi) * sc for wi, sc in zip(w, scale)]
    arcs = []
    try:
        _, dmin = build(z, arcs)
        if dmin < -1e-12 * tf or not s.peak_ok(arcs):
            return None
    except (_Infeasible,) + _NUMERIC:
        return None
    return arcs, z


def _isolated_member(s: DissipSolver, build, guesses, family: str):
    """A member with no free length: build(z, arcs) -> (residuals (v, p), shortest piece)
    for its two unknowns z (times); the first guess from which hybr meets the end
    conditions and the limits gives it.  [(energy, arcs, family)] or []."""
    for g in guesses:
        found = _solve_unknowns(s, build, g, (s.tf, s.tf))
        if found is None:
            continue
        e = s.energy(found[0])
        if math.isfinite(e):
            return [(e, found[0], family)]
    return []


def _down_to_zero_torque(s: DissipSolver, segs, v, a):
    """After the constant-jerk pieces `segs` (ending at v, a with positive torque): -jlim until
    the torque I (a - jlim t) + F (v + a t - jlim t^2/2) + C is zero (a quadratic in t), or,
    without a jerk limit, a step onto the coast's acceleration -(F v + C)/I; where that would
    be below -alim, down to -alim and held there until the torque is zero.  Returns
    (pieces, p, v, a) at zero torque."""
    jl, al = s.jlim, s.alim
    if s.torque(v, a) <= 0.0:
        raise _Infeasible("the ramp never reaches zero torque")
    if math.isinf(jl):  # the step onto the coast
        p, v, _ = chain_end(segs)
        if -(s.F * v + s.C) / s.I >= -al:
            return segs, p, v, -(s.F * v + s.C) / s.I
        down, a_hold = [], -al  # the step to -alim, held below
    else:
        roots = [r for r in real_quadratic_roots(-0.5 * s.F * jl, s.F * a - s.I * jl, s.torque(v, a)) if r >= 0.0]
        if not roots:
            raise _Infeasible("the ramp never reaches zero torque")
        if a - jl * min(roots) >= -al:
            segs = segs + [("jerk_down", min(roots), -jl, None)]
            return (segs,) + chain_end(segs)
        down, a_hold = [("jerk_down", (a + al) / jl, -jl, None)], None
    # the coast would brake harder than alim (friction: -(F v + C)/I < -alim): hold -alim, the
    # torque -I alim + F v + C falling with v, until it is zero at v_c = (I alim - C)/F, where
    # the coast starts at -alim (test_dissip's "-alim held until the coast brakes within alim":
    # alim, a step to -alim, the hold, the coast)
    _, v, _ = chain_end(segs + down)
    if s.F <= 0.0 or s.torque(v, -al) <= 0.0:
        raise _Infeasible("the ramp never reaches zero torque within alim")
    segs = segs + down + [("decel", (v - (s.I * al - s.C) / s.F) / al, 0.0, a_hold)]
    return (segs,) + chain_end(segs)


def _ramp_cruise_member(solver: DissipSolver):
    """"ramp-cruise/brake" below vlim, its cruise speed V the free length: the double-S's
    acceleration to V, a cruise tc, -jlim to zero torque, the coast and the braking piece over
    T_b; unknowns (tc, T_b) for each V, and V by the bounded scalar minimiser over
    (D/tf, min(vlim, 3 D/tf)).  Tried only on axes stiff against their jerk ramps,
    lambda alim/jlim > STIFF_CORNERS: the optimal arc (width 1/lambda) cannot turn the
    ramps' corners, so it is a cruise in all but name, and the coast must be reached on a
    ramp (test_dissip's "free cruise speed, a ramp to the coast", lambda tf = 946: the
    "braked/brake" member, with no coast, was 1.8 % above the referee)."""
    s, tf, jl = solver, solver.tf, solver.jlim
    if math.isinf(jl) or math.isinf(s.alim) or s.lam * s.t1 <= STIFF_CORNERS:
        return []
    v_lo, v_hi = s.D / tf, min(s.vlim, 3.0 * s.D / tf)

    def guesses(V):  # the double-S's cruise at V, part of it left to the coast
        t_a = accel_phase_time(V, s.alim, jl)
        room = max(tf - 2.0 * t_a, 0.0)
        return [(0.95 * room, 0.5 * t_a), (0.85 * room, 0.5 * t_a), (0.7 * room, t_a)]

    v_ds = double_s_phases(s.limits, s.D, tf)[0]  # the coast needs a faster cruise than that
    return _free_length_member(s, lambda V: _accel_cruise_build(s, V), guesses,
                               [V for V in (f * v_ds for f in (1.05, 1.02, 1.1, 1.2)) if v_lo < V < v_hi],
                               v_lo, v_hi, v_hi, "ramp-cruise/brake")


# "ramp-cruise/brake" with a free cruise speed is tried when lambda alim/jlim exceeds this:
# the optimal arc's boundary layer is then this many times shorter than a jerk ramp.
STIFF_CORNERS = 5.0


def _ramp_coast_brake(s: DissipSolver, segs, v, a, T_b, arcs):
    """After the constant-jerk pieces `segs` (ending at v, a): -jlim to zero torque, the coast
    up to tf - T_b, and the braking piece over T_b.  Returns (residuals at tf, shortest piece)."""
    segs, p, v, a = _down_to_zero_torque(s, segs, v, a)
    t = sum(d for _, d, _, _ in segs)
    sigma = s.tf - T_b - t
    if sigma < 0.0:
        raise _Infeasible("no room for the coast")
    if arcs is not None:
        arcs += chain_arcs(segs)
        arcs.append(arc_from_start("coast", t, sigma, s.mu, p, v, a, -s.mu * a))
    p, v, a, _ = _decay_after(s.mu, p, v, a, sigma)
    res, durs = s.suffix_brake(t + sigma, p, v, a, None, (), 0.0, arcs)
    return res, min([d for _, d, _, _ in segs] + durs)


def _accel_cruise_build(s: DissipSolver, V):
    """build(z, arcs) of "ramp-cruise/brake", z = (tc, T_b): the double-S's acceleration to V,
    a cruise tc, then `_ramp_coast_brake`."""
    tj, tp = accel_ramps(V, s.alim, s.jlim)
    if math.isinf(s.jlim):  # steps of the acceleration (no zero-length ramps: 0 x inf jerk)
        accel, cruise_a = [("accel", tp, 0.0, s.alim)], 0.0
    else:
        accel = [("jerk_up", tj, s.jlim, None), ("accel", tp, 0.0, None), ("jerk_down", tj, -s.jlim, None)]
        cruise_a = None

    def build(z, arcs):
        tc, T_b = z
        if tc < 0.0:
            raise _Infeasible("negative cruise")
        segs = accel + [("cruise", tc, 0.0, cruise_a)]
        _, v, a = chain_end(segs)
        return _ramp_coast_brake(s, segs, v, a, T_b, arcs)

    return build


def _ramp_no_coast_guess(s: DissipSolver, ts):
    """A second guess (t*, T_b) of "ramp/brake": the double-S's start, the -jlim ramp down to
    zero torque, and the braking piece over 0.95 of the time left (a short coast: with none
    the guess sits on the edge where the coast's length turns negative).  The double-S's
    own T_b, its deceleration phase, is far off where friction brings the torque to zero
    well below a = 0 (test_dissip's "ramp to zero torque well below a = 0", lambda tf = 11:
    T_b = 0.385 tf, not 0.495 tf; the
    planner's "braked/brake" member was 0.47 % above the referee).  [] when it does not apply."""
    try:
        segs, (a, v, _) = s.start(ts)
        segs, _, _, _ = _down_to_zero_torque(s, segs, v, a)
    except _Infeasible:
        return []
    T_b = 0.95 * (s.tf - sum(d for _, d, _, _ in segs))
    return [(ts, T_b)] if T_b > 0.0 else []


def _ramp_members(solver: DissipSolver, guesses, to_vlim=False):
    """The braked entry with no optimal arc: start(t*), then -jlim until the torque is zero,
    the coast, and the braking piece over T_b (the double-S with a coast in its middle).
    No free length: the two end conditions fix (t*, T_b).  Near t_min on fast axes the
    referee takes it (the arc of the braked entry shrinks to nothing).  The -jlim ramp's
    torque I (a - jlim t) + F (v + a t - jlim t^2/2) + C is a quadratic in t.

    to_vlim: the double-S's acceleration to vlim, a cruise tc, then the same -jlim ramp to
    zero torque, coast and braking; unknowns (tc, T_b) (near t_min with the velocity limit).

    Without a jerk limit the ramp is a step onto the coast's acceleration -(F v + C)/I: the
    limit of the arc family as the arc's jerk grows without bound.  The referee takes it
    where the arc would only add copper loss, e.g. a weak-gravity hoist lowering with an
    acceleration limit, where the coast gains speed for free (test_dissip's "step onto the
    coast, no jerk limit")."""
    s, jl = solver, solver.jlim

    def build_start(z, arcs):
        ts, T_b = z
        segs, (a, v, _) = s.start(ts)
        return _ramp_coast_brake(s, segs, v, a, T_b, arcs)

    build = _accel_cruise_build(s, s.vlim) if to_vlim else build_start
    name = "step" if math.isinf(jl) else "ramp"
    return _isolated_member(s, build, guesses, f"{name}-cruise/brake" if to_vlim else f"{name}/brake")


def _rise(s: DissipSolver, sigma, arcs):
    """The start of a hoist lowering (C' < 0): +jlim (a step without a jerk limit) until the
    torque is zero, the coast (free fall) for sigma, then -jlim (a step) down to a = 0.
    When the free fall is faster than alim (-C'/I > alim) the motor holds a = alim instead,
    braking the fall (generating once fast enough): +jlim to alim, alim for sigma, -jlim.
    Returns (pieces, t, p, v) at the end, before the cruise."""
    jl = s.jlim
    if sigma < 0.0:
        raise _Infeasible("negative coast")
    a_c = -s.C / s.I  # the coast's acceleration at rest
    if a_c >= s.alim:
        rise = ([("jerk_up", s.t1, jl, None), ("accel", sigma, 0.0, None)] if math.isfinite(jl)
                else [("accel", sigma, 0.0, s.alim)])
        p, v, a = chain_end(rise)
        if arcs is not None:
            arcs += chain_arcs(rise)
        down, t, p, v = _fall_and_level(s, sum(d for _, d, _, _ in rise), p, v, a, 0.0, arcs)
        return [d for _, d, _, _ in rise + down], t, p, v
    if math.isfinite(jl):
        roots = [r for r in real_quadratic_roots(0.5 * s.F * jl, s.I * jl, s.C) if r > 0.0]
        if not roots:
            raise _Infeasible("the rise never reaches zero torque")
        rise = [("jerk_up", min(roots), jl, None)]
    else:
        rise = [("accel", 0.0, 0.0, a_c)]
    p, v, a = chain_end(rise)
    if arcs is not None:
        arcs += chain_arcs(rise)
    down, t, p, v = _fall_and_level(s, sum(d for _, d, _, _ in rise), p, v, a, sigma, arcs)
    return [d for _, d, _, _ in rise + down], t, p, v


def _fall_and_level(s: DissipSolver, t, p, v, a, sigma, arcs):
    """The coast (the free fall of a hoist lowering) for sigma from (t, p, v, a), then -jlim
    (a step without a jerk limit) down to a = 0.  Returns (pieces, t, p, v) at the end."""
    jl = s.jlim
    if arcs is not None and sigma > 0.0:
        arcs.append(arc_from_start("coast", t, sigma, s.mu, p, v, a, -s.mu * a))
    p, v, a, _ = _decay_after(s.mu, p, v, a, sigma)
    t += sigma
    down = [("jerk_down", a / jl, -jl, None)] if math.isfinite(jl) else [("cruise", 0.0, 0.0, 0.0)]
    if arcs is not None:
        arcs += chain_arcs(down, t, p, v, a)
    p, v, _ = chain_end(down, p, v, a)
    return down, t + sum(d for _, d, _, _ in down), p, v


def _cruise_then_brake(s: DissipSolver, t, p, v, T_b, arcs):
    """A cruise at v from t (generating, on a hoist lowering) up to tf - T_b, then the braking
    piece over T_b.  Returns (residuals at tf, [cruise] + braking pieces)."""
    tc = s.tf - T_b - t
    if tc < 0.0:
        raise _Infeasible("no room for the cruise")
    cruise = [("cruise", tc, 0.0, 0.0)]
    if arcs is not None:
        arcs += chain_arcs(cruise, t, p, v)
    p, v, a = chain_end(cruise, p, v)
    res, durs = s.suffix_brake(s.tf - T_b, p, v, a, None, (), 0.0, arcs)
    return res, [tc] + durs


def _rise_members(solver: DissipSolver, guesses):
    """Gravity doing the work (C' = C - 2G < 0 in the move frame: a hoist lowering its load).

    Power is free where the motor generates, tau <= 0 and v + (Ra/kt^2) tau >= 0; at rest
    tau = C' < 0 costs (Ra/kt^2) C'^2 (plugging).  The start (`_rise`): +jlim until the torque
    is zero (free fall, P = 0: I jlim t + F jlim t^2/2 + C' = 0), the coast (zero torque: the
    load accelerates), -jlim down to a = 0, then a cruise (tau = F v + C' < 0: generating, free
    once fast enough), and the braking piece over T_b, the quickest stop (the plugging near rest
    is the cost left).  Unknowns (coast sigma, T_b); the cruise takes the rest of tf."""
    s = solver

    def build(z, arcs):
        sigma, T_b = z
        if T_b < 0.0:
            raise _Infeasible("negative braking")
        durs, t, p, v = _rise(s, sigma, arcs)
        res, durs2 = _cruise_then_brake(s, t, p, v, T_b, arcs)
        return res, min(durs + durs2)

    return _isolated_member(s, build, guesses, "rise/brake")


def _fall_to_vlim_then_brake(s: DissipSolver, t, p, v, a, T_b, arcs):
    """From zero torque at (t, p, v, a > 0): the free fall (coast) until the -jlim ramp down
    to a = 0 ends at vlim (its length by brentq), the generating cruise at vlim, and the
    braking piece over T_b.  Returns (residuals at tf, pieces)."""
    tf, jl, vl = s.tf, s.jlim, s.vlim
    if a <= 0.0:
        raise _Infeasible("the free fall does not gain speed")

    def short_of_vlim(sigma):  # the speed at the end of the ramp down, minus vlim
        _, v1, a1, _ = _decay_after(s.mu, p, v, a, sigma)
        return v1 + (0.5 * a1 * a1 / jl if math.isfinite(jl) else 0.0) - vl

    room = tf - T_b - t
    if room <= 0.0 or short_of_vlim(0.0) > 0.0 or short_of_vlim(room) < 0.0:
        raise _Infeasible("the free fall does not reach vlim in time")
    sigma = brentq(short_of_vlim, 0.0, room, xtol=1e-15 * tf, rtol=8.9e-16)
    down, t, p, v = _fall_and_level(s, t, p, v, a, sigma, arcs)
    res, durs = _cruise_then_brake(s, t, p, v, T_b, arcs)
    return res, [d for _, d, _, _ in down] + [sigma] + durs


def _driven_rise_members(solver: DissipSolver, guesses):
    """A hoist lowering whose free fall is too slow (C' < 0, -C'/I small against the speed
    the move needs), with the velocity limit: the motor drives first, start(t*) [+jlim,
    alim], then -jlim to zero torque, the free fall (coast) until the -jlim ramp down to
    a = 0 ends at vlim, the generating cruise at vlim, and the braking piece over T_b.
    Unknowns (t*, T_b); the coast length follows from reaching vlim (brentq).  The referee's
    optimum on test_dissip's "driven start, free fall to vlim", where the regenerative fallback
    was 3.6 times its energy."""
    s = solver

    def build(z, arcs):
        ts, T_b = z
        if T_b < 0.0:
            raise _Infeasible("negative braking")
        segs, (a, v, _) = s.start(ts)
        segs, p, v, a = _down_to_zero_torque(s, segs, v, a)
        if arcs is not None:
            arcs += chain_arcs(segs)
        res, durs = _fall_to_vlim_then_brake(s, sum(d for _, d, _, _ in segs), p, v, a, T_b, arcs)
        return res, min([d for _, d, _, _ in segs] + durs)

    return _isolated_member(s, build, guesses, "driven-rise/brake")


def _driven_arc_rise_member(solver: DissipSolver, guesses, c_starts):
    """`_driven_rise_members` with an optimal arc instead of the -jlim ramp down to zero
    torque: start(t*), the arc whose acceleration would reach zero c after its start (as in
    prefix "arc"), cut at the switch (zero torque, a > 0 on a hoist lowering), the free fall
    to vlim, the cruise and the brake.  Unknowns (t*, T_b) for each c; c, the free length,
    by the bounded scalar minimiser from the first of `c_starts` that fits.  The referee's
    optimum on test_dissip's "driven start, an arc down to the free fall" (the regenerative
    fallback was 5.3 % above it)."""
    s, tf = solver, solver.tf
    if math.isinf(s.vlim):
        return []

    def build(z, c, arcs):
        ts, T_b = z
        if T_b < 0.0:
            raise _Infeasible("negative braking")
        segs, t0, centre = s.arc_centre(ts, c)
        if arcs is not None:
            arcs += chain_arcs(segs)
        t, p, v, a, durs = s.arc_to_switch(arcs, t0, centre, -c, ("sigma", 0.0), tf - t0)
        res, durs2 = _fall_to_vlim_then_brake(s, t, p, v, a, T_b, arcs)
        return res, min([d for _, d, _, _ in segs] + durs + durs2)

    return _free_length_member(s, lambda c: (lambda z, arcs: build(z, c, arcs)), lambda c: guesses,
                               c_starts, 0.0, tf, tf, "driven-arc-rise/brake")


def _rise_short_member(solver: DissipSolver, guesses, mode="cruise"):
    """The hoist lowering's stop on the zero-voltage bound (not in the paper): after the rise
    and the generating cruise (`_rise_members`), braking is free down to the short-circuit
    bound (the `suffix_short` entry), and riding it is free too.  With C' < 0 the shorted
    motor holds the load at v0 = -C'/(I mu2) (a_short(v0) = 0), so the bound leads to v0,
    where only the last stop plugs: an optimal arc (jerk j2, T2: the costate is not fixed by
    an earlier arc here, so j2 is an unknown) and the +jlim ramp to rest.

    mode "cruise": the short is ridden for SHORT_RIDE / mu2 (v within e^-SHORT_RIDE of v0
    relative to its entry: the rest of the ride costs nothing either way, the cruise absorbs
    the time).  Unknowns (coast sigma, cruise tc, j2) from (v, p, t) at tf.  Without it
    random_problem(100) plugs all through the quickest stop.

    When nothing absorbs the time, the ride's length sigma2 is an unknown instead, and the
    stop leaves the bound before v0: mode "no cruise" (tc = 0: the level-off runs straight
    into the braking, unknowns (sigma, sigma2, j2); test_dissip's "free fall faster than alim,
    no cruise") and mode "at vlim" (the rise ends at vlim, which fixes sigma; unknowns
    (tc, sigma2, j2); test_dissip's "rise to vlim, no jerk limit").  In every mode the free
    length T2 is chosen by the bounded scalar minimiser."""
    s, tf = solver, solver.tf
    ride = min(SHORT_RIDE / s.mu2, 0.2 * tf)
    if mode == "at vlim":
        if math.isinf(s.vlim):
            return []
        over = lambda sig: _rise(s, sig, None)[3] - s.vlim  # noqa: E731
        try:
            if over(0.0) >= 0.0 or over(tf) <= 0.0:
                return []
            sigma_v = brentq(over, 0.0, tf, xtol=1e-15 * tf, rtol=8.9e-16)
        except (_Infeasible,) + _NUMERIC:
            return []

    def build(z, T2, arcs):
        if mode == "cruise":
            (sigma, tc, j2), sigma2 = z, ride
        elif mode == "no cruise":
            (sigma, sigma2, j2), tc = z, 0.0
        else:
            (tc, sigma2, j2), sigma = z, sigma_v
        if tc < 0.0 or sigma2 < 0.0:
            raise _Infeasible("negative cruise or ride")
        durs, t, p, v = _rise(s, sigma, arcs)
        segs = [("cruise", tc, 0.0, 0.0)]
        if arcs is not None:
            arcs += chain_arcs(segs, t, p, v)
        p, v, a = chain_end(segs, p, v)
        res, durs2 = s.suffix_short(t + tc, p, v, a, (None, j2), (T2,), sigma2, arcs)
        return res, min(durs + [tc, sigma2] + durs2)

    # the last stop takes at least v0/alim (+ the ramp): anchors just above that come last
    t_stop = -s.C / (s.I * s.mu2) / s.alim + s.t1
    tries = [0.01 * tf, 0.003 * tf, 0.03 * tf, 0.1 * tf] + [f * t_stop for f in (1.02, 1.1, 1.3)
                                                            if 0.0 < f * t_stop < 0.5 * tf]
    return _free_length_member(s, lambda T2: (lambda z, arcs: build(z, T2, arcs)), guesses, tries, 0.0, 0.5 * tf,
                               tf, "rise/short" if mode == "cruise" else f"rise/short ({mode})",
                               lambda g: (tf, tf, max(abs(g[2]), 1e-300)))


# The zero-voltage ride of "rise/short", in time constants 1/mu2 of the shorted motor.
SHORT_RIDE = 30.0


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
        return _from_regen(regen, "no negative power: the regenerative optimum", fallback=False)
    solver = DissipSolver(motor.in_move_frame(move.direction), limits, D, move.duration)
    candidates, why = _families(solver, regen.info["solution"], regen.energy(False))
    if not candidates:
        # A known gap of the method as built: no family covers this move.
        return _fallback(regen, "no structure fits: " + "; ".join(dict.fromkeys(why)))[0]  # each reason once
    # the cheapest member; among members equal to rounding (a longer zero-voltage ride in
    # place of a cruise costs the same) the one with the fewest arcs
    e_min = min(c[0] for c in candidates)
    _, best_arcs, family = min((c for c in candidates if c[0] <= e_min + TIE_REL * abs(e_min)),
                               key=lambda c: len(c[1]))
    arcs = [a for a in best_arcs if a.duration > 0.0]
    last = arcs[-1]
    if last.t1 != move.duration:  # the time condition holds to the root tolerance: snap the end
        arcs[-1] = arc_from_start(last.kind, last.t0, move.duration - last.t0, last.k, *last.start_state())
    arcs = to_world(arcs, move)
    traj = Trajectory(arcs, motor, limits, move, "dissipative", _case(arcs, limits.velocity), tm,
                      switch_times=switch_times(arcs))
    traj.info["family"] = family
    traj = finish(traj)
    fallback, e_fallback = _fallback(regen, "the best member costs more")
    # never worse than the feasible baselines (the regenerative profile, the double-S), to
    # TIE_REL: a member that degenerates to the double-S is kept, not flagged as a fallback
    return fallback if e_fallback < traj.energy(False) * (1 - TIE_REL) else traj


# Members whose energies differ by less than this (relative) are the same optimum.
TIE_REL = 1e-9

FALLBACK_MARK = "fallback to the "  # in the case of a fallback, before what it returns


def _fallback(regen: Trajectory, why: str):
    """The cheaper (without regeneration) of the regenerative optimum and the double-S,
    returned by the dissipative planner and flagged as such; (trajectory, energy).

    It is feasible and never a wrong profile, but not the dissipative optimum: the
    case says '(fallback to the regenerative profile: ...)' or '(fallback to the
    double-S: ...)' and info['fallback'] is True.
    """
    best = _from_regen(regen, f"{FALLBACK_MARK}regenerative profile: {why}", fallback=True)
    e_best = best.energy(False)
    if math.isfinite(regen.limits.jerk) or math.isfinite(regen.limits.acceleration):
        ds = plan_double_s(regen.motor, regen.limits, regen.move)
        e_ds = ds.energy(False)
        if e_ds < e_best:
            best, e_best = _from_regen(ds, f"{FALLBACK_MARK}double-S: {why}", fallback=True), e_ds
    return best, e_best


def _from_regen(regen: Trajectory, note: str, fallback: bool) -> Trajectory:
    """A baseline profile (the regenerative optimum, the double-S) as the dissipative
    planner's result, its case annotated."""
    traj = Trajectory(list(regen.arcs), regen.motor, regen.limits, regen.move, "dissipative",
                      f"{regen.case} ({note})", regen.tmin, switch_times=list(regen.switch_times))
    if fallback:
        traj.info["fallback"] = True
    return finish(traj)


def _case(arcs, vlim=math.inf) -> str:
    kinds = [a.kind for a in arcs]
    parts = ["coast" if "coast" in kinds else "no coast"]
    if any(a.kind == "cruise" and abs(a.v) >= a_lim for a in arcs for a_lim in [vlim * (1 - 1e-9)]):
        parts.append("velocity")
    if "short" in kinds:
        parts.append("zero-voltage braking, second arc")
    return "dissipative: " + ", ".join(parts)
