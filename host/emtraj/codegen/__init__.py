"""Code generation: a planned Trajectory becomes C (Jinja2 templates in templates/).

Output files (`emtraj gen AXIS.toml --out DIR`), each with a "generated, do
not edit" banner, the generator version, the SHA-256 of the input file, a
project-prefixed include guard and the schema version (checked by
firmware/core/emtraj_traj.h with #error):

* emtraj_params.h      every [motor], [drive], [limits], [move], [controller],
                       [encoder] and [plant] key of config.SCHEMA as a macro,
                       with its unit (see docs/codegen.md for the names);
* emtraj_trajectory.h  the trajectory's macros (mode, planner, duration,
                       peaks, energies, feed-forward coefficients), the arc
                       kind macros, the table (arcs in coeffs mode, samples in
                       lut mode) and `static const emtraj_traj_t emtraj_trajectory`
                       (header-only: include it in the one .c file that
                       evaluates the trajectory; unused, it costs nothing).

Nothing depends on the time or the machine: the same input gives the same
bytes.  Floats are printed as the shortest decimal that round-trips to the
same double (Python's repr, at most 17 significant digits) inside
EMTRAJ_R(...), which appends the f suffix in float builds.

Templates are looked up in this order: $EMTRAJ_TEMPLATES; templates/ at the
root of the source tree this module sits in (an editable install: host/ is
the package dir and templates/ is its sibling); the package data
emtraj/templates of an installed wheel (pyproject maps templates/ there).

This module also holds the numerical side of the generated code: the
lookup-table sampling and its Python reference interpolation (the same
sympy expressions as the C), the a-priori bound of the interpolation error,
and the derived float32 error bound of the coefficient evaluator (docs/codegen.md).
"""
from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .. import __version__
from ..axis.config import SCHEMA, Axis
from ..errors import EmtrajError
from ..fileio import atomic_write_files
from ..motion.arcs import ARC_KIND_OTHER, ARC_KINDS, ArcKind, basis_v
from ..motion.trajectory import Trajectory
from ..planners import plan_with_fallback

# Version of the layout of the generated tables (emtraj_traj_t); must equal
# EMTRAJ_SCHEMA_VERSION in firmware/core/emtraj_traj.h.
SCHEMA_VERSION = 1

MODES = ("coeffs", "lut")
OUTPUTS = {  # output file -> template
    "emtraj_params.h": "emtraj_params.h.j2",
    "emtraj_trajectory.h": "emtraj_trajectory.h.j2",
}

# Sections of the axis file that go into emtraj_params.h, with their macro prefix.
PARAM_SECTIONS = (("motor", "EMTRAJ_MOTOR_"), ("drive", "EMTRAJ_DRIVE_"), ("limits", "EMTRAJ_LIMIT_"),
                  ("move", "EMTRAJ_MOVE_"), ("controller", "EMTRAJ_CTRL_"), ("encoder", "EMTRAJ_ENCODER_"),
                  ("plant", "EMTRAJ_PLANT_"))


# -- templates -------------------------------------------------------------------
def template_dirs() -> list[Path]:
    """Candidate template folders, in lookup order (see the module doc)."""
    out = []
    env = os.environ.get("EMTRAJ_TEMPLATES")
    if env:
        out.append(Path(env))
    here = Path(__file__).resolve().parents[1]  # the emtraj package folder
    if here.parent.name == "host":  # a source tree: <root>/host/emtraj -> <root>/templates
        out.append(here.parents[1] / "templates")
    out.append(here / "templates")  # installed package data (a wheel)
    return out


def template_dir() -> Path:
    for d in template_dirs():
        if all((d / t).is_file() for t in OUTPUTS.values()):
            return d
    raise EmtrajError("cannot find the code-generation templates (looked in "
                      + ", ".join(str(d) for d in template_dirs()) + "; set EMTRAJ_TEMPLATES)")


def environment(directory: Path | None = None):
    import jinja2
    env = jinja2.Environment(loader=jinja2.FileSystemLoader(str(directory or template_dir())),
                             undefined=jinja2.StrictUndefined, keep_trailing_newline=True,
                             trim_blocks=True, lstrip_blocks=True, autoescape=False)
    env.filters["creal"] = c_real
    env.filters["cstr"] = c_string
    env.filters["cint"] = c_int
    return env


# -- C literals ----------------------------------------------------------------------
def float_literal(x: float) -> str:
    """Shortest decimal that round-trips to the same double (<= 17 significant digits)."""
    x = float(x)
    if not math.isfinite(x):
        raise EmtrajError(f"cannot print {x} as a C literal")
    r = repr(x)
    assert float(r) == x and ("." in r or "e" in r)
    return r


# float's smallest normal number.  The same header builds in float and in double.
FLT_MIN = 1.1754943508222875e-38


