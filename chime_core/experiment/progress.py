"""Progress bars of runs and ablations (tqdm), readable in a terminal and in a log file alike.

In a terminal the bar is redrawn in place a few times a second; written to
a file or a pipe (a batch job's log) it becomes one line every
:data:`LOG_REFRESH_S` seconds, and at each change of phase. Both show the
elapsed time, the rate and the time left. The rate is tqdm's exponential
moving average over the last redraws, so it follows the run's current speed,
which falls as the hierarchy and the dataset grow, rather than its average
since the start.

tqdm is imported when a bar is made, not with this module: the ``chime``
command starts without it.
"""

from __future__ import annotations

import sys
import time
from typing import TYPE_CHECKING, Any, TextIO

from chime_core.engine.observers import RunObserver

if TYPE_CHECKING:
    from chime_core.engine.evaluation import Episode
    from chime_core.engine.hierarchy import HierarchyEvent
    from chime_core.engine.learner import Learner

__all__ = ["LOG_REFRESH_S", "RATE_SMOOTHING", "TTY_REFRESH_S", "ProgressBar", "RunProgress"]

TTY_REFRESH_S = 0.5  # seconds between two redraws in a terminal: live, and cheap
LOG_REFRESH_S = 30.0  # seconds between two lines in a log: a long run's log stays a page or two
#: tqdm's smoothing factor of the rate (0: average since the start, 1: the last interval alone)
RATE_SMOOTHING = 0.3
NAMES_SHOWN = 4  # model names listed after the count; the rest are counted ("+3")


class _LogLines:
    """A file-like stream for tqdm that turns each in-place redraw into a line of its own.

    tqdm redraws by writing ``"\\r" + text`` (padded with spaces) and clears a
    line with ``"\\r"`` and blanks; in a log those become one long line of
    carriage returns. Here every non-blank piece between ``\\r`` and ``\\n``
    is written as one line, and blanks are dropped.
    """

    def __init__(self, stream: TextIO) -> None:
        self.stream = stream

    def write(self, text: str) -> int:
        for piece in text.replace("\r", "\n").split("\n"):
            piece = piece.rstrip()
            if piece:
                self.stream.write(piece + "\n")
        return len(text)

    def flush(self) -> None:
        self.stream.flush()

    def isatty(self) -> bool:
        return False


def _is_tty(stream: TextIO) -> bool:
    isatty = getattr(stream, "isatty", None)
    return bool(isatty()) if callable(isatty) else False


class ProgressBar:
    """A tqdm bar of ``total`` units on ``stream`` (default stderr), with a status and a note.

    ``status`` (left of the bar) says what is happening now when it is not the
    counted work itself ("testbench at iteration 500..."); ``note`` (right of
    it) what has come of the work so far. Disabled (``enabled=False``), every
    method does nothing and nothing is written.
    """

    def __init__(self, total: int, *, unit: str, initial: int = 0, enabled: bool = True,
                 stream: TextIO | None = None) -> None:
        self.enabled = enabled
        self.stream: Any = None
        self.bar: Any = None
        if not enabled:
            return
        from tqdm import tqdm

        stream = stream if stream is not None else sys.stderr
        tty = _is_tty(stream)
        self.stream = stream if tty else _LogLines(stream)
        # miniters=1: every update checks the clock, so a line comes when mininterval says, no sooner or later
        self.bar = tqdm(total=total, initial=initial, unit=unit, file=self.stream, dynamic_ncols=tty,
                        mininterval=TTY_REFRESH_S if tty else LOG_REFRESH_S, miniters=1,
                        smoothing=RATE_SMOOTHING, ascii=not tty, leave=True)
        self._paused_at: float | None = None

    def update_to(self, done: int, force: bool = False) -> None:
        """``done`` units done so far: redrawn when the refresh interval has passed, or now with ``force``
        (a count that moves rarely, each step worth a line)."""
        if self.bar is None:
            return
        shown = bool(self.bar.update(done - self.bar.n)) if done > self.bar.n else False
        if force and not shown:
            self.bar.refresh()

    def note(self, text: str, refresh: bool = False) -> None:
        """What has come of the work so far, right of the bar."""
        if self.bar is not None:
            self.bar.set_postfix_str(text, refresh=refresh)

    def status(self, text: str) -> None:
        """What is happening now, left of the bar, shown at once: a phase where the count stands still.

        The rate leaves the time the count stands still out: it stays the rate of
        the counted work, and the time left is that of the work still to count.
        """
        if self.bar is None:
            return
        now = time.time()  # tqdm's clock
        if text and self._paused_at is None:
            self._paused_at = now
        elif not text and self._paused_at is not None:
            self.bar.last_print_t += now - self._paused_at  # the pause is not a slow interval
            self._paused_at = None
        self.bar.set_description_str(text, refresh=True)

    def write(self, line: str) -> None:
        """A line of its own, above the bar (which is drawn again under it)."""
        if self.bar is not None:
            self.bar.write(line, file=self.stream)

    def close(self, done: int | None = None) -> None:
        """Draw the final state and leave the bar on its line."""
        if self.bar is None:
            return
        if done is not None:
            self.update_to(done)
        self.bar.close()
        self.bar = None


def models_note(names: list[str]) -> str:
    """``models: 3  a, b, c``, the names cut after :data:`NAMES_SHOWN`."""
    shown = ", ".join(names[:NAMES_SHOWN]) + (f", +{len(names) - NAMES_SHOWN}" if len(names) > NAMES_SHOWN else "")
    return f"models: {len(names)}" + (f"  {shown}" if names else "")


class RunProgress(RunObserver):
    """The progress bar of one run, as an observer: iterations, the models found, each testbench.

    While the testbench scores the hierarchy the bar says so ("testbench at
    iteration 500…"); after it, the note gives the last mean test competence.
    """

    def __init__(self, total: int, initial: int = 0, enabled: bool = True, stream: TextIO | None = None) -> None:
        self.bar = ProgressBar(total, unit="it", initial=initial, enabled=enabled, stream=stream)
        self.models: list[str] = []
        self.tested: str = ""

    def _note(self, refresh: bool = False) -> None:
        self.bar.note(models_note(self.models) + (f"  {self.tested}" if self.tested else ""), refresh=refresh)

    def on_iteration(self, learner: Learner) -> None:
        if len(learner.hierarchy.models) != len(self.models):  # a resumed run's models, before any event
            self.on_event(learner, None)
        self.bar.update_to(learner.iteration)

    def on_event(self, learner: Learner, event: HierarchyEvent | None) -> None:
        self.models = sorted(learner.hierarchy.models)
        self._note()

    def on_evaluation_start(self, learner: Learner) -> None:
        self.bar.status(f"testbench at iteration {learner.iteration}...")

    def on_evaluation(self, learner: Learner, record: dict[str, Any], episodes: list[Episode]) -> None:
        self.tested = f"test mean {record['mean']:.2f} at {record['iteration']}"
        self._note()
        self.bar.status("")

    def close(self) -> None:
        """Draw the bar's last state and leave it on its line."""
        self._note()
        self.bar.close()
