"""Step sizes shared by the planners: how far one waypoint may be from the last.

A planner never asks a model for more than a fraction of the largest change
it has been seen to make in one step (``StepModel.max_step``); a dimension
the model has never moved cannot be planned along.
"""

from __future__ import annotations

import numpy as np

from chime_core.errors import NoPlanError

__all__ = ["STILL", "as_vector", "require_movable", "step_sizes"]

STILL = 1e-9
"""A ``max_step`` at or below this (normalised units) means "never moved"."""


def as_vector(name: str, value: np.ndarray, dim: int | None = None) -> np.ndarray:
    """``value`` as a finite float vector, with a clear error otherwise."""
    vec = np.asarray(value, dtype=float).reshape(-1)
    if dim is not None and vec.shape[0] != dim:
        raise ValueError(f"{name} has {vec.shape[0]} dimensions, expected {dim}")
    if not np.all(np.isfinite(vec)):
        raise ValueError(f"{name} must be finite, got {vec}")
    return vec


def step_sizes(model_max_step: np.ndarray, fraction: float, dim: int) -> np.ndarray:
    """Largest change per dimension one waypoint may ask for: ``fraction · max_step``."""
    max_step = np.abs(as_vector("model.max_step", model_max_step, dim))
    return fraction * max_step


def require_movable(displacement: np.ndarray, step: np.ndarray, tolerance: float) -> None:
    """Raise :class:`NoPlanError` if a dimension must move but the model never moved it."""
    stuck = (np.abs(displacement) > tolerance) & (step <= STILL)
    if np.any(stuck):
        dims = ", ".join(f"{i} (needs {displacement[i]:+.3g})" for i in np.flatnonzero(stuck))
        raise NoPlanError(
            f"the model has never moved dimension(s) {dims} (max_step ~0 there), so no step can reach the goal"
        )
