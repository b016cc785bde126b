"""emtraj: minimum-energy point-to-point moves for a 1-DOF servo axis.

Python API (stable): `emtraj.plan(axis) -> Trajectory`, with
`Trajectory.sample(t)`, `.energy(regenerative)` and `.arcs`.
"""
from .axis.config import Axis
from .axis.limits import Limits, Move
from .axis.model import Motor, PowerCoefficients
from .errors import ConfigError, EmtrajError, InfeasibleError, PlannerError
from .motion.trajectory import Trajectory
from .planners import plan
from .planners.axisfile import load_axis

__version__ = "0.1.0"

__all__ = ["Axis", "ConfigError", "EmtrajError", "InfeasibleError", "Limits", "Motor", "Move",
           "PlannerError", "PowerCoefficients", "Trajectory", "load_axis", "plan", "__version__"]
