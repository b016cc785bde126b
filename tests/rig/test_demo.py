"""`emtraj demo`: identification, the five tests of Table 4, native builds and runs, end to end (--runs 3).

Asserted: each test's measured E and E-hat within 2 % of the prediction of the identified model,
every optimum below the trapezoid on E-hat, the identified parameters within 2 % of the plant,
the optima within 2.5 % of the paper's measured Table 4 (the fitted displacement), the table,
the figures and a loadable identified.toml in DIR, and the note that names the [plots] extra
when matplotlib is missing.  The module's demo fixture takes about 15 s.
"""
from __future__ import annotations

import csv
import json
import shutil
import sys

import pytest

from emtraj.cli import main
from emtraj.planners.axisfile import load_axis
from emtraj.rig.demo import PAPER_TABLE4, TESTS
from emtraj.progress import Progress

pytestmark = pytest.mark.skipif(shutil.which("gcc") is None, reason="gcc is needed")


@pytest.fixture(scope="module")
def demo_cache(tmp_path_factory):
    """The build cache of this module's demo runs (the first run builds, the others reuse)."""
    return tmp_path_factory.mktemp("demo-cache")


@pytest.fixture(scope="module")
def demo(tmp_path_factory, demo_cache):
    out = tmp_path_factory.mktemp("demo")
    cache = demo_cache
    mp = pytest.MonkeyPatch()
    mp.setenv("EMTRAJ_CACHE", str(cache))
    from io import StringIO
    buf, old = StringIO(), sys.stdout
    sys.stdout = buf
    try:
        rc = main(["demo", "--out", str(out), "--runs", "3", "--no-progress"])
    finally:
        sys.stdout = old
        mp.undo()
    return rc, out, buf.getvalue(), json.loads((out / "demo.json").read_text())


def test_demo_runs_end_to_end(demo):
    rc, out, text, summary = demo
    assert rc == 0
    assert summary["runs"] == 3 and [t["test"] for t in summary["tests"]] == [1, 2, 3, 4, 5]
    for name in ("table4.md", "table4.csv", "identified.toml", "fig9.png", "sim_excite.csv", "demo.json",
                 *(f"test{k}.png" for k in range(1, 6))):
        assert (out / name).is_file(), name
    assert (out / "fig9.png").stat().st_size > 10_000
    # the printed table has the paper's rows
    for label in ("Test #", "Type", "t_f (s)", "j_lim", "a_lim", "v_lim", "E (mJ)", "err_E (%)",
                  "saving on E vs trap (%)", "wall time"):
        assert label in text, label


def test_measured_energies_agree_with_the_identified_models_predictions(demo):
    _, _, _, summary = demo
    for t in summary["tests"]:
        assert t["runs"] == 3
        assert abs(t["err_E_pct"]) < 2.0, t
        assert abs(t["err_Ehat_pct"]) < 2.0, t
        assert t["E_mJ"] == pytest.approx(t["E_pred_mJ"] * (1 + t["err_E_pct"] / 100), rel=1e-9)
        assert 0.0 < t["sigma_mJ"] < 0.1 and 0.0 < t["sigmahat_mJ"] < 0.1
        assert t["report"]["faults"] == []


def test_every_optimum_beats_the_trapezoid_on_e_hat(demo):
    _, _, _, summary = demo
    rows = {t["test"]: t for t in summary["tests"]}
    trap = rows[5]
    assert trap["type"] == "trap" and trap["saving_Ehat_pct"] is None
    for k in (1, 2, 3, 4):
        assert rows[k]["Ehat_mJ"] < trap["Ehat_mJ"], rows[k]
        assert rows[k]["saving_Ehat_pct"] > 3.0
    # the regenerative optima also beat it on E; the dissipative ones win most on E-hat
    assert rows[1]["E_mJ"] < trap["E_mJ"] and rows[2]["E_mJ"] < trap["E_mJ"]
    assert min(rows[3]["saving_Ehat_pct"], rows[4]["saving_Ehat_pct"]) > max(rows[1]["saving_Ehat_pct"],
                                                                             rows[2]["saving_Ehat_pct"])


