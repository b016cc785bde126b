"""The planners' one fallback policy: what is returned when a planner's own structures fail.

A planner's own structures are the families it solves (module docs of `regenerative` and
`dissipative`).  When they find nothing, or their best costs more than a feasible baseline of
the same move, the planner returns the cheapest feasible baseline in its own accounting; the
case text says so for people, and `PlanMeta.fallback` for programs, as "<baseline>: <why>"
(the baseline is `REGENERATIVE_PROFILE` or `DOUBLE_S`; `fallback_reason`).  `settle` decides:

1. regenerative: the braked-entry family (structures B) holds the double-S, but its 1-D
   minimisation may stop a hair above it where the double-S is the best member.  When the
   double-S of the move has a lower integral of P than a braked entry, its arcs are returned:
   case "<case>: the double-S is cheaper here".
2. dissipative: when no structure family fits the move, or the best member's integral of
   max(P, 0) is above a feasible baseline's by more than BASELINE_TIE_REL, the cheaper without
   regeneration of the regenerative optimum and the double-S (when a jerk or an acceleration
   limit makes one) is returned: case "<its case> (fallback to the regenerative profile:
   <why>)" or "<its case> (fallback to the double-S: <why>)".  A member within
   BASELINE_TIE_REL of the baseline (one that degenerates to the double-S) is kept.
3. the bound (`optimal_by_bound`, on both engines' results): no profile's integral of
   max(P, 0) is below the regenerative optimum's integral of P.  A fallback to the
   regenerative profile that reaches that bound (to BOUND_REACHED_REL) is the dissipative
   optimum after all: its case ends "(no negative power: the regenerative optimum)" instead,
   as for a move the dissipative planner sees at once to have no negative power, its fallback
   is cleared and `PlanMeta.optimal_by_bound` is set.
4. a planner that raises (`emtraj.planners.plan_with_fallback`): generating code for an axis
   whose own planner is the dissipative one, a PlannerError of that planner gives way to the
   regenerative optimum, with a note for the generated files.

The C engine (firmware/plan) implements rules 1 and 2 itself, with the same texts
(emtraj_plan.c: the double-S guard of the regenerative plan; choose_fallback, fallback and
from_baseline of the dissipative plan); rules 3 and 4 apply to its results here.  Its ABI
flags a dissipative fallback but carries the reason only in the case text, from which
`reason_from_case` reads the same PlanMeta.fallback back.  The engine-parity tests
(tests/planners/test_cplan*.py, test_fallback.py) hold the two engines to the same results.
"""
from __future__ import annotations

import math
from dataclasses import replace

from ..motion.profile import finish
from ..motion.trajectory import Trajectory
from .baselines import plan_double_s

FALLBACK_MARK = "fallback to the "  # in the case of a fallback, before what it returns
REGENERATIVE_PROFILE = "regenerative profile"  # the baselines a fallback returns, as the case names them
DOUBLE_S = "double-S"
DOUBLE_S_CHEAPER = "the double-S is cheaper here"  # rule 1's note
BEST_COSTS_MORE = "the best member costs more"  # rule 2's why, when a member fits
NO_NEGATIVE_POWER = "no negative power: the regenerative optimum"  # rule 3's note, as the planner's own

# A dissipative member whose energy is within this (relative) of the cheapest baseline's is
# kept (rule 2): one that degenerates to the double-S is the optimum, not a fallback.  The same
# 1e-9 as the dissipative planner's ties between members (rounding of the members' energies).
BASELINE_TIE_REL = 1e-9
# Two energies closer than this (relative) are equal: the regenerative bound is reached (rule 3).
BOUND_REACHED_REL = 1e-9


def fallback_reason(baseline: str, why: str) -> str:
    """`PlanMeta.fallback` of a fallback to `baseline` (REGENERATIVE_PROFILE or DOUBLE_S)."""
    return f"{baseline}: {why}"


def settle(planner: str, own: Trajectory | None, regen: Trajectory | None = None, why: str = "") -> Trajectory:
    """What `planner` returns for its move (the policy of the module doc).

    `own` is the planner's own best result, already checked (`profile.finish`), or None when
    none of its structures fits (`why` says why).  The dissipative planner passes `regen`, the
    regenerative plan of the same move (the first of its baselines)."""
    if planner == "regenerative":
        return _settle_regenerative(own)
    if planner == "dissipative":
        if own is None:
            return _dissipative_fallback(regen, why)[0]
        fallback, e_fallback = _dissipative_fallback(regen, BEST_COSTS_MORE)
        return fallback if e_fallback < own.energy(False) * (1 - BASELINE_TIE_REL) else own
    raise ValueError(f"no fallback policy for the {planner} planner")


