"""One source for the formulas that the firmware evaluates: sympy expressions, checks, C.

The arc family of `emtraj.motion.arcs` (every arc satisfies a'' = k^2 a) is written
here once, symbolically, in its centred cosh/sinh basis.  With s the time
from the arc midpoint and x = k s:

    pos = p + v s + a C2 + j S3      S1 = s shc(x)     shc(x) = sinh(x)/x
    vel = v + a S1 + j C2            C2 = s^2 chc(x)   chc(x) = (cosh(x) - 1)/x^2
    acc = a cosh(x) + j S1           S3 = s^3 sh3(x)   sh3(x) = (sinh(x) - x)/x^3
    jerk = j cosh(x) + a k^2 S1

`check()` proves the properties the planner relies on (v' = a, p' = v,
a' = j, j' = k^2 a, the midpoint state, the polynomial limit k -> 0, the
cancellation-free forms chc(x) = shc(x/2)^2/2 and the Taylor series of sh3),
and the feed-forward voltage against `emtraj.axis.model.Motor.voltage`.

`c_block()` prints the same expressions as C with sympy's C99CodePrinter,
twice: with the float32 type alias (sinhf, 1.0F, ...) for `-DEMTRAJ_FLOAT`
builds, and in double.  The block lives in firmware/core/emtraj_traj.c
between the BEGIN/END markers below; `python -m emtraj.codegen.symbolic --write`
refreshes it and `--check` (run by the tests) fails when it has drifted.
The Python reference of the lookup-table interpolation (`emtraj.codegen`)
lambdifies the same Hermite expressions, and the tests compare these
expressions numerically with `emtraj.motion.arcs`.
"""
from __future__ import annotations

import argparse
import math
import sys
from functools import lru_cache
from pathlib import Path

import sympy as sp
from sympy.codegen.ast import float32, real
from sympy.printing.c import C99CodePrinter
from sympy.printing.precedence import PRECEDENCE

from ..axis.model import Motor
from ..fileio import atomic_write_text
from ..motion.arcs import chc_v as np_chc, shc_v as np_shc

# -- symbols ---------------------------------------------------------------
s, k, p, v, a, j = sp.symbols("s k p v a j", real=True)
x = sp.Symbol("x", real=True)
y = sp.Symbol("y", nonnegative=True)  # x^2 in the sh3 series
S1, C2, S3, CH = sp.symbols("S1 C2 S3 CH", real=True)

# The three entire functions of the basis (undefined here: their
# definitions, closed and stable, follow).  Printed as emtraj_shc(...) etc.
shc = sp.Function("shc")
chc = sp.Function("chc")
sh3 = sp.Function("sh3")

CLOSED = {
    shc: sp.Lambda(x, sp.sinh(x) / x),
    chc: sp.Lambda(x, (sp.cosh(x) - 1) / x**2),
    sh3: sp.Lambda(x, (sp.sinh(x) - x) / x**3),
}

# Taylor series of sh3 (sum x^(2n)/(2n+3)!), used for |x| < SH3_SERIES_RADIUS.
# The first omitted term at |x| = 1 is 1/21! ~ 2e-20 (relative 1e-19 < 2^-53).
SH3_SERIES_TERMS = 9
SH3_SERIES_RADIUS = 1
SH3_SERIES = sp.horner(sum(y**n / sp.factorial(2 * n + 3) for n in range(SH3_SERIES_TERMS)), y)

# Stable implementations: lists of (condition, expression); the last is the default.
STABLE = {
    shc: [(sp.Eq(x, 0), sp.Integer(1)), (True, sp.sinh(x) / x)],
    chc: [(True, sp.Rational(1, 2) * shc(x / 2) ** 2)],
    sh3: [(sp.Abs(x) < SH3_SERIES_RADIUS, SH3_SERIES.subs(y, x * x)),
          (True, sp.Add(sp.sinh(x), -x, evaluate=False) / x**3)],
}

# The basis at local time s, and the arc state in it (terms in the order of emtraj.motion.arcs).
BASIS = {S1: s * shc(x), C2: s**2 * chc(x), S3: s**3 * sh3(x), CH: sp.cosh(x)}
STATE = {
    "pos": sp.Add(p, v * s, a * C2, j * S3, evaluate=False),
    "vel": sp.Add(v, a * S1, j * C2, evaluate=False),
    "acc": sp.Add(a * CH, j * S1, evaluate=False),
    "jerk": sp.Add(j * CH, a * k**2 * S1, evaluate=False),
}
STATE_NAMES = ("pos", "vel", "acc", "jerk")

