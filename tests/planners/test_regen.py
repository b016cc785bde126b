"""The regenerative planner: every case of Fig. 3, checked on the output."""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import quad

from conftest import LAB_LIMITS, LAB_MOTOR, NUMERICAL_LIMITS, NUMERICAL_MOTOR
from support import DIP_LIMITS, DIP_MOTOR, DIP_MOVE, sampled_check
from emtraj.planners.baselines import plan_double_s, plan_trapezoid
from emtraj.errors import InfeasibleError
from emtraj.axis.model import Motor
from emtraj.motion.profile import MAX_LAMBDA_TF
from emtraj.verify.randomcases import random_problem
from emtraj.planners.regenerative import plan_regenerative
from emtraj.motion.tmin import tmin
from emtraj.axis.limits import Limits, Move


@pytest.mark.parametrize("tf, vel_active", [(0.20, False), (0.185, True)])
def test_numerical_case(tf, vel_active):
    tr = plan_regenerative(NUMERICAL_MOTOR, NUMERICAL_LIMITS, Move(0.0, 44.0, tf))
    pk = tr.peaks()
    assert tr.tmin == pytest.approx(0.17813894312343, rel=1e-12)
    assert pk["acceleration"] == pytest.approx(1e4, rel=1e-12)
    assert pk["jerk"] == pytest.approx(1.5e6, rel=1e-12)
    if vel_active:
        assert pk["velocity"] == pytest.approx(100 * math.pi, rel=1e-12)
        assert "cruise" in tr.structure
        assert tr.energy(True) == pytest.approx(14.6538912367, rel=1e-9)
    else:
        assert pk["velocity"] < 0.95 * 100 * math.pi
        assert tr.structure == ["jerk_up", "accel", "optimal", "decel", "jerk_up"]
        assert tr.energy(True) == pytest.approx(13.1625377667, rel=1e-9)
    sampled_check(tr)


def test_lab_case_velocity_limit_active():
    tr = plan_regenerative(LAB_MOTOR, LAB_LIMITS, Move(0.0, 230.0, 2.3))
    assert tr.peaks()["velocity"] == pytest.approx(130.0, rel=1e-12)
    assert tr.energy(True) == pytest.approx(0.0308233574, rel=1e-8)
    sampled_check(tr)
    free = plan_regenerative(LAB_MOTOR, Limits(math.inf, 350.0, 8000.0), Move(0.0, 230.0, 2.3))
    assert free.peaks()["velocity"] > 130.0
    assert free.energy(True) < tr.energy(True)  # removing a constraint cannot cost energy


def test_symmetry_with_regeneration():
    """Errata (docs/errata.md): the regenerative optimum is antisymmetric in acceleration about tf/2."""
    for tf in (0.20, 0.185, 0.5):
        tr = plan_regenerative(NUMERICAL_MOTOR, NUMERICAL_LIMITS, Move(0.0, 44.0, tf))
        t = np.linspace(0.0, tf, 1001)
        a, b = tr.sample(t), tr.sample(tf - t)
        assert np.max(np.abs(a.acc + b.acc)) <= 1e-9 * 1e4
        assert np.max(np.abs(a.vel - b.vel)) <= 1e-9 * 300
        assert np.max(np.abs(a.pos + b.pos - 44.0)) <= 1e-9 * 44


def test_jerk_branches_both_sides_of_t1():
    """Eqs. 25/26 (swapped: docs/errata.md): t* <= t1 (ramp only) and t* >= t1 (ramp + alim)."""
    lab = Move(0.0, 150.0, 2.3)
    ramp = plan_regenerative(LAB_MOTOR, LAB_LIMITS, lab)
    assert ramp.structure == ["jerk_up", "optimal", "jerk_up"]
    assert ramp.peaks()["acceleration"] < 350.0
    plateau = plan_regenerative(NUMERICAL_MOTOR, NUMERICAL_LIMITS, Move(0.0, 44.0, 0.2))
    assert "accel" in plateau.structure


