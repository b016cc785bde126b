"""One arc family for every piece of every profile, evaluated in a stable basis.

Every arc that emtraj produces satisfies the linear ODE  a'' = k^2 a  (k >= 0):

* k = 0 gives the constant-jerk polynomial arcs: jerk ramps, constant
  acceleration at the limit, cruise at constant velocity, and the optimal arc
  when F = 0 (where Eq. 17 degenerates to a parabolic velocity);
* k = lambda = sqrt(Q/R) gives the optimal (unconstrained) arc of Eq. 17-19:
  v'' = lambda^2 (v - const)  <=>  a'' = lambda^2 a;
* k = F/I gives the zero-torque coast of section 4.1 (Eq. 41-42):
  I a + F v + C = 0  =>  a' = -(F/I) a, i.e. a'' = (F/I)^2 a with j = -(F/I) a.

An arc is stored by its state at its *midpoint* (p_c, v_c, a_c, j_c), the
centred cosh/sinh basis.  With s = t - t_mid and x = k s:

    a(s) = a_c cosh(x)      + j_c S1(s)
    v(s) = v_c + a_c S1(s)  + j_c C2(s)
    p(s) = p_c + v_c s + a_c C2(s) + j_c S3(s)
    j(s) = j_c cosh(x) + a_c k^2 S1(s)

    S1 = sinh(x)/k = s shc(x),  C2 = (cosh x - 1)/k^2 = s^2 chc(x),
    S3 = (sinh x - x)/k^3 = s^3 sh3(x)

shc, chc and sh3 are entire functions computed without cancellation:
chc(x) = shc(x/2)^2 / 2, and sh3 by its Taylor series for |x| < 1.  Centring
halves the largest exponent and keeps each term bounded by about the arc's
own peak, so the formula holds in float32 both for the lab axis (k t ~ 0.2,
where A e^{kt} + B e^{-kt} would cancel) and for the numerical case
(k t ~ 10).  The same formulas are printed into C by `emtraj.codegen.symbolic`.

Stiff arcs (k h > 700) do not fit that basis in double: about the centre of a
long optimal arc the acceleration is ~ e^{-k h} of its value at the ends
(below double's range for k h > 745) while cosh(k h) overflows, and only the
product, the state at the ends, is moderate.  Such an arc's centre state is
held scaled, a_c = A e^{-E}, j_c = J e^{-E} (`Arc.scale` = E, `basis`), and the
arc is never handed on whole: `Arc.span` cuts it into pieces short enough for
the plain basis (E = 0), each from the scaled state at its own midpoint.
Every arc that leaves a planner has E = 0.
"""
from __future__ import annotations

import enum
import math
from dataclasses import dataclass

import numpy as np

# Taylor coefficients of sh3(x) = (sinh x - x)/x^3 = sum x^(2n) / (2n+3)!
# Truncated after x^16: at |x| = 1 the first omitted term is 1/21! ~ 2e-20.
SH3_SERIES = tuple(1.0 / math.factorial(2 * n + 3) for n in range(9))
SH3_SERIES_RADIUS = 1.0


