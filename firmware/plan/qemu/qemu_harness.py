"""The QEMU harness's problems (written as cases.h) and its output (parsed, summarised).

    python3 qemu_harness.py cases OUT.h     the C header of every plan (the Makefile runs it)
    python3 qemu_harness.py report LOG      a table of LOG (the output of `make run`):
                                            instructions, time at 600 MHz, stack per plan
    python3 qemu_harness.py ontarget-cases OUT.h
                                            the plans of the on-target path (`make ontarget-run`):
                                            the paper's two cases both ways, the lab tests of
                                            Table 4 (emtraj.rig.demo.TESTS) and the bench problems
    python3 qemu_harness.py ontarget-table LOG
                                            that run's figures as BENCHMARKS.md's Markdown tables

The problems: the paper's numerical case at 0.20 s and 0.185 s and the lab flywheel
(examples/*.toml) with every profile, and the first BENCH_PROBLEMS problems of emtraj's
bench generator (`emtraj.verify.randomcases.bench_problem`, seeds 0, 1, ...) planned both ways.
Every input is written as a C99 hex float, so the harness plans exactly the doubles the host
does; tests/firmware/test_cplan_qemu.py imports `harness_cases()` and `parse_output()` to plan the
same list on the host and compare.
"""
from __future__ import annotations

import math
import statistics
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[2]
if str(ROOT / "host") not in sys.path:
    sys.path.insert(0, str(ROOT / "host"))  # works with or without `pip install -e .`

from emtraj.planners.axisfile import load_axis  # noqa: E402
from emtraj.fileio import atomic_write_text  # noqa: E402
from emtraj.verify.randomcases import bench_problem  # noqa: E402

EXAMPLES = ("numerical_200ms", "numerical_185ms", "lab_flywheel")
BENCH_PROBLEMS = 20

# emtraj_plan.h's EMTRAJ_PROFILE_* codes
PROFILES = {"regenerative": 0, "dissipative": 1, "double-s": 2, "trapezoid": 3}
EXAMPLE_PROFILES = ("regenerative", "dissipative", "double-s", "trapezoid")
BENCH_PROFILES = ("regenerative", "dissipative")

CLOCK_HZ = 600e6  # the Teensy 4.1's Cortex-M7 (i.MX RT1062) core clock, Hz

# Fields of the harness's output lines (harness.c print_case), in their order.
CASE_INT_FIELDS = ("profile", "status", "fallback", "n_arcs", "insns", "stack")
CASE_FLOAT_FIELDS = ("tmin", "energy_regen", "energy_no_regen", "lambda")
CASE_TEXT_FIELDS = ("planner", "family", "case_name", "reason")
ARC_FLOAT_FIELDS = ("t0", "tmid", "duration", "k", "p", "v", "a", "j")


def harness_cases() -> list[dict]:
    """Every plan of the harness, in its order: name, profile code, motor, limits, move."""
    problems = []
    for name in EXAMPLES:
        axis = load_axis(ROOT / "examples" / f"{name}.toml")
        problems.append((name, axis.motor, axis.limits, axis.move, EXAMPLE_PROFILES))
    for seed in range(BENCH_PROBLEMS):
        p = bench_problem(seed)
        problems.append((f"bench{seed}", p.motor, p.limits, p.move, BENCH_PROFILES))
    cases = []
    for name, motor, limits, move, profiles in problems:
        for prof in profiles:
            cases.append({"name": f"{name}/{prof}", "problem": name, "profile": prof,
                          "motor": motor, "limits": limits, "move": move})
    return cases