def eq21(motor, D, tf):
    """Eq. 21 solved directly with numpy (independent of the planner's centred form)."""
    c = motor.coefficients
    lam, Q, beta = c.lam, c.Q, c.beta
    e, ei = math.exp(lam * tf), math.exp(-lam * tf)
    M = np.array([[1 / lam, -1 / lam, 0, 1], [e / lam, -ei / lam, -tf / (2 * Q), 1],
                  [1, 1, -1 / (2 * Q), 0], [e, ei, -1 / (2 * Q), 0]])
    rhs = np.array([0.0, D + beta / (2 * Q) * tf, beta / (2 * Q), beta / (2 * Q)])
    A, B, p1, cc = np.linalg.solve(M, rhs)
    K = (p1 + beta) / (2 * Q)
    return (lambda t: A * np.exp(lam * t) + B * np.exp(-lam * t) - K,
            lambda t: lam * (A * np.exp(lam * t) - B * np.exp(-lam * t)))


def test_no_jerk_limit_is_eq21_with_acceleration_steps():
    motor = Motor(7.2e-5, 1e-3, 0.02, 5.0, 0.27)
    tr = plan_regenerative(motor, Limits(), Move(0.0, 44.0, 0.3))
    assert tr.structure == ["optimal"]
    vel, acc = eq21(motor, 44.0, 0.3)
    t = np.linspace(0, 0.3, 301)
    s = tr.sample(t)
    assert np.max(np.abs(s.vel - vel(t))) <= 1e-8 * np.max(np.abs(s.vel))
    assert np.max(np.abs(s.acc - acc(t))) <= 1e-8 * np.max(np.abs(s.acc))
    # the acceleration steps at the ends (documented): a(0+) is far from 0
    assert abs(tr.arcs[0].start_state()[2]) > 0.1 * tr.peaks()["acceleration"]


def test_no_jerk_limit_with_acceleration_limit():
    tr = plan_regenerative(NUMERICAL_MOTOR, Limits(math.inf, 1e4, math.inf), Move(0.0, 44.0, 0.2))
    assert tr.structure[0] == "accel" and tr.structure[-1] == "decel"
    sampled_check(tr)


def test_f_zero_and_constant_torque():
    m0 = Motor(7.2e-5, 0.0, 0.05, 5.0, 0.27)
    tr = plan_regenerative(m0, NUMERICAL_LIMITS, Move(0.0, 44.0, 0.25))
    sampled_check(tr)
    # F = 0: the optimal arc is a constant-jerk (parabolic velocity) arc
    opt = [a for a in tr.arcs if a.kind == "optimal"]
    assert opt and all(a.k == 0.0 for a in opt)
    # C only adds beta D + delta tf with regeneration (Eq. 4 on a rest-to-rest move)
    m_noC = Motor(7.2e-5, 0.0, 0.0, 5.0, 0.27)
    tr0 = plan_regenerative(m_noC, NUMERICAL_LIMITS, Move(0.0, 44.0, 0.25))
    c = m0.coefficients
    assert tr.energy(True) - tr0.energy(True) == pytest.approx(c.beta * 44.0 + c.delta * 0.25, rel=1e-9)


def test_negative_move_coulomb_mirrors_and_gravity_does_not():
    up = plan_regenerative(LAB_MOTOR, LAB_LIMITS, Move(0.0, 200.0, 2.3))
    down = plan_regenerative(LAB_MOTOR, LAB_LIMITS, Move(200.0, 0.0, 2.3))
    assert down.energy(True) == pytest.approx(up.energy(True), rel=1e-12)
    assert down.energy(False) == pytest.approx(up.energy(False), rel=1e-9)
    hoist = Motor(LAB_MOTOR.inertia, LAB_MOTOR.viscous_friction, 7.03e-5, 53.9, 5.18e-2,
                  gravity_torque=5e-5)
    e_up = plan_regenerative(hoist, LAB_LIMITS, Move(0.0, 200.0, 2.3)).energy(True)
    e_down = plan_regenerative(hoist, LAB_LIMITS, Move(200.0, 0.0, 2.3)).energy(True)
    assert e_down < e_up  # gravity helps the way down
    # lowering: C' = C - 2G in the move frame (model.py)
    c_up, c_dn = hoist.coefficients, hoist.in_move_frame(-1).coefficients
    assert hoist.in_move_frame(-1).constant_torque == pytest.approx(7.03e-5 - 1e-4)
    assert e_up - e_down == pytest.approx((c_up.beta - c_dn.beta) * 200 + (c_up.delta - c_dn.delta) * 2.3,
                                          rel=1e-6)


