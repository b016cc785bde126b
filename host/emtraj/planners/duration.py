"""How long a move should take: energy against duration, and the duration of least energy.

With F > 0 or C > 0 a longer move is not always cheaper: the inertial copper losses
(R a^2 of Eq. 4) fall roughly as 1/T^3, the friction work and the copper loss of the
friction torque (Q v^2, beta v, delta of Eq. 4) fall more slowly or grow with T, so the
energy of the optimal profile has a minimum over the duration T (docs/method.md, "How
long a move should take").  Just above t_min the energy falls as sqrt(T - t_min)
(the limits give way), so the scan is geometric in T.

* `sweep`: energy against duration from t_min to an upper bound, for the optimal profile
  of each accounting (the regenerative optimum with E, the dissipative optimum with
  E-hat) and for the double-S and the trapezoid (both energies).  A point where a profile
  breaks a limit or cannot be planned is kept, with its status.
* `least_energy_duration`: `[move] duration = "auto"`.  A geometric scan of SCAN_POINTS
  durations in [t_min (1 + TMIN_MARGIN), max_duration] finds the best bracket and says
  whether the scanned energy is unimodal; a bounded Brent minimisation (scipy's
  `minimize_scalar(method="bounded")`) refines the bracket around the best scanned point
  to DURATION_RTOL of the duration.  The result is never above the best scanned energy.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import minimize_scalar

from ..axis.limits import Limits, Move
from ..axis.model import Motor
from ..errors import ConfigError, EmtrajError
from ..motion.tmin import tmin as compute_tmin
from . import plan_move
from .baselines import limit_breaches

# The planners refuse duration <= t_min: the shortest duration planned is t_min (1 + this).
TMIN_MARGIN = 1e-6
# Default upper bound of the duration: this many t_min (`[move] max_duration`, `sweep --factor`).
DEFAULT_FACTOR = 10.0
# Durations of the scan that precedes the refinement of duration = "auto".
SCAN_POINTS = 25
# Tolerance of the refined least-energy duration, relative to the duration (scipy's xatol).
DURATION_RTOL = 1e-6
# Energy differences below this (relative) are ties when the scan is checked for unimodality.
UNIMODAL_RTOL = 1e-9
# Relative overshoot of a limit that counts as breaking it (the planners' own check tolerance).
LIMIT_RTOL = 1e-9
DEFAULT_POINTS = 50

# The curves of a sweep: (name, planner, accounting of its energy: True = E, False = E-hat).
OPTIMAL_CURVES = (("optimal regenerative", "regenerative", True),
                  ("optimal dissipative", "dissipative", False))
BASELINES = ("double-s", "trapezoid")


def tmin_of(limits: Limits, distance: float) -> float:
    """t_min, s, of a rest-to-rest move of this length under the limits (emtraj.motion.tmin)."""
    return compute_tmin(distance, limits.velocity, limits.acceleration, limits.jerk)


def duration_bounds(limits: Limits, distance: float, upper: float | None = None,
                    factor: float | None = None) -> tuple[float, float, float]:
    """(t_min, lowest planned duration, upper bound) of a sweep or an automatic duration.

    The upper bound is `upper` (s) when given, else `factor` (default DEFAULT_FACTOR) t_min;
    without any limit t_min is 0 and an explicit upper bound is needed."""
    if distance == 0.0:
        raise ConfigError("a zero-length move has no duration of least energy (holding costs "
                          "the gravity torque's copper loss for as long as it lasts)")
    tm = tmin_of(limits, distance)
    if upper is None:
        if tm == 0.0:
            raise ConfigError("without velocity, acceleration or jerk limits t_min is 0: give the upper "
                              "bound of the duration ([move] max_duration, or sweep --to)")
        upper = (DEFAULT_FACTOR if factor is None else factor) * tm
    lo = tm * (1.0 + TMIN_MARGIN) if tm > 0.0 else upper * 1e-3
    if not upper > lo:
        raise ConfigError(f"the upper bound of the duration, {upper:g} s, must be above t_min = {tm:.6g} s")
    return tm, lo, upper


def geometric_durations(lo: float, hi: float, n: int) -> np.ndarray:
    """n durations from lo to hi, equally spaced in log(T - t_min)-like fashion: geometric in T."""
    if n == 1:
        return np.array([lo])
    return lo * (hi / lo) ** (np.arange(n) / (n - 1))


# -- one point -----------------------------------------------------------------------------
@dataclass
class ProfilePoint:
    """One profile planned at one duration: both energies, J, or why there are none."""

    status: str  # "ok", "breaks a limit: ...", "failed: ..."
    energy_regen: float = math.nan  # J, integral of P
    energy_no_regen: float = math.nan  # J, integral of max(P, 0)

    @property
    def ok(self) -> bool:
        return self.status == "ok"

    @property
    def planned(self) -> bool:
        return not self.status.startswith("failed")

    def energy(self, regenerative: bool) -> float:
        return self.energy_regen if regenerative else self.energy_no_regen


def broken_limits(traj, planner: str) -> list[str]:
    """The limits a profile breaks, short ("velocity 130.8 > 130", "jerk unbounded > 8000"):
    `baselines.limit_breaches` at the planners' own check tolerance."""
    out = []
    for b in limit_breaches(traj, LIMIT_RTOL, unbounded_jerk=planner == "trapezoid"):
        peak = "unbounded" if b["peak"] is None else f"{b['peak']:.4g}"
        out.append(f"{b['limit']} {peak} > {b['limit_value']:g}")
    return out


