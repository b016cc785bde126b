"""Members outside the prefix x suffix families: the solve of a member's unknowns from its
end conditions, an isolated member (no free length) and a member with one free length
(Eq. 48 by the bounded scalar minimiser).  The builders themselves are in `ramps` and
`hoist`."""
from __future__ import annotations

import math

from scipy.optimize import minimize_scalar

from .pieces import NUMERIC_ERRORS, Candidate, DissipSolver, Infeasible
from .search import INFEASIBLE_RESIDUAL, LENGTH_XTOL, ROOT_MAXFEV, hybr, penalty_scale, with_penalty


def free_length_member(s: DissipSolver, build_at, guesses_at, anchors, lo, hi, scale, family,
                        unknown_scale=None):
    """A member outside the families with one free length x: for each x, the unknowns by
    `solve_unknowns` on build_at(x) (continuation: from the nearest solved x first, then
    guesses_at(x); each unknown scaled by unknown_scale(guess), tf by default), and x by
    Eq. 48: the bounded scalar minimiser over (lo, hi) (xatol LENGTH_XTOL scale) from the
    first of `anchors` that fits; infeasible lengths cost PENALTY times the anchor's energy,
    growing with the distance to it.  [Candidate] of the best seen, or []."""
    solved, best = {}, []
    unknown_scale = unknown_scale or (lambda g: (s.tf,) * len(g))

    def cost(x):
        x = float(x)
        build = build_at(x)
        near = sorted(solved, key=lambda q: abs(q - x))[:1]
        for g in [solved[q] for q in near] + list(guesses_at(x)):
            found = solve_unknowns(s, build, g, unknown_scale(g))
            if found is not None:
                solved[x] = found[1]
                e = s.energy(found[0])
                if math.isfinite(e) and (not best or e < best[0].energy):
                    best[:] = [Candidate(e, found[0], family)]
                return e
        return math.inf

    for anchor in anchors:
        e = cost(anchor)
        if math.isfinite(e):
            break
    else:
        return []
    big = penalty_scale(e)
    minimize_scalar(lambda x: with_penalty(cost(x), big, abs(x - anchor) / scale),
                    bounds=(lo, hi), method="bounded", options={"xatol": LENGTH_XTOL * scale})
    return best


def solve_unknowns(s: DissipSolver, build, guess, scale):
    """hybr on the end conditions of a member outside the families: build(z, arcs) ->
    (residuals (v, p[, t]) at tf, shortest piece), from `guess`, each unknown scaled by
    `scale`.  (arcs, z) when the residuals meet ROOT_ACCEPT of (D/tf, D, tf) and the member keeps
    its limits, else None."""
    tf = s.tf
    res_scale = (s.D / tf, s.D, tf)

    def F(w):
        try:
            res, _ = build([float(wi) * sc for wi, sc in zip(w, scale)], None)
        except (Infeasible,) + NUMERIC_ERRORS:
            return [INFEASIBLE_RESIDUAL] * len(w)
        return [r / rs for r, rs in zip(res, res_scale)]

    w, _ = hybr(F, [g / sc for g, sc in zip(guess, scale)], ROOT_MAXFEV)
    if w is None:
        return None
    z = [float(wi) * sc for wi, sc in zip(w, scale)]
    arcs = []
    try:
        _, dmin = build(z, arcs)
        if dmin < -1e-12 * tf or not s.peak_ok(arcs):
            return None
    except (Infeasible,) + NUMERIC_ERRORS:
        return None
    return arcs, z


def isolated_member(s: DissipSolver, build, guesses, family: str):
    """A member with no free length: build(z, arcs) -> (residuals (v, p), shortest piece)
    for its two unknowns z (times); the first guess from which hybr meets the end
    conditions and the limits gives it.  [Candidate] or []."""
    for g in guesses:
        found = solve_unknowns(s, build, g, (s.tf, s.tf))
        if found is None:
            continue
        e = s.energy(found[0])
        if math.isfinite(e):
            return [Candidate(e, found[0], family)]
    return []
