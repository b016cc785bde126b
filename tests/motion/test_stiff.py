"""Stiff axes (lambda tf >> 1400): the scaled centre state of `emtraj.motion.arcs`, and the planners
on the bench problems that are out of range without it (lambda tf past the plain basis)."""
from __future__ import annotations

import math

import pytest

from emtraj.motion.arcs import Arc, basis, log_positive_quadratic_roots, real_quadratic_roots
from emtraj.planners.dissipative import plan_dissipative
from emtraj.motion.profile import MAX_LAMBDA_TF
from emtraj.verify.randomcases import bench_problem
from emtraj.planners.regenerative import plan_regenerative
from emtraj.axis.limits import Move
from support import sampled_check


@pytest.mark.parametrize("s", [-3.0, -0.5, 0.0, 1e-3, 2.0, 6.0])
def test_scaled_basis_is_the_plain_basis_times_exp_minus_E(s):
    """Where both are in range (k s <= 300, E = 120) they agree to rounding: relative, and
    near s = 0, where C2 and S3 subtract terms in e^{-E}, to E eps of those terms (e^{k s - E}
    carries the rounding of its argument, as the time s itself does: k h eps)."""
    k, E = 50.0, 120.0
    plain, scaled = basis(k, s), basis(k, s, E)
    eps = 2.2e-16
    for n, (p, q) in enumerate(zip(plain, scaled)):
        assert q == pytest.approx(p * math.exp(-E), rel=1e-13, abs=4.0 * E * eps * math.exp(-E) / k ** n)


def test_scaled_arc_holds_past_double_range():
    """An arc of k h = 3000 about its a = 0 centre: a(+-h) = +-a_end, though a_c e^{k h} would
    overflow and the centre jerk a_end k / sinh(k h) underflow.  Its pieces tile it and meet."""
    k, h, a_end = 1000.0, 3.0, 2.0
    E = k * h
    J = a_end * k / (0.5 * (1.0 - math.exp(-2.0 * E)))  # j_c e^{E}, a(h) = j_c sinh(k h)/k
    arc = Arc("optimal", 0.0, 2.0 * h, k, 0.0, 5.0, 0.0, J, E)
    _, v_end, a, j = arc.state(h)
    assert a == pytest.approx(a_end, rel=1e-14) and j == pytest.approx(k * a_end, rel=1e-14)
    assert v_end == pytest.approx(5.0 + a_end / k, rel=1e-14)  # v - v_c = a tanh(k h/2)/k
    assert arc.state(-h)[2] == pytest.approx(-a_end, rel=1e-14)
    pieces = arc.span("optimal", 0.0, -h, 2.0 * h, 40.0)
    assert len(pieces) == 150 and all(p.scale == 0.0 for p in pieces)
    for left, right in zip(pieces, pieces[1:]):
        for x, y in zip(left.end_state(), right.start_state()):
            assert x == pytest.approx(y, rel=1e-12, abs=1e-12)
    assert pieces[-1].end_state()[2] == pytest.approx(a_end, rel=1e-12)
    with pytest.raises(ValueError, match="span"):
        arc.state_v([0.0])


def test_log_roots_match_the_plain_roots_and_survive_underflow():
    c2, c1, c0 = 2.0, -7.0, 3.0  # roots 0.5 and 3
    plain = sorted(math.log(z) for z in real_quadratic_roots(c2, c1, c0) if z > 0.0)
    assert sorted(log_positive_quadratic_roots(c2, c1, c0)) == plain
    # c0 e^{-2000}: the small root 3/7 e^{-2000} is far below double's range, its log is not
    logs = sorted(log_positive_quadratic_roots(c2, c1, c0, -2000.0))
    assert logs[0] == pytest.approx(math.log(3.0 / 7.0) - 2000.0, rel=1e-15)
    assert logs[1] == pytest.approx(math.log(3.5), rel=1e-15)


# The bench problems past lambda tf = 1400 (refused before the scaled arcs) and their
# referee energies (casadi, 300 intervals; regenerative, dissipative), J.
STIFF_BENCH = {
    438: (1480, 425.9286941, 428.1682591),
    1668: (1756, 0.01021913788, 0.01435902015),
    1248: (1828, 0.03744601159, 0.03744601159),
    298: (2998, 0.1185311616, 0.1185311615),
    1606: (3931, 0.01017496463, 0.01017496463),
    992: (7061, 1.42262864, 1.422647423),
}


@pytest.mark.parametrize("seed", [438, 1668, 1248])
def test_stiff_bench_problems_against_the_referee(seed):
    _check_bench(seed)


@pytest.mark.slow
@pytest.mark.parametrize("seed", [298, 1606, 992])
def test_stiffer_bench_problems_against_the_referee(seed):
    _check_bench(seed)


def _check_bench(seed):
    """Planned, within limits and BCs, and at the referee's energy (within 0.1 % regen and
    0.5 % dissip, the bench's bar; the planners come out within 0.03 %)."""
    lam_tf, e_regen, e_dissip = STIFF_BENCH[seed]
    p = bench_problem(seed)
    assert p.motor.coefficients.lam * p.move.duration == pytest.approx(lam_tf, abs=1.0)
    regen = plan_regenerative(p.motor, p.limits, p.move)
    dissip = plan_dissipative(p.motor, p.limits, p.move)
    for tr in (regen, dissip):
        sampled_check(tr)
        assert all(a.scale == 0.0 and a.k * a.duration <= 40.0 * (1 + 1e-12) for a in tr.arcs)
        # the pieces of one arc are one entry of `structure`, and no switch between them
        assert len(tr.switch_times) == len(tr.structure) - 1 < len(tr.arcs)
    assert regen.energy(True) == pytest.approx(e_regen, rel=1e-3)
    assert dissip.energy(False) == pytest.approx(e_dissip, rel=5e-3)
    assert dissip.energy(False) <= regen.energy(False) * (1 + 1e-9)


@pytest.mark.slow
def test_lambda_tf_2e4_against_the_referee():
    """bench_problem(992) stretched to lambda tf = 2e4 (MAX_LAMBDA_TF, 510 pieces): the
    referee (300 intervals) gives 4.029700961 J regenerative and 4.029718267 J dissipative."""
    p = bench_problem(992)
    k = MAX_LAMBDA_TF / (p.motor.coefficients.lam * p.move.duration)
    move = Move(p.move.start, p.move.start + k * p.move.distance, k * p.move.duration * (1 - 1e-12))
    regen = plan_regenerative(p.motor, p.limits, move)
    dissip = plan_dissipative(p.motor, p.limits, move)
    for tr in (regen, dissip):
        sampled_check(tr, n=20001)
    assert regen.energy(True) == pytest.approx(4.029700961, rel=1e-6)
    assert dissip.energy(False) == pytest.approx(4.029718267, rel=1e-5)
