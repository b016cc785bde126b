"""The typed records of motion: ArcKind (the arc kinds and their C codes), PlanMeta with the
Trajectory's info view, Segment, and the motion-level energy and peaks of arcs."""
import dataclasses

from emtraj.axis.limits import Limits, Move
from emtraj.axis.model import Motor
from emtraj.motion.arcs import ARC_KINDS, Arc, ArcKind
from emtraj.motion.trajectory import PlanMeta, Trajectory


def test_arc_kind_values_codes_and_properties():
    assert [k.code for k in ArcKind] == list(range(9))
    assert ARC_KINDS == ("hold", "jerk_up", "jerk_down", "accel", "decel", "optimal", "cruise", "coast", "short")
    assert ArcKind.SHORT == "short" and f"{ArcKind.COAST}" == "coast" and str(ArcKind.HOLD) == "hold"
    assert {"coast": 1}[ArcKind.COAST] == 1 and ArcKind("decel") is ArcKind.DECEL
    assert [k for k in ArcKind if k.zero_power] == [ArcKind.COAST, ArcKind.SHORT]
    assert [k for k in ArcKind if k.braking] == [ArcKind.JERK_DOWN, ArcKind.DECEL, ArcKind.COAST, ArcKind.SHORT]
    assert ArcKind.ACCEL.mirrored is ArcKind.DECEL and ArcKind.OPTIMAL.mirrored is ArcKind.OPTIMAL


def _traj(**kw):
    motor = Motor(inertia=1e-3, viscous_friction=1e-3, constant_torque=0.0, resistance=1.0, torque_constant=0.1)
    arc = Arc(ArcKind.CRUISE, 0.0, 1.0, 0.0, 0.5, 1.0, 0.0, 0.0)
    return Trajectory([arc], motor, Limits(), Move(0.0, 1.0, 1.0), "trapezoid", "test", 1.0, **kw)


def test_plan_meta_and_the_private_energy_cache():
    t = _traj(meta=PlanMeta(engine="c", family="arc/brake", fallback="no structure fits"))
    assert t.meta.is_fallback and not PlanMeta().is_fallback and not hasattr(t, "info")
    t.set_energies(3.0, 4.0)
    assert (t.energy(True), t.energy(False)) == (3.0, 4.0)
    # replace() keeps the report, the copy computes its own energies: a 1 rad/s cruise for 1 s
    # against F = 1e-3 N m s takes tau = 1e-3 N m and P = tau (v + Ra tau/kt^2) = 1.1e-3 W
    other = dataclasses.replace(t, case="other")
    assert other.meta == t.meta and abs(other.energy(True) - 1.1e-3) < 1e-15
    moved = dataclasses.replace(t, motor=dataclasses.replace(t.motor, resistance=2.0), meta=PlanMeta())
    assert moved.meta == PlanMeta() and abs(moved.energy(False) - 1.2e-3) < 1e-15


def test_arcs_energy_and_peaks_match_the_trajectory():
    from emtraj.motion.trajectory import arcs_energy, arcs_peaks
    from emtraj.planners.axisfile import load_axis
    from emtraj.planners import plan
    from pathlib import Path
    axis = load_axis(Path(__file__).resolve().parents[2] / "examples" / "lab_flywheel.toml")
    for regen in (True, False):
        tr = plan(axis, regenerative=regen, engine="python")
        back = Trajectory(tr.arcs[::-1], tr.motor, tr.limits, Move(1.0, 0.0, 1.0), "x", "", 0.0)
        for regenerative in (True, False):
            assert arcs_energy(tr.arcs, tr.motor, regenerative, tr.move.direction) == tr.energy(regenerative)
            assert arcs_energy(back.arcs, tr.motor, regenerative, -1) == back.energy(regenerative)
        assert arcs_peaks(tr.arcs) == tr.peaks() and tr.peaks()["velocity"] > 0.0


def test_segments_chain_as_tuples_do():
    from emtraj.motion.profile import Segment, chain_arcs, chain_end
    typed = [Segment(ArcKind.JERK_UP, 0.1, 10.0), Segment(ArcKind.ACCEL, 0.2, 0.0, 1.5),
             Segment(ArcKind.JERK_DOWN, 0.1, -10.0)]
    plain = [("jerk_up", 0.1, 10.0, None), ("accel", 0.2, 0.0, 1.5), ("jerk_down", 0.1, -10.0, None)]
    assert chain_end(typed) == chain_end(plain)
    _, v, a = chain_end(typed)
    assert abs(v - (0.05 + 0.3 + 0.1)) < 1e-15 and abs(a - 0.5) < 1e-15  # 0.05 up, 0.2 at 1.5, 0.1 down
    assert chain_arcs(typed) == chain_arcs(plain)
    assert [a.kind for a in chain_arcs(typed)] == ["jerk_up", "accel", "jerk_down"]
