"""`emtraj bench`: the planners on N seeded random problems, run and summarised.

Every problem (`emtraj.verify.randomcases.bench_problem(seed)`, seeds S .. S+N-1)
is planned both ways, the regenerative and the dissipative optimum, through
`emtraj.planners.plan_move` on the engine asked for (--engine; by default the
C engine wherever it plans the profile, the Python reference otherwise), and
each outcome is measured, independently of the planners' own checks:

* boundary-condition error and limit overshoot by the oracle
  (`emtraj.verify.oracle`: bc_error, limit_overshoot, against its bar TOL);
* the energy in both accountings, and the two baselines (trapezoid with
  tau_a = 0.2, which ignores the limits, and the feasible double-S) planned
  on the same problem: the saving is (E_baseline - E_optimum)/|E_baseline|,
  with regeneration for the regenerative planner and without it for the
  dissipative one;
* the latency of each call (time.perf_counter, in the worker process), by
  planner case;
* the engines side by side: C of the problems (--compare C, evenly spaced) are
  also planned on every other engine that plans the profile (the C engine and the
  Python reference), timing both the engine's own time
  (PlanMeta.solve_time_s: emtraj_plan() alone, timed inside the C library, or
  the Python planner) and the whole `plan_move()` call (with the conversion to a Trajectory), next to the
  referee's time and the paper's Table 2; the ratios are of medians over those
  same problems.

Outcomes: success (a profile came back), failure (an EmtrajError or any other
exception: listed with its seed), out of range (the documented limit
lambda * tf > profile.MAX_LAMBDA_TF, a clear PlannerError: listed
separately), and fallback (PlanMeta.fallback, with its reason), counted
separately as feasible but not optimal: for the dissipative planner the
cheaper of the regenerative optimum and the double-S, returned because no
structure fitted or the best one came out dearer; for the regenerative
planner the double-S, returned because the structure found was dearer.

K of the successful problems (evenly spaced) are also solved by the referee
(`emtraj.verify.referee.solve_referee`) in both accountings; the gap is
(E_planner - E_referee)/|E_referee|, positive when the planner is dearer
than the referee's feasible profile.

The problems run in a process pool (--jobs, default 2 capped by the core
count); latencies are per call and so are comparable with the paper's
single-threaded MATLAB times only as an order of magnitude.

`run_bench` returns the report (`summarise`: the statistics, with the
per-problem records); `emtraj.verify.benchreport` writes it as Markdown and JSON.
"""
from __future__ import annotations

import math
import os
import platform
import subprocess
import sys
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from functools import partial
from pathlib import Path

import numpy as np
import scipy

from .. import __version__
from ..axis.limits import Limits, Move
from ..axis.model import Motor
from ..errors import EmtrajError, PlannerError
from ..motion.profile import MAX_LAMBDA_TF
from ..motion.tmin import tmin
from ..planners import C_PLANNERS, ENGINES, default_engine, plan_move
from ..progress import Progress
from .oracle import TOL, bc_error, limit_overshoot, velocity_limit_active
from .randomcases import BENCH_TF_HI, BENCH_TF_LO, bench_problem
from .referee import require_casadi, solve_referee

DEFAULT_PROBLEMS = 2000
DEFAULT_SEED = 0
DEFAULT_REFEREE = 50
DEFAULT_COMPARE = 20  # problems also planned on the other engine (the Python dissipative: ~0.1 s each)
DEFAULT_JOBS = 2
TAU_A = 0.2

# Paper Table 2: mean times (MATLAB, AMD Ryzen 4500U), proposed method in s, ICLOCS2 in s.
PAPER_TABLE2 = {
    ("regenerative", False): {"proposed_s": 1.73e-3, "iclocs2_s": 224.6},
    ("regenerative", True): {"proposed_s": 5.87e-3, "iclocs2_s": 1786.6},
    ("dissipative", False): {"proposed_s": 23.3e-3, "iclocs2_s": 34.2},
    ("dissipative", True): {"proposed_s": 47.3e-3, "iclocs2_s": 30.8},
}
PLANNERS = ("regenerative", "dissipative")


