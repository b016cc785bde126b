"""Seeded random planning problems over wide ranges (tests and `emtraj bench`).

Motors span small hobby motors to kW servos (log-uniform I, F, C, Ra, kt);
some problems have F = 0 or C = 0, some a hoist (gravity part of C); each
limit is on or off (at least one on, so that t_min > 0); durations are
between `tf_lo` and `tf_hi` times t_min; moves go both ways.

`random_problem(seed)` with its defaults is what the tests were written
against: keep its stream of draws unchanged (new options only change the
draws when they are not at their defaults).  `bench_problem(seed)` is the
problem of `emtraj bench`: durations from 1.0001 to 20 t_min, the
margin tf/t_min - 1 log-uniform so that moves close to t_min (where the
limits switch the structure) are as common as slow ones.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..axis.limits import Limits, Move
from ..axis.model import Motor
from ..motion.tmin import tmin


@dataclass(frozen=True)
class Problem:
    seed: int
    motor: Motor
    limits: Limits
    move: Move


def _logu(rng, lo, hi):
    return float(math.exp(rng.uniform(math.log(lo), math.log(hi))))


# `emtraj bench`: durations from 1.0001 to 20 t_min
BENCH_TF_LO = 1.0001
BENCH_TF_HI = 20.0
SPACINGS = ("ratio", "margin")


def random_problem(seed: int, tf_lo: float = 1.01, tf_hi: float = 10.0, gravity: bool = True,
                   spacing: str = "ratio") -> Problem:
    """One seeded problem; tf/t_min in [tf_lo, tf_hi].

    spacing "ratio" (default): tf/t_min log-uniform; "margin": tf/t_min - 1
    log-uniform in [tf_lo - 1, tf_hi - 1] (the same draw, mapped differently).
    """
    if spacing not in SPACINGS:
        raise ValueError(f"spacing must be one of {SPACINGS}, not {spacing!r}")
    if not 1.0 < tf_lo <= tf_hi:
        raise ValueError(f"need 1 < tf_lo <= tf_hi, not {tf_lo}, {tf_hi}")
    rng = np.random.default_rng(seed)
    scale = _logu(rng, 1e-2, 1e2)  # motor size: inertia ~ 1e-6 .. 1e-2 (hobby to kW)
    I = _logu(rng, 1e-6, 1e-5) * scale ** 2
    u = rng.uniform()
    F = 0.0 if u < 0.15 else _logu(rng, 1e-4, 1e-1) * I * _logu(rng, 0.1, 100)
    kt = _logu(rng, 0.01, 0.5) * math.sqrt(scale)
    Ra = _logu(rng, 0.05, 60.0) / scale
    u = rng.uniform()
    C = 0.0 if u < 0.25 else _logu(rng, 1e-3, 0.3) * kt * 0.5
    G = 0.0
    if gravity and rng.uniform() < 0.2 and C > 0.0:
        G = float(rng.uniform(0.0, 1.0)) * C  # hoist: part of C is gravity
    motor = Motor(I, F, C, Ra, kt, G)
    vmax = _logu(rng, 20.0, 600.0)
    amax = vmax * _logu(rng, 2.0, 200.0)
    jmax = amax * _logu(rng, 5.0, 500.0)
    on = rng.uniform(size=3) < np.array([0.6, 0.8, 0.8])
    if not on.any():
        on[2] = True
    limits = Limits(vmax if on[0] else math.inf, amax if on[1] else math.inf, jmax if on[2] else math.inf)
    D = _logu(rng, 0.05, 3.0) * vmax * (1.0 if on[0] else _logu(rng, 0.2, 5.0))
    direction = 1.0 if rng.uniform() < 0.5 else -1.0
    start = float(rng.uniform(-100.0, 100.0))
    tm = tmin(D, limits.velocity, limits.acceleration, limits.jerk)
    if spacing == "ratio":
        tf = tm * _logu(rng, tf_lo, tf_hi)
    else:
        tf = tm * (1.0 + _logu(rng, tf_lo - 1.0, tf_hi - 1.0))
    return Problem(seed, motor, limits, Move(start, start + direction * D, tf))


def bench_problem(seed: int) -> Problem:
    """The problem of `emtraj bench` with this seed (see the module doc)."""
    return random_problem(seed, BENCH_TF_LO, BENCH_TF_HI, gravity=True, spacing="margin")