def _settle_regenerative(own: Trajectory) -> Trajectory:
    """Rule 1: a braked entry gives way to the double-S of the move when that is cheaper."""
    sol = own.meta.solution
    if sol is None or not sol.braked:
        return own
    ds = plan_double_s(own.motor, own.limits, own.move)
    if not ds.energy(True) < own.energy(True):
        return own
    return Trajectory(list(ds.arcs), own.motor, own.limits, own.move, "regenerative",
                      f"{own.case}: {DOUBLE_S_CHEAPER}", own.tmin, switch_times=list(ds.switch_times),
                      meta=replace(own.meta, fallback=fallback_reason(DOUBLE_S, DOUBLE_S_CHEAPER)))


def _dissipative_fallback(regen: Trajectory, why: str) -> tuple[Trajectory, float]:
    """Rule 2's baseline: the cheaper without regeneration of the regenerative optimum and the
    double-S, as the dissipative planner's result; (trajectory, its integral of max(P, 0))."""
    best = as_dissipative(regen, REGENERATIVE_PROFILE, why)
    e_best = best.energy(False)
    if math.isfinite(regen.limits.jerk) or math.isfinite(regen.limits.acceleration):
        ds = plan_double_s(regen.motor, regen.limits, regen.move)
        e_ds = ds.energy(False)
        if e_ds < e_best:
            best, e_best = as_dissipative(ds, DOUBLE_S, why), e_ds
    return best, e_best


def as_dissipative(profile: Trajectory, baseline: str | None, note: str) -> Trajectory:
    """A baseline `profile` (the regenerative optimum, the double-S) as the dissipative
    planner's result, checked, its case annotated "(<note>)".  `baseline` names it when it is
    a fallback (the note is then "fallback to the <baseline>: <note>"); None when it is the
    dissipative optimum itself (the regenerative optimum of a move without negative power)."""
    if baseline is not None:
        reason = fallback_reason(baseline, note)
        note = FALLBACK_MARK + reason
    traj = Trajectory(list(profile.arcs), profile.motor, profile.limits, profile.move, "dissipative",
                      f"{profile.case} ({note})", profile.tmin, switch_times=list(profile.switch_times))
    if baseline is not None:
        traj.meta = replace(traj.meta, fallback=reason)
    return finish(traj)


def optimal_by_bound(traj: Trajectory) -> Trajectory:
    """Rule 3: a dissipative fallback to the regenerative profile that reaches the regenerative
    bound is reported as the optimum it is (module doc)."""
    reason = traj.meta.fallback
    if traj.planner != "dissipative" or reason is None or not reason.startswith(REGENERATIVE_PROFILE + ":"):
        return traj
    e, e_hat = traj.energy(True), traj.energy(False)
    if e_hat <= e + BOUND_REACHED_REL * abs(e_hat):
        mark = f"({FALLBACK_MARK}{REGENERATIVE_PROFILE}"
        traj.case = traj.case[:traj.case.index(mark)].rstrip() + f" ({NO_NEGATIVE_POWER})"
        traj.meta = replace(traj.meta, fallback=None, optimal_by_bound=True)
    return traj


def reason_from_case(planner: str, case: str, flagged: bool) -> str | None:
    """`PlanMeta.fallback` of a C engine result: its ABI flags a dissipative fallback
    (`flagged`) but carries the note only in the case text, and rule 1 only there (the texts
    are the policy's own, so this reads them back exactly)."""
    if planner == "dissipative" and flagged:
        start = case.find("(" + FALLBACK_MARK)
        if start < 0:  # the C cut the case to its text buffer before the note
            return ""
        note = case[start + 1 + len(FALLBACK_MARK):]
        return note[:-1] if note.endswith(")") else note  # or inside it
    if planner == "regenerative" and case.endswith(": " + DOUBLE_S_CHEAPER):
        return fallback_reason(DOUBLE_S, DOUBLE_S_CHEAPER)
    return None
