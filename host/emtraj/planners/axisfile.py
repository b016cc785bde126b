"""The axis file read whole: the validated axis (emtraj.axis.config), with a
`[move] duration = "auto"` resolved to the duration of least energy, which takes the planner
(emtraj.planners.duration)."""
from __future__ import annotations

from dataclasses import replace
from pathlib import Path

from ..axis.config import Axis, parse_axis, read_toml
from ..axis.limits import Move
from .duration import resolve_auto_duration


def axis_from_dict(data: dict, source: bytes = b"", path: Path | None = None) -> Axis:
    """The axis of a TOML document; ConfigError with one line on any problem."""
    axis = parse_axis(data, source, path)
    mv = axis.sections["move"]
    if mv["duration"] != "auto":
        return axis
    # the duration of least energy for the drive's accounting
    move = axis.move
    choice = resolve_auto_duration(axis.motor, axis.limits, move.start, move.end, axis.regenerative,
                                   mv["max_duration"])
    mv["duration"] = choice.duration
    return replace(axis, move=Move(move.start, move.end, choice.duration), duration_choice=choice)


def load_axis(path) -> Axis:
    """Read and validate an axis file; ConfigError with one line on any problem."""
    data, raw = read_toml(path)
    return axis_from_dict(data, raw, Path(path))
