"""The planners' one fallback policy (emtraj.planners.fallback): what each planner returns when
its own structures fail, its texts, PlanMeta's reason, and the C engine's results read back to
the same PlanMeta."""
from __future__ import annotations

import pytest

from emtraj.motion.trajectory import PlanMeta, Trajectory
from emtraj.planners import cengine, plan_move
from emtraj.planners.baselines import plan_double_s, plan_trapezoid
from emtraj.planners.fallback import BASELINE_TIE_REL, DOUBLE_S_CHEAPER, reason_from_case, settle
from emtraj.planners.regenerative import RegenSolution, plan_regenerative
from emtraj.verify.randomcases import bench_problem


def relabelled(traj: Trajectory, planner: str, case: str, meta: PlanMeta) -> Trajectory:
    """The arcs of `traj` as if `planner` had planned them."""
    return Trajectory(list(traj.arcs), traj.motor, traj.limits, traj.move, planner, case, traj.tmin,
                      switch_times=list(traj.switch_times), meta=meta)


def braked_solution() -> RegenSolution:
    return RegenSolution("B", 0.0, 0.0, 0.0, 0.0, 0.0, [], 0.0)


def test_regenerative_braked_entry_gives_way_to_a_cheaper_double_s(lab_axis):
    """Rule 1: a braked entry that costs more than the double-S of the move returns the double-S's
    arcs, its case and PlanMeta say so, and the solution stays in the meta."""
    m, lim, mv = lab_axis.motor, lab_axis.limits, lab_axis.move
    ds = plan_double_s(m, lim, mv)
    trap = plan_trapezoid(m, lim, mv, tau_a=0.05)
    assert trap.energy(True) > ds.energy(True) * 1.1  # the stand-in for a member that stopped high
    sol = braked_solution()
    own = relabelled(trap, "regenerative", "jerk (jerk-saturated entry)", PlanMeta(solution=sol))
    out = settle("regenerative", own)
    assert out.planner == "regenerative"
    assert out.case == "jerk (jerk-saturated entry): the double-S is cheaper here"
    assert out.meta.fallback == "double-S: the double-S is cheaper here" and out.meta.solution is sol
    assert [(a.kind, a.t0, a.duration, a.p, a.v, a.a, a.j) for a in out.arcs] == \
        [(a.kind, a.t0, a.duration, a.p, a.v, a.a, a.j) for a in ds.arcs]
    assert out.energy(True) == ds.energy(True)
    # the C reports rule 1 only in its case text: read back to the same reason
    assert reason_from_case("regenerative", out.case, False) == out.meta.fallback
    assert reason_from_case("regenerative", "jerk (jerk-saturated entry)", False) is None
    assert DOUBLE_S_CHEAPER in out.case


def test_regenerative_keeps_its_own_profile(lab_axis):
    """Rule 1 applies to braked entries only, and only when the double-S is cheaper."""
    m, lim, mv = lab_axis.motor, lab_axis.limits, lab_axis.move
    trap = plan_trapezoid(m, lim, mv)
    unbraked = RegenSolution("A", 0.0, 0.0, 0.0, 0.0, 0.0, [], 0.0)
    own = relabelled(trap, "regenerative", "x", PlanMeta(solution=unbraked))
    assert settle("regenerative", own) is own
    regen = plan_regenerative(m, lim, mv)  # the optimum: below the double-S
    assert regen.meta.fallback is None and regen.meta.solution is not None
    assert settle("regenerative", relabelled(regen, "regenerative", "y", PlanMeta(solution=braked_solution()))).case == "y"


