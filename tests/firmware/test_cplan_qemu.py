"""The C planner on an emulated Cortex-M7 equals the host's C engine.

firmware/plan/qemu builds the engine with arm-none-eabi-gcc (cortex-m7, fpv5-d16, hard float,
-O2) into a bare-metal image for QEMU's mps2-an500 and runs it with semihosting: it plans the
paper's two numerical cases and the lab flywheel with every profile, and 20 problems of the
bench generator both ways (qemu_harness.harness_cases), and prints every result.  Each result
must equal what emtraj.planners.cengine (the same C, built for the host by pip install) returns for the
same input: the status and its reason, planner, case, family, t_min, both energies and every
field of every arc, to REL_TOL relative (each arc field against the largest magnitude of that
field in the plan, so that a field that is zero up to rounding compares on its scale).

Skips when qemu-system-arm, arm-none-eabi-gcc or make is missing, or when the host engine is
not built.  One build and one QEMU run for the whole module.
"""
from __future__ import annotations

import subprocess
import sys

import pytest

from qemu_support import DEBIAN, MISSING, QEMU_DIR, REL_TOL, compare, host_result, qh

pytestmark = pytest.mark.skipif(
    bool(MISSING), reason=f"the emulated Cortex-M7 test needs {', '.join(MISSING)} (Debian: {DEBIAN})")


@pytest.fixture(scope="module")
def cplan():
    from emtraj.planners import cengine as cplan
    if not cplan.available():
        pytest.skip("the host C engine (emtraj._cplan) is not built: pip install -e . with gcc present")
    return cplan


@pytest.fixture(scope="module")
def qemu_output(tmp_path_factory):
    build = tmp_path_factory.mktemp("qemu_build")
    res = subprocess.run(["make", "-s", "-C", str(QEMU_DIR), f"BUILD={build}", f"PYTHON={sys.executable}",
                          "run"], capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, \
        f"make run failed ({res.returncode}):\n{res.stdout[-3000:]}\n{res.stderr[-3000:]}"
    return qh.parse_output(res.stdout)


def test_every_plan_on_the_m7_equals_the_host_engine(cplan, qemu_output):
    cases = qh.harness_cases()
    got = qemu_output["cases"]
    assert [c["name"] for c in got] == [c["name"] for c in cases]
    failures, worst = [], 0.0
    for case, qemu in zip(cases, got):
        bad, d = compare(qemu, host_result(cplan, case), cplan.STATUS_ERRORS)
        worst = max(worst, d)
        failures += [f"{case['name']}: {b}" for b in bad]
    stale = cplan.stale_sources(cplan.library_path())
    note = f"\n(the host library is older than {', '.join(stale)}: rebuild it)" if stale else ""
    assert not failures, "\n".join(failures[:40]) + note
    assert worst <= REL_TOL
    # the paper's cases and the flywheel plan their regenerative optimum on the M7
    for name in qh.EXAMPLES:
        rec = next(c for c in got if c["name"] == f"{name}/regenerative")
        assert rec["status"] == 0 and rec["planner"] == "regenerative" and rec["n_arcs"] > 0, rec


def test_instruction_counts_and_stack_are_measured(qemu_output):
    got = qemu_output["cases"]
    assert int(qemu_output["header"]["icount_shift"]) >= 7  # exact counts (harness.c)
    for rec in got:
        assert rec["stack"] > 0, rec["name"]
        assert rec["insns"] > 0, rec["name"]
        if rec["status"] == 0:
            # a plan is hundreds of instructions at least, and fits its 256 KiB stack
            assert 100 < rec["insns"] < 2_000_000_000, rec["name"]
            assert rec["stack"] < 0x40000, rec["name"]
    summary = qemu_output["summary"]
    assert int(summary["cases"]) == len(got)
    assert int(summary["max_insns"]) == max(r["insns"] for r in got)
    assert int(summary["max_stack"]) == max(r["stack"] for r in got)
