"""The report of `emtraj bench` (emtraj.verify.bench's `run_bench`) as text.

`summary_lines` (what the command prints), `markdown` (DIR/bench.md: the summary, the
failures and fallbacks, the energy against the referee and the baselines, the latency next
to the paper's Table 2, the engines side by side, the throughput) and the strict JSON
(`public_json`, and DIR/bench.json with the per-problem records; non-finite floats become
null). `write_report` writes both files atomically.
"""
from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from ..fileio import atomic_write_text
from ..motion.profile import MAX_LAMBDA_TF
from .bench import PLANNERS, TAU_A
from .oracle import TOL

REPORT_MD = "bench.md"
REPORT_JSON = "bench.json"


def _t(x):
    """A latency: us below 1 ms, ms below 1 s, else s."""
    if x is None:
        return "n/a"
    return f"{1e6 * x:.1f} us" if x < 1e-3 else f"{1e3 * x:.2f} ms" if x < 1.0 else f"{x:.2f} s"


def _x(r):
    return "n/a" if r is None else f"{r:,.0f}x" if r >= 10 else f"{r:.2g}x"


def _engine_lines(rep) -> list[str]:
    out = []
    eng = rep["engines"]
    for ratio in eng["ratios"]:
        planner, vl = ratio["planner"], ratio["vlim"]
        by = {row["engine"]: row for row in eng["rows"] if row["planner"] == planner and row["vlim"] == vl}
        if not by:
            continue
        parts = [f"{e} {_t(by[e]['engine_s']['median'])}" + (f" (plan() {_t(by[e]['call_s']['median'])})"
                                                             if e != "referee" else "")
                 for e in ("c", "python", "referee") if e in by]
        ratio_txt = (f"; C {_x(ratio['python_over_c'])} faster than Python (on {ratio['paired']} problems), "
                     f"{_x(ratio['referee_over_c'])} than the referee (on {ratio['refereed']})"
                     if ratio["python_over_c"] is not None else "")
        out.append(f"{planner}, velocity limit {'active' if vl else 'inactive'}: median {', '.join(parts)}"
                   f"{ratio_txt}")
    return out


def _pct(x, digits=2):
    return "n/a" if x is None else f"{100.0 * x:.{digits}f} %"


def _gap(x):
    """A relative gap in percent, readable both near the 0.1 % bar and near rounding."""
    if x is None:
        return "n/a"
    pct = 100.0 * x
    return f"{pct:+.4f} %" if abs(pct) >= 1e-4 or pct == 0.0 else f"{pct:+.1e} %"


def _g(x, fmt=".3g"):
    return "n/a" if x is None else format(x, fmt)


def _ms(st, key):
    return "n/a" if not st else f"{1e3 * st[key]:.3f}"


