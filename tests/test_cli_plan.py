"""`emtraj plan`: the stable JSON/CSV interface and bad input (exit 2, one line, no file)."""
from __future__ import annotations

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
    r = run("plan", EXAMPLES / "lab_flywheel.toml", "--regenerative")
    assert r.returncode == 0, r.stderr
    assert "vs trapezoid" in r.stdout and "t_min 2.18441" in r.stdout
    assert "jerk_up -> accel -> optimal -> cruise" in r.stdout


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
