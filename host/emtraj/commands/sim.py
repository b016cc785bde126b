"""`emtraj sim AXIS.toml`: track a planned move with the firmware against the simulated plant."""
from __future__ import annotations

import json
import math
import os
import sys

from ..errors import ConfigError
from ..fileio import check_output_dir
from ..motion.drive import ALLOW_FLAG, add_allow_saturation, require_within_drive
from ..planners import PROFILES, plan
from ..planners.axisfile import load_axis
from ..rig.control import warn_period
from ..rig.sim import DEFAULT_HOLD, DEFAULT_RUNS, DEFAULT_SEED, PRECISIONS, parse_moves, simulate, simulate_on_target
from . import add_planner_choice


def register(sub):
    p = sub.add_parser("sim", help="run the firmware's closed loop against the simulated plant and "
                       "compare the measured energy with the planner's prediction",
                       description="Plan the move (or a baseline, or the identification excitation), generate "
                                   "its C, build firmware/core natively against the simulated DC-motor plant, "
                                   "run the 1 kHz loop N times with seeded noise and report the predicted and "
                                   "measured E and E-hat, the tracking error and the drive's use, with a log, "
                                   "a plot and a JSON report in --out.")
    p.add_argument("axis", help="axis file (TOML)")
    p.add_argument("--profile", choices=PROFILES, default="optimal",
                   help="the optimum (default) or a baseline")
    add_planner_choice(p, "track the regenerative optimum (default: the drive's, [drive] regenerative)",
                       "track the dissipative optimum")
    p.add_argument("--runs", type=int, default=None, help=f"runs with different noise seeds "
                   f"(default {DEFAULT_RUNS}; 1 with --excite)")
    p.add_argument("--excite", action="store_true",
                   help="run the identification excitation (a velocity staircase within the limits, "
                        "emtraj.rig.excite) instead of the move; the log of run 0 (sim_excite.csv) is the input "
                        "of emtraj identify, and it is identified here against the simulated plant")
    p.add_argument("--bidirectional", action="store_true",
                   help="with --excite: the staircase, then its mirror back to the start (limited travel)")
    p.add_argument("--seed", type=int, default=DEFAULT_SEED, help=f"seed of run 0; run r uses seed + r "
                   f"(default {DEFAULT_SEED})")
    p.add_argument("--out", metavar="DIR", default="out",
                   help="where the log (run 0), plot and JSON report go (default: out)")
    p.add_argument("--no-plot", dest="plot", action="store_false", help="do not draw the plot")
    p.add_argument("--precision", choices=PRECISIONS, default="float",
                   help="firmware/core precision (default float, as on the Teensy)")
    p.add_argument("--hold", type=float, default=DEFAULT_HOLD,
                   help=f"s simulated after tf, inside the energy window (default {DEFAULT_HOLD:g})")
    p.add_argument("--json", action="store_true", help="print the report as one JSON object")
    add_allow_saturation(p)
    p.add_argument("--on-target", dest="on_target", action="store_true",
                   help="plan in the simulated firmware (firmware/plan inside it, the model of the generated "
                        "emtraj_params.h), not on the host, as the Teensy's `plan` command does")
    p.add_argument("--moves", metavar="END:DURATION,...", default=None,
                   help="with --on-target: a sequence of moves (rad:s), each planned on the target from "
                        "where the last one ended, in one simulation; the energy per move and in total")
    p.set_defaults(func=run)


def _check_out(out) -> None:
    """--out must be a folder (or not exist yet) that can be written: checked before planning and building."""
    if out is not None and os.path.exists(out) and not os.path.isdir(out):
        raise ConfigError(f"--out {out} is a file, not a folder")
    if out is not None:
        check_output_dir(out)


def _finite(x):
    """The report with NaN (an error in % of a 0 J prediction) as null: JSON has no NaN."""
    if isinstance(x, dict):
        return {k: _finite(v) for k, v in x.items()}
    if isinstance(x, list):
        return [_finite(v) for v in x]
    return None if isinstance(x, float) and not math.isfinite(x) else x


def _within_drive(axis, traj, allow: bool):
    """The trajectory, refused (DriveLimitError) when it needs more than [drive] gives, unless allowed;
    every simulated run passes here, so the period rule's warning (emtraj.rig.control) is printed here too."""
    warn_period(axis, "sim")
    for line in require_within_drive(axis, traj, allow):
        print(f"emtraj sim: warning: {line} (simulated anyway: {ALLOW_FLAG})", file=sys.stderr)
    return traj


def _check_runs_and_seed(args) -> None:
    if args.runs < 1 or args.runs > 100000:
        raise ConfigError(f"--runs must be in [1, 100000], not {args.runs}")
    if args.seed < 0:
        raise ConfigError(f"--seed must be non-negative, not {args.seed}")


def _check_optimum_choice(args) -> None:
    """--regenerative/--dissipative pick which optimum; they mean nothing with a baseline."""
    if args.regen is not None and args.profile != "optimal":
        raise ConfigError("--regenerative/--dissipative choose the optimum: drop them with --profile "
                          f"{args.profile}")


