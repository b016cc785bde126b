"""`emtraj plan`: the stable JSON/CSV interface and bad input (exit 2, one line, no file)."""
from __future__ import annotations

import dataclasses
import json
import subprocess
import sys

import numpy as np
import pytest

from conftest import EXAMPLES

GOOD = (EXAMPLES / "numerical_200ms.toml").read_text()


def run(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "emtraj", *map(str, args)], capture_output=True,
                          text=True, cwd=cwd)


def test_plan_json_fields():
    r = run("plan", EXAMPLES / "numerical_185ms.toml", "--json")
    assert r.returncode == 0, r.stderr
    d = json.loads(r.stdout)
    for key in ("energy_regen_J", "energy_no_regen_J", "tmin_s", "duration_s", "regenerative",
                "structure", "peak", "solve_time_s"):
        assert key in d
    assert d["regenerative"] is True and d["duration_s"] == 0.185
    assert d["peak"]["velocity"] == pytest.approx(314.159265358979, rel=1e-12)
    assert d["energy_regen_J"] == pytest.approx(14.6538912367, rel=1e-9)
    assert d["energy_no_regen_J"] >= d["energy_regen_J"]


def test_plan_csv(tmp_path):
    out = tmp_path / "s.csv"
    r = run("plan", EXAMPLES / "numerical_200ms.toml", "--regenerative", "--csv", out, "--dt", "0.001")
    assert r.returncode == 0, r.stderr
    data = np.loadtxt(out, delimiter=",", skiprows=1)
    assert out.read_text().splitlines()[0] == "t,pos,vel,acc,jerk"
    assert data.shape == (201, 5)
    assert data[-1, 1] == pytest.approx(44.0, rel=1e-12)
    assert np.all(np.abs(data[:, 3]) <= 1e4 * (1 + 1e-9))


def test_plan_human_summary():
    from emtraj import load_axis, plan
    traj = plan(load_axis(EXAMPLES / "lab_flywheel.toml"), regenerative=True)
    r = run("plan", EXAMPLES / "lab_flywheel.toml", "--regenerative")
    assert r.returncode == 0, r.stderr
    assert "vs trapezoid" in r.stdout and f"t_min {traj.tmin:.6g}" in r.stdout
    assert "structure  " + " -> ".join(traj.structure) + "\n" in r.stdout
    assert traj.structure[:2] == ["jerk_up", "accel"] or traj.structure[:2] == ["jerk_up", "optimal"]


def test_baseline_profiles():
    for prof in ("trapezoid", "double-s"):
        r = run("plan", EXAMPLES / "lab_flywheel.toml", "--profile", prof, "--json")
        assert r.returncode == 0, r.stderr
        assert json.loads(r.stdout)["planner"] == prof


BAD = {
    "negative_inertia": (GOOD.replace("inertia = 7.2e-5", "inertia = -7.2e-5"), r"\[motor\] inertia must be positive"),
    "zero_resistance": (GOOD.replace("resistance = 5.0", "resistance = 0.0"), r"\[motor\] resistance must be positive"),
    "zero_kt": (GOOD.replace("torque_constant = 0.27", "torque_constant = 0"), r"torque_constant must be positive"),
    "negative_F": (GOOD.replace("viscous_friction = 1e-3", "viscous_friction = -1e-3"), r"viscous_friction must be zero or positive"),
    "zero_limit": (GOOD.replace("acceleration = 1e4", "acceleration = 0"), r"\[limits\] acceleration must be positive"),
    "nan": (GOOD.replace("jerk = 1.5e6", "jerk = nan"), r"\[limits\] jerk must be finite"),
    "inf": (GOOD.replace("end = 44.0", "end = inf"), r"\[move\] end must be finite"),
    "missing_section": (GOOD.replace("[motor]", "[motorx]"), r"unknown section \[motorx\]"),
    "missing_key": (GOOD.replace("resistance = 5.0", ""), r"missing key 'resistance' in \[motor\]"),
    "unknown_key": (GOOD.replace("jerk = 1.5e6", "jerk = 1.5e6\njrek = 1"), r"unknown key 'jrek' in \[limits\]"),
    "wrong_type": (GOOD.replace("duration = 0.20", 'duration = "fast"'), r"\[move\] duration must be a number"),
    "infeasible": (GOOD.replace("duration = 0.20", "duration = 0.17"), r"t_min = 0\.178139"),
    "at_tmin": (GOOD.replace("duration = 0.20", "duration = 0.1781389431234325"), r"at or below t_min"),
    "malformed": ("[motor\ninertia = 1", r"not valid TOML"),
    "empty": ("", r"is empty"),
}