def summary_lines(rep) -> list[str]:
    """The report's summary, one line per finding (what `emtraj bench` prints)."""
    n = rep["problems"]
    pp = rep["per_planner"]
    b = rep["baselines"]
    th = rep["throughput"]
    gap = rep["referee_max_gap"]
    lines = [
        f"problems {n} (seeds {rep['seed']}..{rep['seed'] + n - 1}), both planners succeeded on "
        f"{rep['succeeded']} ({_pct(rep['success_rate'])}); regenerative ok {pp['regenerative']['ok']} (of "
        f"which {pp['regenerative']['fallback']} fallbacks to the double-S), dissipative ok "
        f"{pp['dissipative']['ok']} (of which {pp['dissipative']['fallback']} fallbacks to the regenerative "
        f"profile or the double-S); fallbacks are feasible, not optimal",
        f"failures {len(rep['failures'])} problems ({len(rep['failure_details'])} plans); out of supported "
        f"range (lambda tf > {MAX_LAMBDA_TF:g}) {len(rep['out_of_range'])} problems",
        f"worst boundary-condition error {_g(rep['max_bc_error'])}, worst limit overshoot "
        f"{_g(rep['max_limit_overshoot'])} (bar {TOL:g}; {len(rep['out_of_tolerance'])} plans over it)",
        (f"referee ({rep['referee']['problems']} problems): max gap regenerative {_gap(gap['regen'])}, "
         f"dissipative {_gap(gap['dissip'])}") if not rep["referee"].get("note") else
        f"referee skipped: {rep['referee']['note']}",
        f"vs trapezoid (tau_a {TAU_A:g}): regenerative beats it on {b['regenerative']['trapezoid']['beats']}/"
        f"{b['regenerative']['trapezoid']['compared']} (median saving "
        f"{_pct(b['regenerative']['trapezoid']['median_saving'])}), dissipative on "
        f"{b['dissipative']['trapezoid']['beats']}/{b['dissipative']['trapezoid']['compared']} "
        f"({_pct(b['dissipative']['trapezoid']['median_saving'])}); of the trapezoids within the limits "
        f"({b['regenerative']['trapezoid']['within_limits']}) the optimum beats "
        f"{b['regenerative']['trapezoid']['beats_within_limits']} (median saving "
        f"{_pct(b['regenerative']['trapezoid']['median_saving_within_limits'])}) and "
        f"{b['dissipative']['trapezoid']['beats_within_limits']} "
        f"({_pct(b['dissipative']['trapezoid']['median_saving_within_limits'])})",
        f"vs double-S: regenerative beats it on {b['regenerative']['double_s']['beats']}/"
        f"{b['regenerative']['double_s']['compared']} (median saving "
        f"{_pct(b['regenerative']['double_s']['median_saving'])}), dissipative on "
        f"{b['dissipative']['double_s']['beats']}/{b['dissipative']['double_s']['compared']} "
        f"({_pct(b['dissipative']['double_s']['median_saving'])}); above it: "
        f"{len(b['regenerative']['double_s']['worse'])} regenerative, {len(b['dissipative']['double_s']['worse'])} dissipative",
        *(f"engines: {line}" for line in _engine_lines(rep)),
        f"throughput {_g(th['plans_per_s_per_process'], '.1f')} plans/s per process, "
        f"{_g(th['plans_per_s_wall'], '.1f')} plans/s wall over {rep['run']['jobs']} processes "
        f"({th['plans']} plans in {th['wall_s']:.1f} s)",
    ]
    return lines


