"""Errors that the command line turns into one line on stderr and exit status 2."""


class EmtrajError(Exception):
    """Base class: a user-facing problem (bad input, infeasible move, missing tool)."""


class ConfigError(EmtrajError):
    """The axis file is malformed, incomplete or physically meaningless."""


class InfeasibleError(EmtrajError):
    """No profile can meet the move under the limits (e.g. duration <= t_min)."""


class PlannerError(EmtrajError):
    """The planner could not produce a profile that passes its own checks."""


class DriveLimitError(EmtrajError):
    """The planned move needs more voltage or current than the axis' drive gives."""


class OutputError(EmtrajError):
    """An output (a file, a folder, stdout) cannot be written."""
