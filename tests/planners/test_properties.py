"""Property-based tests (hypothesis) over the planners' input space.

Problems are drawn like `emtraj.verify.randomcases` (hobby motors to kW servos, F = 0,
C = 0, hoists with gravity, each limit on or off, both directions, durations
from 1.0001 to 20 t_min) and every plan must:

* meet its boundary conditions and its limits to 1e-9 relative, measured
  independently of the planners' own check (`emtraj.verify.oracle.bc_error` and
  `limit_overshoot`: arc end states, exact peaks and 2,000 samples);
* (regenerative) cost no more than the double-S, a feasible profile, and no
  less than the referee minus the referee's discretisation error (the
  referee's profile is feasible, so the true optimum is below it; a planner
  far below it would not be feasible), and no more than the referee + 0.1 %;
* (dissipative) cost, without regeneration, no more than the regenerative
  profile and the double-S do (the planner falls back to the cheaper of the
  two, flagged, when its best member costs more: the property holds the
  fallback to that).

Deterministic: derandomize=True, no example database, no deadline.  Set
EMTRAJ_PROPERTY_EXPLORE=N to run N times the examples with random seeds (to
look for new failures; not for CI).

Known planner failures: `KNOWN_REGIONS` names each region, the one assertion
it fails and why; the properties skip only that assertion, only there.  It is
empty now: the two regions these tests found are fixed, and their minimal
examples are kept in `test_regressions` with every assertion.
"""
from __future__ import annotations

import math
import os

import pytest
from hypothesis import HealthCheck, Phase, assume, event, given, note, settings
from hypothesis import strategies as st

from emtraj.planners.baselines import plan_double_s
from emtraj.verify.oracle import bc_error, limit_overshoot
from emtraj.planners.dissipative import plan_dissipative
from emtraj.axis.model import Motor
from emtraj.motion.profile import MAX_LAMBDA_TF
from emtraj.planners.regenerative import plan_regenerative
from emtraj.motion.tmin import tmin
from emtraj.axis.limits import Limits, Move

TOL = 1e-9
REFEREE_TOL = 1e-3  # the regenerative optimum within 0.1 % of the referee
REFEREE_ACCURACY = 2e-5  # the referee's discretisation error at N = 300 (tests/verify/test_referee.py)
EXPLORE = int(os.environ.get("EMTRAJ_PROPERTY_EXPLORE", "0") or 0)


def props(n: int, **kw):
    if EXPLORE:
        return settings(max_examples=n * EXPLORE, derandomize=False, database=None, deadline=None,
                        suppress_health_check=list(HealthCheck), print_blob=True, **kw)
    return settings(max_examples=n, derandomize=True, database=None, deadline=None,
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much], **kw)


def logu(lo, hi):
    """Log-uniform float in [lo, hi] (hypothesis shrinks towards lo)."""
    return st.floats(math.log10(lo), math.log10(hi)).map(lambda x: 10.0 ** x)


@st.composite
def problems(draw, margin_lo=1e-4):
    scale = draw(logu(1e-2, 1e2))  # motor size, hobby to kW (as emtraj.verify.randomcases)
    I = draw(logu(1e-6, 1e-5)) * scale ** 2
    F = draw(logu(1e-4, 1e-1)) * I * draw(logu(0.1, 100.0)) if draw(st.integers(0, 5)) else 0.0
    kt = draw(logu(0.01, 0.5)) * math.sqrt(scale)
    Ra = draw(logu(0.05, 60.0)) / scale
    C = draw(logu(1e-3, 0.3)) * kt * 0.5 if draw(st.integers(0, 3)) else 0.0
    G = draw(st.floats(0.0, 1.0)) * C if C > 0.0 and draw(st.booleans()) else 0.0  # hoist
    vmax = draw(logu(20.0, 600.0))
    amax = vmax * draw(logu(2.0, 200.0))
    jmax = amax * draw(logu(5.0, 500.0))
    mask = draw(st.integers(1, 7))  # which limits are on (at least one)
    on = (bool(mask & 4), bool(mask & 2), bool(mask & 1))  # shrinks towards the jerk limit alone
    limits = Limits(vmax if on[0] else math.inf, amax if on[1] else math.inf, jmax if on[2] else math.inf)
    D = draw(logu(0.05, 3.0)) * vmax * (1.0 if on[0] else draw(logu(0.2, 5.0)))
    direction = draw(st.sampled_from((1.0, -1.0)))
    start = draw(st.floats(-100.0, 100.0))
    tm = tmin(D, limits.velocity, limits.acceleration, limits.jerk)
    tf = tm * (1.0 + draw(logu(margin_lo, 19.0)))  # 1.0001 .. 20 t_min, dense near t_min
    motor = Motor(I, F, C, Ra, kt, G)
    move = Move(start, start + direction * D, tf)
    # documented limitation (profile.MAX_LAMBDA_TF): a clear PlannerError, tested elsewhere
    assume(motor.coefficients.lam * tf <= MAX_LAMBDA_TF)
    assume(tf > tm)
    return motor, limits, move


