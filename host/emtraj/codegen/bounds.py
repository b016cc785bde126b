"""The derived float32 error bounds of the generated evaluators (docs/codegen.md): the coefficient
evaluator against the exact arcs, the lookup table's float build against its double reference,
and the scales the errors are measured against."""
from __future__ import annotations

import numpy as np

from ..motion.arcs import basis_v
from ..motion.trajectory import Trajectory
from .lut import Lut, ff_coefficients, lut_eval


U32 = 2.0 ** -24  # unit roundoff of float32
LIBM_ULP_U = 4.0  # sinhf/coshf within 2 ulp = 4 u (relative)


def float32_error_bound(traj: Trajectory, t) -> dict:
    """Derived first-order bound of |C float - exact| at float32 times t in [0, tf].

    Returns {pos, vel, acc, jerk, volt: arrays}.  The model (docs/codegen.md):
    every stored coefficient and every operation rounds with relative error
    <= u = 2^-24, sinhf/coshf are within 4u, the sh3 series (Horner, positive
    terms, 8 steps) within 17u, the direct sh3 within 4u kappa + 4u where
    kappa = sinh|x|/(sinh|x| - |x|) is its cancellation factor (<= 6.7 for
    |x| >= 1); x = k s carries 2u, which moves each basis function by at
    most 2u|x| relative.  The local time s = t - tmid carries
    u(|tmid| + |s|), which moves each output by that times its derivative.
    A sum of n terms adds (n - 1) u times the sum of their magnitudes.
    Times within a few ulp of an arc boundary are excluded by the caller
    (the float arc selection may pick the neighbour there).
    """
    u, L = U32, LIBM_ULP_U
    t = np.atleast_1d(np.asarray(t, dtype=float))
    starts = np.array([a.t0 for a in traj.arcs])
    idx = np.clip(np.searchsorted(starts, t, side="right") - 1, 0, len(traj.arcs) - 1)
    out = {q: np.zeros_like(t) for q in ("pos", "vel", "acc", "jerk", "volt")}
    ff = ff_coefficients(traj)
    for i, arc in enumerate(traj.arcs):
        m = idx == i
        if not m.any():
            continue
        s = t[m] - arc.t_mid
        pos, vel, acc, jerk = arc.state_v(s)
        x = arc.k * s
        ax = np.abs(x)
        nz = x != 0.0
        CH, S1, C2, S3 = basis_v(arc.k, s)
        e_shc = np.where(nz, L + 1 + 2 * ax, 0.0)
        e_chc = np.where(nz, 2 * (L + 1) + 1 + 2 * ax, 0.0)
        with np.errstate(divide="ignore", invalid="ignore"):
            kappa = np.where(ax >= 1.0, np.sinh(ax) / (np.sinh(ax) - ax), 0.0)
        e_sh3 = np.where(ax < 1.0, 17 + 2 * ax, L * kappa + 4 + 2 * ax)
        e_ch = np.where(nz, L + 2 * ax, 0.0)
        ds = u * (abs(arc.t_mid) + np.abs(s))
        b_pos = u * (4 * abs(arc.p) + 5 * np.abs(arc.v * s) + (7 + e_chc) * np.abs(arc.a * C2)
                     + (8 + e_sh3) * np.abs(arc.j * S3)) + np.abs(vel) * ds
        b_vel = u * (3 * abs(arc.v) + (5 + e_shc) * np.abs(arc.a * S1) + (6 + e_chc) * np.abs(arc.j * C2)) \
            + np.abs(acc) * ds
        b_acc = u * ((3 + e_ch) * np.abs(arc.a * CH) + (4 + e_shc) * np.abs(arc.j * S1)) + np.abs(jerk) * ds
        b_jerk = u * ((3 + e_ch) * np.abs(arc.j * CH) + (8 + e_shc) * np.abs(arc.a * arc.k**2 * S1)) \
            + np.abs(arc.k**2 * acc) * ds
        tv, ta = np.abs(ff["ff_vel"] * vel), np.abs(ff["ff_acc"] * acc)
        b_volt = abs(ff["ff_vel"]) * b_vel + abs(ff["ff_acc"]) * b_acc \
            + u * (3 * abs(ff["ff_const"]) + 4 * tv + 4 * ta)
        for q, val in (("pos", b_pos), ("vel", b_vel), ("acc", b_acc), ("jerk", b_jerk), ("volt", b_volt)):
            out[q][m] = val
    return out


def float32_lut_bound(lut: Lut, t) -> dict:
    """Derived bound of |C float lut - Python double lut| at float32 times t in [0, tf] (docs)."""
    u = U32
    t = np.atleast_1d(np.asarray(t, dtype=float))
    last = lut.n - 2
    i = np.clip(np.floor(t / lut.period).astype(int), 0, last)
    w = np.where(i == last, lut.last_width, lut.period)
    p0, p1, v0, v1 = lut.pos[i], lut.pos[i + 1], lut.vel[i], lut.vel[i + 1]
    a0, a1, f0, f1 = lut.acc[i], lut.acc[i + 1], lut.volt[i], lut.volt[i + 1]
    pos, vel, acc, jerk, volt = lut_eval(lut, t)
    dt = 2 * np.abs(t) + 3 * w  # the time error of th, times w
    # Within a few ulp of a node the float index may pick the neighbouring interval:
    # pos, vel, acc and volt are continuous there, the jerk (an interval's slope) is not.
    slope = np.diff(lut.acc) / np.diff(lut.t)
    delta = 8 * u * (np.abs(t) + lut.period)
    i_lo = np.clip(np.floor((t - delta) / lut.period).astype(int), 0, last)
    i_hi = np.clip(np.floor((t + delta) / lut.period).astype(int), 0, last)
    jerk_switch = np.abs(slope[i_hi] - slope[i_lo])
    return {
        "pos": u * (9 * (np.abs(p0) + np.abs(p1)) + 31 * np.abs(p1 - p0) + 27 * w * (np.abs(v0) + np.abs(v1))
                    + np.abs(vel) * dt),
        "vel": u * (9 * (np.abs(v0) + np.abs(v1)) + 31 * np.abs(v1 - v0) + 27 * w * (np.abs(a0) + np.abs(a1))
                    + np.abs(acc) * dt),
        "acc": u * (3 * np.abs(a0) + np.abs(a1) + 3 * np.abs(a1 - a0) + np.abs(jerk) * dt),
        "jerk": u * ((np.abs(a0) + np.abs(a1)) / w + 3 * np.abs(a1 - a0) / w) + jerk_switch,
        "volt": u * (3 * np.abs(f0) + np.abs(f1) + 3 * np.abs(f1 - f0) + np.abs((f1 - f0) / w) * dt),
    }


def error_scales(traj: Trajectory) -> dict:
    """What the errors are relative to: the move for pos, the peaks for the rest."""
    pk = traj.peaks()
    d = abs(traj.move.distance) or max(abs(traj.move.start), abs(traj.move.end), 1.0)
    ff = ff_coefficients(traj)
    s = traj.sample(np.linspace(0.0, traj.duration, 2001))
    vmax = float(np.max(np.abs(ff["ff_const"] + ff["ff_vel"] * s.vel + ff["ff_acc"] * s.acc)))
    return {"pos": d, "vel": pk["velocity"] or 1.0, "acc": pk["acceleration"] or 1.0,
            "jerk": pk["jerk"] or 1.0, "volt": vmax or 1.0}
