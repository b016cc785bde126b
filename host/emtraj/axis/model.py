"""Axis model: the electro-mechanical power law of the paper (section 2.1).

Torque (Eq. 3):   tau = I a + F v + C
Power   (Eq. 1-2, La neglected, kv = kt):
                  P = v_a i_a = (Ra/kt^2) tau^2 + tau v
Expanded (Eq. 4): P = R a^2 + Q v^2 + alpha v a + beta v + gamma a + delta
with the coefficients of Eq. 5 (see `PowerCoefficients`).

Sign convention for moves in the negative direction
---------------------------------------------------
The planners work in the *move frame*, where the displacement is positive.
Mirroring theta -> -theta maps tau -> -tau and, for the load, I and F are
unchanged.  The constant torque C of Eq. 3 is split in two parts:

* Coulomb friction, which always opposes the motion: it keeps its sign in the
  move frame;
* gravity (a hoist), which keeps its sign in the *world* frame: it flips in
  the move frame.

`constant_torque` is the total C that the motor supplies while moving in the
positive direction (gravity + Coulomb, exactly as in Eq. 3); the optional
`gravity_torque` says how much of it is gravity (default 0: all Coulomb).  So
in the move frame of a negative move, C' = (C - G) - G = C - 2 G.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace


@dataclass(frozen=True)
class Motor:
    """DC motor (or PMSM in its DC-equivalent model) and load, reduced to the motor shaft."""

    inertia: float  # I, kg m^2
    viscous_friction: float  # F, N m s/rad
    constant_torque: float  # C, N m (gravity + Coulomb, Eq. 3, positive motion)
    resistance: float  # Ra, ohm
    torque_constant: float  # kt = kv, N m/A (and V s/rad)
    gravity_torque: float = 0.0  # G, N m: the part of C that is gravity (keeps its world sign)

    def in_move_frame(self, direction: int) -> "Motor":
        """The motor seen in the frame where the move is positive (see module doc)."""
        if direction >= 0:
            return self
        return replace(self, constant_torque=self.constant_torque - 2.0 * self.gravity_torque,
                       gravity_torque=-self.gravity_torque)

    @property
    def coefficients(self) -> "PowerCoefficients":
        return PowerCoefficients.from_motor(self)

    def torque(self, vel, acc):
        """Eq. 3, N m."""
        return self.inertia * acc + self.viscous_friction * vel + self.constant_torque

    def current(self, vel, acc):
        """i_a = tau / kt, A."""
        return self.torque(vel, acc) / self.torque_constant

    def voltage(self, vel, acc):
        """Eq. 2 with La neglected: v_a = Ra i_a + kv v, V."""
        return self.resistance * self.current(vel, acc) + self.torque_constant * vel

    def power(self, vel, acc):
        """Eq. 1: P = v_a i_a, W (works on numpy arrays)."""
        tau = self.torque(vel, acc)
        return tau * (vel + (self.resistance / self.torque_constant ** 2) * tau)


@dataclass(frozen=True)
class PowerCoefficients:
    """The coefficients of Eq. 5 and derived constants."""

    R: float
    Q: float
    alpha: float
    beta: float
    gamma: float
    delta: float

    @classmethod
    def from_motor(cls, m: Motor) -> "PowerCoefficients":
        I, F, C, Ra, kt = (m.inertia, m.viscous_friction, m.constant_torque,
                           m.resistance, m.torque_constant)
        k = Ra / kt ** 2
        return cls(R=I * I * k, Q=F + F * F * k, alpha=I + 2.0 * F * I * k,
                   beta=C + 2.0 * C * F * k, gamma=2.0 * C * I * k, delta=C * C * k)

    @property
    def lam(self) -> float:
        """lambda = sqrt(Q/R), 1/s: the rate of the optimal arcs (Eq. 17)."""
        return math.sqrt(self.Q / self.R)

    def power(self, vel, acc):
        """Eq. 4, W."""
        return (self.R * acc * acc + self.Q * vel * vel + self.alpha * vel * acc
                + self.beta * vel + self.gamma * acc + self.delta)
