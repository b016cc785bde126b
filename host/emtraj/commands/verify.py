"""`emtraj verify AXIS.toml`: check the planners against the referee.

For each accounting (regenerative: the integral of P; dissipative: the
integral of max(P, 0)) this plans the axis' move with the analytic planner
(on the engine of --engine: the C engine, or the Python reference; by default
each profile's default engine, emtraj.planners),
solves the same problem with the independent direct transcription of
`emtraj.verify.referee`, and prints both energies, the gap and both solve times.

The referee's energy is the exact energy of a feasible profile, so a
positive gap (planner above referee) beyond the tolerance means that the
planner is suboptimal: the exit status is then 1.  A planner or referee that
cannot run for one accounting (for example a planner that is not available)
is reported as `n/a: <reason>` and does not fail the command.  Bad input
(unreadable axis file, duration <= t_min, no casadi) is one line on stderr
and exit status 2, as for every command.
"""
from __future__ import annotations

import json
import math

from ..errors import ConfigError, EmtrajError
from ..motion.profile import require_feasible
from ..planners import plan
from ..planners.axisfile import load_axis
from ..verify.referee import DEFAULT_INTERVALS, require_casadi, solve_referee
from . import add_engine_choice

ACCOUNTINGS = (("regenerative", True), ("dissipative", False))
DEFAULT_TOLERANCE_PCT = 0.1


def register(sub):
    p = sub.add_parser("verify", help="compare the planners' energies with the direct-transcription referee",
                       description="Plan the move both ways (with and without regeneration) and solve the same "
                                   "optimal-control problems with an independent direct transcription (CasADi + "
                                   "IPOPT, the verify extra); print both energies, the gap and both solve times. "
                                   "Exit status 1 when a planner is above the referee by more than the tolerance.")
    p.add_argument("axis", help="axis file (TOML)")
    p.add_argument("--intervals", type=int, default=DEFAULT_INTERVALS, metavar="N",
                   help=f"referee intervals (default {DEFAULT_INTERVALS})")
    p.add_argument("--tolerance", type=float, default=DEFAULT_TOLERANCE_PCT, metavar="PCT",
                   help="largest accepted excess of a planner over the referee, %% "
                        f"(default {DEFAULT_TOLERANCE_PCT:g}); beyond it the exit status is 1")
    add_engine_choice(p)
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=run)


def _floats(d: dict) -> dict:
    return {k: float(v) for k, v in d.items()}


def _planner(axis, regenerative: bool, engine: str | None = None) -> dict:
    try:
        traj = plan(axis, regenerative=regenerative, engine=engine)
    except EmtrajError as exc:
        return {"energy_J": None, "solve_time_s": None, "engine": engine, "error": str(exc)}
    return {"energy_J": float(traj.energy(regenerative)), "solve_time_s": traj.meta.solve_time_s,
            "engine": traj.meta.engine, "case": traj.case, "structure": traj.structure,
            "peak": _floats(traj.peaks()), "error": None}


def _referee(axis, regenerative: bool, n: int, warm):
    try:
        r = solve_referee(axis.motor, axis.limits, axis.move, regenerative, n, warm_start=warm)
    except EmtrajError as exc:
        return {"energy_J": None, "solve_time_s": None, "error": str(exc)}, None
    return {"energy_J": float(r.energy_J), "solve_time_s": r.solve_time_s, "status": r.status,
            "intervals": r.n_intervals, "iterations": r.iterations,
            "warm_start": "regenerative referee" if warm is not None else None,
            "peak": _floats(r.trajectory.peaks()), "error": None}, r


def verify(axis, n_intervals: int = DEFAULT_INTERVALS, tolerance_pct: float = DEFAULT_TOLERANCE_PCT,
           engine: str | None = None) -> dict:
    """The verify report (the `--json` object)."""
    require_casadi()
    tm = require_feasible(axis.limits, axis.move)
    out = {"axis": str(axis.path) if axis.path else None,
           "move": {"start": axis.move.start, "end": axis.move.end, "duration_s": axis.move.duration},
           "tmin_s": tm, "intervals": n_intervals, "tolerance_percent": tolerance_pct}
    warm = None
    ok = True
    for name, regen in ACCOUNTINGS:
        pl = _planner(axis, regen, engine)
        ref, res = _referee(axis, regen, n_intervals, warm)
        if regen:
            warm = res  # the dissipative referee starts from the regenerative one
        gap = None
        if pl["energy_J"] is not None and ref["energy_J"] is not None:
            scale = abs(ref["energy_J"]) or 1.0
            gap = float(100.0 * (pl["energy_J"] - ref["energy_J"]) / scale)
        within = None if gap is None else bool(gap <= tolerance_pct)
        ok = ok and within is not False
        out[name] = {"planner": pl, "referee": ref, "gap_percent": gap, "within_tolerance": within}
    out["ok"] = ok
    return out


def _energy(x):
    """9 significant digits, in mJ below 1 J and in J above (the paper's numerical cases)."""
    return f"{1e3 * x:.9g} mJ" if abs(x) < 1.0 else f"{x:.9g} J"


def _time(x):
    return f"{1e3 * x:.3g} ms" if x < 1.0 else f"{x:.3g} s"


def summary(rep: dict) -> str:
    mv = rep["move"]
    lines = [f"{rep['axis']}: move {mv['start']:g} -> {mv['end']:g} rad in {mv['duration_s']:g} s "
             f"(t_min {rep['tmin_s']:.6g} s); referee: direct transcription, N = {rep['intervals']}"]
    for name, _ in ACCOUNTINGS:
        r = rep[name]
        pl, ref = r["planner"], r["referee"]
        p_txt = (f"n/a: {pl['error']}" if pl["error"] else
                 f"{_energy(pl['energy_J'])} in {_time(pl['solve_time_s'])} ({pl['engine']} engine)")
        r_txt = (f"n/a: {ref['error']}" if ref["error"] else
                 f"{_energy(ref['energy_J'])} in {_time(ref['solve_time_s'])}")
        lines.append(f"{name}:")
        lines.append(f"  planner  {p_txt}")
        lines.append(f"  referee  {r_txt}")
        if r["gap_percent"] is not None:
            verdict = "ok" if r["within_tolerance"] else \
                f"PLANNER ABOVE THE REFEREE by more than {rep['tolerance_percent']:g} %"
            lines.append(f"  gap      {r['gap_percent']:+.6f} % (planner - referee)  {verdict}")
    return "\n".join(lines)


def run(args) -> int:
    if args.intervals < 2:
        raise ConfigError(f"--intervals must be at least 2, not {args.intervals}")
    if not (math.isfinite(args.tolerance) and args.tolerance >= 0.0):
        raise ConfigError(f"--tolerance must be a non-negative percentage, not {args.tolerance}")
    axis = load_axis(args.axis)
    rep = verify(axis, args.intervals, args.tolerance, args.engine)
    if args.json:
        print(json.dumps(rep, indent=2))
    else:
        print(summary(rep))
    return 0 if rep["ok"] else 1
