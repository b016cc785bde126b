"""The C planner engine (firmware/plan, portable C99) through ctypes.

`pip install` compiles firmware/plan/*.c into the shared library emtraj/_cplan<suffix> (setup.py);
this module loads it, checks that its EMTRAJ_PLAN_ABI_VERSION is the one the structures below
mirror, and turns a C plan into the same `Trajectory` the Python planners return:

* the C writes its arcs in the world frame, in the layout of firmware/core's emtraj_arc_t in a
  double build, already cut so that k duration <= 40 (as `profile.split_arcs` does), and it has
  checked boundary conditions, continuity and limits to EMTRAJ_PLAN_CHECK_TOL before it returns;
* its exact energies go into the Trajectory's energy cache, so that `Trajectory.energy()`
  returns the engine's own values;
* its `meta` (PlanMeta): engine "c", solve_time_s the engine's own time (below), the family
  as the C reports it, and the fallback's reason (`fallback.reason_from_case`: the C flags a
  fallback, its note is in the case text);
* its arc kinds are `ArcKind`s (the C codes are ArcKind's: `ArcKind.code`);
* a status code becomes the exception the Python planners raise for the same cause
  (`STATUS_ERRORS`), with the C's one-line reason.

No CPython API is involved: the library is plain C, so the binding needs nothing but ctypes.

The times of a C plan:

* `solve_time_s`, the engine's own time: the time of `emtraj_plan()` alone, taken inside the
  library with the POSIX monotonic clock (`emtraj_plan_call()`, firmware/plan/host: the host's
  build only).  It covers everything the engine does: the input checks, the solve, the world
  arcs, the profile check and both exact energies; not the ctypes call nor the conversion to a
  Trajectory.
* the whole `plan_c()` (or `emtraj.planners.plan_move()`) call, which the caller times: the
  above, plus one ctypes call with a single pointer (the inputs are packed into this thread's
  preallocated call record, `CCall`), the reading of the result and the building of the
  Trajectory and its arcs.
"""
from __future__ import annotations

import ctypes
import importlib.machinery
import struct
import threading
from dataclasses import replace
from pathlib import Path

from ..axis.limits import Limits, Move
from ..axis.model import Motor
from ..errors import ConfigError, EmtrajError, InfeasibleError, PlannerError
from ..motion.arcs import ARC_KIND_OTHER, Arc, ArcKind
from ..motion.trajectory import PlanMeta, Trajectory, switch_times
from .fallback import reason_from_case

# -- the ABI of firmware/plan/emtraj_plan.h (EMTRAJ_PLAN_ABI_VERSION 3) --------------------------
ABI_VERSION = 3
MAX_ARCS = 640  # EMTRAJ_PLAN_MAX_ARCS
WORKSPACE_BYTES = 64608  # EMTRAJ_PLAN_WORKSPACE_BYTES: the planner's scratch, one per thread
TEXT = 320  # EMTRAJ_PLAN_TEXT: bytes of the case and reason strings, with the NUL

# EMTRAJ_PROFILE_*: the profile names of `Trajectory.planner`
PROFILE_CODES = {"regenerative": 0, "dissipative": 1, "double-s": 2, "trapezoid": 3}

STATUS_OK = 0
STATUS_UNSUPPORTED = 7
# EMTRAJ_PLAN_E_* -> (name, the exception the Python planners raise for the same cause)
STATUS_ERRORS = {
    1: ("input", ConfigError),
    2: ("infeasible", InfeasibleError),
    3: ("range", PlannerError),
    4: ("no member", PlannerError),
    5: ("capacity", PlannerError),
    6: ("invalid", PlannerError),
    7: ("unsupported", PlannerError),
}

LIBRARY_STEM = "_cplan"


class CMotor(ctypes.Structure):
    _fields_ = [("inertia", ctypes.c_double), ("viscous_friction", ctypes.c_double),
                ("constant_torque", ctypes.c_double), ("resistance", ctypes.c_double),
                ("torque_constant", ctypes.c_double), ("gravity_torque", ctypes.c_double)]


class CLimits(ctypes.Structure):
    _fields_ = [("velocity", ctypes.c_double), ("acceleration", ctypes.c_double),
                ("jerk", ctypes.c_double)]


