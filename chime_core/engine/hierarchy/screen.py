"""The creation screen: which (outcome, policy space) pairs deserve a k-NN evaluation at all.

Stage 1 of candidate evaluation (:mod:`.dependence`) scored on a subsample of
D. A pair's score is kept and recomputed only once its data have grown by a
quarter, so an update screens only the pairs whose evidence is new. Policy
swaps read the same scores to skip spaces the screen ruled out.
"""

from __future__ import annotations

import numpy as np

from chime_core.engine.config import HierarchyConfig
from chime_core.engine.dataset import CHANGE_THRESHOLD, Dataset
from chime_core.engine.hierarchy.candidates import RARE_CHANGE_SHARE
from chime_core.engine.hierarchy.dependence import distance_correlations
from chime_core.engine.hierarchy.subsample import enriched_subsample
from chime_core.engine.hierarchy.variants import policy_options
from chime_core.engine.model import ModelStructure, model_rows

__all__ = ["ScreenCache"]

REFRESH_GROWTH = 1.25  # a pair is screened again once its rows grew by this factor ...
REFRESH_ROWS = 10  # ... plus this many rows
MIN_ROWS = 20  # rows of a policy space below which nothing is screened


class ScreenCache:
    """Distance-correlation scores per (outcome, policy space), with the rows each was taken on."""

    def __init__(self, config: HierarchyConfig, rng: np.random.Generator) -> None:
        self.config = config
        self.rng = rng  # the updater's generator: the screen's subsamples are drawn from it
        self._scores: dict[tuple[str, str], tuple[int, float]] = {}  # (outcome, feature) -> (rows, score)

    def score(self, outcome: str, feature: str) -> float | None:
        """The last screen score of ``feature`` as a policy for ``outcome``, or None if never screened."""
        kept = self._scores.get((outcome, feature))
        return None if kept is None else kept[1]

    def remember(self, outcome: str, feature: str, rows: int, score: float) -> None:
        """Keep ``score`` for the pair, as taken on ``rows`` rows of ``feature``."""
        self._scores[(outcome, feature)] = (rows, score)

    def _stale(self, outcome: str, feature: str, n_rows: int) -> bool:
        key = (outcome, feature)
        return key not in self._scores or n_rows >= REFRESH_GROWTH * self._scores[key][0] + REFRESH_ROWS

    def pairs(self, dataset: Dataset, outcomes: list[str], feature: str) -> dict[str, float]:
        """The scores of ``feature`` for each of ``outcomes`` screened so far, refreshing the stale ones."""
        rows_all = model_rows(ModelStructure("", feature), dataset)
        n = len(rows_all)
        stale = [o for o in outcomes if self._stale(o, feature, n)]
        if stale and n >= MIN_ROWS:
            for o, s in zip(stale, self._measure(dataset, rows_all, stale, feature)):
                self.remember(o, feature, n, float(s))
        return {o: self._scores[(o, feature)][1] for o in outcomes if (o, feature) in self._scores}

    def _measure(self, dataset: Dataset, rows_all: np.ndarray, outcomes: list[str], feature: str) -> np.ndarray:
        """Distance correlations of ``feature`` with each outcome on an enriched subsample of its rows."""
        deltas = dataset.column("delta_unit")[rows_all]  # gathered once, not once per outcome
        rare = []
        for o in outcomes:
            moved = np.linalg.norm(deltas[:, dataset.layout.by_name[o].columns], axis=1) > CHANGE_THRESHOLD
            if 0 < moved.mean() < RARE_CHANGE_SHARE:
                rare.append(moved)
        rows = enriched_subsample(rows_all, rare, self.config.statistics.screen_samples, self.rng)
        feat = dataset.feature(feature, rows)
        deltas_o = [dataset.deltas(o, rows) for o in outcomes]
        # a policy may act through some of its dimensions: screen each way, keep the best
        best: np.ndarray = np.max([distance_correlations(feat if dims is None else feat[:, list(dims)], deltas_o)
                                   for dims in policy_options(feature, dataset)], axis=0)
        return best
