"""A fast axis in the closed loop: the 400 W servo of examples/servo_400w.toml.

Its mechanical time constant I Ra / (kt^2 + Ra F) is 0.125 ms.  Asserted here:

* the period rule (emtraj.rig.control): the recommended period is 50 us (at most tau_m / 2, rounded
  down to 1-2-5), `plan` and `gen` warn at 1 ms and name it, and stay quiet at it;
* at 1 ms the measured E-hat is well above the plan (about +5 %), at the recommended period E and
  E-hat are within 0.5 % (the issue's bar is 2 %), also with La = 0;
* with La = 0 the result does not depend on the plant's sub-steps (10 against 1000 at 1 ms:
  within 0.3 % on E-hat, 1e-4 on E; at the recommended period within 0.05 %);
* the servo as a hoist lowering its load: E-hat within 2 % at the recommended period (+11 % at 1 ms);
* the README workflow on the example, through the command line: plan, gen, sim, sim --excite,
  identify --out, gen of the identified axis; the identified parameters within 0.5 % of the
  plant's (the bar is 2 %).

About 25 s on 2 cores with a warm build cache (the README workflow, whose excitation is 25 s of log at
20 kHz, 500k rows: 12 s of it).
"""
from __future__ import annotations

import copy
import json
import shutil
from pathlib import Path

import pytest

from emtraj.cli import main
from emtraj.planners.axisfile import load_axis
from emtraj.rig.control import period_warning, plant_constants, recommended_period
from emtraj.planners import plan
from emtraj.rig.sim import simulate

ROOT = Path(__file__).resolve().parents[2]
SERVO = ROOT / "examples" / "servo_400w.toml"
LAB = ROOT / "examples" / "lab_flywheel.toml"
TRUTH = {"inertia": 3e-5, "viscous_friction": 1e-4, "constant_torque": 0.02, "resistance": 1.5,
         "torque_constant": 0.6}

needs_gcc = pytest.mark.skipif(shutil.which("gcc") is None, reason="gcc is needed")


@pytest.fixture(scope="module")
def cache(tmp_path_factory):
    return tmp_path_factory.mktemp("sim-cache")


@pytest.fixture(scope="module")
def servo():
    return load_axis(SERVO)


def at_period(tmp_path, period: float) -> Path:
    """The example with another [controller] period."""
    text = SERVO.read_text().replace("period = 5e-5 ", f"period = {period!r} ")
    assert f"period = {period!r}" in text
    path = tmp_path / f"servo_{period:g}.toml"
    path.write_text(text)
    return path


def variant(axis, period=None, inductance=None, substeps=None, noise=True):
    ax = copy.deepcopy(axis)
    if period is not None:
        ax.section("controller")["period"] = period
    pl = ax.section("plant")
    if inductance is not None:
        pl["inductance"] = inductance
    if substeps is not None:
        pl["substeps"] = substeps
    if not noise:
        pl["voltage_noise"] = pl["current_noise"] = 0.0
    return ax


# -- the period rule --------------------------------------------------------------------------
def test_period_rule(servo):
    _, tau = plant_constants(servo.motor)
    assert tau == pytest.approx(1.2495e-4, rel=1e-3)
    assert recommended_period(servo.motor) == pytest.approx(5e-5)
    assert period_warning(servo) is None  # the example runs at the recommended period
    line = period_warning(variant(servo, period=1e-3))
    assert line.startswith("warning: [controller] period 0.001 s") and "set period = 5e-05" in line
    assert period_warning(variant(servo, period=6.2e-5)) is None  # just below tau_m / 2
    assert period_warning(variant(servo, period=6.3e-5)) is not None
    lab = load_axis(LAB)  # tau_m = 42 ms: 1 ms is well below it
    assert period_warning(lab) is None and recommended_period(lab.motor) == pytest.approx(0.02)


def test_plan_and_gen_warn_at_1ms_and_name_the_period(tmp_path, capsys):
    slow = at_period(tmp_path, 1e-3)
    assert main(["plan", str(slow)]) == 0
    err = capsys.readouterr().err
    assert "emtraj plan: warning: [controller] period 0.001 s" in err and "set period = 5e-05" in err
    assert main(["gen", str(slow), "--out", str(tmp_path / "gen")]) == 0
    assert "emtraj gen: warning: [controller] period 0.001 s" in capsys.readouterr().err
    assert main(["plan", str(SERVO)]) == 0
    assert "period" not in capsys.readouterr().err
    # every sim path passes the drive check, which prints the same warning (no run needed here)
    from emtraj.commands.sim import _within_drive
    from emtraj.planners.axisfile import load_axis
    axis = load_axis(slow)
    _within_drive(axis, plan(axis), False)
    assert "emtraj sim: warning: [controller] period 0.001 s" in capsys.readouterr().err


# -- the closed loop ----------------------------------------------------------------------------
@needs_gcc
def test_energy_excess_at_1ms_and_at_the_recommended_period(servo, cache):
    traj = plan(servo)
    slow = simulate(variant(servo, period=1e-3, noise=False), runs=1, plot=False, traj=traj, cache_dir=cache)
    fast = simulate(variant(servo, noise=False), runs=1, plot=False, traj=traj, cache_dir=cache)
    fast_la0 = simulate(variant(servo, inductance=0.0, noise=False), runs=1, plot=False, traj=traj,
                        cache_dir=cache)
    print({k: r["error_pct"] for k, r in (("1 ms", slow), ("50 us", fast), ("50 us, La = 0", fast_la0))})
    assert slow["error_pct"]["energy_no_regen"] > 4.0  # the 1 kHz loop: the excess the rule avoids
    for rep, bound in ((fast, 0.5), (fast_la0, 1.5)):
        assert rep["faults"] == [] and rep["saturated_ticks"] == 0
        assert abs(rep["error_pct"]["energy_regen"]) < 0.5
        assert abs(rep["error_pct"]["energy_no_regen"]) < bound


