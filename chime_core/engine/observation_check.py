"""Every observation an environment returns is checked before the engine learns from it.

A world that returns NaN, infinity or values far outside the bounds it
declared (a plugin bug, or parameters that make its physics blow up) would
otherwise be learned from silently: the normalised values the models see are
garbage, and a run can even end "exactly" matching a ground truth. So each
observation must have the declared shape, be finite, and lie within each
dimension's declared bounds up to :data:`BOUNDS_TOLERANCE` of its range; the
first one that does not stops the run with the space, the dimension, the
iteration and the value. (The conformance kit, :mod:`chime_core.testing`,
checks the same of a plugin at a tolerance its author chooses.)
"""

from __future__ import annotations

import numpy as np

from chime_core.engine.layout import SpaceLayout
from chime_core.errors import ObservationError

__all__ = ["BOUNDS_TOLERANCE", "ObservationCheck"]

#: How far outside its declared bounds an observed value may lie, as a share of the dimension's range
#: (bounds are declared by hand and a simulation may overshoot them slightly).
BOUNDS_TOLERANCE = 0.05


def _call_text(call: str, primitive: str | None) -> str:
    """``step('<primitive>', ...)`` or ``observe()``, for a message (built only when there is one to give)."""
    return f"{call}({primitive!r}, ...)" if primitive is not None else f"{call}()"


class ObservationCheck:
    """The check of one layout's observations; its limits are computed once, since it runs at every step."""

    def __init__(self, layout: SpaceLayout) -> None:
        self.layout = layout
        span = np.where(layout.obs_constant, 0.0, layout.obs_scale)
        # a constant space has no range to take a share of: its own magnitude stands in
        slack = BOUNDS_TOLERANCE * np.where(layout.obs_constant, np.abs(layout.obs_low) + 1.0, span)
        self.high = layout.obs_low + span
        self.lower, self.upper = layout.obs_low - slack, self.high + slack

    def __call__(self, observation: object, iteration: int, call: str, primitive: str | None = None) -> None:
        """Raise :class:`ObservationError` unless ``observation`` (returned by ``call``, ``observe`` or
        ``step`` of ``primitive``) fits the layout's declared observable spaces."""
        array = np.asarray(observation)
        width = self.layout.n_observable_columns
        if array.shape != (width,) or array.dtype.kind not in "fiu":
            what = _call_text(call, primitive)
            raise ObservationError(
                f"{what} returned {array.dtype} of shape {array.shape} at iteration {iteration}, where its "
                f"observable spaces declare {width} numbers")
        bad = ~np.isfinite(array)
        if bad.any():
            column = int(np.argmax(bad))
            raise ObservationError(f"{_call_text(call, primitive)} returned {array[column]} for "
                                   f"{self._where(column)} at iteration {iteration}: observations must be finite "
                                   "numbers")
        outside = (array < self.lower) | (array > self.upper)
        if outside.any():
            column = int(np.argmax(outside))
            low, high = self.layout.obs_low[column], self.high[column]
            raise ObservationError(f"{_call_text(call, primitive)} returned {array[column]:g} for "
                                   f"{self._where(column)} at iteration {iteration}, outside its declared bounds "
                                   f"[{low:g}, {high:g}]")

    def _where(self, column: int) -> str:
        for slot in self.layout.observables:
            if slot.columns.start <= column < slot.columns.stop:
                return f"space {slot.space.name!r} dimension {column - slot.columns.start}"
        return f"column {column}"  # pragma: no cover - every column belongs to a space
