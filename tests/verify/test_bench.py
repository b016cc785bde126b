"""`emtraj bench`: the independent measures (emtraj.verify.oracle), the outcome classes and the statistics
(emtraj.verify.bench) and the report (emtraj.verify.benchreport)."""
from __future__ import annotations

import dataclasses
import json
import math
from types import SimpleNamespace

import pytest

from conftest import NUMERICAL_LIMITS, NUMERICAL_MOTOR

from emtraj.verify import bench, benchreport, oracle
from emtraj.cli import main
from emtraj.verify.randomcases import bench_problem
from emtraj.planners.regenerative import plan_regenerative
from emtraj.axis.limits import Limits, Move
from emtraj.motion.trajectory import PlanMeta


@pytest.fixture(scope="module")
def numerical():
    return plan_regenerative(NUMERICAL_MOTOR, NUMERICAL_LIMITS, Move(0.0, 44.0, 0.185))


def test_measures_of_a_good_profile(numerical):
    assert oracle.bc_error(numerical) < 1e-12
    assert oracle.limit_overshoot(numerical) < 1e-15  # at the limits, to rounding
    assert oracle.velocity_limit_active(numerical)
    sp = oracle.sampled_peaks(numerical)
    pk = numerical.peaks()
    for name in ("velocity", "acceleration", "jerk"):
        assert sp[name] <= pk[name] * (1 + 1e-12)
        assert sp[name] >= 0.99 * pk[name]


def test_measures_see_errors(numerical):
    off = dataclasses.replace(numerical.move, end=44.0 * (1 + 1e-6))
    shifted = type(numerical)(numerical.arcs, numerical.motor, numerical.limits, off, numerical.planner,
                              numerical.case, numerical.tmin)
    assert oracle.bc_error(shifted) == pytest.approx(1e-6, rel=1e-3)
    tight = Limits(0.99 * NUMERICAL_LIMITS.velocity, NUMERICAL_LIMITS.acceleration, NUMERICAL_LIMITS.jerk)
    over = type(numerical)(numerical.arcs, numerical.motor, tight, numerical.move, numerical.planner,
                           numerical.case, numerical.tmin)
    assert oracle.limit_overshoot(over) == pytest.approx(1 / 0.99 - 1, rel=1e-9)


def test_case_groups_read_the_plan_meta():
    """The groups and the fallback flag come from PlanMeta; the case text only names the structure."""
    def plan(case, **meta):
        return SimpleNamespace(case=case, meta=PlanMeta(**meta))
    g = bench.case_group
    assert g("regenerative", plan("jerk+velocity", family="A+v")) == "jerk+velocity"
    fb = plan("jerk (fallback to the regenerative profile: no structure fits: x)",
              fallback="regenerative profile: no structure fits: x")
    assert g("dissipative", fb) == "fallback: regenerative profile" and bench.is_fallback(fb)
    ds = plan("double-S, V = 3.4 rad/s (fallback to the double-S: x)", fallback="double-S: x")
    assert g("dissipative", ds) == "fallback: double-S" and bench.is_fallback(ds)
    # the meta decides, not the text: a case that reads like a fallback but is not one
    coast = plan("dissipative: coast (fallback to the double-S: x)", family="arc/brake")
    assert g("dissipative", coast) == "coast" and not bench.is_fallback(coast)
    assert g("dissipative", plan("dissipative: coast, velocity", family="cruise/brake")) == "coast, velocity"
    for meta in ({}, {"family": ""}, {"optimal_by_bound": True}):  # the regenerative optimum, as the optimum
        assert g("dissipative", plan("jerk (no negative power: the regenerative optimum)", **meta)) == \
            "no negative power (regenerative optimum)"
    regen_ds = plan("jerk+acceleration, braked entry: the double-S is cheaper here",
                    fallback="double-S: the double-S is cheaper here")
    assert bench.is_fallback(regen_ds) and not bench.is_fallback(plan("jerk+velocity"))


