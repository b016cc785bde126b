"""The structure families, prefix x suffix, and Eq. 48 over their free lengths.

`PREFIXES` and `SUFFIXES` name the builders of `pieces.DissipSolver` each family is made of;
`Family` solves a member for given free lengths (the end conditions by `search.hybr`, each
member seeding its neighbours) and minimises the exact energy over them.  The table of the
families, their unknowns and when each is tried is in docs/method.md ("The dissipative
structure families")."""
from __future__ import annotations

import math

import numpy as np
from scipy.optimize import brentq, minimize, minimize_scalar

from typing import NamedTuple

from .pieces import NUMERIC_ERRORS, DissipSolver, Infeasible
from .search import (INFEASIBLE_RESIDUAL, LENGTH_XTOL, PLANE_FTOL, ROOT_MAXFEV, ROOT_MAXFEV_WARM,
                     descend_plane, hybr, penalty_scale, predict, with_penalty)

# The longest zero-voltage ride searched, in time constants 1/mu2 of the shorted motor: the
# speed on it has decayed by e^-40 (or reached zero, when C > 0) long before; searching up to
# tf instead cost 10 % more evaluations for the same energies.
SHORT_RIDE_MAX = 40.0

# When the arc cannot level off at vlim from the regenerative start, the cruise family's
# first guess starts it at this many times lambda (vlim - v*), the least start acceleration
# from which it can (`cruise_start`): a margin above 1 so that the guess's neighbours level
# off too; 1.25 took a vlim-alone bench problem from 5.6 % above the referee to 0.001 %.
CRUISE_ENTRY = 1.25

# The continuation halves the gap to the nearest solved member up to this many times when
# neither it nor the cold guess seeds a member: each halving can cost a failed solve, and with
# no halving past the solved members 18 of the bench and random problems came out dearer.
HALVINGS = 3

# scipy's Powell, the two-length search's fallback (cut off or cornered): its evaluation budget,
# a cap against a search that wanders (set with the first two-length search, not tuned).
POWELL_MAXFEV = 400

# The builders each family is made of, by name (the family "prefix/suffix"): a prefix maps
# (solver, (t*, c or tc), length, arcs) to (t, p, v, a, costate, durations) at the start of
# the suffix; a suffix maps (solver, t, p, v, a, costate, its unknowns, sigma2, arcs) to
# (residuals at tf, durations).
PREFIXES = {"arc": DissipSolver.prefix_arc, "braked": DissipSolver.prefix_braked,
            "cruise": DissipSolver.prefix_cruise}
SUFFIXES = {"brake": DissipSolver.suffix_brake, "short": DissipSolver.suffix_short,
            "arc2": DissipSolver.suffix_arc2}


class Member(NamedTuple):
    """A solved member of a family."""

    energy: float  # J: the integral of max(P, 0)
    arcs: list  # its arcs (move frame)
    unknowns: list  # s: what the end conditions fixed, (t*, c or tc[, T2])
    braking_time: float  # s: T_b, from the start of the suffix to tf


