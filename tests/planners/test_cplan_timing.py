"""The C engine's own time and its one-record call (firmware/plan/host/emtraj_plan_timed.c).

* `solve_time_s` of a C plan is the time of emtraj_plan() alone, taken inside the library: it is
  positive and below the time of the whole plan_c() call around it.
* The timed call plans exactly what emtraj_plan() plans: the same status, energies, case text
  and arc table, byte for byte, as a direct call with the structs of the ABI.
* The host-only file is compiled into the host extension only: the engine's own builds take
  firmware/plan/*.c, which it is not among.
"""
from __future__ import annotations

import ctypes
import time

import pytest

from conftest import NUMERICAL_LIMITS, NUMERICAL_MOTOR, ROOT

from emtraj.planners import cengine as cplan
from emtraj.errors import InfeasibleError
from emtraj.verify.randomcases import bench_problem
from emtraj.axis.limits import Move

pytestmark = pytest.mark.skipif(not cplan.available(), reason="C engine not built")


def test_engine_time_is_inside_the_call():
    mv = Move(0.0, 44.0, 0.20)
    for _ in range(20):
        t0 = time.perf_counter()
        tr = cplan.plan_c(NUMERICAL_MOTOR, NUMERICAL_LIMITS, mv, "regenerative")
        whole = time.perf_counter() - t0
        assert 0.0 < tr.meta.solve_time_s < whole


def _direct(p, profile):
    """emtraj_plan() called with the ABI's structs: (status, result bytes, arc table bytes)."""
    eng = cplan.engine()
    arcs, res, ws = (cplan.CArc * cplan.MAX_ARCS)(), cplan.CResult(), cplan.CWorkspace()
    m, lim, mv = p.motor, p.limits, p.move
    st = eng.lib.emtraj_plan(
        cplan.CMotor(m.inertia, m.viscous_friction, m.constant_torque, m.resistance, m.torque_constant,
                     m.gravity_torque),
        cplan.CLimits(lim.velocity, lim.acceleration, lim.jerk), cplan.CMove(mv.start, mv.end, mv.duration),
        cplan.PROFILE_CODES[profile], cplan.COptions(0.2), ws, arcs, cplan.MAX_ARCS, res)
    return st, bytes(res), bytes(arcs)[:res.n_arcs * ctypes.sizeof(cplan.CArc)]


@pytest.mark.parametrize("profile", ["regenerative", "dissipative", "double-s", "trapezoid"])
def test_timed_call_plans_what_emtraj_plan_plans(profile):
    eng = cplan.engine()
    for seed in range(0, 40 if profile != "dissipative" else 10):
        p = bench_problem(seed)
        st, res_bytes, arc_bytes = _direct(p, profile)
        try:
            cplan.plan_c(p.motor, p.limits, p.move, profile)
        except InfeasibleError:
            pass
        arcs, res, _view, _ws = eng.buffers()
        assert res.status == st, seed
        assert bytes(res) == res_bytes, seed
        assert bytes(arcs)[:len(arc_bytes)] == arc_bytes, seed


def test_host_file_stays_out_of_the_engine_builds():
    host_c = ROOT / "firmware" / "plan" / "host" / "emtraj_plan_timed.c"
    assert host_c.is_file()
    assert host_c not in set((ROOT / "firmware" / "plan").glob("*.c"))  # Makefile, QEMU, library.json
    assert host_c in cplan.source_files()  # a change to it makes the library stale
