"""The simulation driver: plan, generate the C, build the native closed loop, run it, report.

`simulate(axis, ...)`:

1. plans the move (the axis' optimum or a baseline);
2. renders the generated headers and table with `emtraj.codegen` into a
   scratch directory;
3. compiles firmware/core (controller, energy meter, trajectory evaluator),
   the plant and the native main (firmware/sim) with gcc, into a cache keyed
   by the SHA-256 of every source, header, generated file, flag and the
   compiler's version (`$EMTRAJ_CACHE`, else `$XDG_CACHE_HOME/emtraj`, else
   `~/.cache/emtraj`): the same inputs never build twice;
4. runs the simulator once with `--runs N --seed S` (run r uses seed S + r;
   each seed fixes the encoder phase and the measurement noise).  Every
   controller and plant value is passed on the command line, resolved by
   `emtraj.rig.control` (derived gains, [plant] overrides), so the binary's own
   defaults (the generated emtraj_params.h) never decide a result;
5. reports the predicted energies (the planner's model) against the
   measured ones (the firmware's meter on the noisy v and i at the plant
   rate, like the paper's Table 4), mean and standard deviation over the
   runs, the error in %, and the tracking error; writes the log of run 0,
   a plot and the JSON report.

The core is built in float (-DEMTRAJ_FLOAT), the Teensy's precision, unless
precision="double"; the plant is always double.
"""
from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import os
import shutil
import subprocess
import tempfile
from pathlib import Path

import numpy as np

from ..axis.config import Axis
from ..codegen import render, write
from ..errors import EmtrajError
from ..fileio import atomic_write_text, replace_into
from ..motion.trajectory import PlanMeta, Trajectory
from ..planners import plan, planner_name
from .control import ControllerSettings, PlantSettings, controller_settings, plant_settings
from .plots import write_plot

DEFAULT_RUNS = 10
DEFAULT_SEED = 1
DEFAULT_HOLD = 0.1  # s simulated after tf (inside the energy window)
PRECISIONS = ("float", "double")
SIM_C = ("firmware/sim/emtraj_plant.c", "firmware/sim/emtraj_sim.c", "firmware/sim/emtraj_sim_cli.c",
         "firmware/sim/sim_main.c")
CFLAGS = ("-std=c99", "-O2", "-Wall", "-Wextra", "-Werror")
FLOAT_FLAGS = ("-DEMTRAJ_FLOAT", "-Wdouble-promotion")
# --on-target: the planner in the simulated firmware; no fused multiply-add, as the host engine
ON_TARGET_C = ("firmware/sim/emtraj_sim_moves.c",)
ON_TARGET_FLAGS = ("-DEMTRAJ_SIM_ON_TARGET", "-ffp-contract=off")
SUMMARY_FLOATS = ("e_regen", "e_no_regen", "e_true_regen", "e_true_no_regen", "rms_err", "max_err",
                  "rms_err_true", "max_err_true", "final_err", "peak_drive_ref", "peak_voltage", "fault_time")
SUMMARY_INTS = ("run", "seed", "saturated_ticks", "ticks")


# -- sources and build --------------------------------------------------------------------
def source_root() -> Path:
    """The source tree that holds firmware/ (host/emtraj/rig/../../..)."""
    root = Path(__file__).resolve().parents[3]
    if not (root / "firmware" / "core" / "emtraj_ctrl.c").is_file():
        raise EmtrajError(f"the firmware sources are not under {root}: `emtraj sim` needs a source "
                          "checkout (pip install -e .)")
    return root


def cache_root() -> Path:
    env = os.environ.get("EMTRAJ_CACHE")
    if env:
        return Path(env)
    xdg = os.environ.get("XDG_CACHE_HOME")
    return (Path(xdg) if xdg else Path.home() / ".cache") / "emtraj"


def generate(axis: Axis, traj: Trajectory, gen_dir, mode: str | None = None) -> list[Path]:
    """Render gen/ for this trajectory with the code generator (emtraj.codegen)."""
    files = render(axis, traj, mode or axis.section("gen")["mode"])
    write(gen_dir, files)
    return [Path(gen_dir) / name for name in sorted(files)]


def _compiler(cc: str) -> tuple[str, str]:
    path = shutil.which(cc)
    if path is None:
        raise EmtrajError(f"the C compiler '{cc}' is not on PATH: install gcc (Debian: apt-get install gcc)")
    try:
        version = subprocess.run([path, "--version"], capture_output=True, text=True, check=True).stdout
    except (OSError, subprocess.CalledProcessError) as exc:
        raise EmtrajError(f"cannot run {cc} --version: {exc}") from None
    return path, version.splitlines()[0] if version else ""


