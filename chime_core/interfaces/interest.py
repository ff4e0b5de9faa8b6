"""The interest contract: where to set goals (SAGG-RIAC, paper §III-D).

One interest model per learned model, over that model's goal space (a box
given as ``low``/``high`` arrays in normalised units). It proposes goals and
learns from the competence obtained on them; its scalar :attr:`interest`
lets the engine choose which model to practise.
"""

from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np

__all__ = ["InterestModel"]


class InterestModel(ABC):
    """Proposes goals and tracks competence progress.

    Factories receive the parameters model and ``low``, ``high`` (arrays of
    the goal box) as keyword arguments.
    """

    @abstractmethod
    def sample(self, rng: np.random.Generator) -> np.ndarray:
        """A goal inside the box, shape ``(dim,)``."""

    @abstractmethod
    def update(self, goal: np.ndarray, competence: float) -> None:
        """Record the competence in [0, 1] reached on ``goal``."""

    @property
    @abstractmethod
    def interest(self) -> float:
        """Current interest (≥ 0) of the whole goal space: recent progress."""
