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

import importlib.util
import math
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from emtraj.errors import EmtrajError

ROOT = Path(__file__).resolve().parents[2]
QEMU_DIR = ROOT / "firmware" / "plan" / "qemu"
REL_TOL = 1e-12
TOOLS = ("qemu-system-arm", "arm-none-eabi-gcc", "make")
MISSING = [t for t in TOOLS if shutil.which(t) is None]


def _newlib_missing() -> bool:
    """True when arm-none-eabi-gcc finds no rdimon (newlib's semihosting) for the M7's multilib."""
    res = subprocess.run(["arm-none-eabi-gcc", "-mcpu=cortex-m7", "-mfpu=fpv5-d16", "-mfloat-abi=hard",
                          "-print-file-name=librdimon.a"], capture_output=True, text=True)
    return res.returncode != 0 or not Path(res.stdout.strip()).is_absolute()


if "arm-none-eabi-gcc" not in MISSING and _newlib_missing():
    MISSING.append("libnewlib-arm-none-eabi")
DEBIAN = "apt-get install qemu-system-arm gcc-arm-none-eabi libnewlib-arm-none-eabi make"

pytestmark = pytest.mark.skipif(
    bool(MISSING), reason=f"the emulated Cortex-M7 test needs {', '.join(MISSING)} (Debian: {DEBIAN})")


def _harness_module():
    spec = importlib.util.spec_from_file_location("qemu_harness", QEMU_DIR / "qemu_harness.py")
    mod = importlib.util.module_from_spec(spec)
    sys.modules.setdefault("qemu_harness", mod)
    spec.loader.exec_module(mod)
    return mod


qh = _harness_module()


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


def host_result(cplan, case) -> dict:
    """The host engine's result for one harness case, in the fields of the harness's output."""
    try:
        traj = cplan.plan_c(case["motor"], case["limits"], case["move"], case["profile"])
    except EmtrajError as exc:
        return {"error": type(exc), "reason": str(exc)}
    kinds = cplan.engine().kinds
    return {"planner": traj.planner, "case_name": traj.case, "family": traj.info["family"],
            "fallback": int(traj.info["fallback"]), "tmin": traj.tmin,
            "energy_regen": traj.energy(True), "energy_no_regen": traj.energy(False),
            "arcs": [{"kind": kinds.index(a.kind), "t0": a.t0, "duration": a.duration, "k": a.k,
                      "p": a.p, "v": a.v, "a": a.a, "j": a.j} for a in traj.arcs]}


def rel_diff(x: float, y: float, scale: float = 0.0) -> float:
    """|x - y| over max(|x|, |y|, scale); inf for a NaN or one-sided infinity."""
    if x == y:  # also equal infinities
        return 0.0
    den = max(abs(x), abs(y), scale)
    if math.isnan(x) or math.isnan(y) or not math.isfinite(den):
        return math.inf
    return abs(x - y) / den


def compare(qemu: dict, host: dict, status_errors: dict) -> tuple[list[str], float]:
    """Mismatches (text) and the largest relative difference of one plan."""
    bad, worst = [], 0.0
    if "error" in host:
        code = qemu["status"]
        if code == 0 or status_errors.get(code, (None, None))[1] is not host["error"]:
            bad.append(f"status {code} on the M7, the host raised {host['error'].__name__}")
        if qemu["reason"] != host["reason"]:
            bad.append(f"reason {qemu['reason']!r} != {host['reason']!r}")
        return bad, worst
    if qemu["status"] != 0:
        return [f"status {qemu['status']} ({qemu['reason']}) on the M7, host planned"], worst
    for key in ("planner", "case_name", "family", "fallback"):
        if qemu[key] != host[key]:
            bad.append(f"{key} {qemu[key]!r} != {host[key]!r}")
    for key in ("tmin", "energy_regen", "energy_no_regen"):
        d = rel_diff(qemu[key], host[key])
        worst = max(worst, d)
        if d > REL_TOL:
            bad.append(f"{key} {qemu[key]!r} != {host[key]!r} (rel {d:.2e})")
    if len(qemu["arcs"]) != len(host["arcs"]) or qemu["n_arcs"] != len(host["arcs"]):
        bad.append(f"{qemu['n_arcs']} arcs != {len(host['arcs'])}")
        return bad, worst
    for key in ("t0", "duration", "k", "p", "v", "a", "j"):
        scale = max(abs(a[key]) for a in host["arcs"]) if host["arcs"] else 0.0
        for i, (qa, ha) in enumerate(zip(qemu["arcs"], host["arcs"])):
            d = rel_diff(qa[key], ha[key], scale)
            worst = max(worst, d)
            if d > REL_TOL:
                bad.append(f"arc {i} {key} {qa[key]!r} != {ha[key]!r} (rel {d:.2e})")
    t_scale = max(abs(a["t0"]) + abs(a["duration"]) for a in host["arcs"]) if host["arcs"] else 0.0
    for i, (qa, ha) in enumerate(zip(qemu["arcs"], host["arcs"])):
        if qa["kind"] != ha["kind"]:
            bad.append(f"arc {i} kind {qa['kind']} != {ha['kind']}")
        d = rel_diff(qa["tmid"], ha["t0"] + 0.5 * ha["duration"], t_scale)  # the host Arc has no tmid
        worst = max(worst, d)
        if d > REL_TOL:
            bad.append(f"arc {i} tmid {qa['tmid']!r} is not t0 + duration/2 (rel {d:.2e})")
    return bad, worst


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
