"""The dissipative planner (paper section 4): minimum of the integral of max(P, 0).

Negative power is burnt in a brake resistor, so braking is free while the motor generates.
`plan_dissipative` solves every structure that can apply (the prefix x suffix families of
`families`, the ramp members of `ramps`, the hoist members of `hoist`) and returns the
cheapest feasible member; when the regenerative optimum has no negative power it is returned
as it is, and when nothing fits or beats a baseline, the cheaper of the regenerative profile
and the double-S, flagged.  The structures, their derivations, unknowns and free lengths, and
when each is tried or skipped: docs/method.md, "The dissipative structure families"."""
from __future__ import annotations

import math

from ...axis.limits import Limits, Move
from ...axis.model import Motor
from ...motion.arcs import BRAKING_KINDS, ArcKind, arc_from_start
from ...motion.profile import check_rate, finish, hold_trajectory, require_feasible, to_world
from ...motion.tmin import accel_phase_time
from ...motion.trajectory import PlanMeta, Trajectory, arcs_peaks, poly_positive_energy, switch_times
from ..baselines import double_s_phases
from ..fallback import NO_NEGATIVE_POWER, as_dissipative, settle
from ..regenerative import plan_regenerative
from .families import Family, cruise_start
from .hoist import driven_arc_rise_member, driven_rise_members, rise_members, rise_short_member
from .pieces import Candidate, DissipSolver, Infeasible
from .ramps import ramp_cruise_member, ramp_members, ramp_no_coast_guess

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
# when the best "arc" member's arc starts with a jerk this close to jlim (or none fits): the
# braked entry takes over where the arc's start jerk would pass jlim, and skipping it
# elsewhere saves its solves; the margin below 1 was set with the braked prefix, not tuned.
BRAKED_ENTRY_JERK = 0.9

# The cruise families are solved only when the cheapest member so far comes this close to
# vlim (or the regenerative optimum cruises): an optimum further inside is not held by the
# limit, and the skip saves the cruise families' solves (the ramps to vlim ride there by
# construction, and say nothing about it unless they are the cheapest); set with the skip
# rule, not tuned.
CRUISE_MARGIN = 1e-3

# The coast lengths (fractions of tf), in this order, from which a family's search looks for
# its anchor, the first member that fits (the cruise families take every one that fits):
# outwards from the regenerative arc cut at its switch (0), and -0.05, the arc left before it.
# Each start that fails costs a cold solve; the order puts the likely anchors first.
ANCHOR_COASTS = (0.0, 0.1, 0.2, 0.05, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, -0.05)

# The braking times (fractions of tf) of the anchors tried when no family anchors at any
# coast length (`_candidates`): each costs up to three cold solves per family, so they are
# tried only then; three decades found the arc member of a 15 s move with lambda tf = 20
# (within 1e-8 of the referee, where the fallback was 0.47 % above it).
RESCUE_T_B = (1e-3, 1e-2, 0.1)

# Members whose energies differ by less than this (relative) are the same optimum: far above
# the energies' rounding, so that a member that degenerates to the double-S ties it and is
# kept rather than flagged as a fallback.
TIE_REL = 1e-9


def _peak_velocity(arcs) -> float:
    """The highest speed over a member's arcs."""
    return arcs_peaks(arcs)["velocity"]


def _braking_cost(solver: DissipSolver, arcs) -> float:
    """max(P, 0) spent in the final braking piece (the jerk pieces after the last arc/coast;
    by kind: with F = 0 the coast is polynomial too)."""
    tail = []
    for arc in reversed(arcs):
        if arc.kind not in (ArcKind.JERK_DOWN, ArcKind.DECEL, ArcKind.JERK_UP):
            break
        tail.append(arc)
    return sum(poly_positive_energy(solver.motor, a.v, a.a, a.j, 0.5 * a.duration) for a in tail)


def _coast_start(arcs) -> float:
    """Where the coast begins (the end of the last optimal arc before it), or where braking does."""
    t = 0.0
    for arc in arcs:
        if arc.kind in BRAKING_KINDS:
            return arc.t0
        t = arc.t1
    return t