class Family:
    """One structure (prefix x suffix) and its minimisation over the free lengths."""

    def __init__(self, solver: DissipSolver, prefix: str, suffix: str, scales):
        self.s, self.prefix, self.suffix = solver, prefix, suffix
        self.scales = scales  # of the unknowns, for the root finder
        self.members = {}  # (by_sigma, params) -> Member
        self.by_sigma = False  # the first free length: the coast sigma, or T_b = tf - t_brake
        self._prefix, self._suffix = PREFIXES[prefix], SUFFIXES[suffix]

    def build(self, x, params, want_arcs=True):
        s = self.s
        first, sigma2 = params if len(params) == 2 else (params[0], 0.0)
        length = ("sigma", first) if self.by_sigma else ("brake", s.tf - first)
        arcs = [] if want_arcs else None
        t, p, v, a, ref, durs = self._prefix(s, x[:2], length, arcs)
        res, durs2 = self._suffix(s, t, p, v, a, ref, x[2:], sigma2, arcs)
        self.last_T_b = s.tf - t
        return arcs, res, min(durs + durs2)

    def solve_member(self, params, guess, maxfev=None):
        s, tf = self.s, self.s.tf
        res_scale = [s.D / tf, s.D, tf]
        if (self.prefix == "cruise" and self.suffix == "brake" and not self.by_sigma
                and s.brakes_past_rest(params[0])):
            raise Infeasible("the braking piece stops a start at vlim before tf")

        def F(z):
            x = [float(zi) * sc for zi, sc in zip(z, self.scales)]
            try:
                _, res, _ = self.build(x, params, False)
            except (Infeasible,) + NUMERIC_ERRORS:
                return [INFEASIBLE_RESIDUAL] * len(z)
            return [r / rs for r, rs in zip(res, res_scale)]

        z, message = hybr(F, [g / sc for g, sc in zip(guess, self.scales)], maxfev or ROOT_MAXFEV)
        if z is None:
            raise Infeasible(message)
        x = [float(zi) * sc for zi, sc in zip(z, self.scales)]
        try:
            arcs, _, dmin = self.build(x, params)
        except NUMERIC_ERRORS as exc:
            raise Infeasible(str(exc)) from None
        if dmin < -1e-12 * tf:
            raise Infeasible("negative piece duration")
        return arcs, x

    def cost_function(self, cold_guess, solved=None, thorough=True):
        """Energy of the member at params (inf when none fits), by continuation: each
        solved member seeds its neighbours; when that fails the gap is halved (HALVINGS times)
        so that the root finder follows the family instead of jumping branches.  With
        thorough=False only the nearest solved member seeds it (for `search._descend`, whose steps
        are short: a failure there is the family's end, and costs one warm solve)."""
        solved = {} if solved is None else solved

        def solve(params, depth=0):
            near = [min(solved, key=lambda q: sum((a - b) ** 2 for a, b in zip(q, params)))] if solved else []
            # from the nearest solved member, then from the cold guess (a failure of both
            # means the member is past the family's end, or too far: halve the gap)
            guesses = [(predict(solved, near[0], params), ROOT_MAXFEV_WARM)] if near else []
            if not thorough:
                depth = 1 if near else 0  # no cold guess, no halving (below)
            # The cold guess before the first halving and after the last: from the gaps between
            # it rarely meets the family where the neighbour did not (13 times in 1,300 tries on
            # 30 test problems, a quarter of all evaluations), but where the continuation has run
            # out it can land on a cheaper branch (a random problem is 0.45 % dearer without it).
            # (past the solved members, the gap is halved before the cold guess is tried)
            deferred = cost.past and depth == 0 and near
            cold = [(cold_guess, ROOT_MAXFEV)] if depth in (0, HALVINGS) and not deferred else []
            for g, budget in guesses + cold:
                try:
                    arcs, x = self.solve_member(params, g, budget)
                except Infeasible:
                    continue
                solved[params] = x
                return arcs
            if near and depth < HALVINGS and thorough:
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
            except NUMERIC_ERRORS:
                return math.inf
            if not math.isfinite(e):
                return math.inf
            self.members[(self.by_sigma, params)] = Member(e, arcs, solved[params], self.last_T_b)
            return e

        cost.unsolved = False
        cost.past = False  # the length lies beyond every solved member (set by minimise's penalised)
        return cost

    def minimise(self, cold_guess, starts, by_braking_time=True, direct=()):
        """Eq. 48: bounded scalar minimisation over the braking time T_b (xatol 1e-6 tf:
        the energy is flat to second order at its minimum, so ~1e-12 relative), or
        Powell's cycle over the two lengths of "short" (`descend_plane`; scipy's Powell
        where that is cut off or cornered).

        The anchor, a first feasible member, is found with the coast length sigma as the
        free length: sigma = 0 is the regenerative arc cut at its switch, close to the cold
        guess (for the "cruise" prefix every start that fits is an anchor).  The search then
        runs over T_b, which covers the whole family (a fast arc with a long coast as well as
        a slow one), where sigma would leave it once the arc and the coast no longer fit in
        tf.  `direct` adds anchors solved in T_b directly, [(T_b params, guess)] (the fast
        start of the double-S: the other end of the family).  Infeasible members cost a
        penalty that grows with the distance to the anchor.  Returns the cheapest Member."""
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
                except Infeasible:
                    continue
                e = cost(params)
                if math.isfinite(e):
                    anchors.append((tuple(params), e, solved[tuple(params)]))
        if not anchors:
            raise Infeasible(f"no member of the {self.prefix}/{self.suffix} family fits")
        anchor = min(anchors, key=lambda a: a[1])
        big = penalty_scale(anchor[1])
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
                return with_penalty(math.inf, big, dist)  # past the family's end: no solve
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
            return with_penalty(e, big, dist)

        if len(anchor[0]) == 1:
            minimize_scalar(lambda s_: penalised([s_]), bounds=(0.0, tf), method="bounded",
                            options={"xatol": LENGTH_XTOL * tf})
        else:
            bounds = [(0.0, tf) if by_braking_time else (-0.5 * tf, tf),
                      (0.0, min(tf, max(SHORT_RIDE_MAX / self.s.mu2, anchor[0][1])))]
            walk = self.cost_function(cold_guess, solved, thorough=False)
            found = descend_plane(walk, anchor[0], anchor[1], bounds, tf)
            if found is None or found[2]:
                # cut off from the family, or in a corner of it: Powell (bounded line searches
                # along each length over the whole box, then conjugate directions), each
                # member by the thorough search (on an F = C = 0 bench problem the corner at
                # sigma2 = 0 is 1.7 % above the optimum, at sigma2 = 0.05 tf, which no member
                # along sigma2 leads to)
                minimize(penalised, list(anchor[0]), method="Powell", bounds=bounds,
                         options={"xtol": LENGTH_XTOL, "ftol": PLANE_FTOL, "maxfev": POWELL_MAXFEV})
        return min(self.members.values(), key=lambda m: m.energy)


def cruise_start(solver: DissipSolver, ts0: float) -> float:
    """The cruise family's first guess of t*: the regenerative one, ts0, or, when the arc
    cannot level off at vlim from it (a* <= lambda (vlim - v*)), the start with
    a* = CRUISE_ENTRY lambda (vlim - v*).

    The arc levels off at vlim only from a* > lambda (vlim - v*) (`DissipSolver.prefix_cruise`);
    from a start below that every member near the guess is infeasible, and the root finder
    cannot move (test_dissip's "cruise, long coast, instant stop, vlim alone": the regenerative
    arc's a* is 0.88 lambda vlim; "cruise from a jerk-limited start": 0.93).  a* and v* grow
    with t* (`DissipSolver.start`: the ramp, then alim; without a jerk limit ref exp(10 t*/tf)
    for t* < 0, then alim held for t*), so the margin is monotone: a root by brentq."""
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