# -- feed-forward voltage (Eq. 2-3, La neglected) ------------------------------
vel, acc = sp.symbols("vel acc", real=True)
Im, Fm, Cm, Ra, kt = sp.symbols("I F C Ra kt", positive=True)
TORQUE = Im * acc + Fm * vel + Cm
VOLTAGE = Ra * TORQUE / kt + kt * vel
ff_vel, ff_acc, ff_const = sp.symbols("ff_vel ff_acc ff_const", real=True)
# V = ff_vel vel + ff_acc acc + ff_const: the coefficients, from the model.
FF_COEFFS = {
    ff_vel: sp.expand(VOLTAGE).coeff(vel),
    ff_acc: sp.expand(VOLTAGE).coeff(acc),
    ff_const: sp.expand(VOLTAGE).subs({vel: 0, acc: 0}),
}
FF_AFFINE = sp.Add(ff_const, ff_vel * vel, ff_acc * acc, evaluate=False)

# -- lookup-table interpolation -----------------------------------------------
# Cubic Hermite on [t_i, t_i + w], th = (t - t_i)/w in [0, 1]: value y0 and
# increment dy = y1 - y0 at the ends, end slopes scaled by the width
# (m0 = w y0', m1 = w y1').  Written with dy so that a float evaluation of a
# large, slowly varying value does not cancel.
th = sp.Symbol("th", real=True)
y0, dy, m0, m1 = sp.symbols("y0 dy m0 m1", real=True)


@lru_cache(maxsize=None)
def hermite() -> sp.Expr:
    """The cubic H(th) with H(0) = y0, H(1) = y0 + dy, H'(0) = m0, H'(1) = m1 (Horner in th)."""
    c = sp.symbols("c0:4")
    H = sum(ci * th**i for i, ci in enumerate(c))
    sol = sp.solve([H.subs(th, 0) - y0, H.subs(th, 1) - y0 - dy,
                    sp.diff(H, th).subs(th, 0) - m0, sp.diff(H, th).subs(th, 1) - m1], c, dict=True)[0]
    coeffs = [sp.collect(sp.expand(sol[ci]), [dy, m0, m1]) for ci in c]
    return coeffs[0] + th * (coeffs[1] + th * (coeffs[2] + th * coeffs[3]))


LERP = sp.Add(y0, th * dy, evaluate=False)  # linear interpolation (acceleration, voltage)


# -- checks ------------------------------------------------------------------------
def closed_form(expr: sp.Expr) -> sp.Expr:
    """An expression of the basis symbols in closed form (sinh, cosh, divisions by k)."""
    e = expr.subs(BASIS).subs(x, k * s)
    for f, lam in CLOSED.items():
        e = e.replace(lambda z, f=f: isinstance(z, f), lambda z, lam=lam: lam(z.args[0]))
    return e


def _zero(e) -> bool:
    return sp.simplify(sp.expand(e.rewrite(sp.exp) if hasattr(e, "rewrite") else e)) == 0


def check() -> list[str]:
    """Prove the identities the evaluators rely on; returns the names of those that hold.

    Raises AssertionError naming the first that does not.
    """
    done = []

    def ok(name, cond):
        if not cond:
            raise AssertionError(f"emtraj.codegen.symbolic: {name} does not hold")
        done.append(name)

    q = {n: closed_form(e) for n, e in STATE.items()}
    ok("p' = v", _zero(sp.diff(q["pos"], s) - q["vel"]))
    ok("v' = a", _zero(sp.diff(q["vel"], s) - q["acc"]))
    ok("a' = j", _zero(sp.diff(q["acc"], s) - q["jerk"]))
    ok("j' = k^2 a (a'' = k^2 a)", _zero(sp.diff(q["jerk"], s) - k**2 * q["acc"]))
    mid = {"pos": p, "vel": v, "acc": a, "jerk": j}
    for n in STATE_NAMES:
        ok(f"{n}(s = 0) is the midpoint state", sp.simplify(sp.limit(q[n], s, 0) - mid[n]) == 0)
    poly = {"pos": p + v * s + a * s**2 / 2 + j * s**3 / 6, "vel": v + a * s + j * s**2 / 2,
            "acc": a + j * s, "jerk": j}
    for n in STATE_NAMES:
        ok(f"{n} -> constant-jerk polynomial as k -> 0",
           sp.simplify(sp.limit(q[n], k, 0) - poly[n]) == 0)
    # stable forms
    ok("chc(x) = shc(x/2)^2/2",
       _zero(CLOSED[chc](x) - sp.Rational(1, 2) * CLOSED[shc](x / 2) ** 2))
    ok("shc(0) = 1", sp.limit(CLOSED[shc](x), x, 0) == 1)
    series = sp.series(CLOSED[sh3](x), x, 0, 2 * SH3_SERIES_TERMS).removeO()
    ok("sh3 series = Taylor series of (sinh x - x)/x^3",
       sp.expand(series - SH3_SERIES.subs(y, x * x)) == 0)
    tail = sum(sp.Rational(1, math.factorial(2 * n + 3)) for n in range(SH3_SERIES_TERMS, 40))
    ok("sh3 series truncation < 2^-53 sh3(0) on |x| < 1", tail < sp.Rational(1, 6) * sp.Rational(1, 2**53))
    # feed-forward voltage
    m = Motor(Im, Fm, Cm, Ra, kt)
    ok("V = Ra i + kt v = ff_vel v + ff_acc a + ff_const (Motor.voltage)",
       sp.simplify(m.voltage(vel, acc) - FF_AFFINE.subs(FF_COEFFS)) == 0)
    # Hermite
    H = hermite()
    ok("Hermite interpolation conditions",
       all(sp.simplify(e) == 0 for e in (H.subs(th, 0) - y0, H.subs(th, 1) - y0 - dy,
                                         sp.diff(H, th).subs(th, 0) - m0, sp.diff(H, th).subs(th, 1) - m1)))
    return done