@needs_gcc
def test_hoist_lowering_at_the_recommended_period(tmp_path, cache):
    """The servo as a hoist (G = 0.015 N m of its C) lowering 20 rad: its dissipative optimum is
    almost all coast, where P ~ 0.  At 1 ms E-hat is +11.4 % above the plan, at 50 us +1.87 % (2 runs,
    default noise; +0.18 % with the feed-forward alone: the rest is the feedback's reaction to the
    encoder's counts, rectified on that coast; docs/method.md, "Fast axes")."""
    text = SERVO.read_text().replace("constant_torque = 0.02 ", "gravity_torque = 0.015\nconstant_torque = 0.02 ")
    text = text.replace("start = 0.0 ", "start = 20.0 ").replace("end = 20.0 ", "end = 0.0 ")
    path = tmp_path / "hoist.toml"
    path.write_text(text)
    hoist = load_axis(path)
    assert hoist.motor.gravity_torque == 0.015 and hoist.move.distance < 0.0
    traj = plan(hoist)
    slow = simulate(variant(hoist, period=1e-3), runs=2, plot=False, traj=traj, cache_dir=cache)
    fast = simulate(hoist, runs=2, plot=False, traj=traj, cache_dir=cache)
    print({"1 ms": slow["error_pct"], "50 us": fast["error_pct"]})
    assert slow["error_pct"]["energy_no_regen"] > 8.0
    assert fast["faults"] == [] and abs(fast["error_pct"]["energy_no_regen"]) < 2.0
    assert abs(fast["error_pct"]["energy_regen"]) < 0.5


@needs_gcc
@pytest.mark.parametrize("period, substeps, tol", [(1e-3, (10, 1000), 0.3), (5e-5, (10, 200), 0.05)])
def test_la0_result_does_not_depend_on_substeps(servo, cache, period, substeps, tol):
    traj = plan(servo)
    reps = [simulate(variant(servo, period=period, inductance=0.0, substeps=n, noise=False), runs=1,
                     plot=False, traj=traj, cache_dir=cache) for n in substeps]
    e = [r["measured"]["energy_regen_J"] for r in reps]
    ehat = [r["measured"]["energy_no_regen_J"] for r in reps]
    assert e[0] == pytest.approx(e[1], rel=1e-4)
    assert ehat[0] == pytest.approx(ehat[1], rel=tol / 100.0)
    # the plant's exact integrals agree closer still
    true = [r["plant_true"]["energy_no_regen_J"] for r in reps]
    assert true[0] == pytest.approx(true[1], rel=1e-4)


# -- the README workflow ------------------------------------------------------------------------
@needs_gcc
def test_readme_workflow(tmp_path, capsys, monkeypatch, cache):
    monkeypatch.setenv("EMTRAJ_CACHE", str(cache))
    assert main(["plan", str(SERVO), "--json"]) == 0
    out = capsys.readouterr()
    planned = json.loads(out.out)
    assert "warning" not in out.err
    assert planned["energy_no_regen_J"] == pytest.approx(0.5693678, rel=1e-5)
    assert main(["gen", str(SERVO), "--out", str(tmp_path / "gen")]) == 0
    assert "EMTRAJ_CTRL_PERIOD" in (tmp_path / "gen" / "emtraj_params.h").read_text()
    capsys.readouterr()

    assert main(["sim", str(SERVO), "--runs", "3", "--out", str(tmp_path / "sim"), "--json", "--no-plot"]) == 0
    rep = json.loads(capsys.readouterr().out)
    assert rep["faults"] == [] and rep["saturated_ticks"] == 0
    assert abs(rep["error_pct"]["energy_regen"]) < 0.5
    assert abs(rep["error_pct"]["energy_no_regen"]) < 0.5

    assert main(["sim", str(SERVO), "--excite", "--out", str(tmp_path / "exc"), "--json", "--no-plot"]) == 0
    rep = json.loads(capsys.readouterr().out)
    # La / Ra = 0.67 ms against the 50 us tick: the current's sampling lag is fitted, and is near 0
    elec = rep["identification"]["electrical"]
    assert elec["regressors"] == ["i", "w", "a", "di"]
    assert abs(elec["current_lag_V_s2_rad"]) < 0.1 * 0.6 * 0.5 * 5e-5
    assert 0.0 <= elec["inductance_H"] < 3e-3
    ident = rep["identification"]["params"]
    for k, v in TRUTH.items():
        assert ident[k] == pytest.approx(v, rel=0.005), k

    log = tmp_path / "exc" / "sim_excite.csv"
    identified = tmp_path / "identified.toml"
    assert main(["identify", str(log), "--axis", str(SERVO), "--out", str(identified)]) == 0
    capsys.readouterr()
    axis = load_axis(identified)
    for k, v in TRUTH.items():
        assert getattr(axis.motor, k) == pytest.approx(v, rel=0.005), k
    assert axis.section("controller")["period"] == pytest.approx(5e-5)  # the sections are kept
    assert main(["gen", str(identified), "--out", str(tmp_path / "gen2")]) == 0