@pytest.mark.parametrize("name", sorted(BAD))
def test_bad_input_one_line_exit_2_no_file(tmp_path, name):
    text, pattern = BAD[name]
    axis = tmp_path / "axis.toml"
    axis.write_text(text)
    out = tmp_path / "out.csv"
    r = run("plan", axis, "--csv", out)
    assert r.returncode == 2
    assert "Traceback" not in r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1, r.stderr
    import re
    assert re.search(pattern, lines[0]), lines[0]
    assert not out.exists()
    assert list(tmp_path.iterdir()) == [axis]  # no temporary left behind either


def test_binary_file(tmp_path):
    axis = tmp_path / "axis.toml"
    axis.write_bytes(bytes(range(256)))
    r = run("plan", axis)
    assert r.returncode == 2 and "not a UTF-8 text file" in r.stderr


def test_zero_length_move_is_not_an_error(tmp_path):
    axis = tmp_path / "axis.toml"
    axis.write_text(GOOD.replace("end = 44.0", "end = 0.0"))
    r = run("plan", axis, "--json")
    assert r.returncode == 0, r.stderr
    d = json.loads(r.stdout)
    assert d["structure"] == ["hold"] and d["energy_regen_J"] == 0.0


# -- drive limits, honest comparisons, formatting (in-process: a Python start-up per case costs ~0.5 s) ----

def plan_inprocess(capsys, *args):
    """(exit status, stdout, stderr lines) of `emtraj plan ARGS` in this process."""
    from emtraj.cli import main
    rc = main(["plan", *map(str, args)])
    out = capsys.readouterr()
    return rc, out.out, out.err.splitlines()


def axis_file(tmp_path, text, name="axis.toml"):
    path = tmp_path / name
    path.write_text(text)
    return path


LAB = (EXAMPLES / "lab_flywheel.toml").read_text()


def _model_peaks(traj):
    """Peak |v_a| and |i_a| of the model on a dense grid: the independent check of emtraj.motion.drive."""
    t = np.linspace(0.0, traj.duration, 400001)
    s = traj.sample(t)
    m = traj.motor
    i = (m.inertia * s.acc + m.viscous_friction * s.vel + m.constant_torque * traj.move.direction) / m.torque_constant
    v = m.resistance * i + m.torque_constant * s.vel
    return float(np.max(np.abs(v))), float(np.max(np.abs(i)))


def test_plan_prints_the_drives_needs_and_headroom(capsys):
    from emtraj import load_axis, plan
    axis = load_axis(EXAMPLES / "lab_flywheel.toml")
    v_peak, i_peak = _model_peaks(plan(axis))
    rc, out, err = plan_inprocess(capsys, EXAMPLES / "lab_flywheel.toml", "--json")
    assert rc == 0 and err == []
    d = json.loads(out)["drive"]
    assert d["peak_voltage_V"] == pytest.approx(v_peak, rel=1e-6)
    assert d["peak_current_A"] == pytest.approx(i_peak, rel=1e-6)
    assert d["voltage_limit_V"] == 24.0 and d["current_limit_A"] is None  # the lab rig's defaults
    assert d["headroom"]["voltage_V"] == pytest.approx(24.0 - v_peak, rel=1e-6)
    assert d["within_limits"] is True and d["violations"] == []
    rc, out, err = plan_inprocess(capsys, EXAMPLES / "lab_flywheel.toml")
    line = next(ln for ln in out.splitlines() if ln.startswith("drive "))
    assert f"peak motor voltage {v_peak:.4g} V of 24 V (headroom {24 - v_peak:.4g} V" in line
    assert f"current {i_peak:.4g} A (no [drive] current_limit)" in line and "mW drawn" in line


def test_plan_warns_past_the_drive_and_exits_0(tmp_path, capsys):
    """The numerical case needs about 82 V and 3.06 A: on a 48 V, 2 A drive plan warns (exit 0)."""
    text = (EXAMPLES / "numerical_200ms.toml").read_text()
    text = text.replace("supply_voltage = 150.0", "supply_voltage = 48.0\ncurrent_limit = 2.0")
    axis = axis_file(tmp_path, text)
    rc, out, err = plan_inprocess(capsys, axis, "--json")
    assert rc == 0, err
    d = json.loads(out)["drive"]
    assert d["peak_voltage_V"] == pytest.approx(81.985, rel=1e-4)
    assert d["peak_current_A"] == pytest.approx(3.0550, rel=1e-4)
    assert d["within_limits"] is False and len(d["violations"]) == 2
    assert d["headroom"]["voltage_V"] == pytest.approx(48.0 - 81.985, rel=1e-4)
    assert d["headroom"]["current_A"] == pytest.approx(2.0 - 3.0550, rel=1e-4)
    assert len(err) == 2 and all(ln.startswith("emtraj plan: warning: ") for ln in err)
    assert "81.98 V" in err[0] and "48 V" in err[0] and "supply_voltage" in err[0] and "--allow-saturation" in err[0]
    assert "3.055 A" in err[1] and "current_limit 2 A" in err[1]
    rc, out, err = plan_inprocess(capsys, axis)
    assert rc == 0 and "SHORT BY 33.98 V" in out and "SHORT BY 1.055 A" in out