def c_real(x) -> str:
    """An emtraj_real literal: EMTRAJ_R(1.25) (1.25f in float builds); INFINITY for inf.

    A magnitude below FLT_MIN is written as 0.0: in a float build it would be flushed (gcc's
    -Werror=overflow refuses the literal) or kept as a slow denormal, and in SI units it is
    zero for any axis (the centre states of a stiff arc's pieces, ~ e^{-lambda h}, are such)."""
    x = float(x)
    if math.isnan(x):
        raise EmtrajError("NaN cannot go into the generated C")
    if math.isinf(x):
        return "((emtraj_real)INFINITY)" if x > 0 else "(-(emtraj_real)INFINITY)"
    if abs(x) < FLT_MIN:
        x = 0.0
    return f"EMTRAJ_R({float_literal(x)})"


def c_int(x) -> str:
    if isinstance(x, bool):
        return "1" if x else "0"
    if not isinstance(x, int):
        raise EmtrajError(f"expected an integer, not {x!r}")
    return str(x)


def c_string(text: str) -> str:
    out = []
    for ch in str(text):
        if ch in '"\\':
            out.append("\\" + ch)
        elif 32 <= ord(ch) < 127 and ch != "?":
            out.append(ch)
        else:  # octal escapes for the rest (and '?', against trigraphs)
            out.extend(f"\\{b:03o}" for b in ch.encode("utf-8"))
    return '"' + "".join(out) + '"'


def c_comment(text: str) -> str:
    """Text safe inside /* */ (no comment terminators, ASCII)."""
    return str(text).replace("*/", "* /").replace("/*", "/ *").encode("ascii", "replace").decode()


# -- planning ---------------------------------------------------------------------------
def plan_for_gen(axis: Axis, regenerative: bool | None = None, profile: str = "optimal",
                 fallback: bool = True) -> tuple[Trajectory, str]:
    """The axis' planned move, and a note ('' unless a fallback happened): the planners'
    fallback policy (`emtraj.planners.plan_with_fallback`: a failed dissipative plan gives way
    to the regenerative optimum); the note goes into the banner and EMTRAJ_TRAJ_FALLBACK."""
    return plan_with_fallback(axis, regenerative, profile, fallback)


# -- lookup table -----------------------------------------------------------------------------
@dataclass
class Lut:
    period: float  # s
    t: np.ndarray  # sample times: i period, and tf last
    pos: np.ndarray
    vel: np.ndarray
    acc: np.ndarray
    volt: np.ndarray
    duration: float
    start: float
    end: float
    hold_volt: float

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


# -- float32 error bound of the coefficient evaluator ---------------------------------------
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


# -- rendering -------------------------------------------------------------------------
def _params(axis: Axis) -> list[dict]:
    sections = []
    for sec, prefix in PARAM_SECTIONS:
        rows = []
        for key, kind, required, default, unit in SCHEMA[sec]:
            value = axis.sections[sec][key]
            macro = prefix + key.upper()
            # keys that may be absent (no default, or no limit) also get EMTRAJ_<SEC>_HAS_<KEY>
            optional = not required and (default is None or (isinstance(default, float) and math.isinf(default)))
            row = {"key": key, "macro": macro, "unit": c_comment(unit), "given": value is not None,
                   "value": None, "finite": True, "has": prefix + "HAS_" + key.upper() if optional else None}
            if value is None:
                pass
            elif kind in ("bool", "int_pos"):
                row["value"] = c_int(value)
            elif kind == "str":
                row["value"] = c_string(value)
            else:
                row["finite"] = math.isfinite(value)
                row["value"] = c_real(value)
                # the double literal, for the on-target planner (firmware/core/emtraj_move_params.h)
                row["double"] = float_literal(value) if row["finite"] else "INFINITY"
            rows.append(row)
        sections.append({"name": sec, "rows": rows})
    return sections


# -- arc kinds ---------------------------------------------------------------------------
# The notes the C planner's header (firmware/plan/emtraj_plan.h) carries on its arc-kind macros.
ARC_KIND_C_NOTES = {ArcKind.COAST: "zero torque", ArcKind.SHORT: "zero voltage"}


def arc_kind_defines(prefix: str, notes: bool = False) -> str:
    """The C macros of the arc kinds from ArcKind, `#define <prefix><NAME> <code>` one a line:
    the generated header's EMTRAJ_ARC_* and, with `notes`, the EMTRAJ_PLAN_ARC_* block that the
    committed firmware/plan/emtraj_plan.h must hold verbatim (tests/codegen check it)."""
    lines = []
    for kind in ArcKind:
        line = f"#define {prefix}{kind.name} {kind.code}"
        if notes and kind in ARC_KIND_C_NOTES:
            line += f"  /* {ARC_KIND_C_NOTES[kind]} */"
        lines.append(line + "\n")
    return "".join(lines)


