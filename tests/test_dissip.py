"""The dissipative planner (issue 3) on the paper's cases, against the referee."""
from __future__ import annotations

import math

import numpy as np
import pytest

from conftest import LAB_LIMITS, LAB_MOTOR, NUMERICAL_LIMITS, NUMERICAL_MOTOR
from emtraj.dissip import plan_dissipative
from emtraj.model import Motor
from emtraj.regen import plan_regenerative
from emtraj.trajectory import Limits, Move
from test_regen import sampled_check

pytest.importorskip("casadi")
from emtraj.referee import solve_referee  # noqa: E402

NO_V = Limits(math.inf, 1e4, 1.5e6)
CASES = {
    # name: (motor, limits, move, expected structure)
    "numerical 0.20 s": (NUMERICAL_MOTOR, NUMERICAL_LIMITS, Move(0.0, 44.0, 0.20),
                         ["jerk_up", "accel", "optimal", "coast", "jerk_down", "decel", "jerk_up"]),
    "numerical 0.185 s": (NUMERICAL_MOTOR, NUMERICAL_LIMITS, Move(0.0, 44.0, 0.185),
                          ["jerk_up", "accel", "optimal", "cruise", "optimal", "coast", "jerk_down",
                           "decel", "jerk_up"]),
    "lab, velocity limit": (LAB_MOTOR, LAB_LIMITS, Move(0.0, 230.0, 2.3),
                            ["jerk_up", "accel", "optimal", "cruise", "optimal", "coast", "jerk_down",
                             "decel", "jerk_up"]),
    "lab, no velocity limit": (LAB_MOTOR, Limits(math.inf, 350.0, 8000.0), Move(0.0, 230.0, 2.3),
                               ["jerk_up", "accel", "optimal", "coast", "jerk_down", "decel", "jerk_up"]),
    # the stop meets the short-circuit bound tangentially (-jlim, -alim, +jlim), rides it,
    # and ends on a second optimal arc: the referee's structure too (within 3e-7)
    "lab, shorter move (t* < t1)": (LAB_MOTOR, LAB_LIMITS, Move(0.0, 150.0, 2.3),
                                    ["jerk_up", "optimal", "coast", "jerk_down", "decel", "jerk_up",
                                     "short", "optimal", "jerk_up"]),
}


@pytest.mark.parametrize("name", sorted(CASES))
def test_paper_cases_against_referee(name):
    motor, limits, move, structure = CASES[name]
    tr = plan_dissipative(motor, limits, move)
    sampled_check(tr)
    assert tr.structure == structure
    regen = plan_regenerative(motor, limits, move)
    assert tr.energy(False) < regen.energy(False)  # the regenerative profile has negative power here
    ref = solve_referee(motor, limits, move, regenerative=False)
    assert tr.energy(False) <= ref.energy_J * 1.002, (tr.energy(False), ref.energy_J)
    # and not implausibly below the referee's feasible profile (its discretisation error is ~1e-5)
    assert tr.energy(False) >= ref.energy_J * (1 - 2e-3)


def test_coast_is_zero_torque_and_power():
    tr = plan_dissipative(NUMERICAL_MOTOR, NUMERICAL_LIMITS, Move(0.0, 44.0, 0.2))
    coast = [a for a in tr.arcs if a.kind == "coast"]
    assert coast
    t = np.linspace(coast[0].t0, coast[-1].t1, 201)
    s = tr.sample(t)
    tau = NUMERICAL_MOTOR.torque(s.vel, s.acc)
    assert np.max(np.abs(tau)) <= 1e-9 * 0.9
    assert np.max(np.abs(tr.power(t))) <= 1e-9 * 300.0


def test_negative_move_mirrors_with_coulomb():
    up = plan_dissipative(LAB_MOTOR, LAB_LIMITS, Move(0.0, 230.0, 2.3))
    down = plan_dissipative(LAB_MOTOR, LAB_LIMITS, Move(230.0, 0.0, 2.3))
    assert down.energy(False) == pytest.approx(up.energy(False), rel=1e-7)
    assert down.structure == up.structure


def test_no_negative_power_returns_the_regenerative_optimum():
    # high friction, slow move: the torque never reverses
    motor = Motor(2.08e-6, 3e-5, 2e-3, 53.9, 5.18e-2)
    mv = Move(0.0, 50.0, 2.0)
    regen = plan_regenerative(motor, LAB_LIMITS, mv)
    assert regen.energy(False) == pytest.approx(regen.energy(True), rel=1e-14)
    tr = plan_dissipative(motor, LAB_LIMITS, mv)
    assert tr.structure == regen.structure
    assert "regenerative optimum" in tr.case


def test_without_jerk_and_acceleration_limits_the_fallback_is_flagged():
    """Known gap (issue 3): returned, feasible, flagged -- never an error or a wrong profile."""
    mv = Move(0.0, 44.0, 0.3)
    tr = plan_dissipative(NUMERICAL_MOTOR, Limits(), mv)
    regen = plan_regenerative(NUMERICAL_MOTOR, Limits(), mv)
    assert tr.info.get("fallback") is True
    assert "regenerative profile" in tr.case
    assert tr.energy(False) == pytest.approx(regen.energy(False), rel=1e-12)


def test_zero_voltage_braking_and_second_arc_against_referee():
    """A small, high-resistance motor: braking to the stop would plug the motor (v_a < 0,
    P > 0), so the optimum brakes for free on the zero-voltage arc and ends on a second
    optimal arc -- a structure the paper does not name.  The paper's structure is 12 %
    above the referee here."""
    motor = Motor(8.981494488522644e-08, 3.474485957475563e-11, 0.0, 57.55673230206001,
                  0.00782224796464765)
    limits = Limits(370.3333130313372, 750.3723808050535, 45412.89289360555)
    move = Move(85.50334017446525, 204.12414300117536, 1.4841226686700775)
    tr = plan_dissipative(motor, limits, move)
    sampled_check(tr)
    assert "short" in tr.structure and tr.structure.count("optimal") == 2
    ref = solve_referee(motor, limits, move, regenerative=False)
    assert ref.energy_J * (1 - 2e-3) <= tr.energy(False) <= ref.energy_J * 1.002
    short = [a for a in tr.arcs if a.kind == "short"]
    t = np.linspace(short[0].t0, short[-1].t1, 101)
    s = tr.sample(t)
    assert np.max(np.abs(motor.voltage(s.vel, s.acc))) <= 1e-9 * 1.0