# -- the outcome classes ----------------------------------------------------------------------

def case_group(planner: str, traj) -> str:
    """A few latency groups: the regenerative case names as they are; a dissipative plan by its
    PlanMeta (a fallback, by the baseline it returns; the regenerative optimum returned as the
    optimum, by the bound or because the move has no negative power: no family), else by the
    structure its case names."""
    if planner == "regenerative":
        return traj.case
    meta = traj.meta
    if meta.is_fallback:
        return "fallback: " + meta.fallback.partition(":")[0]
    if meta.optimal_by_bound or not meta.family:
        return "no negative power (regenerative optimum)"
    c = traj.case.split(" (")[0]
    return c[len("dissipative: "):] if c.startswith("dissipative: ") else c


def is_fallback(traj) -> bool:
    """A feasible profile that is not the planner's optimum (see the module doc)."""
    return traj.meta.is_fallback


def _saving(e_opt, e_base):
    if e_base == 0.0 or not (math.isfinite(e_opt) and math.isfinite(e_base)):
        return None
    return (e_base - e_opt) / abs(e_base)


# -- the worker --------------------------------------------------------------------------------

def _describe(p) -> dict:
    m, lim, mv = p.motor, p.limits, p.move
    tm = tmin(mv.distance, lim.velocity, lim.acceleration, lim.jerk)
    fin = lambda x: x if math.isfinite(x) else None  # noqa: E731
    return {"seed": p.seed, "lambda_tf": m.coefficients.lam * mv.duration, "tf_over_tmin": mv.duration / tm,
            "limits": {"velocity": fin(lim.velocity), "acceleration": fin(lim.acceleration), "jerk": fin(lim.jerk)},
            "direction": mv.direction, "hoist": m.gravity_torque != 0.0, "F0": m.viscous_friction == 0.0,
            "C0": m.constant_torque == 0.0, "distance_rad": mv.distance, "duration_s": mv.duration}


def _engines(planner):
    """The engines that plan `planner`."""
    return [e for e in ENGINES if e == "python" or planner in C_PLANNERS]


def _plan(planner, p, engine=None):
    out = {"engine": default_engine(planner) if engine is None else engine}
    t0 = time.perf_counter()
    try:
        traj = plan_move(p.motor, p.limits, p.move, planner, engine)
    except Exception as exc:  # every exception is an outcome here, with its seed
        out["time_s"] = time.perf_counter() - t0
        out_of_range = isinstance(exc, PlannerError) and \
            p.motor.coefficients.lam * p.move.duration > MAX_LAMBDA_TF
        out["status"] = "out_of_range" if out_of_range else "failed"
        out["error"] = f"{type(exc).__name__}: {exc}"
        out["user_error"] = isinstance(exc, EmtrajError)
        return out, None
    out["time_s"] = time.perf_counter() - t0
    out["engine_time_s"] = traj.meta.solve_time_s
    out["status"] = "ok"
    out["case"] = traj.case
    out["group"] = case_group(planner, traj)
    out["fallback"] = is_fallback(traj)
    out["fallback_reason"] = traj.meta.fallback
    out["vlim_active"] = velocity_limit_active(traj)
    out["structure"] = traj.structure
    try:
        out["bc_error"] = bc_error(traj)
        out["limit_overshoot"] = limit_overshoot(traj)
        out["energy_regen_J"] = traj.energy(True)
        out["energy_no_regen_J"] = traj.energy(False)
    except Exception as exc:  # a profile that cannot be measured is a failure too
        out["status"] = "failed"
        out["error"] = f"measuring the profile: {type(exc).__name__}: {exc}"
        out["user_error"] = False
        return out, None
    return out, traj


