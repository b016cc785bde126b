"""The referee (emtraj.verify.referee) and `emtraj verify`: the planners against an independent solver.

The referee's energy is the exact energy of a feasible profile, so a planner
may sit below it (by the referee's discretisation error, ~1e-6 at N = 300)
but never above it by more than the 0.1 % tolerance.
"""
from __future__ import annotations

import json
import math
import sys

import numpy as np
import pytest

pytest.importorskip("casadi")

from conftest import EXAMPLES, LAB_LIMITS, LAB_MOTOR, NUMERICAL_LIMITS, NUMERICAL_MOTOR  # noqa: E402

from emtraj.planners.baselines import plan_double_s  # noqa: E402
from emtraj.cli import main  # noqa: E402
from emtraj.errors import EmtrajError, InfeasibleError, PlannerError  # noqa: E402
from emtraj.axis.model import Motor  # noqa: E402
from emtraj.verify.referee import mesh, require_casadi, solve_referee  # noqa: E402
from emtraj.planners.regenerative import plan_regenerative  # noqa: E402
from emtraj.motion.tmin import tmin  # noqa: E402
from emtraj.axis.limits import Limits, Move  # noqa: E402

TOL = 1e-3  # 0.1 %: the planner against the referee
REFEREE_ACCURACY = 2e-5  # the referee's own discretisation error at N = 300 (module doc: ~1e-6)
FEASIBILITY_TOL = 1e-6


def gap(planner_energy: float, referee_energy: float) -> float:
    """Relative excess of the planner over the referee (positive: planner worse)."""
    return (planner_energy - referee_energy) / abs(referee_energy)


def check_referee_profile(res):
    assert res.success, res.status
    errs = res.trajectory.violations(FEASIBILITY_TOL)
    assert errs == [], errs
    assert res.energy_J == pytest.approx(res.trajectory.energy(res.regenerative), rel=1e-15)


# -- (a) the paper's numerical case --------------------------------------------

@pytest.fixture(scope="module")
def numerical():
    out = {}
    for tf in (0.20, 0.185):
        move = Move(0.0, 44.0, tf)
        out[tf] = (plan_regenerative(NUMERICAL_MOTOR, NUMERICAL_LIMITS, move),
                   solve_referee(NUMERICAL_MOTOR, NUMERICAL_LIMITS, move, True))
    return out


@pytest.mark.parametrize("tf", [0.20, 0.185])
def test_numerical_regenerative_planner_matches_referee(numerical, tf):
    planner, ref = numerical[tf]
    check_referee_profile(ref)
    g = gap(planner.energy(True), ref.energy_J)
    assert abs(g) <= TOL, (planner.energy(True), ref.energy_J)
    # the planner is the exact optimum: at most rounding above the referee,
    # and below it by no more than the referee's discretisation error
    assert -REFEREE_ACCURACY <= g <= 1e-9, (planner.energy(True), ref.energy_J)


def test_numerical_velocity_limit_active_only_at_185ms(numerical):
    vlim = NUMERICAL_LIMITS.velocity
    peak_185 = numerical[0.185][1].trajectory.peaks()["velocity"]
    assert abs(peak_185 - vlim) <= 5e-3 * vlim
    assert peak_185 <= vlim * (1.0 + FEASIBILITY_TOL)
    # at 0.20 s only the jerk and acceleration limits are active (docs/errata.md)
    pk = numerical[0.20][1].trajectory.peaks()
    assert pk["velocity"] < 0.95 * vlim
    assert pk["acceleration"] == pytest.approx(NUMERICAL_LIMITS.acceleration, rel=1e-4)
    assert pk["jerk"] == pytest.approx(NUMERICAL_LIMITS.jerk, rel=1e-4)


def test_referee_discretisation_error_is_far_below_tolerance():
    """N = 150, 300 and 600 agree to well below 0.1 % (module doc: the measured table)."""
    move = Move(0.0, 44.0, 0.185)
    e = {n: solve_referee(NUMERICAL_MOTOR, NUMERICAL_LIMITS, move, True, n).energy_J
         for n in (150, 300, 600)}
    exact = plan_regenerative(NUMERICAL_MOTOR, NUMERICAL_LIMITS, move).energy(True)
    assert 0.0 <= e[600] / exact - 1.0 <= 1e-7
    assert 0.0 <= e[300] / exact - 1.0 <= 1e-6
    assert 0.0 <= e[150] / exact - 1.0 <= 1e-5


