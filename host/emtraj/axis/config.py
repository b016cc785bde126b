"""The axis file: one TOML file describes an axis and a move (SI units).

Every section and key is declared in SCHEMA below, with its type, whether it
is required, its default and its unit.  Unknown sections or keys are errors
(a typo must not pass silently), and so are NaN, inf, wrong types and
physically meaningless values.  All errors are ConfigError with one line that
names the section, the key and the problem.
"""
from __future__ import annotations

import hashlib
import math
from dataclasses import dataclass, field
from pathlib import Path

try:  # Python 3.11+
    import tomllib
except ModuleNotFoundError:  # pragma: no cover - Python 3.10
    import tomli as tomllib

from ..errors import ConfigError
from .limits import Limits, Move
from .model import Motor

# kind: "pos" (> 0), "nonneg" (>= 0), "real" (finite), "bool", "int_pos", "str",
# "pos_or_auto" (> 0, or the string "auto")
# (key, kind, required, default, unit/help)
SCHEMA: dict[str, list[tuple]] = {
    "motor": [
        ("inertia", "pos", True, None, "I, kg m^2"),
        ("viscous_friction", "nonneg", True, None, "F, N m s/rad"),
        ("constant_torque", "real", True, None, "C, N m (gravity + Coulomb, Eq. 3)"),
        ("resistance", "pos", True, None, "Ra, ohm"),
        ("torque_constant", "pos", True, None, "kt = kv, N m/A"),
        ("gravity_torque", "real", False, 0.0, "G, N m: the part of C that is gravity"),
    ],
    "drive": [
        ("regenerative", "bool", False, False, "false: negative power is burnt in a brake resistor"),
        ("gain", "pos", False, 2.4, "Gv, V of motor voltage per V of reference"),
        ("reference_limit", "pos", False, 10.0, "V, the AMC 25A8 reference range (+-)"),
        ("supply_voltage", "pos", False, 24.0, "V, bus voltage: the motor voltage saturates here"),
        ("current_limit", "pos", False, None, "A, the drive's peak current; unset: no limit"),
    ],
    "limits": [
        ("velocity", "pos", False, math.inf, "rad/s"),
        ("acceleration", "pos", False, math.inf, "rad/s^2"),
        ("jerk", "pos", False, math.inf, "rad/s^3"),
    ],
    "move": [
        ("start", "real", True, None, "rad"),
        ("end", "real", True, None, "rad"),
        ("duration", "pos_or_auto", True, None, "s, or \"auto\": the duration of least energy"),
        ("max_duration", "pos", False, None, "s, upper bound of duration = \"auto\" (default 10 t_min)"),
    ],
    "baseline": [
        ("tau_a", "pos", False, 0.2, "trapezoid acceleration time / duration, in (0, 0.5]"),
    ],
    "controller": [
        ("period", "pos", False, 1e-3, "s, control tick"),
        ("kp", "nonneg", False, None, "V/rad; default: pole placement on the model (emtraj.control)"),
        ("ki", "nonneg", False, None, "V/(rad s); default: pole placement"),
        ("kd", "nonneg", False, None, "V s/rad; default: pole placement"),
        ("bandwidth", "pos", False, 3.0, "Hz, triple closed-loop pole of the derived gains"),
        ("derivative_cutoff", "pos", False, None, "Hz, first-order filter on the derivative; default 5 x bandwidth"),
        ("integral_limit", "pos", False, 2.0, "V, clamp of the integral term"),
        ("following_error_limit", "pos", False, 0.5, "rad, fault when exceeded"),
        ("max_encoder_step", "pos", False, None, "rad per tick; default 1.5 x (supply/kt) x period + 2 counts"),
    ],
    "encoder": [
        ("counts_per_rev", "int_pos", False, 4096, "quadrature counts per revolution"),
    ],
    "plant": [
        ("inductance", "nonneg", False, 1e-3, "La, H (the planner neglects it)"),
        ("inertia", "pos", False, None, "override of motor.inertia, kg m^2"),
        ("viscous_friction", "nonneg", False, None, "override, N m s/rad"),
        ("coulomb_torque", "nonneg", False, None, "override of the Coulomb part of C, N m"),
        ("gravity_torque", "real", False, None, "override, N m"),
        ("resistance", "pos", False, None, "override, ohm"),
        ("torque_constant", "pos", False, None, "override, N m/A"),
        ("voltage_noise", "nonneg", False, 0.02, "V, std of the voltage measurement"),
        ("current_noise", "nonneg", False, 2e-4, "A, std of the current measurement"),
        ("substeps", "int_pos", False, 10, "plant integration steps per control tick"),
    ],
    "gen": [
        ("mode", "str", False, "coeffs", "coeffs | lut"),
        ("lut_period", "pos", False, None, "s, default: controller.period"),
    ],
}
REQUIRED_SECTIONS = ("motor", "move")
# Above this a value is treated as absurd (1e300 overflows the squares in Eq. 5).
MAX_MAGNITUDE = 1e100
MIN_MAGNITUDE = 1e-100
# Integer keys become C ints in the generated headers and the simulator's arguments.
MAX_INT = 2 ** 31 - 1
# V, the largest drive reference the Teensy's DAC stage makes (firmware/teensy41/README.md): the
# MCP4822's top code 4095 is 2047 codes of 0.5 mV above the stage's zero (code 2048), times the
# x10 difference stage.  A [drive] reference_limit above it would let the DAC clip where the
# controller, which saturates at reference_limit, does not see it.
DAC_REFERENCE_MAX_V = 2047 * 0.0005 * 10.0