def test_zero_length_move_holds():
    tr = plan_regenerative(LAB_MOTOR, LAB_LIMITS, Move(3.0, 3.0, 1.0))
    s = tr.sample(np.linspace(-1, 2, 31))
    assert np.all(s.pos == 3.0) and np.all(s.vel == 0.0)
    assert tr.energy(True) == 0.0  # no gravity: holding still costs nothing
    hoist = Motor(2e-6, 3e-7, 7e-5, 50.0, 0.05, gravity_torque=4e-5)
    assert plan_regenerative(hoist, LAB_LIMITS, Move(0.0, 0.0, 2.0)).energy(True) == \
        pytest.approx(50.0 * 4e-5 ** 2 / 0.05 ** 2 * 2.0, rel=1e-12)


def test_infeasible_duration_names_tmin():
    tm = tmin(44.0, 100 * math.pi, 1e4, 1.5e6)
    with pytest.raises(InfeasibleError, match=r"t_min = 0\.178139"):
        plan_regenerative(NUMERICAL_MOTOR, NUMERICAL_LIMITS, Move(0.0, 44.0, tm))
    tr = plan_regenerative(NUMERICAL_MOTOR, NUMERICAL_LIMITS, Move(0.0, 44.0, tm * (1 + 1e-6)))
    sampled_check(tr)


def test_tmin_closed_forms():
    # jerk only: four ramps of T/4, D = jlim T^3 / 32
    assert tmin(1.0, math.inf, math.inf, 4.0) == pytest.approx(4.0 * (1.0 / 8.0) ** (1 / 3), rel=1e-14)
    # acceleration only: triangle, T = 2 sqrt(D/a)
    assert tmin(8.0, math.inf, 2.0, math.inf) == pytest.approx(4.0, rel=1e-14)
    # velocity only: T = D / v
    assert tmin(8.0, 2.0, math.inf, math.inf) == pytest.approx(4.0, rel=1e-14)
    # the double-S at its t_min is the time-optimal profile: it reaches the limits
    ds = plan_double_s(LAB_MOTOR, LAB_LIMITS, Move(0.0, 230.0, tmin(230.0, 130, 350, 8000) * (1 + 1e-9)))
    assert ds.peaks()["velocity"] == pytest.approx(130.0, rel=1e-6)


def test_energy_is_exact_against_adaptive_quadrature():
    for tr in (plan_regenerative(NUMERICAL_MOTOR, NUMERICAL_LIMITS, Move(0.0, 44.0, 0.185)),
               plan_regenerative(LAB_MOTOR, LAB_LIMITS, Move(0.0, -230.0, 2.3)),
               plan_trapezoid(LAB_MOTOR, LAB_LIMITS, Move(0.0, 230.0, 2.3))):
        f = lambda t: float(tr.power(t)[0])  # noqa: E731
        fp = lambda t: max(f(t), 0.0)  # noqa: E731
        ref = sum(quad(f, a.t0, a.t1, epsabs=0, epsrel=1e-13, limit=400)[0] for a in tr.arcs)
        refp = 0.0
        for a in tr.arcs:
            pts = [a.t_mid + s for s in tr.power_roots(a)]
            refp += quad(fp, a.t0, a.t1, points=pts or None, epsabs=0, epsrel=1e-12, limit=400)[0]
        assert tr.energy(True) == pytest.approx(ref, rel=1e-11)
        assert tr.energy(False) == pytest.approx(refp, rel=1e-9)


