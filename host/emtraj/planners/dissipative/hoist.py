"""Members for moves in which gravity does the work (C' < 0 in the move frame: a hoist
lowering its load): "rise/brake", "driven-rise/brake", "driven-arc-rise/brake" and
"rise/short" (with a cruise, with none, at vlim).  docs/method.md ("The dissipative
structure families")."""
from __future__ import annotations

import math

from scipy.optimize import brentq

from ...motion.arcs import ArcKind, arc_from_start, decay_state, real_quadratic_roots
from ...motion.profile import Segment, chain_arcs, chain_end
from .members import free_length_member, isolated_member
from .pieces import NUMERIC_ERRORS, DissipSolver, Infeasible, down_to_zero_torque

# The zero-voltage ride of "rise/short", in time constants 1/mu2 of the shorted motor: long
# enough that the speed is within e^-30 of the holding speed (the rest of the ride costs
# nothing, the cruise absorbs the time); on a random hoist a ride of 5/mu2 was 44 % dearer,
# 10/mu2 0.25 %.
SHORT_RIDE = 30.0


def _rise(s: DissipSolver, sigma, arcs):
    """The start of a hoist lowering (C' < 0): +jlim (a step without a jerk limit) until the
    torque is zero, the coast (free fall) for sigma, then -jlim (a step) down to a = 0.
    When the free fall is faster than alim (-C'/I > alim) the motor holds a = alim instead,
    braking the fall (generating once fast enough): +jlim to alim, alim for sigma, -jlim.
    Returns (pieces, t, p, v) at the end, before the cruise."""
    jl = s.jlim
    if sigma < 0.0:
        raise Infeasible("negative coast")
    a_c = -s.C / s.I  # the coast's acceleration at rest
    if a_c >= s.alim:
        rise = ([Segment(ArcKind.JERK_UP, s.t1, jl), Segment(ArcKind.ACCEL, sigma, 0.0)] if math.isfinite(jl)
                else [Segment(ArcKind.ACCEL, sigma, 0.0, s.alim)])
        p, v, a = chain_end(rise)
        if arcs is not None:
            arcs += chain_arcs(rise)
        down, t, p, v = _fall_and_level(s, sum(seg.duration for seg in rise), p, v, a, 0.0, arcs)
        return [seg.duration for seg in rise + down], t, p, v
    if math.isfinite(jl):
        roots = [r for r in real_quadratic_roots(0.5 * s.F * jl, s.I * jl, s.C) if r > 0.0]
        if not roots:
            raise Infeasible("the rise never reaches zero torque")
        rise = [Segment(ArcKind.JERK_UP, min(roots), jl)]
    else:
        rise = [Segment(ArcKind.ACCEL, 0.0, 0.0, a_c)]
    p, v, a = chain_end(rise)
    if arcs is not None:
        arcs += chain_arcs(rise)
    down, t, p, v = _fall_and_level(s, sum(seg.duration for seg in rise), p, v, a, sigma, arcs)
    return [seg.duration for seg in rise + down], t, p, v


def _fall_and_level(s: DissipSolver, t, p, v, a, sigma, arcs):
    """The coast (the free fall of a hoist lowering) for sigma from (t, p, v, a), then -jlim
    (a step without a jerk limit) down to a = 0.  Returns (pieces, t, p, v) at the end."""
    jl = s.jlim
    if arcs is not None and sigma > 0.0:
        arcs.append(arc_from_start(ArcKind.COAST, t, sigma, s.mu, p, v, a, -s.mu * a))
    p, v, a, _ = decay_state(s.mu, p, v, a, sigma)
    t += sigma
    down = ([Segment(ArcKind.JERK_DOWN, a / jl, -jl)] if math.isfinite(jl)
            else [Segment(ArcKind.CRUISE, 0.0, 0.0, 0.0)])
    if arcs is not None:
        arcs += chain_arcs(down, t, p, v, a)
    p, v, _ = chain_end(down, p, v, a)
    return down, t + sum(seg.duration for seg in down), p, v


def _cruise_then_brake(s: DissipSolver, t, p, v, T_b, arcs):
    """A cruise at v from t (generating, on a hoist lowering) up to tf - T_b, then the braking
    piece over T_b.  Returns (residuals at tf, [cruise] + braking pieces)."""
    tc = s.tf - T_b - t
    if tc < 0.0:
        raise Infeasible("no room for the cruise")
    cruise = [Segment(ArcKind.CRUISE, tc, 0.0, 0.0)]
    if arcs is not None:
        arcs += chain_arcs(cruise, t, p, v)
    p, v, a = chain_end(cruise, p, v)
    res, durs = s.suffix_brake(s.tf - T_b, p, v, a, None, (), 0.0, arcs)
    return res, [tc] + durs


def rise_members(solver: DissipSolver, guesses):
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
            raise Infeasible("negative braking")
        durs, t, p, v = _rise(s, sigma, arcs)
        res, durs2 = _cruise_then_brake(s, t, p, v, T_b, arcs)
        return res, min(durs + durs2)

    return isolated_member(s, build, guesses, "rise/brake")


