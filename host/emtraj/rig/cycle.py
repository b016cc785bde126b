"""Machine cycles: moves and dwells in a fixed cycle time, with the time split for least energy.

A cycle file is an axis file whose [move] section is replaced by [cycle]:

    [cycle]
    start = 0.0          # rad, where the cycle starts
    cycle_time = 12.0    # s, moves + dwells (+ idle time, see below)
    [[cycle.step]]
    to = 230.0           # a move to this position (rad); optional name = "place"
    [[cycle.step]]
    dwell = 0.5          # hold still this long (s)

The allocation (docs/method.md, "Machine cycles") minimises the cycle's energy

    J(t_1..t_n, t_idle) = sum_i E_i(t_i) + P_hold (sum of dwells + t_idle),
    sum_i t_i + t_idle = T_avail = cycle_time - sum of dwells,  t_i > t_min_i,  t_idle >= 0,

where E_i is the energy of move i's optimal profile (in the drive's accounting) and
P_hold = Ra G^2/kt^2 is the copper loss of holding against gravity (0 without it).  Its
optimality conditions are equal marginal energy: dE_i/dt_i = mu for every move, with
mu = P_hold when idle time is left over (t_idle > 0) and mu < P_hold when the moves use
the whole time.  mu is found by a bracketed root (brentq) of sum_i t_i(mu) = T_avail, where
t_i(mu) minimises E_i(t) - mu t.  Each E_i is known through NODES plans at durations
geometric in t - t_min (dE/dt is unbounded at t_min: E falls as sqrt(t - t_min) there),
interpolated by a cubic spline in log(t - t_min) (of asinh(E/s), `Surrogate`); the
allocation's energies are then planned exactly.  Moves of the same displacement share
their plans.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
from scipy.optimize import brentq

from ..axis.config import Axis, _check_value, read_toml
from ..axis.limits import Move
from ..errors import ConfigError, EmtrajError
from ..motion.arcs import Arc, ArcKind
from ..motion.profile import hold_trajectory
from ..motion.trajectory import Trajectory, switch_times
from ..planners import plan_move, planner_name
from ..planners.axisfile import axis_from_dict
from ..planners.duration import TMIN_MARGIN, tmin_of
from .logfile import read_log
from .sim import DEFAULT_HOLD, simulate

# Plans per distinct move for the energy-against-duration spline of the allocation.
NODES = 12
# Refinement: after a first allocation, LOCAL_NODES more plans per distinct move within
# +-LOCAL_SPAN of its duration in log(t - t_min), then the allocation again (REFINEMENTS times).
LOCAL_NODES = 5
LOCAL_SPAN = 0.25
REFINEMENTS = 2
# Points of the dense grid on which E_i(t) - mu t is minimised over each move's range.
DENSE = 2000
# Tolerance of the common multiplier's root, relative to the moves' long-duration energies over
# the time available (a power, W).
MU_RTOL = 1e-12
CYCLE_KEYS = ("start", "cycle_time", "step")
STEP_KEYS = ("to", "dwell", "name")


@dataclass
class Step:
    kind: str  # "move" or "dwell"
    index: int  # 1-based, in the file's order
    name: str
    start: float  # rad, the position at the step's start
    end: float  # rad, the position at its end (a dwell's is its start)
    dwell: float = 0.0  # s, dwells only

    @property
    def distance(self) -> float:
        return self.end - self.start

    def label(self) -> str:
        what = (f"move {self.start:g} -> {self.end:g} rad" if self.kind == "move"
                else f"dwell at {self.start:g} rad")
        return f"{self.index} {self.name + ': ' if self.name else ''}{what}"


@dataclass
class Cycle:
    axis: Axis  # the axis, with [move] = start -> last position in cycle_time (the generated params)
    start: float  # rad
    cycle_time: float  # s
    steps: list
    path: Path | None = None

    @property
    def moves(self) -> list:
        return [s for s in self.steps if s.kind == "move"]

    @property
    def dwell_time(self) -> float:
        return sum(s.dwell for s in self.steps if s.kind == "dwell")

    @property
    def closed(self) -> bool:
        """The cycle returns to its start, so that it can repeat."""
        return self.steps[-1].end == self.start


def is_cycle_data(data) -> bool:
    return isinstance(data, dict) and "cycle" in data


def is_cycle_file(path) -> bool:
    """True when the file has a [cycle] section (a readable TOML file; otherwise False and the
    axis loader reports the problem)."""
    try:
        data, _ = read_toml(path)
    except ConfigError:
        return False
    return is_cycle_data(data)


def load_cycle(path) -> Cycle:
    data, raw = read_toml(path)
    return cycle_from_dict(data, raw, Path(path))


def cycle_from_dict(data: dict, source: bytes = b"", path: Path | None = None) -> Cycle:
    """Validate a cycle document (module doc); ConfigError with one line on any problem."""
    if not is_cycle_data(data):
        raise ConfigError("a cycle file needs a [cycle] section")
    if "move" in data:
        raise ConfigError("a cycle file describes its moves in [[cycle.step]]: drop the [move] section")
    cyc = data["cycle"]
    if not isinstance(cyc, dict):
        raise ConfigError("[cycle] must be a table")
    for key in cyc:
        if key not in CYCLE_KEYS:
            raise ConfigError(f"unknown key '{key}' in [cycle] (known: {', '.join(CYCLE_KEYS)})")
    for key in ("start", "cycle_time", "step"):
        if key not in cyc:
            raise ConfigError(f"missing key '{key}' in [cycle]"
                              + (" (the [[cycle.step]] entries)" if key == "step" else ""))
    start = _check_value("cycle", "start", "real", cyc["start"])
    cycle_time = _check_value("cycle", "cycle_time", "pos", cyc["cycle_time"])
    raw_steps = cyc["step"]
    if not isinstance(raw_steps, list) or not all(isinstance(s, dict) for s in raw_steps):
        raise ConfigError("[cycle] step must be an array of tables ([[cycle.step]])")
    steps, pos = [], start
    for i, st in enumerate(raw_steps, 1):
        where = f"[[cycle.step]] {i}"
        for key in st:
            if key not in STEP_KEYS:
                raise ConfigError(f"unknown key '{key}' in {where} (known: {', '.join(STEP_KEYS)})")
        if ("to" in st) == ("dwell" in st):
            raise ConfigError(f"{where} needs exactly one of 'to' (a move) and 'dwell' (a hold)")
        name = st.get("name", "")
        if not isinstance(name, str):
            raise ConfigError(f"{where} name must be a string")
        if "to" in st:
            to = _check_value(f"cycle.step {i}", "to", "real", st["to"])
            if to == pos:
                raise ConfigError(f"{where} moves to {to:g} rad, where the axis already is: use a dwell")
            steps.append(Step("move", i, name, pos, to))
            pos = to
        else:
            d = _check_value(f"cycle.step {i}", "dwell", "nonneg", st["dwell"])
            steps.append(Step("dwell", i, name, pos, pos, d))
    if not any(s.kind == "move" for s in steps):
        raise ConfigError("a cycle needs at least one move ([[cycle.step]] with 'to')")
    axis_data = {k: v for k, v in data.items() if k != "cycle"}
    axis_data["move"] = {"start": start, "end": pos, "duration": cycle_time}
    axis = axis_from_dict(axis_data, source, path)
    cycle = Cycle(axis, start, cycle_time, steps, path)
    dwell = cycle.dwell_time
    tmins = [tmin_of(axis.limits, m.distance) for m in cycle.moves]
    if dwell + sum(tmins) >= cycle_time:
        parts = " + ".join(f"{t:.4g}" for t in tmins)
        raise ConfigError(f"[cycle] cycle_time {cycle_time:g} s is not above the dwells ({dwell:g} s) plus "
                          f"the moves' t_min ({parts} = {sum(tmins):.6g} s) under the limits")
    return cycle


# -- energies ------------------------------------------------------------------------------------
class MoveEnergy:
    """E(t) of the optimal profile of one displacement, memoised (positions do not matter)."""

    def __init__(self, axis: Axis, distance: float, planner: str, regenerative: bool, engine=None):
        self.axis, self.distance, self.planner, self.regenerative, self.engine = (
            axis, distance, planner, regenerative, engine)
        self.tmin = tmin_of(axis.limits, distance)
        self.cache: dict = {}

    def plan(self, start: float, t: float) -> Trajectory:
        return plan_move(self.axis.motor, self.axis.limits, Move(start, start + self.distance, t),
                         self.planner, self.engine, self.axis.tau_a)

    def __call__(self, t: float) -> float:
        t = float(t)
        if t not in self.cache:
            try:
                self.cache[t] = self.plan(0.0, t).energy(self.regenerative)
            except EmtrajError:
                self.cache[t] = math.nan
        return self.cache[t]


class Surrogate:
    """E(t) on [lo, hi] from NODES plans: a cubic spline in x = log(t - t_min) (module doc) of
    y = asinh(E / s), E = s sinh(y), with s the largest |E| of the longer half of the durations:
    y is E/s where E is of the order of its long-duration values (zero crossings stay smooth)
    and log-like where E climbs by orders of magnitude towards a t_min of 0, where a spline of E
    itself would ring."""

    def __init__(self, energy: MoveEnergy, hi: float, nodes: int = NODES):
        tm = energy.tmin
        lo = tm * (1.0 + TMIN_MARGIN) if tm > 0.0 else hi * 1e-4
        self.tmin, self.lo, self.hi = tm, lo, hi
        self.energy = energy
        d = (lo - tm) * ((hi - tm) / (lo - tm)) ** (np.arange(nodes) / (nodes - 1))
        self.d = np.array([])
        self._fit(d)

    def _fit(self, d_new) -> None:
        from scipy.interpolate import CubicSpline  # about 0.25 s of import: only allocation pays it
        tm = self.tmin
        d = np.unique(np.concatenate([self.d, d_new]))
        e = np.array([self.energy(tm + di) for di in d])
        ok = np.isfinite(e)
        if ok.sum() < 4:
            raise EmtrajError(f"the {self.energy.planner} planner failed on {len(d) - ok.sum()} of {len(d)} "
                              f"durations of the move of {self.energy.distance:g} rad in "
                              f"[{self.lo:.6g}, {self.hi:.6g}] s")
        self.d = d
        self.x = np.log(d[ok])
        self.e = e[ok]
        long = np.abs(self.e[self.x >= np.median(self.x)])
        self.scale = float(np.max(long)) if np.max(long) > 0.0 else 1.0  # J
        self.spline = CubicSpline(self.x, np.arcsinh(self.e / self.scale))
        self.dense_x = np.linspace(self.x[0], self.x[-1], DENSE)
        self.dense_t = tm + np.exp(self.dense_x)
        self.dense_e = self.value(self.dense_x)
        self.dense_slope = self.dvalue(self.dense_x) / np.exp(self.dense_x)

    def value(self, x):
        """E, J, at x = log(t - t_min)."""
        return self.scale * np.sinh(self.spline(x))

    def dvalue(self, x):
        """dE/dx, J."""
        return self.scale * np.cosh(self.spline(x)) * self.spline(x, 1)

    def refine(self, t: float, nodes: int = LOCAL_NODES) -> None:
        """Add `nodes` plans within LOCAL_SPAN (in log(t - t_min)) of t, where the allocation landed."""
        d0 = t - self.tmin
        d = d0 * np.exp(np.linspace(-LOCAL_SPAN, LOCAL_SPAN, nodes))
        self._fit(d[(d >= self.lo - self.tmin) & (d <= self.hi - self.tmin)])

    def slope(self, t: float) -> float:
        """dE/dt at t, J/s."""
        x = math.log(t - self.tmin)
        return float(self.dvalue(x)) / (t - self.tmin)

    def best(self, mu: float) -> float:
        """argmin over [lo, hi] of E(t) - mu t (the duration whose marginal energy is mu)."""
        f = self.dense_e - mu * self.dense_t
        k = int(np.argmin(f))
        if k == 0 or k == DENSE - 1:
            return float(self.dense_t[k])

        def g(x):  # d/dx (E - mu t), t = tmin + e^x
            return float(self.dvalue(x)) - mu * math.exp(x)
        a, b = self.dense_x[k - 1], self.dense_x[k + 1]
        if g(a) < 0.0 < g(b):
            return self.tmin + math.exp(brentq(g, a, b, xtol=1e-14, rtol=1e-14))
        return float(self.dense_t[k])


@dataclass
class Allocation:
    """Durations of every step, the energies and the comparison (module doc)."""

    cycle: Cycle
    regenerative: bool
    planner: str
    durations: list  # s, one per step (a dwell's own)
    energies: list  # J, one per step (a move's planned energy, a dwell's holding energy)
    tmins: list  # s, per step (0 for dwells)
    marginal: list  # J/s, dE/dt per move step at its duration (None for dwells)
    idle: float  # s, time left over, held at the end of the cycle
    hold_power: float  # W, P_hold
    mu: float  # J/s, the common marginal energy
    total: float  # J, the cycle's energy
    equal: dict | None  # {"durations", "total"} with equal move durations, or None when infeasible
    slack: dict  # {"durations", "total"}: every move at t_min plus an equal share of the slack
    plans: int  # plans made
    method: str = ""
    notes: list = field(default_factory=list)

    def saving(self, other: dict | None) -> float | None:
        """%, of this allocation against another's total."""
        return None if other is None else 100.0 * (1.0 - self.total / other["total"])

    def as_dict(self) -> dict:
        steps = []
        for s, t, e, tm, m in zip(self.cycle.steps, self.durations, self.energies, self.tmins, self.marginal):
            steps.append({"index": s.index, "name": s.name, "kind": s.kind, "start_rad": s.start,
                          "end_rad": s.end, "duration_s": t, "energy_J": e,
                          "tmin_s": tm if s.kind == "move" else None,
                          "marginal_J_per_s": m})
        return {"cycle_time_s": self.cycle.cycle_time, "regenerative": self.regenerative,
                "planner": self.planner,
                "steps": steps, "idle_s": self.idle, "hold_power_W": self.hold_power, "mu_J_per_s": self.mu,
                "energy_J": self.total, "closed": self.cycle.closed,
                "equal_durations": self.equal, "tmin_plus_equal_slack": self.slack,
                "saving_vs_equal_pct": self.saving(self.equal),
                "saving_vs_tmin_slack_pct": self.saving(self.slack),
                "plans": self.plans, "method": self.method, "notes": self.notes}


