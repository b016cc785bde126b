"""Controller settings: the PID gains derived from the model, and every constant the C loop needs.

The loop (firmware/core/emtraj_ctrl.h) commands the motor voltage

    u = Ra/kt (I a + F v + C) + kt v   +   kp e + ki int(e) + kd de/dt

and the feed-forward does the work: on the nominal plant it alone tracks the
lab move to a few 1e-4 rad.  The feedback only has to correct model error and
disturbances, and it must not add losses of its own: every volt of noise it
feeds to the motor above the mechanical bandwidth is burnt as (dv)^2 / Ra.
The noise it sees is the encoder's quantisation q = 2 pi / counts; the
derivative (q / (T sqrt 6) rad/s RMS raw) dominates.

Gain derivation (pole placement).  With La neglected the plant from motor
voltage to position is

    theta / u = K / (s (tau_m s + 1)),   K = kt / (kt^2 + Ra F),   tau_m = Ra I / (kt^2 + Ra F)

and the PID u = kd s e + kp e + ki e / s gives the characteristic polynomial
tau_m s^3 + (1 + K kd) s^2 + K kp s + K ki.  Placing a triple pole at
w = 2 pi bandwidth:

    kp = 3 w^2 tau_m / K,   ki = w^3 tau_m / K,   kd = (3 w tau_m - 1) / K   (>= 0)

(if 3 w tau_m < 1 the plant's own damping is already faster: kd = 0 and a
double pole is placed with kp, ki only).

Defaults: bandwidth 3 Hz (w T = 0.019 at 1 kHz) and the derivative filtered
at 5 x the bandwidth.  The bandwidth is set by the energy, not by tracking:
the feed-forward tracks, and on the lab axis the dissipative optimum's coast
(zero torque at ~6 V of back-EMF, P ~ 0) turns every milliamp of feedback
noise into counted energy, because max(P, 0) keeps the positive half.  In
simulation (docs/firmware.md has the sweep) 3 Hz / 15 Hz adds 0.4 % to the
true E-hat of that profile; 5 Hz / 50 Hz adds 2 %; 20 Hz / 200 Hz adds 20 %
even on the regenerative optimum.  The sampled loop (ZOH plant, the
filtered-derivative PID exactly as the C runs it) is checked for stability:
`loop_poles`.
"""
from __future__ import annotations

import math
import sys
from dataclasses import asdict, dataclass

import numpy as np
from scipy.linalg import expm

from ..axis.config import Axis
from ..axis.model import Motor
from ..errors import ConfigError

DERIVATIVE_CUTOFF_FACTOR = 5.0  # default derivative filter: this times the bandwidth
# The period rule: [controller] period at most tau_m / PERIOD_RATIO (docs/method.md, "Fast axes";
# benchmarks/bench_sim.py --periods): on the 400 W servo with La = 0, the worst case, the measured
# E-hat is +2.3 % above the plan at T = tau_m, +1.2 % at tau_m / 2, +0.7 % at tau_m / 4.
PERIOD_RATIO = 2.0
ENCODER_STEP_MARGIN = 1.5  # max_encoder_step: this times the no-load speed at the supply
ENCODER_STEP_COUNTS = 2  # plus this many counts


@dataclass(frozen=True)
class Gains:
    kp: float  # V/rad
    ki: float  # V/(rad s)
    kd: float  # V s/rad


def plant_constants(motor: Motor) -> tuple[float, float]:
    """(K, tau_m): theta/u = K / (s (tau_m s + 1)), La neglected."""
    den = motor.torque_constant ** 2 + motor.resistance * motor.viscous_friction
    return motor.torque_constant / den, motor.resistance * motor.inertia / den


def recommended_period(motor: Motor) -> float:
    """The longest control period the period rule allows, rounded down to 1, 2 or 5 x 10^n s.

    The drive holds the voltage for a tick; the planned voltage ramps.  Within a
    tick the current then ramps too, by kt a T / Ra (La = 0), so where the plan
    has zero current (the dissipative coast) the current swings around zero and
    max(P, 0) counts the positive half.  That excess grows as T / tau_m; the
    inductance, which the planner's model neglects, only smooths it.
    """
    _, tau = plant_constants(motor)
    limit = tau / PERIOD_RATIO
    decade = 10.0 ** math.floor(math.log10(limit))
    return max(m * decade for m in (1.0, 2.0, 5.0) if m * decade <= limit * (1.0 + 1e-12))


