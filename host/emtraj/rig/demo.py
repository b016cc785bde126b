"""`emtraj demo`: the paper's experiment (sections 7-8, Table 4, Figs. 9-14) end to end, in simulation.

1. Identify.  The simulated lab plant (examples/lab_flywheel.toml, Table 3) is
   driven through the identification excitation (emtraj.rig.excite) by the
   firmware, with a deliberately rough prior model in its feed-forward
   (PRIOR_FACTORS: each parameter 10-20 % off, as before a rig is identified),
   and the log is fitted (emtraj.rig.identify, Eqs. 50-55).
2. Plan from the identified model: tests 1-4 are the regenerative and the
   dissipative optimum, each without and with the velocity limit (tests 2 and
   4 have it, as the captions of the paper's Figs. 10-13 say and its measured
   energies confirm: test 2 costs more E than test 1, test 4 more E-hat than
   test 3, and an added limit can only raise the cost an optimum minimises;
   Table 4's v_lim marks say the opposite); test 5 is the trapezoid with
   tau_a = 0.2.
3. Generate the headers (emtraj.codegen), build the native closed loop
   (emtraj.rig.sim, firmware/core + firmware/sim), and run each test `runs` times
   with independent noise (test k uses seeds seed + 1e6 k + r), on every core.
   The plant stays the Table 3 truth; the controller's feed-forward and the
   predictions use the identified model, as on the rig.
4. Table 4 with the paper's rows: E and E-hat (the meter's integral of v i and
   of max(v i, 0) over the move and 0.1 s of hold, means over the runs), their
   standard deviations, err (measured against the planner's prediction from
   the identified model, signed), and each optimum's saving against the
   trapezoid, on E and on E-hat; beside them the paper's measured Table 4
   (PAPER_TABLE4) and the differences in %.  Written as table4.md and table4.csv, with one
   PNG per test (Figs. 10-14: reference and measured motion, voltage, current,
   measured and predicted power) and fig9.png (the five profiles), the
   excitation's log and plot, identified.toml and demo.json.
"""
from __future__ import annotations

import csv
import io
import json
import math
import os
import sys
import time
import unicodedata
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..axis.config import Axis
from ..axis.model import Motor
from ..errors import EmtrajError
from ..fileio import atomic_write_text
from ..planners import plan
from ..planners.axisfile import axis_from_dict, load_axis
from ..progress import Progress
from .control import plant_settings
from .excite import excitation
from .identify import PARAMS, SYMBOLS, identify, write_axis
from .logfile import read_log
from .plots import PLOTS_UNAVAILABLE, write_demo_figures
from .sim import simulate, source_root

DEFAULT_RUNS = 100
DEFAULT_SEED = 1
SEED_STRIDE = 1_000_000
# The prior model of step 1: what an axis file says before identification.
PRIOR_FACTORS = {"inertia": 1.2, "viscous_friction": 0.8, "constant_torque": 1.2, "resistance": 0.9,
                 "torque_constant": 1.1}
# The paper's Table 4 as measured on the rig: test -> (type, E mJ, sigma mJ, E-hat mJ,
# sigma-hat mJ, err_E %, err_E-hat %); err is the rig's measurement against the paper's prediction.
PAPER_TABLE4 = {
    1: ("optreg", 29.03, 0.10, 38.52, 0.10, 1.2, 1.8),
    2: ("optreg", 29.49, 0.08, 38.62, 0.08, 2.6, 2.6),
    3: ("optdis", 30.02, 0.19, 34.58, 0.19, 0.8, 3.2),
    4: ("optdis", 29.65, 0.17, 34.68, 0.19, 0.5, 2.5),
    5: ("trap", 34.18, 0.11, 46.93, 0.11, 2.1, 2.1),
}


@dataclass(frozen=True)
class Test:
    number: int
    kind: str  # optreg, optdis, trap (the paper's names)
    regenerative: bool | None
    vlim: bool | None  # None: the trapezoid ignores the limits

    @property
    def profile(self) -> str:
        return "trapezoid" if self.kind == "trap" else "optimal"

    @property
    def tag(self) -> str:
        return f"test{self.number}"

    @property
    def label(self) -> str:
        if self.kind == "trap":
            return f"test {self.number}: trapezoid, tau_a = 0.2"
        return (f"test {self.number}: {'regenerative' if self.regenerative else 'dissipative'} optimum, "
                f"{'with' if self.vlim else 'without'} v_lim")