def markdown(rep) -> str:
    """The whole report as Markdown (bench.md)."""
    run = rep["run"]
    mach = run["machine"]
    L = ["# emtraj bench", ""]
    if run.get("command"):
        L += [f"Command: `{run['command']}`", ""]
    L += [f"Machine: {mach['cpu']}, {mach['cores']} cores, {mach['platform']}; Python {mach['python']}, "
          f"numpy {mach['numpy']}, scipy {mach['scipy']}, emtraj {mach['emtraj']}; {run['jobs']} worker "
          f"process(es), {run['wall_s']:.1f} s wall in all.", "",
          *([f"Source: commit {mach['commit']}"
             + (f", with uncommitted changes to {', '.join(mach['modified'])}" if mach.get("modified") else "")
             + ".", ""] if mach.get("commit") else []),
          f"Problems: `{run['ranges']['problem']}`, seeds {rep['seed']}..{rep['seed'] + rep['problems'] - 1}: "
          f"hobby motors to kW servos, hoists with gravity, F = 0, C = 0, both directions, each limit on "
          f"or off (at least one on), tf/t_min from {run['ranges']['tf_over_tmin'][0]:g} to "
          f"{run['ranges']['tf_over_tmin'][1]:g} (tf/t_min - 1 log-uniform). Each is planned both ways.", "",
          "## Summary", ""]
    L += [f"- {s}" for s in summary_lines(rep)]
    L += ["", "## Failures", ""]
    if rep["failure_details"]:
        L += ["| seed | planner | error |", "|---|---|---|"]
        L += [f"| {f['seed']} | {f['planner']} | {_md(f['error'])} |" for f in rep["failure_details"]]
    else:
        L.append("None.")
    L += ["", f"### Out of the supported range (lambda tf > {MAX_LAMBDA_TF:g}: a clear PlannerError)", ""]
    if rep["out_of_range_details"]:
        by = {}
        for f in rep["out_of_range_details"]:
            by.setdefault(f["seed"], f["lambda_tf"])
        L.append(", ".join(f"{s} ({lt:.3g})" for s, lt in sorted(by.items())))
    else:
        L.append("None.")
    for planner, title in (("dissipative", "Dissipative fallbacks (the regenerative profile or the double-S, "
                                           "the cheaper)"),
                           ("regenerative", "Regenerative fallbacks (the double-S)")):
        L += ["", f"### {title}: feasible, not optimal", ""]
        groups = {}
        for f in rep["fallback_details"]:
            if f["planner"] == planner:  # the dissipative ones by their reason, the regenerative by case
                reason = (f.get("reason") if planner == "dissipative" else None) or f["case"]
                groups.setdefault(reason, []).append(f["seed"])
        for reason, seeds in sorted(groups.items(), key=lambda kv: -len(kv[1])):
            L.append(f"- {len(seeds)}: {_md(reason)}: seeds {', '.join(map(str, seeds))}")
        if not groups:
            L.append("None.")
    L += ["", "### Over the tolerance (independent measure)", ""]
    if rep["out_of_tolerance"]:
        L += ["| seed | planner | BC error | limit overshoot |", "|---|---|---|---|"]
        L += [f"| {o['seed']} | {o['planner']} | {o['bc_error']:.3g} | {o['limit_overshoot']:.3g} |"
              for o in rep["out_of_tolerance"]]
    else:
        a, b = rep["max_bc_error_at"], rep["max_limit_overshoot_at"]
        L.append(f"None: worst BC error {rep['max_bc_error']:.3g} (seed {a['seed']}, {a['planner']}), worst "
                 f"overshoot {rep['max_limit_overshoot']:.3g} (seed {b['seed']}, {b['planner']}).")
    if rep["dissipative_above_regenerative_profile"]:
        L += ["", "Dissipative energy above the regenerative profile's (without regeneration): "
              + ", ".join(str(d["seed"]) for d in rep["dissipative_above_regenerative_profile"])]
    L += ["", "## Energy against the referee", ""]
    ref = rep["referee"]
    if ref["note"]:
        L.append(f"Referee skipped: {ref['note']}")
    elif ref["rows"]:
        L += ["Gap = (E_planner - E_referee)/|E_referee| (positive: the planner is dearer than the referee's "
              "feasible profile).", "",
              "| seed | regen planner J | referee J | gap | dissip planner J | referee J | gap | dissip case |",
              "|---|---|---|---|---|---|---|---|"]
        groups_by_seed = {r["seed"]: r["dissipative"].get("group", "") for r in rep.get("records", ())}
        for row in ref["rows"]:
            cells = [str(row["seed"])]
            for planner in PLANNERS:
                c = row[planner]
                if "referee_J" in c:
                    cells += [f"{c['planner_J']:.6g}", f"{c['referee_J']:.6g}", _gap(c["gap"])]
                else:
                    cells += ["", c["referee"], ""]
            cells.append(_md(groups_by_seed.get(row["seed"], "")))
            L.append("| " + " | ".join(cells) + " |")
        L += ["", f"Max gap: regenerative {_gap(ref['max_gap']['regenerative'])}, dissipative "
              f"{_gap(ref['max_gap']['dissipative'])}; min gap: regenerative "
              f"{_gap(ref['min_gap']['regenerative'])}, dissipative {_gap(ref['min_gap']['dissipative'])}."]
        if ref["failures"]:
            L.append("Referee failures: " + "; ".join(f"seed {f['seed']} {f['planner']}: {_md(f['error'])}"
                                                     for f in ref["failures"]))
    else:
        L.append("No refereed problems.")
    L += ["", "## Baselines", "",
          "Saving = (E_baseline - E_optimum)/|E_baseline|, with regeneration for the regenerative planner, "
          "without for the dissipative one. The trapezoid ignores the limits (its acceleration steps break any "
          "jerk limit, and close to t_min its peaks break the others), so it can be cheaper than the optimum; "
          "the double-S is feasible, so the optimum must never be dearer.", "",
          "| planner | baseline | compared | optimum cheaper | median saving | min saving | baseline failed |",
          "|---|---|---|---|---|---|---|"]
    for planner in PLANNERS:
        for bname, label in (("trapezoid", f"trapezoid (tau_a {TAU_A:g})"), ("double_s", "double-S")):
            c = rep["baselines"][planner][bname]
            L.append(f"| {planner} | {label} | {c['compared']} | {c['beats']} | {_pct(c['median_saving'])} | "
                     f"{_pct(c['min_saving'])} | {c['baseline_failed']} |")
    t = rep["baselines"]["regenerative"]["trapezoid"]
    t2 = rep["baselines"]["dissipative"]["trapezoid"]
    L.append(f"\nTrapezoids within every limit: {t['within_limits']}; the regenerative optimum is cheaper on "
             f"{t['beats_within_limits']} (median saving {_pct(t['median_saving_within_limits'])}), the "
             f"dissipative on {t2['beats_within_limits']} ({_pct(t2['median_saving_within_limits'])}).")
    for planner in PLANNERS:
        worse = rep["baselines"][planner]["double_s"]["worse"]
        if worse:
            L.append(f"\n{planner} above the feasible double-S: " + ", ".join(
                f"seed {w['seed']} ({_gap(w['saving'])})" for w in worse))
    L += ["", "## Latency", "", "Per planner case, ms (per call, in a worker process).", "",
          "| planner | case | n | median | mean | p99 | max |", "|---|---|---|---|---|---|---|"]
    for planner in PLANNERS:
        for g, st in rep["latency"][planner].items():
            L.append(f"| {planner} | {_md(g)} | {st['n']} | {_ms(st, 'median')} | {_ms(st, 'mean')} | "
                     f"{_ms(st, 'p99')} | {_ms(st, 'max')} |")
    L += ["", "Next to the paper's Table 2 (means, MATLAB on a Ryzen 4500U; ICLOCS2 in s) and the referee "
          "(CasADi + IPOPT direct transcription, N = 300, two passes; one time for all its problems):", "",
          "| planner | vlim active | n | ours median ms | mean | p99 | max | paper ms | ICLOCS2 s | "
          "paper speed-up |", "|---|---|---|---|---|---|---|---|---|---|"]
    for row in rep["table2"]:
        st = row["ours"]
        L.append(f"| {row['planner']} | {'yes' if row['vlim'] else 'no'} | {st['n'] if st else 0} | "
                 f"{_ms(st, 'median')} | {_ms(st, 'mean')} | {_ms(st, 'p99')} | {_ms(st, 'max')} | "
                 f"{1e3 * row['proposed_s']:g} | {row['iclocs2_s']:g} | "
                 f"{row['iclocs2_s'] / row['proposed_s']:.3g} |")
    if ref["rows"]:
        L += ["", "| referee | n | median s | mean s | p99 s | max s | speed-up of the planner (medians) |",
              "|---|---|---|---|---|---|---|"]
        for planner in PLANNERS:
            st = ref["time"][planner]
            if st:
                L.append(f"| {planner} | {st['n']} | {st['median']:.3f} | {st['mean']:.3f} | {st['p99']:.3f} | "
                         f"{st['max']:.3f} | {_g(ref['speedup_median'][planner], '.3g')} |")
    eng = rep["engines"]
    L += ["", "## Engines side by side", "",
          f"Plans on the C engine (firmware/plan through ctypes) and on the Python reference "
          f"(main engine of this run: {eng['main']}; the other engine on evenly spaced problems): the engine's own time (`solve_time_s`: emtraj_plan() alone, timed inside the C library, "
          f"or the Python planner) and the whole `plan()` call (with the conversion to a Trajectory), per "
          f"call in a worker process; the referee on its problems; the paper's Table 2 (means, MATLAB on a "
          f"Ryzen 4500U; its ICLOCS2 column beside the referee).", "",
          "| planner | vlim active | engine | n | engine median | p99 | max | plan() median | p99 | max | "
          "paper |", "|---|---|---|---|---|---|---|---|---|---|---|"]
    for row in eng["rows"]:
        e, c = row["engine_s"], row["call_s"]
        L.append(f"| {row['planner']} | {'yes' if row['vlim'] else 'no'} | {row['engine']} | {e['n']} | "
                 f"{_t(e['median'])} | {_t(e['p99'])} | {_t(e['max'])} | "
                 + (f"{_t(c['median'])} | {_t(c['p99'])} | {_t(c['max'])} | " if row["engine"] != "referee"
                    else "| | | ")
                 + f"{_t(row['paper_s'])} |")
    L += ["", "Ratios of medians over the same problems: Python / C on the problems planned on both engines, "
          "referee / C on the refereed ones.", "",
          "| planner | vlim active | problems on both | Python / C (engine) | Python / C (plan()) | refereed | "
          "referee / C | paper / C |", "|---|---|---|---|---|---|---|---|"]
    for r in eng["ratios"]:
        if r["paper_over_c"] is None:
            continue
        L.append(f"| {r['planner']} | {'yes' if r['vlim'] else 'no'} | {r['paired']} | {_x(r['python_over_c'])} | "
                 f"{_x(r['python_over_c_call'])} | {r['refereed']} | {_x(r['referee_over_c'])} | "
                 f"{_x(r['paper_over_c'])} |")
    th = rep["throughput"]
    L += ["", "## Throughput", "",
          f"{th['plans']} plans (every attempt, both planners) in {th['cpu_s']:.1f} s of planner time: "
          f"{_g(th['plans_per_s_per_process'], '.1f')} plans/s per process; {th['wall_s']:.1f} s wall over "
          f"{run['jobs']} processes (with the measurements and baselines): "
          f"{_g(th['plans_per_s_wall'], '.1f')} plans/s.", ""]
    return "\n".join(L)