def test_dissipative_fallback_texts_and_reasons(lab_axis):
    """Rule 2: no structure fits (own None), or the member costs more than a baseline: the
    cheaper of the regenerative profile and the double-S without regeneration, its case
    '<case> (fallback to the <baseline>: <why>)', PlanMeta.fallback '<baseline>: <why>'."""
    m, lim, mv = lab_axis.motor, lab_axis.limits, lab_axis.move
    regen = plan_regenerative(m, lim, mv)
    ds = plan_double_s(m, lim, mv)
    assert regen.energy(False) < ds.energy(False)  # the regenerative profile is the baseline here
    out = settle("dissipative", None, regen, "no structure fits: a; b")
    assert out.planner == "dissipative" and out.meta.family is None
    assert out.case == f"{regen.case} (fallback to the regenerative profile: no structure fits: a; b)"
    assert out.meta.fallback == "regenerative profile: no structure fits: a; b"
    assert out.energy(False) == regen.energy(False)
    costly = relabelled(plan_trapezoid(m, lim, mv, tau_a=0.05), "dissipative", "dissipative: coast", PlanMeta(family="arc/brake"))
    assert costly.energy(False) > regen.energy(False)
    out = settle("dissipative", costly, regen)
    assert out.meta.fallback == "regenerative profile: the best member costs more"
    assert out.case.endswith("(fallback to the regenerative profile: the best member costs more)")


def test_dissipative_member_at_the_baseline_is_kept(lab_axis):
    """Rule 2's tie: a member whose energy equals the cheapest baseline's (to BASELINE_TIE_REL)
    is the optimum, not a fallback; the real member of the lab move is kept as it is."""
    m, lim, mv = lab_axis.motor, lab_axis.limits, lab_axis.move
    regen = plan_regenerative(m, lim, mv)
    tie = relabelled(regen, "dissipative", "dissipative: no coast", PlanMeta(family="arc/brake"))
    assert settle("dissipative", tie, regen) is tie
    member = plan_move(m, lim, mv, "dissipative", "python")
    assert member.meta.fallback is None and member.meta.family
    assert member.energy(False) < regen.energy(False) * (1 - BASELINE_TIE_REL)
    assert settle("dissipative", member, regen) is member


def test_the_policy_knows_its_planners():
    with pytest.raises(ValueError, match="no fallback policy for the trapezoid planner"):
        settle("trapezoid", None)


def test_c_fallback_reason_from_its_case():
    """The C flags a dissipative fallback and carries the note in its case (cut to its text
    buffer): the reason is read back from there."""
    case = "jerk+acceleration (jerk-saturated entry) (fallback to the double-S: no structure fits: x (y))"
    assert reason_from_case("dissipative", case, True) == "double-S: no structure fits: x (y)"
    assert reason_from_case("dissipative", case[:-2], True) == "double-S: no structure fits: x (y"
    assert reason_from_case("dissipative", "jerk (fallback", True) == ""  # the note cut away: still flagged
    assert reason_from_case("dissipative", case, False) is None
    assert reason_from_case("double-s", case, True) is None


@pytest.mark.skipif(not cengine.available(), reason="the C engine is not built")
@pytest.mark.parametrize("seed", [206, 614, 789, 1867])
def test_c_and_python_report_the_same_fallback(seed):
    """Bench moves where the dissipative planner falls back ('the best member costs more' on
    206 and 1867, 'no structure fits' on 614 and 789): both engines return the same baseline
    with the same PlanMeta.fallback (on 789 the C's case, and so its reason, is cut to its
    text buffer: a prefix of the Python's)."""
    p = bench_problem(seed)
    py = plan_move(p.motor, p.limits, p.move, "dissipative", "python")
    c = plan_move(p.motor, p.limits, p.move, "dissipative", "c")
    assert py.meta.fallback is not None and c.meta.fallback
    assert py.meta.engine == "python" and c.meta.engine == "c"
    if len(py.case) < cengine.TEXT - 1:
        assert c.case == py.case and c.meta.fallback == py.meta.fallback
    else:
        assert py.meta.fallback.startswith(c.meta.fallback) and len(c.meta.fallback) > 100
    assert c.meta.fallback.split(":")[0] == py.meta.fallback.split(":")[0]  # the same baseline
    assert not c.meta.optimal_by_bound and not py.meta.optimal_by_bound
    assert c.energy(False) == pytest.approx(py.energy(False), rel=1e-9)
