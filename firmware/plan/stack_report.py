"""Worst-case stack of the planner's public functions, from GCC's call-graph dumps.

Usage: python3 stack_report.py build/arm/*.ci   (the .o files must sit beside the .ci files)

Each .ci file (gcc -fcallgraph-info=su) lists the functions of one object with their frame
sizes (-fstack-usage) and their direct calls. An indirect call (the root finder's and the
minimiser's callback) reaches a function whose address is taken, read from the object's
relocations (arm-none-eabi-readelf -r: every reference to a function that is not a call or a
tail call, in the section -ffunction-sections gives the taking function). A callback is handed
down to the function that calls it (possibly through a wrapper that is itself a callback, as
the regenerative planner's root wrapper is), so an indirect call reaches the callbacks taken
by the nearest function on the path that takes any, other than the caller itself. Inlining can
merge several takers into one function, so a candidate that would lead back into a function
already on the path is dropped: the engine has no recursion (a direct call back into the path
is reported), so such a path cannot occur. The worst case of a function is its frame plus the
worst of its callees; a cycle (recursion) would make it unbounded and is reported. Library
functions (libm, snprintf) have no frame in the dumps: they are listed, not counted.
"""
from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

PUBLIC = ("emtraj_plan", "emtraj_plan_energies", "emtraj_plan_tmin")
CALL_RELOCS = {"R_ARM_THM_CALL", "R_ARM_THM_JUMP24", "R_ARM_THM_JUMP19", "R_ARM_CALL",
               "R_ARM_JUMP24", "R_ARM_PLT32"}
NODE = re.compile(r'node: \{ title: "([^"]+)" label: "([^"]*)"')
EDGE = re.compile(r'edge: \{ sourcename: "([^"]+)" targetname: "([^"]+)"')
SIZE = re.compile(r"\\n(\d+) bytes \((static|dynamic|dynamic,bounded)\)")


def main(paths):
    frames: dict[str, int] = {}
    dynamic: set[str] = set()
    calls: dict[str, list[str]] = {}
    by_name: dict[str, str] = {}
    local: dict[tuple[str, str], str] = {}  # (object, name) -> title of a static function
    address_taken: list[tuple[str, str, str]] = []  # (object, taking function, callback)
    readelf = os.environ.get("READELF", "arm-none-eabi-readelf")
    for ci in paths:
        ci = Path(ci)
        text = ci.read_text()
        for title, label in NODE.findall(text):
            m = SIZE.search(label)
            if not m:
                continue  # a declaration only: resolved by name below
            frames[title] = int(m.group(1))
            if m.group(2) != "static":
                dynamic.add(title)
            name = title.split(":")[-1]
            if ":" in title:
                local[(ci.stem, name)] = title
            else:
                by_name[name] = title
        for src, dst in EDGE.findall(text):
            calls.setdefault(src, []).append(dst)
        obj = ci.with_suffix(".o")
        out = subprocess.run([readelf, "-rW", str(obj)], capture_output=True, text=True, check=True).stdout
        section = ""
        for line in out.splitlines():
            m = re.match(r"Relocation section '\.rel\.text\.([^']+)'", line)
            if m:
                section = m.group(1)
                continue
            parts = line.split()
            if len(parts) >= 5 and parts[2].startswith("R_ARM_") and parts[2] not in CALL_RELOCS:
                address_taken.append((ci.stem, section, parts[4]))

    def resolve(title, obj=None):
        if title in frames:
            return title
        name = title.split(":")[-1]
        if obj is not None and (obj, name) in local:
            return local[(obj, name)]
        return by_name.get(name)

    taken: dict[str, list[str]] = {}  # taking function -> the callbacks it takes
    for obj, taker, name in address_taken:
        t, cb = resolve(taker, obj), resolve(name, obj)
        if t is not None and cb is not None:
            taken.setdefault(t, []).append(cb)
    callbacks = sorted({cb for cbs in taken.values() for cb in cbs})
    externals: set[str] = set()
    memo: dict[tuple[str, str | None], tuple[int, list[str]]] = {}

    class Recursion(Exception):
        pass

    def worst(title, path=()):
        here = path + (title,)
        if title in path:
            raise Recursion(" -> ".join(here))
        taker = next((t for t in reversed(here) if t in taken), None)
        if (title, taker) in memo and not any(t in memo[(title, taker)][1] for t in path):
            return memo[(title, taker)]
        best, chain = 0, []
        for callee in calls.get(title, []):
            indirect = callee == "__indirect_call"
            if indirect:
                if taker is None:
                    raise SystemExit(f"stack_report: {title} calls a function pointer of unknown origin")
                targets = [t for t in taken[taker] if t != title]
            else:
                targets = [resolve(callee)]
            if targets == [None]:
                externals.add(callee)
                continue
            for t in targets:
                try:
                    w, c = worst(t, here)
                except Recursion:
                    if not indirect:
                        raise
                    continue  # a callback of a merged taker that cannot be reached here
                if w > best:
                    best, chain = w, c
        memo[(title, taker)] = (frames[title] + best, [title] + chain)
        return memo[(title, taker)]

    print("worst-case stack along the call graph (bytes; libm and libc frames not counted):")
    for name in PUBLIC:
        title = resolve(name)
        if title is None:
            continue
        try:
            total, chain = worst(title)
        except Recursion as exc:
            raise SystemExit(f"stack_report: recursion through {exc}") from None
        print(f"  {name}: {total}  ({' > '.join(t.split(':')[-1] + f' {frames[t]}' for t in chain)})")
    if callbacks:
        print("  indirect calls may reach: " + ", ".join(t.split(":")[-1] for t in callbacks))
    if dynamic:
        print("  dynamic frames: " + ", ".join(sorted(dynamic)))
    if externals:
        print("  library functions called: " + ", ".join(sorted(externals)))


if __name__ == "__main__":
    main(sys.argv[1:])