def _md(s: str) -> str:
    return str(s).replace("|", "\\|").replace("\n", " ")


def public(rep) -> dict:
    """The report without the per-problem records (what --json prints)."""
    return {k: v for k, v in rep.items() if k != "records"}


def public_json(rep) -> str:
    """`public(rep)` as strict JSON (what --json prints)."""
    return _json_text(public(rep))


def _json_text(x) -> str:
    return json.dumps(_finite(x), indent=1, allow_nan=False, default=_json_default)


def write_report(rep, out_dir) -> list[str]:
    """DIR/bench.md and DIR/bench.json (the whole report, with the records), each written
    atomically; returns their paths."""
    out = Path(out_dir)
    md, js = out / REPORT_MD, out / REPORT_JSON
    text_json = _json_text(rep)
    text_md = markdown(rep)
    atomic_write_text(js, text_json + "\n")
    atomic_write_text(md, text_md)
    return [str(md), str(js)]


def _finite(x):
    """Non-finite floats become None, so that the JSON is strict."""
    if isinstance(x, dict):
        return {k: _finite(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_finite(v) for v in x]
    if isinstance(x, (float, np.floating)):
        return float(x) if math.isfinite(x) else None
    return x


def _json_default(x):
    if isinstance(x, (np.floating, np.integer)):
        return x.item()
    if isinstance(x, np.bool_):
        return bool(x)
    raise TypeError(f"not JSON serialisable: {type(x).__name__}")
