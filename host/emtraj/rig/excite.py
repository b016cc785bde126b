"""The identification excitation: a jerk-limited velocity staircase, run by the firmware unchanged.

Section 7 of the paper fits two linear regressions (Eqs. 50-55):

    v_a = Ra i_a + kt w            (electrical, La neglected)
    tau = kt i_a = I a + F w + C   (mechanical)

Each is identifiable only when its regressor columns are not collinear over
the log: the current must vary independently of the velocity (so Ra and kt
separate), the acceleration must be large against its noise (I), and the
velocity must span a wide range at nonzero speed (F against C).  A single
rest-to-rest move is poor at the last point: its cruise sits at one
velocity.

The excitation is therefore a *staircase* of velocity levels, each held for a
cruise and joined by jerk-limited transitions (jerk ramp, constant
acceleration, jerk ramp: the double-S's acceleration phase) whose
accelerations also vary from step to step, both up and down, so that the
acceleration is uncorrelated with the velocity.  It stays inside the axis'
limits (velocity, acceleration, jerk; a default fraction of the drive's
voltage where a limit is absent), and it never reverses in the default,
one-direction form: the constant torque C of Eq. 53 is then one number
(Coulomb friction + gravity, as the planner's model uses it).  With
`bidirectional=True` the mirrored staircase follows and brings the axis back
to its start (for an axis with limited travel); `emtraj.rig.identify` then fits
the Coulomb part and the gravity part separately.

Designed from the axis: the velocity and acceleration come from the limits
and the drive, and the jerk is lowered so that the shortest transition (the
smallest velocity step, a triangle of acceleration when the jerk limits it)
has jerk ramps of at least MIN_RAMP_S: J <= dv_min / MIN_RAMP_S^2.  On a slow
axis that is already so (the lab flywheel: dv_min = 19.5 rad/s allows 12,000
rad/s^3 against its 8,000).  A fast axis reaches its acceleration limit in a
few ms (the 400 W servo of examples/servo_400w.toml: 3000 rad/s^2 at 1e5
rad/s^3, 9 rad/s steps in 19 ms): there the identification's filtered
acceleration and torque disagree at every corner, and I came out 3 % low
(noise-free, at its 20 kHz period); with the ramps stretched (J = 5600
rad/s^3, peaks near 500 rad/s^2) every parameter is within 0.05 %.

The staircase is an ordinary `Trajectory` of constant-jerk arcs (k = 0), so
`emtraj.codegen` renders it in either mode and the firmware (the native
simulator or the Teensy) runs it with no change: `emtraj sim AXIS --excite`,
`emtraj flash --gen AXIS --excite`.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..axis.config import Axis
from ..axis.limits import Move
from ..errors import EmtrajError
from ..motion.arcs import ArcKind
from ..motion.profile import Segment, chain_arcs
from ..motion.trajectory import Trajectory

# Velocity levels (fractions of the excitation's peak velocity) and the
# acceleration of each transition into them (fractions of its peak
# acceleration); the last acceleration is the final stop.  The order mixes
# large and small steps up and down, and each level differs from the others.
LEVELS = (0.15, 1.0, 0.45, 0.8, 0.25, 0.65, 0.95, 0.35, 0.55)
ACCELS = (1.0, 0.55, 0.8, 0.4, 1.0, 0.6, 0.45, 0.9, 0.7, 0.85)
CRUISE_S = 0.5  # s at each level
REST_S = 0.25  # s at rest before and after
REPEATS = 4
# Without a limit: the peak velocity and acceleration use these fractions of the drive's voltage.
VOLTAGE_FRACTION_VEL = 0.45  # back-EMF at the peak velocity
VOLTAGE_FRACTION_ACC = 0.25  # Ra I a / kt at the peak acceleration
JERK_TIME_S = 0.04  # without a jerk limit: the jerk ramps take this long at the peak acceleration
PEAK_VOLTAGE_FRACTION = 0.8  # the model's peak motor voltage must stay below this fraction of the drive's
# Every jerk ramp lasts at least this long: 0.8 of emtraj.rig.identify's default 50 ms filter window.
# The Savitzky-Golay derivative that gives the acceleration is exact where the velocity is a cubic
# over the window; a corner of the acceleration inside the window is not, and a transition whose
# ramps are shorter than the window biases I (module doc, "Designed from the axis").
MIN_RAMP_S = 0.04


@dataclass(frozen=True)
class ExcitationSpec:
    levels: tuple = LEVELS
    accels: tuple = ACCELS
    cruise: float = CRUISE_S
    rest: float = REST_S
    repeats: int = REPEATS  # both ways: half of them in each direction
    bidirectional: bool = False


def _drive_voltage(axis: Axis) -> float:
    drv = axis.section("drive")
    return min(drv["supply_voltage"], drv["reference_limit"] * drv["gain"])


def excitation_peaks(axis: Axis) -> tuple[float, float, float]:
    """(V, A, J): the excitation's peak velocity, acceleration and jerk (within the limits)."""
    m, lim = axis.motor, axis.limits
    vdrive = _drive_voltage(axis)
    v = min(lim.velocity, VOLTAGE_FRACTION_VEL * vdrive / m.torque_constant)
    a = min(lim.acceleration, VOLTAGE_FRACTION_ACC * vdrive * m.torque_constant / (m.resistance * m.inertia))
    j = lim.jerk if math.isfinite(lim.jerk) else a / JERK_TIME_S
    return v, a, j


