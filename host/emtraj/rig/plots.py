"""The plots of the rig (the [plots] extra: matplotlib, on the Agg backend).

`write_plot`: one simulated run's log (`emtraj sim`: position, tracking error, velocity,
voltage, current and power against t).  `write_demo_figures`: the demo's Fig. 9 (the five
tests' velocity, acceleration and planned power) and Figs. 10-14 (one per test, its log beside
the planned power).  Without matplotlib nothing is drawn and the callers say why
(PLOTS_UNAVAILABLE).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from ..fileio import atomic_save_figure
from .logfile import read_log

# Why a plot is skipped without the [plots] extra (write_plot, and emtraj.rig.demo's figures).
PLOTS_UNAVAILABLE = "matplotlib is not installed (pip install 'emtraj[plots]')"
DEMO_COLORS = {1: "tab:blue", 2: "tab:cyan", 3: "tab:red", 4: "tab:orange", 5: "k"}  # the demo's tests 1-5


def _pyplot():
    """matplotlib.pyplot on the Agg backend (files only), or None without matplotlib."""
    # imported here: matplotlib is an optional extra, and slow to import
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        return None
    return plt


def write_plot(log_path, png_path, title: str) -> str | None:
    """Position, tracking error, velocity, voltage, current and power against t; None, or why it was
    skipped.  The tracking error has a panel of its own (on a twin axis it would cover the position)."""
    plt = _pyplot()
    if plt is None:
        return PLOTS_UNAVAILABLE
    d = read_log(log_path)
    t = d["t"]
    fig, (ax_pos, ax_err, *axes) = plt.subplots(
        6, 1, figsize=(8, 11), sharex=True, gridspec_kw={"height_ratios": [1.0, 0.6, 1.0, 1.0, 1.0, 1.0]})
    ax_pos.plot(t, d["ref_pos"], "k--", lw=1, label="reference")
    ax_pos.plot(t, d["pos"], lw=1, label="encoder")
    ax_pos.set_ylabel("position, rad")
    ax_pos.legend(loc="upper left", fontsize=8)
    ax_err.plot(t, 1e3 * (d["ref_pos"] - d["pos"]), color="tab:red", lw=0.6)
    ax_err.axhline(0.0, color="k", lw=0.5)
    ax_err.set_ylabel("tracking error, mrad")
    axes = [ax_pos, *axes]  # axes[1:]: velocity, voltage, current, power, as before
    axes[1].plot(t, d["ref_vel"], "k--", lw=1, label="reference")
    axes[1].plot(t, d["vel_true"] if "vel_true" in d else d["vel"], lw=1, label="plant")
    axes[1].set_ylabel("velocity, rad/s")
    axes[1].legend(loc="upper left", fontsize=8)
    axes[2].plot(t, d["voltage"], lw=0.6)
    axes[2].set_ylabel("voltage, V")
    axes[3].plot(t, 1e3 * d["current"], lw=0.6)
    axes[3].set_ylabel("current, mA")
    axes[4].plot(t, 1e3 * d["power"], lw=0.6)
    axes[4].axhline(0.0, color="k", lw=0.5)
    axes[4].set_ylabel("power, mW")
    axes[4].set_xlabel("t, s")
    ax_pos.set_title(title)
    fig.tight_layout()
    try:
        atomic_save_figure(fig, png_path)
    finally:
        plt.close(fig)
    return None


def write_demo_figures(out: Path, tests, trajs: dict, reports: dict, rows: list[dict],
                       dpi: int = 100) -> dict | None:
    """The demo's fig9.png (the five profiles) and test<k>.png (Figs. 10-14) of `tests` (rig.demo.TESTS):
    name -> path; None when matplotlib is missing (run_demo then says so, naming the extra)."""
    plt = _pyplot()
    if plt is None:
        return None
    files = {}
    by = {r["test"]: r for r in rows}
    fig = overview_figure(plt, tests, trajs, by)
    try:
        atomic_save_figure(fig, out / "fig9.png", dpi)
    finally:
        plt.close(fig)
    files["fig9"] = str(out / "fig9.png")
    for t in tests:
        log = reports[t.number]["files"].get("log")
        if not log:
            continue
        fig = test_figure(plt, t, trajs[t.number], read_log(log), by[t.number])
        try:
            atomic_save_figure(fig, out / f"{t.tag}.png", dpi)
        finally:
            plt.close(fig)
        files[t.tag] = str(out / f"{t.tag}.png")
    return files


def overview_figure(plt, tests, trajs: dict, rows: dict, width: float = 8.0):
    """Fig. 9: velocity, acceleration and planned power of the five tests."""
    fig, axes = plt.subplots(3, 1, figsize=(width, 0.9 * width), sharex=True)
    for t in tests:
        tr = trajs[t.number]
        tt = np.linspace(0.0, tr.duration, 1200)
        s = tr.sample(tt)
        r = rows[t.number]
        ls = "--" if t.vlim is False else "-"
        lab = f"{t.number} {t.kind}" + ("" if t.kind == "trap" else (" v_lim" if t.vlim else "")) + \
            f": E {r['E_mJ']:.2f}, Ê {r['Ehat_mJ']:.2f} mJ"
        axes[0].plot(tt, s.vel, ls, color=DEMO_COLORS[t.number], lw=1.2, label=lab)
        axes[1].plot(tt, s.acc, ls, color=DEMO_COLORS[t.number], lw=1.0)
        axes[2].plot(tt, 1e3 * tr.power(tt), ls, color=DEMO_COLORS[t.number], lw=1.0)
    axes[0].axhline(130.0, color="0.6", lw=0.6, ls=":")
    axes[0].set_ylabel("velocity, rad/s")
    axes[1].set_ylabel("acceleration, rad/s²")
    axes[2].set_ylabel("planned power, mW")
    axes[2].axhline(0.0, color="k", lw=0.5)
    axes[2].set_xlabel("t, s")
    axes[0].legend(loc="lower center", fontsize=7, ncol=2)
    axes[0].set_title("The five tests of Table 4 (identified model; measured means in the legend)")
    fig.tight_layout()
    return fig


def test_figure(plt, test, traj, d: dict, row: dict):
    """Figs. 10-14 for one test: position, its tracking error (in a panel of its own, so that it
    hides nothing), velocity, voltage and current, power."""
    t = d["t"]
    c = DEMO_COLORS[test.number]
    fig, (ax_pos, ax_err, ax_vel, ax_v, ax_p) = plt.subplots(
        5, 1, figsize=(8, 10), sharex=True, gridspec_kw={"height_ratios": [1.0, 0.6, 1.0, 1.0, 1.0]})
    ax_pos.plot(t, d["ref_pos"], "k--", lw=1, label="reference")
    ax_pos.plot(t, d["pos"], color=c, lw=0.9, label="encoder")
    ax_pos.set_ylabel("position, rad")
    ax_pos.legend(loc="upper left", fontsize=8)
    ax_err.plot(t, 1e3 * (d["ref_pos"] - d["pos"]), color="tab:gray", lw=0.4)
    ax_err.axhline(0.0, color="k", lw=0.5)
    ax_err.set_ylabel("tracking error, mrad")
    ax_vel.plot(t, d["ref_vel"], "k--", lw=1, label="reference")
    ax_vel.plot(t, d["vel_true"] if "vel_true" in d else d["vel"], color=c, lw=0.9, label="plant")
    ax_vel.set_ylabel("velocity, rad/s")
    ax_vel.legend(loc="lower center", fontsize=8)
    ax_v.plot(t, d["voltage"], lw=0.5, color="tab:green")
    ax_v.set_ylabel("voltage, V", color="tab:green")
    ax_i = ax_v.twinx()
    ax_i.plot(t, 1e3 * d["current"], lw=0.4, color="tab:purple", alpha=0.8)
    ax_i.set_ylabel("current, mA", color="tab:purple")
    ax_p.plot(t, 1e3 * d["power"], lw=0.4, color="0.55", label="measured v i (run 0)")
    tt = np.clip(t, 0.0, traj.duration)
    p_plan = np.where(t <= traj.duration, traj.power(tt), np.nan)
    ax_p.plot(t, 1e3 * p_plan, color=c, lw=1.2, label="planned (identified model)")
    ax_p.axhline(0.0, color="k", lw=0.5)
    ax_p.set_ylabel("power, mW")
    ax_p.set_xlabel("t, s")
    ax_p.legend(loc="upper right", fontsize=8)
    ax_pos.set_title(f"{test.label}: E {row['E_mJ']:.2f} mJ ({row['err_E_pct']:+.2f} %), "
                     f"Ê {row['Ehat_mJ']:.2f} mJ ({row['err_Ehat_pct']:+.2f} %)", fontsize=10)
    fig.tight_layout()
    return fig