def test_out_of_range_is_its_own_outcome(monkeypatch):
    """No bench problem is past MAX_LAMBDA_TF (their largest lambda tf is 7061), so the
    test lowers the bound to 1000, as bench.py and the planners read it."""
    import emtraj.motion.profile
    low = 1000.0
    monkeypatch.setattr(emtraj.motion.profile, "MAX_LAMBDA_TF", low)
    monkeypatch.setattr(bench, "MAX_LAMBDA_TF", low)
    seed = next(s for s in range(1000) if (lambda p: p.motor.coefficients.lam * p.move.duration)(
        bench_problem(s)) > low)
    rec = bench.bench_one(seed, engine="python")  # the Python planners read the lowered bound
    for planner in bench.PLANNERS:
        assert rec[planner]["status"] == "out_of_range"
        assert f"exceeds {low:g}" in rec[planner]["error"]
    rep = bench.summarise([rec], [], {"seed": seed, "jobs": 1, "wall_plan_s": 1.0, "wall_s": 1.0,
                                      "referee": 0})
    assert rep["out_of_range"] == [seed] and rep["failures"] == [] and rep["succeeded"] == 0


def test_a_crash_is_a_failure_with_its_seed(monkeypatch):
    import emtraj.planners

    def boom(*a):
        raise ZeroDivisionError("planted")
    monkeypatch.setattr(emtraj.planners, "plan_regenerative", boom)  # the name plan_move dispatches to
    rec = bench.bench_one(3, engine="python")
    assert rec["regenerative"]["status"] == "failed"
    assert rec["regenerative"]["error"] == "ZeroDivisionError: planted"
    rep = bench.summarise([rec], [], {"seed": 3, "jobs": 1, "wall_plan_s": 1.0, "wall_s": 1.0, "referee": 0})
    assert rep["failures"] == [3]
    assert {"seed": 3, "planner": "regenerative", "error": "ZeroDivisionError: planted"} in rep["failure_details"]


def test_pool_gives_the_same_records():
    one = bench.run_bench(4, seed=7, referee=0, jobs=1, quiet=True)["records"]
    two = bench.run_bench(4, seed=7, referee=0, jobs=2, quiet=True)["records"]
    def untimed(x):  # every *time_s key, at any depth, is a measured latency
        return {k: untimed(v) for k, v in x.items() if not k.endswith("time_s")} if isinstance(x, dict) else x
    strip = lambda recs: [untimed(r) for r in recs]  # noqa: E731
    assert strip(one) == strip(two)
    assert [r["seed"] for r in two] == [7, 8, 9, 10]


def test_cli_json_and_files(tmp_path, capsys):
    pytest.importorskip("casadi")
    out = tmp_path / "rep"
    assert main(["bench", "--problems", "3", "--seed", "10", "--referee", "1", "--jobs", "1", "--out", str(out),
                 "--json", "--quiet"]) == 0
    d = json.loads(capsys.readouterr().out)
    for key in ("problems", "succeeded", "failures", "max_bc_error", "max_limit_overshoot", "referee_max_gap"):
        assert key in d
    assert d["problems"] == 3 and isinstance(d["failures"], list)
    assert set(d["referee_max_gap"]) == {"regen", "dissip"}
    assert d["referee"]["problems"] == 1 and d["referee_max_gap"]["regen"] is not None
    assert d["max_bc_error"] <= 1e-9 and d["max_limit_overshoot"] <= 1e-9
    assert "records" not in d
    full = json.loads((out / "bench.json").read_text(), parse_constant=lambda c: pytest.fail(c))
    assert len(full["records"]) == 3
    md = (out / "bench.md").read_text()
    assert "## Latency" in md and "ICLOCS2" in md and "emtraj bench --problems 3" in md
    assert sorted(p.name for p in out.iterdir()) == ["bench.json", "bench.md"]  # no temporaries left


def test_cli_rejects_bad_arguments(tmp_path, capsys):
    assert main(["bench", "--problems", "0", "--out", str(tmp_path / "x")]) == 2
    assert "--problems" in capsys.readouterr().err
    assert not (tmp_path / "x").exists()


def test_finite_json():
    text = benchreport.public_json({"a": [math.inf, 1.0, math.nan], "records": [1]})
    assert json.loads(text, parse_constant=lambda c: pytest.fail(c)) == {"a": [None, 1.0, None]}


def test_without_casadi_the_referee_is_named_as_skipped(tmp_path, capsys, monkeypatch):
    """No 'referee on K' promise and no bare 'n/a': the start line and the summary name casadi."""
    import sys
    monkeypatch.setitem(sys.modules, "casadi", None)  # import casadi -> ImportError
    assert main(["bench", "--problems", "2", "--referee", "2", "--jobs", "1", "--compare", "0",
                 "--out", str(tmp_path / "rep")]) == 0
    out = capsys.readouterr()
    start = out.err.splitlines()[0]
    assert "referee on" not in start and "no referee (" in start and "casadi" in start
    assert any(ln.startswith("referee skipped: ") and "casadi" in ln for ln in out.out.splitlines())