def _candidates(solver: DissipSolver, regen_sol, e_baseline=math.inf):
    """Every applicable structure, solved: [Candidate] and the reasons for the families that
    did not fit.  The members outside the families come first, then the families; the rescue
    anchors and the "arc2" families only where nothing else serves.
    (The order is the tie-break of `plan_dissipative`'s choice among equal energies.)"""
    lim = solver.limits
    ts0 = solver.start_guess(regen_sol)
    prefixes = _prefixes(solver, regen_sol, ts0)
    unlimited = math.isinf(lim.jerk) and math.isinf(lim.acceleration)
    double_s = None if unlimited else double_s_phases(lim, solver.D, solver.tf)
    direct = _fast_start_anchors(solver, double_s) if double_s else {name: () for name, _, _ in prefixes}
    out, why = [], []
    if double_s:
        out += _ramp_candidates(solver, double_s)
    if solver.C < 0.0:  # gravity does the work (a hoist lowering); with or without limits
        out += _hoist_candidates(solver, double_s)
    _family_candidates(solver, regen_sol, prefixes, direct, not unlimited, out, why)
    if not out and not unlimited:
        _rescue_candidates(solver, prefixes, out, why)
    if not out or min(c.energy for c in out) >= e_baseline:
        _arc2_candidates(solver, prefixes, ts0, out, why)
    return out, why


def _prefixes(solver: DissipSolver, regen_sol, ts0):
    """The applicable prefixes [(name, first guess of its unknowns, their scales)], guessed
    from the regenerative optimum."""
    tf, lim = solver.tf, solver.limits
    c0 = regen_sol.h if regen_sol.h > 0.0 else 0.25 * tf  # the regen arc: a = 0 at its centre
    tc0 = regen_sol.cruise if regen_sol.cruise > 0 else 0.05 * tf
    prefixes = [("arc", (ts0, c0), (tf, tf))]
    if math.isfinite(lim.jerk):
        if regen_sol.braked:
            ta_b, tp_b = regen_sol.pieces[:2]
            prefixes.append(("braked", (ta_b + tp_b, regen_sol.h), (tf, tf)))
        else:
            a_s = solver.start(ts0)[1][0]
            prefixes.append(("braked", (ts0, solver.braked_c(a_s, 0.1 * solver.t1)), (tf, tf)))
    if math.isfinite(lim.velocity):
        prefixes.append(("cruise", (cruise_start(solver, ts0), tc0), (tf, tf)))
    return prefixes


def _fast_start_anchors(solver: DissipSolver, double_s):
    """Each prefix's anchors solved directly in T_b, {name: [(T_b params, guess)]}: the fast
    start of the double-S (its phases `double_s`), its ramp and plateau, then an arc that brings
    the acceleration down at ~ jlim, or a few times the arc's own rate lambda a* (slower, and
    the arc's cosh part would turn it back up: the other end of the family from the
    regenerative arc, a short arc and a long coast)."""
    tf, lim = solver.tf, solver.limits
    _, tj, tp, ta = double_s
    a_pk = min(lim.jerk * tj, lim.acceleration) if tj > 0.0 else lim.acceleration
    rates = sorted({min(0.99 * lim.jerk, f * solver.lam * a_pk) for f in (1.5, 3.0)}
                   | {0.99 * lim.jerk} - {math.inf})
    return {"arc": [((ta,), (tj + tp, a_pk / r)) for r in rates if r > 0.0],
            "braked": [((ta,), (tj + tp, solver.braked_c(a_pk, 0.5 * tj)))],
            "cruise": [((ta,), (tj + tp, max(tf - 2.0 * ta, 0.0)))]}


def _ramp_candidates(solver: DissipSolver, double_s):
    """The ramp members (`ramps`), guessed from the double-S's phases `double_s`."""
    tf, lim = solver.tf, solver.limits
    _, tj, tp, ta = double_s
    out = ramp_members(solver, [(tj + tp, ta)] + ramp_no_coast_guess(solver, tj + tp))
    out += ramp_cruise_member(solver)
    if math.isfinite(lim.velocity):
        ta_v = accel_phase_time(lim.velocity, lim.acceleration, lim.jerk)
        tv = max(tf - 2.0 * ta_v, 0.0)  # the cruise, shortened to leave room for a coast
        out += ramp_members(solver, [(f * tv, ta_v) for f in (0.9, 0.75, 0.5, 0.25)], to_vlim=True)
    return out


