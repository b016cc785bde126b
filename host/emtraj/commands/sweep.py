"""`emtraj sweep AXIS.toml`: energy against duration, from t_min to an upper bound.

For the optimal profile of each accounting (the regenerative optimum with E, the
dissipative optimum with E-hat) and for the double-S and the trapezoid (both energies):
a table on stdout, `DIR/sweep.csv` and `DIR/sweep.png` (t_min, the cheapest duration of
each curve and the axis file's own duration marked).  A point where a profile breaks a
limit, or cannot be planned, is kept and marked (emtraj.planners.duration).
"""
from __future__ import annotations

import io
import json
import math
import os
import sys
from pathlib import Path

from ..errors import ConfigError, EmtrajError
from ..fileio import atomic_save_figure, atomic_write_text
from ..planners.axisfile import load_axis
from ..planners.duration import BASELINES, DEFAULT_POINTS, OPTIMAL_CURVES, sweep
from . import add_engine_choice

# Sweeps with more durations than this show a progress bar (bench's: tqdm on a TTY).
PROGRESS_MIN_POINTS = 20
CURVE_IDS = {"optimal regenerative": "optimal_regen", "optimal dissipative": "optimal_dissip",
             "double-s": "double_s", "trapezoid": "trapezoid"}


def register(sub):
    p = sub.add_parser("sweep", help="energy against duration, from t_min to an upper bound",
                       description="Plan the optimum (both accountings), the double-S and the trapezoid "
                                   "at N durations from t_min up; print a table, write CSV and a plot.")
    p.add_argument("axis", help="axis file (TOML)")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--to", type=float, default=None, metavar="SECONDS",
                   help="upper bound of the duration, s (default: [move] max_duration, else 10 t_min)")
    g.add_argument("--factor", type=float, default=None, metavar="K", help="upper bound = K t_min")
    p.add_argument("--points", type=int, default=DEFAULT_POINTS, help=f"durations (default {DEFAULT_POINTS})")
    p.add_argument("--out", metavar="DIR", default="out",
                   help="where sweep.csv and sweep.png go (default: out)")
    p.add_argument("--no-plot", dest="plot", action="store_false", help="do not draw the plot")
    p.add_argument("--json", action="store_true", help="print one JSON object instead of the table")
    p.add_argument("--quiet", action="store_true", help="no progress bar on stderr")
    add_engine_choice(p)
    p.set_defaults(func=run)


def run(args) -> int:
    if args.out is not None and os.path.exists(args.out) and not os.path.isdir(args.out):
        raise ConfigError(f"--out {args.out} is a file, not a folder")
    if args.to is not None and not (math.isfinite(args.to) and args.to > 0.0):
        raise ConfigError(f"--to must be a positive number of seconds, not {args.to}")
    if args.factor is not None and not (math.isfinite(args.factor) and args.factor > 1.0):
        raise ConfigError(f"--factor must be a number above 1, not {args.factor}")
    axis = load_axis(args.axis)
    upper = args.to if args.to is not None else (None if args.factor is not None
                                                 else axis.sections["move"]["max_duration"])
    from ..progress import Progress
    prog = Progress(args.points, "sweep", args.quiet or args.points < PROGRESS_MIN_POINTS,
                    command="sweep", unit="duration")
    try:
        sw = sweep(axis.motor, axis.limits, axis.move.start, axis.move.end, upper, args.factor, args.points,
                   args.engine, axis.tau_a, axis.move.duration, prog.update)
    finally:
        prog.close()
    out = Path(args.out)
    files = {}
    try:
        csv_path = out / "sweep.csv"
        atomic_write_text(csv_path, sweep_csv(sw))
        files["csv"] = str(csv_path)
        if args.plot:
            png = out / "sweep.png"
            title = f"{axis.path.name if axis.path else 'axis'}: {axis.move.start:g} -> {axis.move.end:g} rad"
            note = write_sweep_plot(sw, png, title)
            if note is None:
                files["plot"] = str(png)
            else:
                print(f"emtraj sweep: plot skipped: {note}", file=sys.stderr)
    except OSError as exc:
        raise EmtrajError(f"cannot write to {out}: {exc.strerror or exc}") from None
    if args.json:
        print(json.dumps(sweep_json(sw, files), indent=2))
    else:
        print(sweep_table(sw, axis))
        if files:
            print("wrote      " + ", ".join(files.values()))
    return 0


