"""Numerics of the dissipative planner with no physics in them: the member solve (scipy's
hybr on scaled end conditions, with an early exit and a cache), the secant predictor of the
continuation, and the walking line and plane descents of Eq. 48's two-length search.

The planner's structures are in the sibling modules; docs/method.md ("The dissipative
structure families") says how these pieces are used."""
from __future__ import annotations

import math

import numpy as np
from scipy.optimize import minimize_scalar, root

# The member solve (hybr on the end conditions scaled by D/tf, D and tf).
# hybr's step tolerance: near double precision, so that its step test does not end a solve
# before the end conditions hold (ROOT_FTOL stops it first); set with the first planner.
ROOT_XTOL = 1e-13
# A solve stops once the end conditions (v, p, t) are met to this: a few ulps, where hybr's
# step test alone went on for 5-15 evaluations hunting in the rounding.  The time is held to
# 1e-15: the last piece absorbs its error (`plan_dissipative`), and on a +jlim ramp that
# moves the final acceleration by jlim dt.
ROOT_FTOL = (1e-13, 1e-13, 1e-15)
# A solve that hybr ends is a member only when every scaled residual is within this (hybr can
# also report no progress at a solution, and a stalled solve must not pass).
ROOT_ACCEPT = 1e-10
# The evaluation budgets, cold and from a solved neighbour: failed solves are most of the
# planner's work, and a member that does not converge from its neighbour within the warm
# budget is reached by halving the gap instead (converged warm solves take 10-20; a warm
# budget of 15-30 made random problems dearer by up to 1e-7; scipy's default is 200 (n + 1)).
ROOT_MAXFEV = 100
ROOT_MAXFEV_WARM = 40
# The scaled residuals a member build returns where the member is not defined.  A solve whose
# guess and the points of hybr's first Jacobian are all undefined is given up at once: its
# Jacobian is zero, so hybr can only wander (of 1,384 such solves on 53 bench and paper
# problems, 2 ended at a member, 15 evaluations each on average).
INFEASIBLE_RESIDUAL = 1e3
# Where no member fits, the searches of Eq. 48 see this many times the anchor's energy, growing
# with the distance to it: dearer than any member, sloping back towards the family (a plain
# order of magnitude, not tuned).
PENALTY = 10.0
PENALTY_FLOOR = 1e-300  # J: keeps the penalty above zero where the anchor's energy is zero


def penalty_scale(e_ref):
    """The cost of a length with no member, at the anchor whose energy is e_ref (J)."""
    return PENALTY * e_ref + PENALTY_FLOOR


def with_penalty(e, big, dist):
    """e, or where the length has no member (e not finite) big (1 + dist): dearer than any
    member, and more so at the relative distance dist from the anchor."""
    return e if math.isfinite(e) else big * (1.0 + dist)

# The free lengths' tolerance, relative to their scale (tf): the energy is flat to second
# order at its minimum, so ~1e-12 relative in energy (1e-4 would save 5-25 % of the time for
# ~1e-8 of energy).
LENGTH_XTOL = 1e-6
# `descend_plane` (the two-length search): at most PLANE_CYCLES of Powell's cycle, stopping
# when one gains less than PLANE_FTOL (relative); both are the options of scipy's Powell,
# which this search replaced and still falls back to, so the two stop alike.
PLANE_CYCLES = 20
PLANE_FTOL = 1e-8
# `_descend`'s first step and its largest, relative to the length's scale (tf): families are
# often a few 1e-3 tf wide, so the first step stays inside one; the doubling reaches a far
# minimum in a handful of steps without jumping over the family's end.
DESCENT_STEP = 1e-3
DESCENT_STEP_MAX = 0.1


class _Solved(Exception):
    def __init__(self, z):
        self.z = z


class _Undefined(Exception):
    """hybr's first points are all undefined (hybr)."""


def hybr(F, z0, maxfev):
    """scipy's hybr on the scaled end conditions F(z) from z0: (z, message), z None unless
    every residual is within ROOT_ACCEPT.  The end conditions are what counts: hybr's own test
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
    if not max(abs(r) for r in sol.fun) <= ROOT_ACCEPT:
        return None, sol.message
    return sol.x, sol.message


def predict(solved, q1, params):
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


def _descend(cost, x0, e0, lo, hi, scale):
    """The line search of `descend_plane`: Eq. 48 along one line x in [lo, hi], from a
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
    big = penalty_scale(e0)  # no member: dearer than any, and more so away from the best one

    def penalised(x):
        return with_penalty(f(x), big, abs(x - x_best) / scale)

    minimize_scalar(penalised, bounds=(a, b), method="bounded", options={"xatol": tol})
    return min(seen.items(), key=lambda kv: kv[1])


def descend_plane(cost, p0, e0, bounds, scale):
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