# The velocity limit on tests 2 and 4 (module doc, step 2).
TESTS = (Test(1, "optreg", True, False), Test(2, "optreg", True, True), Test(3, "optdis", False, False),
         Test(4, "optdis", False, True), Test(5, "trap", None, None))


# -- axes ---------------------------------------------------------------------------------------
def _raw(axis: Axis) -> dict:
    """The axis' sections as an axis_from_dict input (defaults that mean 'absent' left out)."""
    out = {}
    for sec, vals in axis.sections.items():
        keep = {k: v for k, v in vals.items()
                if v is not None and not (isinstance(v, float) and math.isinf(v))}
        if keep:
            out[sec] = keep
    return out


def _motor_dict(m) -> dict:
    return {"inertia": m.inertia, "viscous_friction": m.viscous_friction, "constant_torque": m.constant_torque,
            "resistance": m.resistance, "torque_constant": m.torque_constant, "gravity_torque": m.gravity_torque}


def _plant_dict(truth) -> dict:
    return {"inertia": truth.inertia, "viscous_friction": truth.viscous_friction,
            "coulomb_torque": truth.constant_torque - truth.gravity_torque, "gravity_torque": truth.gravity_torque,
            "resistance": truth.resistance, "torque_constant": truth.torque_constant}


def model_axis(base: Axis, motor, truth, vlim: bool = True) -> Axis:
    """base with [motor] = motor (the controller's and planner's model), [plant] = truth."""
    d = _raw(base)
    d["motor"] = _motor_dict(motor)
    d["plant"] = {**d.get("plant", {}), **_plant_dict(truth)}
    if not vlim:
        d.setdefault("limits", {}).pop("velocity", None)
    return axis_from_dict(d, path=base.path)


def prior_motor(truth):
    f = PRIOR_FACTORS
    return Motor(truth.inertia * f["inertia"], truth.viscous_friction * f["viscous_friction"],
                 truth.constant_torque * f["constant_torque"], truth.resistance * f["resistance"],
                 truth.torque_constant * f["torque_constant"], truth.gravity_torque)


# -- output helpers -----------------------------------------------------------------------------
def _can_print(text: str) -> bool:
    enc = getattr(sys.stdout, "encoding", None) or "ascii"
    try:
        text.encode(enc)
        return True
    except (UnicodeEncodeError, LookupError):
        return False


def _say(quiet: bool, text: str) -> None:
    if not quiet:
        print(text, flush=True)


