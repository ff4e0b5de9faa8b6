"""Which models seem to cause what no model explains yet (the frontier of the hierarchy).

A level of the hierarchy is found only once its events are frequent enough
(≥ ``min_events`` rows where its outcome changed), and they become frequent
only when the models below are practised in the right way (the lower
models must drive the exploration that reveals the higher ones). This
keeps, for every observable space, how often it changed, and how often it
changed on the rows where an *unexplained* space changed: a stateful
observable that no model has as its outcome yet and that changes on fewer
than half the rows (white noise carries no state, and a space that changes
on most rows has no events to reproduce: neither is counted). The **lift** of a space,

    P(space changed | an unexplained space changed) / P(space changed),

is above 1 for the spaces whose changes go with the unexplained ones: a
space that changes rarely, but on the rows of the unexplained changes, has a
high lift, and one that changes on most rows anyway has a lift near 1 (e.g.
in the room of the paper, an object, whose rare pushes go with every reward
change, against the robot, which moves in most rows). The rows of those
unexplained changes are kept too: practising a space toward where it was
when the unexplained change happened reproduces the event, and the events
are what the next level needs. Counting costs O(observables) per row (O(changed²) for the
pairs), flat in the size of D.
"""

from __future__ import annotations

from collections import deque

import numpy as np

from chime_core.engine.dataset import CHANGE_THRESHOLD
from chime_core.engine.layout import SpaceLayout

__all__ = ["FrontierAssociation"]

MAX_EVENTS = 1000  # recent events kept to re-enact: memory and look-ups stay bounded


class FrontierAssociation:
    """Counts of changes per observable space, overall and alongside each other space's changes."""

    def __init__(self, layout: SpaceLayout):
        self.names = [slot.space.name for slot in layout.observables]
        self._starts = np.array([slot.start for slot in layout.observables])
        self._index = {name: i for i, name in enumerate(self.names)}
        self.rows = 0
        self.changed = np.zeros(len(self.names), dtype=np.int64)
        #: joint[u, s]: rows where both u and s changed (u's own count on the diagonal)
        self.joint = np.zeros((len(self.names), len(self.names)), dtype=np.int64)
        self._unexplained = np.zeros(len(self.names), dtype=bool)
        self._modelled = np.zeros(len(self.names), dtype=bool)
        #: (row, which spaces changed) for recent rows where a space without a model changed, and
        #: changes on fewer than half the rows (so never white noise): the very first change of a
        #: rare space is kept, though that space becomes unexplained (stateful) only at the next update
        self._events: deque[tuple[int, np.ndarray]] = deque(maxlen=MAX_EVENTS)

    @property
    def unexplained(self) -> list[str]:
        return [n for n, u in zip(self.names, self._unexplained) if u]

    def update_unexplained(self, stateful: list[str], modelled: set[str]) -> None:
        """Spaces to explain: stateful now or before (a rarely changing space looks flat in a recent window), or
        changed on some rows but fewer than half (a space that changed once, on the last step before a
        reset, never shows its new value in a row's *before*, so it never looks stateful); in either case
        changing on fewer than half the rows so far, and with no model."""
        for name in stateful:
            self._unexplained[self._index[name]] = True
        rare = self._rare()
        self._unexplained |= (self.changed > 0) & rare
        # A space that changes on most rows whatever is done has no events to reproduce, and with it
        # every row would count as an unexplained change: every lift would fall to 1 (e.g. a random
        # walk no policy moves).
        self._unexplained &= rare
        self._modelled[:] = False
        for name in modelled:
            self._unexplained[self._index[name]] = False
            self._modelled[self._index[name]] = True

    def add(self, row: int, delta_unit: np.ndarray) -> None:
        """Count row ``row`` of D, from its normalised change of every observable column."""
        changed = np.maximum.reduceat(np.abs(delta_unit), self._starts) > CHANGE_THRESHOLD
        self.rows += 1
        self.changed += changed
        if changed.any():
            idx = np.flatnonzero(changed)
            self.joint[np.ix_(idx, idx)] += 1
        if (changed & (self._unexplained | (self._rare() & ~self._modelled))).any():
            self._events.append((row, changed))

    def _rare(self) -> np.ndarray:
        """Per space: changed on fewer than half the rows so far (never white noise)."""
        return self.changed < 0.5 * self.rows

    def event_rows(self, name: str) -> list[int]:
        """Rows where a space unexplained now changed together with ``name``: situations worth reproducing."""
        i = self._index[name]
        return [r for r, c in self._events if c[i] and (c & self._unexplained).any()]

    def lift(self, name: str) -> float:
        """How much more often ``name`` changed on rows where an unexplained space changed than overall.

        0 when nothing is unexplained, nothing unexplained ever changed, or ``name`` never changed.
        """
        i = self._index[name]
        unexplained = np.flatnonzero(self._unexplained)
        events = self.joint[unexplained, unexplained].sum()
        if events == 0 or self.changed[i] == 0 or self._unexplained[i]:
            return 0.0
        return float((self.joint[unexplained, i].sum() / events) / (self.changed[i] / self.rows))