def test_gain_times_reference_limit_is_a_voltage_limit(tmp_path, capsys):
    text = (EXAMPLES / "numerical_200ms.toml").read_text().replace("gain = 15.0", "gain = 5.0")
    rc, out, err = plan_inprocess(capsys, axis_file(tmp_path, text), "--json")
    assert rc == 0 and json.loads(out)["drive"]["voltage_limit_V"] == 50.0
    assert "gain 5 x reference_limit 10 V = 50 V" in err[0]


def test_trapezoid_over_the_limits_gets_no_saving(tmp_path, capsys):
    """The lab axis at 2.19 s: the trapezoid peaks at 131.28 rad/s against 130 and breaks the jerk limit."""
    axis = axis_file(tmp_path, LAB.replace("end = 222.6", "end = 230.0").replace("end = 230.0 ", "end = 230.0 ")
                     .replace("duration = 2.3 ", "duration = 2.19"))
    rc, out, err = plan_inprocess(capsys, axis, "--json")
    assert rc == 0
    b = json.loads(out)["baselines"]
    tr = b["trapezoid"]
    v_trap = 230.0 / (2.19 * 0.8)
    assert tr["within_limits"] is False and tr["saving_percent"] is None
    assert [x["limit"] for x in tr["breaks"]] == ["velocity", "jerk"]
    assert tr["breaks"][0]["peak"] == pytest.approx(v_trap, rel=1e-12)
    assert tr["breaks"][0]["excess_percent"] == pytest.approx(100 * (v_trap / 130 - 1), rel=1e-9)
    assert tr["breaks"][1]["peak"] is None and tr["breaks"][1]["limit_value"] == 8000.0
    assert b["double_s"]["within_limits"] is True and b["double_s"]["saving_percent"] > 0.0
    rc, out, err = plan_inprocess(capsys, axis)
    trap = next(ln for ln in out.splitlines() if ln.startswith("vs trapezoid"))
    assert "saving" not in trap.replace("no saving claimed", "")
    assert "the velocity limit by 0.98 % (131.279 rad/s against 130)" in trap and "jerk limit 8000" in trap
    assert any(ln.startswith("vs double-S (same duration, within the limits)") and "saving" in ln
               for ln in out.splitlines())


def test_trapezoid_within_the_limits_gets_its_saving(tmp_path, capsys):
    """No jerk limit and room under the others: the trapezoid is a fair baseline."""
    text = (GOOD.replace("jerk = 1.5e6", "").replace("acceleration = 1e4", "acceleration = 3e4")
            .replace("velocity = 314.1592653589793", "velocity = 400.0"))
    rc, out, err = plan_inprocess(capsys, axis_file(tmp_path, text), "--json")
    d = json.loads(out)
    tr = d["baselines"]["trapezoid"]
    assert tr["within_limits"] is True and tr["breaks"] == []
    assert tr["saving_percent"] == pytest.approx(100 * (1 - d["energy_regen_J"] / tr["energy_J"]), rel=1e-12)
    assert tr["saving_percent"] > 0.0
    rc, out, err = plan_inprocess(capsys, axis_file(tmp_path, text))
    assert f"vs trapezoid (tau_a 0.2, within the limits): " in out
    assert f"saving {tr['saving_percent']:.2f} % (with regeneration)" in out


def test_trapezoid_profile_reports_unbounded_jerk(capsys):
    rc, out, err = plan_inprocess(capsys, EXAMPLES / "lab_flywheel.toml", "--profile", "trapezoid", "--json")
    d = json.loads(out)
    assert d["jerk_unbounded"] is True and d["peak"]["jerk"] is None
    assert [b["limit"] for b in d["breaks"]][-1] == "jerk"
    rc, out, err = plan_inprocess(capsys, EXAMPLES / "lab_flywheel.toml", "--profile", "trapezoid")
    assert "j unbounded (acceleration steps)" in out and "j 0 rad/s^3" not in out
    rc, out, err = plan_inprocess(capsys, EXAMPLES / "lab_flywheel.toml", "--profile", "double-s", "--json")
    d = json.loads(out)
    assert d["jerk_unbounded"] is False and d["peak"]["jerk"] == pytest.approx(8000.0, rel=1e-12)


