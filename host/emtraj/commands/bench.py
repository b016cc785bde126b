"""`emtraj bench [--problems N] [--seed S] [--referee K] [--engine c|python] [--compare C]
[--out DIR] [--json]`: the performance report.

Plans N seeded random problems both ways, measures boundary conditions,
limits, energy (against the baselines and, on K problems, the referee) and
latency, times the C engine and the Python reference side by side on the
same plans (emtraj.verify.bench), and writes DIR/bench.md and DIR/bench.json
(emtraj.verify.benchreport).
"""
from __future__ import annotations

import os
import shlex
import sys

from ..errors import ConfigError
from ..fileio import check_output_dir
from . import add_engine_choice


def register(sub):
    from ..verify.bench import DEFAULT_COMPARE, DEFAULT_JOBS, DEFAULT_PROBLEMS, DEFAULT_REFEREE, DEFAULT_SEED
    p = sub.add_parser("bench", help="benchmark both planners on seeded random problems (one report)",
                       description="Plan N seeded random feasible problems both ways; report success, "
                                   "boundary-condition and limit errors, the energy against the baselines "
                                   "and the referee, latency by planner case next to the paper's Table 2, "
                                   "and throughput.  Writes DIR/bench.md and DIR/bench.json.")
    p.add_argument("--problems", type=int, default=DEFAULT_PROBLEMS, metavar="N",
                   help=f"number of problems (default {DEFAULT_PROBLEMS})")
    p.add_argument("--seed", type=int, default=DEFAULT_SEED, metavar="S",
                   help=f"first seed; the problems are seeds S .. S+N-1 (default {DEFAULT_SEED})")
    p.add_argument("--referee", type=int, default=DEFAULT_REFEREE, metavar="K",
                   help=f"problems also solved by the referee, both accountings (default {DEFAULT_REFEREE}; "
                        "needs casadi)")
    p.add_argument("--jobs", type=int, default=None, metavar="J",
                   help=f"worker processes (default {DEFAULT_JOBS}, at most the core count)")
    add_engine_choice(p)
    p.add_argument("--compare", type=int, default=DEFAULT_COMPARE, metavar="C",
                   help=f"problems (evenly spaced) also planned on the other engine, timed side by side "
                        f"(default {DEFAULT_COMPARE})")
    p.add_argument("--out", default="out", metavar="DIR", help="where bench.md and bench.json go (default: out)")
    p.add_argument("--json", action="store_true", help="print the report as one JSON object")
    p.add_argument("--quiet", action="store_true", help="no progress on stderr")
    p.set_defaults(func=run)


def run(args) -> int:
    from ..verify import bench, benchreport
    if not 1 <= args.problems <= 10_000_000:
        raise ConfigError(f"--problems must be in [1, 10000000], not {args.problems}")
    if args.seed < 0:
        raise ConfigError(f"--seed must be non-negative, not {args.seed}")
    if args.referee < 0:
        raise ConfigError(f"--referee must be zero or positive, not {args.referee}")
    if args.compare < 0:
        raise ConfigError(f"--compare must be zero or positive, not {args.compare}")
    jobs = args.jobs if args.jobs is not None else min(bench.DEFAULT_JOBS, os.cpu_count() or 1)
    if jobs < 1:
        raise ConfigError(f"--jobs must be positive, not {jobs}")
    check_output_dir(args.out)  # before minutes of planning
    command = "emtraj bench " + " ".join(shlex.quote(a) for a in _argv(args))
    rep = bench.run_bench(args.problems, args.seed, args.referee, jobs, quiet=args.quiet, command=command.strip(),
                          engine=args.engine, compare=args.compare)
    files = benchreport.write_report(rep, args.out)
    if args.json:
        print(benchreport.public_json(rep))
    else:
        print("\n".join(benchreport.summary_lines(rep)))
        print("wrote " + ", ".join(files))
    if not args.quiet and args.json:
        print("emtraj bench: wrote " + ", ".join(files), file=sys.stderr)
    return 0


def _argv(args):
    out = ["--problems", str(args.problems), "--seed", str(args.seed), "--referee", str(args.referee)]
    if args.jobs is not None:
        out += ["--jobs", str(args.jobs)]
    if args.engine is not None:
        out += ["--engine", args.engine]
    from ..verify.bench import DEFAULT_COMPARE
    if args.compare != DEFAULT_COMPARE:
        out += ["--compare", str(args.compare)]
    if args.out != "out":
        out += ["--out", args.out]
    if args.json:
        out.append("--json")
    return out
