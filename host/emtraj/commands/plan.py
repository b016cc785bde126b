"""`emtraj plan AXIS.toml`: plan a move and report its energy."""
from __future__ import annotations

import json
import math

from . import add_engine_choice, add_planner_choice
from ..config import load_axis
from ..errors import ConfigError, EmtrajError
from ..planner import PROFILES, plan
from ..report import trajectory_report, write_csv


def register(sub):
    p = sub.add_parser("plan", help="plan a minimum-energy move (or a baseline) and report it")
    p.add_argument("axis", help="axis file (TOML)")
    add_planner_choice(p, "minimise the integral of P (the drive regenerates)",
                       "minimise the integral of max(P, 0) (braking energy is burnt)")
    p.add_argument("--profile", choices=PROFILES, default="optimal",
                   help="plan a baseline instead of the optimum")
    add_engine_choice(p)
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--csv", metavar="FILE", help="write samples t,pos,vel,acc,jerk")
    p.add_argument("--dt", type=float, default=None, help="CSV sample period, s (default 1 ms)")
    p.set_defaults(func=run)


def _planned(axis, regen, profile, engine):
    """The trajectory and the engine's own time (the C call, or the Python planner's call)."""
    traj = plan(axis, regen, profile, engine)
    return traj, traj.info["solve_time_s"]


def run(args) -> int:
    if args.dt is not None and not (math.isfinite(args.dt) and args.dt > 0.0):
        raise ConfigError(f"--dt must be a positive number of seconds, not {args.dt}")
    if args.dt is not None and args.csv is None:
        raise ConfigError("--dt needs --csv FILE")
    axis = load_axis(args.axis)
    traj, solve_time = _planned(axis, args.regen, args.profile, args.engine)
    if args.csv:
        dt = args.dt or 1e-3
        if traj.duration / dt > 1e7:
            raise ConfigError(f"--dt {dt:g} s gives more than 1e7 samples over {traj.duration:g} s")
        try:
            write_csv(traj, args.csv, dt)
        except OSError as exc:  # atomic: nothing is left behind
            raise EmtrajError(f"cannot write {args.csv}: {exc.strerror or exc}") from None
    rep = trajectory_report(traj, solve_time)
    rep["engine"] = traj.info["engine"]
    if axis.duration_choice is not None:  # [move] duration = "auto"
        rep["duration_auto"] = axis.duration_choice.as_dict()
    if args.json:
        print(json.dumps(rep, indent=2))
        return 0
    print(summary(axis, traj, rep, args.engine))
    return 0


def _mJ(x):
    return f"{1e3 * x:.4f} mJ"


def auto_duration_line(choice) -> str:
    """How `[move] duration = "auto"` chose the duration (emtraj.duration.DurationChoice)."""
    acc = "with regeneration" if choice.regenerative else "without regeneration"
    where = {"t_min": ", at t_min", "max_duration": ", at max_duration"}.get(choice.at_bound, "")
    shape = "" if choice.unimodal else "; the scanned energy is not unimodal: the best scanned bracket was refined"
    return (f"duration   auto: {choice.duration:.6g} s of least energy {acc}{where} "
            f"({_mJ(choice.energy)}; at t_min {_mJ(choice.energy_at_tmin)}, at max_duration "
            f"{choice.upper:.6g} s {_mJ(choice.energy_at_upper)}; duration to {choice.tolerance:g} relative, "
            f"{choice.evaluations} plans{shape})")


def summary(axis, traj, rep, engine=None) -> str:
    lines = [f"{axis.path}: move {axis.move.start:g} -> {axis.move.end:g} rad in {traj.duration:g} s "
             f"(t_min {traj.tmin:.6g} s)",
             f"planner    {traj.planner}  ({traj.case}), solved in {1e3 * rep['solve_time_s']:.3f} ms "
             f"by the {'C' if rep['engine'] == 'c' else 'Python'} engine",
             f"structure  {' -> '.join(traj.structure)}",
             f"peaks      v {rep['peak']['velocity']:.6g} rad/s, a {rep['peak']['acceleration']:.6g} rad/s^2, "
             f"j {rep['peak']['jerk']:.6g} rad/s^3",
             f"energy     with regeneration {_mJ(rep['energy_regen_J'])}, "
             f"without {_mJ(rep['energy_no_regen_J'])}"]
    if axis.duration_choice is not None:
        lines.append(auto_duration_line(axis.duration_choice))
    if traj.planner in ("regenerative", "dissipative") and traj.move.distance != 0.0:
        regen = traj.planner == "regenerative"
        key = "energy_regen_J" if regen else "energy_no_regen_J"
        trap = plan(axis, profile="trapezoid", engine=engine)
        e_trap = trap.energy(regen)
        lines.append(f"vs trapezoid (tau_a {axis.tau_a:g}): {_mJ(e_trap)} -> saving "
                     f"{100.0 * (1.0 - rep[key] / e_trap):.2f} % "
                     f"({'with' if regen else 'without'} regeneration)")
        if not regen:
            other = plan(axis, regenerative=True, engine=engine)
            e_other = other.energy(False)
            lines.append(f"vs the regenerative profile on this non-regenerative drive: {_mJ(e_other)} -> "
                         f"saving {100.0 * (1.0 - rep[key] / e_other):.2f} %")
    return "\n".join(lines)
