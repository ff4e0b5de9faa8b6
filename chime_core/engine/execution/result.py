"""What one pursuit of a goal came to: where it began and ended, what it asked for and what it got."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["PursuitResult"]


@dataclass(frozen=True)
class PursuitResult:
    """The outcome of :meth:`Executor.pursue`, all values in normalised units of the pursued outcome."""

    start: np.ndarray  # normalised outcome value when the pursuit began
    end: np.ndarray
    goal: np.ndarray  # wanted change (normalised)
    reached: np.ndarray  # obtained change (normalised)
    steps: int
    success: bool
    remaining: np.ndarray | None = None  # target - end, the shortest way round on periodic dimensions

    @property
    def reached_nearest_goal(self) -> np.ndarray:
        """The obtained change, a whole period nearer the goal on a periodic dimension where that is nearer.

        An angle asked to change by +179° and changed by +181° has ``reached``
        -179°, a whole turn from the goal: scored on ``reached``, a test ending
        next to its goal would score 0
        (docs/decisions/0020). ``goal - remaining`` is the same change where
        nothing wraps.
        """
        return self.reached if self.remaining is None else self.goal - self.remaining
