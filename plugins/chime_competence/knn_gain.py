"""The ``knn_gain`` competence measure: the judge of the hierarchy update.

Goal competence (driving SAGG-RIAC progress and evaluation) is how much of
the asked change was achieved::

    competence = clip(1 − ‖goal − reached‖ / max(‖goal‖, floor), 0, 1)

with ``goal`` and ``reached`` both changes (after − before) in normalised
units: 1 is a perfect reach, 0 no better than not moving (or worse). The
``floor`` keeps tiny goals from turning noise into failure: a goal smaller
than ``floor`` is judged against ``floor``.

Data competence (paper Algorithm 1, estimated from D without executing)
is a *gain over a context-only baseline*::

    gain = skill(features + contexts) − max(0, skill(contexts alone))

where skill is the leave-one-out k-NN R² of :func:`~chime_competence.screening.knn_skill`.
The baseline is what keeps spurious models out: a constant observable has
zero variance and scores 0 outright; a white-noise observable's change is
half predictable from its own previous value (mean reversion, skill ≈ 0.5),
which the baseline absorbs, so only what the features add counts.
"""

from __future__ import annotations

import numpy as np

from chime_competence.params import KnnGainParams  # re-exported from the light module
from chime_competence.screening import _ZERO_VARIANCE, NeighbourMemo, as_columns, knn_skill
from chime_core.interfaces import CompetenceMeasure

__all__ = ["KnnGain", "KnnGainParams"]


class KnnGain(CompetenceMeasure):
    """Reach fraction for goals; k-NN skill gain over the context-only baseline for data."""

    def __init__(self, params: KnnGainParams | None = None):
        self.params = params or KnnGainParams()
        # The candidates of one decision share their random numbers, so forms and outcomes scored on the
        # same rows ask for the same neighbour lists again (docs/decisions/0093).
        self._neighbours = NeighbourMemo()

    def __setstate__(self, state: dict) -> None:
        state.setdefault("_neighbours", NeighbourMemo())  # a measure pickled before it kept neighbour lists
        self.__dict__.update(state)

    def goal_competence(self, goal: np.ndarray, reached: np.ndarray) -> float:
        goal = np.asarray(goal, dtype=float).reshape(-1)
        reached = np.asarray(reached, dtype=float).reshape(-1)
        if goal.shape != reached.shape:
            raise ValueError(f"goal has {goal.size} dimensions but reached has {reached.size}")
        if not np.all(np.isfinite(goal)):
            raise ValueError(f"goal must be finite, got {goal}")
        if not np.all(np.isfinite(reached)):
            return 0.0
        scale = max(float(np.linalg.norm(goal)), self.params.floor)
        return float(np.clip(1.0 - np.linalg.norm(goal - reached) / scale, 0.0, 1.0))

    def data_competence(
        self,
        outcomes: np.ndarray,
        features: np.ndarray,
        contexts: np.ndarray,
        rng: np.random.Generator,
    ) -> float:
        return self._score(outcomes, features, contexts, rng, baseline=True)

    def data_skill(
        self,
        outcomes: np.ndarray,
        features: np.ndarray,
        contexts: np.ndarray,
        rng: np.random.Generator,
    ) -> float:
        """The skill of features + contexts alone, at the best feature weight (no baseline)."""
        return self._score(outcomes, features, contexts, rng, baseline=False)

    def _score(self, outcomes, features, contexts, rng, baseline: bool) -> float:
        """The k-NN skill of features + contexts at the best feature weight, less the contexts' own if ``baseline``."""
        Y = as_columns("outcomes", outcomes)
        F = as_columns("features", features, Y.shape[0])
        C = as_columns("contexts", contexts, Y.shape[0])
        finite = np.isfinite(Y).all(axis=1) & np.isfinite(F).all(axis=1) & np.isfinite(C).all(axis=1)
        if not finite.all():
            Y, F, C = Y[finite], F[finite], C[finite]
        if Y.shape[0] < 3 or Y.var(axis=0).sum() <= _ZERO_VARIANCE:
            return 0.0  # a constant never looks controllable
        if Y.shape[0] > self.params.max_samples:
            rows = np.sort(rng.choice(Y.shape[0], self.params.max_samples, replace=False))
            Y, F, C = Y[rows], F[rows], C[rows]
            if Y.var(axis=0).sum() <= _ZERO_VARIANCE:
                return 0.0
        k, jitter = self.params.k, self.params.jitter
        X = np.hstack([F, C])
        scales = self.params.feature_scales if C.shape[1] else [1.0]  # without contexts only ratios matter
        full = max(
            knn_skill(X, Y, k, rng, jitter, np.concatenate([np.full(F.shape[1], s), np.ones(C.shape[1])]),
                      memo=self._neighbours)
            for s in scales
        )
        if not baseline:
            return float(np.clip(full, -1.0, 1.0))
        context_only = knn_skill(C, Y, k, rng, jitter, memo=self._neighbours) if C.shape[1] else 0.0
        return float(np.clip(full - max(0.0, context_only), -1.0, 1.0))
