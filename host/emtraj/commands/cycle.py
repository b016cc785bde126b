"""`emtraj cycle CYCLE.toml`: split a machine cycle's time among its moves for least energy.

Prints each step's duration, t_min, energy and marginal energy, the cycle total, and the
saving against equal move durations and against every move at its t_min plus an equal
share of the slack (emtraj.rig.cycle; the method in docs/method.md, "Machine cycles").
"""
from __future__ import annotations

import json

from ..rig.cycle import allocate, allocation_table, load_cycle
from . import add_engine_choice, add_planner_choice


def register(sub):
    p = sub.add_parser("cycle", help="split a machine cycle's time among its moves for least energy",
                       description="Plan a cycle file ([cycle] start and cycle_time, [[cycle.step]] moves "
                                   "and dwells): each move's duration for the least total energy.")
    p.add_argument("cycle", help="cycle file (TOML: the axis sections, then [cycle] and [[cycle.step]])")
    add_planner_choice(p, "least energy with regeneration (the integral of P)",
                       "least energy without regeneration (the integral of max(P, 0))")
    add_engine_choice(p)
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=run)


def run(args) -> int:
    cycle = load_cycle(args.cycle)
    alloc = allocate(cycle, args.regen, args.engine)
    if args.json:
        print(json.dumps(alloc.as_dict(), indent=2))
    else:
        print(allocation_table(alloc))
    return 0
