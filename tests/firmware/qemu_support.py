"""Tests-only helpers of the emulated Cortex-M7 tests (test_cplan_qemu, test_on_target): the
tools they need, the QEMU harness module (firmware/plan/qemu/qemu_harness.py), and the comparison
of an M7 result with the host C engine's (imported as `from qemu_support import ...`)."""
from __future__ import annotations

import importlib.util
import math
import shutil
import subprocess
import sys
from pathlib import Path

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

def harness_module():
    spec = importlib.util.spec_from_file_location("qemu_harness", QEMU_DIR / "qemu_harness.py")
    mod = importlib.util.module_from_spec(spec)
    sys.modules.setdefault("qemu_harness", mod)
    spec.loader.exec_module(mod)
    return mod


qh = harness_module()


def host_result(cplan, case) -> dict:
    """The host engine's result for one harness case, in the fields of the harness's output."""
    try:
        traj = cplan.plan_c(case["motor"], case["limits"], case["move"], case["profile"])
    except EmtrajError as exc:
        return {"error": type(exc), "reason": str(exc)}
    kinds = cplan.engine().kinds
    return {"planner": traj.planner, "case_name": traj.case, "family": traj.meta.family,
            "fallback": int(traj.meta.is_fallback), "tmin": traj.tmin,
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
