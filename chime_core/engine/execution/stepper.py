"""The step model a planner plans with: one learned model, seen in the context it stands in now."""

from __future__ import annotations

import numpy as np

from chime_core.engine.model import LearnedModel

__all__ = ["ModelStepper"]

#: Floor of the largest step per dimension the stepper reports (and clips a wanted change to): a dimension
#: the model was never seen to change sits at it, which the planners read as "never moved" (their STILL).
MIN_MAX_STEP = 1e-9


class ModelStepper:
    """The :class:`StepModel` a planner sees: one model in one fixed context."""

    def __init__(self, model: LearnedModel, context: np.ndarray) -> None:
        self._model = model
        self._context = context
        step = model.max_step if model.max_step is not None else np.zeros(1)
        self._max_step = np.maximum(step, MIN_MAX_STEP)

    @property
    def max_step(self) -> np.ndarray:
        return self._max_step

    def step(self, states: np.ndarray, targets: np.ndarray) -> np.ndarray:
        """Where one step toward each of ``targets`` leads from each of ``states``, by the model's predictions."""
        states = np.atleast_2d(states)
        wanted = np.clip(np.atleast_2d(targets) - states, -self._max_step, self._max_step)
        policies = np.stack([self._model.inverse.predict(w, self._context).policy for w in wanted])
        contexts = np.repeat(self._context[None], len(states), axis=0)
        reached: np.ndarray = states + self._model.inverse.forward(policies, contexts)
        return reached
