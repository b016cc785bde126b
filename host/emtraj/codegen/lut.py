"""The lookup table of `emtraj gen --mode lut`: sample times, the samples (position, velocity,
acceleration, feed-forward voltage), the Python reference of the C interpolation (the same sympy
expressions as the C, `emtraj.codegen.symbolic`), the a-priori bound of the interpolation error
(docs/codegen.md) and the size and period checks of a table."""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import EmtrajError
from ..motion.trajectory import Trajectory


@dataclass
class Lut:
    """A sampled trajectory: the table `emtraj gen --mode lut` writes."""

    period: float  # s
    t: np.ndarray  # s, sample times: i period, and tf last
    pos: np.ndarray  # rad
    vel: np.ndarray  # rad/s
    acc: np.ndarray  # rad/s^2
    volt: np.ndarray  # V, the feed-forward motor voltage
    duration: float  # s
    start: float  # rad, held before the move
    end: float  # rad, held after it
    hold_volt: float  # V, the holding voltage before and after the move

    @property
    def last_width(self) -> float:
        return float(self.t[-1] - self.t[-2])

    @property
    def n(self) -> int:
        return len(self.t)


def ff_coefficients(traj: Trajectory) -> dict:
    from .symbolic import ff_coefficients as ffc
    return ffc(traj.motor, traj.move.direction)


def hold_voltage(traj: Trajectory) -> float:
    from .symbolic import hold_voltage as hv
    return hv(traj.motor)


def lut_times(duration: float, period: float) -> np.ndarray:
    """i period for i = 0 .. floor(tf/period), then tf (replacing a last point within 1e-9 period)."""
    if not (period > 0.0 and math.isfinite(period)):
        raise EmtrajError(f"the LUT period must be a positive number of seconds, not {period}")
    n_full = int(math.floor(duration / period * (1.0 + 1e-12)))
    if n_full + 2 > 10_000_000:
        raise EmtrajError(f"a LUT period of {period:g} s gives more than 1e7 samples over {duration:g} s")
    t = np.arange(n_full + 1) * period
    if duration - t[-1] > 1e-9 * period:
        t = np.append(t, duration)
    else:
        t[-1] = duration
    if len(t) < 2:
        t = np.array([0.0, duration])
    return t


# The largest lookup table that `emtraj gen --mode lut` writes, in bytes, counted at
# LUT_SAMPLE_BYTES per sample: four doubles, the larger of the two builds of the same header
# (float takes half).  A Teensy 4.1 has 7936 KiB (8,126,464 B) of program flash, where
# EMTRAJ_TABLE_ATTR (firmware/core/emtraj_traj.h) puts the table; the firmware itself takes
# about 70 KB, and 4 MiB leaves more than 3.5 MiB to it.  That is 131,072 samples: 131 s at the
# 1 ms control period (the lab axis' 30.5 s excitation takes 977 KB).
LUT_SAMPLE_BYTES = 32  # B per sample: pos, vel, acc, volt in double
LUT_MAX_BYTES = 4 * 1024 * 1024  # B


def check_lut_size(duration: float, period: float) -> int:
    """The number of samples of the LUT, or EmtrajError when its table exceeds LUT_MAX_BYTES."""
    n = len(lut_times(duration, period))
    if n * LUT_SAMPLE_BYTES <= LUT_MAX_BYTES:
        return n
    n_max = LUT_MAX_BYTES // LUT_SAMPLE_BYTES
    shortest = duration / (n_max - 2)  # s: floor(tf / period) + 2 <= n_max samples
    digits = 10 ** (math.floor(math.log10(shortest)) - 2)
    shortest = math.ceil(shortest / digits * (1.0 + 1e-12)) * digits  # 3 digits, rounded up
    raise EmtrajError(
        f"the lookup table of this {duration:g} s move at a period of {period:g} s has {n:,} samples, "
        f"{n * LUT_SAMPLE_BYTES:,} B at {LUT_SAMPLE_BYTES} B each, more than the {LUT_MAX_BYTES:,} B "
        f"({n_max:,} samples) that a LUT may take in a Teensy 4.1's flash: use --mode coeffs, or "
        f"--lut-period {shortest:.3g} or longer")


def lut_samples(traj: Trajectory, period: float) -> Lut:
    t = lut_times(traj.duration, period)
    smp = traj.sample(t)
    ff = ff_coefficients(traj)
    volt = ff["ff_const"] + ff["ff_vel"] * smp.vel + smp.acc * ff["ff_acc"]
    per_move = getattr(traj, "feed_forward_voltage", None)  # a cycle (emtraj.rig.cycle): per move
    if per_move is not None:
        volt = per_move(t, smp.vel, smp.acc)
    return Lut(period, t, smp.pos, smp.vel, smp.acc, volt, traj.duration, traj.move.start,
               traj.move.end, hold_voltage(traj))