def period_warning(axis: Axis) -> str | None:
    """One line when [controller] period is not well below the mechanical time constant, else None."""
    period = axis.section("controller")["period"]
    _, tau = plant_constants(axis.motor)
    if period <= tau / PERIOD_RATIO * (1.0 + 1e-9):
        return None
    use = recommended_period(axis.motor)
    return (f"warning: [controller] period {period:g} s is not well below the axis' mechanical time constant "
            f"I Ra/(kt^2 + Ra F) = {tau:.3g} s: the drive's zero-order hold adds to the measured energy "
            f"(docs/method.md, \"Fast axes\"); set period = {use:g} (at most tau_m/{PERIOD_RATIO:g})")


def warn_period(axis: Axis, command: str) -> None:
    """Print period_warning(axis), if any, as `emtraj COMMAND: warning: ...` on stderr."""
    line = period_warning(axis)
    if line is not None:
        print(f"emtraj {command}: {line}", file=sys.stderr)


def derive_gains(motor: Motor, bandwidth_hz: float) -> Gains:
    """Pole placement: a triple closed-loop pole at 2 pi bandwidth (module doc)."""
    if not (math.isfinite(bandwidth_hz) and bandwidth_hz > 0.0):
        raise ConfigError(f"[controller] bandwidth must be a positive number of Hz, not {bandwidth_hz}")
    K, tau = plant_constants(motor)
    w = 2.0 * math.pi * bandwidth_hz
    if 3.0 * w * tau >= 1.0:
        return Gains(kp=3.0 * w * w * tau / K, ki=w ** 3 * tau / K, kd=(3.0 * w * tau - 1.0) / K)
    # tau_m s^3 + s^2 + K kp s + K ki: place a double pole at w for s^2 + (K kp) s + K ki
    # when the plant pole 1/tau_m is far faster (the cubic term is negligible there)
    return Gains(kp=2.0 * w / K, ki=w * w / K, kd=0.0)


def loop_matrix(motor: Motor, gains: Gains, period: float, derivative_cutoff_hz: float) -> np.ndarray:
    """The sampled closed loop at zero reference, exactly as emtraj_ctrl_step runs it.

    State [theta, w, integral, d_filt(k-1), e(k-1)]; ZOH plant with La = 0.
    """
    K, tau = plant_constants(motor)
    A = np.array([[0.0, 1.0], [0.0, -1.0 / tau]])
    B = np.array([[0.0], [K / tau]])
    M = np.zeros((3, 3))
    M[:2, :2], M[:2, 2:] = A * period, B * period
    E = expm(M)
    Ad, Bd = E[:2, :2], E[:2, 2]
    alpha = 1.0 - math.exp(-2.0 * math.pi * derivative_cutoff_hz * period)
    # e_k = -theta_k; df_k = (1-alpha) df_{k-1} + alpha (e_k - e_{k-1}) / T
    # u_k = kp e_k + I_k + kd df_k; I_{k+1} = I_k + ki T e_k
    e = np.array([-1.0, 0, 0, 0, 0])
    df = (1.0 - alpha) * np.array([0, 0, 0, 1.0, 0]) + (alpha / period) * (e - np.array([0, 0, 0, 0, 1.0]))
    u = gains.kp * e + np.array([0, 0, 1.0, 0, 0]) + gains.kd * df
    rows = np.zeros((5, 5))
    rows[0:2, 0:2] = Ad
    rows[0:2, :] += np.outer(Bd, u)
    rows[2] = np.array([0, 0, 1.0, 0, 0]) + gains.ki * period * e
    rows[3] = df
    rows[4] = e
    return rows


def loop_poles(motor: Motor, gains: Gains, period: float, derivative_cutoff_hz: float) -> np.ndarray:
    """Eigenvalues of the sampled closed loop (|z| < 1: stable).

    With ki = 0 the integral state is never excited (it stays 0) and is left out.
    """
    m = loop_matrix(motor, gains, period, derivative_cutoff_hz)
    if gains.ki == 0.0:
        keep = [0, 1, 3, 4]
        m = m[np.ix_(keep, keep)]
    return np.linalg.eigvals(m)


@dataclass(frozen=True)
class ControllerSettings:
    """Everything emtraj_ctrl_config_t holds (same names), plus where the gains came from."""

    period: float
    kp: float
    ki: float
    kd: float
    derivative_cutoff: float
    integral_limit: float
    output_delay: float
    inertia: float
    viscous_friction: float
    constant_torque: float
    gravity_torque: float
    resistance: float
    torque_constant: float
    drive_gain: float
    reference_limit: float
    supply_voltage: float
    following_error_limit: float
    max_encoder_step: float
    # not in the C config
    bandwidth: float
    gains_derived: bool
    spectral_radius: float

    C_FIELDS = ("period", "kp", "ki", "kd", "derivative_cutoff", "integral_limit", "output_delay",
                "inertia", "viscous_friction", "constant_torque", "gravity_torque", "resistance",
                "torque_constant", "drive_gain", "reference_limit", "supply_voltage",
                "following_error_limit", "max_encoder_step")

    def c_config(self) -> dict:
        """The fields of emtraj_ctrl_config_t, by name."""
        d = asdict(self)
        return {k: d[k] for k in self.C_FIELDS}


