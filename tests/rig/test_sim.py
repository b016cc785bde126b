"""`emtraj sim`: the firmware's closed loop on the simulated lab flywheel, end to end.

plan -> gen (emtraj.codegen) -> native build (gcc) -> N noisy runs -> measured energy.
"""
from __future__ import annotations

import json
import math
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from emtraj.cli import main
from emtraj.planners.axisfile import axis_from_dict, load_axis
from emtraj.errors import EmtrajError, PlannerError
from emtraj.planners import plan
from emtraj.rig.logfile import read_log
from emtraj.rig.sim import simulate

ROOT = Path(__file__).resolve().parents[2]
LAB = ROOT / "examples" / "lab_flywheel.toml"
COUNT = 2.0 * math.pi / 4096
RUNS = 5

pytestmark = pytest.mark.skipif(shutil.which("gcc") is None, reason="gcc is needed")


@pytest.fixture(scope="module")
def cache(tmp_path_factory):
    return tmp_path_factory.mktemp("sim-cache")


def _optimum(axis, regenerative):
    try:
        return plan(axis, regenerative=regenerative)
    except (PlannerError, NotImplementedError) as exc:
        pytest.skip(f"the {'regenerative' if regenerative else 'dissipative'} planner is not available: {exc}")


@pytest.fixture(scope="module")
def lab_runs(cache, tmp_path_factory):
    """One simulate() per profile on the lab axis (nominal plant, default noise)."""
    axis = load_axis(LAB)
    out = tmp_path_factory.mktemp("sim-out")
    reps = {}
    for name, kw in (("regen", {"regenerative": True}), ("dissip", {"regenerative": False}),
                     ("trapezoid", {"profile": "trapezoid"}), ("double-s", {"profile": "double-s"})):
        try:
            traj = plan(axis, **kw)
        except (PlannerError, NotImplementedError) as exc:
            reps[name] = exc
            continue
        reps[name] = simulate(axis, kw.get("profile", "optimal"), runs=RUNS, seed=1, out_dir=out,
                              cache_dir=cache, traj=traj, tag=name)
    return reps


def _rep(lab_runs, name):
    rep = lab_runs[name]
    if isinstance(rep, Exception):
        pytest.skip(f"{name} could not be planned: {rep}")
    return rep


@pytest.mark.parametrize("name", ["regen", "dissip"])
def test_optimum_measured_energy_matches_prediction(lab_runs, name):
    """Tracking each planned optimum: the measured E and E-hat agree with the planner within 2 %,
    and the RMS position error is at most 3 encoder counts (nominal plant, default noise)."""
    rep = _rep(lab_runs, name)
    p, m = rep["predicted"], rep["measured"]
    assert rep["runs"] == m["runs"] == RUNS
    for key in ("energy_regen_J", "energy_no_regen_J"):
        assert abs(m[key] / p[key] - 1.0) < 0.02, (key, m[key], p[key])
        assert 0.0 < m[key + "_std"] < 0.005 * p[key]
    assert rep["tracking_rms_rad"] <= 3 * COUNT
    assert rep["tracking_rms_counts"] <= 3.0
    assert rep["faults"] == [] and rep["final_state"] == "holding"
    # the drive never saturates on the lab move: the reference stays well inside +-10 V
    assert rep["saturated_ticks"] == 0
    assert rep["peak_drive_reference_V"] < 5.0
    assert rep["peak_motor_voltage_V"] < 0.5 * 24.0


def test_baselines_track_and_cost_more_than_the_optima(lab_runs):
    """The trapezoid costs more than the optimum in simulation as well, in both accountings."""
    trap, regen = _rep(lab_runs, "trapezoid"), _rep(lab_runs, "regen")
    for rep in (trap, _rep(lab_runs, "double-s")):
        assert rep["faults"] == [] and rep["tracking_rms_counts"] <= 3.0
        for key in ("energy_regen_J", "energy_no_regen_J"):
            assert abs(rep["measured"][key] / rep["predicted"][key] - 1.0) < 0.02
    mt, mr = trap["measured"], regen["measured"]
    # with regeneration the regenerative optimum is the minimum; the gap (2 %) is far above the noise
    assert mt["energy_regen_J"] - mr["energy_regen_J"] > 10 * (mt["energy_regen_J_std"] + mr["energy_regen_J_std"])
    assert mt["energy_no_regen_J"] > mr["energy_no_regen_J"]
    dis = lab_runs["dissip"]
    if not isinstance(dis, Exception):
        assert mt["energy_no_regen_J"] > dis["measured"]["energy_no_regen_J"]
        assert mr["energy_no_regen_J"] > dis["measured"]["energy_no_regen_J"]  # optdis is the minimum of E-hat