def _hoist_candidates(solver: DissipSolver, double_s):
    """The members when gravity does the work (`hoist`), guessed from the double-S's phases
    `double_s` (None without jerk and acceleration limits: from the mean speed instead)."""
    tf, lim = solver.tf, solver.limits
    a_c = min(-solver.C / solver.I, lim.acceleration)  # the free fall's, or alim (`hoist._rise`)
    if double_s is None:  # no double-S: its speed and acceleration time from the mean speed
        v_ds, tj, tp, ta = 1.5 * solver.D / tf, 0.0, 0.0, 0.1 * tf
    else:
        v_ds, tj, tp, ta = double_s
    out = rise_members(solver, [(f * v_ds / a_c, ta) for f in (1.0, 0.5, 0.1)])
    v0 = max(-solver.C / (solver.I * solver.mu2), 1e-9 * v_ds)  # the short's holding speed

    def rise_guesses(T2):  # coast to ~ the double-S speed, a cruise over most of tf
        return [(f * v_ds / a_c, (1.0 - f * v_ds / a_c / tf) * 0.8 * tf, -2.0 * v0 / T2 ** 2)
                for f in (1.0, 0.5)]
    out += rise_short_member(solver, rise_guesses)
    ride = min(1.0 / solver.mu2, 0.05 * tf)  # a few time constants of the short

    def no_cruise_guesses(T2):  # the rise over a third to half of tf, then the stop
        return [(f * tf, ride, -2.0 * v0 / T2 ** 2) for f in (0.4, 0.3, 0.2)]
    out += rise_short_member(solver, no_cruise_guesses, "no cruise")

    def at_vlim_guesses(T2):  # a cruise at vlim over most of what is left
        return [(f * tf, ride, -2.0 * v0 / T2 ** 2) for f in (0.6, 0.4, 0.2)]
    out += rise_short_member(solver, at_vlim_guesses, "at vlim")
    if math.isfinite(lim.velocity) and double_s is not None:
        t_stop = accel_phase_time(lim.velocity, lim.acceleration, lim.jerk)  # from vlim
        from_vlim = [(f * tf, t_stop) for f in (0.1, 0.05, 0.2)]  # T_b: the quickest stop
        out += driven_rise_members(solver, [(tj + tp, f * ta) for f in (1.0, 0.5)] + from_vlim)
        out += driven_arc_rise_member(solver, from_vlim, [f * tf for f in (0.1, 0.05, 0.2, 0.3)])
    return out


def _family_candidates(solver: DissipSolver, regen_sol, prefixes, direct, braking_piece, out, why):
    """The prefix x suffix families, each prefix with the "brake" suffix (when the braking
    piece is defined: `braking_piece`) and then the "short" suffix, unless a skip rule says it
    cannot matter; appended to `out` (read by the cruise skip rule too), the reasons of the
    failures to `why`."""
    tf, lim = solver.tf, solver.limits
    arc_j0 = None  # the arc's start jerk in the best "arc" member
    for name, guess, scales in prefixes:
        if (name == "braked" and not regen_sol.braked and arc_j0 is not None
                and abs(arc_j0) < BRAKED_ENTRY_JERK * lim.jerk):
            continue
        if name == "cruise" and out and regen_sol.cruise <= 0.0:
            cheapest = min(out, key=lambda c: c.energy)  # the cheapest so far (the first of equals)
            if _peak_velocity(cheapest.arcs) < (1.0 - CRUISE_MARGIN) * lim.velocity:
                continue
        best = None
        if braking_piece:  # without both limits the paper's braking piece is undefined
            fam = Family(solver, name, "brake", scales)
            try:
                e, arcs, x, T_b = fam.minimise(guess, [(f * tf,) for f in ANCHOR_COASTS], direct=direct[name])
                out.append(Candidate(e, arcs, f"{name}/brake"))
                best = (x, max(tf - T_b - _coast_start(arcs), 0.0), T_b)  # its coast length
                if name == "arc":
                    a_s = solver.start(x[0])[1][0]
                    lc = solver.lam * x[1]
                    arc_j0 = -a_s / x[1] * (lc / math.tanh(lc) if lc > 0.0 else 1.0)
                if math.isfinite(lim.jerk) and _braking_cost(solver, arcs) < SHORT_GAIN_MIN * e:
                    continue  # braking is (almost) free already: the short family cannot gain
            except Infeasible as exc:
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
        starts = [(sig0, s2) for s2 in s2s] + [(f * tf, s2_short) for f in ANCHOR_COASTS]
        for g in dict.fromkeys(cold):
            try:
                e, arcs, _, _ = fam.minimise(g, starts, by_braking_time=False)
                out.append(Candidate(e, arcs, f"{name}/short"))
                break
            except Infeasible as exc:
                why.append(str(exc))