# -- the demo -----------------------------------------------------------------------------------
def run_demo(out_dir="demo", runs: int = DEFAULT_RUNS, seed: int = DEFAULT_SEED, axis_path=None,
             workers: int | None = None, progress: bool = True, plots: bool = True, cache_dir=None,
             quiet: bool = False) -> dict:
    """Run the whole demo (module doc); returns the summary that demo.json holds."""
    if not (isinstance(runs, int) and 1 <= runs <= 100000):
        raise EmtrajError(f"--runs must be an integer in [1, 100000], not {runs}")
    if not (isinstance(seed, int) and 0 <= seed < 2 ** 62):
        raise EmtrajError(f"--seed must be a non-negative integer below 2^62, not {seed}")
    t_start = time.perf_counter()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    lab = source_root() / "examples" / "lab_flywheel.toml"
    axis_path = Path(axis_path) if axis_path else lab
    beside_paper = axis_path.resolve() == lab.resolve()  # the paper's Table 4 is of the lab flywheel only
    base = load_axis(axis_path)
    truth = plant_settings(base).motor()
    workers = workers or max(1, min(len(TESTS), os.cpu_count() or 1))
    timings = {}

    # 1. identify the plant from the excitation, run with the rough prior
    t0 = time.perf_counter()
    prior_axis = model_axis(base, prior_motor(truth), truth)
    exc = excitation(prior_axis)
    _say(quiet, f"[1/4] identification: {exc.case} ({exc.duration:.1f} s), feed-forward from a rough prior")
    rep_exc = simulate(prior_axis, runs=1, seed=seed, out_dir=out, plot=plots, traj=exc, tag="excite",
                       cache_dir=cache_dir)
    if rep_exc["faults"]:
        raise EmtrajError(f"the excitation run faulted: {rep_exc['faults'][0]['fault']}")
    log = read_log(rep_exc["files"]["log"])
    ident = identify(log, counts_per_rev=base.section("encoder")["counts_per_rev"])
    write_axis(out / "identified.toml", ident, axis_path, log, source="sim_excite.csv")
    timings["identify_s"] = time.perf_counter() - t0
    _say(quiet, ident.report(truth).replace("  true  ", "  plant "))

    # 2-3. plan from the identified model, generate, build, run
    model = ident.motor()
    axes = {t.number: model_axis(base, model, truth, vlim=t.vlim is not False) for t in TESTS}
    _say(quiet, f"[2/4] planning tests 1-5 from the identified model; [3/4] gen, native build and "
                f"{runs} runs each on {workers} worker{'s' if workers > 1 else ''}")
    bar = Progress(runs * len(TESTS), "runs", not progress or quiet, command="demo", unit="run")
    t0 = time.perf_counter()

    def one(test: Test):
        ax = axes[test.number]
        tp = time.perf_counter()
        traj = plan(ax, test.regenerative, test.profile)
        solve = time.perf_counter() - tp
        rep = simulate(ax, test.profile, test.regenerative, runs, seed + SEED_STRIDE * test.number, out, plot=False,
                       traj=traj, tag=test.tag, cache_dir=cache_dir, progress=bar.update)
        rep["solve_time_s"] = solve
        return traj, rep

    try:
        with ThreadPoolExecutor(max_workers=workers) as pool:
            results = list(pool.map(one, TESTS))
    finally:
        bar.close()
    timings["tests_s"] = time.perf_counter() - t0
    trajs = {t.number: r[0] for t, r in zip(TESTS, results)}
    reports = {t.number: r[1] for t, r in zip(TESTS, results)}
    for t in TESTS:
        if reports[t.number]["faults"]:
            f = reports[t.number]["faults"][0]
            raise EmtrajError(f"{t.label} faulted in run {f['run']}: {f['fault']} at t = {f['time_s']:.4g} s")

    # 4. the table and the figures
    rows = table_rows(reports, trajs, beside_paper)
    md = table_markdown(rows, runs, identification_lines(ident, truth))
    t0 = time.perf_counter()
    files = {"table_md": str(out / "table4.md"), "table_csv": str(out / "table4.csv"),
             "identified": str(out / "identified.toml"), "excitation_log": rep_exc["files"]["log"]}
    atomic_write_text(out / "table4.csv", table_csv(rows))
    figs, plots_skipped = {}, None
    if plots:
        figs = write_demo_figures(out, TESTS, trajs, reports, rows)
        if figs is None:
            plots_skipped, figs = PLOTS_UNAVAILABLE, {}
        files.update(figs)
        if "excitation_plot" not in files and rep_exc["files"].get("plot"):
            files["excitation_plot"] = rep_exc["files"]["plot"]
    timings["figures_s"] = time.perf_counter() - t0
    wall = time.perf_counter() - t_start
    timings["wall_s"] = wall
    atomic_write_text(out / "table4.md", md + f"\nWall time {wall:.1f} s ({runs} runs per test, {workers} workers).\n")
    summary = {
        "runs": runs, "seed": seed, "axis": str(axis_path), "workers": workers,
        "plant": _motor_dict(truth), "prior": _motor_dict(prior_axis.motor),
        "identification": ident.as_dict(),
        "identification_error_pct": {k: 100.0 * (ident.params[k] / getattr(truth, k) - 1.0) for k in PARAMS},
        "tests": [{**row, "report": reports[row["test"]]} for row in rows],
        "files": files, "timings": timings, "plots_skipped": plots_skipped,
    }
    atomic_write_text(out / "demo.json", json.dumps(summary, indent=2, default=float) + "\n")
    _say(quiet, "[4/4] Table 4 (simulated lab flywheel; err against the identified model's prediction)")
    _say(quiet, table_text(rows, runs))
    _say(quiet, "wrote " + ", ".join(sorted({str(Path(p).name) for p in files.values()})) + f" in {out}")
    if plots_skipped:
        _say(quiet, f"no figures: {plots_skipped}")
    _say(quiet, f"wall time {wall:.1f} s")
    return summary