def test_tests_are_numbered_as_the_papers_table(demo):
    """Table 4's numbering: 1-2 regenerative, 3-4 dissipative; v_lim on tests 2 and 4 (the captions
    of Figs. 10-13 and the measured energies; the table's marks are swapped), and binding there."""
    _, _, _, summary = demo
    rows = {t["test"]: t for t in summary["tests"]}
    assert [rows[k]["type"] for k in range(1, 6)] == ["optreg", "optreg", "optdis", "optdis", "trap"]
    assert [rows[k]["vlim"] for k in range(1, 5)] == [False, True, False, True]
    assert rows[2]["peak_velocity"] == pytest.approx(130.0) and rows[4]["peak_velocity"] == pytest.approx(130.0)
    assert rows[1]["peak_velocity"] > 135.0 and rows[3]["peak_velocity"] > 140.0
    # the limit raises what each optimum minimises, as the paper measured (test 2 > 1 on E, 4 > 3 on E-hat)
    assert rows[2]["E_pred_mJ"] > rows[1]["E_pred_mJ"] and rows[4]["Ehat_pred_mJ"] > rows[3]["Ehat_pred_mJ"]
    assert [r["report"]["planner"] for r in (rows[1], rows[2], rows[3], rows[4], rows[5])] == \
        ["regenerative", "regenerative", "dissipative", "dissipative", "trapezoid"]
    assert all(r["tf_s"] == 2.3 for r in rows.values())