def test_files_are_written(lab_runs):
    rep = _rep(lab_runs, "regen")
    files = rep["files"]
    log = read_log(files["log"])
    for col in ("t", "ref_pos", "ref_vel", "ref_acc", "pos", "vel", "voltage", "current", "power", "state"):
        assert col in log
    assert log["t"][0] == 0.0 and log["t"][-1] == pytest.approx(2.3 + 0.1)
    assert set(log["state"]) <= {2.0, 3.0}
    assert log["ref_pos"][-1] == pytest.approx(load_axis(LAB).move.end)
    assert json.loads(Path(files["report"]).read_text())["measured"] == rep["measured"]
    if "plot" in files:
        assert Path(files["plot"]).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    leftovers = [p for p in Path(files["log"]).parent.iterdir() if p.name.startswith(".")]
    assert leftovers == []


def test_same_seed_same_log_bytes(cache, tmp_path):
    axis = load_axis(LAB)
    traj = plan(axis, regenerative=True)
    a = simulate(axis, runs=1, seed=7, out_dir=tmp_path / "a", cache_dir=cache, traj=traj, plot=False)
    b = simulate(axis, runs=1, seed=7, out_dir=tmp_path / "b", cache_dir=cache, traj=traj, plot=False)
    c = simulate(axis, runs=1, seed=8, out_dir=tmp_path / "c", cache_dir=cache, traj=traj, plot=False)
    la, lb, lc = (Path(r["files"]["log"]).read_bytes() for r in (a, b, c))
    assert la == lb
    assert la != lc
    assert a["measured"] == b["measured"] and a["measured"] != c["measured"]


def test_plant_overrides_show_model_error(cache, tmp_path):
    """A plant that differs from the planner's model ([plant] overrides): the loop still tracks,
    the energy follows the true plant, and the gap to the planner's prediction is reported."""
    data = {"motor": {"inertia": 2.08e-6, "viscous_friction": 3.37e-7, "constant_torque": 7.03e-5,
                      "resistance": 53.9, "torque_constant": 5.18e-2},
            "drive": {"regenerative": True},
            "limits": {"velocity": 130.0, "acceleration": 350.0, "jerk": 8000.0},
            "move": {"start": 0.0, "end": 230.0, "duration": 2.3},
            "plant": {"inertia": 2.5e-6, "coulomb_torque": 9.0e-5}}
    axis = axis_from_dict(data)
    rep = simulate(axis, runs=2, seed=3, out_dir=tmp_path, cache_dir=cache, plot=False)
    assert rep["plant_overrides"] == ["inertia", "coulomb_torque"]
    pp, p, m = rep["predicted_on_plant"], rep["predicted"], rep["measured"]
    assert pp["energy_regen_J"] > 1.05 * p["energy_regen_J"]
    assert abs(m["energy_regen_J"] / pp["energy_regen_J"] - 1.0) < 0.02
    assert rep["error_pct"]["energy_regen"] > 5.0
    assert rep["faults"] == []
    assert rep["tracking_rms_rad"] > 3 * COUNT  # the feed-forward is wrong now: the PID works


@pytest.mark.parametrize("variant", ["negative-hoist", "lut", "double"])
def test_conventions_modes_and_precision(variant, cache, tmp_path):
    """A negative move on an axis with gravity (Coulomb reverses, gravity does not: model.py),
    the lookup-table trajectory mode, and the core in double all track and meter alike."""
    data = {"motor": {"inertia": 2.08e-6, "viscous_friction": 3.37e-7, "constant_torque": 7.03e-5,
                      "resistance": 53.9, "torque_constant": 5.18e-2},
            "limits": {"velocity": 130.0, "acceleration": 350.0, "jerk": 8000.0},
            "move": {"start": 0.0, "end": 230.0, "duration": 2.3}}
    precision = "float"
    if variant == "negative-hoist":
        data["motor"]["gravity_torque"] = 3.0e-5
        data["move"] = {"start": 230.0, "end": 0.0, "duration": 2.3}
    elif variant == "lut":
        data["gen"] = {"mode": "lut"}
    else:
        precision = "double"
    axis = axis_from_dict(data)
    rep = simulate(axis, runs=2, seed=9, out_dir=tmp_path, cache_dir=cache, plot=False, precision=precision,
                   traj=_optimum(axis, True))
    for key in ("energy_regen_J", "energy_no_regen_J"):
        assert abs(rep["measured"][key] / rep["predicted"][key] - 1.0) < 0.01, key
    assert rep["tracking_rms_counts"] <= 3.0 and rep["faults"] == []


