"""The firmware/plan structures as the C tests declare them through ctypes, for the test
libraries of the engine's internal blocks (the production binding, emtraj.planners.cengine, keeps its
own: these tests hold the C to the Python reference, not to the binding)."""
from __future__ import annotations

import ctypes

KINDS = ["hold", "jerk_up", "jerk_down", "accel", "decel", "optimal", "cruise", "coast", "short"]


class EpArc(ctypes.Structure):
    _fields_ = [("kind", ctypes.c_int), ("t0", ctypes.c_double), ("duration", ctypes.c_double),
                ("k", ctypes.c_double), ("p", ctypes.c_double), ("v", ctypes.c_double),
                ("a", ctypes.c_double), ("j", ctypes.c_double), ("scale", ctypes.c_double)]


class CMotor(ctypes.Structure):
    _fields_ = [(n, ctypes.c_double) for n in ("inertia", "viscous_friction", "constant_torque",
                                                "resistance", "torque_constant", "gravity_torque")]


class CLimits(ctypes.Structure):
    _fields_ = [(n, ctypes.c_double) for n in ("velocity", "acceleration", "jerk")]


class CMove(ctypes.Structure):
    _fields_ = [(n, ctypes.c_double) for n in ("start", "end", "duration")]


class CCoef(ctypes.Structure):
    _fields_ = [(n, ctypes.c_double) for n in ("R", "Q", "alpha", "beta", "gamma", "delta")]


class CArc(ctypes.Structure):
    _fields_ = [(n, ctypes.c_double) for n in ("t0", "tmid", "duration", "k", "p", "v", "a", "j")] \
        + [("kind", ctypes.c_uint8)]
