"""The benchmark scripts run on the package as it is: each one, with the smallest arguments, exits
0 and prints the line its report is read for.  They are timed by hand (BENCHMARKS.md), not here:
no assertion on a time; this only keeps them from rotting when the package moves."""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]

RUNS = [
    ("bench_eval.py", ["--calls", "200"], "ns per call"),
    ("bench_floor.py", ["--repeat", "1"], "floor = Brent's evaluations"),
    ("bench_plan.py", ["--problems", "3", "--dissipative", "1", "--repeat", "1", "--referee", "0",
                       "--c-dissipative", "2", "--c-repeat", "1"],
     "dissipative, bench problems 0..1 on the C engine alone, vlim off"),
    ("bench_sim.py", ["--ticks", "100", "--runs", "1"], "closed-loop simulation:"),
    ("bench_sweep.py", ["--repeat", "1", "--skip-python"], "sweep: least"),
]


@pytest.mark.parametrize("script,args,expect", RUNS, ids=[r[0] for r in RUNS])
def test_benchmark_script_runs(script, args, expect):
    r = subprocess.run([sys.executable, str(ROOT / "benchmarks" / script), *args], cwd=ROOT,
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr[-2000:]
    assert expect in r.stdout, r.stdout[-2000:]


def test_lab_displacement_fit_runs():
    r = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "fit_lab_displacement.py"),
                        "--target", "predicted", "--json"], cwd=ROOT, capture_output=True, text=True,
                       timeout=300)
    assert r.returncode == 0, r.stderr[-2000:]
    fit = json.loads(r.stdout)["fits"]["table"]
    assert 150.0 < fit["displacement_rad"] < 300.0  # rad: the lab tests' move, fitted from Table 4