def build_simulator(gen_dir, precision: str = "float", cache_dir=None, cc: str = "gcc",
                    on_target: bool = False) -> Path:
    """Compile the native simulator for the generated files in gen_dir; returns the executable.

    on_target: the build that plans in the simulated firmware (`--on-target`): firmware/plan,
    core/emtraj_move.c and sim/emtraj_sim_moves.c join it, with the planner's flag."""
    if precision not in PRECISIONS:
        raise EmtrajError(f"precision must be one of {', '.join(PRECISIONS)}, not {precision!r}")
    root = source_root()
    gen_dir = Path(gen_dir)
    cc_path, cc_version = _compiler(cc)
    # the on-target move command (emtraj_move.c) needs the planner: only the on-target build has it
    core_c = sorted(p for p in (root / "firmware" / "core").glob("*.c")
                    if on_target or p.name != "emtraj_move.c")
    headers = sorted((root / "firmware" / "core").glob("*.h")) + sorted((root / "firmware" / "sim").glob("*.h"))
    gen_files = sorted(p for p in gen_dir.iterdir() if p.suffix in (".c", ".h"))
    sources = core_c + [root / s for s in SIM_C] + [p for p in gen_files if p.suffix == ".c"]
    flags = list(CFLAGS) + (list(FLOAT_FLAGS) if precision == "float" else [])
    if on_target:
        sources += sorted((root / "firmware" / "plan").glob("*.c")) + [root / s for s in ON_TARGET_C]
        headers += sorted((root / "firmware" / "plan").glob("*.h"))
        flags += list(ON_TARGET_FLAGS)
    h = hashlib.sha256()
    h.update(("\0".join([cc_version] + flags)).encode())
    for p in sources + headers + gen_files:
        rel = p.name if p.parent == gen_dir else str(p.relative_to(root))
        h.update(b"\0" + rel.encode() + b"\0" + p.read_bytes())
    key = h.hexdigest()[:24]
    out_dir = Path(cache_dir) if cache_dir is not None else cache_root() / "sim"
    exe = out_dir / key / "emtraj_sim"
    if exe.is_file() and os.access(exe, os.X_OK):
        return exe
    exe.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=".emtraj_sim.", dir=exe.parent)
    os.close(fd)
    cmd = [cc_path, *flags, f"-I{root / 'firmware' / 'core'}", f"-I{root / 'firmware' / 'sim'}", f"-I{gen_dir}",
           *([f"-I{root / 'firmware' / 'plan'}"] if on_target else []), "-o", tmp, *map(str, sources), "-lm"]
    try:
        res = subprocess.run(cmd, capture_output=True, text=True)
        if res.returncode != 0:
            first = next((ln for ln in res.stderr.splitlines() if "error" in ln), res.stderr.strip()[:300])
            raise EmtrajError(f"building the simulator failed: {first}")
        os.chmod(tmp, 0o755)
        os.replace(tmp, exe)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
    return exe


# -- running ------------------------------------------------------------------------------------
def sim_arguments(ctrl: ControllerSettings, plant: PlantSettings, hold: float = DEFAULT_HOLD) -> list[str]:
    """Every value of the run as emtraj_sim options (nothing left to the binary's defaults)."""
    args = []
    for key, value in ctrl.c_config().items():
        args += [f"--{key}", repr(float(value))]
    for key in ("inertia", "viscous_friction", "coulomb_torque", "gravity_torque", "resistance",
                "torque_constant", "drive_gain"):
        args += [f"--plant_{key}", repr(float(getattr(plant, key)))]
    args += ["--inductance", repr(float(plant.inductance)), "--voltage_noise", repr(float(plant.voltage_noise)),
             "--current_noise", repr(float(plant.current_noise)), "--counts_per_rev", str(plant.counts_per_rev),
             "--substeps", str(plant.substeps), "--hold", repr(float(hold))]
    return args


def parse_summary(text: str) -> list[dict]:
    lines = [ln for ln in text.splitlines() if ln.strip()]
    if not lines:
        raise EmtrajError("the simulator printed no summary")
    header = lines[0].split(",")
    rows = []
    for ln in lines[1:]:
        vals = dict(zip(header, ln.split(",")))
        row = {}
        for k, v in vals.items():
            row[k] = float(v) if k in SUMMARY_FLOATS else (int(v) if k in SUMMARY_INTS else v)
        rows.append(row)
    return rows