class ArcKind(enum.StrEnum):
    """What an arc does, in the move frame.  Each member is its name as a string (it compares,
    hashes and formats as that string), and its place in this list is its C code (`code`: the
    kind of emtraj_arc_t in the C planner and in the generated tables): append, never reorder."""

    HOLD = "hold"            # at rest (a zero-length move)
    JERK_UP = "jerk_up"      # constant positive jerk (+jlim in the planners)
    JERK_DOWN = "jerk_down"  # constant negative jerk (-jlim in the planners)
    ACCEL = "accel"          # constant positive acceleration, zero jerk
    DECEL = "decel"          # constant negative acceleration, zero jerk
    OPTIMAL = "optimal"      # the unconstrained optimal arc (Eq. 17-19)
    CRUISE = "cruise"        # constant velocity
    COAST = "coast"          # zero torque (section 4.1, Eq. 41-42)
    SHORT = "short"          # zero armature voltage: the shorted motor brakes itself

    @property
    def code(self) -> int:
        """The C code of the kind (EMTRAJ_ARC_<NAME>, EMTRAJ_PLAN_ARC_<NAME>)."""
        return _ARC_KIND_CODES[self]

    @property
    def zero_power(self) -> bool:
        """No electric power on the arc: zero torque (coast) or zero voltage (short), so
        P = tau v_a/kt = 0 exactly and the arc costs nothing with or without regeneration."""
        return self in (ArcKind.COAST, ArcKind.SHORT)

    @property
    def braking(self) -> bool:
        """A kind the dissipative planner's members brake with (coast, short, jerk down,
        deceleration): in a member, the first such arc after the optimal arc starts its braking
        part, where the power may change sign (a jerk down inside a baseline's acceleration is
        not braking: the property names the kind, the member decides)."""
        return self in (ArcKind.COAST, ArcKind.JERK_DOWN, ArcKind.DECEL, ArcKind.SHORT)

    @property
    def mirrored(self) -> ArcKind:
        """The kind under time reversal (`profile.mirror_arc`): accel and decel swap."""
        return {ArcKind.ACCEL: ArcKind.DECEL, ArcKind.DECEL: ArcKind.ACCEL}.get(self, self)


_ARC_KIND_CODES = {kind: code for code, kind in enumerate(ArcKind)}
# The kind names in code order (the values of ArcKind, for callers that index by code).
ARC_KINDS = tuple(kind.value for kind in ArcKind)
# The code of any other kind (EMTRAJ_ARC_OTHER): no planner produces one.
ARC_KIND_OTHER = 255
# The kinds with each property, for an arc whose kind may be a plain string or a kind no planner
# has (the referee's): `arc.kind in ZERO_POWER_KINDS`.
ZERO_POWER_KINDS = frozenset(kind for kind in ArcKind if kind.zero_power)
BRAKING_KINDS = frozenset(kind for kind in ArcKind if kind.braking)


def shc(x: float) -> float:
    """sinh(x)/x."""
    return math.sinh(x) / x if x != 0.0 else 1.0


def chc(x: float) -> float:
    """(cosh(x) - 1)/x^2, as shc(x/2)^2/2 (no cancellation)."""
    h = shc(0.5 * x)
    return 0.5 * h * h


_C0, _C1, _C2, _C3, _C4, _C5, _C6, _C7, _C8 = SH3_SERIES


def sh3(x: float) -> float:
    """(sinh(x) - x)/x^3 (the series by Horner's rule, written out: this is on the planners'
    hot path, and a loop costs three times as much)."""
    if -SH3_SERIES_RADIUS < x < SH3_SERIES_RADIUS:
        x2 = x * x
        return (((((((_C8 * x2 + _C7) * x2 + _C6) * x2 + _C5) * x2 + _C4) * x2 + _C3) * x2 + _C2) * x2
                + _C1) * x2 + _C0
    return (math.sinh(x) - x) / (x * x * x)


# Above this k h an arc's centre state is held scaled by e^{-E} (module doc), E = k h:
# cosh(k h) and e^{-k h} are then still far inside double's range (e^{+-709}).
SCALE_FROM_KH = 300.0


def centre_scale(k: float, h: float) -> float:
    """E for an arc whose acceleration is zero h from its ends (0 unless k h > SCALE_FROM_KH)."""
    x = k * h
    return x if x > SCALE_FROM_KH else 0.0


