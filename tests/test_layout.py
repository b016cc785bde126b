"""The package's layering: host/emtraj's folders are the pipeline, and imports point only down.

Every module's imports are read with `ast` (function-local ones too) and checked:

* no import circle among host/emtraj's modules;
* each folder imports only itself and the folders below it, in LAYERS order; the bottom
  utilities (errors, fileio, progress) import only each other and are importable from
  anywhere; the package root (emtraj/__init__.py: the public API, and __version__), __main__
  and cli sit on top.

And the tests' own rule: no file under tests/ imports a test_*.py module; shared helpers live in
conftest.py or a tests-only module (support.py, firmware/ep_structs.py, firmware/qemu_support.py).
"""
from __future__ import annotations

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "host" / "emtraj"

BOTTOM = ("emtraj.errors", "emtraj.fileio", "emtraj.progress")
# The folders, lowest first: a module may import from its own folder and from those before it.
LAYERS = ("axis", "motion", "planners", "codegen", "rig", "verify", "commands")
TOP = ("emtraj", "emtraj.__main__", "emtraj.cli")


def module_name(path: Path) -> str:
    parts = list(path.relative_to(PACKAGE.parent).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def modules() -> dict[str, Path]:
    return {module_name(p): p for p in sorted(PACKAGE.rglob("*.py"))}


def imports(path: Path, name: str, known: set[str]) -> list[tuple[int, str]]:
    """(line, module) of every emtraj module this file imports."""
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    out = []
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            out += [(node.lineno, a.name) for a in node.names if a.name.split(".")[0] == "emtraj"]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[:len(package.split(".")) - (node.level - 1)]
                mod = ".".join(base + ([node.module] if node.module else []))
            else:
                mod = node.module or ""
            if mod.split(".")[0] != "emtraj":
                continue
            for a in node.names:  # `from pkg import module` imports the module
                out.append((node.lineno, f"{mod}.{a.name}" if f"{mod}.{a.name}" in known else mod))
    return out


def rank(name: str) -> int:
    """The module's place in the pipeline: -1 the bottom utilities, len(LAYERS) the top."""
    if name in BOTTOM:
        return -1
    if name in TOP:
        return len(LAYERS)
    folder = name.split(".")[1]
    if folder not in LAYERS:
        raise AssertionError(f"{name}: folder '{folder}' is not in LAYERS (place it in the pipeline order)")
    return LAYERS.index(folder)


def graph() -> tuple[dict[str, list[tuple[int, str]]], dict[str, Path]]:
    mods = modules()
    known = set(mods)
    return {name: [(line, m) for line, m in imports(path, name, known) if m != name]
            for name, path in mods.items()}, mods


def upward_imports(edges, mods) -> list[str]:
    bad = []
    for name, deps in edges.items():
        for line, dep in deps:
            if dep not in mods:
                bad.append(f"{mods[name].relative_to(PACKAGE.parent)}:{line} imports {dep}, which is not a module")
                continue
            if dep == "emtraj":
                continue  # the root: __version__ (and the public API) importable from anywhere
            r_from, r_to = rank(name), rank(dep)
            allowed = r_to == -1 if r_from == -1 else r_to <= r_from
            if not allowed:
                where = "the bottom utilities" if r_from == -1 else name.split(".")[1] if r_from < len(LAYERS) else "the top"
                bad.append(f"{mods[name].relative_to(PACKAGE.parent)}:{line} imports {dep}: "
                           f"{where} may import only from {'each other' if r_from == -1 else 'its own folder and the ones below it'}")
    return bad


def find_cycle(edges) -> list[str] | None:
    """One import circle (the modules in order, the first repeated at the end), or None."""
    state: dict[str, int] = {}  # 1 on the stack, 2 done
    stack: list[str] = []

    def visit(n):
        state[n] = 1
        stack.append(n)
        for _line, m in edges.get(n, ()):
            if state.get(m) == 1:
                return stack[stack.index(m):] + [m]
            if m not in state:
                found = visit(m)
                if found:
                    return found
        stack.pop()
        state[n] = 2
        return None

    for n in sorted(edges):
        if n not in state:
            found = visit(n)
            if found:
                return found
    return None


def test_every_module_has_a_place_in_the_pipeline():
    for name in modules():
        rank(name)  # raises with the folder's name


def test_no_import_circle():
    edges, _ = graph()
    cycle = find_cycle(edges)
    assert cycle is None, "import circle: " + " -> ".join(cycle)


def test_imports_point_only_down():
    edges, mods = graph()
    bad = upward_imports(edges, mods)
    assert not bad, "\n".join(bad)


def test_the_checks_catch_an_upward_import_and_a_circle():
    edges, mods = graph()
    before = upward_imports(edges, mods)
    planted = dict(edges)
    planted["emtraj.axis.config"] = edges["emtraj.axis.config"] + [(1, "emtraj.planners.duration")]
    assert upward_imports(planted, mods) == before + [
        "emtraj/axis/config.py:1 imports emtraj.planners.duration: axis may import only from its own folder "
        "and the ones below it"]
    assert find_cycle(planted) is not None  # duration -> planners -> ... -> axis.config -> duration
    planted = dict(edges)
    planted["emtraj.errors"] = edges["emtraj.errors"] + [(1, "emtraj.motion.arcs")]
    assert len(upward_imports(planted, mods)) == len(before) + 1
    with pytest.raises(AssertionError, match="folder 'plots' is not in LAYERS"):
        rank("emtraj.plots.figures")


# -- the tests: helpers live in conftest.py or tests-only modules, never in a test file ---------------
TESTS = Path(__file__).resolve().parent


def imports_of_test_files(root: Path = TESTS) -> list[str]:
    """(file:line imports module) of every import of a test_*.py module by any file under root."""
    bad = []
    for path in sorted(root.rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            names = [a.name for a in node.names] if isinstance(node, ast.Import) else \
                [node.module or ""] if isinstance(node, ast.ImportFrom) else []
            bad += [f"{path.relative_to(root)}:{node.lineno} imports {n}" for n in names
                    if n.split(".")[-1].startswith("test_")]
    return bad


def test_no_test_file_imports_another():
    bad = imports_of_test_files()
    assert not bad, "move the shared helper to conftest.py or a tests-only module:\n" + "\n".join(bad)


def test_the_check_catches_a_test_file_imported(tmp_path):
    (tmp_path / "test_a.py").write_text("def helper():\n    return 1\n")
    (tmp_path / "test_b.py").write_text("import math\n\ndef test_b():\n    from test_a import helper\n")
    (tmp_path / "support.py").write_text("import test_a\n")
    assert imports_of_test_files(tmp_path) == ["support.py:1 imports test_a", "test_b.py:4 imports test_a"]