def hold_power(axis: Axis, planner: str, regenerative: bool) -> float:
    """P_hold, W: the energy of a one-second hold (emtraj.motion.profile.hold_trajectory: gravity only)."""
    mv = Move(0.0, 0.0, 1.0)
    return hold_trajectory(axis.motor, axis.limits, mv, planner).energy(regenerative)


def move_energies(cycle: Cycle, regenerative: bool, engine=None) -> tuple[str, dict]:
    """The planner and one MoveEnergy per distinct displacement."""
    planner = planner_name(cycle.axis, regenerative)
    out = {}
    for m in cycle.moves:
        if m.distance not in out:
            out[m.distance] = MoveEnergy(cycle.axis, m.distance, planner, regenerative, engine)
    return planner, out


def cycle_energy(cycle: Cycle, move_durations, energies: dict, p_hold: float, idle: float = 0.0) -> float:
    """The cycle's energy, J, for given move durations (in the order of the moves) and idle time."""
    total = sum(energies[m.distance](t) for m, t in zip(cycle.moves, move_durations))
    return total + p_hold * (cycle.dwell_time + idle)


def allocate(cycle: Cycle, regenerative: bool | None = None, engine=None, nodes: int = NODES) -> Allocation:
    """Split the cycle time among the moves for least energy (module doc)."""
    regen = cycle.axis.regenerative if regenerative is None else regenerative
    planner, energies = move_energies(cycle, regen, engine)
    p_hold = hold_power(cycle.axis, planner, regen)
    moves = cycle.moves
    t_avail = cycle.cycle_time - cycle.dwell_time
    tmins = [energies[m.distance].tmin for m in moves]
    # each move's range: up to the time the others leave it at their t_min
    sur = {}
    for d, en in energies.items():
        others = sum(tmins) - en.tmin
        sur[d] = Surrogate(en, t_avail - others, nodes)

    def durations(mu):
        return [sur[m.distance].best(mu) for m in moves]

    def excess(mu):
        return sum(durations(mu)) - t_avail

    def solve():
        """(mu, move durations, idle time, note) on the current surrogates."""
        if excess(p_hold) <= 0.0:
            ts = durations(p_hold)
            return p_hold, ts, t_avail - sum(ts), ""
        mu_lo = min(float(np.min(s.dense_slope)) for s in sur.values()) - 1.0
        power = max(s.scale for s in sur.values()) / t_avail  # W, the moves' energies over the cycle
        mu = brentq(excess, mu_lo, p_hold, xtol=MU_RTOL * power, rtol=4 * np.finfo(float).eps, maxiter=400)
        ts = durations(mu)
        gap = t_avail - sum(ts)
        note = ""
        if abs(gap) > 1e-9 * t_avail:  # a jump in t_i(mu) (E_i not convex there): share the gap
            note = (f"the durations jump at the multiplier (a move's energy is not strictly convex there): "
                    f"{gap:.3g} s shared among the moves")
        room = [t - sur[m.distance].lo for t, m in zip(ts, moves)]
        return mu, [t + gap * r / sum(room) for t, r in zip(ts, room)], 0.0, note

    mu, ts, idle, note = solve()
    for _ in range(REFINEMENTS):  # more plans where the moves landed, then again
        for d in sur:
            for t in sorted({t for m, t in zip(moves, ts) if m.distance == d}):
                sur[d].refine(t)
        mu, ts, idle, note = solve()
    notes = [note] if note else []
    e_moves = [energies[m.distance](t) for m, t in zip(moves, ts)]
    if not all(math.isfinite(e) for e in e_moves):
        bad = [m.label() for m, e in zip(moves, e_moves) if not math.isfinite(e)]
        raise EmtrajError(f"the {planner} planner failed at the allocated duration of {', '.join(bad)}")
    total = sum(e_moves) + p_hold * (cycle.dwell_time + idle)

    def baseline(move_ts):
        return {"durations": move_ts, "total": cycle_energy(cycle, move_ts, energies, p_hold)}

    n = len(moves)
    equal = None
    if all(t_avail / n > tm for tm in tmins):
        equal = baseline([t_avail / n] * n)
        if not math.isfinite(equal["total"]):
            equal = None
    else:
        notes.append("equal durations are infeasible: a move's t_min is above cycle time / moves")
    slack_each = (t_avail - sum(tmins)) / n
    slack = baseline([tm + slack_each for tm in tmins])
    steps_t, steps_e, steps_tmin, steps_mu = [], [], [], []
    it = iter(zip(ts, e_moves, tmins))
    for s in cycle.steps:
        if s.kind == "move":
            t, e, tm = next(it)
            steps_t.append(t)
            steps_e.append(e)
            steps_tmin.append(tm)
            steps_mu.append(sur[s.distance].slope(t))
        else:
            steps_t.append(s.dwell)
            steps_e.append(p_hold * s.dwell)
            steps_tmin.append(0.0)
            steps_mu.append(None)
    method = (f"equal marginal energy dE_i/dt_i = mu = {1e3 * mu:.6g} mJ/s across the moves "
              + ("(= the holding power: the time left over is idle, held at the end)" if idle > 0.0
                 else "(a bracketed root on mu, brentq)")
              + f"; each E_i from {nodes} plans, a cubic spline in log(t - t_min)")
    if not cycle.closed:
        notes.append(f"the cycle ends at {cycle.steps[-1].end:g} rad, not at its start {cycle.start:g} rad: "
                     "it cannot repeat as it is")
    plans = sum(len(en.cache) for en in energies.values())
    return Allocation(cycle, regen, planner, steps_t, steps_e, steps_tmin, steps_mu, idle, p_hold, mu, total,
                      equal, slack, plans, method, notes)


