"""Entry points: plan an axis with the optimal planner its drive needs, or a baseline, with the
C engine (firmware/plan, `emtraj.planners.cengine`) or the Python reference (regenerative,
dissipative, baselines).

The default engine is the C engine for every profile (`C_PLANNERS`: the regenerative and the
dissipative optimum, the double-S and the trapezoid); engine="python" selects the Python
reference.  Either way the result is the same `Trajectory`, with its `meta` (PlanMeta) saying
which engine planned it (engine "c" or "python") and the engine's own time (solve_time_s: the
time of emtraj_plan() alone, taken inside the C library, or the Python planner's call).  What a planner returns when its own structures
fail is the one policy of `emtraj.planners.fallback`: a dissipative fallback to the
regenerative profile that reaches the regenerative bound is reported as the optimum it is
(`fallback.optimal_by_bound`), and code generation falls back from a failed dissipative plan
to the regenerative optimum (`plan_with_fallback`).
"""
from __future__ import annotations

import time
from dataclasses import replace

from ..axis.config import Axis
from ..axis.limits import Limits, Move
from ..axis.model import Motor
from ..errors import PlannerError
from ..motion.trajectory import Trajectory
from .baselines import plan_double_s, plan_trapezoid
from .cengine import plan_c
from .dissipative import plan_dissipative
from .fallback import optimal_by_bound
from .regenerative import plan_regenerative

PROFILES = ("optimal", "trapezoid", "double-s")
ENGINES = ("c", "python")
# The planners (Trajectory.planner names) of each engine.
PLANNERS = ("regenerative", "dissipative", "double-s", "trapezoid")
C_PLANNERS = ("regenerative", "dissipative", "double-s", "trapezoid")
DEFAULT_TAU_A = 0.2


def planner_name(axis: Axis, regenerative: bool | None = None, profile: str = "optimal") -> str:
    """The planner a profile of this axis needs: "regenerative", "dissipative", "double-s" or
    "trapezoid".  `regenerative` overrides `[drive] regenerative`."""
    if profile in ("trapezoid", "double-s"):
        return profile
    if profile != "optimal":
        raise ValueError(f"unknown profile {profile!r}")
    return "regenerative" if (axis.regenerative if regenerative is None else regenerative) else "dissipative"


def default_engine(planner: str) -> str:
    """The engine that plans `planner` when none is asked for (module doc)."""
    return "c" if planner in C_PLANNERS else "python"


def plan(axis: Axis, regenerative: bool | None = None, profile: str = "optimal",
         engine: str | None = None) -> Trajectory:
    """Plan the axis' move.  `regenerative` overrides `[drive] regenerative`; `engine` is "c",
    "python" or None (the default engine of the profile, see the module doc)."""
    return plan_move(axis.motor, axis.limits, axis.move, planner_name(axis, regenerative, profile), engine,
                     axis.tau_a)


def plan_move(motor: Motor, limits: Limits, move: Move, planner: str, engine: str | None = None,
              tau_a: float = DEFAULT_TAU_A) -> Trajectory:
    """Plan one move with `planner` (one of PLANNERS) on `engine` (see `plan`)."""
    if planner not in PLANNERS:
        raise ValueError(f"unknown planner {planner!r}")
    eng = default_engine(planner) if engine is None else engine
    if eng == "c":
        if planner not in C_PLANNERS:
            raise PlannerError(f"the C engine does not plan the {planner} profile yet "
                               f"(it plans {', '.join(C_PLANNERS)}): use the Python reference, --engine python")
        return optimal_by_bound(plan_c(motor, limits, move, planner, tau_a))
    if eng != "python":
        raise ValueError(f"unknown engine {eng!r} (one of {', '.join(ENGINES)})")
    fn = _python_planner(planner)
    t0 = time.perf_counter()
    traj = fn(motor, limits, move, tau_a) if planner == "trapezoid" else fn(motor, limits, move)
    solve_time = time.perf_counter() - t0
    traj.meta = replace(traj.meta, engine="python", solve_time_s=solve_time)
    return optimal_by_bound(traj)


def plan_with_fallback(axis: Axis, regenerative: bool | None = None, profile: str = "optimal",
                       fallback: bool = True) -> tuple[Trajectory, str]:
    """The axis' planned move (`plan`), and a note ('' unless a fallback happened): the last
    rule of the fallback policy (`emtraj.planners.fallback`), for code generation.

    When the axis' own planner is the dissipative one and it fails with a PlannerError, and the
    caller did not ask for it explicitly (`regenerative` None) and allows the `fallback`, the
    regenerative optimum is planned instead and the note says so (the generated files carry it
    in their banner and in EMTRAJ_TRAJ_FALLBACK)."""
    try:
        return plan(axis, regenerative, profile), ""
    except PlannerError as exc:
        dissipative = profile == "optimal" and not (axis.regenerative if regenerative is None else regenerative)
        if not (fallback and dissipative and regenerative is None):
            raise
        note = f"the dissipative planner failed ({exc}); generated the regenerative optimum instead"
        return plan(axis, True, profile), note


def _python_planner(planner: str):
    if planner == "regenerative":
        return plan_regenerative
    if planner == "dissipative":
        return plan_dissipative
    return plan_double_s if planner == "double-s" else plan_trapezoid