def test_polynomial_arc_positive_energy_against_quadrature():
    """max(P, 0) on k = 0 arcs, where P = tau w changes sign at the roots of both quadratic
    factors (motoring, generating, plugging): 200 random arcs against adaptive quadrature."""
    from emtraj.motion.trajectory import poly_positive_energy
    rng = np.random.default_rng(7)
    for _ in range(200):
        m = Motor(10 ** rng.uniform(-6, -2), 10 ** rng.uniform(-6, -2) * rng.integers(0, 2),
                  10 ** rng.uniform(-4, -1) * rng.integers(0, 2), 10 ** rng.uniform(-1, 1.5), 10 ** rng.uniform(-2, 0))
        vc, ac, jc, h = rng.normal() * 50, rng.normal() * 500, rng.normal() * 1e4, 10 ** rng.uniform(-3, -1)

        def p(s):
            v, a = vc + ac * s + 0.5 * jc * s * s, ac + jc * s
            return max(float(m.power(v, a)), 0.0)

        tau = lambda s: m.torque(vc + ac * s + 0.5 * jc * s * s, ac + jc * s)  # noqa: E731
        grid = np.linspace(-h, h, 2001)
        ref = quad(p, -h, h, epsabs=0, epsrel=1e-12, limit=500,
                   points=[x for x in grid[1:-1:50]])[0]
        e = poly_positive_energy(m, vc, ac, jc, h)
        assert e == pytest.approx(ref, rel=1e-8, abs=1e-14 * max(abs(float(tau(0.0))) * abs(vc) * h, 1e-300))


RANDOM_SEEDS = range(300)


@pytest.mark.parametrize("chunk", range(6))
def test_random_cases(chunk):
    """300 seeded problems: BCs and limits on samples, energy <= the feasible double-S."""
    planned = 0
    for seed in RANDOM_SEEDS[chunk::6]:
        p = random_problem(seed)
        if p.motor.coefficients.lam * p.move.duration > MAX_LAMBDA_TF:
            continue  # outside the supported range (profile.MAX_LAMBDA_TF), a clear error
        tr = plan_regenerative(p.motor, p.limits, p.move)
        sampled_check(tr)
        planned += 1
        if math.isfinite(p.limits.acceleration) or math.isfinite(p.limits.jerk):
            ds = plan_double_s(p.motor, p.limits, p.move)
            assert tr.energy(True) <= ds.energy(True) * (1 + 1e-9), seed
    assert planned >= 45


def test_long_arc_energy_summed_over_pieces(monkeypatch):
    """Arc.regen_energy sums arcs with k h > ENERGY_MAX_KH over pieces (cosh(2 k h) in the
    closed form overflows past k h = 355): the sum equals the closed form where both hold."""
    import emtraj.motion.arcs as arcs_mod
    from emtraj.motion.arcs import Arc
    arc = Arc("optimal", 0.0, 2.0, 50.0, 1.0, 3.0, 0.0, 1e-19)  # k h = 50: a(h) = 5.2 rad/s^2
    coef = NUMERICAL_MOTOR.coefficients
    whole = arc.regen_energy(coef)
    pieces = []
    integrals = arcs_mod.arc_integrals
    monkeypatch.setattr(arcs_mod, "ENERGY_MAX_KH", 7.0)
    monkeypatch.setattr(arcs_mod, "arc_integrals", lambda k, h: pieces.append(k * h) or integrals(k, h))
    assert arc.regen_energy(coef) == pytest.approx(whole, rel=1e-12)
    assert len(pieces) == 8 and max(pieces) <= 7.0


def test_stiff_axis_past_lambda_tf_700_against_referee():
    """random_problem(142): lambda tf = 993, past the old limit of 700 (the energy integrals
    overflowed): both planners plan it, within their limits, and match the referee."""
    pytest.importorskip("casadi")
    from emtraj.planners.dissipative import plan_dissipative
    from emtraj.verify.referee import solve_referee
    p = random_problem(142)
    assert 900.0 < p.motor.coefficients.lam * p.move.duration < MAX_LAMBDA_TF
    for regen, plan in ((True, plan_regenerative), (False, plan_dissipative)):
        tr = plan(p.motor, p.limits, p.move)
        sampled_check(tr)
        ref = solve_referee(p.motor, p.limits, p.move, regen)
        assert tr.energy(regen) == pytest.approx(ref.energy_J, rel=1e-4), regen


# A move close to t_min on a lightly damped axis (lambda tf = 39): the optimum brakes its entry
# past a = 0 (the velocity overshoots) and enters an arc that dips; the double-S costs 0.03 % more.
NEAR_TMIN_MOTOR = Motor(5.65335153201822e-06, 2.6334224193314943e-05, 0.0, 0.481732514553654,
                        0.07340516425870913)