# -- the whole cycle as one trajectory (gen, sim) --------------------------------------------------
@dataclass
class Segment:
    step: Step | None  # None: the idle hold at the end
    t0: float  # s
    duration: float  # s
    energy_regen: float  # J
    energy_no_regen: float  # J

    def energy(self, regenerative: bool) -> float:
        return self.energy_regen if regenerative else self.energy_no_regen


@dataclass
class CycleTrajectory(Trajectory):
    """The cycle's moves and dwells in sequence, one arc table; the energy is the sum of the
    segments' (each move in its own frame: Coulomb friction reverses, gravity does not)."""

    segments: list = field(default_factory=list)
    hold_power: float = 0.0  # W, P_hold: the copper loss of holding still against gravity

    def energy(self, regenerative: bool) -> float:
        return sum(s.energy(regenerative) for s in self.segments)

    def feed_forward_voltage(self, t, vel, acc):
        """The feed-forward motor voltage, V, at times t (arrays): on each move its own (Coulomb
        friction signed for its direction, model.py), elsewhere the holding voltage Ra G/kt.  The
        lookup table of `emtraj gen --mode lut` samples it; a coefficient table has one constant."""
        from ..codegen.symbolic import ff_coefficients, hold_voltage
        t = np.asarray(t, dtype=float)
        out = np.full_like(t, hold_voltage(self.motor))
        for seg in self.segments:
            if seg.step is not None and seg.step.kind == "move":
                ff = ff_coefficients(self.motor, 1 if seg.step.distance > 0 else -1)
                m = (t >= seg.t0) & (t <= seg.t0 + seg.duration)
                out[m] = ff["ff_const"] + ff["ff_vel"] * vel[m] + acc[m] * ff["ff_acc"]
        return out