def describe(motor, limits, move) -> str:
    return f"motor={motor!r}\nlimits={limits!r}\nmove={move!r}"


# Regions where a planner is known to fail one property:
# (planner, property, predicate(motor, limits, move), reason).  The properties below skip that
# assertion there, and only there (every other assertion still runs).
# Both regions found by these tests are fixed (regen: never above the double-S; dissip:
# gravity along the move falls back, flagged); their minimal examples are regression tests below.
KNOWN_REGIONS = []


def known_failure(planner: str, prop: str, motor, limits, move) -> str | None:
    """The reason when (motor, limits, move) is where `planner` is known to fail `prop`."""
    for who, what, inside, reason in KNOWN_REGIONS:
        if who == planner and what == prop and inside(motor, limits, move):
            return reason
    return None


def check_profile(traj):
    assert bc_error(traj) <= TOL
    assert limit_overshoot(traj) <= TOL
    assert traj.duration == traj.move.duration


def check_regenerative(motor, limits, move, skip=()):
    traj = plan_regenerative(motor, limits, move)
    check_profile(traj)
    if "double_s" not in skip and (math.isfinite(limits.acceleration) or math.isfinite(limits.jerk)):
        e, e_ds = traj.energy(True), plan_double_s(motor, limits, move).energy(True)
        assert e <= e_ds + TOL * abs(e_ds), ("above the double-S", e, e_ds)
    return traj


def check_dissipative(motor, limits, move):
    traj = plan_dissipative(motor, limits, move)
    check_profile(traj)
    e, e_regen_profile = traj.energy(False), plan_regenerative(motor, limits, move).energy(False)
    assert e <= e_regen_profile * (1 + TOL), ("above the regenerative profile", e, e_regen_profile)
    return traj


# -- regenerative -------------------------------------------------------------------------------

@props(300)
@given(problems())
def test_regenerative_limits_bcs_and_double_s(problem):
    motor, limits, move = problem
    note(describe(motor, limits, move))
    skip = [p for p in ("double_s",) if known_failure("regenerative", p, motor, limits, move)]
    if skip:
        event("known failure region: regenerative above the double-S (B+v near t_min)")
    check_regenerative(motor, limits, move, skip)


@pytest.fixture(scope="module")
def casadi():
    return pytest.importorskip("casadi")


# The referee is checked (tests/verify/test_referee.py) from 1.01 t_min up; closer to t_min IPOPT may run
# out of iterations (20 s and more; e.g. I 1e-6, F 1e-10, C 0, Ra 1, kt 0.01, vlim 20, jlim 27968.5,
# 20 rad in 1.05359 s), which says nothing about the planner.  No shrinking: each example costs a
# referee solve.
@props(8, phases=(Phase.explicit, Phase.generate))
@given(problems(margin_lo=1e-2))
def test_regenerative_against_the_referee(casadi, problem):
    from emtraj.errors import EmtrajError
    from emtraj.verify.referee import solve_referee
    motor, limits, move = problem
    note(describe(motor, limits, move))
    traj = plan_regenerative(motor, limits, move)
    try:
        ref = solve_referee(motor, limits, move, True)
    except EmtrajError as exc:  # the referee did not converge: no verdict on the planner
        note(str(exc))
        assume(False)
    assume(ref.success)
    e, e_ref = traj.energy(True), ref.energy_J
    first = ref.info.get("objective_first_pass_J", e_ref)
    disc = max(abs(first - e_ref), REFEREE_ACCURACY * abs(e_ref))
    note(f"planner {e!r} J, referee {e_ref!r} J, discretisation {disc:.3g} J")
    assert e >= e_ref - disc, "the planner is below the referee by more than its discretisation error"
    assert e <= e_ref + REFEREE_TOL * abs(e_ref), "the planner is above the referee by more than 0.1 %"