def run(args) -> int:
    _check_out(args.out)
    if args.runs is None:
        args.runs = 1 if args.excite else DEFAULT_RUNS
    if args.bidirectional and not args.excite:
        raise ConfigError("--bidirectional shapes the excitation: use it with --excite")
    if args.excite:
        if args.regen is not None or args.profile != "optimal":
            raise ConfigError("--excite runs the identification excitation: drop --profile/--regenerative/"
                              "--dissipative")
        return run_excite(args)
    if args.on_target or args.moves is not None:
        return run_on_target(args)
    _check_runs_and_seed(args)
    _check_optimum_choice(args)
    from ..rig.cycle import cycle_sim_lines, is_cycle_file, planned_cycle, simulate_cycle
    if is_cycle_file(args.axis):  # a machine cycle: its whole table in one run, energies per step
        axis, traj = planned_cycle(args.axis, args.regen, args.profile)
        rep = simulate_cycle(axis, _within_drive(axis, traj, args.allow_saturation), args.runs, args.seed,
                             args.out, args.precision, args.hold, args.plot)
    else:
        axis = load_axis(args.axis)
        traj = _within_drive(axis, plan(axis, args.regen, args.profile), args.allow_saturation)
        rep = simulate(axis, args.profile, args.regen, args.runs, args.seed, args.out, args.precision, args.hold,
                       traj=traj,
                       plot=args.plot)
    if args.json:
        print(json.dumps(_finite(rep), indent=2, allow_nan=False))
    else:
        print(summary(rep))
        if "steps" in rep:
            print(cycle_sim_lines(rep))
    for f in rep["faults"]:
        print(f"emtraj sim: run {f['run']} (seed {f['seed']}) faulted: {f['fault']} at t = {f['time_s']:.4g} s",
              file=sys.stderr)
    return 1 if rep["faults"] else 0


def _energy_unit(rep) -> tuple[str, float]:
    """mJ, or J when the move needs 1 J or more (the paper's numerical cases): (unit, scale)."""
    big = max(abs(rep["predicted"]["energy_regen_J"]), abs(rep["predicted"]["energy_no_regen_J"]))
    return ("J", 1.0) if big >= 1.0 else ("mJ", 1e3)


def _pct_text(x) -> str:
    """The error in %, or why there is none (a zero-length move without gravity predicts 0 J)."""
    return f"{x:+7.2f} %" if x is not None and math.isfinite(x) else "    n/a (0 predicted)"


def summary(rep) -> str:
    p, m, e = rep["predicted"], rep["measured"], rep["error_pct"]
    c = rep["controller"]
    unit, scale = _energy_unit(rep)

    def _mJ(x):  # noqa: N802 - the table's energy column, in `unit`
        return f"{scale * x:9.4f}"

    lines = [f"{rep['axis']}: {rep['profile']} ({rep['planner']}: {' -> '.join(rep['structure'])}), "
             f"{rep['runs']} runs from seed {rep['seed']}, core in {rep['precision']}",
             f"controller kp {c['kp']:.4g} V/rad, ki {c['ki']:.4g} V/(rad s), kd {c['kd']:.4g} V s/rad "
             f"({'derived at ' + format(c['bandwidth_hz'], 'g') + ' Hz' if c['gains_derived'] else 'from the axis file'}"
             f", derivative filter {c['derivative_cutoff_hz']:g} Hz)",
             f"                      predicted {unit:<3}  measured {unit:<3} (std)        error",
             f"  with regeneration    {_mJ(p['energy_regen_J'])}     {_mJ(m['energy_regen_J'])} "
             f"({scale * m['energy_regen_J_std']:.4f})   {_pct_text(e['energy_regen'])}",
             f"  without              {_mJ(p['energy_no_regen_J'])}     {_mJ(m['energy_no_regen_J'])} "
             f"({scale * m['energy_no_regen_J_std']:.4f})   {_pct_text(e['energy_no_regen'])}"]
    if "predicted_on_plant" in rep:
        pp = rep["predicted_on_plant"]
        lines.append(f"  [plant] overrides {', '.join(rep['plant_overrides'])}: the true plant needs "
                     f"{_mJ(pp['energy_regen_J']).strip()} / {_mJ(pp['energy_no_regen_J']).strip()} {unit} on this profile")
    lines.append(f"tracking   RMS {1e3 * rep['tracking_rms_rad']:.4f} mrad ({rep['tracking_rms_counts']:.2f} counts), "
                 f"max {1e3 * rep['tracking_max_rad']:.4f} mrad ({rep['tracking_max_counts']:.2f} counts)")
    lines.append(f"drive      peak reference {rep['peak_drive_reference_V']:.3f} V, peak motor voltage "
                 f"{rep['peak_motor_voltage_V']:.3f} V, saturated ticks {rep['saturated_ticks']}")
    if rep["files"]:
        lines.append("wrote      " + ", ".join(rep["files"].values()))
    if rep.get("plot_skipped"):
        lines.append(f"plot skipped: {rep['plot_skipped']}")
    return "\n".join(lines)


