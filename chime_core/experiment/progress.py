"""A dependency-free progress line for long runs (stderr, redrawn in place)."""

from __future__ import annotations

import sys
import time
from typing import TextIO

__all__ = ["ProgressLine"]


class ProgressLine:
    """``[#####.....] 2300/5000 it  41 it/s  models: 3  robot, object1, ...``"""

    def __init__(self, total: int, enabled: bool = True, stream: TextIO | None = None, width: int = 24):
        self.total, self.enabled, self.width = total, enabled, width
        self.stream = stream or sys.stderr
        self.start = time.perf_counter()
        self._last = 0.0
        self._tty = getattr(self.stream, "isatty", lambda: False)()

    def update(self, done: int, note: str = "", force: bool = False) -> None:
        if not self.enabled:
            return
        now = time.perf_counter()
        if not force and now - self._last < (0.2 if self._tty else 5.0):
            return
        self._last = now
        frac = done / self.total if self.total else 1.0
        bar = "#" * int(frac * self.width) + "." * (self.width - int(frac * self.width))
        line = f"[{bar}] {done}/{self.total} {self.counts(done, now - self.start)}  {note}"
        if self._tty:
            self.stream.write("\r" + line[:160].ljust(100))
        else:
            self.stream.write(line + "\n")
        self.stream.flush()

    def counts(self, done: int, seconds: float) -> str:
        """What is counted and how fast: ``2300 it``-style unit and rate (subclasses count other things)."""
        return f"it  {done / max(seconds, 1e-9):,.0f} it/s"

    def close(self, done: int, note: str = "") -> None:
        self.update(done, note, force=True)
        if self.enabled and self._tty:
            self.stream.write("\n")
            self.stream.flush()
