"""Planning on the controller: `emtraj sim --on-target [--moves]` (firmware/core/emtraj_move.h
with firmware/plan compiled into the simulated firmware).

The plans the simulated firmware makes must be the host C engine's (the same code: arcs and
energies to 1e-12 relative, in practice bit for bit), and a move planned on the target must
track and meter as the same move planned on the host and generated into gen/ (the table is the
same doubles rounded to float either way).  A sequence of moves starts each one where the last
one ended.  The same path on the emulated Cortex-M7 (QEMU) plans the paper's cases, Table 4's
lab tests and 20 bench problems.  Run time: about 30 s (two on-target builds, one host build, a
few short runs; the QEMU build and run about 10 s).
"""
from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from emtraj.planners.axisfile import load_axis
from emtraj.errors import EmtrajError
from emtraj.planners import plan_move
from emtraj.rig.sim import parse_moves, simulate, simulate_on_target
from emtraj.axis.limits import Move

ROOT = Path(__file__).resolve().parents[2]
LAB = ROOT / "examples" / "lab_flywheel.toml"
ARC_FIELDS = ("t0", "duration", "k", "p", "v", "a", "j")

pytestmark = pytest.mark.skipif(shutil.which("gcc") is None, reason="gcc is needed")


@pytest.fixture(scope="module")
def cache(tmp_path_factory):
    return tmp_path_factory.mktemp("sim-cache")


def rel(a: float, b: float) -> float:
    return abs(a - b) / max(abs(a), abs(b), 1e-300) if a != b else 0.0


def plan_parity(axis, planner: str, move_rep: dict) -> float:
    """Largest relative difference between an on-target plan and the host C engine's."""
    mv = Move(move_rep["start_rad"], move_rep["end_rad"], move_rep["duration_s"])
    host = plan_move(axis.motor, axis.limits, mv, planner, "c", axis.tau_a)
    assert len(host.arcs) == move_rep["n_arcs"] == len(move_rep["arcs"])
    worst = max(rel(move_rep["predicted"]["energy_regen_J"], host.energy(True)),
                rel(move_rep["predicted"]["energy_no_regen_J"], host.energy(False)),
                rel(move_rep["tmin_s"], host.tmin))
    scale = max(abs(move_rep["end_rad"]), abs(move_rep["start_rad"]), 1.0)
    for a, h in zip(move_rep["arcs"], host.arcs):
        for f in ARC_FIELDS:
            x, y = a[f], getattr(h, f)
            # relative, with the move's scale as the floor for values that cross zero
            worst = max(worst, abs(x - y) / max(abs(y), scale * 1e-12 if f == "p" else abs(y), 1e-300)
                        if x != y else 0.0)
        worst = max(worst, rel(a["tmid"], h.t_mid))
        assert a["kind"] >= 0
    assert move_rep["family"] == (host.meta.family or "-")
    return worst


@pytest.mark.parametrize("regen", [True, False], ids=["regenerative", "dissipative"])
def test_on_target_plan_and_closed_loop_equal_the_host(regen, cache):
    axis = load_axis(LAB)
    planner = "regenerative" if regen else "dissipative"
    ont = simulate_on_target(axis, regenerative=regen, runs=2, seed=3, cache_dir=cache)
    assert ont["planner"] == planner and len(ont["moves"]) == 1
    m = ont["moves"][0]
    assert m["start_rad"] == axis.move.start and m["end_rad"] == axis.move.end
    assert plan_parity(axis, planner, m) <= 1e-12
    host = simulate(axis, regenerative=regen, runs=2, seed=3, cache_dir=cache, plot=False)
    # the prediction, the meter and the tracking: the host-planned run's
    for key in ("energy_regen_J", "energy_no_regen_J"):
        assert rel(ont["predicted"][key], host["predicted"][key]) <= 1e-12
        assert rel(ont["measured"][key], host["measured"][key]) <= 1e-9
    assert rel(ont["tracking_rms_rad"], host["tracking_rms_rad"]) <= 1e-6
    assert not ont["faults"] and ont["final_state"] == "holding"


def test_sequence_of_moves_planned_on_the_target(cache):
    axis = load_axis(LAB)
    moves = parse_moves("100:1.5,-20:2,50:1.0")
    rep = simulate_on_target(axis, regenerative=False, runs=2, seed=1, moves=moves, cache_dir=cache)
    assert [m["start_rad"] for m in rep["moves"]] == [axis.move.start, 100.0, -20.0]
    assert [m["end_rad"] for m in rep["moves"]] == [100.0, -20.0, 50.0]
    for m in rep["moves"]:
        assert plan_parity(axis, "dissipative", m) <= 1e-12
        # each move's own window meters close to its own prediction (Ê: the rectified noise)
        assert abs(m["error_pct"]["energy_regen"]) < 0.5
        assert 0.0 < m["error_pct"]["energy_no_regen"] < 3.0
    total = sum(m["measured"]["energy_regen_J"] for m in rep["moves"])
    assert rel(rep["measured"]["energy_regen_J"], total) <= 1e-9
    assert rel(rep["predicted"]["energy_no_regen_J"],
               sum(m["predicted"]["energy_no_regen_J"] for m in rep["moves"])) <= 1e-15
    assert not rep["faults"] and rep["final_state"] == "holding"
    assert rep["tracking_max_counts"] < 2.0


