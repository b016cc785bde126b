"""The bad-input corpus (tests/bad_inputs/): every file against `plan`, `gen` and `sim`.

Each file must give exit status 2 and exactly one line on stderr that names
the problem (the fragment in bad_inputs/expected.toml), no traceback, and no
output file, whole or partial: the temporary output folder stays empty or
absent.  Moves the drive cannot give (plan = "warning") are refused by gen and
sim alike, and `plan` prints the same line as a warning and exits 0.  Below the
corpus: outputs that cannot be written (a folder that cannot be written, a full
disk, a closed stdout pipe) in every command that writes, and gen's files
landing together or not at all.  The commands run in-process through `emtraj.cli.main` (one Python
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

CORPUS = Path(__file__).resolve().parents[1] / "bad_inputs"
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
        assert set(entry) in ({"why", "fragment"}, {"why", "fragment", "plan"}), name
        assert entry.get("plan", "warning") == "warning", name
        re.compile(entry["fragment"])


def test_corpus_covers_the_issue():
    """The kinds of bad input the corpus must hold, each at least this often."""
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
    if command == "plan" and EXPECTED[name].get("plan") == "warning":
        assert rc == 0 and len(lines) == 1, (rc, lines)
        assert lines[0].startswith("emtraj plan: warning: "), lines[0]
        assert re.search(EXPECTED[name]["fragment"], lines[0]), (EXPECTED[name]["fragment"], lines[0])
        assert "drive" in stdout and (out / "samples.csv").is_file()
        return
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

GOOD_AXIS = Path(__file__).resolve().parents[2] / "examples" / "numerical_200ms.toml"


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


# -- drive limits: --allow-saturation ---------------------------------------------------------------

OVER = CORPUS / "drive_voltage_exceeded.toml"


def test_allow_saturation_lets_gen_go_ahead(tmp_path):
    out = tmp_path / "out"
    rc, lines, stdout, tb = run_inprocess(["gen", str(OVER), "--out", str(out), "--allow-saturation"])
    assert tb is None and rc == 0, lines
    assert len(lines) == 1
    assert lines[0].startswith("emtraj gen: warning: the move needs a peak motor voltage of 81.98 V")
    assert sorted(p.name for p in out.iterdir()) == ["emtraj_params.h", "emtraj_trajectory.h"]
    banner = (out / "emtraj_params.h").read_text()
    assert f"emtraj gen {OVER.name} --out DIR --mode coeffs --allow-saturation\n" in banner
    # and without the flag, --check refuses the same move as gen does
    rc, lines, _, _ = run_inprocess(["gen", str(OVER), "--out", str(out), "--check"])
    assert rc == 2 and "--allow-saturation" in lines[0]


def test_allow_saturation_lets_flash_dry_run_go_ahead(tmp_path):
    rc, lines, stdout, tb = run_inprocess(["flash", "--dry-run", "--gen", str(OVER)])
    assert tb is None and rc == 2 and len(lines) == 1 and "81.98 V" in lines[0], lines
    rc, lines, stdout, tb = run_inprocess(["flash", "--dry-run", "--gen", str(OVER), "--allow-saturation"])
    assert tb is None and rc == 0, lines
    assert lines[0].startswith("emtraj flash: warning: ") and "# would render" in stdout


def test_flash_refuses_a_period_the_sketch_does_not_tick(tmp_path):
    """The 400 W servo's 50 us period runs in `emtraj sim` only: the sketch's tick is 1 ms."""
    from emtraj.commands.flash import sketch_tick_s
    from emtraj.rig.sim import source_root
    assert sketch_tick_s(source_root()) == pytest.approx(1e-3, rel=1e-12)
    servo = Path(__file__).resolve().parents[2] / "examples" / "servo_400w.toml"
    rc, lines, stdout, tb = run_inprocess(["flash", "--dry-run", "--gen", str(servo)])
    assert tb is None and rc == 2 and len(lines) == 1 and stdout == "", (lines, stdout)
    assert "period = 5e-05 s" in lines[0] and "ticks every 0.001 s" in lines[0]
    # a gen/ rendered at another period is refused too, before any tool runs
    gen = tmp_path / "gen"
    gen.mkdir()
    (gen / "emtraj_params.h").write_text("#define EMTRAJ_CTRL_PERIOD EMTRAJ_R(5e-05) /* s */\n")
    from emtraj.commands.flash import gen_period, require_sketch_period
    from emtraj.errors import EmtrajError
    assert gen_period(gen) == 5e-05
    with pytest.raises(EmtrajError, match="ticks every 0.001 s"):
        require_sketch_period(gen_period(gen), source_root(), "gen")
    require_sketch_period(1e-3, source_root(), "gen")  # the lab period is accepted


def test_allow_saturation_lets_sim_go_ahead(tmp_path):
    """The saturated numerical case runs, and the drive's saturation shows in the report."""
    out = tmp_path / "out"
    rc, lines, stdout, tb = run_inprocess(["sim", str(OVER), "--runs", "1", "--out", str(out), "--no-plot",
                                           "--allow-saturation", "--json"])
    assert tb is None, tb
    assert lines[0].startswith("emtraj sim: warning: the move needs a peak motor voltage of 81.98 V")
    import json
    rep = json.loads(stdout)
    assert rep["peak_motor_voltage_V"] == pytest.approx(24.0, rel=1e-9) and rep["saturated_ticks"] > 0


