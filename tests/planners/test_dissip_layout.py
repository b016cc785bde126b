"""The dissipative planner's modules: their order (numerics, pieces, families and members,
ramp and hoist members, the entry), the family table, and its documentation.

The modules of host/emtraj/planners/dissipative import only the ones below them in
MODULE_ORDER and never the package itself (its __init__ is the entry, on top), so that each
reads without the ones above it; the prefix and suffix builders are named in one table
(families.PREFIXES, SUFFIXES), and docs/method.md's family table has a row for each family.
"""
from __future__ import annotations

import ast
from pathlib import Path

from emtraj.planners.dissipative import families
from emtraj.planners.dissipative.pieces import DissipSolver

ROOT = Path(__file__).resolve().parents[2]
PACKAGE = ROOT / "host" / "emtraj" / "planners" / "dissipative"
# a module may import the modules of a lower rank
MODULE_ORDER = {"search": 0, "pieces": 1, "families": 2, "members": 2, "ramps": 3, "hoist": 3, "__init__": 4}


def sibling_imports(path: Path) -> list[tuple[int, str]]:
    """(line, sibling) of every relative import of the package's own modules in `path` ("" for
    the package itself)."""
    out = []
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.ImportFrom) and node.level == 1:
            if node.module:
                out.append((node.lineno, node.module.split(".")[0]))
            else:
                out += [(node.lineno, a.name) for a in node.names]
    return out


def test_every_module_is_in_the_order():
    assert sorted(p.stem for p in PACKAGE.glob("*.py")) == sorted(MODULE_ORDER)


def test_modules_import_only_the_ones_below_them():
    bad = []
    for path in sorted(PACKAGE.glob("*.py")):
        rank = MODULE_ORDER[path.stem]
        for line, sibling in sibling_imports(path):
            if sibling == "" or sibling not in MODULE_ORDER or MODULE_ORDER[sibling] >= rank:
                bad.append(f"{path.name}:{line} imports .{sibling}")
    assert bad == []
    # the scan sees the imports it checks (the entry imports four of its siblings)
    assert {s for _, s in sibling_imports(PACKAGE / "__init__.py")} == {"families", "hoist", "pieces", "ramps"}


def test_family_table_names_solver_builders():
    assert list(families.PREFIXES) == ["arc", "braked", "cruise"]
    assert list(families.SUFFIXES) == ["brake", "short", "arc2"]
    for name, build in families.PREFIXES.items():
        assert build is getattr(DissipSolver, "prefix_" + name)
    for name, build in families.SUFFIXES.items():
        assert build is getattr(DissipSolver, "suffix_" + name)


def test_method_md_has_a_row_for_each_family():
    text = (ROOT / "docs" / "method.md").read_text(encoding="utf-8")
    section = text.split("### The dissipative structure families", 1)[1].split("\n### ", 1)[0]
    rows = [line for line in section.splitlines() if line.startswith("| ") and "---" not in line]
    names = " ".join(row.split("|")[1] for row in rows)
    for prefix in families.PREFIXES:
        for suffix in ("brake", "short"):
            assert f"{prefix}/{suffix}" in names, (prefix, suffix)
    for member in ("arc/arc2", "cruise/arc2", "ramp/brake", "step/brake", "ramp-cruise/brake",
                   "step-cruise/brake", "rise/brake", "driven-rise/brake", "driven-arc-rise/brake",
                   "rise/short", "rise/short (no cruise)", "rise/short (at vlim)"):
        assert member in names, member
    assert len(rows) == 15  # the header and 14 structures