def test_refused_move_names_its_reason(cache):
    axis = load_axis(LAB)
    with pytest.raises(EmtrajError, match=r"move 2 .*refused: .*t_min"):
        simulate_on_target(axis, regenerative=True, runs=1, moves=[(50.0, 1.0), (200.0, 0.5)],
                           cache_dir=cache)


@pytest.mark.parametrize("text", ["100", "100:", "a:1", "100:-1", "100:1,", "1:nan"])
def test_bad_moves_text(text):
    with pytest.raises(EmtrajError, match="--moves"):
        parse_moves(text)


def test_cli_moves_needs_on_target(tmp_path):
    res = subprocess.run([sys.executable, "-m", "emtraj", "sim", str(LAB), "--moves", "10:1", "--out",
                          str(tmp_path)], capture_output=True, text=True, cwd=ROOT)
    assert res.returncode == 2
    assert res.stderr.count("\n") == 1 and "--on-target" in res.stderr


def test_cli_on_target_moves_json(tmp_path, cache):
    import json
    import os
    env = dict(os.environ, EMTRAJ_CACHE=str(cache))
    res = subprocess.run([sys.executable, "-m", "emtraj", "sim", str(LAB), "--on-target", "--dissipative",
                          "--moves", "100:1.5,0:1.5", "--runs", "1", "--json", "--no-plot",
                          "--out", str(tmp_path)],
                         capture_output=True, text=True, cwd=ROOT, env=env, timeout=300)
    assert res.returncode == 0, res.stderr
    rep = json.loads(res.stdout)
    assert rep["on_target"] and rep["planner"] == "dissipative"
    assert [(m["start_rad"], m["end_rad"]) for m in rep["moves"]] == [(0.0, 100.0), (100.0, 0.0)]
    assert (tmp_path / "sim_on-target-dissipative.csv").is_file()
    assert (tmp_path / "sim_on-target-dissipative.json").is_file()
    # the text summary: one line per move and the total
    res = subprocess.run([sys.executable, "-m", "emtraj", "sim", str(LAB), "--on-target", "--dissipative",
                          "--moves", "100:1.5,0:1.5", "--runs", "1", "--no-plot", "--out", str(tmp_path)],
                         capture_output=True, text=True, cwd=ROOT, env=env, timeout=300)
    assert res.returncode == 0, res.stderr
    lines = res.stdout.splitlines()
    assert "planned on the target, 2 move(s)" in lines[0]
    assert lines[2].split()[:4] == ["1", "0.000", "->", "100.000"] and lines[4].startswith("total")


# -- the on-target path on an emulated Cortex-M7 (firmware/plan/qemu, make ontarget-run) -----------
def _qemu_tools_missing() -> list[str]:
    from qemu_support import MISSING
    return MISSING


@pytest.fixture(scope="module")
def ontarget_qemu(tmp_path_factory):
    missing = _qemu_tools_missing()
    if missing:
        pytest.skip(f"the emulated Cortex-M7 needs {', '.join(missing)}")
    from qemu_support import qh
    build = tmp_path_factory.mktemp("qemu_ontarget")
    res = subprocess.run(["make", "-s", "-C", str(ROOT / "firmware" / "plan" / "qemu"), f"BUILD={build}",
                          f"PYTHON={sys.executable}", "ontarget-run"],
                         capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, f"make ontarget-run failed:\n{res.stdout[-3000:]}\n{res.stderr[-3000:]}"
    return qh, qh.parse_output(res.stdout)


def test_on_target_path_on_the_m7(ontarget_qemu):
    """emtraj_move_plan() in the Teensy's float build on the emulated M7: the paper's cases, the
    lab tests of Table 4 and 20 bench problems all plan, equal the host C engine within M7_TOL,
    within the painted-stack budget of 8 KB and without a heap allocation; the regenerative
    median is under 0.1 ms at 600 MHz (60,000 instructions).  M7_TOL: the same C, but newlib's libm is not glibc's; one plan (lab
    test 3, the dissipative optimum with the velocity limit) differs by 2e-12 in its switch
    times, the rest agree to 1e-12 or bit for bit."""
    from emtraj.planners import cengine as cplan
    from qemu_support import compare, host_result
    M7_TOL = 1e-10
    if not cplan.available():
        pytest.skip("the host C engine (emtraj._cplan) is not built")
    qh, out = ontarget_qemu
    cases = qh.ontarget_cases()
    got = out["cases"]
    assert [c["name"] for c in got] == [c["name"] for c in cases]
    assert len(cases) == 4 + 5 + 2 * qh.BENCH_PROBLEMS
    failures, worst = [], 0.0
    for case, rec in zip(cases, got):
        assert rec["status"] == 0, (case["name"], rec["reason"])
        bad, d = compare(rec, host_result(cplan, case), cplan.STATUS_ERRORS)
        worst = max(worst, d)
        failures += [f"{case['name']}: {b}" for b in bad if "(rel " not in b]  # kinds, counts, family
        if d > M7_TOL:
            failures.append(f"{case['name']}: relative difference {d:.2e}")
    assert not failures, "\n".join(failures[:20])
    assert worst <= M7_TOL
    assert max(r["stack"] for r in got) < 8192
    assert out["heap"]["calls"] == "0" and int(out["heap"]["run_calls"]) > 0  # counted, none while planning
    regen = sorted(r["insns"] for r in got if r["name"].endswith("/regenerative"))
    assert regen[len(regen) // 2] < 60_000