# -- outputs that cannot be written: one line, exit 2, nothing half-written -----------------------------

LAB = Path(__file__).resolve().parents[2] / "examples" / "lab_flywheel.toml"
UNWRITABLE = Path("/proc")  # a folder that exists and cannot be written, even by root


def _writing_commands(out: Path) -> dict:
    """Every command that writes, with `out` as its output (a folder, or a file in it)."""
    return {
        "plan": ["plan", str(GOOD_AXIS), "--csv", str(out / "s.csv")],
        "gen": ["gen", str(GOOD_AXIS), "--out", str(out)],
        "sim": ["sim", str(LAB), "--runs", "1", "--out", str(out)],
        "bench": ["bench", "--problems", "2", "--referee", "0", "--jobs", "1", "--compare", "0", "--quiet",
                  "--out", str(out)],
        "identify": ["identify", str(CORPUS / "empty.toml"), "--out", str(out / "identified.toml")],
        "demo": ["demo", "--runs", "1", "--no-progress", "--no-plots", "--out", str(out)],
    }


@pytest.mark.parametrize("command", ["plan", "gen", "sim", "bench", "identify", "demo"])
def test_an_output_folder_that_cannot_be_written(command):
    if not UNWRITABLE.is_dir():
        pytest.skip("no /proc")
    rc, lines, stdout, tb = run_inprocess(_writing_commands(UNWRITABLE)[command])
    assert tb is None, f"emtraj {command} raised instead of reporting:\n{tb}"
    assert rc == 2 and len(lines) == 1, (rc, lines)
    assert lines[0].startswith(f"emtraj {command}: error: ") and str(UNWRITABLE) in lines[0], lines[0]
    assert stdout == ""


class _FullDisk:
    """tempfile with mkstemp's file descriptor on /dev/full: every write fails with ENOSPC, as on a
    full disk (the temporary file itself is created, so its removal is tested too)."""

    def __init__(self):
        import tempfile
        self._real = tempfile

    def mkstemp(self, *args, **kwargs):
        import os
        fd, path = self._real.mkstemp(*args, **kwargs)
        full = os.open("/dev/full", os.O_WRONLY)
        os.dup2(full, fd)
        os.close(full)
        return fd, path

    def __getattr__(self, name):
        return getattr(self._real, name)