@dataclass
class Axis:
    motor: Motor
    limits: Limits
    move: Move
    regenerative: bool
    sections: dict = field(default_factory=dict)  # every section, defaults filled in
    source_sha256: str = ""
    path: Path | None = None
    # [move] duration = "auto": how the duration was chosen (emtraj.planners.duration.DurationChoice)
    duration_choice: object = None
    # {section: set of the keys the axis file sets}: the others took their defaults
    given: dict = field(default_factory=dict)

    def defaulted(self, name: str) -> list[str]:
        """The keys of a section that took their default (SCHEMA order); all of them for an Axis
        not read from a file."""
        return [k[0] for k in SCHEMA[name] if k[0] not in self.given.get(name, ())]

    def section(self, name: str) -> dict:
        return self.sections[name]

    @property
    def tau_a(self) -> float:
        return self.sections["baseline"]["tau_a"]


def _check_value(sec, key, kind, value):
    where = f"[{sec}] {key}"
    if kind == "bool":
        if not isinstance(value, bool):
            raise ConfigError(f"{where} must be true or false, not {_show(value)}")
        return value
    if kind == "str":
        if not isinstance(value, str):
            raise ConfigError(f"{where} must be a string, not {_show(value)}")
        return value
    if kind == "pos_or_auto":
        if value == "auto":
            return value
        if isinstance(value, str):
            raise ConfigError(f"{where} must be a number of seconds or \"auto\", not {_show(value)}")
        kind = "pos"
    if kind == "int_pos":
        if isinstance(value, bool) or not isinstance(value, int) or value <= 0:
            raise ConfigError(f"{where} must be a positive integer, not {_show(value)}")
        if value > MAX_INT:
            raise ConfigError(f"{where} = {_show(value)} is above the supported maximum {MAX_INT}")
        return value
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ConfigError(f"{where} must be a number, not {_show(value)}")
    try:
        value = float(value)
    except OverflowError:  # an integer beyond the range of a double
        raise ConfigError(f"{where} = {_show(value)} is outside the supported magnitude range "
                          f"[{MIN_MAGNITUDE:g}, {MAX_MAGNITUDE:g}]") from None
    if not math.isfinite(value):
        raise ConfigError(f"{where} must be finite, not {value}")
    if abs(value) > MAX_MAGNITUDE or (value != 0.0 and abs(value) < MIN_MAGNITUDE):
        raise ConfigError(f"{where} = {value:g} is outside the supported magnitude range "
                          f"[{MIN_MAGNITUDE:g}, {MAX_MAGNITUDE:g}]")
    if kind == "pos" and value <= 0.0:
        raise ConfigError(f"{where} must be positive, not {value:g}")
    if kind == "nonneg" and value < 0.0:
        raise ConfigError(f"{where} must be zero or positive, not {value:g}")
    return value


def _show(value) -> str:
    """repr, short: huge integers are shown by their number of digits."""
    if isinstance(value, int) and not isinstance(value, bool) and value.bit_length() > 64:
        return f"an integer of about {int(value.bit_length() * 0.30103) + 1} digits"
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def _name(key: str) -> str:
    """A section or key name for a one-line message (escaped: a quoted TOML key may hold a newline)."""
    text = key.encode("unicode_escape").decode("ascii")
    return text if len(text) <= 60 else text[:57] + "..."