def test_no_negative_power_is_called_optimal(tmp_path, capsys):
    """A heavy constant torque: P >= 0 throughout, so the regenerative optimum is the dissipative one."""
    text = LAB.replace("constant_torque = 7.03e-5 ", "constant_torque = 5e-3 ")
    rc, out, err = plan_inprocess(capsys, axis_file(tmp_path, text), "--json")
    d = json.loads(out)
    opt = d["baselines"]["optimality"]
    assert opt["reaches_bound"] and opt["optimal"] and not opt["fallback"]
    assert d["energy_no_regen_J"] == pytest.approx(d["energy_regen_J"], rel=1e-12)
    rc, out, err = plan_inprocess(capsys, axis_file(tmp_path, text))
    assert "so it is the dissipative optimum too" in out
    assert "vs the regenerative profile" not in out and "saving 0.00 %" not in out


def test_optimality_bound_of_a_fallback(lab_axis):
    """The regenerative optimum's E bounds every profile's E-hat: a fallback is at most that far above."""
    from emtraj.planners import plan
    from emtraj.planners.fallback import BEST_COSTS_MORE, REGENERATIVE_PROFILE, fallback_reason
    from emtraj.planners.report import optimality
    regen = plan(lab_axis, regenerative=True)
    fake = plan(lab_axis, regenerative=True)
    # as if the dissipative planner had returned the regenerative profile
    fake.meta = dataclasses.replace(fake.meta, fallback=fallback_reason(REGENERATIVE_PROFILE, BEST_COSTS_MORE))
    o = optimality(fake, regen)
    assert o["fallback"] and not o["reaches_bound"] and not o["optimal"]
    assert o["gap_bound_percent"] == pytest.approx(100 * (regen.energy(False) / regen.energy(True) - 1), rel=1e-12)
    real = plan(lab_axis, regenerative=False)
    o = optimality(real, regen)
    assert o["optimal"] and not o["fallback"] and 0 < o["gap_bound_percent"] < o["gap_bound_percent"] + 1


def test_energies_from_1_J_are_in_J(capsys):
    rc, out, err = plan_inprocess(capsys, EXAMPLES / "numerical_185ms.toml")
    assert "with regeneration 14.6539 J" in out and "mJ" not in out.split("energy", 1)[1].split("\n")[0]


def test_csv_says_what_it_wrote_and_has_clean_times(tmp_path, capsys):
    out_csv = tmp_path / "s.csv"
    rc, out, err = plan_inprocess(capsys, EXAMPLES / "lab_flywheel.toml", "--csv", out_csv)
    lines = out_csv.read_text().splitlines()
    assert rc == 0 and out.splitlines()[0] == f"wrote {out_csv} ({len(lines) - 1} rows, every 0.001 s)"
    times = [ln.split(",")[0] for ln in lines[1:]]
    assert times[-1] == "2.3" and times[1] == "0.001" and all(len(x) <= 6 for x in times)
    rc, out, err = plan_inprocess(capsys, EXAMPLES / "lab_flywheel.toml", "--csv", out_csv, "--json")
    assert json.loads(out)["duration_s"] == 2.3 and err == [f"wrote {out_csv} ({len(lines) - 1} rows, every 0.001 s)"]