def basis(k: float, s: float, E: float = 0.0):
    """(cosh x, S1, C2, S3) at x = k s, each times e^{-E} (module doc).

    E = 0 is the plain, cancellation-free basis.  For E > 0 (only on arcs with
    k h > SCALE_FROM_KH, so k > 0) the exponentials are formed as e^{+-|x| - E}:
    the terms in e^{-E} that (cosh x - 1) and (sinh x - x) subtract are then
    negligible wherever the result is not.  e^{|x| - E} carries the rounding of its
    argument, E eps relative: the conditioning of the arc itself in time (k h eps)."""
    x = k * s
    if E == 0.0:  # shc(x) and chc(x) written out (the planners' hot path): the same operations
        xh = 0.5 * x
        if xh != 0.0:
            h = math.sinh(xh) / xh  # shc(x/2)
            return math.cosh(x), s * (math.sinh(x) / x), s * s * (0.5 * h * h), s * s * s * sh3(x)
        return math.cosh(x), s, s * s * 0.5, s * s * s * sh3(x)
    ep, em = math.exp(abs(x) - E), math.exp(-abs(x) - E)
    ch, sh, e = 0.5 * (ep + em), math.copysign(0.5 * (ep - em), x), math.exp(-E)
    return ch, sh / k, (ch - e) / (k * k), (sh - x * e) / (k * k * k)


# Series of q(x) = (3 + shc(2x) - 4 shc(x))/x^4 = sum_{n>=2} (4^n - 4)/(2n+1)! x^(2n-4)
# and r(x) = (1 + shc(2x) - 2 shc(x))/x^2 = sum_{n>=1} (4^n - 2)/(2n+1)! x^(2n-2),
# used below |x| < 1 (first omitted terms < 1e-17 relative).
Q4_SERIES = tuple((4.0 ** n - 4.0) / math.factorial(2 * n + 1) for n in range(2, 16))
R2_SERIES = tuple((4.0 ** n - 2.0) / math.factorial(2 * n + 1) for n in range(1, 15))


def _series(coeffs, x2):
    acc = 0.0
    for c in reversed(coeffs):
        acc = acc * x2 + c
    return acc


# The longest half-arc k h integrated in closed form at once (`Arc.regen_energy`).
ENERGY_MAX_KH = 300.0


def arc_integrals(k: float, h: float):
    """Integrals over s in [-h, h] of the basis products of an arc (even parts only).

    Returns (I_ch, I_ch2, I_S1S1, I_C2, I_C2C2, I_chC2) = the integrals of cosh(ks),
    cosh^2, S1^2, C2, C2^2 and cosh*C2, all without cancellation.
    """
    x = k * h
    I_ch = 2.0 * h * shc(x)
    I_ch2 = h * (1.0 + shc(2.0 * x))
    I_S1S1 = 4.0 * h ** 3 * sh3(2.0 * x)
    I_C2 = 2.0 * h ** 3 * sh3(x)
    if abs(x) < 1.0:
        x2 = x * x
        q, r = _series(Q4_SERIES, x2), _series(R2_SERIES, x2)
    else:
        q = (3.0 + shc(2.0 * x) - 4.0 * shc(x)) / x ** 4
        r = (1.0 + shc(2.0 * x) - 2.0 * shc(x)) / (x * x)
    I_C2C2 = h ** 5 * q
    I_chC2 = h ** 3 * r
    return I_ch, I_ch2, I_S1S1, I_C2, I_C2C2, I_chC2


def real_quadratic_roots(c2, c1, c0):
    """Real roots of c2 x^2 + c1 x + c0 (the stable form, no cancellation; linear if c2 = 0)."""
    if c2 == 0.0:
        return [-c0 / c1] if c1 != 0.0 else []
    disc = c1 * c1 - 4.0 * c2 * c0
    if disc < 0.0:
        return []
    q = -0.5 * (c1 + math.copysign(math.sqrt(disc), c1))
    roots = [q / c2]
    if q != 0.0:
        roots.append(c0 / q)
    return roots


def log_positive_quadratic_roots(c2, c1, c0, log_eps=0.0):
    """log w of the positive real roots w of c2 w^2 + c1 w + c0 e^{log_eps} (as in
    `real_quadratic_roots`; log_eps << 0 keeps the small root's log when it underflows)."""
    c0e = c0 * math.exp(log_eps)
    if c2 == 0.0:
        return [math.log(-c0 / c1) + log_eps] if c1 != 0.0 and -c0 / c1 > 0.0 else []
    disc = c1 * c1 - 4.0 * c2 * c0e
    if disc < 0.0:
        return []
    q = -0.5 * (c1 + math.copysign(math.sqrt(disc), c1))
    out = [math.log(q / c2)] if q / c2 > 0.0 else []
    if q != 0.0 and c0 / q > 0.0:
        out.append(math.log(c0 / q) + log_eps)
    return out