# -- numerical evaluation (numpy) of the stable forms ------------------------------
@lru_cache(maxsize=None)
def numpy_functions():
    """{name: f(s, k, p, v, a, j)} lambdified from the stable forms (for the tests)."""
    import numpy as np

    series = sp.lambdify(y, SH3_SERIES, "numpy")
    big = sp.lambdify(x, STABLE[sh3][1][1], "numpy")

    def np_sh3(z):
        z = np.asarray(z, dtype=float)
        near = np.abs(z) < SH3_SERIES_RADIUS
        return np.where(near, series(z * z), big(np.where(near, 1.0, z)))

    mods = [{"shc": np_shc, "chc": np_chc, "sh3": np_sh3}, "numpy"]
    out = {}
    for n, e in STATE.items():
        full = e.subs(BASIS).subs(x, k * s)
        out[n] = sp.lambdify((s, k, p, v, a, j), full, mods)
    return out


@lru_cache(maxsize=None)
def lut_functions():
    """(hermite(y0, dy, m0, m1, th), lerp(y0, dy, th)) as numpy functions."""
    return (sp.lambdify((y0, dy, m0, m1, th), hermite(), "numpy"),
            sp.lambdify((y0, dy, th), LERP, "numpy"))


def ff_coefficients(motor, direction: int = 1) -> dict:
    """World-frame ff_vel, ff_acc, ff_const (V s/rad, V s^2/rad, V) of a move.

    In the move frame of a negative move C changes (model.py); in the world
    frame the torque is I a + F v + d C' (d = direction, C' the move-frame C).
    """
    fm = motor.in_move_frame(direction)
    subs = {Im: motor.inertia, Fm: motor.viscous_friction, Cm: direction * fm.constant_torque,
            Ra: motor.resistance, kt: motor.torque_constant}
    return {str(sym): float(expr.subs(subs)) for sym, expr in FF_COEFFS.items()}


def hold_voltage(motor) -> float:
    """Voltage that holds the axis at rest: only gravity loads it (Coulomb friction is static)."""
    return float(FF_COEFFS[ff_const].subs({Cm: motor.gravity_torque, Ra: motor.resistance,
                                           kt: motor.torque_constant}))


# -- C printing -----------------------------------------------------------------
USER_FUNCTIONS = {"shc": "emtraj_shc", "chc": "emtraj_chc", "sh3": "emtraj_sh3"}


class EmtrajCPrinter(C99CodePrinter):
    """C99CodePrinter that keeps the given term order and writes small powers as products."""

    def __init__(self, single: bool):
        settings = {"user_functions": dict(USER_FUNCTIONS), "order": "none"}
        if single:
            settings["type_aliases"] = {real: float32}
        super().__init__(settings)

    def _print_Pow(self, expr):
        b, e = expr.as_base_exp()
        if e.is_Integer and 2 <= int(e) <= 4:
            base = self.parenthesize(b, PRECEDENCE["Mul"], strict=False)
            return "(" + "*".join([base] * int(e)) + ")"
        if e.is_Integer and -4 <= int(e) <= -1:
            den = self._print_Pow(b ** (-e)) if int(e) < -1 else self.parenthesize(b, PRECEDENCE["Mul"])
            return f"{self._print(sp.Integer(1))}/{den}"
        return super()._print_Pow(expr)