def parse(data: dict) -> dict:
    """Validate a parsed TOML document against SCHEMA; return sections with defaults."""
    if not isinstance(data, dict):
        raise ConfigError("the axis file must be a TOML table")
    for sec in data:
        if sec == "cycle":  # a machine cycle (emtraj.rig.cycle), not one move
            raise ConfigError("this is a cycle file ([cycle] in place of [move]): `emtraj cycle` plans it, "
                              "`emtraj gen` and `emtraj sim` take it whole")
        if sec not in SCHEMA:
            raise ConfigError(f"unknown section [{_name(sec)}] (known: {', '.join(SCHEMA)})")
        if not isinstance(data[sec], dict):
            raise ConfigError(f"[{sec}] must be a table, not a value")
    for sec in REQUIRED_SECTIONS:
        if sec not in data:
            raise ConfigError(f"missing section [{sec}]")
    out = {}
    for sec, keys in SCHEMA.items():
        given = dict(data.get(sec, {}))
        known = {k[0] for k in keys}
        for key in given:
            if key not in known:
                raise ConfigError(f"unknown key '{_name(key)}' in [{sec}] (known: {', '.join(sorted(known))})")
        vals = {}
        for key, kind, required, default, _unit in keys:
            if key in given:
                vals[key] = _check_value(sec, key, kind, given[key])
            elif required:
                raise ConfigError(f"missing key '{key}' in [{sec}]")
            else:
                vals[key] = default
        out[sec] = vals
    if not 0.0 < out["baseline"]["tau_a"] <= 0.5:
        raise ConfigError(f"[baseline] tau_a must be in (0, 0.5], not {out['baseline']['tau_a']:g}")
    if out["drive"]["reference_limit"] > DAC_REFERENCE_MAX_V:
        raise ConfigError(f"[drive] reference_limit = {out['drive']['reference_limit']:g} V is above the "
                          f"{DAC_REFERENCE_MAX_V:.3f} V the Teensy's DAC stage can output: the reference would "
                          f"clip where the controller does not see it")
    if out["gen"]["mode"] not in ("coeffs", "lut"):
        raise ConfigError(f"[gen] mode must be 'coeffs' or 'lut', not {out['gen']['mode']!r}")
    return out


def parse_axis(data: dict, source: bytes = b"", path: Path | None = None) -> Axis:
    """The axis of a TOML document, validated.  A `[move] duration = "auto"` is left to the
    planner (emtraj.planners.axisfile): its Move has a placeholder duration of 1 s and its
    sections say "auto"."""
    sec = parse(data)
    m = sec["motor"]
    motor = Motor(m["inertia"], m["viscous_friction"], m["constant_torque"], m["resistance"],
                  m["torque_constant"], m["gravity_torque"])
    lim = sec["limits"]
    limits = Limits(lim["velocity"], lim["acceleration"], lim["jerk"])
    mv = sec["move"]
    auto = mv["duration"] == "auto"
    if not auto and mv["max_duration"] is not None and mv["max_duration"] < mv["duration"]:
        raise ConfigError(f"[move] max_duration {mv['max_duration']:g} s is below duration {mv['duration']:g} s")
    move = Move(mv["start"], mv["end"], 1.0 if auto else mv["duration"])
    if motor.constant_torque - motor.gravity_torque < 0.0:
        raise ConfigError(f"[motor] constant_torque {motor.constant_torque:g} N m is below gravity_torque "
                          f"{motor.gravity_torque:g} N m: its Coulomb part C - G would be negative")
    # products that overflow in Eq. 5 (e.g. 1e90^2 * 1e90) are absurd too
    coef = motor.coefficients
    if not all(math.isfinite(x) for x in (coef.R, coef.Q, coef.alpha, coef.beta, coef.gamma, coef.delta)) \
            or coef.R == 0.0:
        raise ConfigError("[motor] values give non-finite power coefficients (Eq. 5): magnitudes are absurd")
    if abs(move.distance) > MAX_MAGNITUDE:
        raise ConfigError(f"[move] distance {move.distance:g} rad is absurd")
    return Axis(motor, limits, move, sec["drive"]["regenerative"], sec,
                hashlib.sha256(source).hexdigest(), path, None,
                {name: set(data.get(name, {})) for name in SCHEMA})


def read_toml(path) -> tuple[dict, bytes]:
    """A TOML file's document and its bytes (the bytes feed the generated headers' hash);
    ConfigError with one line when it cannot be read or parsed."""
    path = Path(path)
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise ConfigError(f"cannot read {path}: {exc.strerror or exc}") from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError:
        raise ConfigError(f"{path} is not a UTF-8 text file") from None
    if not text.strip():
        raise ConfigError(f"{path} is empty")
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{path} is not valid TOML: {exc}") from None
    except ValueError:  # int() beyond Python's digit limit (4300 digits)
        raise ConfigError(f"{path} is not valid TOML here: an integer has too many digits to read") from None
    except RecursionError:
        raise ConfigError(f"{path} is not valid TOML here: its arrays or tables nest too deeply") from None
    return data, raw
