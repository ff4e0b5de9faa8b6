"""Whether an executor explores (the learner's) or exploits (the testbench's), and what each does differently.

The learner's executor *explores*: it re-enacts the whole context of the
evidence it acts on, around it (``context_noise``, SAGG-RIAC's exploration
around the inverse prediction), bumps into things freely (a bump is data),
and a push it cannot see through the chained models falls back on the
inverse look-up. Re-enacting the example's whole context is how the data
show whether a context matters.

The testbench's executor *exploits*: it reaches contexts exactly, skips
those the pursuit of the policy space puts in place or undoes, keeps an
object still while reaching the pose to push it from, turns to the heading
the evidence was gathered in, and chains whenever ``chain_horizon`` is set.
docs/decisions/0026 records why the two differ.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from chime_core.engine.config import ExecutionConfig

__all__ = ["ExecutionStrategy", "Exploiting", "Exploring"]


class ExecutionStrategy(ABC):
    """The questions an executor asks of how it treats the evidence it re-enacts."""

    #: Whether contexts the pursuit of the policy space puts in place or undoes are left out of
    #: context reaching (``contexts.undone_contexts``).
    skips_undone_contexts: ClassVar[bool]
    #: Whether commands that would push away what a context is being reached for count against them
    #: (``guards``).
    guards_reached_contexts: ClassVar[bool]
    #: Whether a model first turns the dimensions its caller leaves free to where its evidence was
    #: gathered (``contexts.reach_free_context``).
    re_enacts_free_context: ClassVar[bool]

    @abstractmethod
    def context_gap(self, gap: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """The gap to close to a context of the evidence, given the exact one."""

    @abstractmethod
    def may_chain(self, config: ExecutionConfig) -> bool:
        """Whether a push may be chosen by shooting through the chained models (``chain``)."""

    @abstractmethod
    def chain_falls_back(self, config: ExecutionConfig) -> bool:
        """Whether a chained shooting that sees no push gives way to the inverse look-up (else it looks
        twice as far, then ends the pursuit)."""


@dataclass(frozen=True)
class Exploring(ExecutionStrategy):
    """The learner's: every context reached, around the evidence; no guards; chains only with ``chain_learning``."""

    #: Standard deviation (normalised) of the noise added to each context gap; 0: reached exactly.
    context_noise: float = 0.0

    skips_undone_contexts: ClassVar[bool] = False
    guards_reached_contexts: ClassVar[bool] = False
    re_enacts_free_context: ClassVar[bool] = False

    def context_gap(self, gap: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        if self.context_noise > 0.0:  # a push from a neighbouring pose goes new ways
            return gap + rng.normal(0.0, self.context_noise, len(gap))
        return gap

    def may_chain(self, config: ExecutionConfig) -> bool:
        return config.chain_learning

    def chain_falls_back(self, config: ExecutionConfig) -> bool:
        return True


@dataclass(frozen=True)
class Exploiting(ExecutionStrategy):
    """The testbench's: contexts reached exactly, undone ones skipped, guards on, chains whenever set."""

    skips_undone_contexts: ClassVar[bool] = True
    guards_reached_contexts: ClassVar[bool] = True
    re_enacts_free_context: ClassVar[bool] = True

    def context_gap(self, gap: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        return gap

    def may_chain(self, config: ExecutionConfig) -> bool:
        return True

    def chain_falls_back(self, config: ExecutionConfig) -> bool:
        return config.chain_fallback