def _function_c(printer, name, branches, args="emtraj_real x", locals_=None) -> list[str]:
    lines = [f"static emtraj_real {name}({args})", "{"]
    for var, expr in locals_ or []:
        lines.append(f"    const emtraj_real {var} = {printer.doprint(expr)};")
    for cond, expr in branches:
        if cond is True:
            lines.append(f"    return {printer.doprint(expr)};")
        else:
            body = expr
            inner = []
            if body.has(sp.Pow) and any(isinstance(t, sp.Pow) and t.base == x for t in sp.preorder_traversal(body)):
                body = body.subs(x * x, y).subs(x**2, y)
                inner = [f"        const emtraj_real y = {printer.doprint(x * x)};"]
            lines.append(f"    if ({printer.doprint(cond)}) {{")
            lines += inner
            lines.append(f"        return {printer.doprint(body)};")
            lines.append("    }")
    lines.append("}")
    return lines


def _variant(single: bool) -> list[str]:
    pr = EmtrajCPrinter(single)
    out = []
    out += _function_c(pr, "emtraj_shc", STABLE[shc])
    h = sp.Symbol("h", real=True)
    chc_expr = STABLE[chc][0][1].subs(shc(x / 2), h)
    out += _function_c(pr, "emtraj_chc", [(True, chc_expr)], locals_=[("h", shc(x / 2))])
    out += _function_c(pr, "emtraj_sh3", STABLE[sh3])
    # the arc state
    out += ["static void emtraj_arc_state(const emtraj_arc_t *arc, emtraj_real s, emtraj_ref_t *out)",
            "{",
            "    const emtraj_real k = arc->k, p = arc->p, v = arc->v, a = arc->a, j = arc->j;",
            f"    const emtraj_real x = {pr.doprint(k * s)};"]
    for sym in (S1, C2, S3, CH):
        out.append(f"    const emtraj_real {sym} = {pr.doprint(BASIS[sym])};")
    for n in STATE_NAMES:
        out.append(f"    out->{n} = {pr.doprint(STATE[n])};")
    out.append("}")
    # feed-forward voltage and lookup-table interpolation
    out += _function_c(pr, "emtraj_ff_affine", [(True, FF_AFFINE)],
                       args="emtraj_real ff_vel, emtraj_real ff_acc, emtraj_real ff_const, "
                            "emtraj_real vel, emtraj_real acc")
    out += _function_c(pr, "emtraj_hermite", [(True, hermite())],
                       args="emtraj_real y0, emtraj_real dy, emtraj_real m0, emtraj_real m1, emtraj_real th")
    out += _function_c(pr, "emtraj_lerp", [(True, LERP)],
                       args="emtraj_real y0, emtraj_real dy, emtraj_real th")
    return out


BEGIN = "/* BEGIN emtraj.codegen.symbolic: printed by `python -m emtraj.codegen.symbolic --write`; do not edit. */"
END = "/* END emtraj.codegen.symbolic */"


def c_block() -> str:
    """The generated C between BEGIN and END (both included), newline-terminated."""
    lines = [BEGIN, "#ifdef EMTRAJ_FLOAT"] + _variant(True) + ["#else /* double */"] + _variant(False)
    lines += ["#endif /* EMTRAJ_FLOAT */", END]
    return "\n".join(lines) + "\n"


def default_c_file() -> Path:
    return Path(__file__).resolve().parents[3] / "firmware" / "core" / "emtraj_traj.c"


def splice(text: str, block: str | None = None) -> str:
    """`text` with its BEGIN..END block replaced by `block` (default: c_block())."""
    block = c_block() if block is None else block
    i, e = text.find(BEGIN), text.find(END)
    if i < 0 or e < i:
        raise ValueError("no emtraj.codegen.symbolic BEGIN/END markers")
    e += len(END)
    if text[e:e + 1] == "\n":
        e += 1
    return text[:i] + block + text[e:]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m emtraj.codegen.symbolic",
                                 description="Check the arc formulas and print their C.")
    ap.add_argument("file", nargs="?", default=None, help="C file with the markers "
                    "(default firmware/core/emtraj_traj.c)")
    g = ap.add_mutually_exclusive_group()
    g.add_argument("--write", action="store_true", help="refresh the block in FILE")
    g.add_argument("--check", action="store_true", help="exit 1 when FILE's block is stale")
    g.add_argument("--prove", action="store_true", help="run the symbolic checks")
    args = ap.parse_args(argv)
    if args.prove:
        for name in check():
            print(f"ok  {name}")
        return 0
    if not (args.write or args.check):
        sys.stdout.write(c_block())
        return 0
    path = Path(args.file) if args.file else default_c_file()
    text = path.read_text(encoding="utf-8")
    new = splice(text)
    if args.check:
        if new != text:
            print(f"{path}: the emtraj.codegen.symbolic block is stale (run python -m emtraj.codegen.symbolic --write)",
                  file=sys.stderr)
            return 1
        return 0
    if new != text:
        atomic_write_text(path, new)
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
