"""The axis' hard limits and the move asked of it (rest to rest, SI units)."""
from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class Limits:
    """Hard limits (absolute values); math.inf means no limit."""

    velocity: float = math.inf  # rad/s
    acceleration: float = math.inf  # rad/s^2
    jerk: float = math.inf  # rad/s^3


@dataclass(frozen=True)
class Move:
    start: float  # rad
    end: float  # rad
    duration: float  # s

    @property
    def distance(self) -> float:
        return self.end - self.start

    @property
    def direction(self) -> int:
        return 1 if self.end >= self.start else -1