# -- Table 4 ------------------------------------------------------------------------------------
def table_rows(reports: dict, trajs: dict, beside_paper: bool = True) -> list[dict]:
    """Table 4's rows, one per test; with beside_paper the paper's measured energies and the
    differences from them, else None there (another axis than the lab flywheel)."""
    trap = reports[5]["measured"]
    rows = []
    for t in TESTS:
        rep, m, p = reports[t.number], reports[t.number]["measured"], reports[t.number]["predicted"]
        tr = trajs[t.number]
        paper_e, paper_eh = (PAPER_TABLE4[t.number][1], PAPER_TABLE4[t.number][3]) if beside_paper else (None, None)
        row = {
            "test": t.number, "type": t.kind, "tf_s": tr.duration,
            "jlim": None if t.kind == "trap" else True, "alim": None if t.kind == "trap" else True,
            "vlim": t.vlim,
            "E_mJ": 1e3 * m["energy_regen_J"], "sigma_mJ": 1e3 * m["energy_regen_J_std"],
            "Ehat_mJ": 1e3 * m["energy_no_regen_J"], "sigmahat_mJ": 1e3 * m["energy_no_regen_J_std"],
            "err_E_pct": rep["error_pct"]["energy_regen"], "err_Ehat_pct": rep["error_pct"]["energy_no_regen"],
            "saving_E_pct": None if t.kind == "trap" else 100.0 * (1.0 - m["energy_regen_J"] / trap["energy_regen_J"]),
            "saving_Ehat_pct": None if t.kind == "trap" else
            100.0 * (1.0 - m["energy_no_regen_J"] / trap["energy_no_regen_J"]),
            "E_pred_mJ": 1e3 * p["energy_regen_J"], "Ehat_pred_mJ": 1e3 * p["energy_no_regen_J"],
            "paper_E_mJ": paper_e,
            "E_vs_paper_pct": None if paper_e is None else 100.0 * (1e3 * m["energy_regen_J"] / paper_e - 1.0),
            "paper_Ehat_mJ": paper_eh,
            "Ehat_vs_paper_pct": None if paper_eh is None else 100.0 * (1e3 * m["energy_no_regen_J"] / paper_eh - 1.0),
            "peak_velocity": tr.peaks()["velocity"],
            "tracking_rms_mrad": 1e3 * rep["tracking_rms_rad"], "runs": m["runs"],
            "structure": " ".join(tr.structure),
        }
        rows.append({k: float(v) if isinstance(v, np.floating) else v for k, v in row.items()})
    return rows


# (label, key, format); None in a row prints "-"
TABLE = (("Test #", "test", "{}"), ("Type", "type", "{}"), ("t_f (s)", "tf_s", "{:.1f}"),
         ("j_lim", "jlim", "mark"), ("a_lim", "alim", "mark"), ("v_lim", "vlim", "mark"),
         ("E (mJ)", "E_mJ", "{:.2f}"), ("σ (mJ)", "sigma_mJ", "{:.3f}"), ("Ê (mJ)", "Ehat_mJ", "{:.2f}"),
         ("σ̂ (mJ)", "sigmahat_mJ", "{:.3f}"), ("err_E (%)", "err_E_pct", "{:+.2f}"),
         ("err_Ê (%)", "err_Ehat_pct", "{:+.2f}"), ("saving on E vs trap (%)", "saving_E_pct", "{:.2f}"),
         ("saving on Ê vs trap (%)", "saving_Ehat_pct", "{:.2f}"), ("E planned (mJ)", "E_pred_mJ", "{:.2f}"),
         ("Ê planned (mJ)", "Ehat_pred_mJ", "{:.2f}"), ("peak velocity (rad/s)", "peak_velocity", "{:.1f}"),
         ("tracking RMS (mrad)", "tracking_rms_mrad", "{:.3f}"),
         ("paper: E (mJ)", "paper_E_mJ", "{:.2f}"), ("E vs paper (%)", "E_vs_paper_pct", "{:+.2f}"),
         ("paper: Ê (mJ)", "paper_Ehat_mJ", "{:.2f}"), ("Ê vs paper (%)", "Ehat_vs_paper_pct", "{:+.2f}"))
# The paper's block: the last rows of TABLE (table_text rules it off).
PAPER_ROWS = 4
ASCII = {"σ (mJ)": "sigma (mJ)", "Ê (mJ)": "E-hat (mJ)", "σ̂ (mJ)": "sigma-hat (mJ)", "err_Ê (%)": "err_E-hat (%)",
         "saving on Ê vs trap (%)": "saving on E-hat vs trap (%)", "Ê planned (mJ)": "E-hat planned (mJ)",
         "paper: Ê (mJ)": "paper: E-hat (mJ)", "Ê vs paper (%)": "E-hat vs paper (%)"}