def _shifted(arc, dt: float):
    return replace(arc, t0=arc.t0 + dt)


def cycle_trajectory(alloc: Allocation, engine=None) -> CycleTrajectory:
    """Plan every move at its allocated duration and chain moves, dwells and the idle hold."""
    cycle, axis = alloc.cycle, alloc.cycle.axis
    arcs, segments = [], []
    t = 0.0
    p_hold = alloc.hold_power
    for s, dur in zip(cycle.steps, alloc.durations):
        if s.kind == "move":
            en = MoveEnergy(axis, s.distance, alloc.planner, alloc.regenerative, engine)
            traj = en.plan(s.start, dur)
            arcs += [_shifted(a, t) for a in traj.arcs]
            segments.append(Segment(s, t, dur, traj.energy(True), traj.energy(False)))
        elif dur > 0.0:
            arcs.append(Arc(ArcKind.HOLD, t, dur, 0.0, s.start, 0.0, 0.0, 0.0))
            segments.append(Segment(s, t, dur, p_hold * dur, p_hold * dur))
        t += dur
    if alloc.idle > 0.0:
        end = cycle.steps[-1].end
        arcs.append(Arc(ArcKind.HOLD, t, alloc.idle, 0.0, end, 0.0, 0.0, 0.0))
        segments.append(Segment(None, t, alloc.idle, p_hold * alloc.idle, p_hold * alloc.idle))
        t += alloc.idle
    # the sum of the steps rounds: the last hold ends at the cycle time exactly
    last = arcs[-1]
    if last.kind == ArcKind.HOLD and 0.0 < abs(t - cycle.cycle_time) <= 1e-12 * cycle.cycle_time:
        arcs[-1] = Arc(ArcKind.HOLD, last.t0, cycle.cycle_time - last.t0, 0.0, last.p, 0.0, 0.0, 0.0)
        t = cycle.cycle_time
    move = Move(cycle.start, cycle.steps[-1].end, t)
    n_moves, n_dwells = len(cycle.moves), len(cycle.steps) - len(cycle.moves)
    case = (f"cycle of {n_moves} moves and {n_dwells} dwells in {cycle.cycle_time:g} s, least energy "
            f"{'with' if alloc.regenerative else 'without'} regeneration")
    tmin = sum(alloc.tmins) + cycle.dwell_time
    return CycleTrajectory(arcs, axis.motor, axis.limits, move, alloc.planner, case, tmin,
                           switch_times=switch_times(arcs), segments=segments, hold_power=p_hold)