def _other_engines(planner, p, main) -> dict:
    """The same plan on every other engine that plans it: status, both times and the energy."""
    out = {}
    for eng in _engines(planner):
        if eng == main:
            continue
        t0 = time.perf_counter()
        try:
            traj = plan_move(p.motor, p.limits, p.move, planner, eng)
        except Exception as exc:
            out[eng] = {"status": "failed", "error": f"{type(exc).__name__}: {exc}",
                        "call_time_s": time.perf_counter() - t0}
            continue
        call = time.perf_counter() - t0
        out[eng] = {"status": "ok", "call_time_s": call, "engine_time_s": traj.meta.solve_time_s,
                    "energy_J": traj.energy(planner == "regenerative")}
    return out


def _baselines(p, engine=None) -> dict:
    res = {}
    for name, planner in (("trapezoid", "trapezoid"), ("double_s", "double-s")):
        try:
            tr = plan_move(p.motor, p.limits, p.move, planner, engine, TAU_A)
            res[name] = {"energy_regen_J": tr.energy(True), "energy_no_regen_J": tr.energy(False)}
            if name == "trapezoid":  # acceleration steps: feasible only without a jerk limit
                res[name]["within_limits"] = (not math.isfinite(p.limits.jerk)) and limit_overshoot(tr) <= TOL
        except Exception as exc:
            res[name] = {"error": f"{type(exc).__name__}: {exc}"}
    return res


def bench_one(seed: int, engine: str | None = None, compare: bool = True) -> dict:
    """Plan problem `seed` both ways and measure everything (a JSON-serialisable record);
    `compare`: time the other engines on the same plans as well (rec["engines"])."""
    p = bench_problem(seed)
    rec = _describe(p)
    trajs = {}
    for planner in PLANNERS:
        rec[planner], trajs[planner] = _plan(planner, p, engine)
    rec["baselines"] = _baselines(p, engine)
    if compare:
        rec["engines"] = {planner: _other_engines(planner, p, rec[planner]["engine"]) for planner in PLANNERS}
    return rec


def _bench_chunk(seeds, engine=None, compare_seeds=frozenset()):
    return [bench_one(s, engine, s in compare_seeds) for s in seeds]


def referee_one(seed: int) -> dict:
    """Referee solutions of problem `seed`, both accountings (the dissipative warm-started
    from the regenerative one, as solve_referee does by default; its time includes it)."""
    p = bench_problem(seed)
    out = {"seed": seed}
    warm = None
    for planner in PLANNERS:
        regen = planner == "regenerative"
        t0 = time.perf_counter()
        try:
            r = solve_referee(p.motor, p.limits, p.move, regen, warm_start=None if regen else warm)
        except Exception as exc:
            out[planner] = {"status": "failed", "error": f"{type(exc).__name__}: {exc}",
                            "time_s": time.perf_counter() - t0}
            continue
        t = r.solve_time_s + (warm.solve_time_s if not regen and warm is not None else 0.0)
        first = r.info.get("objective_first_pass_J")
        out[planner] = {"status": "ok" if r.success else f"ipopt: {r.status}", "energy_J": r.energy_J,
                        "time_s": t, "discretisation_J": abs(first - r.energy_J) if regen and first is not None
                        else None}
        if regen:
            warm = r
    return out


def _warm_up():
    """Import and exercise the planners on every engine once per worker, so that no problem pays for it."""
    m, lim, mv = Motor(7.2e-5, 1e-3, 0.0, 5.0, 0.27), Limits(100 * math.pi, 1e4, 1.5e6), Move(0.0, 44.0, 0.2)
    for planner in PLANNERS:
        for eng in _engines(planner):
            try:
                plan_move(m, lim, mv, planner, eng)
            except Exception:  # a broken planner shows up in the records, not as a broken pool
                pass


# -- running -------------------------------------------------------------------------------------

def _run(fn, items, jobs, progress, weight=lambda item: 1):
    """fn over items, results in order; a pool of `jobs` processes when jobs > 1."""
    if jobs <= 1:
        out = []
        for it in items:
            out.append(fn(it))
            progress.update(weight(it))
        return out
    results = [None] * len(items)
    with ProcessPoolExecutor(max_workers=jobs, initializer=_warm_up) as pool:
        futs = {pool.submit(fn, it): i for i, it in enumerate(items)}
        try:
            for f in as_completed(futs):
                i = futs[f]
                results[i] = f.result()
                progress.update(weight(items[i]))
        except BaseException:
            pool.shutdown(wait=False, cancel_futures=True)
            raise
    return results


