"""Reports of a planned trajectory: the `plan --json` object, CSV samples, the comparisons.

Honest comparisons (`comparisons`): a saving is claimed only against a baseline that respects
the axis limits.  The exact-duration double-S always does; the trapezoid (acceleration steps,
so unbounded jerk) only when the axis has no jerk limit and its peaks are inside the others,
and otherwise the report says which limits it breaks and by how much.  On a drive without
regeneration the regenerative optimum is a third baseline, and it also bounds the result
(`optimality`): no profile's integral of max(P, 0) is below the regenerative optimum's
integral of P, so a profile that reaches that bound is the dissipative optimum.
"""
from __future__ import annotations

import io
import math

import numpy as np

from ..errors import EmtrajError
from ..fileio import atomic_write_text
from ..motion.trajectory import Trajectory
from . import plan
from .baselines import trapezoid_breaches
from .fallback import BOUND_REACHED_REL


def format_energy(x: float) -> str:
    """mJ below 1 J, J above (the paper's numerical cases need about 15 J): 4 decimals."""
    return f"{1e3 * x:.4f} mJ" if abs(x) < 1.0 else f"{x:.4f} J"


def format_power(x: float) -> str:
    return f"{1e3 * x:.4g} mW" if abs(x) < 1.0 else f"{x:.4g} W"


def jerk_unbounded(traj: Trajectory) -> bool:
    """The trapezoid's acceleration steps: its jerk is a train of impulses."""
    return traj.planner == "trapezoid" and traj.move.distance != 0.0


def trajectory_report(traj: Trajectory, solve_time_s: float) -> dict:
    """The `emtraj plan --json` object (a stable interface: keep these keys)."""
    pk = traj.peaks()
    if jerk_unbounded(traj):
        pk["jerk"] = None  # unbounded (JSON has no infinity): "jerk_unbounded" says so
    return {
        "planner": traj.planner,
        "regenerative": traj.planner == "regenerative",
        "case": traj.case,
        "structure": traj.structure,
        "switch_times_s": traj.switch_times,
        "arcs": [{"kind": a.kind, "t0_s": a.t0, "duration_s": a.duration} for a in traj.arcs],
        "energy_regen_J": traj.energy(True),
        "energy_no_regen_J": traj.energy(False),
        "tmin_s": traj.tmin,
        "duration_s": traj.duration,
        "distance_rad": traj.move.distance,
        "peak": pk,
        "limits": {n: (v if math.isfinite(v) else None) for n, v in
                   (("velocity", traj.limits.velocity), ("acceleration", traj.limits.acceleration),
                    ("jerk", traj.limits.jerk))},
        "solve_time_s": solve_time_s,
        "jerk_unbounded": jerk_unbounded(traj),
    }


def _saving(e_opt: float, e_base: float) -> float | None:
    return 100.0 * (1.0 - e_opt / e_base) if e_base != 0.0 else None


def comparisons(axis, traj: Trajectory, engine=None) -> dict:
    """The baselines an optimum is compared with (the `baselines` object of `plan --json`).

    Each entry: energy_J in the optimum's accounting, within_limits, saving_percent (None
    unless within the limits), and for the trapezoid the limits it breaks (`breaks`, from
    baselines.trapezoid_breaches).  A baseline that cannot be planned has "error"."""
    regen = traj.planner == "regenerative"
    e_opt = traj.energy(regen)
    out = {"accounting": "with regeneration" if regen else "without regeneration"}
    try:
        ds = plan(axis, profile="double-s", engine=engine)
        e = ds.energy(regen)
        out["double_s"] = {"energy_J": e, "within_limits": True, "saving_percent": _saving(e_opt, e)}
    except EmtrajError as exc:
        out["double_s"] = {"error": str(exc)}
    trap = plan(axis, profile="trapezoid", engine=engine)
    e = trap.energy(regen)
    breaks = trapezoid_breaches(trap)
    out["trapezoid"] = {"tau_a": axis.tau_a, "energy_J": e, "within_limits": not breaks, "breaks": breaks,
                        "saving_percent": None if breaks else _saving(e_opt, e)}
    if not regen:
        other = plan(axis, regenerative=True, engine=engine)
        e = other.energy(False)
        out["regenerative_profile"] = {"energy_J": e, "within_limits": True, "saving_percent": _saving(e_opt, e)}
        out["optimality"] = optimality(traj, other)
    return out