def ontarget_cases() -> list[dict]:
    """The plans the firmware makes with its `plan` command (emtraj_move_plan, harness.c built
    with HARNESS_ON_TARGET): the paper's numerical case at 0.20 s and 0.185 s both ways, the five
    lab tests of Table 4 on the lab flywheel (with and without the velocity limit, as the demo
    plans them; test 5 the trapezoid) and the bench problems both ways."""
    import dataclasses

    from emtraj.rig.demo import TESTS

    cases = []
    for name in EXAMPLES[:2]:
        axis = load_axis(ROOT / "examples" / f"{name}.toml")
        for prof in BENCH_PROFILES:
            cases.append({"name": f"{name}/{prof}", "problem": name, "profile": prof, "motor": axis.motor,
                          "limits": axis.limits, "move": axis.move})
    lab = load_axis(ROOT / "examples" / "lab_flywheel.toml")
    for t in TESTS:
        prof = {"optreg": "regenerative", "optdis": "dissipative", "trap": "trapezoid"}[t.kind]
        limits = lab.limits if t.vlim is not False else dataclasses.replace(lab.limits, velocity=math.inf)
        cases.append({"name": f"lab_test{t.number}/{prof}", "problem": f"lab_test{t.number}", "profile": prof,
                      "motor": lab.motor, "limits": limits, "move": lab.move})
    for seed in range(BENCH_PROBLEMS):
        p = bench_problem(seed)
        for prof in BENCH_PROFILES:
            cases.append({"name": f"bench{seed}/{prof}", "problem": f"bench{seed}", "profile": prof,
                          "motor": p.motor, "limits": p.limits, "move": p.move})
    return cases


def c_double(x: float) -> str:
    """The exact C99 literal of a double (INFINITY for no limit)."""
    if math.isinf(x):
        return "INFINITY" if x > 0 else "-INFINITY"
    if math.isnan(x):
        raise ValueError("NaN input")
    return float(x).hex()


def render(cases: list[dict]) -> str:
    """cases.h: the harness_case_t table (harness.c) of `cases`."""
    def group(values):
        return "{" + ", ".join(c_double(v) for v in values) + "}"

    lines = ["/* cases.h - generated by firmware/plan/qemu/qemu_harness.py; do not edit. */",
             "static const harness_case_t harness_cases[] = {"]
    for c in cases:
        m, lim, mv = c["motor"], c["limits"], c["move"]
        motor = group((m.inertia, m.viscous_friction, m.constant_torque, m.resistance,
                       m.torque_constant, m.gravity_torque))
        lines.append(f'    {{"{c["name"]}", {PROFILES[c["profile"]]},')
        lines.append(f"     {motor},")
        lines.append(f"     {group((lim.velocity, lim.acceleration, lim.jerk))},")
        lines.append(f"     {group((mv.start, mv.end, mv.duration))}}},")
    lines.append("};")
    return "\n".join(lines) + "\n"


def parse_output(text: str) -> dict:
    """The harness's output as {"header": {...}, "summary": {...}, "cases": [per plan]}.

    Each plan: "name", its fields (CASE_INT_FIELDS, CASE_FLOAT_FIELDS as printed), its texts
    (CASE_TEXT_FIELDS) and "arcs" (a list of dicts of kind and ARC_FLOAT_FIELDS)."""
    out = {"header": {}, "summary": {}, "heap": {}, "cases": []}
    cases = out["cases"]
    for line in text.splitlines():
        word, _, rest = line.partition(" ")
        if word in ("harness", "summary", "heap"):  # heap: the on-target build's allocation count
            out["header" if word == "harness" else word] = {
                k: v for k, _, v in (t.partition("=") for t in rest.split()) if _}
        elif word == "case":
            idx, *tokens = rest.split()
            if int(idx) != len(cases):
                raise ValueError(f"harness output: case {idx} out of order")
            kv = dict(t.split("=", 1) for t in tokens)
            rec = {"name": kv["name"], "arcs": []}
            rec.update({k: "" for k in CASE_TEXT_FIELDS})
            rec.update({k: int(kv[k]) for k in CASE_INT_FIELDS})
            rec.update({k: float(kv[k]) for k in CASE_FLOAT_FIELDS})
            cases.append(rec)
        elif word in CASE_TEXT_FIELDS:
            idx, _, txt = rest.partition(" ")
            cases[int(idx)][word] = txt
        elif word == "arc":
            idx, i, *tokens = rest.split()
            kv = dict(t.split("=", 1) for t in tokens)
            arc = {"kind": int(kv["kind"])}
            arc.update({k: float(kv[k]) for k in ARC_FLOAT_FIELDS})
            cases[int(idx)]["arcs"].append(arc)
    return out


