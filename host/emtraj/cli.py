"""The `emtraj` command line.

Each subcommand lives in `emtraj.commands.<name>` and exposes
`register(subparsers)`, which adds its parser and sets `func(args) -> int`.
User-facing problems (EmtrajError) become one line on stderr and exit
status 2, and so do an output that cannot be written (an OSError: a full disk, a
folder that is not writable) and a closed stdout pipe; argparse usage errors exit 2
as well.
"""
from __future__ import annotations

import argparse
import importlib
import os
import sys

from . import __version__
from .errors import EmtrajError
from .fileio import describe_os_error

COMMANDS = ("plan", "verify", "gen", "sim", "identify", "demo", "flash", "bench", "sweep", "cycle")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="emtraj", description="Minimum-energy point-to-point "
                                     "moves for a 1-DOF servo axis (Dona' et al. 2023).")
    parser.add_argument("--version", action="version", version=f"emtraj {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    for name in COMMANDS:
        importlib.import_module(f".commands.{name}", __package__).register(sub)
    return parser


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        status = int(args.func(args) or 0)
        sys.stdout.flush()  # a closed pipe shows here, not at exit
        return status
    except EmtrajError as exc:
        print(f"emtraj {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except BrokenPipeError:  # `emtraj plan --json | head`: the reader went away
        _drop_stdout()
        print(f"emtraj {args.command}: error: the output pipe was closed before all of the output was "
              "written", file=sys.stderr)
        return 2
    except OSError as exc:  # an output that cannot be written: a full disk, a read-only folder, ...
        print(f"emtraj {args.command}: error: {describe_os_error(exc)}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"emtraj {args.command}: interrupted", file=sys.stderr)
        return 130


def _drop_stdout() -> None:
    """Point stdout at /dev/null, so that the interpreter's flush at exit does not fail again."""
    try:
        fd = sys.stdout.fileno()
    except (AttributeError, OSError, ValueError):  # not a real file (a test's StringIO)
        return
    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, fd)
    os.close(devnull)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