NEAR_TMIN_LIMITS = Limits(106.14768473095043, 9918.300530597739, 26765.155106203063)
NEAR_TMIN_MOVE = Move(-2.8284689044392195, -31.477034295668908, 0.40256315916704893)  # 1.017 t_min


def test_braked_entry_overshoots_into_a_dipping_arc_near_tmin():
    tr = plan_regenerative(NEAR_TMIN_MOTOR, NEAR_TMIN_LIMITS, NEAR_TMIN_MOVE)
    sampled_check(tr)
    assert tr.structure == ["jerk_up", "jerk_down", "optimal", "jerk_down", "jerk_up"]
    sol = tr.meta.solution
    assert sol.entry_ratio < 0.0 and sol.jm > 0.0  # entered with a < 0: the arc's velocity dips
    pk = tr.peaks()
    assert pk["velocity"] > abs(sol.vm) * 1.03  # the overshoot, inside the braking ramp
    assert pk["jerk"] == pytest.approx(NEAR_TMIN_LIMITS.jerk, rel=1e-12)
    ds = plan_double_s(NEAR_TMIN_MOTOR, NEAR_TMIN_LIMITS, NEAR_TMIN_MOVE)
    assert tr.energy(True) < ds.energy(True) * (1.0 - 2.9e-4)


@pytest.mark.parametrize("ratio", [1.0005, 1.002, 1.017, 1.05, 1.2])  # 1.0005: the velocity peak meets vlim
def test_near_tmin_braked_entry_against_referee(ratio):
    """Near t_min the planner is at most 1e-6 above the referee (the double-S it returned
    before was 3e-5 to 3e-4 above)."""
    pytest.importorskip("casadi")
    from emtraj.verify.referee import solve_referee
    tm = tmin(abs(NEAR_TMIN_MOVE.distance), NEAR_TMIN_LIMITS.velocity, NEAR_TMIN_LIMITS.acceleration,
              NEAR_TMIN_LIMITS.jerk)
    move = Move(NEAR_TMIN_MOVE.start, NEAR_TMIN_MOVE.end, ratio * tm)
    tr = plan_regenerative(NEAR_TMIN_MOTOR, NEAR_TMIN_LIMITS, move)
    sampled_check(tr)
    assert tr.meta.solution.structure == "B"
    ref = solve_referee(NEAR_TMIN_MOTOR, NEAR_TMIN_LIMITS, move, True)
    assert tr.energy(True) <= ref.energy_J * (1.0 + 1e-6)


@pytest.mark.parametrize("seed", [1587, 1652, 1620])
def test_braked_entry_with_a_final_jerk_up_piece_against_referee(seed):
    """Where the best end-jerk ratio is r = -1 (the arc starts at +jlim), the family goes on
    with a +jlim piece before the arc: [+j, -j, +j] -> arc.  These were 1.3e-4 to 6.6e-4
    above the referee with the family ending at r = -1 (and dearer still before it)."""
    pytest.importorskip("casadi")
    from emtraj.verify.randomcases import bench_problem
    from emtraj.verify.referee import solve_referee
    p = bench_problem(seed)
    tr = plan_regenerative(p.motor, p.limits, p.move)
    sampled_check(tr)
    sol = tr.meta.solution
    assert sol.structure == "B" and sol.pieces[3] > 0.0
    assert tr.structure[:4] == ["jerk_up", "jerk_down", "jerk_up", "optimal"]
    ref = solve_referee(p.motor, p.limits, p.move, True)
    assert tr.energy(True) <= ref.energy_J * (1.0 + 1e-6)


def _braked_solver(seed):
    from emtraj.verify.randomcases import bench_problem
    from emtraj.planners.regenerative import RegenSolver
    p = bench_problem(seed)
    return RegenSolver(p.motor.in_move_frame(p.move.direction), p.limits, abs(p.move.distance),
                       p.move.duration)


