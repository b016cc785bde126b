"""Minimum duration of a rest-to-rest move and the double-S family.

Biagiotti & Melchiorri (2008), section 3.4: with jerk, acceleration and
velocity limits, the fastest rest-to-rest move is the 7-segment double-S.
Written by its peak velocity V: the acceleration phase lasts

    Ta(V) = V/amax + amax/jmax    if V jmax >= amax^2 (amax is reached)
            2 sqrt(V/jmax)        otherwise,

covers V Ta(V)/2 (it is point-symmetric about its midpoint), and so a move of
length D with peak V lasts  T(V) = D/V + Ta(V).  T is decreasing in V, so the
minimum time takes the largest feasible V: vmax, or the V for which the
cruise vanishes (V Ta(V) = D).  Infinite limits are handled as limits of
these formulas (amax = inf: Ta = 2 sqrt(V/jmax); jmax = inf: Ta = V/amax).
"""
from __future__ import annotations

import math


def accel_phase_time(V: float, amax: float, jmax: float) -> float:
    """Ta(V), s: duration of a rest-to-V jerk-limited acceleration phase."""
    if V <= 0.0:
        return 0.0
    if math.isinf(jmax):
        return 0.0 if math.isinf(amax) else V / amax
    if math.isinf(amax) or V * jmax < amax * amax:
        return 2.0 * math.sqrt(V / jmax)
    return V / amax + amax / jmax


def peak_velocity_no_cruise(D: float, amax: float, jmax: float) -> float:
    """The V at which V Ta(V) = D (the double-S without a cruise phase)."""
    if math.isinf(jmax) and math.isinf(amax):
        return math.inf
    if math.isinf(jmax):
        return math.sqrt(D * amax)
    if not math.isinf(amax):
        t1 = amax / jmax
        # amax reached: V^2/amax + V t1 - D = 0
        V = 0.5 * amax * (-t1 + math.sqrt(t1 * t1 + 4.0 * D / amax))
        if V * jmax >= amax * amax:
            return V
    # V * 2 sqrt(V/jmax) = D
    return (0.5 * D * math.sqrt(jmax)) ** (2.0 / 3.0)


def double_s_duration(D: float, V: float, amax: float, jmax: float) -> float:
    """T(V) = D/V + Ta(V) for a cruise velocity V <= the no-cruise peak."""
    return D / V + accel_phase_time(V, amax, jmax)


def tmin(D: float, vmax: float, amax: float, jmax: float) -> float:
    """Minimum duration, s, of a rest-to-rest move of length |D| (0 if unlimited)."""
    D = abs(D)
    if D == 0.0:
        return 0.0
    V = min(vmax, peak_velocity_no_cruise(D, amax, jmax))
    if math.isinf(V):
        return 0.0
    return double_s_duration(D, V, amax, jmax)