def test_identification_and_outputs(demo, lab_axis):
    _, out, _, summary = demo
    for k, e in summary["identification_error_pct"].items():
        assert abs(e) < 2.0, (k, e)
    axis = load_axis(out / "identified.toml")
    assert axis.motor.inertia == summary["identification"]["params"]["inertia"]
    assert axis.move == lab_axis.move and axis.limits == lab_axis.limits
    with open(out / "table4.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert [r["test"] for r in rows] == ["1", "2", "3", "4", "5"]
    assert float(rows[0]["E_mJ"]) == pytest.approx(summary["tests"][0]["E_mJ"])
    md = (out / "table4.md").read_text()
    assert "| Test # | 1 | 2 | 3 | 4 | 5 |" in md and "| v_lim | × | ✓ | × | ✓ | - |" in md
    assert "| paper: E (mJ) | 29.03 | 29.49 | 30.02 | 29.65 | 34.18 |" in md
    assert "Wall time" in md


def test_optima_are_beside_the_papers_measured_table(demo):
    """At the fitted displacement the simulated optima land within 2.5 % of the paper's measured
    energies (at 230 rad they were 4-6 % above); the trapezoid stays 12-14 % below its row."""
    _, _, text, summary = demo
    for t in summary["tests"]:
        paper = PAPER_TABLE4[t["test"]]
        assert t["paper_E_mJ"] == paper[1] and t["paper_Ehat_mJ"] == paper[3]
        assert t["E_vs_paper_pct"] == pytest.approx(100 * (t["E_mJ"] / paper[1] - 1), rel=1e-12)
        assert t["Ehat_vs_paper_pct"] == pytest.approx(100 * (t["Ehat_mJ"] / paper[3] - 1), rel=1e-12)
        if t["type"] == "trap":
            assert -15.0 < t["E_vs_paper_pct"] < -10.0 and -15.0 < t["Ehat_vs_paper_pct"] < -10.0
        else:
            assert abs(t["E_vs_paper_pct"]) < 2.5 and abs(t["Ehat_vs_paper_pct"]) < 2.5, t
    for label in ("paper: E (mJ)", "E vs paper (%)", "paper: E-hat (mJ)", "E-hat vs paper (%)"):
        assert label in text or label.replace("E-hat", "Ê") in text, label


def test_paper_rows_only_for_the_lab_flywheel(demo, lab_axis):
    """Another axis (--axis) gets "-" where the paper's energies would be: Table 4 is the lab's."""
    import emtraj.rig.demo as d
    from emtraj.planners import plan
    _, _, _, summary = demo
    reports = {t["test"]: t["report"] for t in summary["tests"]}
    trajs = {t.number: plan(d.model_axis(lab_axis, lab_axis.motor, lab_axis.motor, vlim=t.vlim is not False),
                            t.regenerative, t.profile) for t in d.TESTS}
    rows = d.table_rows(reports, trajs, beside_paper=False)
    assert all(r["paper_E_mJ"] is None and r["Ehat_vs_paper_pct"] is None for r in rows)
    line = next(ln for ln in d.table_text(rows, 3).splitlines() if ln.startswith("E vs paper (%)"))
    assert line.split()[-5:] == ["-"] * 5
    with_paper = d.table_rows(reports, trajs)
    assert [r["paper_E_mJ"] for r in with_paper] == [PAPER_TABLE4[k][1] for k in range(1, 6)]
    assert with_paper[0]["E_mJ"] == rows[0]["E_mJ"] == summary["tests"][0]["E_mJ"]


def test_no_matplotlib_names_the_extra(demo_cache, tmp_path, monkeypatch, capsys):
    """Without matplotlib the figures are skipped with a note that names the [plots] extra."""
    import emtraj.rig.demo as d
    monkeypatch.setitem(sys.modules, "matplotlib", None)  # import matplotlib -> ImportError
    res = d.run_demo(tmp_path / "demo", runs=1, progress=False, plots=True, cache_dir=demo_cache)
    printed = capsys.readouterr().out
    assert res["plots_skipped"] == "matplotlib is not installed (pip install 'emtraj[plots]')"
    assert "no figures: matplotlib is not installed (pip install 'emtraj[plots]')" in printed
    assert not list((tmp_path / "demo").glob("*.png"))
    assert (tmp_path / "demo" / "table4.md").is_file()


def test_progress_degrades_to_no_bar_without_tqdm(monkeypatch):
    monkeypatch.setitem(sys.modules, "tqdm", None)  # import tqdm -> ImportError
    bar = Progress(10, "runs", quiet=False, command="demo", unit="run")
    assert bar.bar is None
    bar.update(3)
    assert bar.done == 3
    bar.close()
    assert len(TESTS) == 5


def test_demo_bad_arguments_exit_2(capsys):
    assert main(["demo", "--runs", "0"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--runs must be in [1, 100000]" in err


# -- emtraj flash: the tools are wrapped, not needed -------------------------------------------
def _flash(tmp_path, *args, tools=None):
    import os
    import subprocess
    bin_dir = tmp_path / "bin"
    bin_dir.mkdir(exist_ok=True)
    for name, body in (tools or {}).items():
        f = bin_dir / name
        f.write_text("#!/bin/sh\n" + body + "\n")
        f.chmod(0o755)
    env = {**os.environ, "PATH": str(bin_dir)}
    return subprocess.run([sys.executable, "-m", "emtraj", "flash", *args], capture_output=True, text=True, env=env)


def test_flash_without_a_tool_is_one_line_exit_2(tmp_path):
    r = _flash(tmp_path)
    assert r.returncode == 2 and r.stderr.count("\n") == 1
    assert r.stderr.startswith("emtraj flash: error: no upload tool found: install PlatformIO")
    r = _flash(tmp_path, "--tool", "pio")
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "`pio` is not on PATH" in r.stderr
    r = _flash(tmp_path, "--tool", "arduino", tools={"arduino-cli": "exit 0"})
    assert r.returncode == 2 and "`teensy_loader_cli` is not on PATH" in r.stderr


def test_flash_runs_platformio_in_the_firmware_folder(tmp_path):
    log = tmp_path / "calls.txt"
    r = _flash(tmp_path, tools={"pio": f'echo "$(pwd) $@" >> {log}'})
    assert r.returncode == 0, r.stderr
    cwd, args = log.read_text().split(" ", 1)
    assert cwd.endswith("firmware/teensy41") and args.strip() == "run -e teensy41 -t upload"
    r = _flash(tmp_path, tools={"pio": 'echo "Error: Please specify upload_port" >&2; exit 1'})
    assert r.returncode == 2
    assert r.stderr.strip().splitlines()[-1] == ("emtraj flash: error: pio failed (exit status 1): Error: Please "
                                                 "specify upload_port")


def test_flash_with_arduino_cli_and_teensy_loader(tmp_path):
    log = tmp_path / "calls.txt"
    tools = {"arduino-cli": f'echo "arduino-cli $@" >> {log}', "teensy_loader_cli": f'echo "loader $@" >> {log}'}
    r = _flash(tmp_path, "--dry-run", "--gen", "examples/lab_flywheel.toml", "--excite", tools=tools)
    assert r.returncode == 0, r.stderr
    assert not log.exists() and "would render the excitation" in r.stdout
    r = _flash(tmp_path, tools=tools)
    assert r.returncode == 0, r.stderr
    calls = log.read_text().splitlines()
    assert calls[0].startswith("arduino-cli compile --fqbn teensy:avr:teensy41 --library ")
    assert "build.extra_flags=-DEMTRAJ_FLOAT" in calls[0]
    assert calls[1].startswith("loader --mcu=TEENSY41 -w -v ") and calls[1].endswith("emtraj_teensy41.ino.hex")


def test_table_falls_back_to_ascii(demo, monkeypatch):
    import emtraj.rig.demo as d
    _, _, _, summary = demo
    monkeypatch.setattr(d, "_can_print", lambda text: False)
    text = d.table_text(summary["tests"], 3)
    text.encode("ascii")
    assert "E-hat (mJ)" in text and "sigma-hat (mJ)" in text and " yes " in text


def test_the_lab_displacement_fit():
    """benchmarks/fit_lab_displacement.py: the least-squares displacement of the paper's eight
    measured optimal energies is 222.6 rad under either velocity-limit reading; the captions'
    reading (v_lim on tests 2 and 4) fits better and is the one the measured orderings allow,
    and the trapezoid of test 5 is 12-14 % below its measurement there (about 1.3 s)."""
    import importlib.util
    from pathlib import Path
    path = Path(__file__).resolve().parents[2] / "benchmarks" / "fit_lab_displacement.py"
    spec = importlib.util.spec_from_file_location("fit_lab_displacement", path)
    fit = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(fit)
    rep = fit.report("measured")
    table, captions = rep["fits"]["table"], rep["fits"]["captions"]
    assert captions["displacement_rad"] == pytest.approx(222.57, abs=0.05)
    assert table["displacement_rad"] == pytest.approx(222.54, abs=0.05)
    assert captions["rms_residual_pct"] == pytest.approx(1.00, abs=0.02)
    assert table["rms_residual_pct"] == pytest.approx(1.13, abs=0.02)
    assert captions["max_abs_residual_pct"] == pytest.approx(1.93, abs=0.02)
    assert rep["best_reading"] == "captions"
    assert rep["ordering"]["optreg_E_2_minus_1_mJ"] == pytest.approx(0.46)
    assert rep["ordering"]["optdis_Ehat_4_minus_3_mJ"] == pytest.approx(0.10)
    assert load_axis(path.parents[1] / "examples" / "lab_flywheel.toml").move.end == \
        round(captions["displacement_rad"], 1)
    tr = rep["trapezoid"]
    assert tr["E_residual_pct"] == pytest.approx(-12.3, abs=0.1) and tr["Ehat_residual_pct"] == pytest.approx(-13.4, abs=0.1)
    assert tr["displacement_fitting_E_rad"] > 240.0 and tr["displacement_fitting_Ehat_rad"] > 240.0
    # the paper's own predictions (measured / (1 + err)) give the same reading, closer still
    pred = fit.report("predicted")
    assert pred["best_reading"] == "captions" and pred["fits"]["captions"]["rms_residual_pct"] < 0.35
    assert pred["fits"]["captions"]["displacement_rad"] == pytest.approx(219.93, abs=0.05)