def lut_eval(lut: Lut, t):
    """Python reference of the C lut evaluator: (pos, vel, acc, jerk, volt) at t (vectorised)."""
    from .symbolic import lut_functions
    herm, lerp = lut_functions()
    t = np.atleast_1d(np.asarray(t, dtype=float))
    last = lut.n - 2
    u = t * (1.0 / lut.period)
    i = np.where(u >= last, last, np.where(u > 0, np.floor(np.where(np.isfinite(u), u, 0.0)), 0)).astype(int)
    i = np.clip(i, 0, last)
    w = np.where(i == last, lut.last_width, lut.period)
    th = (t - i * lut.period) / w
    p0, p1, v0, v1 = lut.pos[i], lut.pos[i + 1], lut.vel[i], lut.vel[i + 1]
    a0, a1, f0, f1 = lut.acc[i], lut.acc[i + 1], lut.volt[i], lut.volt[i + 1]
    with np.errstate(invalid="ignore", over="ignore"):  # t = +-inf: replaced below
        out = [herm(p0, p1 - p0, w * v0, w * v1, th), herm(v0, v1 - v0, w * a0, w * a1, th),
               lerp(a0, a1 - a0, th), (a1 - a0) / w, lerp(f0, f1 - f0, th)]
    out = [np.asarray(o, dtype=float) * np.ones_like(t) for o in out]
    before, after = ~(t >= 0.0), t > lut.duration  # NaN holds the start, like the C
    for o, b_val, a_val in zip(out, (lut.start, 0.0, 0.0, 0.0, lut.hold_volt),
                               (lut.end, 0.0, 0.0, 0.0, lut.hold_volt)):
        o[before] = b_val
        o[after] = a_val
    return tuple(out)


# Peano-kernel constants of the interpolants on a unit interval (docs/codegen.md):
# cubic Hermite: error <= w^4/384 max|f''''| + sum over jumps of c_n w^n |jump of f^(n)|;
# linear: error <= w^2/8 max|f''| + |jump of f| + w/4 |jump of f'|.
HERMITE_C4 = 1.0 / 384.0
HERMITE_CJ = {1: 4.0 / 27.0, 2: 0.016152, 3: 1.0 / 192.0}
LINEAR_C2 = 1.0 / 8.0
LINEAR_CJ = {0: 1.0, 1: 0.25}


def _arc_max(arc, which: str) -> float:
    h = 0.5 * arc.duration
    idx = {"vel": 1, "acc": 2, "jerk": 3}[which]
    return max(abs(arc.state(s)[idx]) for s in [-h, h] + arc.interior_extrema())


def lut_error_bound(traj: Trajectory, lut: Lut) -> dict:
    """A-priori bound of the interpolation error on each LUT interval: {q: array over intervals}.

    q in pos, vel, acc, volt.  The smooth part uses the largest k^2|a| and
    k^2|j| (and |j|) over the arcs that overlap the interval; every arc
    boundary b in (t_i, t_i+1] adds its derivative jumps (the samples take the
    right-hand values, so a jump at the right node counts, one at the left
    node does not).
    """
    t = lut.t
    n_int = len(t) - 1
    w = np.diff(t)
    k2a = np.zeros(n_int)
    k2j = np.zeros(n_int)
    jmax = np.zeros(n_int)
    for arc in traj.arcs:
        lo = max(0, int(np.searchsorted(t, arc.t0, side="right")) - 1)
        hi = min(n_int, int(np.searchsorted(t, arc.t1, side="left")))
        k2 = arc.k * arc.k
        sl = slice(lo, max(hi, lo + 1))
        ma, mj = _arc_max(arc, "acc"), _arc_max(arc, "jerk")
        k2a[sl] = np.maximum(k2a[sl], k2 * ma)
        k2j[sl] = np.maximum(k2j[sl], k2 * mj)
        jmax[sl] = np.maximum(jmax[sl], mj)
    b = {"pos": HERMITE_C4 * w**4 * k2a, "vel": HERMITE_C4 * w**4 * k2j,
         "acc": LINEAR_C2 * w**2 * k2a}
    lin_v = LINEAR_C2 * w**2 * jmax
    lin_a = b["acc"].copy()
    for left, right in zip(traj.arcs[:-1], traj.arcs[1:]):
        tb = right.t0
        i = int(np.searchsorted(t, tb, side="left")) - 1  # t_i < tb <= t_i+1
        if not 0 <= i < n_int:
            continue
        _, vl, al, jl = left.end_state()
        _, vr, ar, jr = right.start_state()
        dv, da, dj = abs(vr - vl), abs(ar - al), abs(jr - jl)
        dk2a = abs(right.k**2 * ar - left.k**2 * al)
        wi = w[i]
        b["pos"][i] += HERMITE_CJ[1] * wi * dv + HERMITE_CJ[2] * wi**2 * da + HERMITE_CJ[3] * wi**3 * dj
        b["vel"][i] += HERMITE_CJ[1] * wi * da + HERMITE_CJ[2] * wi**2 * dj + HERMITE_CJ[3] * wi**3 * dk2a
        b["acc"][i] += LINEAR_CJ[0] * da + LINEAR_CJ[1] * wi * dj
        lin_a[i] += LINEAR_CJ[0] * da + LINEAR_CJ[1] * wi * dj
        lin_v[i] += LINEAR_CJ[0] * dv + LINEAR_CJ[1] * wi * da
    ff = ff_coefficients(traj)
    b["volt"] = abs(ff["ff_vel"]) * lin_v + abs(ff["ff_acc"]) * lin_a
    return b


# A lookup table coarser than the control period must still cut the move into this many intervals
# (a 0.3 s move at a 5 s period would otherwise be a 2-sample table: a straight line).
MIN_LUT_INTERVALS = 8


def check_lut_period(duration: float, period: float, control_period: float) -> None:
    """EmtrajError when a LUT period longer than the control period leaves fewer than
    MIN_LUT_INTERVALS intervals over the move."""
    if period > control_period and duration / period < MIN_LUT_INTERVALS:
        raise EmtrajError(f"a LUT period of {period:g} s gives {len(lut_times(duration, period))} samples over "
                          f"this {duration:g} s move: use --lut-period {duration / MIN_LUT_INTERVALS:.3g} or "
                          f"shorter (at least {MIN_LUT_INTERVALS} intervals), or --mode coeffs")
