"""`emtraj plan AXIS.toml`: plan a move and report its energy."""
from __future__ import annotations

import json
import math
import sys

from ..axis.config import SCHEMA
from ..errors import ConfigError, EmtrajError
from ..motion import drive
from ..planners import PROFILES, plan
from ..planners.axisfile import load_axis
from ..planners.baselines import trapezoid_breaches
from ..planners.report import (breach_text, comparison_lines, comparisons, format_energy, format_power,
                               trajectory_report, write_csv)
from ..rig.control import warn_period
from . import add_engine_choice, add_planner_choice


def register(sub):
    p = sub.add_parser("plan", help="plan a minimum-energy move (or a baseline) and report it",
                       description="Plan the axis file's move with the optimal planner its drive needs (or a "
                                   "baseline) and print the case, the arc structure, the peaks, both energies, "
                                   "what the move asks of the drive, and the savings against the baselines "
                                   "within the limits.")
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
    return traj, traj.meta.solve_time_s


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
            rows = write_csv(traj, args.csv, dt)
        except OSError as exc:  # atomic: nothing is left behind
            raise EmtrajError(f"cannot write {args.csv}: {exc.strerror or exc}") from None
        print(f"wrote {args.csv} ({rows} rows, every {dt:g} s)", file=sys.stderr if args.json else sys.stdout)
    rep = trajectory_report(traj, solve_time)
    rep["engine"] = traj.meta.engine
    rep["drive"] = drive.report(axis, traj)
    if traj.planner == "trapezoid":
        rep["breaks"] = trapezoid_breaches(traj)
    if traj.planner in ("regenerative", "dissipative") and traj.move.distance != 0.0:
        rep["baselines"] = comparisons(axis, traj, args.engine)
    for line in rep["drive"]["violations"]:
        print(f"emtraj plan: warning: {line} (gen, sim and flash refuse this move without {drive.ALLOW_FLAG})",
              file=sys.stderr)
    warn_period(axis, "plan")  # [controller] period against the axis' time constant (emtraj.rig.control)
    if axis.duration_choice is not None:  # [move] duration = "auto"
        rep["duration_auto"] = axis.duration_choice.as_dict()
    if args.json:
        print(json.dumps(rep, indent=2))
        return 0
    print(summary(axis, traj, rep, args.engine))
    return 0


def _mJ(x):
    """An energy in mJ, or in J from 1 J up (report.format_energy)."""
    return format_energy(x)


def auto_duration_line(choice) -> str:
    """How `[move] duration = "auto"` chose the duration (emtraj.planners.duration.DurationChoice)."""
    acc = "with regeneration" if choice.regenerative else "without regeneration"
    where = {"t_min": ", at t_min", "max_duration": ", at max_duration"}.get(choice.at_bound, "")
    shape = "" if choice.unimodal else "; the scanned energy is not unimodal: the best scanned bracket was refined"
    return (f"duration   auto: {choice.duration:.6g} s of least energy {acc}{where} "
            f"({_mJ(choice.energy)}; at t_min {_mJ(choice.energy_at_tmin)}, at max_duration "
            f"{choice.upper:.6g} s {_mJ(choice.energy_at_upper)}; duration to {choice.tolerance:g} relative, "
            f"{choice.evaluations} plans{shape})")


def summary(axis, traj, rep, engine=None) -> str:
    case = traj.case
    pk = rep["peak"]
    jerk = "unbounded (acceleration steps)" if rep["jerk_unbounded"] else f"{pk['jerk']:.6g} rad/s^3"
    lines = [f"{axis.path}: move {axis.move.start:g} -> {axis.move.end:g} rad in {traj.duration:g} s "
             f"(t_min {traj.tmin:.6g} s)",
             f"planner    {traj.planner}  ({case}), solved in {1e3 * rep['solve_time_s']:.3f} ms "
             f"by the {'C' if rep['engine'] == 'c' else 'Python'} engine",
             f"structure  {' -> '.join(traj.structure)}",
             f"peaks      v {pk['velocity']:.6g} rad/s, a {pk['acceleration']:.6g} rad/s^2, j {jerk}",
             f"energy     with regeneration {_mJ(rep['energy_regen_J'])}, "
             f"without {_mJ(rep['energy_no_regen_J'])}",
             drive_line(rep["drive"])]
    if axis.duration_choice is not None:
        lines.append(auto_duration_line(axis.duration_choice))
    if "baselines" in rep:
        lines += comparison_lines(traj, rep["baselines"])
    if rep.get("breaks"):
        lines.append("limits     this trapezoid breaks " + " and ".join(breach_text(b) for b in rep["breaks"]))
    return "\n".join(lines)


DRIVE_DEFAULTS = {k[0]: k[3] for k in SCHEMA["drive"]}
DRIVE_UNITS = {"supply_voltage": " V", "gain": " V/V", "reference_limit": " V"}


def drive_line(d: dict) -> str:
    """Peak motor voltage, current and power, and the drive's headroom (emtraj.motion.drive.report)."""
    h = d["headroom"]
    volt = (f"peak motor voltage {d['peak_voltage_V']:.4g} V of {d['voltage_limit_V']:.4g} V "
            f"({'headroom' if h['voltage_V'] >= 0 else 'SHORT BY'} {abs(h['voltage_V']):.4g} V, "
            f"{abs(h['voltage_percent']):.0f} %)")
    if d["current_limit_A"] is None:
        cur = f"current {d['peak_current_A']:.4g} A (no [drive] current_limit)"
    else:
        cur = (f"current {d['peak_current_A']:.4g} A of {d['current_limit_A']:.4g} A "
               f"({'headroom' if h['current_A'] >= 0 else 'SHORT BY'} {abs(h['current_A']):.4g} A, "
               f"{abs(h['current_percent']):.0f} %)")
    power = f"power {format_power(d['peak_power_W'])} drawn"
    if d["peak_regen_power_W"] > 0.0:
        power += f", {format_power(d['peak_regen_power_W'])} returned"
    line = f"drive      {volt}, {cur}, {power}"
    if d["defaults"]:  # the lab rig's values, applied silently otherwise
        line += ("\n           [drive] defaults in use (the lab rig's): "
                 + ", ".join(f"{k} {DRIVE_DEFAULTS[k]:g}{DRIVE_UNITS[k]}" for k in d["defaults"]))
    return line