def _rescue_candidates(solver: DissipSolver, prefixes, out, why):
    """The "brake" families from anchors of a given braking time (`RESCUE_T_B`), when no member
    fitted at all: on a long move with lambda tf >> 1 the braking piece after a coast of a given
    length can take far too much speed, and no member is near the cold guess; one of a given
    braking time is (test_dissip's "long arc anchored by its braking time": the arc over the
    whole move, a coast over 0.5 % of it and T_b = 5e-4 tf; it was a fallback, 0.47 % above the
    referee).  Tried only there, as it costs up to 3 cold solves per family."""
    for name, guess, scales in prefixes:
        fam = Family(solver, name, "brake", scales)
        try:
            e, arcs, _, _ = fam.minimise(guess, [], direct=[((f * solver.tf,), guess) for f in RESCUE_T_B])
            out.append(Candidate(e, arcs, f"{name}/brake"))
        except Infeasible as exc:
            why.append(str(exc))


def _arc2_candidates(solver: DissipSolver, prefixes, ts0, out, why):
    """The "arc2" families (the "arc" and "cruise" prefixes), when nothing beats the
    regenerative profile: its negative power is small (or none of the structures fits), and its
    second half after a coast is the candidate left."""
    tf = solver.tf
    for name, guess, scales in prefixes:
        if name == "braked":
            continue
        fam = Family(solver, name, "arc2", tuple(scales) + (tf,))
        try:
            e, arcs, _, _ = fam.minimise(tuple(guess) + (max(0.5 * tf - ts0, 0.05 * tf),),
                                         [(f * tf,) for f in ANCHOR_COASTS])
            out.append(Candidate(e, arcs, f"{name}/arc2"))
        except Infeasible as exc:
            why.append(str(exc))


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
        return as_dissipative(regen, None, NO_NEGATIVE_POWER)
    solver = DissipSolver(motor.in_move_frame(move.direction), limits, D, move.duration)
    candidates, why = _candidates(solver, regen.meta.solution, regen.energy(False))
    if not candidates:
        # A known gap of the method as built: no family covers this move (the fallback policy).
        return settle("dissipative", None, regen, "no structure fits: " + "; ".join(dict.fromkeys(why)))
    # the cheapest member; among members equal to rounding (a longer zero-voltage ride in
    # place of a cruise costs the same) the one with the fewest arcs
    e_min = min(c.energy for c in candidates)
    _, best_arcs, family = min((c for c in candidates if c.energy <= e_min + TIE_REL * abs(e_min)),
                               key=lambda c: len(c.arcs))
    arcs = [a for a in best_arcs if a.duration > 0.0]
    last = arcs[-1]
    if last.t1 != move.duration:  # the time condition holds to the root tolerance: snap the end
        arcs[-1] = arc_from_start(last.kind, last.t0, move.duration - last.t0, last.k, *last.start_state())
    arcs = to_world(arcs, move)
    traj = Trajectory(arcs, motor, limits, move, "dissipative", _case(arcs, limits.velocity), tm,
                      switch_times=switch_times(arcs), meta=PlanMeta(family=family))
    # never worse than the feasible baselines (the regenerative profile, the double-S): the
    # fallback policy
    return settle("dissipative", finish(traj), regen)


def _case(arcs, vlim=math.inf) -> str:
    kinds = [a.kind for a in arcs]
    parts = ["coast" if ArcKind.COAST in kinds else "no coast"]
    if any(a.kind == ArcKind.CRUISE and abs(a.v) >= a_lim for a in arcs for a_lim in [vlim * (1 - 1e-9)]):
        parts.append("velocity")
    if ArcKind.SHORT in kinds:
        parts.append("zero-voltage braking, second arc")
    return "dissipative: " + ", ".join(parts)