def _kind_value(kind: str) -> str:
    """The generated header's macro of an arc's kind (EMTRAJ_ARC_OTHER for a kind no planner has)."""
    return f"EMTRAJ_ARC_{ArcKind(kind).name}" if kind in ARC_KINDS else "EMTRAJ_ARC_OTHER"


def context(axis: Axis, traj: Trajectory, mode: str, lut_period: float | None = None, note: str = "",
            schema_version: int = SCHEMA_VERSION) -> dict:
    if mode not in MODES:
        raise EmtrajError(f"--mode must be one of {', '.join(MODES)}, not {mode!r}")
    ctrl = axis.sections["controller"]
    period = lut_period or axis.sections["gen"]["lut_period"] or ctrl["period"]
    input_name = c_comment(axis.path.name if axis.path is not None else "<axis>")
    pk = traj.peaks()
    ff = ff_coefficients(traj)
    arcs = [{"kind": c_comment(a.kind), "enum": _kind_value(a.kind), "t0": a.t0, "tmid": a.t_mid,
             "duration": a.duration, "k": a.k, "p": a.p, "v": a.v, "a": a.a, "j": a.j} for a in traj.arcs]
    lut = None
    if mode == "lut":
        check_lut_period(traj.duration, period, ctrl["period"])
        check_lut_size(traj.duration, period)
        lut = lut_samples(traj, period)
    coef = traj.motor.coefficients
    return {
        "version": __version__, "schema": schema_version, "sha256": axis.source_sha256,
        "input_name": input_name, "mode": mode, "note": c_comment(note), "fallback": bool(note),
        "params": _params(axis),
        "lam": coef.lam, "rad_per_count": 2.0 * math.pi / axis.sections["encoder"]["counts_per_rev"],
        "planner": traj.planner, "case": traj.case, "structure": " ".join(traj.structure),
        "duration": traj.duration, "start": traj.move.start, "end": traj.move.end,
        "tmin": traj.tmin, "peak": pk, "energy_regen": traj.energy(True),
        "energy_no_regen": traj.energy(False), "ff": ff, "ff_hold": hold_voltage(traj),
        "arc_kind_defines": arc_kind_defines("EMTRAJ_ARC_"), "arc_kind_names": [k.value for k in ArcKind],
        "arc_kind_other": ARC_KIND_OTHER, "arcs": arcs,
        "lut": None if lut is None else {
            "period": lut.period, "n": lut.n, "last_width": lut.last_width, "inv_period": 1.0 / lut.period,
            "rows": list(zip(lut.pos.tolist(), lut.vel.tolist(), lut.acc.tolist(), lut.volt.tolist()))},
        "lut_period": period,
    }


def gen_flags(axis: Axis, traj: Trajectory, mode: str, lut_period: float | None = None, note: str = "",
              allow_saturation: bool = False) -> list[str]:
    """The `emtraj gen` options that make this output again from the axis file: the planner when
    it is not the drive's own (and not a fallback, which regenerates by itself), the baseline,
    the mode, an explicit LUT period, --allow-saturation.  The banner and `gen --check` print them."""
    flags = []
    if traj.planner in ("trapezoid", "double-s"):
        flags += ["--profile", traj.planner]
    elif traj.planner == "regenerative" and not axis.regenerative and not note:
        flags.append("--regenerative")
    elif traj.planner == "dissipative" and axis.regenerative:
        flags.append("--dissipative")
    flags += ["--mode", mode]
    if mode == "lut" and lut_period is not None:
        flags += ["--lut-period", repr(float(lut_period))]
    if allow_saturation:
        flags.append("--allow-saturation")
    return flags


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


def render(axis: Axis, traj: Trajectory, mode: str = "coeffs", lut_period: float | None = None,
           note: str = "", schema_version: int = SCHEMA_VERSION, directory: Path | None = None,
           flags: list[str] | None = None) -> dict:
    """{file name: text} of every output file (nothing is written).  `flags`: the gen options the
    banner's regenerate hint shows (default: gen_flags without --allow-saturation)."""
    ctx = context(axis, traj, mode, lut_period, note, schema_version)
    if flags is None:
        flags = gen_flags(axis, traj, mode, lut_period, note)
    ctx["gen_flags"] = c_comment(" ".join(flags))
    env = environment(directory)
    return {name: env.get_template(tpl).render(ctx) for name, tpl in OUTPUTS.items()}


def write(out_dir, files: dict) -> list[str]:
    """Write the files together: all of them or none (fileio.atomic_write_files); unchanged files
    are not touched. Returns those written."""
    return atomic_write_files(out_dir, files)


def stale(out_dir, files: dict) -> list[str]:
    """Files of `files` that are missing in out_dir or differ from it."""
    out = []
    for name, text in files.items():
        try:
            if (Path(out_dir) / name).read_bytes() == text.encode("utf-8"):
                continue
        except OSError:
            pass
        out.append(name)
    return out
