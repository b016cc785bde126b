"""Members whose entry to the coast is a jerk ramp (or, without a jerk limit, a step) instead
of an optimal arc: "ramp/brake", "ramp-cruise/brake" (at vlim, or at a free cruise speed on
stiff axes) and their "step" forms.  docs/method.md ("The dissipative structure families")."""
from __future__ import annotations

import math

from ...motion.arcs import ArcKind, arc_from_start, decay_state
from ...motion.profile import Segment, chain_arcs, chain_end
from ...motion.tmin import accel_phase_time
from ..baselines import accel_ramps, double_s_phases
from .members import free_length_member, isolated_member
from .pieces import DissipSolver, Infeasible, down_to_zero_torque

# "ramp-cruise/brake" with a free cruise speed is tried when lambda alim/jlim exceeds this:
# the optimal arc's boundary layer is then this many times shorter than a jerk ramp, and the
# member (a scalar search of member solves) is worth its time; at 5 it runs on 33 of the
# bench's 2,000 problems and changed only the one it was built for (1.8 % above the referee
# before, within 0.0001 % after).
STIFF_CORNERS = 5.0


def ramp_cruise_member(solver: DissipSolver):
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
    return free_length_member(s, lambda V: _accel_cruise_build(s, V), guesses,
                               [V for V in (f * v_ds for f in (1.05, 1.02, 1.1, 1.2)) if v_lo < V < v_hi],
                               v_lo, v_hi, v_hi, "ramp-cruise/brake")


def _ramp_coast_brake(s: DissipSolver, segs, v, a, T_b, arcs):
    """After the constant-jerk pieces `segs` (ending at v, a): -jlim to zero torque, the coast
    up to tf - T_b, and the braking piece over T_b.  Returns (residuals at tf, shortest piece)."""
    segs, p, v, a = down_to_zero_torque(s, segs, v, a)
    t = sum(seg.duration for seg in segs)
    sigma = s.tf - T_b - t
    if sigma < 0.0:
        raise Infeasible("no room for the coast")
    if arcs is not None:
        arcs += chain_arcs(segs)
        arcs.append(arc_from_start(ArcKind.COAST, t, sigma, s.mu, p, v, a, -s.mu * a))
    p, v, a, _ = decay_state(s.mu, p, v, a, sigma)
    res, durs = s.suffix_brake(t + sigma, p, v, a, None, (), 0.0, arcs)
    return res, min([seg.duration for seg in segs] + durs)


def _accel_cruise_build(s: DissipSolver, V):
    """build(z, arcs) of "ramp-cruise/brake", z = (tc, T_b): the double-S's acceleration to V,
    a cruise tc, then `_ramp_coast_brake`."""
    tj, tp = accel_ramps(V, s.alim, s.jlim)
    if math.isinf(s.jlim):  # steps of the acceleration (no zero-length ramps: 0 x inf jerk)
        accel, cruise_a = [Segment(ArcKind.ACCEL, tp, 0.0, s.alim)], 0.0
    else:
        accel = [Segment(ArcKind.JERK_UP, tj, s.jlim), Segment(ArcKind.ACCEL, tp, 0.0),
                 Segment(ArcKind.JERK_DOWN, tj, -s.jlim)]
        cruise_a = None

    def build(z, arcs):
        tc, T_b = z
        if tc < 0.0:
            raise Infeasible("negative cruise")
        segs = accel + [Segment(ArcKind.CRUISE, tc, 0.0, cruise_a)]
        _, v, a = chain_end(segs)
        return _ramp_coast_brake(s, segs, v, a, T_b, arcs)

    return build


def ramp_no_coast_guess(s: DissipSolver, ts):
    """A second guess (t*, T_b) of "ramp/brake": the double-S's start, the -jlim ramp down to
    zero torque, and the braking piece over 0.95 of the time left (a short coast: with none
    the guess sits on the edge where the coast's length turns negative).  The double-S's
    own T_b, its deceleration phase, is far off where friction brings the torque to zero
    well below a = 0 (test_dissip's "ramp to zero torque well below a = 0", lambda tf = 11:
    T_b = 0.385 tf, not 0.495 tf; the
    planner's "braked/brake" member was 0.47 % above the referee).  [] when it does not apply."""
    try:
        segs, (a, v, _) = s.start(ts)
        segs, _, _, _ = down_to_zero_torque(s, segs, v, a)
    except Infeasible:
        return []
    T_b = 0.95 * (s.tf - sum(seg.duration for seg in segs))
    return [(ts, T_b)] if T_b > 0.0 else []


def ramp_members(solver: DissipSolver, guesses, to_vlim=False):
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
    return isolated_member(s, build, guesses, f"{name}-cruise/brake" if to_vlim else f"{name}/brake")
