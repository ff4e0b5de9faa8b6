"""Keep-still guards: while a model's context is being reached, its outcome should not be moved away.

Reaching a model's context moves the model's policy space, and that motion
acts on the model's outcome as it always does: the shortest way to the
context may move the outcome away from its goal (e.g. in the room of the
paper, driving behind an object from the wrong side runs into it and pushes
it away). While a model's context is reached, the model is *guarded*: its
own forward model says how far each candidate command of the reach moves its
outcome, and a move other than the way it is wanted counts against the
command, so that the shooting goes round (docs/decisions/0023). Only an
exploiting executor heeds the guards (``ExecutionStrategy``).
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass

import numpy as np

from chime_core.engine.layout import SpaceLayout
from chime_core.engine.model import LearnedModel

__all__ = ["Guard", "Guards", "disturbance"]


@dataclass(frozen=True)
class Guard:
    """A model whose context is being reached, and the change wanted of its outcome next."""

    model: LearnedModel
    wanted: np.ndarray | None  # None: its outcome should not move at all


class Guards:
    """The guards of the context reaches under way, innermost last."""

    def __init__(self) -> None:
        self._active: list[Guard] = []

    @contextmanager
    def keeping_still(self, model: LearnedModel, wanted: np.ndarray | None) -> Iterator[None]:
        """Guard ``model`` (wanted to change by ``wanted`` next) for the block: its context is being reached."""
        self._active.append(Guard(model, wanted))
        try:
            yield
        finally:
            self._active.pop()

    def acting_through(self, space: str) -> list[Guard]:
        """The active guards whose model acts through ``space``: whose outcomes moving ``space`` may disturb."""
        return [g for g in self._active if g.model.structure.policy == space]


def disturbance(guards: Sequence[Guard], change: np.ndarray, layout: SpaceLayout, obs_unit: np.ndarray,
                context_tolerance: float) -> np.ndarray | float:
    """Per row of ``change`` (a batch of predicted changes of the space the guards act through), squared:
    how much farther than ``context_tolerance`` it moves each guarded model's outcome other than the way
    that model is wanted to move it, by the guarded model's own forward predictions from ``obs_unit``.

    Moving the outcome the way it is wanted, up to the wanted change, is not
    counted (a change toward the goal made on the way is progress), nor is a
    nudge below the context gap worth reaching: a context from which the policy
    acts on the outcome is often one where the least motion already moves it.
    0.0 without guards.
    """
    total: np.ndarray | float = 0.0
    for guard in guards:
        model, wanted = guard.model, guard.wanted
        dims = model.structure.policy_dims
        policy = change if dims is None else change[:, list(dims)]
        context = np.repeat(model.context_now(layout, obs_unit)[None], len(change), axis=0)
        moved = model.inverse.forward(policy, context)
        size = float(np.linalg.norm(wanted)) if wanted is not None else 0.0
        if wanted is not None and size > 0.0:  # a positive size means a wanted change
            way = wanted / size
            moved = moved - np.clip(moved @ way, 0.0, size)[:, None] * way
        total = total + np.maximum(np.linalg.norm(moved, axis=1) - context_tolerance, 0.0) ** 2
    return total
