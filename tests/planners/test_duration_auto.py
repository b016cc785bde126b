"""`[move] duration = "auto"`: the duration of least energy, checked against a dense scan made
through the command line (`emtraj sweep --json`), and its bad inputs (one line, exit 2).

About 4 s in all (the dissipative dense scan is most of it)."""
from __future__ import annotations

import json
import math

import numpy as np
import pytest

from emtraj.planners.axisfile import load_axis
from emtraj.planners.duration import DURATION_RTOL, is_unimodal

from conftest import cli

LAB = """[motor]
inertia = 2.08e-6
viscous_friction = {F}
constant_torque = {C}
resistance = 53.9
torque_constant = 5.18e-2
[drive]
regenerative = {regen}
[limits]
velocity = 130.0
acceleration = 350.0
jerk = 8000.0
[move]
start = 0.0
end = 230.0
duration = "auto"
{extra}
"""


def axis_file(tmp_path, regen=False, F=3.37e-7, C=7.03e-5, extra="", name="auto.toml"):
    path = tmp_path / name
    path.write_text(LAB.format(regen="true" if regen else "false", F=F, C=C, extra=extra))
    return path


@pytest.mark.parametrize("regen", [True, False])
def test_auto_duration_is_the_dense_scans_minimum(tmp_path, capsys, regen):
    path = axis_file(tmp_path, regen)
    rc, out, _ = cli(capsys, "plan", path, "--json")
    assert rc == 0
    rep = json.loads(out)
    auto = rep["duration_auto"]
    assert rep["duration_s"] == auto["duration_s"]
    assert auto["regenerative"] is regen and auto["unimodal"] and auto["at_bound"] is None
    e_auto = rep["energy_regen_J"] if regen else rep["energy_no_regen_J"]
    assert e_auto == pytest.approx(auto["energy_J"], rel=1e-12)
    # the dense scan, through the CLI, over the same range [t_min, max_duration = 10 t_min]
    rc, out, _ = cli(capsys, "sweep", path, "--to", auto["max_duration_s"], "--points", 300 if regen else 120,
                     "--json", "--no-plot", "--out", tmp_path / "sweep", "--quiet")
    assert rc == 0
    sw = json.loads(out)
    curve = "optimal_regen" if regen else "optimal_dissip"
    key = "energy_regen_J" if regen else "energy_no_regen_J"
    ts = np.array(sw["durations_s"])
    es = np.array([p[key] for p in sw["curves"][curve]])
    assert np.all(np.isfinite(es))
    i = int(np.argmin(es))
    # the scan's minimum within the scan's own resolution (its neighbours), and never below the choice
    assert ts[max(i - 1, 0)] - DURATION_RTOL * ts[i] <= auto["duration_s"] <= ts[min(i + 1, len(ts) - 1)]
    assert e_auto <= es.min() * (1.0 + 1e-12)
    assert 10.0 < auto["duration_s"] < 20.0  # the lab flywheel: 14.46 s (docs/method.md)
    assert auto["energy_at_tmin_J"] > 2.0 * e_auto * (0.6 if regen else 1.0)


def test_auto_text_report(tmp_path, capsys):
    rc, out, _ = cli(capsys, "plan", axis_file(tmp_path))
    assert rc == 0
    line = next(ln for ln in out.splitlines() if ln.startswith("duration   auto:"))
    assert "least energy without regeneration" in line and "at t_min" in line and "at max_duration" in line


def test_auto_without_losses_that_grow_is_at_max_duration(tmp_path):
    # F = C = 0: only the inertial copper loss, which falls with the duration
    axis = load_axis(axis_file(tmp_path, regen=True, F=0.0, C=0.0, extra="max_duration = 9.0"))
    ch = axis.duration_choice
    assert ch.at_bound == "max_duration" and ch.upper == 9.0
    assert axis.move.duration == pytest.approx(9.0, rel=1e-5)
    assert ch.energy <= ch.energy_at_upper * (1 + 1e-12)


def test_auto_respects_max_duration_below_the_minimum(tmp_path):
    axis = load_axis(axis_file(tmp_path, extra="max_duration = 5.0"))
    assert axis.duration_choice.at_bound == "max_duration"
    assert 5.0 * (1 - 1e-5) <= axis.move.duration <= 5.0


def test_unimodality_check():
    assert is_unimodal([5, 4, 3, 3.5, 6])
    assert is_unimodal([5, 4, 3]) and is_unimodal([1, 2, 3])
    assert is_unimodal([5, 4, 4, 4, 6])  # a flat bottom
    assert not is_unimodal([5, 3, 4, 2, 6])
    assert not is_unimodal([1, 2, 1])


@pytest.mark.parametrize("extra,move,message", [
    ("", 'duration = "fast"', 'must be a number of seconds or "auto"'),
    ("max_duration = 2.0", "duration = 2.3", "max_duration 2 s is below duration"),
    ("max_duration = 1.0", 'duration = "auto"', "must be above t_min"),
    ("max_duration = -1.0", 'duration = "auto"', "max_duration must be positive"),
])
def test_bad_auto_inputs(tmp_path, capsys, extra, move, message):
    path = axis_file(tmp_path, extra=extra)
    path.write_text(path.read_text().replace('duration = "auto"', move))
    rc, out, err = cli(capsys, "plan", path)
    assert rc == 2 and out == ""
    assert len(err.strip().splitlines()) == 1 and message in err


def test_auto_needs_a_bound_without_limits(tmp_path, capsys):
    path = axis_file(tmp_path)
    text = path.read_text()
    path.write_text(text[:text.index("[limits]")] + text[text.index("[move]"):])
    rc, _, err = cli(capsys, "plan", path)
    assert rc == 2 and "max_duration" in err and len(err.strip().splitlines()) == 1
    path.write_text(path.read_text() + "max_duration = 30.0\n")
    axis = load_axis(path)
    assert math.isfinite(axis.move.duration) and 0.0 < axis.move.duration < 30.0


def test_auto_zero_length_move(tmp_path, capsys):
    path = axis_file(tmp_path)
    path.write_text(path.read_text().replace("end = 230.0", "end = 0.0"))
    rc, _, err = cli(capsys, "plan", path)
    assert rc == 2 and "zero-length move" in err


def test_not_unimodal_refines_the_best_bracket(monkeypatch):
    """An energy with two wells (made up: the planner replaced): the scan says it is not
    unimodal, and the refinement finds the deeper well's bottom to the stated tolerance."""
    from emtraj.planners import duration as dur
    from emtraj.axis.limits import Limits

    def energy(t):  # wells at 4 s (1.0 J) and 12 s (0.5 J)
        return min(1.0 + (t - 4.0) ** 2, 0.5 + 0.3 * (t - 12.0) ** 2)

    class Fake:
        def __init__(self, t):
            self.t = t

        def energy(self, regenerative):
            return energy(self.t)

    monkeypatch.setattr(dur, "plan_move", lambda motor, limits, move, planner, engine=None: Fake(move.duration))
    ch = dur.least_energy_duration(None, Limits(10.0, 10.0, 100.0), 0.0, 10.0, True, 20.0)
    assert not ch.unimodal and ch.at_bound == ""
    assert ch.duration == pytest.approx(12.0, abs=3 * DURATION_RTOL * 12.0)
    assert ch.energy == pytest.approx(0.5, abs=1e-9)
