"""The firmware's and the simulator's CSV log: one reader for every command that reads one
(identify, sim, demo, cycle)."""
from __future__ import annotations

import io
from pathlib import Path

import numpy as np

from ..errors import EmtrajError


def read_log(source, required=(), need: str = "") -> dict:
    """A firmware/simulator log as {column: float array}.  source: a path or the CSV text.

    '#' lines are comments (the Teensy's replies); 'nan' reads as NaN.  A column of
    `required` that the header lacks is an EmtrajError, ending with `need` (who needs it).
    """
    if isinstance(source, (str, Path)) and "\n" not in str(source):
        path = Path(source)
        try:
            text = path.read_text(encoding="utf-8", errors="replace")
        except OSError as exc:
            raise EmtrajError(f"cannot read {path}: {exc.strerror or exc}") from None
        name = str(path)
    else:
        text, name = str(source), "the log"
    lines = [ln for ln in text.splitlines() if ln.strip() and not ln.lstrip().startswith("#")]
    if not lines:
        raise EmtrajError(f"{name} is empty (no header line)")
    header = [h.strip() for h in lines[0].split(",")]
    missing = [c for c in required if c not in header]
    if missing:
        raise EmtrajError(f"{name} has no column {', '.join(missing)} (header: {','.join(header)})"
                          + (f"; {need}" if need else ""))
    if len(lines) < 2:
        raise EmtrajError(f"{name} has a header and no data")
    try:
        data = np.loadtxt(io.StringIO("\n".join(lines[1:])), delimiter=",", ndmin=2)
    except ValueError as exc:
        raise EmtrajError(f"{name} has a row that is not numbers ({exc})") from None
    if data.shape[1] != len(header):
        raise EmtrajError(f"{name} has {data.shape[1]} columns per row but {len(header)} in the header")
    return {h: data[:, i] for i, h in enumerate(header)}
