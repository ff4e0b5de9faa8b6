"""The planner contract: Plan(ω_g) of the paper (§III-C).

A planner turns a goal in a model's outcome space into a sequence of
sub-goals (waypoints), each within what the model can reach in one step.
It sees the model only through :class:`StepModel`, a small protocol the
engine implements over the model's inverse and forward predictions.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import Protocol, runtime_checkable

import numpy as np

__all__ = ["Planner", "StepModel"]


@runtime_checkable
class StepModel(Protocol):
    """What a planner may ask of a model, in the model's outcome space.

    ``max_step`` is the largest change (per dimension, normalised units) the
    model has been seen to make in one step. ``step`` predicts, for each row,
    where one attempt to go from ``states`` toward ``targets`` ends (shape
    ``(n, d)`` in and out): the inverse prediction, then the forward check.
    """

    @property
    def max_step(self) -> np.ndarray: ...

    def step(self, states: np.ndarray, targets: np.ndarray) -> np.ndarray: ...


class Planner(ABC):
    """Plans waypoints from ``start`` to ``goal``. Factories get the params only."""

    @abstractmethod
    def plan(
        self,
        start: np.ndarray,
        goal: np.ndarray,
        model: StepModel,
        rng: np.random.Generator,
    ) -> list[np.ndarray]:
        """Waypoints after ``start``, the last one at (or near) ``goal``.

        Any length: no fixed bound. Raises
        :class:`chime_core.errors.NoPlanError` when no plan is found.
        """
