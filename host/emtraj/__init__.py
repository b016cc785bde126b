"""emtraj: minimum-energy point-to-point moves for a 1-DOF servo axis.

Python API (stable): `emtraj.plan(axis) -> Trajectory`, with
`Trajectory.sample(t)`, `.energy(regenerative)` and `.arcs`.
"""
from .config import Axis, load_axis
from .errors import ConfigError, EmtrajError, InfeasibleError, PlannerError
from .model import Motor, PowerCoefficients
from .planner import plan
from .trajectory import Limits, Move, Trajectory

__version__ = "0.1.0"

__all__ = ["Axis", "ConfigError", "EmtrajError", "InfeasibleError", "Limits", "Motor", "Move",
           "PlannerError", "PowerCoefficients", "Trajectory", "load_axis", "plan", "__version__"]
