"""Subcommands of the `emtraj` command line (see emtraj.cli)."""


def add_planner_choice(parser, regenerative_help: str, dissipative_help: str) -> None:
    """--regenerative | --dissipative into args.regen (True, False, or None: the axis'
    [drive] regenerative decides), shared by plan, gen and sim."""
    g = parser.add_mutually_exclusive_group()
    g.add_argument("--regenerative", dest="regen", action="store_const", const=True, default=None,
                   help=regenerative_help)
    g.add_argument("--dissipative", dest="regen", action="store_const", const=False, help=dissipative_help)


def add_engine_choice(parser) -> None:
    """--engine c|python into args.engine (None: the default engine of the profile, emtraj.planners),
    shared by plan, verify and bench."""
    from ..planners import ENGINES
    parser.add_argument("--engine", choices=ENGINES, default=None,
                        help="planner engine: c (firmware/plan, the default) or python (the reference)")
