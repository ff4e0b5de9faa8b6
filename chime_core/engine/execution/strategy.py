"""Whether an executor explores (the learner's) or exploits (the testbench's), and what each does differently.

The learner's executor *explores*: it re-enacts the whole context of the
evidence it acts on, around it (``contexts.noise``, SAGG-RIAC's exploration
around the inverse prediction), lets reaching a context move the outcome it
is reached for (what that does is data), and an action it cannot see through
the chained models falls back on the inverse look-up. Re-enacting the example's whole context is how the data
show whether a context matters.

The testbench's executor *exploits*: it reaches contexts exactly, skips
those the pursuit of the policy space puts in place or undoes, keeps an
outcome still while reaching the context to act on it from, first brings a
dimension its caller leaves free to where the evidence was gathered, and
when a chained search sees no way to its goal it looks twice as far, then
ends the pursuit; it also ends a pursuit where the outcome's model predicts
that every change it could ask for would widen the gap (where each step moves
the outcome, as a level that always follows its cause, the closest approach is
kept), and where it comes back to a state it stood in with nothing nearer on the
way round (the same look-ups would take it round again). docs/decisions/0026
records why the two differ.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

__all__ = ["ExecutionStrategy", "Exploiting", "Exploring"]


class ExecutionStrategy(ABC):
    """The questions an executor asks of how it treats the evidence it re-enacts."""

    #: Whether contexts the pursuit of the policy space puts in place or undoes are left out of
    #: context reaching (``contexts.undone_contexts``).
    skips_undone_contexts: ClassVar[bool]
    #: Whether commands that would move away the outcome a context is being reached for count against them
    #: (``guards``).
    guards_reached_contexts: ClassVar[bool]
    #: Whether a chained search that sees no way to the goal gives way to the inverse look-up (else it
    #: looks twice as far, then ends the pursuit).
    chain_falls_back: ClassVar[bool]
    #: Whether a pursuit ends where its model predicts that every change of its policy space it could ask
    #: for would leave the outcome further from the target than it stands (``pursuit.widens_gap``).
    declines_widening: ClassVar[bool]
    #: Whether a pursuit by inverse look-up that comes back to a state it stood in ends there when no step
    #: since came nearer its target (``loops.Loops``).
    ends_loops: ClassVar[bool]

    @property
    @abstractmethod
    def free_context_tolerance(self) -> float | None:
        """The gap (normalised) in a dimension the caller leaves free, but the acting model sees as its own
        context, that is closed first (``contexts.reach_free_context``); None: never."""

    @abstractmethod
    def context_gap(self, gap: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """The gap to close to a context of the evidence, given the exact one."""


@dataclass(frozen=True)
class Exploring(ExecutionStrategy):
    """The learner's: every context reached, around the evidence; no guards; a chained search falls back."""

    #: Standard deviation (normalised) of the noise added to each context gap; 0: reached exactly.
    context_noise: float = 0.0

    skips_undone_contexts: ClassVar[bool] = False
    guards_reached_contexts: ClassVar[bool] = False
    chain_falls_back: ClassVar[bool] = True
    declines_widening: ClassVar[bool] = False
    ends_loops: ClassVar[bool] = False

    @property
    def free_context_tolerance(self) -> float | None:
        return None

    def context_gap(self, gap: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        if self.context_noise > 0.0:  # acting from a neighbouring context tries what no example shows
            noisy: np.ndarray = gap + rng.normal(0.0, self.context_noise, len(gap))
            return noisy
        return gap


@dataclass(frozen=True)
class Exploiting(ExecutionStrategy):
    """The testbench's: contexts reached exactly, undone ones skipped, guards on, free contexts re-enacted."""

    #: See :attr:`ExecutionStrategy.free_context_tolerance` (``contexts.free_tolerance`` of the tests).
    free_tolerance: float | None = None

    skips_undone_contexts: ClassVar[bool] = True
    guards_reached_contexts: ClassVar[bool] = True
    chain_falls_back: ClassVar[bool] = False
    declines_widening: ClassVar[bool] = True
    ends_loops: ClassVar[bool] = True

    @property
    def free_context_tolerance(self) -> float | None:
        return self.free_tolerance

    def context_gap(self, gap: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        return gap