def allocation_table(alloc: Allocation) -> str:
    """The `emtraj cycle` report."""
    c = alloc.cycle
    acc = "with regeneration (E)" if alloc.regenerative else "without regeneration (Ê)"
    lines = [f"{c.path}: cycle of {len(c.moves)} moves in {c.cycle_time:g} s (dwells {c.dwell_time:g} s), "
             f"least energy {acc}, {alloc.planner} optimum",
             f"{'step':<40} {'T, s':>9} {'t_min, s':>9} {'E, mJ':>10} {'dE/dt, mJ/s':>12}"]
    for s, t, e, tm, m in zip(c.steps, alloc.durations, alloc.energies, alloc.tmins, alloc.marginal):
        lines.append(f"{s.label()[:40]:<40} {t:9.5g} {(f'{tm:9.5g}' if s.kind == 'move' else ''):>9} "
                     f"{1e3 * e:10.4f} {(f'{1e3 * m:12.5g}' if m is not None else ''):>12}")
    if alloc.idle > 0.0:
        lines.append(f"{'idle (held at the end)':<40} {alloc.idle:9.5g} {'':>9} "
                     f"{1e3 * alloc.hold_power * alloc.idle:10.4f}")
    lines.append(f"{'cycle':<40} {c.cycle_time:9.5g} {'':>9} {1e3 * alloc.total:10.4f}")
    lines.append(f"holding power {1e3 * alloc.hold_power:.6g} mW (gravity's copper loss)")
    eq = alloc.equal
    if eq is None:
        lines.append("vs equal durations: n/a (a move's t_min is above its equal share)")
    else:
        lines.append(f"vs equal durations ({eq['durations'][0]:.5g} s each): {1e3 * eq['total']:.4f} mJ "
                     f"-> saving {alloc.saving(eq):.2f} %")
    sl = alloc.slack
    lines.append(f"vs t_min + equal slack ({', '.join(f'{t:.5g}' for t in sl['durations'])} s): "
                 f"{1e3 * sl['total']:.4f} mJ -> saving {alloc.saving(sl):.2f} %")
    lines.append(f"method: {alloc.method}; {alloc.plans} plans")
    lines += [f"note: {n}" for n in alloc.notes]
    return "\n".join(lines)