# -- dissipative --------------------------------------------------------------------------------

@props(25)
@given(problems())
def test_dissipative_limits_bcs_and_regenerative_profile(problem):
    motor, limits, move = problem
    note(describe(motor, limits, move))
    assume(known_failure("dissipative", "plans", motor, limits, move) is None)
    check_dissipative(motor, limits, move)


@props(15, phases=(Phase.explicit, Phase.generate))
@given(problems())
def test_dissipative_not_above_double_s(problem):
    motor, limits, move = problem
    note(describe(motor, limits, move))
    assume(math.isfinite(limits.acceleration) or math.isfinite(limits.jerk))
    assume(known_failure("dissipative", "plans", motor, limits, move) is None)
    e = plan_dissipative(motor, limits, move).energy(False)
    e_ds = plan_double_s(motor, limits, move).energy(False)
    assert e <= e_ds * (1 + TOL), (e, e_ds)


# -- the known failures, one minimal example each ---------------------------------------------

REGRESSIONS = [
    # hypothesis' minimal example: was 1.36e-5 relative above the double-S at tf = 1.0001 t_min
    pytest.param("regenerative", Motor(1e-6, 1e-6, 0.0, 1.0, 0.1), Limits(100.0, math.inf, 1e4),
                 Move(0.0, 100.0, 1.2001199999999999), id="regen-B+v-near-tmin"),
    # hypothesis' example: a hoist lowering its load, F = 0, alim only: was a PlannerError
    pytest.param("dissipative", Motor(1e-6, 0.0, 0.0002918027431312225, 1.0, 0.020296130796937432,
                                      0.0002666015420754825),
                 Limits(math.inf, 294.6635690320807, math.inf), Move(0.0, -20.000000000000004, 1.0421056889340363),
                 id="dissip-gravity-along-the-move"),
    # hypothesis' example (random run): the same with a velocity limit alone (coast at 0.4716 s): was a
    # PlannerError
    pytest.param("dissipative", Motor(1e-6, 0.0, 5e-06, 20.000000000000004, 0.01, 4.317014478207232e-06),
                 Limits(20.000000000000004, math.inf, math.inf), Move(0.0, -20.000000000000004, 1.22031572877204),
                 id="dissip-gravity-along-the-move-vlim"),
]


@pytest.mark.parametrize("planner, motor, limits, move", REGRESSIONS)
def test_regressions(planner, motor, limits, move):
    (check_regenerative if planner == "regenerative" else check_dissipative)(motor, limits, move)


def test_dissipative_fast_arc_long_coast():
    """Hypothesis' minimal example of test_dissipative_not_above_double_s (F = 0, C = 0, a jerk
    limit alone, 11 t_min): the optimum is a fast arc at ~ jlim and a coast over most of the
    move, past the end of the family along the coast length.  It was 22 % above the double-S;
    the referee (N = 300) gives 9.2106782e-4 J."""
    motor, limits = Motor(1e-5, 0.0, 0.0, 1.0, 0.1), Limits(math.inf, math.inf, 1e4)
    move = Move(0.0, 100.0, 7.5238941653774685)
    tr = plan_dissipative(motor, limits, move)
    assert "coast" in tr.structure and not tr.meta.is_fallback
    e, e_ds = tr.energy(False), plan_double_s(motor, limits, move).energy(False)
    assert e <= e_ds * (1 - 1e-2), (e, e_ds)
    assert abs(e / 9.2106782e-4 - 1) < 1e-5, e


def test_dissipative_ramp_to_zero_torque_near_tmin():
    """Hypothesis' example of test_dissipative_not_above_double_s: near t_min the regenerative
    optimum has a braked (jerk-saturated) entry; the dissipative optimum is +jlim, -jlim to zero
    torque, the coast, the braking piece (family ramp/brake).  It was a fallback 0.18 % above
    the double-S; the referee (N = 300) gives 3.6586165e-5 J."""
    motor = Motor(1.548111991869757e-07, 8.009046424485286e-09, 0.0, 2.401351817778221, 0.22544587241645397)
    limits = Limits(55.75980601094136, 3801.1636435785626, 38020.389946273826)
    move = Move(44.24831439798649, 23.79327788022858, 1.0116911075681285)
    tr = plan_dissipative(motor, limits, move)
    assert tr.meta.family == "ramp/brake"
    e, e_ds = tr.energy(False), plan_double_s(motor, limits, move).energy(False)
    assert e <= e_ds * (1 - 4e-2), (e, e_ds)
    assert abs(e / 3.6586165e-5 - 1) < 1e-5, e