def optimality(traj: Trajectory, regen_opt: Trajectory) -> dict:
    """What is known of a dissipative result's optimality from the regenerative bound (module doc).

    `optimal` is True when the result reaches the bound (then it is the dissipative optimum, e.g.
    a move that never has negative power) or when the planner solved for the dissipative optimum
    (not a fallback); `gap_bound_percent` is how far above the bound the result is."""
    bound = regen_opt.energy(True)
    e = traj.energy(False)
    gap = e - bound
    reached = gap <= BOUND_REACHED_REL * max(abs(e), abs(bound))
    fallback = traj.meta.is_fallback
    return {"lower_bound_J": bound, "gap_bound_percent": 100.0 * gap / bound if bound else None,
            "reaches_bound": bool(reached), "fallback": fallback, "optimal": bool(reached or not fallback)}


def breach_text(b: dict) -> str:
    """'the velocity limit by 1.0 % (131.3 rad/s against 130)' / 'the jerk limit (...)'."""
    unit = {"velocity": "rad/s", "acceleration": "rad/s^2", "jerk": "rad/s^3"}[b["limit"]]
    if b["peak"] is None:
        return f"the jerk limit {b['limit_value']:g} {unit} (its acceleration steps have unbounded jerk)"
    return (f"the {b['limit']} limit by {b['excess_percent']:.2g} % ({b['peak']:.6g} {unit} against "
            f"{b['limit_value']:g})")


def comparison_lines(traj: Trajectory, cmp: dict) -> list[str]:
    """The text of `comparisons`: one line per baseline, a saving only within the limits."""
    acc = cmp["accounting"]
    lines = []
    ds = cmp["double_s"]
    if "error" in ds:
        lines.append(f"vs double-S: n/a ({ds['error']})")
    else:
        lines.append(f"vs double-S (same duration, within the limits): {format_energy(ds['energy_J'])} -> saving "
                     f"{ds['saving_percent']:.2f} % ({acc})")
    tr = cmp["trapezoid"]
    if tr["within_limits"]:
        lines.append(f"vs trapezoid (tau_a {tr['tau_a']:g}, within the limits): "
                     f"{format_energy(tr['energy_J'])} -> saving {tr['saving_percent']:.2f} % ({acc})")
    else:
        lines.append(f"vs trapezoid (tau_a {tr['tau_a']:g}): {format_energy(tr['energy_J'])} ({acc}), no saving "
                     f"claimed: it breaks " + " and ".join(breach_text(b) for b in tr["breaks"]))
    if "regenerative_profile" in cmp:
        rp, opt = cmp["regenerative_profile"], cmp["optimality"]
        if opt["reaches_bound"] and abs(rp["saving_percent"] or 0.0) < 1e-6:
            lines.append("optimal    the regenerative optimum never has negative power here, so it is the "
                         "dissipative optimum too (its integral of max(P, 0) equals its integral of P, the "
                         "lower bound of every profile)")
        else:
            lines.append(f"vs the regenerative profile on this non-regenerative drive: "
                         f"{format_energy(rp['energy_J'])} -> saving {rp['saving_percent']:.2f} %")
            if opt["fallback"]:
                lines.append(f"fallback   the dissipative planner returned a baseline: at most "
                             f"{opt['gap_bound_percent']:.3g} % above the dissipative optimum (the regenerative "
                             f"optimum's integral of P, {format_energy(opt['lower_bound_J'])}, bounds it below)")
    return lines


def write_csv(traj: Trajectory, path, dt: float) -> int:
    """Samples t,pos,vel,acc,jerk every dt from 0 to tf inclusive; returns the row count."""
    n = int(math.floor(traj.duration / dt + 1e-9)) + 1
    t = np.arange(n) * dt
    # i dt to 15 significant digits: 2300 x 0.001 is 2.3000000000000003 in binary, 2.3 here
    decimals = 15 - int(math.ceil(math.log10(max(traj.duration, dt))))
    t = np.round(t, decimals) if decimals > 0 else t
    if t[-1] < traj.duration - 1e-12 * traj.duration:
        t = np.append(t, traj.duration)
    s = traj.sample(t)
    buf = io.StringIO()
    buf.write("t,pos,vel,acc,jerk\n")
    for row in zip(s.t, s.pos, s.vel, s.acc, s.jerk):
        buf.write(",".join(repr(float(x)) for x in row) + "\n")
    atomic_write_text(path, buf.getvalue())
    return len(t)
