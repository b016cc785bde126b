"""The baselines the optimum is compared with, planned and reported like it.

* `plan_trapezoid`: the symmetric trapezoidal velocity law with acceleration
  ratio tau_a (acceleration time / duration; 0.2 is the paper's test 5 and a
  common servo default).  It has acceleration steps (unbounded jerk) and
  ignores every limit: `trapezoid_breaches` says which it breaks, and a
  saving against it is claimed only when it breaks none.
* `plan_double_s`: the 7-segment jerk-limited double-S that takes exactly the
  given duration under the given limits.  It keeps amax and jmax and lowers
  the cruise velocity V until T(V) = D/V + Ta(V) equals the duration (see
  `emtraj.motion.tmin`); T is strictly decreasing in V, so brentq finds the unique V.
  It is feasible under the same limits, so the optimum can never cost more.
"""
from __future__ import annotations

import math

from scipy.optimize import brentq

from ..axis.limits import Limits, Move
from ..axis.model import Motor
from ..errors import ConfigError, InfeasibleError
from ..motion.arcs import ArcKind
from ..motion.profile import Segment, chain_arcs, finish, hold_trajectory, require_feasible, to_world
from ..motion.tmin import accel_phase_time, double_s_duration, peak_velocity_no_cruise
from ..motion.trajectory import Trajectory, switch_times


def plan_trapezoid(motor: Motor, limits: Limits, move: Move, tau_a: float = 0.2) -> Trajectory:
    if not 0.0 < tau_a <= 0.5:
        raise ConfigError(f"trapezoid acceleration ratio tau_a must be in (0, 0.5], not {tau_a:g}")
    D, tf = abs(move.distance), move.duration
    if D == 0.0:
        return hold_trajectory(motor, limits, move, "trapezoid")
    Ta = tau_a * tf
    V = D / (tf - Ta)
    A = V / Ta
    segs = [Segment(ArcKind.ACCEL, Ta, 0.0, A), Segment(ArcKind.CRUISE, tf - 2.0 * Ta, 0.0, 0.0),
            Segment(ArcKind.DECEL, Ta, 0.0, -A)]
    arcs = to_world(chain_arcs(segs), move)
    tm = require_feasible(limits, move) if D > 0 else 0.0
    traj = Trajectory(arcs, motor, limits, move, "trapezoid", f"trapezoid, tau_a = {tau_a:g}", tm,
                      switch_times=switch_times(arcs))
    return finish(traj, check_limits=False)


def limit_breaches(traj: Trajectory, tol: float = 1e-9, unbounded_jerk: bool = False) -> list[dict]:
    """The limits a profile breaks, each {"limit", "peak", "limit_value", "excess_percent"}.

    Velocity and acceleration count past a relative `tol`.  A profile with `unbounded_jerk`
    (the trapezoid: its acceleration steps) breaks any finite jerk limit (peak None,
    excess_percent None); the other profiles hold the jerk limit by construction."""
    if traj.move.distance == 0.0:
        return []
    out = []
    pk = traj.peaks()
    for name in ("velocity", "acceleration"):
        lim = getattr(traj.limits, name)
        if math.isfinite(lim) and pk[name] > lim * (1.0 + tol):
            out.append({"limit": name, "peak": pk[name], "limit_value": lim,
                        "excess_percent": 100.0 * (pk[name] / lim - 1.0)})
    if unbounded_jerk and math.isfinite(traj.limits.jerk):
        out.append({"limit": "jerk", "peak": None, "limit_value": traj.limits.jerk, "excess_percent": None})
    return out


def trapezoid_breaches(traj: Trajectory, tol: float = 1e-9) -> list[dict]:
    """The limits a trapezoid breaks (`limit_breaches` with its unbounded jerk)."""
    return limit_breaches(traj, tol, unbounded_jerk=True)


def double_s_phases(limits: Limits, D: float, tf: float):
    """The double-S of distance D > 0 that takes exactly tf (jmax, amax kept; V solved):
    (V, tj, tp, ta) = peak velocity, jerk-ramp time, acceleration plateau, accel phase."""
    amax, jmax = limits.acceleration, limits.jerk
    v_hi = min(limits.velocity, peak_velocity_no_cruise(D, amax, jmax))
    f = lambda V: double_s_duration(D, V, amax, jmax) - tf  # noqa: E731
    V = v_hi if f(v_hi) >= 0.0 else brentq(f, D / tf, v_hi, xtol=1e-15 * v_hi, rtol=8.9e-16)
    tj, tp = accel_ramps(V, amax, jmax)
    return V, tj, tp, accel_phase_time(V, amax, jmax)


def accel_ramps(V: float, amax: float, jmax: float):
    """(tj, tp): the jerk-ramp time and the acceleration plateau of the double-S's
    acceleration from rest to V (jerk up tj, amax for tp, jerk down tj)."""
    if math.isinf(jmax):
        return 0.0, V / amax
    if math.isinf(amax) or V * jmax < amax * amax:
        return math.sqrt(V / jmax), 0.0
    return amax / jmax, V / amax - amax / jmax


def plan_double_s(motor: Motor, limits: Limits, move: Move) -> Trajectory:
    tm = require_feasible(limits, move)
    D, tf = abs(move.distance), move.duration
    if D == 0.0:
        return hold_trajectory(motor, limits, move, "double-s")
    amax, jmax = limits.acceleration, limits.jerk
    if math.isinf(amax) and math.isinf(jmax):
        raise InfeasibleError("a double-S profile needs an acceleration or a jerk limit")
    V, tj, tp, ta = double_s_phases(limits, D, tf)
    tv = max(tf - 2.0 * ta, 0.0)
    if math.isinf(jmax):
        segs = [Segment(ArcKind.ACCEL, tp, 0.0, amax), Segment(ArcKind.CRUISE, tv, 0.0, 0.0),
                Segment(ArcKind.DECEL, tp, 0.0, -amax)]
    else:
        segs = [Segment(ArcKind.JERK_UP, tj, jmax), Segment(ArcKind.ACCEL, tp, 0.0),
                Segment(ArcKind.JERK_DOWN, tj, -jmax), Segment(ArcKind.CRUISE, tv, 0.0),
                Segment(ArcKind.JERK_DOWN, tj, -jmax), Segment(ArcKind.DECEL, tp, 0.0),
                Segment(ArcKind.JERK_UP, tj, jmax)]
    arcs = to_world(chain_arcs(segs), move)
    traj = Trajectory(arcs, motor, limits, move, "double-s", f"double-S, V = {V:.6g} rad/s", tm,
                      switch_times=switch_times(arcs))
    return finish(traj)