def _cell(value, fmt: str, unicode: bool = True) -> str:
    if fmt == "mark":
        if value is None:
            return "-"
        return ("✓" if value else "×") if unicode else ("yes" if value else "no")
    if value is None:
        return "-"
    return fmt.format(value)


def _grid(rows: list[dict], unicode: bool) -> list[list[str]]:
    return [[(label if unicode else ASCII.get(label, label))] + [_cell(r[key], fmt, unicode) for r in rows]
            for label, key, fmt in TABLE]


def _width(text: str) -> int:
    """Columns on a terminal: combining marks (the hat of σ̂) take none."""
    return sum(0 if unicodedata.combining(ch) else 1 for ch in text)


def table_text(rows: list[dict], runs: int) -> str:
    unicode = _can_print("✓×σ̂Ê")
    grid = _grid(rows, unicode)
    w0 = max(_width(g[0]) for g in grid)
    wc = max(_width(c) for g in grid for c in g[1:])
    lines = ["  ".join([g[0] + " " * (w0 - _width(g[0]))] + [" " * (wc - _width(c)) + c for c in g[1:]])
             for g in grid]
    rule = "-" * _width(lines[0])
    lines.insert(len(lines) - PAPER_ROWS, rule)
    lines.insert(6, rule)
    lines.insert(1, rule)
    return "\n".join(lines) + (f"\n({runs} runs per test; E, Ê: means over the runs; err: measured vs planned; "
                               "paper: the measured Table 4 of Dona' et al. 2023, whose v_lim marks are swapped)") \
        .replace("Ê", "Ê" if unicode else "E-hat")


def table_markdown(rows: list[dict], runs: int, ident_lines: list[str] | None = None) -> str:
    grid = _grid(rows, True)
    head = "| " + " | ".join(grid[0]) + " |"
    sep = "|" + "|".join(["---"] + [":-:"] * (len(grid[0]) - 1)) + "|"
    body = ["| " + " | ".join(g) + " |" for g in grid[1:]]
    return "\n".join([
        "# Table 4, reproduced in simulation (`emtraj demo`)", "",
        f"The simulated lab flywheel (Table 3 as the plant), identified from an excitation run, each test run "
        f"{runs} times with independent measurement noise. E is the meter's integral of v i and Ê of max(v i, 0) "
        "(over the move and 0.1 s of hold); σ and σ̂ are their standard deviations over the runs; err is the "
        "measured mean against the planner's prediction from the identified model; the savings compare the "
        "measured means with the trapezoid's (test 5). Tests 2 and 4 have the velocity limit, 1 and 3 do not, "
        "as the captions of the paper's Figs. 10-13 say (its table's v_lim marks are swapped: the measured "
        "test 2 costs more E than test 1, and test 4 more Ê than test 3). The last rows are the paper's "
        "measured Table 4 and the simulated means' differences from it.", "",
        head, sep, *body, ""]
        + (["Identified model (the plan's and the feed-forward's; the plant is Table 3):", ""]
           + [f"- {ln}" for ln in ident_lines] + [""] if ident_lines else []))


def table_csv(rows: list[dict]) -> str:
    keys = ["test", "type", "tf_s", "jlim", "alim", "vlim", "E_mJ", "sigma_mJ", "Ehat_mJ", "sigmahat_mJ",
            "err_E_pct", "err_Ehat_pct", "saving_E_pct", "saving_Ehat_pct", "E_pred_mJ", "Ehat_pred_mJ",
            "peak_velocity", "tracking_rms_mrad", "paper_E_mJ", "E_vs_paper_pct", "paper_Ehat_mJ",
            "Ehat_vs_paper_pct", "runs", "structure"]
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(keys)
    for r in rows:
        w.writerow(["" if r[k] is None else (repr(float(r[k])) if isinstance(r[k], (float, np.floating))
                                             else r[k]) for k in keys])
    return buf.getvalue()


def identification_lines(ident, truth) -> list[str]:
    """'I = ... (+x %)' per parameter, for the Markdown."""
    out = []
    for k in PARAMS:
        sym, unit = SYMBOLS[k]
        out.append(f"{sym} = {ident.params[k]:.5g} {unit} ± {ident.stderr[k]:.2g} "
                   f"(plant {getattr(truth, k):.5g}, {100 * (ident.params[k] / getattr(truth, k) - 1):+.2f} %)")
    return out