# -- (b) the lab flywheel -------------------------------------------------------

def test_lab_regenerative_planner_matches_referee():
    move = Move(0.0, 230.0, 2.3)
    planner = plan_regenerative(LAB_MOTOR, LAB_LIMITS, move)
    ref = solve_referee(LAB_MOTOR, LAB_LIMITS, move, True)
    check_referee_profile(ref)
    g = gap(planner.energy(True), ref.energy_J)
    assert abs(g) <= TOL
    assert -REFEREE_ACCURACY <= g <= 1e-9
    # the velocity limit is active on this move (examples/lab_flywheel.toml)
    assert ref.trajectory.peaks()["velocity"] == pytest.approx(LAB_LIMITS.velocity, rel=1e-4)


# -- the referee on its own -------------------------------------------------------

def test_negative_move_is_the_mirror_image():
    """C is pure Coulomb here: the move 44 -> 0 costs what 0 -> 44 costs, with mirrored profiles."""
    fwd = solve_referee(NUMERICAL_MOTOR, NUMERICAL_LIMITS, Move(0.0, 44.0, 0.2), True)
    back = solve_referee(NUMERICAL_MOTOR, NUMERICAL_LIMITS, Move(44.0, 0.0, 0.2), True)
    check_referee_profile(back)
    assert back.energy_J == pytest.approx(fwd.energy_J, rel=1e-9)
    np.testing.assert_allclose(back.pos, 44.0 - fwd.pos, atol=1e-9 * 44)
    np.testing.assert_allclose(back.vel, -fwd.vel, atol=1e-9 * 300)


def test_no_jerk_limit_steps_the_acceleration_at_the_ends():
    """Eq. 21 (no limit active): the acceleration steps at 0 and tf, and the planner agrees."""
    move = Move(1.0, 45.0, 0.3)
    lim = Limits()
    ref = solve_referee(NUMERICAL_MOTOR, lim, move, True)
    check_referee_profile(ref)
    planner = plan_regenerative(NUMERICAL_MOTOR, lim, move)
    assert abs(gap(planner.energy(True), ref.energy_J)) <= REFEREE_ACCURACY
    a0 = planner.sample(0.0).acc[0]
    assert a0 > 0.0
    assert ref.acc[0] == pytest.approx(a0, rel=1e-3)
    assert ref.acc[-1] == pytest.approx(-a0, rel=1e-3)


def test_dissipative_referee_improves_on_the_regenerative_profile():
    move = Move(0.0, 230.0, 2.3)
    reg = solve_referee(LAB_MOTOR, LAB_LIMITS, move, True)
    dis = solve_referee(LAB_MOTOR, LAB_LIMITS, move, False, warm_start=reg)
    check_referee_profile(dis)
    # each optimum is the best in its own accounting
    assert dis.energy_J < reg.trajectory.energy(False) * (1.0 - 0.01)
    assert reg.energy_J <= dis.trajectory.energy(True) * (1.0 + 1e-9)
    # the lab case has a zero-torque coast (section 4.2): P ~ 0 over a stretch
    p = dis.trajectory.power(np.linspace(0.0, 2.3, 2301))
    assert np.mean(np.abs(p) < 1e-3 * np.max(p)) > 0.05


def test_dissipative_start_does_not_matter_on_the_lab_case():
    move = Move(0.0, 230.0, 2.3)
    default = solve_referee(LAB_MOTOR, LAB_LIMITS, move, False)
    other = solve_referee(LAB_MOTOR, LAB_LIMITS, move, False,
                          warm_start=plan_double_s(LAB_MOTOR, LAB_LIMITS, move))
    assert other.energy_J == pytest.approx(default.energy_J, rel=1e-7)