def plan_point(motor: Motor, limits: Limits, move: Move, planner: str, engine: str | None = None,
               tau_a: float = 0.2) -> ProfilePoint:
    """Plan one profile at one duration; a failure is a status, not an exception."""
    try:
        traj = plan_move(motor, limits, move, planner, engine, tau_a)
    except EmtrajError as exc:
        return ProfilePoint(f"failed: {exc}")
    broken = broken_limits(traj, planner)
    status = "ok" if not broken else "breaks a limit: " + ", ".join(broken)
    return ProfilePoint(status, traj.energy(True), traj.energy(False))


# -- the sweep -------------------------------------------------------------------------------
@dataclass
class Sweep:
    """Energy against duration (see the module doc)."""

    durations: np.ndarray  # s
    curves: dict  # curve name -> list[ProfilePoint], one per duration
    accounting: dict  # curve name -> True (its energy is E) / False (E-hat) / None (both)
    tmin: float  # s
    upper: float  # s
    axis_duration: float | None  # s, the axis file's own duration
    least: dict = field(default_factory=dict)  # curve name -> DurationChoice (refined), optimal curves

    def series(self, curve: str, regenerative: bool) -> np.ndarray:
        """The curve's energies, J, in one accounting (NaN where it could not be planned)."""
        return np.array([p.energy(regenerative) for p in self.curves[curve]])

    def cheapest(self, curve: str, regenerative: bool):
        """(duration, energy) of the cheapest scanned point within the limits, or None."""
        best = None
        for t, p in zip(self.durations, self.curves[curve]):
            e = p.energy(regenerative)
            if p.ok and math.isfinite(e) and (best is None or e < best[1]):
                best = (float(t), e)
        return best


def sweep(motor: Motor, limits: Limits, start: float, end: float, upper: float | None = None,
          factor: float | None = None, points: int = DEFAULT_POINTS, engine: str | None = None,
          tau_a: float = 0.2, axis_duration: float | None = None, progress=None,
          refine: bool = True) -> Sweep:
    """Energy against duration for the optimal profiles and the baselines (module doc).

    `progress(n)` is called after each duration.  With `refine`, the least-energy duration
    of each optimal curve is refined as for duration = "auto" (`least_energy_duration`)."""
    if not (isinstance(points, int) and 2 <= points <= 100000):
        raise ConfigError(f"--points must be an integer in [2, 100000], not {points}")
    tm, lo, hi = duration_bounds(limits, end - start, upper, factor)
    ts = geometric_durations(lo, hi, points)
    curves = {name: [] for name, _, _ in OPTIMAL_CURVES}
    curves.update({b: [] for b in BASELINES})
    for t in ts:
        mv = Move(start, end, float(t))
        for name, planner, _ in OPTIMAL_CURVES:
            curves[name].append(plan_point(motor, limits, mv, planner, engine, tau_a))
        for b in BASELINES:
            curves[b].append(plan_point(motor, limits, mv, b, engine, tau_a))
        if progress is not None:
            progress(1)
    accounting = {name: regen for name, _, regen in OPTIMAL_CURVES}
    accounting.update({b: None for b in BASELINES})
    out = Sweep(ts, curves, accounting, tm, hi, axis_duration)
    if refine:
        for name, planner, regen in OPTIMAL_CURVES:
            try:
                out.least[name] = least_energy_duration(motor, limits, start, end, regen, hi, engine,
                                                        planner=planner)
            except EmtrajError as exc:
                out.least[name] = str(exc)
    return out


