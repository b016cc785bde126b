"""What a planned move asks of the drive: peak motor voltage, current and electrical power,
against what the drive gives ([drive] gain, reference_limit, supply_voltage, current_limit).

The motor voltage the firmware can command is the smaller of two limits: the drive amplifies
its reference (gain, V/V) and the reference is clamped at +-reference_limit, and the output
stage cannot exceed the bus (supply_voltage).  The current limit (optional) is the drive's peak
current.  The move's needs come from the planner's model (La neglected, Eq. 1-3):
v_a = Ra i + kt w, i = (I a + F w + C)/kt, P = v_a i.  The feedback of the position loop
needs a little more on top; `plan` prints the headroom so that the user sees how much is left.

A plan that needs more than the drive gives is refused by `gen`, `sim` and `flash`
(DriveLimitError, one line: the peak, the limit, what to change); `plan` prints the same line as
a warning; `--allow-saturation` lets a user go ahead on purpose.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import DriveLimitError
from .trajectory import Trajectory

# Samples per arc at which v_a, i and P are evaluated before each peak is refined (`_refine`).
SAMPLES_PER_ARC = 257
ALLOW_FLAG = "--allow-saturation"


@dataclass(frozen=True)
class DriveLimits:
    voltage_V: float  # V, the largest motor voltage the drive can command
    voltage_reason: str  # which keys set it (for messages)
    current_A: float  # A, the drive's peak current; inf when [drive] current_limit is unset


@dataclass(frozen=True)
class ElectricalPeaks:
    voltage_V: float  # V, peak |v_a|
    current_A: float  # A, peak |i_a|
    power_W: float  # W, peak electrical power drawn, max P
    regen_power_W: float  # W, peak power returned (max -P, 0 when P >= 0 throughout)


def drive_limits(axis) -> DriveLimits:
    d = axis.section("drive")
    through_ref = d["gain"] * d["reference_limit"]
    supply = d["supply_voltage"]
    if through_ref < supply:
        reason = (f"[drive] gain {d['gain']:g} x reference_limit {d['reference_limit']:g} V = "
                  f"{through_ref:.4g} V, below supply_voltage {supply:g} V")
    else:
        reason = f"[drive] supply_voltage {supply:g} V"
    current = d.get("current_limit")
    return DriveLimits(min(through_ref, supply), reason, math.inf if current is None else current)


def _quantities(m, d: float, arc, s):
    """|v_a|, |i_a|, P and -P at the arc's local times s (move-frame motor m, direction d)."""
    _, vel, acc, _ = arc.state_v(np.atleast_1d(np.asarray(s, dtype=float)))
    vel, acc = d * np.asarray(vel), d * np.asarray(acc)
    cur = m.current(vel, acc)
    volt = m.resistance * cur + m.torque_constant * vel
    return np.abs(volt), np.abs(cur), volt * cur, -volt * cur


def electrical_peaks(traj: Trajectory) -> ElectricalPeaks:
    """Peaks of |v_a|, |i_a|, P and -P over the move, from the planner's model.

    Every arc is sampled SAMPLES_PER_ARC times (ends included).  A peak can be narrower than the
    sample spacing: a stiff optimal arc (large lambda) has boundary layers at its ends, where the
    power peaks within a fraction of a sample step.  So on EVERY arc, not only the one whose
    sample is best, each quantity is refined around its best sample and in the first and last
    sample steps (`_refine`), and the peak is the largest of all of them."""
    m = traj.motor.in_move_frame(traj.move.direction)
    d = float(traj.move.direction)
    if not traj.arcs:  # a zero-length move: the hold
        cur = m.current(0.0, 0.0)
        return ElectricalPeaks(abs(m.resistance * cur), abs(cur), m.resistance * cur * cur, 0.0)
    peaks = [-math.inf] * 4
    n = SAMPLES_PER_ARC
    for arc in traj.arcs:
        h = 0.5 * arc.duration
        s = np.linspace(-h, h, n)
        values = _quantities(m, d, arc, s)
        for q in range(4):
            i = int(np.argmax(values[q]))
            peaks[q] = max(peaks[q], float(values[q][i]))
            for k in sorted({max(i - 1, 0), 0, n - 2}):  # the best sample's neighbours, the ends
                peaks[q] = max(peaks[q], _refine(m, d, arc, q, float(s[k]), float(s[min(k + 2, n - 1)])))
    return ElectricalPeaks(peaks[0], peaks[1], peaks[2], max(peaks[3], 0.0))