@pytest.mark.parametrize("seed", [1978, 82, 629])  # r interior: after an alim plateau, without, r < 0
def test_braked_entry_switching_function_is_the_energy_slope_in_r(seed):
    """The braked entry's optimality condition in r: the energy's slope along the family is a
    positive multiple of -G(t_sw) (dt_sw/dr < 0), so the energy falls where G > 0, and the
    member at the root of G is the minimum over r (below its neighbours and a grid)."""
    sv = _braked_solver(seed)
    r_opt = sv.stationary_r(-1.0, 1.0)
    assert r_opt is not None and -1.0 < r_opt < 1.0
    e_opt = sv.energy(sv.solve_member(r_opt, False))
    for r in (-0.9, -0.4, 0.3, 0.8):
        lo, hi = sv.solve_member(r - 1e-4, False), sv.solve_member(r + 1e-4, False)
        slope = (sv.energy(hi) - sv.energy(lo)) / 2e-4
        G = sv.entry_switching(sv.solve_member(r, False), r)
        assert slope * G < 0.0, (r, slope, G)
    grid = [sv.energy(sv.solve_member(r, False)) for r in np.linspace(-1.0, 1.0, 21)]
    assert e_opt <= min(grid) * (1.0 + 1e-15)
    for dr in (-1e-3, 1e-3):
        assert e_opt <= sv.energy(sv.solve_member(r_opt + dr, False))


def test_braked_entry_td_slope_is_the_energy_slope():
    """Along td (r = -1) the slope of `td_slope` times 4 jlim (twice the half's 2 jlim) is the
    derivative of the energy (central differences of the closed form, to 1 %), on bench
    problem 9, whose optimum is that family's (at the end of the members that fit)."""
    sv = _braked_solver(9)
    for f in (0.0003, 0.0006, 0.001, 0.0015):
        td, dt = f * sv.tf, 2e-5 * sv.tf
        fd = (sv.energy(sv.solve_member(-1.0, False, td + dt))
              - sv.energy(sv.solve_member(-1.0, False, td - dt))) / (2.0 * dt)
        slope = 4.0 * sv.jlim * sv.td_slope(sv.solve_member(-1.0, False, td))
        assert slope == pytest.approx(fd, rel=1e-2)
    e, sol = sv.braked_entry()
    assert sol.pieces[3] > 0.0
    assert e <= 1.2413112346 * (1.0 + 1e-10)  # J: the bounded minimisation's member, or cheaper


@pytest.mark.parametrize("seed", [68, 99])  # with a cruise: without and after an alim plateau
def test_braked_entry_cruise_slope_is_the_energy_slope(seed):
    """With a cruise at vlim (B+v) twice `cruise_slope` is the derivative of the energy in r
    (central differences, to 1e-4), and the member at its root is the family's minimum."""
    sv = _braked_solver(seed)
    for r in (0.2, 0.4, 0.6, 0.8):
        fd = (sv.energy(sv.solve_member(r + 1e-4, True)) - sv.energy(sv.solve_member(r - 1e-4, True))) / 2e-4
        assert 2.0 * sv.cruise_slope(sv.solve_member(r, True), r) == pytest.approx(fd, rel=1e-4)
    r_opt = sv.stationary_cruise()
    assert r_opt is not None and 0.0 < r_opt < 1.0
    e_opt = sv.energy(sv.solve_member(r_opt, True))
    for dr in (-1e-3, 1e-3):
        assert e_opt <= sv.energy(sv.solve_member(r_opt + dr, True))


def dense_positive_energy(tr, arc, n=400):
    """The integral of max(P, 0) over an arc by adaptive quadrature on n equal pieces."""
    f = lambda t: max(float(tr.power(t)[0]), 0.0)  # noqa: E731
    edges = np.linspace(arc.t0, arc.t1, n + 1)
    return sum(quad(f, lo, hi, epsabs=0, epsrel=1e-13, limit=200)[0] for lo, hi in zip(edges[:-1], edges[1:]))