def planned_cycle(path, regenerative: bool | None = None, profile: str = "optimal",
                  engine=None) -> tuple[Axis, CycleTrajectory]:
    """A cycle file's axis and its whole cycle as one trajectory (`emtraj gen` and `emtraj sim`)."""
    if profile != "optimal":
        raise ConfigError(f"a cycle is planned with the optimal profile: drop --profile {profile}")
    cycle = load_cycle(path)
    return cycle.axis, cycle_trajectory(allocate(cycle, regenerative, engine), engine)


def simulate_cycle(axis: Axis, traj: CycleTrajectory, runs: int, seed: int, out_dir, precision: str = "float",
                   hold: float | None = None, plot: bool = True) -> dict:
    """`emtraj sim CYCLE.toml`: the whole cycle's table in the closed loop (emtraj.rig.sim.simulate), with
    the predicted against the measured energy per step and per cycle.

    Per cycle: the simulator's meter, mean and std over the runs, on [0, cycle_time + hold] (the
    prediction adds the hold's P_hold hold).  Per step: the log of run 0 (one sample of the measured
    v i per control tick), summed over the step's window; the same sum over the whole log is given
    beside it."""
    hold = DEFAULT_HOLD if hold is None else hold
    rep = simulate(axis, "optimal", traj.planner == "regenerative", runs, seed, out_dir, precision, hold,
                   plot=plot, traj=traj, tag="cycle")
    p_hold = traj.hold_power
    rep["cycle"] = {"predicted": {"energy_regen_J": traj.energy(True) + p_hold * hold,
                                  "energy_no_regen_J": traj.energy(False) + p_hold * hold},
                    "measured": dict(rep["measured"]), "cycle_time_s": traj.duration, "hold_s": hold}
    steps = []
    log = rep["files"].get("log")
    d = read_log(log) if log else None
    if d is not None:
        t, power = d["t"], d["power"]
        dt = float(np.median(np.diff(t))) if len(t) > 1 else 0.0
    windows = [(seg, seg.t0, seg.t0 + seg.duration) for seg in traj.segments]
    windows.append((None, traj.duration, traj.duration + hold))
    for seg, a, b in windows:
        row = {"step": None if seg is None or seg.step is None else seg.step.index,
               "label": ("hold after the cycle" if seg is None else
                         ("idle (held at the end)" if seg.step is None else seg.step.label())),
               "t0_s": a, "duration_s": b - a,
               "predicted": {"energy_regen_J": seg.energy_regen if seg else p_hold * hold,
                             "energy_no_regen_J": seg.energy_no_regen if seg else p_hold * hold}}
        if d is not None:
            last = seg is None
            m = (t >= a) & ((t <= b + 0.5 * dt) if last else (t < b))
            row["measured_run0"] = {"energy_regen_J": float(np.sum(power[m]) * dt),
                                    "energy_no_regen_J": float(np.sum(np.maximum(power[m], 0.0)) * dt)}
        steps.append(row)
    rep["steps"] = steps
    if d is not None:
        rep["cycle"]["measured_run0_log"] = {"energy_regen_J": float(np.sum(power) * dt),
                                             "energy_no_regen_J": float(np.sum(np.maximum(power, 0.0)) * dt)}
    return rep


