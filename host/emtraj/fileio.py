"""Atomic output: write to a temporary file in the same folder, then rename.

A crash, an error, a full disk or Ctrl-C never leaves a half-written file behind.
`atomic_write_files` publishes several files of one folder together: all of them, or none
(the previous versions stay).  `describe_os_error` is the one line the command line prints
for an OSError, and `check_output_dir` refuses an --out that cannot be written before any
long computation starts.
"""
from __future__ import annotations

import errno
import os
import shutil
import tempfile
from contextlib import contextmanager
from pathlib import Path

from .errors import OutputError


def _default_mode() -> int:
    """0666 less the umask: the mode open() would give a new file."""
    umask = os.umask(0)
    os.umask(umask)
    return 0o666 & ~umask


def replace_into(tmp, path) -> None:
    """Publish a finished temporary file (written by another program, e.g. the simulator
    or matplotlib) under its final name, with the usual mode (mkstemp makes 0600)."""
    os.chmod(tmp, _default_mode())
    os.replace(tmp, path)


def atomic_save_figure(fig, path, dpi: int = 110) -> None:
    """A matplotlib figure written as PNG via a temporary file and a rename (never half a file);
    the figure stays open (its owner closes it)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".png", dir=path.parent)
    os.close(fd)
    try:
        fig.savefig(tmp, dpi=dpi)
        replace_into(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)


@contextmanager
def atomic_open(path, mode: str = "w", **kwargs):
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        os.chmod(tmp, _default_mode())  # mkstemp creates 0600
        with os.fdopen(fd, mode, **kwargs) as fh:
            yield fh
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise


def atomic_write_text(path, text: str) -> None:
    with atomic_open(path, "w", encoding="utf-8", newline="\n") as fh:
        fh.write(text)


def describe_os_error(exc: OSError) -> str:
    """One line for an OSError: what failed, on which file."""
    what = exc.strerror or str(exc) or type(exc).__name__
    if exc.errno == errno.ENOSPC:
        what += " (the disk is full)"
    if exc.filename is not None:
        target = os.fsdecode(exc.filename)
        if exc.filename2 is not None:
            target += f" -> {os.fsdecode(exc.filename2)}"
        return f"cannot write {target}: {what}" if _is_write_error(exc) else f"{target}: {what}"
    return what


def _is_write_error(exc: OSError) -> bool:
    return exc.errno in (errno.ENOSPC, errno.EROFS, errno.EACCES, errno.EPERM, errno.ENOTDIR, errno.EISDIR,
                         errno.EDQUOT, errno.EFBIG, errno.ENOENT, errno.EEXIST)


def check_output_dir(path, flag: str = "--out") -> None:
    """OutputError unless `path` is a folder that can be written, or can be created: probed with a
    temporary file in it (or in its nearest existing parent), which is removed at once."""
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise OutputError(f"{flag} {path} is a file, not a folder")
    probe_dir = path
    while not probe_dir.exists():
        if probe_dir.parent == probe_dir:
            break
        probe_dir = probe_dir.parent
    if not probe_dir.is_dir():
        raise OutputError(f"{flag} {path}: {probe_dir} is a file, not a folder")
    try:
        fd, tmp = tempfile.mkstemp(prefix=".emtraj-probe.", dir=probe_dir)
    except OSError as exc:
        raise OutputError(f"{flag} {path} cannot be written: {exc.strerror or exc}") from None
    os.close(fd)
    os.unlink(tmp)


def check_output_file(path, flag: str) -> None:
    """OutputError unless the folder of `path` can be written (check_output_dir) and path is no folder."""
    path = Path(path)
    if path.is_dir():
        raise OutputError(f"{flag} {path} is a folder, not a file")
    check_output_dir(path.parent if str(path.parent) else Path("."), flag=f"{flag} {path}: the folder")


def atomic_write_files(out_dir, files: dict) -> list[str]:
    """Write {name: text or bytes} into out_dir together: every file that differs is first written
    to a temporary file, then all are renamed into place; if any step fails, the files renamed so
    far get their previous versions back (or are removed when new), every temporary file is
    removed, and the OSError propagates.  Unchanged files are not touched.  Returns the names
    written."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    pending = []  # (name, path, tmp)
    done = []  # (path, backup or None)
    try:
        for name, content in files.items():
            data = content.encode("utf-8") if isinstance(content, str) else bytes(content)
            path = out_dir / name
            try:
                if path.read_bytes() == data:
                    continue
            except OSError:
                pass
            fd, tmp = tempfile.mkstemp(prefix=f".{name}.", suffix=".tmp", dir=out_dir)
            pending.append((name, path, tmp))
            os.chmod(tmp, _default_mode())
            with os.fdopen(fd, "wb") as fh:
                fh.write(data)
        for name, path, tmp in pending:
            backup = None
            if path.exists():
                backup = str(path) + ".emtraj-old"
                if os.path.lexists(backup):
                    os.unlink(backup)
                try:
                    os.link(path, backup)  # a second name for the old version: no data to copy
                except OSError:  # a file system without hard links
                    shutil.copy2(path, backup)
            done.append((path, backup))
            os.replace(tmp, path)
    except BaseException:
        for path, backup in reversed(done):
            try:
                if backup is not None and os.path.exists(path) and os.path.samefile(backup, path):
                    os.unlink(backup)  # not replaced yet (rename between two links of one file does nothing)
                elif backup is not None:
                    os.replace(backup, path)
                elif path.exists():
                    os.unlink(path)
            except OSError:
                pass
        for _, _, tmp in pending:
            try:
                os.unlink(tmp)
            except FileNotFoundError:
                pass
        raise
    for _, backup in done:
        if backup is not None:
            try:
                os.unlink(backup)
            except FileNotFoundError:
                pass
    return [name for name, _, _ in pending]
