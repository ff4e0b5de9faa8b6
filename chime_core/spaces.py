"""Feature spaces: the vocabulary every component speaks (paper §III-A).

A *primitive* space Π_i is something the agent can command (the wheels); an
*observable* space Ω_j is something it can see (the robot's pose). Both are
bounded boxes, so that goals can be sampled and distances normalised.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

import numpy as np

SpaceKind = Literal["primitive", "observable"]

__all__ = ["Space", "SpaceKind"]


@dataclass(frozen=True)
class Space:
    """A named bounded box of dimension ``dim``.

    ``low``/``high`` are the honest bounds of the values the space can take;
    a constant observable has ``low == high`` (zero range) and the engine
    skips it outright. ``periodic`` flags dimensions that wrap around
    (a heading in ``[-pi, pi)``), so changes are taken the short way round.
    """

    name: str
    kind: SpaceKind
    low: tuple[float, ...]
    high: tuple[float, ...]
    description: str = field(default="", compare=False)
    periodic: tuple[bool, ...] = ()

    def __post_init__(self) -> None:
        if self.kind not in ("primitive", "observable"):
            raise ValueError(f"space {self.name!r}: kind must be 'primitive' or 'observable', got {self.kind!r}")
        low = tuple(float(v) for v in np.atleast_1d(self.low))
        high = tuple(float(v) for v in np.atleast_1d(self.high))
        if len(low) != len(high) or not low:
            raise ValueError(f"space {self.name!r}: low and high must have the same non-zero length")
        if any(h < lo for lo, h in zip(low, high)):
            raise ValueError(f"space {self.name!r}: high must be >= low in every dimension")
        object.__setattr__(self, "low", low)
        object.__setattr__(self, "high", high)
        periodic = tuple(bool(p) for p in self.periodic) or (False,) * len(low)
        if len(periodic) != len(low):
            raise ValueError(f"space {self.name!r}: periodic must give one flag per dimension")
        object.__setattr__(self, "periodic", periodic)

    @property
    def dim(self) -> int:
        return len(self.low)

    @property
    def lows(self) -> np.ndarray:
        return np.asarray(self.low, dtype=float)

    @property
    def highs(self) -> np.ndarray:
        return np.asarray(self.high, dtype=float)

    @property
    def range(self) -> np.ndarray:
        """Width per dimension (``high - low``)."""
        width: np.ndarray = self.highs - self.lows
        return width

    @property
    def is_constant(self) -> bool:
        return bool(np.all(self.range == 0.0))

    def sample(self, rng: np.random.Generator, n: int | None = None) -> np.ndarray:
        """Uniform values inside the box: shape ``(dim,)`` or ``(n, dim)``."""
        size = (self.dim,) if n is None else (n, self.dim)
        values: np.ndarray = rng.uniform(self.lows, self.highs, size=size)
        return values

    def delta(self, after: np.ndarray, before: np.ndarray) -> np.ndarray:
        """``after - before``, wrapped into ``[-range/2, range/2)`` on periodic dimensions (angles)."""
        d = np.asarray(after, dtype=float) - np.asarray(before, dtype=float)
        if any(self.periodic):
            mask = np.asarray(self.periodic)
            width = self.range
            wrapped = (d + width / 2) % np.where(width > 0, width, 1.0) - width / 2
            d = np.where(mask, wrapped, d)
        return np.asarray(d)

    def clip(self, value: np.ndarray) -> np.ndarray:
        return np.asarray(np.clip(value, self.lows, self.highs))

    def contains(self, value: np.ndarray, atol: float = 1e-9) -> bool:
        v = np.asarray(value, dtype=float)
        return bool(np.all(v >= self.lows - atol) and np.all(v <= self.highs + atol))
