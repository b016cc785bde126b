"""The bad-input corpus (tests/bad_inputs/, issue 7): every file against `plan`, `gen` and `sim`.

Each file must give exit status 2 and exactly one line on stderr that names
the problem (the fragment in bad_inputs/expected.toml), no traceback, and no
output file, whole or partial: the temporary output folder stays empty or
absent.  The commands run in-process through `emtraj.cli.main` (one Python
start-up per file and command would cost minutes), with warnings recorded as
the stderr lines they would print; a few files also run as real processes.
"""
from __future__ import annotations

import io
import re
import subprocess
import sys
import traceback
import warnings
from contextlib import redirect_stderr, redirect_stdout
from pathlib import Path

import pytest

try:
    import tomllib
except ModuleNotFoundError:  # pragma: no cover - Python 3.10
    import tomli as tomllib

from emtraj.cli import main

CORPUS = Path(__file__).resolve().parent / "bad_inputs"
MANIFEST = CORPUS / "expected.toml"
EXPECTED = tomllib.loads(MANIFEST.read_text(encoding="utf-8"))
FILES = sorted(p.name for p in CORPUS.iterdir() if p.name != MANIFEST.name)
COMMANDS = ("plan", "gen", "sim")

# Files that `emtraj sim` (host/emtraj/commands/sim.py, not ours to edit) still gets wrong:
# name -> reason.  Each is reported to its owner; the test runs and is marked xfail(strict).
SIM_KNOWN: dict[str, str] = {}


def argv(command: str, axis: Path, out: Path) -> list[str]:
    if command == "plan":
        return ["plan", str(axis), "--csv", str(out / "samples.csv")]
    if command == "gen":
        return ["gen", str(axis), "--out", str(out)]
    return ["sim", str(axis), "--runs", "1", "--out", str(out)]


def run_inprocess(args):
    """(exit status, stderr lines, stdout, traceback or None) of `emtraj ARGS`."""
    err, out = io.StringIO(), io.StringIO()
    tb = None
    with warnings.catch_warnings(record=True) as caught, redirect_stderr(err), redirect_stdout(out):
        warnings.simplefilter("always")
        try:
            rc = main(args)
        except SystemExit as exc:  # argparse
            rc = exc.code
        except BaseException:  # would be a traceback on a real terminal
            rc, tb = 1, traceback.format_exc()
    lines = err.getvalue().splitlines() + [f"{w.category.__name__}: {w.message}" for w in caught]
    return rc, lines, out.getvalue(), tb


def test_manifest_matches_the_corpus():
    assert len(FILES) >= 30
    assert sorted(EXPECTED) == FILES, "every corpus file needs an entry in expected.toml, and only those"
    for name, entry in EXPECTED.items():
        assert set(entry) == {"why", "fragment"}, name
        re.compile(entry["fragment"])


def test_corpus_covers_the_issue():
    """Issue 7, point 3: the kinds of bad input the corpus must hold."""
    kinds = {"malformed_": 3, "type_": 3, "missing_": 2, "unknown_": 2, "nan_": 1, "inf_": 1,
             "negative_": 3, "zero_": 3, "infeasible_": 1, "absurd_": 4}
    for prefix, at_least in kinds.items():
        assert sum(f.startswith(prefix) for f in FILES) >= at_least, prefix
    text = {f: (CORPUS / f).read_bytes() for f in FILES}
    assert any(b"1e300" in t for t in text.values()) and any(b"1e-300" in t for t in text.values())
    assert any(len(t) == 0 for t in text.values()), "an empty file"
    assert any(b"\x80" in t or b"\xff" in t for t in text.values()), "a binary file"


def _cases():
    for name in FILES:
        for command in COMMANDS:
            marks = []
            if command == "sim" and name in SIM_KNOWN:
                marks.append(pytest.mark.xfail(reason=SIM_KNOWN[name], strict=True))
            yield pytest.param(name, command, id=f"{command}-{name}", marks=marks)


@pytest.mark.parametrize("name, command", list(_cases()))
def test_bad_input(tmp_path, name, command):
    axis = CORPUS / name
    before = axis.read_bytes()
    out = tmp_path / "out"
    rc, lines, stdout, tb = run_inprocess(argv(command, axis, out))
    assert tb is None, f"emtraj {command} raised instead of reporting:\n{tb}"
    assert rc == 2, (rc, lines)
    assert len(lines) == 1, f"expected one line on stderr, got {len(lines)}: {lines}"
    assert "Traceback" not in lines[0]
    assert lines[0].startswith(f"emtraj {command}: error: "), lines[0]
    assert re.search(EXPECTED[name]["fragment"], lines[0]), (EXPECTED[name]["fragment"], lines[0])
    assert stdout == ""
    assert not out.exists() or list(out.iterdir()) == [], sorted(p.name for p in out.iterdir())
    assert sorted(p.name for p in tmp_path.iterdir()) in ([], ["out"])
    assert axis.read_bytes() == before


@pytest.mark.parametrize("name, command", [("binary.bin", "plan"), ("lambda_out_of_range.toml", "gen"),
                                           ("infeasible_duration.toml", "sim")])
def test_bad_input_real_process(tmp_path, name, command):
    """The same contract through a real `python -m emtraj` process (exit status, raw stderr)."""
    out = tmp_path / "out"
    r = subprocess.run([sys.executable, "-m", "emtraj", *argv(command, CORPUS / name, out)],
                       capture_output=True, text=True, cwd=tmp_path)
    assert r.returncode == 2, r.stderr
    lines = r.stderr.splitlines()
    assert len(lines) == 1 and "Traceback" not in r.stderr, r.stderr
    assert re.search(EXPECTED[name]["fragment"], lines[0]), lines[0]
    assert r.stdout == ""
    assert not out.exists() or list(out.iterdir()) == []
    assert sorted(p.name for p in tmp_path.iterdir()) in ([], ["out"])


# -- outputs that cannot be written (not in the corpus: the input is good, the output path is not) ----

GOOD_AXIS = Path(__file__).resolve().parents[1] / "examples" / "numerical_200ms.toml"


@pytest.mark.parametrize("command", [
    "plan", "gen", "sim",
])
def test_output_path_that_is_a_file(tmp_path, command):
    blocker = tmp_path / "blocker"
    blocker.write_text("not a folder\n")
    out = blocker if command != "plan" else blocker / "sub"
    args = argv(command, GOOD_AXIS, out)
    if command == "plan":
        args[-1] = str(blocker / "samples.csv")
    rc, lines, stdout, tb = run_inprocess(args)
    assert tb is None, f"emtraj {command} raised instead of reporting:\n{tb}"
    assert rc == 2 and len(lines) == 1, (rc, lines)
    assert str(blocker) in lines[0]
    assert blocker.read_text() == "not a folder\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["blocker"]