# -- reports -----------------------------------------------------------------------------------
def _cell(p, regenerative: bool) -> str:
    if not p.planned:
        return f"{'failed':>9} "
    return f"{1e3 * p.energy(regenerative):9.4f}{'*' if not p.ok else ' '}"


def sweep_table(sw, axis) -> str:
    lines = [f"{axis.path}: energy against duration, {len(sw.durations)} durations from t_min "
             f"{sw.tmin:.6g} s to {sw.upper:.6g} s (energies in mJ; E = integral of P, "
             f"Ê = integral of max(P, 0))",
             f"{'T, s':>10}  {'opt E':>10} {'opt Ê':>10}  {'dS E':>10} {'dS Ê':>10}  "
             f"{'trap E':>10} {'trap Ê':>10}"]
    for i, t in enumerate(sw.durations):
        row = [f"{t:10.5g} ", _cell(sw.curves["optimal regenerative"][i], True),
               _cell(sw.curves["optimal dissipative"][i], False), " ",
               _cell(sw.curves["double-s"][i], True), _cell(sw.curves["double-s"][i], False), " ",
               _cell(sw.curves["trapezoid"][i], True), _cell(sw.curves["trapezoid"][i], False)]
        lines.append(" ".join(row).rstrip())
    for mark, what, test in (("*", "breaks a limit", lambda p: p.planned and not p.ok),
                             ("failed", "could not be planned", lambda p: not p.planned)):
        why = sorted({p.status.split(": ", 1)[-1] for c in sw.curves.values() for p in c if test(p)})
        if why:
            lines.append(f"{mark}: {what}: " + "; ".join(w[:100] for w in why[:4])
                         + ("; ..." if len(why) > 4 else ""))
    lines.append("cheapest:")
    for name, _, regen in OPTIMAL_CURVES:
        ch = sw.least.get(name)
        acc = "E" if regen else "Ê"
        if isinstance(ch, str) or ch is None:
            lines.append(f"  {name:<22} {acc}: n/a ({ch})")
            continue
        bound = f", at {ch.at_bound}" if ch.at_bound else ""
        shape = "" if ch.unimodal else " (not unimodal: best scanned bracket refined)"
        lines.append(f"  {name:<22} {acc}: {ch.duration:.6g} s, {1e3 * ch.energy:.4f} mJ{bound}{shape}")
    for b in BASELINES:
        for regen in (True, False):
            best = sw.cheapest(b, regen)
            acc = "E" if regen else "Ê"
            text = ("none within the limits" if best is None
                    else f"{best[0]:.6g} s, {1e3 * best[1]:.4f} mJ (scanned)")
            lines.append(f"  {b:<22} {acc}: {text}")
    if sw.axis_duration is not None:
        lines.append(f"the axis file's duration: {sw.axis_duration:.6g} s")
    return "\n".join(lines)


def sweep_csv(sw) -> str:
    """duration_s, then <curve>_E_J, <curve>_Ehat_J, <curve>_status for each curve (empty energy:
    not planned)."""
    buf = io.StringIO()
    cols = ["duration_s"]
    for name in sw.curves:
        cid = CURVE_IDS[name]
        cols += [f"{cid}_E_J", f"{cid}_Ehat_J", f"{cid}_status"]
    buf.write(",".join(cols) + "\n")
    for i, t in enumerate(sw.durations):
        row = [repr(float(t))]
        for name in sw.curves:
            p = sw.curves[name][i]
            for e in (p.energy_regen, p.energy_no_regen):
                row.append(repr(float(e)) if math.isfinite(e) else "")
            row.append('"' + p.status.replace('"', "'") + '"')
        buf.write(",".join(row) + "\n")
    return buf.getvalue()


def _finite(x):
    return x if math.isfinite(x) else None