def test_narrow_negative_power_dip_is_found():
    tr = plan_regenerative(DIP_MOTOR, DIP_LIMITS, DIP_MOVE)
    (arc,) = [a for a in tr.arcs if a.kind == "optimal"]
    roots = [arc.t_mid + s for s in tr.power_roots(arc)]
    assert len(roots) == 2 and 0.04709 < roots[0] < 0.04711 and 0.04756 < roots[1] < 0.04757
    for t in roots:  # each is a sign change of P, to rounding
        p = tr.power(np.array([t - 1e-9, t + 1e-9]))
        assert p[0] * p[1] < 0.0
    ref = sum(dense_positive_energy(tr, a) if a.k > 0 else
              quad(lambda t: max(float(tr.power(t)[0]), 0.0), a.t0, a.t1, epsabs=0, epsrel=1e-13, limit=200)[0]
              for a in tr.arcs)
    assert tr.energy(False) == pytest.approx(ref, rel=1e-12)
    assert tr.energy(False) > tr.energy(True) * (1.0 + 1e-6)  # the dip's generated energy


def _arc_with_torque_roots(rng, m, k, s1, s2, scale):
    """An arc of rate k whose torque is zero exactly at local times s1, s2: z tau is a quadratic in
    z = e^{k s} (trajectory module doc), here scale (z - z1)(z - z2)."""
    from emtraj.motion.arcs import Arc
    z1, z2 = math.exp(k * s1), math.exp(k * s2)
    t2, t1, t0 = scale, -scale * (z1 + z2), scale * z1 * z2
    A = t2 / (m.inertia + m.viscous_friction / k)
    B = t0 / (m.inertia - m.viscous_friction / k)
    v0 = (t1 - m.constant_torque) / m.viscous_friction
    ac, jc = A + B, k * (A - B)
    return Arc("optimal", 0.0, 0.0, k, 0.0, v0 + jc / (k * k), ac, jc)


@pytest.mark.filterwarnings("ignore::scipy.integrate.IntegrationWarning")  # kinks of random arcs' P
def test_power_roots_of_exponential_arcs_against_quadrature():
    """max(P, 0) on k > 0 arcs: 60 random arcs, and 60 built with a torque dip of 1e-3 to 1e-6
    of the arc's length (or a torque that touches zero), against adaptive quadrature."""
    from dataclasses import replace
    from emtraj.motion.trajectory import Trajectory
    rng = np.random.default_rng(11)
    for i in range(120):
        m = Motor(10 ** rng.uniform(-6, -3), 10 ** rng.uniform(-6, -3), 10 ** rng.uniform(-4, -2) * rng.integers(0, 2),
                  10 ** rng.uniform(-1, 1.5), 10 ** rng.uniform(-2, 0))
        k = m.coefficients.lam * 10 ** rng.uniform(-0.5, 0.5)
        h = 10 ** rng.uniform(-1, 1) / k
        if i < 60:
            from emtraj.motion.arcs import Arc
            arc = Arc("optimal", 0.0, 0.0, k, 0.0, rng.normal() * 50, rng.normal() * 500, rng.normal() * 500 * k)
            dips = []
        else:
            s1 = rng.uniform(-0.8, 0.8) * h
            s2 = s1 + (0.0 if i % 10 == 0 else 2.0 * h * 10 ** rng.uniform(-6, -3))
            arc = _arc_with_torque_roots(rng, m, k, s1, s2, 10 ** rng.uniform(-4, 0))
            dips = [s1, s2]
        arc = replace(arc, duration=2.0 * h)
        tr = Trajectory([arc], m, Limits(), Move(0.0, 1.0, 2.0 * h), "regenerative", "", 0.0)
        f = lambda s: max(float(m.power(arc.state(s)[1], arc.state(s)[2])), 0.0)  # noqa: E731
        edges = sorted(set(np.linspace(-h, h, 401)) | set(dips))
        ref = sum(quad(f, lo, hi, epsabs=0, epsrel=1e-13, limit=200)[0] for lo, hi in zip(edges[:-1], edges[1:]))
        scale = quad(lambda s: abs(float(m.power(arc.state(s)[1], arc.state(s)[2]))), -h, h, limit=200)[0]
        assert tr.energy(False) == pytest.approx(ref, rel=1e-11, abs=1e-13 * scale), i
        if dips and dips[1] > dips[0]:  # both ends of the dip are found (to a fraction of its width:
            w = dips[1] - dips[0]  # the torque is a sum of large terms there, so that well posed)
            assert len([r for r in tr.power_roots(arc) if dips[0] - 0.1 * w < r < dips[1] + 0.1 * w]) == 2, i