# Points per zoom and zooms of `_refine`: each zoom narrows the bracket by (ZOOM_POINTS - 1)/2,
# so the peak's place is found to (2/64)^3 of the bracket, its value to rounding.
ZOOM_POINTS = 65
ZOOMS = 4


def _refine(m, d: float, arc, q: int, lo: float, hi: float) -> float:
    """The largest value of quantity q on [lo, hi] (arc-local times): a grid, zoomed ZOOMS times
    onto its best point's neighbours (vectorised; the quantities are smooth within an arc)."""
    best = -math.inf
    for _ in range(ZOOMS):
        if not hi > lo:
            break
        x = np.linspace(lo, hi, ZOOM_POINTS)
        v = _quantities(m, d, arc, x)[q]
        i = int(np.argmax(v))
        best = max(best, float(v[i]))
        lo, hi = float(x[max(i - 1, 0)]), float(x[min(i + 1, ZOOM_POINTS - 1)])
    return best


# The [drive] keys that set what the drive gives, in the order `plan` names them.
LIMIT_KEYS = ("supply_voltage", "gain", "reference_limit")


def defaulted_keys(axis) -> list[str]:
    """The drive-limit keys the axis file leaves to their defaults (the lab rig's)."""
    return [k for k in LIMIT_KEYS if k in axis.defaulted("drive")]


def headroom(limits: DriveLimits, peaks: ElectricalPeaks) -> dict:
    """The drive's margin over the move's needs: V and A (negative when exceeded), and %."""
    out = {"voltage_V": limits.voltage_V - peaks.voltage_V,
           "voltage_percent": 100.0 * (1.0 - peaks.voltage_V / limits.voltage_V)}
    if math.isfinite(limits.current_A):
        out["current_A"] = limits.current_A - peaks.current_A
        out["current_percent"] = 100.0 * (1.0 - peaks.current_A / limits.current_A)
    else:
        out["current_A"] = out["current_percent"] = None
    return out


def violations(axis, traj: Trajectory, peaks: ElectricalPeaks | None = None) -> list[str]:
    """One sentence per drive limit the move breaks: the peak, the limit and what to change."""
    lim, pk = drive_limits(axis), peaks or electrical_peaks(traj)
    out = []
    if pk.voltage_V > lim.voltage_V:
        d = axis.section("drive")
        need = pk.voltage_V
        out.append(f"the move needs a peak motor voltage of {need:.4g} V, more than the {lim.voltage_V:.4g} V "
                   f"the drive gives ({lim.voltage_reason}): raise [drive] supply_voltage and gain x "
                   f"reference_limit to at least {need:.4g} V (gain {need / d['reference_limit']:.3g} at "
                   f"{d['reference_limit']:g} V), or lengthen [move] duration or lower the [limits]")
    if pk.current_A > lim.current_A:
        out.append(f"the move needs a peak current of {pk.current_A:.4g} A, more than the drive's "
                   f"[drive] current_limit {lim.current_A:.4g} A: use a drive with at least "
                   f"{pk.current_A:.4g} A, or lengthen [move] duration or lower [limits] acceleration")
    return out


def report(axis, traj: Trajectory) -> dict:
    """The JSON facts: the peaks, the drive's limits, the headroom and any violation."""
    lim, pk = drive_limits(axis), electrical_peaks(traj)
    errs = violations(axis, traj, pk)
    return {"defaults": defaulted_keys(axis), "peak_voltage_V": pk.voltage_V, "peak_current_A": pk.current_A,
            "peak_power_W": pk.power_W,
            "peak_regen_power_W": pk.regen_power_W, "voltage_limit_V": lim.voltage_V,
            "current_limit_A": lim.current_A if math.isfinite(lim.current_A) else None,
            "headroom": headroom(lim, pk), "within_limits": not errs, "violations": errs}


def require_within_drive(axis, traj: Trajectory, allow: bool) -> list[str]:
    """DriveLimitError when the move needs more than the drive gives, unless `allow`; returns the
    violations (the caller prints them as a warning when allowed)."""
    errs = violations(axis, traj)
    if errs and not allow:
        raise DriveLimitError("; ".join(errs) + f" (or pass {ALLOW_FLAG} to go ahead saturated)")
    return errs


def add_allow_saturation(parser) -> None:
    """--allow-saturation into args.allow_saturation, shared by gen, sim and flash."""
    parser.add_argument(ALLOW_FLAG, action="store_true",
                        help="go ahead when the move needs more voltage or current than [drive] gives "
                             "(refused otherwise)")
