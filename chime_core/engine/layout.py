"""Where each space lives in the flat observation and primitive vectors.

The engine works in *normalised units*: a value is mapped to ``(x - low) /
range`` and a change to ``Δ / range`` (wrapped on periodic dimensions), so
that distances across spaces of different units are comparable. Constant
spaces (zero range) are divided by 1 and flagged.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from chime_core.spaces import Space

__all__ = ["Slot", "SpaceLayout"]


@dataclass(frozen=True)
class Slot:
    """One space and its columns in the flat vector it belongs to."""

    space: Space
    index: int
    start: int
    stop: int

    @property
    def columns(self) -> slice:
        return slice(self.start, self.stop)


@dataclass(frozen=True)
class _Bounds:
    """One space's bounds as arrays: ``low``, ``high``, ``width`` (``high - low``) and ``scale`` (the width,
    1 where it is 0)."""

    low: np.ndarray
    high: np.ndarray
    width: np.ndarray
    scale: np.ndarray


class SpaceLayout:
    """Primitive and observable spaces, their columns, and unit conversions."""

    def __init__(self, primitives: Sequence[Space], observables: Sequence[Space]):
        names = [s.name for s in [*primitives, *observables]]
        dup = {n for n in names if names.count(n) > 1}
        if dup:
            raise ValueError(f"space names must be unique, repeated: {sorted(dup)}")
        self.primitives = tuple(self._slots(primitives))
        self.observables = tuple(self._slots(observables))
        self.by_name: dict[str, Slot] = {s.space.name: s for s in (*self.primitives, *self.observables)}
        self.n_primitive_columns = self.primitives[-1].stop if self.primitives else 0
        self.n_observable_columns = self.observables[-1].stop if self.observables else 0
        self.obs_low = np.concatenate([s.space.lows for s in self.observables])
        rng = np.concatenate([s.space.range for s in self.observables])
        self.obs_constant = rng == 0.0
        self.obs_scale = np.where(self.obs_constant, 1.0, rng)
        self.obs_periodic = np.concatenate([np.asarray(s.space.periodic) for s in self.observables])
        self.prim_low = np.concatenate([s.space.lows for s in self.primitives])
        prng = np.concatenate([s.space.range for s in self.primitives])
        self.prim_scale = np.where(prng == 0.0, 1.0, prng)

    @staticmethod
    def _slots(spaces: Sequence[Space]) -> list[Slot]:
        slots, start = [], 0
        for i, space in enumerate(spaces):
            slots.append(Slot(space, i, start, start + space.dim))
            start += space.dim
        return slots

    def is_primitive(self, name: str) -> bool:
        return self.by_name[name].space.kind == "primitive"

    def normalise_observation(self, obs: np.ndarray) -> np.ndarray:
        """Absolute observation → ``[0, 1]`` per dimension (any leading shape)."""
        unit: np.ndarray = (obs - self.obs_low) / self.obs_scale
        return unit

    def normalised_delta(self, after: np.ndarray, before: np.ndarray) -> np.ndarray:
        """``after - before`` in normalised units, the short way round on periodic dims."""
        d: np.ndarray = (after - before) / self.obs_scale
        if self.obs_periodic.any():
            d = np.where(self.obs_periodic, (d + 0.5) % 1.0 - 0.5, d)
        return d

    def wrap(self, delta: np.ndarray, name: str) -> np.ndarray:
        """Wrap a normalised change of space ``name`` on its periodic dimensions."""
        periodic = np.asarray(self.by_name[name].space.periodic)
        if not periodic.any():
            return delta
        return np.where(periodic, (delta + 0.5) % 1.0 - 0.5, delta)

    def wrap_value(self, value: np.ndarray, name: str, clip: bool = False) -> np.ndarray:
        """A normalised value of space ``name`` back in ``[0, 1)`` on its periodic dimensions
        (and, with ``clip``, in ``[0, 1]`` on the others)."""
        periodic = np.asarray(self.by_name[name].space.periodic)
        other = np.clip(value, 0.0, 1.0) if clip else value
        return np.where(periodic, np.mod(value, 1.0), other) if periodic.any() else other

    def normalise_primitive(self, name: str, value: np.ndarray) -> np.ndarray:
        bounds = self._bounds(name)
        unit: np.ndarray = (np.asarray(value, float) - bounds.low) / bounds.scale
        return unit

    def denormalise_primitive(self, name: str, unit_value: np.ndarray) -> np.ndarray:
        bounds = self._bounds(name)
        value: np.ndarray = np.clip(bounds.low + np.asarray(unit_value, float) * bounds.width, bounds.low, bounds.high)
        return value

    def clip_primitive(self, name: str, value: np.ndarray) -> np.ndarray:
        """A command of primitive space ``name`` as a vector of its dimension, clipped into its bounds."""
        bounds = self._bounds(name)
        clipped: np.ndarray = np.clip(value.reshape(len(bounds.low)), bounds.low, bounds.high)
        return clipped

    def _bounds(self, name: str) -> _Bounds:
        """A space's bounds as arrays, made once per space: the conversions run at every command.
        (Made on first use, so that a layout pickled before they existed gets them too.)"""
        cache: dict[str, _Bounds] = self.__dict__.setdefault("_bounds_cache", {})
        bounds = cache.get(name)
        if bounds is None:
            space = self.by_name[name].space
            width = space.range
            bounds = cache[name] = _Bounds(space.lows, space.highs, width, np.where(width == 0, 1.0, width))
        return bounds
