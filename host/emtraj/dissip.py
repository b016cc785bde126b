"""The dissipative planner (paper section 4) -- under construction."""
from .errors import PlannerError


def plan_dissipative(motor, limits, move):
    raise PlannerError("the dissipative planner is not available yet: use --regenerative")