def _fall_to_vlim_then_brake(s: DissipSolver, t, p, v, a, T_b, arcs):
    """From zero torque at (t, p, v, a > 0): the free fall (coast) until the -jlim ramp down
    to a = 0 ends at vlim (its length by brentq), the generating cruise at vlim, and the
    braking piece over T_b.  Returns (residuals at tf, pieces)."""
    tf, jl, vl = s.tf, s.jlim, s.vlim
    if a <= 0.0:
        raise Infeasible("the free fall does not gain speed")

    def short_of_vlim(sigma):  # the speed at the end of the ramp down, minus vlim
        _, v1, a1, _ = decay_state(s.mu, p, v, a, sigma)
        return v1 + (0.5 * a1 * a1 / jl if math.isfinite(jl) else 0.0) - vl

    room = tf - T_b - t
    if room <= 0.0 or short_of_vlim(0.0) > 0.0 or short_of_vlim(room) < 0.0:
        raise Infeasible("the free fall does not reach vlim in time")
    sigma = brentq(short_of_vlim, 0.0, room, xtol=1e-15 * tf, rtol=8.9e-16)
    down, t, p, v = _fall_and_level(s, t, p, v, a, sigma, arcs)
    res, durs = _cruise_then_brake(s, t, p, v, T_b, arcs)
    return res, [seg.duration for seg in down] + [sigma] + durs


def driven_rise_members(solver: DissipSolver, guesses):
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
            raise Infeasible("negative braking")
        segs, (a, v, _) = s.start(ts)
        segs, p, v, a = down_to_zero_torque(s, segs, v, a)
        if arcs is not None:
            arcs += chain_arcs(segs)
        res, durs = _fall_to_vlim_then_brake(s, sum(seg.duration for seg in segs), p, v, a, T_b, arcs)
        return res, min([seg.duration for seg in segs] + durs)

    return isolated_member(s, build, guesses, "driven-rise/brake")


def driven_arc_rise_member(solver: DissipSolver, guesses, c_starts):
    """`driven_rise_members` with an optimal arc instead of the -jlim ramp down to zero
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
            raise Infeasible("negative braking")
        segs, t0, centre = s.arc_centre(ts, c)
        if arcs is not None:
            arcs += chain_arcs(segs)
        t, p, v, a, durs = s.arc_to_switch(arcs, t0, centre, -c, ("sigma", 0.0), tf - t0)
        res, durs2 = _fall_to_vlim_then_brake(s, t, p, v, a, T_b, arcs)
        return res, min([seg.duration for seg in segs] + durs + durs2)

    return free_length_member(s, lambda c: (lambda z, arcs: build(z, c, arcs)), lambda c: guesses,
                               c_starts, 0.0, tf, tf, "driven-arc-rise/brake")


def rise_short_member(solver: DissipSolver, guesses, mode="cruise"):
    """The hoist lowering's stop on the zero-voltage bound (not in the paper): after the rise
    and the generating cruise (`rise_members`), braking is free down to the short-circuit
    bound (the `DissipSolver.suffix_short` entry), and riding it is free too.  With C' < 0 the shorted
    motor holds the load at v0 = -C'/(I mu2) (a_short(v0) = 0), so the bound leads to v0,
    where only the last stop plugs: an optimal arc (jerk j2, T2: the costate is not fixed by
    an earlier arc here, so j2 is an unknown) and the +jlim ramp to rest.

    mode "cruise": the short is ridden for SHORT_RIDE / mu2 (v within e^-SHORT_RIDE of v0
    relative to its entry: the rest of the ride costs nothing either way, the cruise absorbs
    the time).  Unknowns (coast sigma, cruise tc, j2) from (v, p, t) at tf.  Without it a
    random hoist problem plugs all through the quickest stop.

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
        except (Infeasible,) + NUMERIC_ERRORS:
            return []

    def build(z, T2, arcs):
        if mode == "cruise":
            (sigma, tc, j2), sigma2 = z, ride
        elif mode == "no cruise":
            (sigma, sigma2, j2), tc = z, 0.0
        else:
            (tc, sigma2, j2), sigma = z, sigma_v
        if tc < 0.0 or sigma2 < 0.0:
            raise Infeasible("negative cruise or ride")
        durs, t, p, v = _rise(s, sigma, arcs)
        segs = [Segment(ArcKind.CRUISE, tc, 0.0, 0.0)]
        if arcs is not None:
            arcs += chain_arcs(segs, t, p, v)
        p, v, a = chain_end(segs, p, v)
        res, durs2 = s.suffix_short(t + tc, p, v, a, (None, j2), (T2,), sigma2, arcs)
        return res, min(durs + [tc, sigma2] + durs2)

    # the last stop takes at least v0/alim (+ the ramp): anchors just above that come last
    t_stop = -s.C / (s.I * s.mu2) / s.alim + s.t1
    tries = [0.01 * tf, 0.003 * tf, 0.03 * tf, 0.1 * tf] + [f * t_stop for f in (1.02, 1.1, 1.3)
                                                            if 0.0 < f * t_stop < 0.5 * tf]
    return free_length_member(s, lambda T2: (lambda z, arcs: build(z, T2, arcs)), guesses, tries, 0.0, 0.5 * tf,
                               tf, "rise/short" if mode == "cruise" else f"rise/short ({mode})",
                               lambda g: (tf, tf, max(abs(g[2]), 1e-300)))
