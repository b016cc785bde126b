"""Helpers shared by every planner: constant-jerk chains, mirroring, frames, checks."""
from __future__ import annotations

import math
from dataclasses import replace
from typing import NamedTuple

from ..axis.limits import Limits, Move
from ..axis.model import Motor
from ..errors import InfeasibleError, PlannerError
from .arcs import ARC_KINDS, Arc, ArcKind, arc_from_start, basis, centre_scale
from .tmin import tmin as compute_tmin
from .trajectory import Trajectory

# Relative tolerance of the boundary-condition and limit checks (`finish`).
CHECK_TOL = 1e-9


class ArcFns:
    """cosh, S1, C2, S3 of `emtraj.motion.arcs` for one rate k, one at a time: the components of
    `arcs.basis` (E = `scale(h)` for an arc whose a is zero h from its ends).  The planners ask
    for several components at the same (s, E) in a row, so the last basis is kept."""

    __slots__ = ("k", "_at", "_basis")

    def __init__(self, k: float):
        self.k = k
        self._at = None  # (s, E) of _basis
        self._basis = None

    def scale(self, h):
        return centre_scale(self.k, h)

    def _get(self, s, E):
        at = (s, E)
        if at != self._at or s == 0.0:  # (0.0, E) == (-0.0, E), but S1 and S3 keep s's sign
            self._at, self._basis = at, basis(self.k, s, E)
        return self._basis

    def cosh(self, s, E=0.0):
        return self._get(s, E)[0]

    def S1(self, s, E=0.0):
        return self._get(s, E)[1]

    def C2(self, s, E=0.0):
        return self._get(s, E)[2]

    def S3(self, s, E=0.0):
        return self._get(s, E)[3]

    def T2(self, h):
        """C2(h)/S1(h) = tanh(k h/2)/k."""
        x = self.k * h
        return math.tanh(0.5 * x) / self.k if x != 0.0 else 0.5 * h


class Segment(NamedTuple):
    """One constant-jerk piece of a chain (`chain_end`, `chain_arcs`).  A plain tuple
    (kind, duration, jerk, a_jump) is read the same way."""

    kind: ArcKind  # what the piece does (move frame)
    duration: float  # s
    jerk: float  # rad/s^3, constant over the piece
    a_jump: float | None = None  # rad/s^2: the acceleration the piece starts at (a step, possible
    #                              only without a jerk limit); None: continue from the previous


def chain_end(segments, p=0.0, v=0.0, a=0.0):
    """End state (p, v, a) of constant-jerk segments (Segment, or (kind, duration, jerk, a_jump)).

    `a_jump` (or None) sets the acceleration at the segment start: an
    acceleration step, possible only without a jerk limit.
    """
    for _, d, j, a_jump in segments:
        if a_jump is not None:
            a = a_jump
        p += d * (v + d * (0.5 * a + d * j / 6.0))
        v += d * (a + 0.5 * d * j)
        a += d * j
    return p, v, a


def chain_arcs(segments, t0=0.0, p=0.0, v=0.0, a=0.0):
    """Arcs for constant-jerk segments (see chain_end); zero-length segments are dropped."""
    arcs = []
    t = t0
    for kind, d, j, a_jump in segments:
        if a_jump is not None:
            a = a_jump
        if d > 0.0:
            arcs.append(arc_from_start(kind, t, d, 0.0, p, v, a, j))
        p += d * (v + d * (0.5 * a + d * j / 6.0))
        v += d * (a + 0.5 * d * j)
        a += d * j
        t += d
    return arcs


def mirror_arc(arc: Arc, tf: float, D: float) -> Arc:
    """Time reversal t -> tf - t with p -> D - p (v, j even; a odd)."""
    kind = ArcKind(arc.kind).mirrored if arc.kind in ARC_KINDS else arc.kind
    return Arc(kind, tf - arc.t1, arc.duration, arc.k, D - arc.p, arc.v, -arc.a, arc.j)


def to_world(arcs, move: Move):
    """Move frame (positive displacement from 0) to world frame."""
    s = float(move.direction)
    return [Arc(a.kind, a.t0, a.duration, a.k, move.start + s * a.p, s * a.v, s * a.a, s * a.j)
            for a in arcs]


def require_feasible(limits: Limits, move: Move) -> float:
    """t_min of the move; InfeasibleError when the duration is at or below it."""
    D = abs(move.distance)
    tm = compute_tmin(D, limits.velocity, limits.acceleration, limits.jerk)
    if D > 0.0 and move.duration <= tm:
        active = [f"{n} {getattr(limits, n):g}" for n in ("velocity", "acceleration", "jerk")
                  if math.isfinite(getattr(limits, n))]
        raise InfeasibleError(
            f"move duration {move.duration:g} s is at or below t_min = {tm:.6g} s "
            f"for a move of {D:g} rad under the limits ({', '.join(active) or 'none'})")
    return tm


def hold_trajectory(motor: Motor, limits: Limits, move: Move, planner: str) -> Trajectory:
    """Zero-length move: the axis holds still for the whole duration.

    At rest only gravity loads the motor (Coulomb friction is static), so the
    holding torque is `gravity_torque` and the energy is Ra G^2/kt^2 * tf.
    """
    hold_motor = replace(motor, constant_torque=motor.gravity_torque)
    arcs = [Arc(ArcKind.HOLD, 0.0, move.duration, 0.0, move.start, 0.0, 0.0, 0.0)]
    return Trajectory(arcs, hold_motor, limits, move, planner, "hold", 0.0)


# Arcs are split so that k * duration <= MAX_ARC_KT: each piece then evaluates in
# the centred basis with |k s| <= 20, where cosh stays below 2.5e8 (float32-safe).
MAX_ARC_KT = 40.0
# The largest lambda * tf planned.  Stiff arcs are held scaled (`arcs.basis`), so nothing
# overflows past it; but an optimal arc over the whole move is cut into lambda tf / 40 pieces
# (generated C tables, evaluation time), and the planners are tested up to here (the bench's
# problems reach 7061; tests/motion/test_stiff.py plans 2e4 against the referee).
MAX_LAMBDA_TF = 2e4


def check_rate(k: float, tf: float) -> None:
    if k * tf > MAX_LAMBDA_TF:
        raise PlannerError(
            f"lambda * duration = {k * tf:.4g} exceeds {MAX_LAMBDA_TF:g}: viscous losses dominate "
            f"so strongly (lambda = sqrt(Q/R) = {k:.4g} 1/s) that the optimal arc would be cut into "
            f"over {MAX_LAMBDA_TF / MAX_ARC_KT:.0f} pieces, past the tested range; shorten the move "
            f"or check [motor] viscous_friction")


def split_arcs(arcs):
    out = []
    for arc in arcs:
        if arc.scale == 0.0 and arc.k * arc.duration <= MAX_ARC_KT:
            out.append(arc)
        else:
            h = 0.5 * arc.duration
            out += arc.span(arc.kind, arc.t0, -h, arc.duration, MAX_ARC_KT)
    return out


def finish(traj: Trajectory, check_limits: bool = True) -> Trajectory:
    """Split stiff arcs, then check the trajectory (end conditions, and the limits unless
    check_limits is False) before it is returned."""
    traj.arcs = split_arcs(traj.arcs)
    errs = traj.violations(CHECK_TOL, check_limits)
    if errs:
        raise PlannerError(f"{traj.planner} planner produced an invalid profile "
                           f"({traj.case}): {'; '.join(errs)}")
    return traj
