"""The C arc-kind codes come from ArcKind: the generated header renders them, and the committed C
planner header holds the same block verbatim (a version lock: edit ArcKind, then the header)."""
from pathlib import Path

from emtraj import codegen
from emtraj.motion.arcs import ArcKind
from emtraj.planners import plan
from emtraj.planners.axisfile import load_axis

ROOT = Path(__file__).resolve().parents[2]


def test_plan_header_holds_the_rendered_arc_kinds():
    block = codegen.arc_kind_defines("EMTRAJ_PLAN_ARC_", notes=True)
    assert block.splitlines()[0] == "#define EMTRAJ_PLAN_ARC_HOLD 0"
    assert block.splitlines()[-1] == "#define EMTRAJ_PLAN_ARC_SHORT 8  /* zero voltage */"
    header = (ROOT / "firmware" / "plan" / "emtraj_plan.h").read_text()
    assert block in header, "firmware/plan/emtraj_plan.h: paste codegen.arc_kind_defines('EMTRAJ_PLAN_ARC_', True)"
    assert header.count("#define EMTRAJ_PLAN_ARC_") == len(ArcKind)


def test_generated_header_renders_every_kind_and_the_short_arc():
    axis = load_axis(ROOT / "examples" / "lab_flywheel.toml")
    text = codegen.render(axis, plan(axis), "coeffs")["emtraj_trajectory.h"]
    for kind in ArcKind:
        assert f"#define EMTRAJ_ARC_{kind.name} {kind.code}\n" in text
    assert '#define EMTRAJ_ARC_KIND_NAMES { "hold", "jerk_up", "jerk_down", "accel", "decel", "optimal", ' \
           '"cruise", "coast", "short" }' in text
    assert codegen._kind_value("short") == "EMTRAJ_ARC_SHORT"
    assert codegen._kind_value("referee") == "EMTRAJ_ARC_OTHER"