def _transition(dv: float, amax: float, jmax: float) -> list:
    """Constant-jerk segments that change the velocity by dv at rest acceleration at both ends."""
    s = 1.0 if dv >= 0 else -1.0
    dv = abs(dv)
    if dv == 0.0:
        return []
    if dv * jmax >= amax * amax:
        tj, tp = amax / jmax, dv / amax - amax / jmax
    else:
        tj, tp = math.sqrt(dv / jmax), 0.0
    rise, level, fall = ((ArcKind.JERK_UP, ArcKind.ACCEL, ArcKind.JERK_DOWN) if s > 0 else
                         (ArcKind.JERK_DOWN, ArcKind.DECEL, ArcKind.JERK_UP))
    return [Segment(rise, tj, s * jmax), Segment(level, tp, 0.0), Segment(fall, tj, -s * jmax)]


def _segments(spec: ExcitationSpec, V: float, A: float, J: float, direction: float, repeats: int) -> list:
    if len(spec.accels) != len(spec.levels) + 1:
        raise EmtrajError("an excitation needs one acceleration per level and one for the final stop")
    segs = []
    for _ in range(repeats):
        v_prev = 0.0
        for lev, acc in zip(spec.levels, spec.accels):
            segs += _transition(direction * lev * V - v_prev, acc * A, J)
            segs.append(Segment(ArcKind.CRUISE, spec.cruise, 0.0))
            v_prev = direction * lev * V
        segs += _transition(-v_prev, spec.accels[-1] * A, J)
        segs.append(Segment(ArcKind.HOLD, spec.rest, 0.0))
    return segs


@dataclass(frozen=True)
class ExcitationDesign:
    """The peaks an excitation was designed with (module doc)."""
    peak_velocity: float  # rad/s, the top level
    peak_acceleration: float  # rad/s^2, the largest a transition reaches
    jerk: float  # rad/s^3, of every transition
    bidirectional: bool  # half the repeats in each direction
    repeats: int  # staircases per direction