def run_bench(problems=DEFAULT_PROBLEMS, seed=DEFAULT_SEED, referee=DEFAULT_REFEREE, jobs=DEFAULT_JOBS,
              quiet=False, command=None, engine=None, compare=DEFAULT_COMPARE) -> dict:
    """Run the benchmark; returns the report (see `summarise`), with the per-problem records.
    `engine`: "c", "python" or None (each profile's default engine); `compare`: how many of the
    problems (evenly spaced) are also planned on the other engine."""
    seeds = list(range(seed, seed + problems))
    ref_note = None
    if referee > 0:  # checked first, so that the start line does not promise a referee that cannot run
        try:
            require_casadi()
        except EmtrajError as exc:
            ref_note = str(exc)
    if not quiet:
        ref_text = f"referee on {referee}" if ref_note is None else f"no referee ({ref_note})"
        print(f"emtraj bench: {problems} problems (seeds {seed}..{seed + problems - 1}) both ways on "
              f"{jobs} process{'es' if jobs > 1 else ''} ({engine or 'default'} engine"
              f"; the other engine on {min(compare, problems)}); {ref_text}",
              file=sys.stderr, flush=True)
    if jobs <= 1:
        _warm_up()
    t0 = time.perf_counter()
    chunk = max(1, min(10, problems // (8 * max(jobs, 1)) or 1))
    chunks = [seeds[i:i + chunk] for i in range(0, len(seeds), chunk)]
    prog = Progress(problems, "planning", quiet)
    try:
        compare_seeds = frozenset(seeds[(i * problems) // compare] for i in range(min(compare, problems)))
        records = [r for part in _run(partial(_bench_chunk, engine=engine, compare_seeds=compare_seeds), chunks,
                                      jobs, prog, weight=len) for r in part]
    finally:
        prog.close()
    wall_plan = time.perf_counter() - t0
    ok = [r["seed"] for r in records if all(r[p]["status"] == "ok" for p in PLANNERS)]
    ref_seeds = [ok[(i * len(ok)) // referee] for i in range(min(referee, len(ok)))] \
        if referee > 0 and ref_note is None else []
    refs = []
    if ref_seeds:
        prog = Progress(len(ref_seeds), "referee", quiet)
        try:
            refs = _run(referee_one, ref_seeds, jobs, prog)
        finally:
            prog.close()
    wall = time.perf_counter() - t0
    return summarise(records, refs, {"problems": problems, "seed": seed, "referee": referee, "jobs": jobs,
                                     "wall_plan_s": wall_plan, "wall_s": wall, "referee_note": ref_note,
                                     "command": command, "engine": engine})


# -- the statistics ------------------------------------------------------------------------------

def _stats(xs):
    xs = np.asarray(xs, dtype=float)
    if xs.size == 0:
        return None
    return {"n": int(xs.size), "median": float(np.median(xs)), "mean": float(np.mean(xs)),
            "p99": float(np.percentile(xs, 99)), "max": float(np.max(xs))}


def _machine():
    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as fh:
            for line in fh:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    return {"cpu": cpu, "cores": os.cpu_count(), "platform": platform.platform(),
            "python": platform.python_version(), "numpy": np.__version__, "scipy": scipy.__version__,
            "emtraj": __version__, **_git()}


def _git() -> dict:
    """The commit of the source tree, and its modified Python files (a benchmark of a dirty tree)."""
    root = Path(__file__).resolve().parents[3]
    try:
        head = subprocess.run(["git", "-C", str(root), "rev-parse", "--short", "HEAD"], capture_output=True,
                              text=True, timeout=10)
        if head.returncode != 0:
            return {}
        st = subprocess.run(["git", "-C", str(root), "status", "--porcelain", "--", "host"], capture_output=True,
                            text=True, timeout=10)
    except (OSError, subprocess.SubprocessError):
        return {}
    dirty = sorted(line[3:] for line in st.stdout.splitlines() if line.endswith(".py") and line[:2] != "??")
    return {"commit": head.stdout.strip(), "modified": dirty}


def summarise(records, refs, meta) -> dict:
    n = len(records)
    by_seed = {r["seed"]: r for r in records}
    failures, out_of_range, fallbacks = [], [], []
    per = {}
    worst_bc = {"value": 0.0, "seed": None, "planner": None}
    worst_ov = {"value": 0.0, "seed": None, "planner": None}
    out_of_tol = []
    for planner in PLANNERS:
        st = {"ok": 0, "failed": 0, "out_of_range": 0, "fallback": 0}
        for r in records:
            o = r[planner]
            st[o["status"]] += 1
            if o["status"] == "failed":
                failures.append({"seed": r["seed"], "planner": planner, "error": o["error"]})
            elif o["status"] == "out_of_range":
                out_of_range.append({"seed": r["seed"], "planner": planner, "lambda_tf": r["lambda_tf"],
                                     "error": o["error"]})
            else:
                if o["fallback"]:
                    st["fallback"] += 1
                    fallbacks.append({"seed": r["seed"], "planner": planner, "case": o["case"],
                                      "reason": o.get("fallback_reason")})
                if o["bc_error"] > worst_bc["value"]:
                    worst_bc = {"value": o["bc_error"], "seed": r["seed"], "planner": planner}
                if o["limit_overshoot"] > worst_ov["value"]:
                    worst_ov = {"value": o["limit_overshoot"], "seed": r["seed"], "planner": planner}
                if o["bc_error"] > TOL or o["limit_overshoot"] > TOL:
                    out_of_tol.append({"seed": r["seed"], "planner": planner, "bc_error": o["bc_error"],
                                       "limit_overshoot": o["limit_overshoot"]})
        per[planner] = st
    succeeded = [r["seed"] for r in records if all(r[p]["status"] == "ok" for p in PLANNERS)]
    failed_seeds = sorted({f["seed"] for f in failures})
    oor_seeds = sorted({f["seed"] for f in out_of_range})

    # dissipative never above the regenerative profile's no-regen energy
    dissip_above = []
    for r in records:
        a, b = r["dissipative"], r["regenerative"]
        if a["status"] == "ok" and b["status"] == "ok" and \
                a["energy_no_regen_J"] > b["energy_no_regen_J"] * (1 + 1e-9) + 1e-300:
            dissip_above.append({"seed": r["seed"], "dissip_J": a["energy_no_regen_J"],
                                 "regen_profile_J": b["energy_no_regen_J"]})

    # baselines
    base = {}
    for planner, key in (("regenerative", "energy_regen_J"), ("dissipative", "energy_no_regen_J")):
        base[planner] = {}
        for bname in ("trapezoid", "double_s"):
            sav, beats, worse, n_cmp, err = [], 0, [], 0, 0
            feas, feas_beats, feas_sav = 0, 0, []
            for r in records:
                o, b = r[planner], r["baselines"][bname]
                if o["status"] != "ok":
                    continue
                if "error" in b:
                    err += 1
                    continue
                s = _saving(o[key], b[key])
                if s is None:
                    continue
                n_cmp += 1
                sav.append(s)
                if b.get("within_limits"):
                    feas += 1
                    feas_beats += o[key] < b[key]
                    feas_sav.append(s)
                if o[key] < b[key]:
                    beats += 1
                elif o[key] > b[key] + 1e-9 * abs(b[key]):
                    worse.append({"seed": r["seed"], "saving": s})
            base[planner][bname] = {"compared": n_cmp, "beats": beats, "baseline_failed": err,
                                    "median_saving": float(np.median(sav)) if sav else None,
                                    "min_saving": float(np.min(sav)) if sav else None,
                                    "worse": worse if bname == "double_s" else len(worse)}
            if bname == "trapezoid":
                base[planner][bname].update({"within_limits": feas, "beats_within_limits": feas_beats,
                                             "median_saving_within_limits":
                                                 float(np.median(feas_sav)) if feas_sav else None})

    # latency
    lat = {}
    table2 = []
    for planner in PLANNERS:
        groups = {}
        for r in records:
            o = r[planner]
            if o["status"] == "ok":
                groups.setdefault(o["group"], []).append(o["time_s"])
        lat[planner] = {g: _stats(v) for g, v in sorted(groups.items())}
        fails = [r[planner]["time_s"] for r in records if r[planner]["status"] != "ok"]
        if fails:
            lat[planner]["(failed or out of range)"] = _stats(fails)
        for vl in (False, True):
            ts = [r[planner]["time_s"] for r in records
                  if r[planner]["status"] == "ok" and r[planner]["vlim_active"] == vl]
            table2.append({"planner": planner, "vlim": vl, "ours": _stats(ts), **PAPER_TABLE2[(planner, vl)]})
    all_t = [r[p]["time_s"] for r in records for p in PLANNERS]
    throughput = {"plans": len(all_t), "cpu_s": float(sum(all_t)),
                  "plans_per_s_per_process": len(all_t) / sum(all_t) if sum(all_t) > 0 else None,
                  "wall_s": meta["wall_plan_s"],
                  "plans_per_s_wall": len(all_t) / meta["wall_plan_s"] if meta["wall_plan_s"] > 0 else None}

    # referee
    ref = {"problems": len(refs), "note": meta.get("referee_note"), "rows": []}
    gaps = {"regenerative": [], "dissipative": []}
    rtimes = {"regenerative": [], "dissipative": []}
    ref_fail = []
    for rr in refs:
        r = by_seed[rr["seed"]]
        row = {"seed": rr["seed"]}
        for planner in PLANNERS:
            o, q = r[planner], rr[planner]
            key = "energy_regen_J" if planner == "regenerative" else "energy_no_regen_J"
            if q["status"] != "ok":
                ref_fail.append({"seed": rr["seed"], "planner": planner, "error": q.get("error", q["status"])})
                row[planner] = {"referee": q["status"]}
                continue
            rtimes[planner].append(q["time_s"])
            gap = (o[key] - q["energy_J"]) / abs(q["energy_J"]) if q["energy_J"] != 0.0 else None
            row[planner] = {"planner_J": o[key], "referee_J": q["energy_J"], "gap": gap,
                            "referee_time_s": q["time_s"], "planner_time_s": o["time_s"],
                            "fallback": o.get("fallback", False), "case": o["case"],
                            "discretisation_J": q["discretisation_J"]}
            if gap is not None:
                gaps[planner].append(gap)
        ref["rows"].append(row)
    ref["failures"] = ref_fail
    ref["max_gap"] = {p: (max(g) if g else None) for p, g in gaps.items()}
    ref["min_gap"] = {p: (min(g) if g else None) for p, g in gaps.items()}
    ref["time"] = {p: _stats(t) for p, t in rtimes.items()}
    ref["speedup_median"] = {}
    for planner in PLANNERS:
        ts = [r[planner]["time_s"] for r in records if r[planner]["status"] == "ok"]
        rt = ref["time"][planner]
        ref["speedup_median"][planner] = rt["median"] / float(np.median(ts)) if rt and ts else None
    engines = engine_table(records, refs, meta.get("engine"))

    return {
        "problems": n, "seed": meta["seed"], "succeeded": len(succeeded),
        "success_rate": len(succeeded) / n if n else None,
        "failures": failed_seeds, "failure_details": failures,
        "out_of_range": oor_seeds, "out_of_range_details": out_of_range,
        "fallbacks": sorted({f["seed"] for f in fallbacks if f["planner"] == "dissipative"}),
        "regenerative_fallbacks": sorted({f["seed"] for f in fallbacks if f["planner"] == "regenerative"}),
        "fallback_details": fallbacks,
        "per_planner": per,
        "max_bc_error": worst_bc["value"], "max_bc_error_at": worst_bc,
        "max_limit_overshoot": worst_ov["value"], "max_limit_overshoot_at": worst_ov,
        "out_of_tolerance": out_of_tol, "tolerance": TOL,
        "dissipative_above_regenerative_profile": dissip_above,
        "referee_max_gap": {"regen": ref["max_gap"]["regenerative"], "dissip": ref["max_gap"]["dissipative"]},
        "referee": ref, "baselines": base, "latency": lat, "table2": table2, "throughput": throughput,
        "run": {"jobs": meta["jobs"], "wall_s": meta["wall_s"], "referee_requested": meta["referee"],
                "command": meta.get("command"), "machine": _machine(),
                "ranges": {"tf_over_tmin": [BENCH_TF_LO, BENCH_TF_HI], "spacing": "margin",
                           "problem": "emtraj.verify.randomcases.bench_problem(seed)"}},
        "engines": engines,
        "records": records,
    }


def engine_table(records, refs, engine=None) -> dict:
    """The engines side by side on the same problems (module doc): per planner, velocity limit
    active or not, and engine, the statistics of the engine's own time and of the whole
    plan_move() call; the referee's time on its problems; the ratios of the medians."""
    ref_by_seed = {rr["seed"]: rr for rr in refs}
    rows, ratios = [], []
    for planner in PLANNERS:
        for vl in (False, True):
            recs = [r for r in records if r[planner]["status"] == "ok" and r[planner]["vlim_active"] == vl]
            med = {}
            for eng in _engines(planner):
                ts = [t for t in (_engine_times(r, planner, eng) for r in recs) if t]
                eng_t, call_t = [t[0] for t in ts], [t[1] for t in ts]
                if eng_t:
                    med[eng] = float(np.median(eng_t)), float(np.median(call_t))
                    rows.append({"planner": planner, "vlim": vl, "engine": eng, "engine_s": _stats(eng_t),
                                 "call_s": _stats(call_t), "paper_s": PAPER_TABLE2[(planner, vl)]["proposed_s"]})
            refd = [r for r in recs if r["seed"] in ref_by_seed and ref_by_seed[r["seed"]][planner]["status"] == "ok"]
            rt = [ref_by_seed[r["seed"]][planner]["time_s"] for r in refd]
            c_refd = [t[0] for t in (_engine_times(r, planner, "c") for r in refd) if t]
            if rt:
                rows.append({"planner": planner, "vlim": vl, "engine": "referee", "engine_s": _stats(rt),
                             "call_s": _stats(rt), "paper_s": PAPER_TABLE2[(planner, vl)]["iclocs2_s"]})
            c = med.get("c")
            both = _paired(recs, planner)  # the problems planned on both engines
            ratios.append({"planner": planner, "vlim": vl, "paired": len(both.get("c", [])),
                           "python_over_c": _median_ratio(both, 0),
                           "python_over_c_call": _median_ratio(both, 1),
                           "refereed": len(rt),
                           "referee_over_c": float(np.median(rt)) / float(np.median(c_refd)) if c_refd and rt
                           else None,
                           "paper_over_c": PAPER_TABLE2[(planner, vl)]["proposed_s"] / c[0] if c else None})
    return {"main": engine or "default", "rows": rows, "ratios": ratios}


def _engine_times(rec, planner, eng):
    """(engine time, whole-call time) of one record's plan on `eng`, or None."""
    o = rec[planner]
    q = o if o["engine"] == eng else rec.get("engines", {}).get(planner, {}).get(eng)
    if not q or q["status"] != "ok":
        return None
    return q["engine_time_s"], (q["time_s"] if q is o else q["call_time_s"])


def _paired(recs, planner):
    """{engine: [(engine time, call time)]} over the records planned on both engines."""
    pairs = [(_engine_times(r, planner, "c"), _engine_times(r, planner, "python")) for r in recs]
    pairs = [pq for pq in pairs if pq[0] and pq[1]]
    return {"c": [p for p, _ in pairs], "python": [q for _, q in pairs]} if pairs else {}


def _median_ratio(both, i):
    if not both:
        return None
    return float(np.median([t[i] for t in both["python"]])) / float(np.median([t[i] for t in both["c"]]))