def report(parsed: dict) -> str:
    """Per plan: status, family, arcs, instructions and their time at CLOCK_HZ, stack; then
    per profile, over the plans that succeeded: median and largest count, deepest stack."""
    rows = [f"{'plan':<34} {'st':>2} {'family':<14} {'arcs':>4} {'insns':>10} "
            f"{'us@600MHz':>10} {'stack B':>8}"]
    for c in parsed["cases"]:
        us = c["insns"] / CLOCK_HZ * 1e6
        rows.append(f"{c['name']:<34} {c['status']:>2} {c['family'] or '-':<14} {c['n_arcs']:>4} "
                    f"{c['insns']:>10} {us:>10.1f} {c['stack']:>8}")
    rows.append("")
    rows.append(f"{'profile (status 0)':<20} {'plans':>5} {'median insns':>12} {'us':>8} "
                f"{'max insns':>10} {'us':>8} {'max stack B':>11}")
    for prof in PROFILES:
        ok = [c for c in parsed["cases"] if c["name"].endswith("/" + prof) and c["status"] == 0]
        if not ok:
            continue
        counts = sorted(c["insns"] for c in ok)
        med, top = statistics.median(counts), counts[-1]
        rows.append(f"{prof:<20} {len(ok):>5} {med:>12.0f} {med / CLOCK_HZ * 1e6:>8.1f} "
                    f"{top:>10} {top / CLOCK_HZ * 1e6:>8.1f} {max(c['stack'] for c in ok):>11}")
    rows.append(f"(time = instructions / {CLOCK_HZ / 1e6:g} MHz, one instruction per cycle: "
                "an estimate, see README.md)")
    return "\n".join(rows) + "\n"


ONTARGET_LABELS = {"numerical_200ms": "paper 0.20 s", "numerical_185ms": "paper 0.185 s"}


def ontarget_table(parsed: dict) -> str:
    """The on-target run (`make ontarget-run`) as the Markdown tables of BENCHMARKS.md and
    docs/firmware.md: each example plan, then the bench problems' median and largest."""
    rows = ["| plan | family | arcs | instructions | ms at 600 MHz | stack B |", "|---|---|---|---|---|---|"]
    cases = parsed["cases"]
    for c in cases:
        problem, prof = c["name"].split("/")
        if problem.startswith("bench"):
            continue
        label = ONTARGET_LABELS.get(problem, problem.replace("lab_test", "lab test "))
        rows.append(f"| {label}, {prof} | {c['family'] or '-'} | {c['n_arcs']} | {c['insns']:,} | "
                    f"{c['insns'] / CLOCK_HZ * 1e3:.3g} | {c['stack']:,} |")
    rows += ["", "| 20 bench problems (seeds 0-19) | median instructions | ms | max instructions | ms "
             "| max stack B |", "|---|---|---|---|---|---|"]
    for prof in BENCH_PROFILES:
        b = [c for c in cases if c["name"].startswith("bench") and c["name"].endswith("/" + prof)]
        counts = sorted(c["insns"] for c in b)
        med = statistics.median(counts)
        rows.append(f"| {prof} | {med:,.0f} | {med / CLOCK_HZ * 1e3:.3g} | {counts[-1]:,} | "
                    f"{counts[-1] / CLOCK_HZ * 1e3:.3g} | {max(c['stack'] for c in b):,} |")
    return "\n".join(rows) + "\n"


def main(argv: list[str]) -> int:
    if len(argv) == 3 and argv[1] == "cases":
        atomic_write_text(Path(argv[2]), render(harness_cases()))
        return 0
    if len(argv) == 3 and argv[1] == "ontarget-cases":
        atomic_write_text(Path(argv[2]), render(ontarget_cases()))
        return 0
    if len(argv) == 3 and argv[1] == "ontarget-table":
        sys.stdout.write(ontarget_table(parse_output(Path(argv[2]).read_text())))
        return 0
    if len(argv) == 3 and argv[1] == "report":
        try:
            text = Path(argv[2]).read_text()
        except OSError as exc:
            print(f"qemu_harness.py: cannot read {argv[2]}: {exc.strerror}", file=sys.stderr)
            return 2
        sys.stdout.write(report(parse_output(text)))
        return 0
    print("usage: qemu_harness.py cases OUT.h | ontarget-cases OUT.h | report LOG | ontarget-table LOG",
          file=sys.stderr)
    return 2


if __name__ == "__main__":
    sys.exit(main(sys.argv))
