"""`emtraj identify LOG.csv [--axis BASE.toml] [--out axis.toml]`: the [motor] from a log (paper section 7).

Fits Eqs. 50-55 (emtraj.rig.identify) to a firmware or simulator log, prints the
fit quality (residual RMS, R^2, condition number, each parameter's standard
error) and, with --out, writes an axis file: BASE with its [motor] replaced
(every other line kept), or the [motor] and the logged move.  The file is
validated (load_axis) before it is written, and written atomically.
"""
from __future__ import annotations

import json
import math

from ..errors import ConfigError
from ..fileio import check_output_file
from ..rig.identify import (DEFAULT_POLYORDER, DEFAULT_WINDOW_S, MAX_REL_ERROR, SAMPLINGS, identify, motor_section,
                            read_log, write_axis)


def register(sub):
    p = sub.add_parser("identify", help="identify Ra, kt, I, F and C from a log (paper section 7)",
                       description="Least squares on v_a = Ra i + kt w and kt i = I a + F w + C (Eqs. 50-55) "
                                   "over a log in the firmware's CSV format (emtraj sim --excite writes one).")
    p.add_argument("log", help="CSV log: t, pos, voltage, current (and state) columns, as the firmware writes")
    p.add_argument("--out", metavar="AXIS.toml", help="write the identified axis file (atomically)")
    p.add_argument("--axis", metavar="BASE.toml",
                   help="axis file whose [motor] the identified one replaces in --out (default: [motor] and "
                        "the logged move only); its encoder resolution sets the rest threshold")
    p.add_argument("--window", type=float, default=DEFAULT_WINDOW_S, metavar="S",
                   help=f"Savitzky-Golay window, s (default {DEFAULT_WINDOW_S:g})")
    p.add_argument("--polyorder", type=int, default=DEFAULT_POLYORDER,
                   help=f"Savitzky-Golay polynomial order (default {DEFAULT_POLYORDER})")
    p.add_argument("--sampling", choices=SAMPLINGS, default="tick",
                   help="tick: the current is sampled at the tick, after the held interval (the firmware's log, "
                        "default); mean: voltage and current are means over each tick (an averaging DAQ)")
    p.add_argument("--max-rel-error", type=float, default=MAX_REL_ERROR, metavar="X",
                   help=f"refuse when a parameter's relative standard error exceeds this (default {MAX_REL_ERROR:g})")
    p.add_argument("--json", action="store_true", help="print the result as one JSON object")
    p.set_defaults(func=run)


def run(args) -> int:
    if not (math.isfinite(args.window) and args.window > 0.0):
        raise ConfigError(f"--window must be a positive number of seconds, not {args.window}")
    if not (math.isfinite(args.max_rel_error) and args.max_rel_error > 0.0):
        raise ConfigError(f"--max-rel-error must be positive, not {args.max_rel_error}")
    if args.out:
        check_output_file(args.out, "--out")
    counts = None
    if args.axis:
        from ..planners.axisfile import load_axis
        counts = load_axis(args.axis).section("encoder")["counts_per_rev"]
    log = read_log(args.log)
    ident = identify(log, args.window, args.polyorder, args.sampling, counts, args.max_rel_error)
    if args.out:
        write_axis(args.out, ident, args.axis, log, source=args.log)
    if args.json:
        out = ident.as_dict()
        if args.out:
            out["wrote"] = args.out
        print(json.dumps(out, indent=2))
        return 0
    print(f"{args.log}:")
    print(ident.report())
    print()
    print(motor_section(ident, args.log), end="")
    if args.out:
        print(f"wrote {args.out}")
    return 0