def controller_settings(axis: Axis) -> ControllerSettings:
    """Resolve [controller], [drive], [encoder] and the planner's model into the C loop's config.

    Gains that the axis file leaves out are derived (derive_gains); any that it
    gives are kept.  Raises ConfigError when the sampled loop is unstable.
    """
    ctl, drv = axis.section("controller"), axis.section("drive")
    counts = axis.section("encoder")["counts_per_rev"]
    m = axis.motor
    period, bw = ctl["period"], ctl["bandwidth"]
    if bw * period > 0.1:
        raise ConfigError(f"[controller] bandwidth {bw:g} Hz is too close to the {1.0 / period:g} Hz tick "
                          f"(keep bandwidth x period <= 0.1)")
    derived = derive_gains(m, bw)
    kp = derived.kp if ctl["kp"] is None else ctl["kp"]
    ki = derived.ki if ctl["ki"] is None else ctl["ki"]
    kd = derived.kd if ctl["kd"] is None else ctl["kd"]
    cutoff = ctl["derivative_cutoff"] if ctl["derivative_cutoff"] is not None else DERIVATIVE_CUTOFF_FACTOR * bw
    gains = Gains(kp, ki, kd)
    radius = float(np.max(np.abs(loop_poles(m, gains, period, cutoff))))
    feedforward_only = kp == 0.0 and ki == 0.0 and kd == 0.0  # open loop on purpose: allowed
    if not (radius < 1.0 or feedforward_only):
        raise ConfigError(f"[controller] kp={kp:g}, ki={ki:g}, kd={kd:g} make the sampled loop unstable "
                          f"(largest pole |z| = {radius:.6g})")
    step = ctl["max_encoder_step"]
    if step is None:
        step = (ENCODER_STEP_MARGIN * drv["supply_voltage"] / m.torque_constant * period
                + ENCODER_STEP_COUNTS * 2.0 * math.pi / counts)
    return ControllerSettings(
        period=period, kp=kp, ki=ki, kd=kd, derivative_cutoff=cutoff, integral_limit=ctl["integral_limit"],
        output_delay=0.0, inertia=m.inertia, viscous_friction=m.viscous_friction,
        constant_torque=m.constant_torque, gravity_torque=m.gravity_torque, resistance=m.resistance,
        torque_constant=m.torque_constant, drive_gain=drv["gain"], reference_limit=drv["reference_limit"],
        supply_voltage=drv["supply_voltage"], following_error_limit=ctl["following_error_limit"],
        max_encoder_step=step, bandwidth=bw, gains_derived=all(ctl[k] is None for k in ("kp", "ki", "kd")),
        spectral_radius=radius)


@dataclass(frozen=True)
class PlantSettings:
    """The simulated plant: the planner's model with the [plant] overrides applied."""

    inertia: float
    viscous_friction: float
    coulomb_torque: float
    gravity_torque: float
    resistance: float
    torque_constant: float
    drive_gain: float
    inductance: float
    voltage_noise: float
    current_noise: float
    counts_per_rev: int
    substeps: int
    overridden: tuple  # names of the [plant] keys that differ from the model

    def motor(self) -> Motor:
        """The plant as a Motor (for predictions on the true plant)."""
        return Motor(self.inertia, self.viscous_friction, self.coulomb_torque + self.gravity_torque,
                     self.resistance, self.torque_constant, self.gravity_torque)


def plant_settings(axis: Axis) -> PlantSettings:
    pl, m = axis.section("plant"), axis.motor
    base = {"inertia": m.inertia, "viscous_friction": m.viscous_friction,
            "coulomb_torque": m.constant_torque - m.gravity_torque, "gravity_torque": m.gravity_torque,
            "resistance": m.resistance, "torque_constant": m.torque_constant}
    vals, over = {}, []
    for k, v in base.items():
        if pl[k] is None:
            vals[k] = v
        else:
            vals[k] = pl[k]
            over.append(k)
    return PlantSettings(drive_gain=axis.section("drive")["gain"], inductance=pl["inductance"],
                         voltage_noise=pl["voltage_noise"], current_noise=pl["current_noise"],
                         counts_per_rev=axis.section("encoder")["counts_per_rev"], substeps=pl["substeps"],
                         overridden=tuple(over), **vals)
