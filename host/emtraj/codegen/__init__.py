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

The numerical side of the generated code sits beside this module: `codegen.lut` (the
lookup-table sampling, its Python reference interpolation with the same sympy expressions as
the C, the a-priori bound of the interpolation error), `codegen.bounds` (the derived float32
error bounds of the evaluators, docs/codegen.md) and `codegen.symbolic` (the formulas printed
into C).
"""
from __future__ import annotations

import math
import os
from pathlib import Path

from .. import __version__
from ..axis.config import SCHEMA, Axis
from ..errors import EmtrajError
from ..fileio import atomic_write_files
from ..motion.arcs import ARC_KIND_OTHER, ARC_KINDS, ArcKind
from ..motion.trajectory import Trajectory
from ..planners import plan_with_fallback
from .lut import check_lut_period, check_lut_size, ff_coefficients, hold_voltage, lut_samples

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

# The Teensy build's reference is a float of the absolute position, which resolves one encoder
# count only within 2^(FLT_MANT_DIG - 1) counts of 0; beyond, the reference moves in steps
# coarser than the encoder, each a kick of the PID.  The firmware refuses a move it plans there
# (MOVE_FLOAT_COUNTS in firmware/core/emtraj_move.c); the generated move is held to the same.
FLOAT_EXACT_COUNTS = 2 ** 23  # counts from the encoder's zero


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


def check_position_range(axis: Axis, traj: Trajectory) -> None:
    """Refuse a move whose start or end lies beyond FLOAT_EXACT_COUNTS encoder counts of 0."""
    rad = FLOAT_EXACT_COUNTS * 2.0 * math.pi / axis.sections["encoder"]["counts_per_rev"]
    far = max(abs(traj.move.start), abs(traj.move.end))
    if far > rad:
        raise EmtrajError(f"[move] positions must lie within {rad:.6g} rad of 0 (2^23 encoder counts, where the "
                          f"firmware's float reference resolves one count), not {far:g} rad")


def context(axis: Axis, traj: Trajectory, mode: str, lut_period: float | None = None, note: str = "",
            schema_version: int = SCHEMA_VERSION) -> dict:
    if mode not in MODES:
        raise EmtrajError(f"--mode must be one of {', '.join(MODES)}, not {mode!r}")
    check_position_range(axis, traj)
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