class CMove(ctypes.Structure):
    _fields_ = [("start", ctypes.c_double), ("end", ctypes.c_double), ("duration", ctypes.c_double)]


class COptions(ctypes.Structure):
    _fields_ = [("tau_a", ctypes.c_double)]


class CArc(ctypes.Structure):
    """emtraj_plan_arc_t (= firmware/core's emtraj_arc_t with emtraj_real = double)."""
    _fields_ = [("t0", ctypes.c_double), ("tmid", ctypes.c_double), ("duration", ctypes.c_double),
                ("k", ctypes.c_double), ("p", ctypes.c_double), ("v", ctypes.c_double),
                ("a", ctypes.c_double), ("j", ctypes.c_double), ("kind", ctypes.c_uint8)]


class CWorkspace(ctypes.Structure):
    """emtraj_plan_workspace_t: WORKSPACE_BYTES the C uses as its own scratch (aligned as a double)."""
    _fields_ = [("words", ctypes.c_double * (WORKSPACE_BYTES // 8))]


assert ctypes.sizeof(CWorkspace) == WORKSPACE_BYTES


class CResult(ctypes.Structure):
    _fields_ = [("status", ctypes.c_int), ("n_arcs", ctypes.c_uint32), ("tmin", ctypes.c_double),
                ("energy_regen", ctypes.c_double), ("energy_no_regen", ctypes.c_double),
                ("lam", ctypes.c_double), ("fallback", ctypes.c_int),
                ("planner", ctypes.c_char * 24), ("family", ctypes.c_char * 48),
                ("case_name", ctypes.c_char * TEXT), ("reason", ctypes.c_char * TEXT)]


class CCall(ctypes.Structure):
    """emtraj_plan_call_t (firmware/plan/host/emtraj_plan_timed.c): emtraj_plan()'s arguments in
    one record, and the time of the call, s."""
    _fields_ = [("motor", CMotor), ("limits", CLimits), ("move", CMove), ("options", COptions),
                ("profile", ctypes.c_int), ("capacity", ctypes.c_uint32),
                ("workspace", ctypes.c_void_p), ("arcs", ctypes.c_void_p), ("result", ctypes.c_void_p),
                ("seconds", ctypes.c_double)]


# A call's inputs as raw bytes, at the start of CCall: the motor's six numbers, the limits' three,
# the move's three, tau_a, and the profile code (native order and padding).
_CALL_INPUT = struct.Struct("@13di")
assert CCall.profile.offset == _CALL_INPUT.size - ctypes.sizeof(ctypes.c_int)

# One arc as raw bytes: t0, tmid, duration, k, p, v, a, j, kind (native order and padding).
_ARC_STRUCT = struct.Struct("@8dB")
_ARC_SIZE = ctypes.sizeof(CArc)
assert _ARC_STRUCT.size <= _ARC_SIZE


class _Engine:
    """The loaded library, its ABI checked, and the arc kinds of its codes."""

    def __init__(self, path: Path):
        self.path = path
        try:
            lib = ctypes.CDLL(str(path))
        except OSError as exc:
            raise EmtrajError(f"cannot load the C planner engine {path}: {exc}; {FIX}") from None
        try:
            abi_fn = lib.emtraj_plan_abi_version
        except AttributeError:
            raise EmtrajError(f"{path} is not the C planner engine (no emtraj_plan_abi_version); {FIX}") from None
        abi_fn.restype, abi_fn.argtypes = ctypes.c_int, []
        abi = abi_fn()
        if abi != ABI_VERSION:
            raise EmtrajError(f"the C planner engine {path} has ABI version {abi}, this emtraj expects "
                              f"{ABI_VERSION}: the library is stale; {FIX}")
        try:
            lib.emtraj_plan.restype = ctypes.c_int
            lib.emtraj_plan.argtypes = [ctypes.POINTER(CMotor), ctypes.POINTER(CLimits), ctypes.POINTER(CMove),
                                        ctypes.c_int, ctypes.POINTER(COptions), ctypes.POINTER(CWorkspace),
                                        ctypes.POINTER(CArc), ctypes.c_uint32, ctypes.POINTER(CResult)]
            lib.emtraj_plan_call.restype = ctypes.c_int
            lib.emtraj_plan_call.argtypes = [ctypes.c_void_p]
            lib.emtraj_plan_tmin.restype = ctypes.c_double
            lib.emtraj_plan_tmin.argtypes = [ctypes.c_double, ctypes.POINTER(CLimits)]
            lib.emtraj_plan_energies.restype = None
            lib.emtraj_plan_energies.argtypes = [ctypes.POINTER(CMotor), ctypes.POINTER(CMove),
                                                 ctypes.POINTER(CArc), ctypes.c_uint32,
                                                 ctypes.POINTER(ctypes.c_double), ctypes.POINTER(ctypes.c_double)]
        except AttributeError as exc:  # a library built from half of the sources
            raise EmtrajError(f"the C planner engine {path} is incomplete ({exc}); {FIX}") from None
        self.lib = lib
        self.kinds = tuple(ArcKind)  # by the kind codes of emtraj_arc_t (EMTRAJ_PLAN_ARC_*)
        self._local = threading.local()  # per-thread buffers and workspace (the C is re-entrant)

    def buffers(self):
        """This thread's arc table, result, a byte view of the table, and the workspace."""
        loc = self._local
        if not hasattr(loc, "arcs"):
            loc.arcs, loc.res, loc.ws = (CArc * MAX_ARCS)(), CResult(), CWorkspace()
            loc.view = memoryview(loc.arcs).cast("B")
            call = CCall()
            call.capacity = MAX_ARCS
            call.workspace = ctypes.addressof(loc.ws)
            call.arcs = ctypes.addressof(loc.arcs)
            call.result = ctypes.addressof(loc.res)
            loc.call, loc.call_view, loc.call_address = call, memoryview(call).cast("B"), ctypes.addressof(call)
        return loc.arcs, loc.res, loc.view, loc.ws

    def call(self):
        """This thread's call record (its buffers' addresses filled in), a byte view of it, and
        its address."""
        loc = self._local
        if not hasattr(loc, "call"):
            self.buffers()
        return loc.call, loc.call_view, loc.call_address


FIX = ("reinstall emtraj with a C compiler present (Debian: apt-get install gcc, then "
       "pip install -e . in the source tree), or plan with the Python reference (--engine python, "
       "emtraj.plan(..., engine=\"python\"))")

_ENGINE: _Engine | None = None
_LOCK = threading.Lock()


def library_path() -> Path | None:
    """The built library inside the package, or None when it was not built."""
    here = Path(__file__).resolve().parents[1]  # the emtraj package folder
    for suffix in importlib.machinery.EXTENSION_SUFFIXES:
        path = here / f"{LIBRARY_STEM}{suffix}"
        if path.is_file():
            return path
    return None


def source_files() -> list[Path]:
    """firmware/plan's sources, and those of its host-only folder, when this package runs from the
    source tree (editable install)."""
    plan_dir = Path(__file__).resolve().parents[3] / "firmware" / "plan"
    return sorted(p for d in (plan_dir, plan_dir / "host") if d.is_dir() for p in d.glob("*")
                  if p.suffix in (".c", ".h"))


def stale_sources(path: Path) -> list[str]:
    """Sources newer than the library (an editable install whose C changed since the build:
    rebuild with `python3 setup.py build_ext --inplace`; tests/planners/test_cplan.py checks it)."""
    built = path.stat().st_mtime
    return [p.name for p in source_files() if p.stat().st_mtime > built]


def engine() -> _Engine:
    """The loaded C engine (loaded once); EmtrajError with the fix when it is missing."""
    global _ENGINE
    if _ENGINE is None:
        with _LOCK:
            if _ENGINE is None:
                path = library_path()
                if path is None:
                    raise EmtrajError(f"the C planner engine is not built (no emtraj/{LIBRARY_STEM}*.so: "
                                      f"emtraj was installed without a C compiler); {FIX}")
                _ENGINE = _Engine(path)
    return _ENGINE


def available() -> bool:
    """True when the C engine loads (built, and of this ABI)."""
    try:
        engine()
    except EmtrajError:
        return False
    return True


def _c_motor(m: Motor) -> CMotor:
    return CMotor(m.inertia, m.viscous_friction, m.constant_torque, m.resistance, m.torque_constant,
                  m.gravity_torque)


def _text(raw: bytes) -> str:
    return raw.decode("utf-8", "replace")


def plan_c(motor: Motor, limits: Limits, move: Move, profile: str, tau_a: float = 0.2) -> Trajectory:
    """Plan `profile` ("regenerative", "dissipative", "double-s", "trapezoid") with the C engine.

    Returns the Trajectory the Python planner of that profile returns (module doc), or raises
    the exception it raises for the same cause, with the C's reason."""
    code = PROFILE_CODES.get(profile)
    if code is None:
        raise ValueError(f"unknown profile {profile!r}")
    eng = engine()
    _arcs_buf, res, view, _ws = eng.buffers()
    call, call_view, call_address = eng.call()
    _CALL_INPUT.pack_into(call_view, 0, motor.inertia, motor.viscous_friction, motor.constant_torque,
                          motor.resistance, motor.torque_constant, motor.gravity_torque, limits.velocity,
                          limits.acceleration, limits.jerk, move.start, move.end, move.duration, tau_a, code)
    status = eng.lib.emtraj_plan_call(call_address)
    solve_time = call.seconds  # emtraj_plan() alone, timed inside the library (module doc)
    if status != STATUS_OK:
        name, exc = STATUS_ERRORS.get(status, ("unknown", PlannerError))
        reason = _text(res.reason) or f"status {status} ({name})"
        raise exc(reason)
    n = res.n_arcs
    kinds = eng.kinds
    arcs = [Arc(kinds[kind] if kind < len(kinds) else f"kind {kind}", t, d, k, p, v, a, j)
            for t, _tmid, d, k, p, v, a, j, kind in
            (_ARC_STRUCT.unpack_from(view, i * _ARC_SIZE) for i in range(n))]
    traj_motor = motor
    if move.end == move.start:
        # a zero-length move holds still: only gravity loads the motor (profile.hold_trajectory)
        traj_motor = replace(motor, constant_torque=motor.gravity_torque)
    planner, case = _text(res.planner), _text(res.case_name)
    meta = PlanMeta(engine="c", solve_time_s=solve_time, family=_text(res.family),
                    fallback=reason_from_case(planner, case, bool(res.fallback)))
    traj = Trajectory(arcs, traj_motor, limits, move, planner, case, res.tmin, switch_times=switch_times(arcs),
                      meta=meta)
    traj.set_energies(res.energy_regen, res.energy_no_regen)
    return traj


def tmin_c(distance: float, limits: Limits) -> float:
    """t_min of a move of length |distance| under the limits, s (emtraj_plan_tmin)."""
    return engine().lib.emtraj_plan_tmin(distance, CLimits(limits.velocity, limits.acceleration, limits.jerk))


def energies_c(traj: Trajectory) -> tuple[float, float]:
    """The C engine's exact energies (with, without regeneration), J, of any Trajectory's arcs
    (emtraj_plan_energies, on the Trajectory's own motor)."""
    eng = engine()
    n = len(traj.arcs)
    if n > MAX_ARCS:
        raise PlannerError(f"{n} arcs exceed the C engine's capacity of {MAX_ARCS}")
    buf = (CArc * max(n, 1))()
    for i, a in enumerate(traj.arcs):
        kind = ArcKind(a.kind).code if a.kind in eng.kinds else ARC_KIND_OTHER
        buf[i] = CArc(a.t0, a.t_mid, a.duration, a.k, a.p, a.v, a.a, a.j, kind)
    er, en = ctypes.c_double(), ctypes.c_double()
    mv = traj.move
    eng.lib.emtraj_plan_energies(_c_motor(traj.motor), CMove(mv.start, mv.end, mv.duration), buf, n,
                                 ctypes.byref(er), ctypes.byref(en))
    return er.value, en.value


__all__ = ["ABI_VERSION", "MAX_ARCS", "WORKSPACE_BYTES", "PROFILE_CODES", "available", "energies_c", "engine",
           "library_path", "plan_c", "tmin_c"]
