"""Verdicts that depend on D alone, asked many times per update: kept while D keeps its length.

Two kinds share one memo, forgotten together as soon as D grows (or another
D is asked about): which observables carry state (the candidate contexts),
and which policies screen others off (:mod:`.proxies`).
"""

from __future__ import annotations

import numpy as np

from chime_core.engine.dataset import Dataset
from chime_core.engine.hierarchy.variants import PolicyDims

__all__ = ["DatasetMemo", "stateful_now"]

STATE_WINDOW = 2000  # the latest rows the autocorrelation is measured on
MIN_STATE_ROWS = 20  # rows below which no observable counts as stateful
MIN_AUTOCORRELATION = 0.5  # mean lag-1 autocorrelation of a space's columns above which it carries state

DirectOverKey = tuple[str, str, PolicyDims, str, PolicyDims]  # outcome, deep policy and dims, shallow ones


def stateful_now(dataset: Dataset) -> list[str]:
    """Observables whose value before the iteration is autocorrelated at lag 1 (not constant)."""
    before = dataset.column("before_unit")[-STATE_WINDOW:]
    if len(before) < MIN_STATE_ROWS:
        return []
    x, y = before[:-1], before[1:]
    xc, yc = x - x.mean(0), y - y.mean(0)
    denom = np.sqrt((xc**2).sum(0) * (yc**2).sum(0))
    auto = np.divide((xc * yc).sum(0), denom, out=np.zeros(denom.shape), where=denom > 0)
    names = []
    for slot in dataset.layout.observables:
        if not slot.space.is_constant and auto[slot.columns].mean() > MIN_AUTOCORRELATION:
            names.append(slot.space.name)
    return names


class DatasetMemo:
    """The verdicts on one length of one D."""

    def __init__(self) -> None:
        self._key: tuple[int, int] | None = None  # (which D, its length) the verdicts are about
        self._stateful: list[str] | None = None
        self._direct_over: dict[DirectOverKey, bool] = {}

    def _fresh(self, dataset: Dataset) -> None:
        """Forget the verdicts on D once D has grown (they are asked again within one update only)."""
        if self._key != (id(dataset), len(dataset)):
            self._key = (id(dataset), len(dataset))
            self._stateful = None
            self._direct_over.clear()

    def stateful_observables(self, dataset: Dataset) -> list[str]:
        """Observables that carry state (lag-1 autocorrelation above ``MIN_AUTOCORRELATION``): candidate contexts.

        White noise carries none and constants have no range, so neither is
        ever offered as a context. Computed once per length of D: an update
        asks for it once per refined model and creation, and curiosity after it.
        """
        self._fresh(dataset)
        if self._stateful is None:
            self._stateful = stateful_now(dataset)
        return list(self._stateful)

    def direct_over(self, dataset: Dataset) -> dict[DirectOverKey, bool]:
        """The screening-off verdicts on ``dataset`` as it is now (filled by :mod:`.proxies`)."""
        self._fresh(dataset)
        return self._direct_over
