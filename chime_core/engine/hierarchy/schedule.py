"""When each decision is taken again: which model an update refines, when a failed creation is retried.

Re-judging a question on the same evidence would only re-roll the noise of
the subsample, so each waits for new evidence: more rows of D, and above all
more changes of the outcome, the evidence of a rare outcome.
"""

from __future__ import annotations

import numpy as np

from chime_core.engine.config import HierarchyConfig
from chime_core.engine.dataset import Dataset
from chime_core.engine.hierarchy.structure import Hierarchy

__all__ = ["ChangeCounter", "CreationSchedule", "RefinementSchedule"]

RETRY_ROW_GROWTH = 1.1  # a failed creation is retried once D grew by this factor ...
RETRY_ROWS = 50  # ... plus this many rows,
RETRY_CHANGE_SHARE = 0.1  # or once the outcome's changes grew by this share (at least one more)
REFINE_ROW_GROWTH = 1.25  # a settled model is due again once D grew by this factor ...
REFINE_ROWS = 50  # ... plus this many rows, and its outcome changed since

NEVER = (0, -1)  # the (rows, changes) of a decision never taken: any evidence is new


class ChangeCounter:
    """Rows of D where each outcome changed, counted incrementally (only new rows are read)."""

    def __init__(self) -> None:
        self._counts: dict[str, tuple[int, int]] = {}  # per outcome: (rows counted, rows where it changed)

    def changes_of(self, outcome: str, dataset: Dataset) -> int:
        upto, count = self._counts.get(outcome, (0, 0))
        n = len(dataset)
        if n < upto:  # another dataset: count afresh
            upto, count = 0, 0
        if n > upto:
            count += int(dataset.changed(outcome, slice(upto, n)).sum())
        self._counts[outcome] = (n, count)
        return count


class CreationSchedule:
    """When creating a model for an outcome is (re)tried (docs/decisions/0011)."""

    def __init__(self, config: HierarchyConfig, counter: ChangeCounter) -> None:
        self.config = config
        self.counter = counter
        self._failed_at: dict[str, tuple[int, int]] = {}  # (rows of D, rows where the outcome had changed)

    def due(self, outcome: str, dataset: Dataset) -> bool:
        """Is creation worth trying: enough changes of the outcome, and (after a failed attempt)
        10 % more rows or 10 % more changes since?"""
        changed = self.counter.changes_of(outcome, dataset)
        if changed < self.config.statistics.min_events:
            return False  # no candidate could pass
        rows, changes = self._failed_at.get(outcome, NEVER)
        if len(dataset) >= RETRY_ROW_GROWTH * rows + RETRY_ROWS:
            return True
        return changed >= changes + max(1, int(np.ceil(RETRY_CHANGE_SHARE * changes)))

    def failed(self, outcome: str, dataset: Dataset) -> None:
        """Record that no model could be created for ``outcome`` on ``dataset`` as it is now."""
        self._failed_at[outcome] = (len(dataset), self.counter.changes_of(outcome, dataset))

    def last_failure(self, outcome: str) -> tuple[int, int] | None:
        """(rows of D, changes of the outcome) at the last failed attempt, or None."""
        return self._failed_at.get(outcome)


class RefinementSchedule:
    """Which model an update refines (docs/decisions/0016).

    Of the models that changed at their last refinement (refined again until
    they settle) and those due, the one judged longest ago. A settled model is
    due when its data grew by a quarter since it settled and its outcome changed
    since: rows gathered while the outcome could not move say nothing of what
    moves it, yet would talk the model out of the context its policy acts from
    (e.g. in the room of the paper, an object taken out of the room, its offset
    frozen).
    """

    def __init__(self, counter: ChangeCounter) -> None:
        self.counter = counter
        self._unsettled: set[str] = set()  # models changed at their last refinement: eligible until they settle
        # (rows of D, rows where the outcome had changed) when a model's refinement last changed nothing
        self._settled_at: dict[str, tuple[int, int]] = {}
        self._judged_at: dict[str, int] = {}  # rows of D when a model was last refined

    def changed(self, outcome: str) -> None:
        """``outcome``'s model is new or was just changed: it is refined again until it settles."""
        self._unsettled.add(outcome)

    def settled(self, outcome: str, rows: int, changes: int) -> None:
        """A refinement of ``outcome``'s model changed nothing, on ``rows`` rows with ``changes`` changes."""
        self._unsettled.discard(outcome)
        self._settled_at[outcome] = (rows, changes)

    def judged(self, outcome: str, rows: int) -> None:
        """``outcome``'s model is refined on ``rows`` rows of D."""
        self._judged_at[outcome] = rows

    def _due(self, outcome: str, dataset: Dataset) -> bool:
        """Has D grown enough since ``outcome``'s model settled, and its outcome changed since?"""
        rows, changes = self._settled_at.get(outcome, NEVER)
        grown = len(dataset) >= REFINE_ROW_GROWTH * rows + REFINE_ROWS
        return grown and self.counter.changes_of(outcome, dataset) > changes

    def next_model(self, dataset: Dataset, hierarchy: Hierarchy) -> str | None:
        """The outcome whose model to refine now (recorded as judged), or None if none is eligible."""
        self._unsettled &= set(hierarchy.models)
        eligible = [o for o in sorted(hierarchy.models) if o in self._unsettled or self._due(o, dataset)]
        if not eligible:
            return None
        outcome = min(eligible, key=lambda o: self._judged_at.get(o, 0))
        self.judged(outcome, len(dataset))
        return outcome