def sweep_json(sw, files) -> dict:
    return {
        "tmin_s": sw.tmin, "upper_s": sw.upper, "axis_duration_s": sw.axis_duration,
        "durations_s": [float(t) for t in sw.durations],
        "curves": {CURVE_IDS[n]: [{"status": p.status, "energy_regen_J": _finite(p.energy_regen),
                                   "energy_no_regen_J": _finite(p.energy_no_regen)} for p in c]
                   for n, c in sw.curves.items()},
        "least_energy": {CURVE_IDS[n]: (ch.as_dict() if not isinstance(ch, str) else {"error": ch})
                         for n, ch in sw.least.items()},
        "cheapest_scanned": {CURVE_IDS[b]: {acc: (None if sw.cheapest(b, regen) is None else
                                                  {"duration_s": sw.cheapest(b, regen)[0],
                                                   "energy_J": sw.cheapest(b, regen)[1]})
                                            for acc, regen in (("regen", True), ("no_regen", False))}
                             for b in BASELINES},
        "files": files,
    }


def write_sweep_plot(sw, png_path, title: str) -> str | None:
    """Two panels (E, Ê) of energy against duration; None, or why the plot was skipped."""
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        import matplotlib.ticker
    except ImportError:
        return "matplotlib is not installed (pip install 'emtraj[plots]')"
    import numpy as np
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.4), sharex=True)
    styles = {"optimal regenerative": "tab:green", "optimal dissipative": "tab:green",
              "double-s": "tab:blue", "trapezoid": "tab:orange"}
    t = sw.durations
    for ax, regen, label in ((axes[0], True, "E = ∫P dt (regenerative drive)"),
                             (axes[1], False, "Ê = ∫max(P, 0) dt (brake resistor)")):
        names = [n for n, _, r in OPTIMAL_CURVES if r == regen] + list(BASELINES)
        lo = math.inf
        for name in names:
            pts = sw.curves[name]
            e = 1e3 * sw.series(name, regen)
            ok = np.array([p.ok for p in pts])
            if ok.any():
                ax.plot(t, np.where(ok, e, np.nan), color=styles[name], lw=1.4,
                        label="optimal" if name.startswith("optimal") else name)
            bad = ~ok & np.isfinite(e)
            if bad.any():
                ax.plot(t, np.where(bad, e, np.nan), ":x", color=styles[name], lw=0.8, ms=5,
                        label=f"{name}: breaks a limit")
            failed = np.array([not p.planned for p in pts])
            if failed.any():
                ax.plot(t[failed], np.full(failed.sum(), np.nanmin(e) if np.isfinite(e).any() else 0.0), "|",
                        color="tab:red", ms=12, label=f"{name}: not planned")
            if np.isfinite(e[ok]).any():
                lo = min(lo, float(np.nanmin(e[ok])))
            if name in sw.least and not isinstance(sw.least[name], str):
                ch = sw.least[name]
                ax.plot([ch.duration], [1e3 * ch.energy], "o", color=styles[name], ms=7,
                        label=f"cheapest optimal {ch.duration:.4g} s, {1e3 * ch.energy:.3f} mJ")
            elif name in BASELINES and sw.cheapest(name, regen) is not None:
                tb, eb = sw.cheapest(name, regen)
                ax.plot([tb], [1e3 * eb], "s", color=styles[name], ms=5, mfc="none",
                        label=f"cheapest {name} {tb:.3g} s")
        ax.axvline(sw.tmin, color="k", lw=0.8, ls=":", label=f"t_min {sw.tmin:.3g} s")
        if sw.axis_duration is not None:
            ax.axvline(sw.axis_duration, color="tab:purple", lw=0.8, ls="--",
                       label=f"axis file {sw.axis_duration:.3g} s")
        ax.set_xscale("log")
        ax.xaxis.set_major_formatter(matplotlib.ticker.ScalarFormatter())
        ax.xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
        ax.set_xticks([x for x in (1, 2, 3, 5, 10, 20, 30, 50, 100, 200, 500, 1000)
                       if sw.durations[0] * 0.9 <= x <= sw.upper * 1.1] or [sw.durations[0], sw.upper])
        ax.set_xlabel("duration T, s")
        ax.set_ylabel("energy, mJ")
        ax.set_title(label, fontsize=10)
        if math.isfinite(lo):
            top = max(1e3 * float(np.nanmax(sw.series(n, regen))) for n in names)
            ax.set_ylim(lo - 0.05 * (top - lo), top + 0.05 * (top - lo))
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7, loc="upper right")
    fig.suptitle(title, fontsize=11)
    fig.tight_layout()
    try:
        atomic_save_figure(fig, png_path)
    finally:
        plt.close(fig)
    return None