# -- duration = "auto" ----------------------------------------------------------------------
@dataclass
class DurationChoice:
    """The duration of least energy of one accounting in [t_min, max_duration]."""

    duration: float  # s
    energy: float  # J, in the accounting below
    regenerative: bool  # True: E (integral of P), False: E-hat (integral of max(P, 0))
    tmin: float  # s
    lower: float  # s, the lowest duration planned: t_min (1 + TMIN_MARGIN)
    upper: float  # s, max_duration
    energy_at_tmin: float  # J, at `lower`
    energy_at_upper: float  # J, at `upper`
    unimodal: bool  # the scanned energies fall, then rise (ties below UNIMODAL_RTOL ignored)
    at_bound: str  # "", "t_min" or "max_duration": the least energy is at an end of the range
    evaluations: int  # plans made
    tolerance: float = DURATION_RTOL  # relative, on the duration
    failed: int = 0  # scanned durations the planner could not plan

    def as_dict(self) -> dict:
        return {"duration_s": self.duration, "energy_J": self.energy, "regenerative": self.regenerative,
                "tmin_s": self.tmin, "lower_s": self.lower, "max_duration_s": self.upper,
                "energy_at_tmin_J": _finite(self.energy_at_tmin),
                "energy_at_max_duration_J": _finite(self.energy_at_upper),
                "unimodal": self.unimodal, "at_bound": self.at_bound or None,
                "evaluations": self.evaluations, "tolerance_rel": self.tolerance,
                "failed_scan_points": self.failed}


def _finite(x: float):
    """x, or None where the planner could not plan (JSON has no inf)."""
    return x if math.isfinite(x) else None


def is_unimodal(energies) -> bool:
    """True when the sequence falls, then rises (either part may be empty); relative ties
    below UNIMODAL_RTOL count as neither."""
    e = np.asarray([x for x in energies if math.isfinite(x)])
    if len(e) < 3:
        return True
    d = np.diff(e)
    tol = UNIMODAL_RTOL * float(np.max(np.abs(e)))
    signs = [1 if x > tol else -1 for x in d if abs(x) > tol]
    rising = False
    for s in signs:
        if s > 0:
            rising = True
        elif rising:
            return False
    return True


def least_energy_duration(motor: Motor, limits: Limits, start: float, end: float, regenerative: bool,
                          max_duration: float | None = None, engine: str | None = None,
                          planner: str | None = None, scan_points: int = SCAN_POINTS) -> DurationChoice:
    """The duration of least energy (module doc) of the optimal profile of one accounting.

    `planner` defaults to the accounting's own optimum ("regenerative" or "dissipative")."""
    planner = planner or ("regenerative" if regenerative else "dissipative")
    tm, lo, hi = duration_bounds(limits, end - start, max_duration)
    cache: dict = {}
    errors: list = []

    def energy(t: float) -> float:
        t = float(t)
        if t not in cache:
            try:
                cache[t] = plan_move(motor, limits, Move(start, end, t), planner, engine).energy(regenerative)
            except EmtrajError as exc:
                cache[t] = math.inf
                errors.append(str(exc))
        return cache[t]

    ts = geometric_durations(lo, hi, scan_points)
    es = np.array([energy(t) for t in ts])
    failed = int(np.sum(~np.isfinite(es)))
    if failed == len(es):
        raise EmtrajError(f"the {planner} planner failed at every scanned duration in [{lo:.6g}, {hi:.6g}] s "
                          f"({errors[-1]})")
    i = int(np.argmin(es))
    a, b = ts[max(i - 1, 0)], ts[min(i + 1, len(ts) - 1)]
    res = minimize_scalar(energy, bounds=(a, b), method="bounded",
                          options={"xatol": DURATION_RTOL * ts[i], "maxiter": 200})
    t_best, e_best = float(ts[i]), float(es[i])
    if math.isfinite(res.fun) and res.fun < e_best:
        t_best, e_best = float(res.x), float(res.fun)
    span = DURATION_RTOL * hi
    at_bound = "t_min" if t_best - lo <= 2 * span else ("max_duration" if hi - t_best <= 2 * span else "")
    return DurationChoice(t_best, e_best, regenerative, tm, lo, hi, float(es[0]), float(es[-1]),
                          is_unimodal(es), at_bound, len(cache), failed=failed)


def resolve_auto_duration(motor: Motor, limits: Limits, move_start: float, move_end: float,
                          regenerative: bool, max_duration: float | None) -> DurationChoice:
    """`[move] duration = "auto"` of an axis file (emtraj.planners.axisfile.axis_from_dict): the
    drive's accounting, the default engine."""
    return least_energy_duration(motor, limits, move_start, move_end, regenerative, max_duration)