@dataclass
class Excitation(Trajectory):
    """A Trajectory that may reverse: its power uses Coulomb friction with the sign of the velocity.

    The planners' Trajectory evaluates power in one move frame (C with the sign
    of the move); the excitation goes both ways, so `power_at` and `energy` use
    tau = I a + F v + Cc sgn(v) + G (Cc = C - G) and integrate numerically.
    They only fill the informational energies of the generated header and of
    the simulation report.  `design` holds the peaks it was designed with.
    """

    design: ExcitationDesign | None = None

    def power_at(self, vel, acc):
        m = self.motor
        vel, acc = np.asarray(vel, dtype=float), np.asarray(acc, dtype=float)
        cc = m.constant_torque - m.gravity_torque
        tau = m.inertia * acc + m.viscous_friction * vel + cc * np.sign(vel) + m.gravity_torque
        return tau * (vel + (m.resistance / m.torque_constant ** 2) * tau)

    def energy(self, regenerative: bool) -> float:
        key = "regen" if regenerative else "no_regen"
        cache = self._energy  # Trajectory's private cache of energy()
        if key not in cache:
            n = max(2001, int(self.duration / 1e-4) + 1)
            t = np.linspace(0.0, self.duration, n)
            s = self.sample(t)
            p = self.power_at(s.vel, s.acc)
            if not regenerative:
                p = np.maximum(p, 0.0)
            cache[key] = float(np.trapezoid(p, t))
        return cache[key]


def excitation(axis: Axis, spec: ExcitationSpec | None = None) -> Excitation:
    """The identification excitation for this axis (module doc), starting at [move] start."""
    spec = spec or ExcitationSpec()
    if not (spec.repeats >= 1 and spec.cruise > 0.0 and spec.rest >= 0.0 and spec.levels
            and all(0.0 < x <= 1.0 for x in tuple(spec.levels) + tuple(spec.accels))):
        raise EmtrajError("an excitation needs levels and accelerations in (0, 1], a positive cruise "
                          "and at least one repeat")
    V, A, J = excitation_peaks(axis)
    if not all(math.isfinite(x) and x > 0.0 for x in (V, A, J)):
        raise EmtrajError(f"cannot size the excitation (peak velocity {V:g}, acceleration {A:g}, jerk {J:g})")
    m = axis.motor
    vdrive = _drive_voltage(axis)
    for _ in range(20):  # keep the model's peak motor voltage inside the drive's range
        u_peak = m.torque_constant * V + m.resistance / m.torque_constant * (
            m.inertia * A + m.viscous_friction * V + abs(m.constant_torque) + abs(m.gravity_torque))
        if u_peak <= PEAK_VOLTAGE_FRACTION * vdrive:
            break
        V, A = 0.8 * V, 0.8 * A
    else:
        raise EmtrajError(f"the drive's {vdrive:g} V cannot move this axis for an excitation "
                          "(check [drive] and [motor])")
    # designed from the axis: the shortest transition's jerk ramps last at least MIN_RAMP_S (module doc)
    steps = [abs(b - a) for a, b in zip((0.0,) + tuple(spec.levels), tuple(spec.levels) + (0.0,))]
    J = min(J, min(steps) * V / MIN_RAMP_S ** 2)
    # the acceleration each transition reaches: its own, or the triangle's peak when the jerk limits it
    accels = [min(f * A, math.sqrt(dv * V * J)) for dv, f in zip(steps, spec.accels)]
    # both ways: half the repeats in each direction (the same length of log)
    reps = max(1, spec.repeats // 2) if spec.bidirectional else spec.repeats
    segs = [Segment(ArcKind.HOLD, spec.rest, 0.0)] + _segments(spec, V, A, J, 1.0, reps)
    if spec.bidirectional:
        segs += _segments(spec, V, A, J, -1.0, reps)
    arcs = chain_arcs(segs, p=axis.move.start)
    duration = arcs[-1].t1
    end = arcs[-1].end_state()[0]
    if spec.bidirectional:
        end = axis.move.start  # the mirrored half returns exactly (rounding aside)
    move = Move(axis.move.start, end, duration)
    case = (f"identification excitation: {len(spec.levels)} velocity levels up to {V:.4g} rad/s, "
            f"accelerations up to {max(accels):.4g} rad/s^2, jerk {J:.4g} rad/s^3, x{reps}"
            + (", both directions" if spec.bidirectional else ""))
    return Excitation(arcs, m, axis.limits, move, "excitation", case, 0.0,
                      switch_times=[a.t0 for a in arcs[1:]],
                      design=ExcitationDesign(V, max(accels), J, spec.bidirectional, reps))