@pytest.mark.parametrize("name", ["numerical_200ms", "numerical_185ms", "lab_flywheel"])
def test_dissipative_planner_not_above_referee(name):
    from emtraj.planners.axisfile import load_axis
    from emtraj.planners.dissipative import plan_dissipative
    axis = load_axis(EXAMPLES / f"{name}.toml")
    try:
        planner = plan_dissipative(axis.motor, axis.limits, axis.move)
    except PlannerError as exc:
        if "not available" in str(exc):
            pytest.skip(str(exc))
        raise
    ref = solve_referee(axis.motor, axis.limits, axis.move, False)
    check_referee_profile(ref)
    g = gap(planner.energy(False), ref.energy_J)
    assert g <= TOL, (planner.energy(False), ref.energy_J)


def test_zero_move_and_infeasible_duration():
    hold = solve_referee(LAB_MOTOR, LAB_LIMITS, Move(3.0, 3.0, 1.0), True)
    assert hold.success and hold.energy_J == 0.0  # Coulomb-only C: no holding torque
    tm = tmin(44.0, NUMERICAL_LIMITS.velocity, NUMERICAL_LIMITS.acceleration, NUMERICAL_LIMITS.jerk)
    with pytest.raises(InfeasibleError):
        solve_referee(NUMERICAL_MOTOR, NUMERICAL_LIMITS, Move(0.0, 44.0, tm), True)
    with pytest.raises(EmtrajError):
        solve_referee(NUMERICAL_MOTOR, NUMERICAL_LIMITS, Move(0.0, 44.0, 0.2), True, n_intervals=1)


def test_missing_casadi_is_one_clear_error(monkeypatch):
    monkeypatch.setitem(sys.modules, "casadi", None)  # import casadi -> ImportError
    with pytest.raises(EmtrajError, match=r"pip install emtraj\[verify\]"):
        require_casadi()


def test_mesh_is_graded_at_the_ends():
    h = mesh(300)
    assert h.sum() == pytest.approx(1.0, rel=1e-14)
    assert h[0] == pytest.approx(h[150] / 1000.0, rel=1e-9)
    assert h[-1] == h[0]
    assert np.all(h > 0.0)


# -- (c) random regenerative problems ---------------------------------------------

