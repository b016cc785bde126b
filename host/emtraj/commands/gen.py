"""`emtraj gen AXIS.toml --out DIR [--mode coeffs|lut] [--check]`: C headers for the firmware.

Plans the axis' move (its own planner, as `emtraj plan`) and renders
templates/ into DIR: emtraj_params.h, emtraj_trajectory.h and
emtraj_trajectory.c (emtraj.codegen, docs/codegen.md).  Every file is
rendered before any is written, and they land together or not at all.  A move
that needs more voltage or current than the drive gives is refused (emtraj.motion.drive)
unless --allow-saturation.  --check writes nothing and exits 1 when DIR differs
from what would be written.
"""
from __future__ import annotations

import math
import os
import sys

from ..errors import ConfigError, EmtrajError
from ..fileio import check_output_dir
from ..motion.drive import ALLOW_FLAG, add_allow_saturation, require_within_drive
from ..planners import PROFILES
from ..planners.axisfile import load_axis
from ..rig.control import warn_period
from . import add_planner_choice


def register(sub):
    p = sub.add_parser("gen", help="generate the C trajectory and parameter headers",
                       description="Render templates/ into DIR for the firmware (docs/codegen.md).")
    p.add_argument("axis", help="axis file (TOML)")
    p.add_argument("--out", required=True, metavar="DIR", help="output folder (created if needed)")
    p.add_argument("--mode", choices=("coeffs", "lut"), default=None,
                   help="arc coefficients or a lookup table (default: [gen] mode, else coeffs)")
    p.add_argument("--lut-period", type=float, default=None, metavar="S",
                   help="LUT sample period, s (default: [gen] lut_period, else [controller] period)")
    p.add_argument("--check", action="store_true",
                   help="write nothing; exit 1 when DIR is stale (differs from what gen would write)")
    add_planner_choice(p, "generate the regenerative optimum",
                       "generate the dissipative optimum")
    p.add_argument("--profile", choices=PROFILES, default="optimal", help="generate a baseline instead")
    p.add_argument("--no-fallback", action="store_true",
                   help="fail when the axis' dissipative planner fails, instead of generating the "
                        "regenerative optimum (which is noted in the headers)")
    add_allow_saturation(p)
    p.set_defaults(func=run)


def run(args) -> int:
    from .. import codegen
    if args.lut_period is not None and not (math.isfinite(args.lut_period) and args.lut_period > 0.0):
        raise ConfigError(f"--lut-period must be a positive number of seconds, not {args.lut_period}")
    if os.path.exists(args.out) and not os.path.isdir(args.out):
        raise ConfigError(f"--out {args.out} is a file, not a folder")
    if not args.check:
        check_output_dir(args.out)
    from ..rig.cycle import is_cycle_file, planned_cycle
    if is_cycle_file(args.axis):  # a machine cycle: one table, moves and dwells in sequence
        axis, traj = planned_cycle(args.axis, args.regen, args.profile)
        note = ""
    else:
        axis = load_axis(args.axis)
        traj, note = codegen.plan_for_gen(axis, args.regen, args.profile, fallback=not args.no_fallback)
    mode = args.mode or axis.sections["gen"]["mode"]
    over = require_within_drive(axis, traj, args.allow_saturation)
    flags = codegen.gen_flags(axis, traj, mode, args.lut_period, note, args.allow_saturation)
    files = codegen.render(axis, traj, mode, args.lut_period, note, flags=flags)
    if note:
        print(f"emtraj gen: warning: {note}", file=sys.stderr)
    warn_period(axis, "gen")  # [controller] period against the axis' time constant (emtraj.rig.control)
    for line in over:
        print(f"emtraj gen: warning: {line} (generated anyway: {ALLOW_FLAG})", file=sys.stderr)
    if args.check:
        bad = codegen.stale(args.out, files)
        if bad:
            print(f"emtraj gen: {args.out} is stale ({', '.join(bad)}): run emtraj gen {args.axis} "
                  f"--out {args.out} {' '.join(flags)}", file=sys.stderr)
            return 1
        return 0
    try:
        written = codegen.write(args.out, files)
    except OSError as exc:  # the files land together or not at all (fileio.atomic_write_files)
        raise EmtrajError(f"cannot write to {args.out}: {exc.strerror or exc}"
                          + (f" ({exc.filename})" if exc.filename else "")) from None
    for name in files:
        print(f"{'wrote' if name in written else 'unchanged'} {args.out.rstrip('/')}/{name}")
    return 0
