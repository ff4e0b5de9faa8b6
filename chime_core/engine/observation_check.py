"""Every observation an environment returns is checked before the engine learns from it.

A world that returns NaN, infinity or values far outside the bounds it
declared (a plugin bug, or parameters that make its physics blow up) would
otherwise be learned from silently: the normalised values the models see are
garbage, and a run can even end "exactly" matching a ground truth. So each
observation must have the declared shape, be finite, and lie within each
dimension's declared bounds up to :data:`BOUNDS_TOLERANCE` of its range; the
first one that does not stops the run with the space, the dimension, the
iteration and the value.
"""

from __future__ import annotations

import numpy as np

from chime_core.engine.layout import SpaceLayout
from chime_core.errors import ObservationError

__all__ = ["BOUNDS_TOLERANCE", "check_observation"]

#: How far outside its declared bounds an observed value may lie, as a share of the dimension's range
#: (bounds are declared by hand and a simulation may overshoot them slightly).
BOUNDS_TOLERANCE = 0.05


def _where(layout: SpaceLayout, column: int) -> str:
    for slot in layout.observables:
        if slot.columns.start <= column < slot.columns.stop:
            return f"space {slot.space.name!r} dimension {column - slot.columns.start}"
    return f"column {column}"  # pragma: no cover - every column belongs to a space


def check_observation(observation: object, layout: SpaceLayout, iteration: int, what: str) -> None:
    """Raise :class:`ObservationError` unless ``observation`` (``what``: which call returned it) fits the
    layout's declared observable spaces."""
    array = np.asarray(observation)
    width = layout.n_observable_columns
    if array.shape != (width,) or array.dtype.kind not in "fiu":
        raise ObservationError(
            f"{what} returned {array.dtype} of shape {array.shape} at iteration {iteration}, where its observable "
            f"spaces declare {width} numbers")
    bad = ~np.isfinite(array)
    if bad.any():
        column = int(np.argmax(bad))
        raise ObservationError(f"{what} returned {array[column]} for {_where(layout, column)} at iteration "
                               f"{iteration}: observations must be finite numbers")
    span = np.where(layout.obs_constant, 0.0, layout.obs_scale)
    slack = BOUNDS_TOLERANCE * np.where(layout.obs_constant, np.abs(layout.obs_low) + 1.0, span)
    outside = (array < layout.obs_low - slack) | (array > layout.obs_low + span + slack)
    if outside.any():
        column = int(np.argmax(outside))
        low, high = layout.obs_low[column], layout.obs_low[column] + span[column]
        raise ObservationError(f"{what} returned {array[column]:g} for {_where(layout, column)} at iteration "
                               f"{iteration}, outside its declared bounds [{low:g}, {high:g}]")