def test_fault_is_reported(cache, tmp_path):
    """A plant much heavier than the model with a tight following-error limit trips the fault;
    the report says when, and the log ends in the fault state."""
    data = {"motor": {"inertia": 2.08e-6, "viscous_friction": 3.37e-7, "constant_torque": 7.03e-5,
                      "resistance": 53.9, "torque_constant": 5.18e-2},
            "drive": {"regenerative": True}, "move": {"start": 0.0, "end": 50.0, "duration": 1.0},
            "limits": {"velocity": 130.0, "acceleration": 350.0, "jerk": 8000.0},
            "controller": {"following_error_limit": 0.05}, "plant": {"inertia": 6e-6}}
    rep = simulate(axis_from_dict(data), runs=2, seed=1, out_dir=tmp_path, cache_dir=cache, plot=False)
    assert len(rep["faults"]) == 2 and rep["faults"][0]["fault"] == "following_error"
    assert 0.0 < rep["faults"][0]["time_s"] < 1.0
    log = read_log(rep["files"]["log"])
    assert log["state"][-1] == 4.0


# -- the command line ---------------------------------------------------------------------------
def test_cli_json(tmp_path, capsys, monkeypatch, cache):
    monkeypatch.setenv("EMTRAJ_CACHE", str(cache))
    rc = main(["sim", str(LAB), "--regenerative", "--runs", "2", "--seed", "4", "--out", str(tmp_path),
               "--json", "--no-plot"])
    assert rc == 0
    rep = json.loads(capsys.readouterr().out)
    for side in ("predicted", "measured"):
        assert {"energy_regen_J", "energy_no_regen_J"} <= set(rep[side])
    assert {"energy_regen_J_std", "energy_no_regen_J_std", "tracking_rms_rad", "tracking_max_rad",
            "runs"} <= set(rep["measured"])
    assert rep["runs"] == 2 and rep["planner"] == "regenerative"
    assert {"tracking_rms_rad", "tracking_max_rad"} <= set(rep)
    assert (tmp_path / "sim_optimal-regenerative.csv").is_file()


def test_cli_text(tmp_path, capsys, monkeypatch, cache):
    monkeypatch.setenv("EMTRAJ_CACHE", str(cache))
    assert main(["sim", str(LAB), "--profile", "trapezoid", "--runs", "1", "--out", str(tmp_path),
                 "--no-plot"]) == 0
    out = capsys.readouterr().out
    assert "with regeneration" in out and "tracking" in out and "trapezoid" in out


@pytest.mark.parametrize("argv, msg", [
    (["--runs", "0"], "--runs"),
    (["--seed", "-1"], "--seed"),
    (["--profile", "trapezoid", "--dissipative"], "--regenerative/--dissipative"),
    (["--hold", "-1"], "hold"),
])
def test_cli_errors_are_one_line(argv, msg, capsys, tmp_path):
    rc = main(["sim", str(LAB), "--out", str(tmp_path), *argv])
    err = capsys.readouterr().err.strip()
    assert rc == 2
    assert msg in err and len(err.splitlines()) == 1
    assert list(tmp_path.iterdir()) == []


def test_cli_missing_file(capsys, tmp_path):
    assert main(["sim", str(tmp_path / "nope.toml")]) == 2
    assert "cannot read" in capsys.readouterr().err


def test_no_partial_log_on_failure(cache, tmp_path, monkeypatch):
    """A failing simulator run leaves nothing in the output folder."""
    import emtraj.rig.sim as sim

    def boom(*a, **k):
        raise EmtrajError("the simulator failed: boom")
    monkeypatch.setattr(sim, "run_simulator", boom)
    with pytest.raises(EmtrajError, match="boom"):
        simulate(load_axis(LAB), "trapezoid", runs=1, out_dir=tmp_path, cache_dir=cache)
    assert list(tmp_path.iterdir()) == []


def test_entry_point_runs(tmp_path, cache):
    """`python -m emtraj sim` as a user runs it."""
    env = {"EMTRAJ_CACHE": str(cache), "PATH": "/usr/bin:/bin"}
    res = subprocess.run([sys.executable, "-m", "emtraj", "sim", str(LAB), "--profile", "double-s",
                          "--runs", "1", "--out", str(tmp_path), "--no-plot"], capture_output=True, text=True,
                         env=env, timeout=300)
    assert res.returncode == 0, res.stderr
    assert "double-s" in res.stdout


@pytest.mark.slow
def test_many_seeds_statistics(cache, tmp_path):
    """Over 50 seeds the energy scatter is small (Table 4's sigma is 0.1-0.2 mJ on the rig)."""
    axis = load_axis(LAB)
    rep = simulate(axis, runs=50, seed=100, out_dir=tmp_path, cache_dir=cache, traj=_optimum(axis, True))
    assert rep["measured"]["energy_regen_J_std"] < 1e-4
    assert abs(rep["error_pct"]["energy_regen"]) < 1.0
