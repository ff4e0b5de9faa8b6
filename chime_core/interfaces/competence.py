"""The competence contract: how well a model reaches goals, in [0, 1].

Two questions, both in normalised units (see ``inverse_model``):

* :meth:`CompetenceMeasure.goal_competence` — after trying to reach a goal,
  how close did we get? Drives interest (SAGG-RIAC progress) and evaluation.
* :meth:`CompetenceMeasure.data_competence` — estimated from the dataset
  alone, without executing: how much better than a *context-only* baseline
  can the outcome be predicted from the candidate features? Drives the
  hierarchy update (paper Algorithm 1). The baseline is what stops a
  constant or white-noise observable from looking controllable.
* :meth:`CompetenceMeasure.data_skill` — how well features and contexts
  together predict the outcomes, with no baseline. Judges a model's
  contexts: the context that tells most about a push also predicts much of
  it alone, and the gain would subtract exactly that. Optional: the default
  scores the contexts as features through ``data_competence``.
"""

from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np

__all__ = ["CompetenceMeasure"]


class CompetenceMeasure(ABC):
    """Scores reached goals and candidate models. Factories get the params only."""

    @abstractmethod
    def goal_competence(self, goal: np.ndarray, reached: np.ndarray) -> float:
        """Competence in [0, 1] of reaching change ``reached`` when ``goal`` was asked.

        Both are changes (after − before) in normalised units; 1 is a perfect
        reach, 0 no better than not moving.
        """

    @abstractmethod
    def data_competence(
        self,
        outcomes: np.ndarray,
        features: np.ndarray,
        contexts: np.ndarray,
        rng: np.random.Generator,
    ) -> float:
        """Competence gain of predicting ``outcomes`` from ``features`` (+ ``contexts``).

        Returns skill(features + contexts) − max(0, skill(contexts alone)),
        in [-1, 1]; near 0 or below means "no control". ``contexts`` may have
        zero columns. Must be deterministic given ``rng``.
        """

    def data_skill(
        self,
        outcomes: np.ndarray,
        features: np.ndarray,
        contexts: np.ndarray,
        rng: np.random.Generator,
    ) -> float:
        """Skill in [-1, 1] of predicting ``outcomes`` from ``features`` and ``contexts`` together.

        No baseline is subtracted. The default treats the contexts as more
        features; override it when your measure weighs the two apart. Must be
        deterministic given ``rng``.
        """
        features = np.asarray(features, dtype=float).reshape(len(outcomes), -1)
        contexts = np.asarray(contexts, dtype=float).reshape(len(outcomes), -1)
        return self.data_competence(outcomes, np.hstack([features, contexts]), contexts[:, :0], rng)