def shc_v(x):
    x = np.asarray(x, dtype=float)
    safe = np.where(x == 0.0, 1.0, x)
    return np.where(x == 0.0, 1.0, np.sinh(safe) / safe)


def chc_v(x):
    h = shc_v(0.5 * np.asarray(x, dtype=float))
    return 0.5 * h * h


def sh3_v(x):
    x = np.asarray(x, dtype=float)
    x2 = x * x
    series = np.zeros_like(x)
    for c in reversed(SH3_SERIES):
        series = series * x2 + c
    big = np.abs(x) >= SH3_SERIES_RADIUS
    safe = np.where(big, x, 1.0)
    direct = (np.sinh(safe) - safe) / (safe * safe * safe)
    return np.where(big, direct, series)


def basis_v(k: float, s):
    """`basis` with E = 0 on an array of local times s: (cosh x, S1, C2, S3) at x = k s."""
    s = np.asarray(s, dtype=float)
    x = k * s
    return np.cosh(x), s * shc_v(x), s * s * chc_v(x), s * s * s * sh3_v(x)


@dataclass(frozen=True)
class Arc:
    """One piece of a profile (see module doc).  SI units, world frame."""

    kind: ArcKind  # what the arc does (move frame); a plain string of the same value also works
    t0: float  # start time, s
    duration: float  # s
    k: float  # rate of the arc, 1/s (0 for polynomial arcs)
    p: float  # position at the midpoint, rad
    v: float  # velocity at the midpoint, rad/s
    a: float  # acceleration at the midpoint, rad/s^2
    j: float  # jerk at the midpoint, rad/s^3
    scale: float = 0.0  # E: a and j above are held times e^{E} (stiff-arc probes only, see `span`)

    @property
    def t_mid(self) -> float:
        return self.t0 + 0.5 * self.duration

    @property
    def t1(self) -> float:
        return self.t0 + self.duration

    def state(self, s: float):
        """(p, v, a, j) at local time s from the midpoint (scalar)."""
        ch, S1, C2, S3 = basis(self.k, s, self.scale)
        return (self.p + self.v * s + self.a * C2 + self.j * S3,
                self.v + self.a * S1 + self.j * C2,
                self.a * ch + self.j * S1,
                self.j * ch + self.a * self.k * self.k * S1)

    def state_v(self, s):
        """Vectorised `state` (plain arcs: a scaled one is cut by `span` first)."""
        if self.scale != 0.0:
            raise ValueError("a scaled (stiff) arc is a probe: cut it with Arc.span")
        s = np.asarray(s, dtype=float)
        ch, S1, C2, S3 = basis_v(self.k, s)
        return (self.p + self.v * s + self.a * C2 + self.j * S3,
                self.v + self.a * S1 + self.j * C2,
                self.a * ch + self.j * S1,
                self.j * ch + self.a * self.k * self.k * S1)

    def regen_energy(self, coef) -> float:
        """Closed-form integral of P (Eq. 4) over the arc, J (odd terms vanish about s = 0).

        An arc longer than ENERGY_MAX_KH (k h) is summed over pieces: the integrals hold
        cosh(2 k h), which overflows for k h > 355, while the states at the pieces'
        midpoints need only cosh(k s), |k s| <= k h."""
        h = 0.5 * self.duration
        if self.k * h > ENERGY_MAX_KH or self.scale != 0.0:
            return sum(piece.regen_energy(coef) for piece in self.span(self.kind, 0.0, -h, self.duration))
        I_ch, I_ch2, I_S1S1, I_C2, I_C2C2, I_chC2 = arc_integrals(self.k, h)
        vc, ac, jc = self.v, self.a, self.j
        int_a2 = ac * ac * I_ch2 + jc * jc * I_S1S1
        int_v2 = vc * vc * 2.0 * h + ac * ac * I_S1S1 + jc * jc * I_C2C2 + 2.0 * vc * jc * I_C2
        int_va = vc * ac * I_ch + ac * jc * (I_S1S1 + I_chC2)
        int_v = 2.0 * vc * h + jc * I_C2
        int_a = ac * I_ch
        return (coef.R * int_a2 + coef.Q * int_v2 + coef.alpha * int_va + coef.beta * int_v
                + coef.gamma * int_a + coef.delta * 2.0 * h)

    def span(self, kind: ArcKind, t0: float, s0: float, duration: float, max_kx: float | None = None):
        """This arc over its local times [s0, s0 + duration], placed at time t0, as plain arcs
        (E = 0) of k d <= max_kx each: equal pieces, each built from the state at its midpoint.
        By default max_kx = 2 ENERGY_MAX_KH, so that each piece integrates in closed form."""
        if max_kx is None:
            max_kx = 2.0 * ENERGY_MAX_KH
        n = max(1, math.ceil(self.k * duration / max_kx))
        d = duration / n
        return [Arc(kind, t0 + i * d, d, self.k, *self.state(s0 + (i + 0.5) * d)) for i in range(n)]

    def start_state(self):
        return self.state(-0.5 * self.duration)

    def end_state(self):
        return self.state(0.5 * self.duration)

    def interior_extrema(self):
        """Local times s in the open arc where |v|, |a| or |j| may peak.

        v and j are stationary where a = 0 (v' = a, j' = k^2 a); a is
        stationary where j = 0.  With x = k s:  a = 0  <=>  tanh(x) = -k a_c / j_c
        and j = 0  <=>  tanh(x) = -j_c / (k a_c).  For k = 0, a is linear and
        v is stationary at s = -a_c / j_c.
        """
        h = 0.5 * self.duration
        out = []
        if self.k == 0.0:
            if self.j != 0.0:
                out.append(-self.a / self.j)
        else:
            if self.j != 0.0:
                r = -self.k * self.a / self.j
                if abs(r) < 1.0:
                    out.append(math.atanh(r) / self.k)
            if self.a != 0.0:
                r = -self.j / (self.k * self.a)
                if abs(r) < 1.0:
                    out.append(math.atanh(r) / self.k)
        return [s for s in out if -h < s < h]


