"""Progress on long runs (bench, demo, sweep, cycle): one helper for every command."""
from __future__ import annotations

import math
import sys
import threading
import time


class Progress:
    """tqdm on a TTY when it is installed; otherwise a line with the ETA every 30 s (or nothing).
    `update` may be called from several threads (the demo's runs)."""

    def __init__(self, total, desc, quiet, command="bench", unit="problem"):
        self.total, self.desc, self.done, self.command = total, desc, 0, command
        self.t0 = self.last = time.monotonic()
        self.bar = None
        self.quiet = quiet
        self.lock = threading.Lock()
        if quiet or total == 0:
            return
        try:
            from tqdm import tqdm
        except ImportError:
            tqdm = None
        if tqdm is not None and sys.stderr.isatty():
            import shutil  # a terminal that reports 0 columns would get an empty bar
            self.bar = tqdm(total=total, desc=desc, unit=unit, file=sys.stderr,
                            ncols=min(shutil.get_terminal_size((100, 24)).columns, 120))

    def update(self, n):
        with self.lock:
            self._update(n)

    def _update(self, n):
        self.done += n
        if self.bar is not None:
            self.bar.update(n)
            return
        now = time.monotonic()
        if not self.quiet and now - self.last >= 30.0 and self.done < self.total:
            self.last = now
            rate = self.done / (now - self.t0)
            eta = (self.total - self.done) / rate if rate > 0 else math.inf
            print(f"emtraj {self.command}: {self.desc} {self.done}/{self.total}, {now - self.t0:.0f} s, "
                  f"ETA {_duration(eta)}", file=sys.stderr, flush=True)

    def close(self):
        if self.bar is not None:
            self.bar.close()


def _duration(s):
    if not math.isfinite(s):
        return "?"
    return f"{s:.0f} s" if s < 120 else f"{s / 60:.1f} min"
