"""Entry points: plan an axis with the optimal planner its drive needs, or a baseline."""
from __future__ import annotations

from .baselines import plan_double_s, plan_trapezoid
from .config import Axis
from .regen import plan_regenerative
from .trajectory import Trajectory

PROFILES = ("optimal", "trapezoid", "double-s")


def plan(axis: Axis, regenerative: bool | None = None, profile: str = "optimal") -> Trajectory:
    """Plan the axis' move.  `regenerative` overrides `[drive] regenerative`."""
    if profile == "trapezoid":
        return plan_trapezoid(axis.motor, axis.limits, axis.move, axis.tau_a)
    if profile == "double-s":
        return plan_double_s(axis.motor, axis.limits, axis.move)
    if profile != "optimal":
        raise ValueError(f"unknown profile {profile!r}")
    regen = axis.regenerative if regenerative is None else regenerative
    if regen:
        return plan_regenerative(axis.motor, axis.limits, axis.move)
    from .dissip import plan_dissipative
    return plan_dissipative(axis.motor, axis.limits, axis.move)