def test_power_roots_of_a_tiny_rate_arc():
    """k h = 3.7e-7: solved in z = e^{k s} the factors' quadratic cancels (j_c/k^2 is 2e15
    times v_c) and a root of w is lost (E-hat 6.4e-6 low); in sigma = (z - 1)/k it is kept."""
    from emtraj.motion.arcs import Arc
    from emtraj.axis.limits import Limits, Move
    from emtraj.motion.trajectory import Trajectory
    m = Motor(0.00019155645004827331, 1.417421503702842e-05, 0.009808824435238884,
              0.561640494033579, 0.5695682078059873)
    arc = Arc("optimal", 0.0, 0.3995372913510707, 1.857291633999426e-06, 0.0,
              0.25303775671971634, 25.880910402454287, -5936.938071497456)
    traj = Trajectory([arc], m, Limits(), Move(0.0, 1.0, arc.duration), "regenerative", "", 0.0)
    roots = traj.power_roots(arc)
    assert len(roots) == 3
    h = 0.5 * arc.duration
    cuts = sorted(r + h for r in roots)
    ref = quad(lambda t: max(float(traj.power(t)[0]), 0.0), 0.0, arc.duration, points=cuts,
               limit=500, epsabs=0.0, epsrel=1e-13)[0]
    assert traj.energy(False) == pytest.approx(ref, rel=1e-12)


def _plain_bisection(fits, inside, outside, halvings):
    for _ in range(halvings):
        mid = 0.5 * (inside + outside)
        inside, outside = (mid, outside) if fits(mid) else (inside, mid)
    return inside


@pytest.mark.parametrize("end, inside, outside", [(0.3, 0.0, 1.0), (-0.7137, 0.0, -1.0), (0.4321, 1.0, -1.0),
                                                   (0.123456789, 0.0, 0.25)])
def test_fitting_end_is_the_bisection_with_few_probes(end, inside, outside):
    from emtraj.planners.regenerative import BISECTIONS, fitting_end
    d = 1.0 if outside > inside else -1.0
    probes = []

    def probe(x):  # a margin with a smooth nonlinear root at `end`; no reach
        probes.append(x)
        m = d * (end - x) * (1.0 + 0.3 * x * x)
        return m >= 0.0, m, 1.0

    fits = lambda x: probe(x)[0]  # noqa: E731
    want = _plain_bisection(fits, inside, outside, BISECTIONS)
    probes.clear()
    assert fitting_end(probe, inside, outside) == want
    assert len(set(probes)) <= 14  # instead of one per halving (32)


def test_fitting_end_follows_the_reach_where_members_stop_solving():
    from emtraj.planners.regenerative import BISECTIONS, fitting_end
    calls = []

    def probe(x):  # no member past 0.0207 (no margin there), the reach changes sign at it
        calls.append(x)
        solves = x <= 0.0207
        return solves, (math.inf if solves else None), 2e-9 * (1.0 - x / 0.0207)

    want = _plain_bisection(lambda x: x <= 0.0207, 0.0, 0.25, BISECTIONS)
    calls.clear()
    assert fitting_end(probe, 0.0, 0.25) == want
    assert len(set(calls)) <= 22  # instead of 32


@pytest.mark.parametrize("hint", [None, (0.61, -3.0), (0.2, -1.0), (0.7390851332151607, -1.67), (0.95, 5.0)])
def test_warm_root_equals_the_cold_root(hint):
    from scipy.optimize import brentq
    from emtraj.planners.regenerative import warm_root
    f = lambda x: math.cos(x) - x  # noqa: E731
    cold = brentq(f, 0.0, 1.0, xtol=1e-30, rtol=8.9e-16, maxiter=200)
    assert warm_root(f, 0.0, 1.0, 1.0, hint, 1e-30) == pytest.approx(cold, rel=4e-15)
    # to an xtol: within it of the root
    assert abs(warm_root(f, 0.0, 1.0, 1.0, hint, 1e-6) - cold) <= 1e-6