def cycle_sim_lines(rep) -> str:
    """Predicted against measured energy per step (run 0's log) and per cycle (all runs), mJ."""
    lines = [f"{'step':<40} {'predicted E / Ê, mJ':>22} {'measured (run 0) E / Ê, mJ':>28}"]
    for r in rep["steps"]:
        p = r["predicted"]
        m = r.get("measured_run0")
        meas = ("" if m is None
                else f"{1e3 * m['energy_regen_J']:12.4f} / {1e3 * m['energy_no_regen_J']:10.4f}")
        pred = f"{1e3 * p['energy_regen_J']:10.4f} / {1e3 * p['energy_no_regen_J']:9.4f}"
        lines.append(f"{r['label'][:40]:<40} {pred} {meas:>28}")
    c = rep["cycle"]
    p, m = c["predicted"], c["measured"]
    lines.append(f"{'cycle + hold, all runs (mean, std)':<40} {1e3 * p['energy_regen_J']:10.4f} / "
                 f"{1e3 * p['energy_no_regen_J']:9.4f} {1e3 * m['energy_regen_J']:12.4f} / "
                 f"{1e3 * m['energy_no_regen_J']:10.4f}  (std {1e3 * m['energy_regen_J_std']:.4f} / "
                 f"{1e3 * m['energy_no_regen_J_std']:.4f})")
    if "measured_run0_log" in c:
        lg = c["measured_run0_log"]
        lines.append(f"{'  the steps summed (run 0 log)':<40} {'':>22} {1e3 * lg['energy_regen_J']:12.4f} / "
                     f"{1e3 * lg['energy_no_regen_J']:10.4f}")
    return "\n".join(lines)
