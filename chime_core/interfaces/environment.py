"""The environment contract: a world acted on one primitive at a time.

Modelled on Gymnasium's ``Env`` but shaped by the paper (§III-A): instead of
one action space there are several named primitive spaces Π_i, and instead of
one observation there are several named observable spaces Ω_j, concatenated
in the order of :attr:`Environment.observable_spaces`.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Sequence
from typing import Any

import numpy as np

from chime_core.spaces import Space

__all__ = ["Environment"]


class Environment(ABC):
    """A world with primitive and observable spaces.

    One *iteration* of the engine is: ``before = observe()``, then
    ``after = step(name, value)``. Anything the environment does on its own
    between iterations (a periodic reset, a scheduled world change) happens at
    the end of :meth:`step`, *after* the returned observation was taken, so the
    next ``observe()`` shows it.

    All randomness (noise observables, random placements) must come from a
    generator seeded in :meth:`reset`: the same seed and the same commands
    give bit-identical observations in any process.
    """

    @property
    @abstractmethod
    def primitive_spaces(self) -> Sequence[Space]:
        """The spaces the agent can command, each of kind ``"primitive"``."""

    @property
    @abstractmethod
    def observable_spaces(self) -> Sequence[Space]:
        """The spaces the agent observes, in the order of :meth:`observe`."""

    @abstractmethod
    def reset(self, seed: int) -> np.ndarray:
        """Put the world in its initial state, seed its generator, observe."""

    @abstractmethod
    def observe(self) -> np.ndarray:
        """All observables concatenated, shape ``(sum of dims,)``, float64."""

    @abstractmethod
    def step(self, primitive: str, value: np.ndarray) -> np.ndarray:
        """Execute one primitive value of space ``primitive``; return ``observe()``.

        ``value`` lies inside the space's bounds (the engine clips it).
        """

    @abstractmethod
    def get_state(self) -> Any:
        """A picklable snapshot of the whole state (generator included)."""

    @abstractmethod
    def set_state(self, state: Any) -> None:
        """Restore a snapshot taken by :meth:`get_state` on this or an identically built environment."""