def test_a_closed_stdout_pipe_is_one_line_and_exit_2():
    """`emtraj plan --json | head`: the reader is gone before plan writes."""
    p = subprocess.Popen([sys.executable, "-m", "emtraj", "plan", str(EXAMPLES / "numerical_185ms.toml"), "--json"],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    p.stdout.close()
    err = p.stderr.read().decode()
    assert p.wait() == 2
    assert err.splitlines() == ["emtraj plan: error: the output pipe was closed before all of the output was written"]


@pytest.mark.parametrize("command", ["plan", "sim", "verify"])
def test_help_has_a_description(capsys, command):
    from emtraj.cli import main
    with pytest.raises(SystemExit):
        main([command, "--help"])
    text = capsys.readouterr().out
    head = text.split("positional arguments", 1)[0]
    assert len(head.split("\n\n", 1)[1].split()) >= 12, head  # a paragraph after the usage


def test_sim_summary_of_a_zero_prediction_has_no_nan():
    """A zero-length move without gravity predicts 0 J: the error is 'n/a', and JSON gets null."""
    import json as _json
    import math as _math
    from emtraj.commands.sim import _finite, summary
    rep = {"axis": "a.toml", "profile": "optimal", "planner": "dissipative", "structure": ["hold"], "runs": 1,
           "seed": 1, "precision": "float",
           "controller": {"kp": 1.0, "ki": 1.0, "kd": 1.0, "gains_derived": True, "bandwidth_hz": 3.0,
                          "derivative_cutoff_hz": 15.0},
           "predicted": {"energy_regen_J": 0.0, "energy_no_regen_J": 0.0},
           "measured": {"energy_regen_J": 1e-7, "energy_regen_J_std": 0.0, "energy_no_regen_J": 3e-6,
                        "energy_no_regen_J_std": 0.0},
           "error_pct": {"energy_regen": _math.nan, "energy_no_regen": _math.nan},
           "tracking_rms_rad": 0.0, "tracking_rms_counts": 0.0, "tracking_max_rad": 0.0, "tracking_max_counts": 0.0,
           "peak_drive_reference_V": 0.0, "peak_motor_voltage_V": 0.0, "saturated_ticks": 0, "files": {}}
    text = summary(rep)
    assert "nan" not in text and text.count("n/a (0 predicted)") == 2
    assert _json.loads(_json.dumps(_finite(rep), allow_nan=False))["error_pct"]["energy_regen"] is None
    rep["predicted"] = {"energy_regen_J": 13.1625, "energy_no_regen_J": 13.9478}
    rep["error_pct"] = {"energy_regen": 0.14, "energy_no_regen": 0.11}
    assert "predicted J" in summary(rep) and "   13.1625" in summary(rep)


def test_plan_names_the_drive_defaults_it_uses(tmp_path, capsys):
    """Hidden lab defaults made visible: the drive keys the axis file leaves out are named."""
    rc, out, err = plan_inprocess(capsys, EXAMPLES / "lab_flywheel.toml", "--json")
    assert json.loads(out)["drive"]["defaults"] == ["supply_voltage", "gain", "reference_limit"]
    rc, out, err = plan_inprocess(capsys, EXAMPLES / "lab_flywheel.toml")
    assert "[drive] defaults in use (the lab rig's): supply_voltage 24 V, gain 2.4 V/V, reference_limit 10 V" in out
    rc, out, err = plan_inprocess(capsys, EXAMPLES / "numerical_200ms.toml", "--json")
    assert json.loads(out)["drive"]["defaults"] == ["reference_limit"]
    text = (EXAMPLES / "numerical_200ms.toml").read_text().replace("gain = 15.0", "gain = 15.0\nreference_limit = 10.0")
    rc, out, err = plan_inprocess(capsys, axis_file(tmp_path, text))
    assert "defaults in use" not in out


def test_a_fallback_that_reaches_the_bound_is_the_optimum(tmp_path):
    """The dissipative planner's fallback to the regenerative profile, on a move without negative
    power, is reported as the optimum (fallback.optimal_by_bound); elsewhere it stays a fallback."""
    from emtraj import load_axis
    from emtraj.planners.fallback import NO_NEGATIVE_POWER, optimal_by_bound, settle
    from emtraj.planners.regenerative import plan_regenerative
    hoist = load_axis(axis_file(tmp_path, LAB.replace("constant_torque = 7.03e-5 ", "constant_torque = 5e-3 ")))
    regen = plan_regenerative(hoist.motor, hoist.limits, hoist.move)
    fb = settle("dissipative", None, regen, "no structure fits: a; b; c")
    assert fb.meta.fallback == "regenerative profile: no structure fits: a; b; c"
    assert fb.case == regen.case + " (fallback to the regenerative profile: no structure fits: a; b; c)"
    t = optimal_by_bound(fb)
    assert t.case == regen.case + f" ({NO_NEGATIVE_POWER})" and t.meta.fallback is None and t.meta.optimal_by_bound
    lab = load_axis(EXAMPLES / "lab_flywheel.toml")
    regen = plan_regenerative(lab.motor, lab.limits, lab.move)
    fb = settle("dissipative", None, regen, "no structure fits: a")
    assert regen.energy(False) > regen.energy(True) * 1.1  # braking: far from the bound
    t = optimal_by_bound(fb)
    assert t.meta.fallback == "regenerative profile: no structure fits: a" and not t.meta.optimal_by_bound
    assert "fallback to the" in t.case