def random_case(rng: np.random.Generator, i: int):
    """Motor, limits and move; the category of case i cycles through the combinations.

    Limits: every on/off pattern (i mod 8).  F: exactly 0 every 5th case,
    else lambda tf log-uniform in [0.01, 30].  C: 0 or > 0 (with a gravity
    part in some), alternating.  Direction: alternating in pairs.  Motors:
    I from 1e-6 to 1e-2 kg m^2.  Duration: 1.01 to 10 t_min (log-uniform,
    with the extremes exactly every 7th case).
    """
    inertia = 10 ** rng.uniform(-6, -2)
    k = 10 ** rng.uniform(0, 4.5)  # Ra / kt^2
    kt = 10 ** rng.uniform(-2, 0)
    ra = k * kt * kt
    dist = 10 ** rng.uniform(-0.3, 2.7)
    t0 = 10 ** rng.uniform(-1.3, 0.7)
    on = [(i >> b) & 1 == 1 for b in range(3)]
    lim = Limits(dist / t0 * rng.uniform(1.1, 3.0) if on[0] else math.inf,
                 dist / t0 ** 2 * rng.uniform(4.0, 20.0) if on[1] else math.inf,
                 dist / t0 ** 3 * rng.uniform(30.0, 500.0) if on[2] else math.inf)
    tm = tmin(dist, lim.velocity, lim.acceleration, lim.jerk)
    factor = {0: 1.01, 3: 10.0}.get(i % 7, 10 ** rng.uniform(math.log10(1.01), 1.0))
    tf = tm * factor if tm > 0.0 else t0 * factor
    if i % 5 == 0:
        friction = 0.0
    else:
        lam = 10 ** rng.uniform(-2, 1.5) / tf
        friction = (-1.0 + math.sqrt(1.0 + 4.0 * (k * lam * inertia) ** 2)) / (2.0 * k)
    c = 0.0 if i % 2 == 0 else rng.uniform(0.01, 0.5) * inertia * dist / t0 ** 2
    g = rng.uniform(-1.0, 1.0) * c if i % 4 == 1 else 0.0
    motor = Motor(inertia, friction, c, ra, kt, g)
    start = rng.uniform(-10.0, 10.0)
    sign = 1.0 if (i // 2) % 2 == 0 else -1.0
    return motor, lim, Move(start, start + sign * dist, tf)


def check_random(seed: int, i: int):
    motor, lim, move = random_case(np.random.default_rng([seed, i]), i)
    case = f"case {i} (seed {seed}): {motor}, {lim}, {move}"
    planner = plan_regenerative(motor, lim, move)
    ref = solve_referee(motor, lim, move, True)
    check_referee_profile(ref)
    g = gap(planner.energy(True), ref.energy_J)
    assert abs(g) <= TOL, f"{case}: planner {planner.energy(True)!r} J, referee {ref.energy_J!r} J"


@pytest.mark.parametrize("i", range(32))
def test_random_regenerative_planner_matches_referee(i):
    check_random(2023, i)


@pytest.mark.slow
@pytest.mark.parametrize("i", range(150))
def test_random_regenerative_planner_matches_referee_large(i):
    check_random(1766, i)


# -- (d) emtraj verify --------------------------------------------------------------

def test_verify_cli_prints_both_energies(capsys):
    rc = main(["verify", str(EXAMPLES / "numerical_200ms.toml")])
    out = capsys.readouterr().out
    assert rc == 0
    assert "regenerative:" in out and "dissipative:" in out
    assert out.count("referee  ") == 2
    ref_regen = solve_referee(NUMERICAL_MOTOR, NUMERICAL_LIMITS, Move(0.0, 44.0, 0.2), True)
    assert f"{ref_regen.energy_J:.9g} J" in out  # energies from 1 J up are in J
    assert "gap" in out


def test_verify_cli_json(capsys):
    rc = main(["verify", str(EXAMPLES / "numerical_185ms.toml"), "--json", "--intervals", "200"])
    rep = json.loads(capsys.readouterr().out)
    assert rc == 0 and rep["ok"] is True and rep["intervals"] == 200
    r = rep["regenerative"]
    assert r["referee"]["intervals"] == 200
    assert abs(r["gap_percent"]) <= 100 * TOL
    assert r["planner"]["energy_J"] == pytest.approx(r["referee"]["energy_J"], rel=TOL)
    assert rep["dissipative"]["referee"]["energy_J"] > r["referee"]["energy_J"]


def test_verify_cli_reports_an_unavailable_planner(capsys, monkeypatch):
    import emtraj.commands.verify as verify_cmd

    real = verify_cmd.plan

    def fake(axis, regenerative=None, profile="optimal", engine=None):
        if regenerative is False:
            raise PlannerError("the dissipative planner is not available yet: use --regenerative")
        return real(axis, regenerative, profile, engine)

    monkeypatch.setattr(verify_cmd, "plan", fake)
    rc = main(["verify", str(EXAMPLES / "lab_flywheel.toml"), "--intervals", "100"])
    out = capsys.readouterr().out
    assert rc == 0
    assert "n/a: the dissipative planner is not available yet" in out
    assert out.count(" mJ in ") == 3  # both referee energies, the regenerative planner's


def test_verify_cli_bad_file_exits_2_with_one_line(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text("[motor]\ninertia = 'heavy'\n")
    rc = main(["verify", str(bad)])
    cap = capsys.readouterr()
    assert rc == 2
    assert cap.out == ""
    assert len(cap.err.strip().splitlines()) == 1 and cap.err.startswith("emtraj verify: error:")


def test_verify_cli_infeasible_duration_exits_2(tmp_path, capsys):
    text = (EXAMPLES / "numerical_200ms.toml").read_text().replace("duration = 0.20", "duration = 0.1")
    axis = tmp_path / "fast.toml"
    axis.write_text(text)
    rc = main(["verify", str(axis)])
    cap = capsys.readouterr()
    assert rc == 2 and "t_min" in cap.err and len(cap.err.strip().splitlines()) == 1