@pytest.mark.parametrize("command", ["plan", "gen", "bench"])
def test_a_full_disk_is_one_line_and_leaves_nothing(tmp_path, monkeypatch, command):
    if not Path("/dev/full").exists():
        pytest.skip("no /dev/full")
    import emtraj.fileio as fileio
    out = tmp_path / "out"
    out.mkdir()
    monkeypatch.setattr(fileio, "tempfile", _FullDisk())
    rc, lines, stdout, tb = run_inprocess(_writing_commands(out)[command])
    assert tb is None, f"emtraj {command} raised instead of reporting:\n{tb}"
    assert rc == 2 and len(lines) == 1, (rc, lines)
    assert "No space left on device" in lines[0], lines[0]
    assert list(out.iterdir()) == [], sorted(p.name for p in out.iterdir())  # no file, no temporary


def test_a_full_disk_during_sim_leaves_no_temporary(tmp_path, monkeypatch):
    """A full disk in sim (at its generated C, the first file it writes): one line, exit 2, and
    nothing in --out."""
    import emtraj.fileio as fileio
    out = tmp_path / "out"
    monkeypatch.setattr(fileio, "tempfile", _FullDisk())
    rc, lines, stdout, tb = run_inprocess(_writing_commands(out)["sim"] + ["--no-plot"])
    assert tb is None, tb
    assert rc == 2 and len(lines) == 1 and "No space left on device" in lines[0], lines
    assert not out.exists() or list(out.iterdir()) == []


def test_gen_lands_all_files_or_none(tmp_path, monkeypatch):
    """A failure while the second header is renamed into place puts the first one back."""
    import os
    out = tmp_path / "out"
    assert run_inprocess(["gen", str(LAB), "--out", str(out)])[0] == 0
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    real_replace = os.replace
    calls = []

    def failing_replace(src, dst):
        calls.append(dst)
        if len(calls) == 2:
            raise OSError(28, "No space left on device", str(dst))
        return real_replace(src, dst)

    monkeypatch.setattr(os, "replace", failing_replace)
    rc, lines, stdout, tb = run_inprocess(["gen", str(GOOD_AXIS), "--out", str(out)])
    monkeypatch.setattr(os, "replace", real_replace)
    assert tb is None and rc == 2 and len(lines) == 1 and "No space left on device" in lines[0], lines
    assert len(calls) >= 2
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before  # the old pair, nothing else
    # into an empty folder: nothing at all
    empty = tmp_path / "empty"
    calls.clear()
    monkeypatch.setattr(os, "replace", failing_replace)
    rc, lines, _, _ = run_inprocess(["gen", str(LAB), "--out", str(empty)])
    monkeypatch.setattr(os, "replace", real_replace)
    assert rc == 2 and list(empty.iterdir()) == []


class _ClosedPipe:
    """A stdout whose reader has gone (`| head`)."""

    def write(self, text):
        raise BrokenPipeError(32, "Broken pipe")

    def flush(self):
        pass


@pytest.mark.parametrize("command", ["plan", "identify", "bench"])
def test_a_closed_stdout_pipe_is_one_line_and_exit_2(tmp_path, monkeypatch, command):
    import emtraj.commands.identify as ident_cmd
    from emtraj.cli import main

    class Fit:  # identify's result, without a log to fit
        def as_dict(self):
            return {"inertia": 1.0}

    monkeypatch.setattr(ident_cmd, "read_log", lambda path: None)
    monkeypatch.setattr(ident_cmd, "identify", lambda *a, **k: Fit())
    args = {"plan": ["plan", str(GOOD_AXIS), "--json"], "identify": ["identify", "log.csv", "--json"],
            "bench": _writing_commands(tmp_path / "out")["bench"] + ["--json"]}[command]
    err = io.StringIO()
    monkeypatch.setattr(sys, "stdout", _ClosedPipe())
    with redirect_stderr(err):
        rc = main(args)
    assert rc == 2
    assert err.getvalue().splitlines() == [f"emtraj {command}: error: the output pipe was closed before all "
                                           "of the output was written"]