# -- what a move asks of the drive (emtraj.motion.drive) ----------------------------------------------------

def test_power_peak_in_a_stiff_arcs_boundary_layer():
    """The power peaks within a fraction of a sample step of a stiff optimal arc's start (its jerk
    there is -1e5 rad/s^3): the peak is refined on every arc, not only on the arc whose sample is
    best (which is the acceleration step before it, 0.5 % lower).  The values are the model's
    maxima on a 200,001-point grid of each arc."""
    from emtraj.motion.drive import electrical_peaks
    motor = Motor(inertia=1.539926526059492e-06, viscous_friction=1.5399265260594922e-07, constant_torque=0.0,
                  resistance=1.0, torque_constant=0.1778279410038923)
    traj = plan_regenerative(motor, Limits(velocity=100.0, acceleration=2206.73406908459, jerk=math.inf),
                             Move(0.0, 237.13737056616552, 2.6583584962414295))
    pk = electrical_peaks(traj)
    assert pk.power_W == pytest.approx(0.1451745537614542, rel=1e-9)
    assert pk.regen_power_W == pytest.approx(0.1438987472767139, rel=1e-9)
    assert pk.voltage_V == pytest.approx(16.18614624687674, rel=1e-12)


@props(25)
@given(problems())
def test_electrical_peaks_match_the_world_frame_model(problem):
    """Peak |v_a|, |i_a| and P of emtraj.motion.drive against the model evaluated in the world frame on a
    dense grid (Coulomb opposing the motion, gravity keeping its sign): any direction, hoists."""
    import numpy as np
    from emtraj.motion.drive import electrical_peaks
    motor, limits, move = problem
    note(describe(motor, limits, move))
    traj = plan_regenerative(motor, limits, move)
    coulomb = motor.constant_torque - motor.gravity_torque

    def model(t):  # |v_a|, |i_a|, P, -P of the world-frame model at the times t
        s = traj.sample(t)
        tau = motor.inertia * s.acc + motor.viscous_friction * s.vel + move.direction * coulomb + motor.gravity_torque
        i = tau / motor.torque_constant
        v = motor.resistance * i + motor.torque_constant * s.vel
        return np.abs(v), np.abs(i), v * i, -v * i

    t = np.concatenate([np.linspace(0.0, move.duration, 20001)] +
                       [np.linspace(a.t0, a.t1, 2001) for a in traj.arcs])  # every arc resolved
    # and both sides of every join: without a jerk limit the acceleration, so i and P, jump there
    t = np.unique(np.concatenate([t] + [[np.nextafter(a.t0, np.inf), np.nextafter(a.t1, -np.inf)]
                                        for a in traj.arcs]))
    joins = [a.t0 for a in traj.arcs] + [traj.arcs[-1].t1]
    coarse = model(t)
    scale = np.max(np.abs(coarse[2])) + np.max(coarse[0]) + np.max(coarse[1])
    pk = electrical_peaks(traj)
    for q, got in enumerate((pk.voltage_V, pk.current_A, pk.power_W, pk.regen_power_W)):
        # the model's own maximum: the grid, refined around its five best local maxima (off plateaus) and at
        # every join (a peak can sit between two samples of a stiff arc, two peaks can nearly
        # tie, and a peak can sit just inside an arc's end, beside a plateau)
        c = coarse[q]
        left, right = np.roll(c, 1), np.roll(c, -1)
        local = np.flatnonzero((c >= left) & (c >= right) & ((c > left) | (c > right)))  # not a plateau
        around = set(local[np.argsort(c[local])[-5:]].tolist()) | set(np.searchsorted(t, joins).tolist())
        fine = [t] + [np.linspace(t[max(k - 1, 0)], t[min(k + 1, len(t) - 1)], 2001) for k in around]
        want = max(float(np.max(model(np.concatenate(fine))[q])), 0.0)
        # to the planner's join tolerance: the model samples each arc on its own side of a join,
        # and the planned states on the two sides agree to TOL each way, not to rounding
        floor = 2 * TOL * scale
        assert got >= want - floor, (q, got, want)
        assert got <= want + floor, (q, got, want)