def run_simulator(exe, args: list[str], runs: int, seed: int, log_path=None, timeout: float = 600.0) -> list[dict]:
    cmd = [str(exe), *args, "--runs", str(runs), "--seed", str(seed)]
    if log_path is not None:
        cmd += ["--log", str(log_path)]
    try:
        res = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)
    except subprocess.TimeoutExpired:
        raise EmtrajError(f"the simulator did not finish within {timeout:g} s") from None
    if res.returncode != 0:
        msg = res.stderr.strip().splitlines()
        raise EmtrajError(f"the simulator failed: {msg[-1] if msg else f'exit status {res.returncode}'}")
    return parse_summary(res.stdout)


def run_chunks(exe, args: list[str], runs: int, seed: int, log_path=None, progress=None,
               chunk: int | None = None) -> list[dict]:
    """run_simulator, in chunks with a progress callback when one is given (same seeds, same rows)."""
    if progress is None:
        return run_simulator(exe, args, runs, seed, log_path)
    size = max(1, chunk if chunk else -(-runs // 10))
    rows: list[dict] = []
    for off in range(0, runs, size):
        n = min(size, runs - off)
        part = run_simulator(exe, args, n, seed + off, log_path if off == 0 else None)
        for r in part:
            r["run"] += off
        rows += part
        progress(n)
    return rows


# -- the report -------------------------------------------------------------------------------
def _stats(rows, key):
    x = np.array([r[key] for r in rows], dtype=float)
    return float(np.mean(x)), (float(np.std(x, ddof=1)) if len(x) > 1 else 0.0)


def _pct(measured, predicted):
    return 100.0 * (measured - predicted) / predicted if predicted != 0.0 else math.nan


def on_plant(traj: Trajectory, plant: PlantSettings) -> Trajectory:
    """The same trajectory with the plant's parameters: the energy the true plant needs."""
    return dataclasses.replace(traj, motor=plant.motor(), meta=PlanMeta())


def make_output_dir(out_dir) -> Path:
    """The folder a simulation writes its log and report into, created if need be (one line,
    EmtrajError, when it cannot be)."""
    out_dir = Path(out_dir)
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise EmtrajError(f"cannot write to {out_dir}: {exc.strerror or exc}") from None
    return out_dir


def check_run_options(runs, seed, hold: float) -> None:
    """The runs, the seed and the hold of a simulation (the library's callers, not only the CLI)."""
    if not (isinstance(runs, int) and 1 <= runs <= 100000):
        raise EmtrajError(f"--runs must be an integer in [1, 100000], not {runs}")
    if not (isinstance(seed, int) and 0 <= seed < 2 ** 63):
        raise EmtrajError(f"--seed must be a non-negative integer below 2^63, not {seed}")
    if not (math.isfinite(hold) and hold >= 0.0):
        raise EmtrajError(f"hold must be a non-negative number of seconds, not {hold}")


def simulate(axis: Axis, profile: str = "optimal", regenerative: bool | None = None, runs: int = DEFAULT_RUNS,
             seed: int = DEFAULT_SEED, out_dir=None, precision: str = "float", hold: float = DEFAULT_HOLD,
             mode: str | None = None, plot: bool = True, cache_dir=None, traj: Trajectory | None = None,
             tag: str | None = None, progress=None, chunk: int | None = None) -> dict:
    """Run the closed loop `runs` times and return the report (module doc).

    out_dir (optional) receives sim_<tag>.csv (the log of run 0), sim_<tag>.png and
    sim_<tag>.json; tag defaults to the profile (and 'regen'/'dissip' for optima).
    progress (optional) is called with the number of runs just finished: the runs
    are then made in chunks of `chunk` (default: a tenth of them) with the same
    seeds as one call (run r uses seed + r either way).
    """
    check_run_options(runs, seed, hold)
    if traj is None:
        traj = plan(axis, regenerative, profile)
    ctrl = controller_settings(axis)
    plant = plant_settings(axis)
    if tag is None:
        tag = profile if profile != "optimal" else ("optimal-" + traj.planner)
    with tempfile.TemporaryDirectory(prefix="emtraj-gen-") as gen_dir:
        generate(axis, traj, gen_dir, mode)
        exe = build_simulator(gen_dir, precision, cache_dir)
    files = {}
    log_tmp = None
    if out_dir is not None:
        out_dir = make_output_dir(out_dir)
        fd, log_tmp = tempfile.mkstemp(prefix=f".sim_{tag}.", suffix=".csv.tmp", dir=out_dir)
        os.close(fd)
    try:
        rows = run_chunks(exe, sim_arguments(ctrl, plant, hold), runs, seed, log_tmp, progress, chunk)
        if out_dir is not None:
            log_path = out_dir / f"sim_{tag}.csv"
            replace_into(log_tmp, log_path)
            log_tmp = None
            files["log"] = str(log_path)
    finally:
        if log_tmp is not None and os.path.exists(log_tmp):
            os.unlink(log_tmp)

    q = 2.0 * math.pi / plant.counts_per_rev
    e_reg, s_reg = _stats(rows, "e_regen")
    e_nrg, s_nrg = _stats(rows, "e_no_regen")
    t_reg, _ = _stats(rows, "e_true_regen")
    t_nrg, _ = _stats(rows, "e_true_no_regen")
    p_reg, p_nrg = traj.energy(True), traj.energy(False)
    rms = math.sqrt(float(np.mean([r["rms_err"] ** 2 for r in rows])))
    mx = float(max(r["max_err"] for r in rows))
    faults = [r for r in rows if r["fault"] != "none"]
    report = {
        "axis": str(axis.path) if axis.path else None,
        "profile": profile,
        "planner": traj.planner,
        "regenerative": traj.planner == "regenerative",
        "structure": traj.structure,
        "drive_regenerative": axis.regenerative,
        "runs": runs,
        "seed": seed,
        "precision": precision,
        "duration_s": traj.duration,
        "hold_s": hold,
        "predicted": {"energy_regen_J": p_reg, "energy_no_regen_J": p_nrg},
        "measured": {"energy_regen_J": e_reg, "energy_regen_J_std": s_reg,
                     "energy_no_regen_J": e_nrg, "energy_no_regen_J_std": s_nrg,
                     "tracking_rms_rad": rms, "tracking_max_rad": mx, "runs": runs},
        "error_pct": {"energy_regen": _pct(e_reg, p_reg), "energy_no_regen": _pct(e_nrg, p_nrg)},
        "plant_true": {"energy_regen_J": t_reg, "energy_no_regen_J": t_nrg},
        "tracking_rms_rad": rms,
        "tracking_max_rad": mx,
        "tracking_rms_counts": rms / q,
        "tracking_max_counts": mx / q,
        "tracking_true_rms_rad": math.sqrt(float(np.mean([r["rms_err_true"] ** 2 for r in rows]))),
        "tracking_true_max_rad": float(max(r["max_err_true"] for r in rows)),
        "peak_drive_reference_V": float(max(r["peak_drive_ref"] for r in rows)),
        "peak_motor_voltage_V": float(max(r["peak_voltage"] for r in rows)),
        "saturated_ticks": int(max(r["saturated_ticks"] for r in rows)),
        "faults": [{"run": r["run"], "seed": r["seed"], "fault": r["fault"], "time_s": r["fault_time"]}
                   for r in faults],
        "final_state": rows[0]["final_state"],
        "controller": {"kp": ctrl.kp, "ki": ctrl.ki, "kd": ctrl.kd, "bandwidth_hz": ctrl.bandwidth,
                       "derivative_cutoff_hz": ctrl.derivative_cutoff, "gains_derived": ctrl.gains_derived,
                       "max_encoder_step_rad": ctrl.max_encoder_step,
                       "loop_spectral_radius": ctrl.spectral_radius},
        "plant": dataclasses.asdict(plant),
        "plant_overrides": list(plant.overridden),
        "files": files,
    }
    report["plant"]["overridden"] = list(plant.overridden)
    if plant.overridden:
        tp = on_plant(traj, plant)
        report["predicted_on_plant"] = {"energy_regen_J": tp.energy(True), "energy_no_regen_J": tp.energy(False)}
    return _write_report(report, out_dir, tag, plot, f"{traj.planner} ({tag}), seed {seed}")


def _write_report(report: dict, out_dir, tag: str, plot: bool, title: str) -> dict:
    """With an out_dir: sim_TAG.png from the log (when asked and possible) and sim_TAG.json; the
    report's "files" name them.  The report either way."""
    if out_dir is not None:
        files = report["files"]
        if plot and "log" in files:
            png = out_dir / f"sim_{tag}.png"
            note = write_plot(files["log"], png, title)
            if note is None:
                files["plot"] = str(png)
            else:
                report["plot_skipped"] = note
        js = out_dir / f"sim_{tag}.json"
        files["report"] = str(js)
        atomic_write_text(js, json.dumps(report, indent=2) + "\n")
    return report


# -- planning on the target (--on-target, --moves) ---------------------------------------------
PLAN_PROFILE_CODES = {"regenerative": 0, "dissipative": 1, "double-s": 2, "trapezoid": 3}  # EMTRAJ_PROFILE_*
PLAN_ARC_FIELDS = ("t0", "tmid", "duration", "k", "p", "v", "a", "j")


def parse_moves(text: str) -> list[tuple[float, float]]:
    """`END:DURATION,...` (rad:s) as [(end, duration)]; an EmtrajError names a bad item."""
    moves = []
    for item in text.split(","):
        end, sep, dur = item.partition(":")
        try:
            if not sep:
                raise ValueError
            e, d = float(end), float(dur)
        except ValueError:
            raise EmtrajError(f"--moves must be END:DURATION[,END:DURATION...] (rad:s), "
                              f"not {item!r}") from None
        if not (math.isfinite(e) and math.isfinite(d) and d > 0.0):
            raise EmtrajError(f"--moves {item}: the end and the duration must be finite, the duration > 0")
        moves.append((e, d))
    if not 1 <= len(moves) <= 64:
        raise EmtrajError(f"--moves holds 1 to 64 moves, not {len(moves)}")
    return moves


def parse_plan_log(path) -> list[dict]:
    """The simulator's --plan_log: per move its result (floats, ints, texts) and its double arcs."""
    plans: list[dict] = []
    with open(path, encoding="utf-8") as fh:
        for line in fh:
            word, _, rest = line.rstrip("\n").partition(" ")
            if word == "plan":
                idx, *tokens = rest.split(" ")
                kv = dict(t.split("=", 1) for t in tokens)
                rec = {k: (int(v) if k in ("status", "plan_status", "n_arcs", "fallback") else
                           (v if k in ("planner", "family") else float(v))) for k, v in kv.items()}
                rec["arcs"], rec["reason"] = [], ""
                plans.append(rec)
            elif word == "reason":
                plans[int(rest.split(" ", 1)[0])]["reason"] = rest.partition(" ")[2]
            elif word == "arc":
                idx, _, *tokens = rest.split(" ")
                kv = dict(t.split("=", 1) for t in tokens)
                arc = {"kind": int(kv["kind"])}
                arc.update({k: float(kv[k]) for k in PLAN_ARC_FIELDS})
                plans[int(idx)]["arcs"].append(arc)
    return plans


def simulate_on_target(axis: Axis, profile: str = "optimal", regenerative: bool | None = None,
                       runs: int = DEFAULT_RUNS, seed: int = DEFAULT_SEED, out_dir=None,
                       precision: str = "float",
                       hold: float = DEFAULT_HOLD, moves: list[tuple[float, float]] | None = None,
                       cache_dir=None, plot: bool = True) -> dict:
    """`emtraj sim --on-target [--moves]`: the simulated firmware plans every move itself
    (firmware/core/emtraj_move.h with firmware/plan and the model of the generated
    emtraj_params.h), from where the axis holds, one after another in one run.

    Without `moves` the sequence is the axis' own [move].  The report has the usual fields for
    the whole run (predicted: the sum of the on-target plans' energies) and "moves": per move
    the on-target plan (t_min, energies, family, arcs count) and the measured energies (mean
    and std over the runs) of its own window [0, tf + hold]."""

    check_run_options(runs, seed, hold)
    planner = planner_name(axis, regenerative, profile)
    if moves is None:
        moves = [(axis.move.end, axis.move.duration)]
    traj = plan(axis, regenerative, profile)  # the generated default move (gen/ must build)
    ctrl = controller_settings(axis)
    plant = plant_settings(axis)
    tag = "on-target-" + planner
    with tempfile.TemporaryDirectory(prefix="emtraj-gen-") as gen_dir:
        generate(axis, traj, gen_dir, "coeffs")
        exe = build_simulator(gen_dir, precision, cache_dir, on_target=True)
    with tempfile.TemporaryDirectory(prefix="emtraj-ontarget-") as tmp:
        plan_log = Path(tmp) / "plans.txt"
        log_tmp = Path(tmp) / "log.csv"
        args = sim_arguments(ctrl, plant, hold) + [
            "--on-target", "--plan_profile", str(PLAN_PROFILE_CODES[planner]), "--plan_log", str(plan_log),
            "--plan_tau_a", repr(float(axis.tau_a)),
            "--start_pos", repr(float(axis.move.start)), "--duration", repr(float(moves[0][1])),
            "--moves", ",".join(f"{e!r}:{d!r}" for e, d in moves)]
        rows = run_simulator(exe, args, runs, seed, log_tmp if out_dir is not None else None)
        plans = parse_plan_log(plan_log)
        files = {}
        if out_dir is not None:
            out_dir = make_output_dir(out_dir)
            log_path = out_dir / f"sim_{tag}.csv"
            replace_into(log_tmp, log_path)
            files["log"] = str(log_path)
    totals = [r for r in rows if r["move"] == "all"]
    per_move = []
    for i, (pl, (end, dur)) in enumerate(zip(plans, moves)):
        mine = [r for r in rows if r["move"] == str(i)]
        m_reg, s_reg = _stats(mine, "e_regen")
        m_nrg, s_nrg = _stats(mine, "e_no_regen")
        per_move.append({
            "move": i + 1, "start_rad": pl["start"], "end_rad": end, "duration_s": dur, "tmin_s": pl["tmin"],
            "planner": pl["planner"], "family": pl["family"], "fallback": bool(pl["fallback"]),
            "n_arcs": pl["n_arcs"], "arcs": pl["arcs"],
            "predicted": {"energy_regen_J": pl["energy_regen"], "energy_no_regen_J": pl["energy_no_regen"]},
            "measured": {"energy_regen_J": m_reg, "energy_regen_J_std": s_reg,
                         "energy_no_regen_J": m_nrg, "energy_no_regen_J_std": s_nrg},
            "error_pct": {"energy_regen": _pct(m_reg, pl["energy_regen"]),
                          "energy_no_regen": _pct(m_nrg, pl["energy_no_regen"])},
            "tracking_rms_rad": math.sqrt(float(np.mean([r["rms_err"] ** 2 for r in mine]))),
        })
    p_reg = sum(m["predicted"]["energy_regen_J"] for m in per_move)
    p_nrg = sum(m["predicted"]["energy_no_regen_J"] for m in per_move)
    e_reg, s_reg = _stats(totals, "e_regen")
    e_nrg, s_nrg = _stats(totals, "e_no_regen")
    q = 2.0 * math.pi / plant.counts_per_rev
    rms = math.sqrt(float(np.mean([r["rms_err"] ** 2 for r in totals])))
    mx = float(max(r["max_err"] for r in totals))
    faults = [r for r in totals if r["fault"] != "none"]
    report = {
        "axis": str(axis.path) if axis.path else None, "profile": profile, "planner": planner,
        "on_target": True, "regenerative": planner == "regenerative", "drive_regenerative": axis.regenerative,
        "runs": runs, "seed": seed, "precision": precision, "hold_s": hold,
        "duration_s": sum(d for _, d in moves), "moves": per_move,
        "predicted": {"energy_regen_J": p_reg, "energy_no_regen_J": p_nrg},
        "measured": {"energy_regen_J": e_reg, "energy_regen_J_std": s_reg, "energy_no_regen_J": e_nrg,
                     "energy_no_regen_J_std": s_nrg, "tracking_rms_rad": rms, "tracking_max_rad": mx,
                     "runs": runs},
        "error_pct": {"energy_regen": _pct(e_reg, p_reg), "energy_no_regen": _pct(e_nrg, p_nrg)},
        "tracking_rms_rad": rms, "tracking_max_rad": mx,
        "tracking_rms_counts": rms / q, "tracking_max_counts": mx / q,
        "peak_drive_reference_V": float(max(r["peak_drive_ref"] for r in totals)),
        "peak_motor_voltage_V": float(max(r["peak_voltage"] for r in totals)),
        "saturated_ticks": int(max(r["saturated_ticks"] for r in totals)),
        "faults": [{"run": r["run"], "seed": r["seed"], "fault": r["fault"], "time_s": r["fault_time"]}
                   for r in faults],
        "final_state": totals[0]["final_state"], "files": files,
    }
    return _write_report(report, out_dir, tag, plot, f"{planner}, planned on the target, seed {seed}")