def decay_state(k, p, v, a, s):
    """State s after the start of a decaying arc (a' = -k a: coast, short), exactly.

    a = a0 e^{-x}, v = v0 + a0 s E1, p = p0 + v0 s + a0 s^2 E2 with x = k s,
    E1 = (1 - e^{-x})/x, E2 = (x - 1 + e^{-x})/x^2, by expm1 (series below 1e-4).
    Evaluating from the start in the centred basis would cost eps e^{x} of the
    start state: a0 cosh x and -a0 sinh x cancel down to a0 e^{-x}.
    """
    x = k * s
    if x < 1e-4:
        e1 = 1.0 - x / 2.0 + x * x / 6.0
        e2 = 0.5 - x / 6.0 + x * x / 24.0
    else:
        em = -math.expm1(-x)  # 1 - e^{-x}
        e1 = em / x
        e2 = (x - em) / (x * x)
    ae = a * math.exp(-x)
    return p + v * s + a * s * s * e2, v + a * s * e1, ae, -k * ae


def arc_from_start(kind: ArcKind, t0: float, duration: float, k: float,
                   p0: float, v0: float, a0: float, j0: float) -> Arc:
    """Build an arc from its start state (moves the state to the midpoint)."""
    h = 0.5 * duration
    if k > 0.0 and j0 == -k * a0:
        pm, vm, am, jm = decay_state(k, p0, v0, a0, h)
    else:
        pm, vm, am, jm = Arc(kind, t0, duration, k, p0, v0, a0, j0).state(h)
    return Arc(kind, t0, duration, k, pm, vm, am, jm)
