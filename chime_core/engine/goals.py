"""Goals and answers in the environment's own units, for code that drives a learner by hand.

The engine works in normalised units (:mod:`chime_core.engine.layout`);
a person asking a learned model for something thinks in the environment's
units (the bounds its spaces declare). These helpers convert at that boundary and
name what is wrong with a value given, so a notebook never normalises by hand.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from chime_core.engine.execution import PursuitResult
from chime_core.engine.layout import SpaceLayout
from chime_core.engine.model import LearnedModel
from chime_core.errors import ChimeError
from chime_core.interfaces import Prediction

__all__ = ["GoalAttempt", "PolicyAnswer", "change_to_unit", "value_to_unit"]


def _vector(layout: SpaceLayout, space: str, value: ArrayLike, what: str) -> np.ndarray:
    """``value`` as a finite vector of the dimension of ``space``, or a ChimeError naming the mismatch."""
    dim = layout.by_name[space].space.dim
    try:
        vector = np.asarray(value, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise ChimeError(f"{what} for {space!r} must be {dim} number(s), got {value!r}") from None
    if vector.shape != (dim,) or not np.all(np.isfinite(vector)):
        raise ChimeError(f"{what} for {space!r} must be {dim} finite number(s) (the space has {dim} dimension"
                         f"{'s' if dim > 1 else ''}), got {np.asarray(value).tolist()!r}")
    return vector


def _scale(layout: SpaceLayout, space: str) -> np.ndarray:
    """The range of each dimension of ``space``, 1 where it is constant (the engine's normalisation)."""
    width = layout.by_name[space].space.range
    return np.where(width > 0, width, 1.0)


def value_to_unit(layout: SpaceLayout, space: str, value: ArrayLike) -> np.ndarray:
    """A value of observable ``space`` in the environment's units, normalised."""
    vector = _vector(layout, space, value, "a goal")
    unit: np.ndarray = (vector - layout.by_name[space].space.lows) / _scale(layout, space)
    return unit


def change_to_unit(layout: SpaceLayout, space: str, change: ArrayLike) -> np.ndarray:
    """A change of observable ``space`` in the environment's units, normalised (the short way round on
    periodic dimensions)."""
    unit = _vector(layout, space, change, "a change") / _scale(layout, space)
    return layout.wrap(unit, space)


def _value_of_unit(layout: SpaceLayout, space: str, unit: np.ndarray) -> np.ndarray:
    value: np.ndarray = layout.by_name[space].space.lows + unit * _scale(layout, space)
    return value


@dataclass(frozen=True)
class GoalAttempt:
    """What pursuing a goal came to, in the environment's units of the outcome space.

    ``start`` and ``end`` are the outcome's values when the pursuit began and
    ended, ``goal`` the value asked for, ``remaining`` what was left to go
    (``goal - end``, the short way round on periodic dimensions), ``steps``
    the primitives executed, ``success`` whether it ended within the
    executor's tolerance of the goal.
    """

    outcome: str
    goal: np.ndarray
    start: np.ndarray
    end: np.ndarray
    remaining: np.ndarray
    steps: int
    success: bool

    @classmethod
    def of(cls, layout: SpaceLayout, outcome: str, goal: np.ndarray, result: PursuitResult) -> GoalAttempt:
        """The attempt of ``result`` (in normalised units) in the environment's units."""
        remaining = result.remaining if result.remaining is not None else layout.wrap(
            value_to_unit(layout, outcome, goal) - result.end, outcome)
        return cls(outcome, np.asarray(goal, dtype=float).copy(), _value_of_unit(layout, outcome, result.start),
                   _value_of_unit(layout, outcome, result.end), remaining * _scale(layout, outcome),
                   result.steps, result.success)


@dataclass(frozen=True)
class PolicyAnswer:
    """What a model's inverse model proposes for a change of its outcome, in the environment's units.

    ``value`` is a command of ``space`` when it is a primitive space
    (``kind == "command"``), else a change of ``space`` (``kind ==
    "change"``: another model's outcome, which that model is then asked for),
    over the dimensions ``dims`` of ``space`` the model acts through.
    ``distance`` is how far, in normalised units, the wanted change was
    from the evidence the answer rests on (``inf`` without any).
    """

    space: str
    dims: tuple[int, ...]
    kind: str
    value: np.ndarray
    distance: float

    @classmethod
    def of(cls, layout: SpaceLayout, model: LearnedModel, prediction: Prediction) -> PolicyAnswer:
        """``prediction`` of ``model`` (a normalised policy) in the environment's units of its policy space."""
        structure = model.structure
        space = layout.by_name[structure.policy].space
        dims = tuple(range(space.dim)) if structure.policy_dims is None else tuple(structure.policy_dims)
        columns = list(dims)
        unit = np.asarray(prediction.policy, dtype=float).reshape(-1)
        scale = _scale(layout, structure.policy)[columns]
        if layout.is_primitive(structure.policy):
            value = space.lows[columns] + unit * scale
            return cls(structure.policy, dims, "command", value, float(prediction.distance))
        return cls(structure.policy, dims, "change", unit * scale, float(prediction.distance))
