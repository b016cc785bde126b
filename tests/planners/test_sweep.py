"""`emtraj sweep`: energy against duration, its table, CSV, plot and JSON; points that break a
limit or cannot be planned are kept and marked; bad inputs.  About 3 s."""
from __future__ import annotations

import csv
import json

import numpy as np
import pytest

from emtraj.planners import duration
from emtraj.errors import PlannerError

from conftest import cli

# The lab flywheel at 230 rad in 2.3 s (its own copy: the figures below depend on it).
LAB_TEXT = """[motor]
inertia = 2.08e-6
viscous_friction = 3.37e-7
constant_torque = 7.03e-5
resistance = 53.9
torque_constant = 5.18e-2
[limits]
velocity = 130.0
acceleration = 350.0
jerk = 8000.0
[move]
start = 0.0
end = 230.0
duration = 2.3
"""


@pytest.fixture
def lab(tmp_path):
    path = tmp_path / "lab.toml"
    path.write_text(LAB_TEXT)
    return path


def test_sweep_json_csv_and_plot(lab, tmp_path, capsys):
    rc, out, _ = cli(capsys, "sweep", lab, "--points", 16, "--json", "--out", tmp_path, "--quiet")
    assert rc == 0
    sw = json.loads(out)
    ts = np.array(sw["durations_s"])
    assert len(ts) == 16 and ts[0] == pytest.approx(sw["tmin_s"], rel=2e-6)
    assert ts[-1] == pytest.approx(10 * sw["tmin_s"])
    assert np.all(np.diff(ts) > 0)
    opt_e = np.array([p["energy_regen_J"] for p in sw["curves"]["optimal_regen"]])
    opt_h = np.array([p["energy_no_regen_J"] for p in sw["curves"]["optimal_dissip"]])
    for base in ("double_s", "trapezoid"):
        pts = sw["curves"][base]
        ok = np.array([p["status"] == "ok" for p in pts])
        be = np.array([p["energy_regen_J"] for p in pts])
        bh = np.array([p["energy_no_regen_J"] for p in pts])
        # the optimum of each accounting is never above a baseline within the limits
        assert np.all(opt_e[ok] <= be[ok] * (1 + 1e-9)) and np.all(opt_h[ok] <= bh[ok] * (1 + 1e-9))
    # near t_min the trapezoid (V = D / (0.8 T)) goes past the 130 rad/s limit: kept, marked
    trap0 = sw["curves"]["trapezoid"][0]
    assert trap0["status"].startswith("breaks a limit: velocity") and trap0["energy_regen_J"] > 0
    # its acceleration steps break the 8000 rad/s^3 jerk limit at every duration
    assert all("jerk unbounded > 8000" in p["status"] for p in sw["curves"]["trapezoid"])
    assert all(p["status"] == "ok" for p in sw["curves"]["double_s"])
    # the refined least-energy durations are no dearer than any scanned point of their curve
    for cid, es in (("optimal_regen", opt_e), ("optimal_dissip", opt_h)):
        least = sw["least_energy"][cid]
        assert least["energy_J"] <= es.min() * (1 + 1e-12)
        assert 13.0 < least["duration_s"] < 16.0
    # the energy falls steeply from t_min (33.6 mJ E, 45.8 mJ Ê on the lab axis) to about 19.2 mJ
    assert opt_e[0] == pytest.approx(33.63e-3, rel=2e-3) and opt_h[0] == pytest.approx(45.75e-3, rel=2e-3)
    rows = list(csv.DictReader(open(tmp_path / "sweep.csv")))
    assert len(rows) == 16
    assert float(rows[3]["optimal_dissip_Ehat_J"]) == pytest.approx(opt_h[3], rel=1e-15)
    assert rows[0]["trapezoid_status"].startswith("breaks a limit")
    assert sw["files"]["csv"].endswith("sweep.csv")
    pytest.importorskip("matplotlib")
    assert (tmp_path / "sweep.png").stat().st_size > 10_000


def test_sweep_keeps_failed_points(lab, tmp_path, capsys, monkeypatch):
    real = duration.plan_move

    def flaky(motor, limits, move, planner, engine=None, tau_a=0.2):
        if planner == "dissipative" and 3.0 < move.duration < 4.0:
            raise PlannerError("simulated failure")
        return real(motor, limits, move, planner, engine, tau_a)

    monkeypatch.setattr(duration, "plan_move", flaky)
    rc, out, _ = cli(capsys, "sweep", lab, "--points", 10, "--out", tmp_path, "--no-plot", "--quiet")
    assert rc == 0
    lines = out.splitlines()
    failed_rows = [ln for ln in lines if "failed" in ln and ln.strip()[0].isdigit()]
    assert len(failed_rows) >= 1
    assert any(ln.startswith("failed: could not be planned") and "simulated failure" in ln for ln in lines)
    rows = list(csv.DictReader(open(tmp_path / "sweep.csv")))
    assert len(rows) == 10  # never dropped
    bad = [r for r in rows if r["optimal_dissip_status"].startswith("failed")]
    assert bad and all(r["optimal_dissip_Ehat_J"] == "" for r in bad)
    assert all(r["optimal_regen_status"] == "ok" for r in rows)


def test_sweep_text_marks_the_cheapest(lab, capsys, tmp_path):
    rc, out, _ = cli(capsys, "sweep", lab, "--points", 8, "--factor", 8, "--out", tmp_path, "--no-plot")
    assert rc == 0
    assert "optimal dissipative    Ê: 14.46" in out and "the axis file's duration: 2.3 s" in out
    assert sum(1 for ln in out.splitlines() if ln.strip() and ln.strip()[0].isdigit()) == 8


@pytest.mark.parametrize("args,message", [
    (["--factor", "0.5"], "--factor must be a number above 1"),
    (["--to", "1.0"], "must be above t_min"),
    (["--to", "nan"], "--to must be a positive number"),
    (["--points", "1"], "--points must be an integer in [2, 100000]"),
])
def test_sweep_bad_input(lab, tmp_path, capsys, args, message):
    rc, out, err = cli(capsys, "sweep", lab, "--out", tmp_path / "o", *args)
    assert rc == 2 and out == "" and len(err.strip().splitlines()) == 1 and message in err
    assert not (tmp_path / "o" / "sweep.csv").exists()


def test_sweep_out_is_a_file(lab, tmp_path, capsys):
    f = tmp_path / "file"
    f.write_text("x")
    rc, _, err = cli(capsys, "sweep", lab, "--out", f)
    assert rc == 2 and "is a file" in err