def run_on_target(args) -> int:
    """`emtraj sim AXIS --on-target [--moves END:DURATION,...]`: the firmware plans each move."""
    if not args.on_target:
        raise ConfigError("--moves plans on the target: add --on-target")
    _check_runs_and_seed(args)
    _check_optimum_choice(args)
    moves = parse_moves(args.moves) if args.moves is not None else None
    axis = load_axis(args.axis)
    _within_drive(axis, plan(axis, args.regen, args.profile), args.allow_saturation)  # the generated default
    rep = simulate_on_target(axis, args.profile, args.regen, args.runs, args.seed, args.out, args.precision,
                             args.hold, moves, plot=args.plot)
    print(json.dumps(_finite(rep), indent=2, allow_nan=False) if args.json else summary_on_target(rep))
    for f in rep["faults"]:
        print(f"emtraj sim: run {f['run']} (seed {f['seed']}) faulted: {f['fault']} "
              f"at t = {f['time_s']:.4g} s", file=sys.stderr)
    return 1 if rep["faults"] else 0


def summary_on_target(rep) -> str:
    """The --on-target report: one line per move (planned on the target, measured), then the total."""
    unit, k = _energy_unit(rep)
    lines = [f"{rep['axis']}: {rep['planner']} planned on the target, {len(rep['moves'])} move(s), "
             f"{rep['runs']} runs from seed {rep['seed']}, core in {rep['precision']}",
             f"move      from ->       to  tf (s)  t_min (s)  family          E pred / meas ({unit})   "
             f"Ê pred / meas ({unit})"]
    for m in rep["moves"]:
        p, q = m["predicted"], m["measured"]
        lines.append(f"{m['move']:>4}  {m['start_rad']:8.3f} -> {m['end_rad']:8.3f}  {m['duration_s']:6.4g}  "
                     f"{m['tmin_s']:9.4f}  {m['family']:<14}  {k * p['energy_regen_J']:9.4f} "
                     f"{k * q['energy_regen_J']:9.4f}  {k * p['energy_no_regen_J']:9.4f} "
                     f"{k * q['energy_no_regen_J']:9.4f}")
    p, q, e = rep["predicted"], rep["measured"], rep["error_pct"]
    lines.append(f"total {'':>49}  {k * p['energy_regen_J']:9.4f} {k * q['energy_regen_J']:9.4f}  "
                 f"{k * p['energy_no_regen_J']:9.4f} {k * q['energy_no_regen_J']:9.4f}  "
                 f"(error {_pct_text(e['energy_regen']).strip()}, {_pct_text(e['energy_no_regen']).strip()})")
    lines.append(f"tracking   RMS {1e3 * rep['tracking_rms_rad']:.4f} mrad "
                 f"({rep['tracking_rms_counts']:.2f} counts), max {1e3 * rep['tracking_max_rad']:.4f} mrad; "
                 f"peak motor voltage {rep['peak_motor_voltage_V']:.3f} V")
    if rep["files"]:
        lines.append("wrote      " + ", ".join(rep["files"].values()))
    return "\n".join(lines)


def run_excite(args) -> int:
    """`emtraj sim AXIS --excite`: the excitation in the closed loop, its log, and its identification."""
    from ..rig.excite import ExcitationSpec, excitation
    from ..rig.identify import identify
    from ..rig.control import plant_settings

    _check_runs_and_seed(args)
    axis = load_axis(args.axis)
    traj = _within_drive(axis, excitation(axis, ExcitationSpec(bidirectional=args.bidirectional)),
                         args.allow_saturation)
    rep = simulate(axis, runs=args.runs, seed=args.seed, out_dir=args.out, precision=args.precision,
                   hold=args.hold, plot=args.plot, traj=traj, tag="excite")
    ident = identify(rep["files"]["log"], counts_per_rev=axis.section("encoder")["counts_per_rev"])
    rep["identification"] = ident.as_dict()
    if args.json:
        print(json.dumps(_finite(rep), indent=2, allow_nan=False))
    else:
        print(f"{rep['axis']}: {traj.case}; {traj.duration:.4g} s, seed {rep['seed']}")
        print(f"tracking   RMS {1e3 * rep['tracking_rms_rad']:.4f} mrad, max {1e3 * rep['tracking_max_rad']:.4f} mrad; "
              f"peak motor voltage {rep['peak_motor_voltage_V']:.3f} V (peak velocity {traj.design.peak_velocity:.4g} "
              "rad/s)")
        print(ident.report(plant_settings(axis).motor()).replace("  true  ", "  plant "))
        if rep["files"]:
            print("wrote      " + ", ".join(rep["files"].values()))
        print(f"next:      emtraj identify {rep['files']['log']} --axis {args.axis} --out identified.toml")
    for f in rep["faults"]:
        print(f"emtraj sim: run {f['run']} (seed {f['seed']}) faulted: {f['fault']} at t = {f['time_s']:.4g} s",
              file=sys.stderr)
    return 1 if rep["faults"] else 0
