"""`emtraj demo [--out DIR] [--runs 100]`: the paper's Table 4, reproduced in simulation (emtraj.rig.demo)."""
from __future__ import annotations

from ..errors import ConfigError
from ..fileio import check_output_dir
from ..rig.demo import DEFAULT_RUNS, DEFAULT_SEED, run_demo


def register(sub):
    p = sub.add_parser("demo", help="identify the simulated lab flywheel, plan the paper's five tests, run "
                       "them in the native closed loop and print Table 4 (the first command to run)",
                       description="Identification (section 7), planning, code generation, native build and "
                                   "closed-loop runs of the paper's experiment (section 8), with Table 4 and "
                                   "Figs. 9-14 written to DIR (docs/demo.md).")
    p.add_argument("--out", metavar="DIR", default="demo",
                   help="where the tables, figures, logs and identified.toml go (default: demo)")
    p.add_argument("--runs", type=int, default=DEFAULT_RUNS,
                   help=f"runs of each test, each with its own noise seed (default {DEFAULT_RUNS}, as the paper)")
    p.add_argument("--seed", type=int, default=DEFAULT_SEED, help=f"base noise seed (default {DEFAULT_SEED})")
    p.add_argument("--axis", metavar="AXIS.toml", default=None,
                   help="the simulated plant (default: examples/lab_flywheel.toml, the paper's Table 3)")
    p.add_argument("--workers", type=int, default=None, help="parallel tests (default: the number of cores)")
    p.add_argument("--no-plots", dest="plots", action="store_false", help="do not draw the figures")
    p.add_argument("--no-progress", dest="progress", action="store_false", help="no progress bar")
    p.set_defaults(func=run)


def run(args) -> int:
    if args.runs < 1 or args.runs > 100000:
        raise ConfigError(f"--runs must be in [1, 100000], not {args.runs}")
    if args.seed < 0:
        raise ConfigError(f"--seed must be non-negative, not {args.seed}")
    if args.workers is not None and args.workers < 1:
        raise ConfigError(f"--workers must be at least 1, not {args.workers}")
    check_output_dir(args.out)  # before the identification and the builds
    run_demo(args.out, args.runs, args.seed, args.axis, args.workers, args.progress, args.plots)
    return 0
