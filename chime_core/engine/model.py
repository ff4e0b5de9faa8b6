"""A model M(Ω_A → F_A) of the paper: its structure and its learned parts.

The *structure* says which space it controls (the outcome), through which
space (the policy, primitive or another model's outcome) and what it looks at
(context features, each a space or some of its dimensions). The *learned
parts* are its inverse model and its interest model, fed incrementally from
the dataset.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from chime_core.engine.dataset import Dataset
from chime_core.engine.layout import SpaceLayout
from chime_core.interfaces import InterestModel, InverseModel

__all__ = ["ContextRef", "LearnedModel", "ModelStructure", "model_arrays", "model_rows"]


@dataclass(frozen=True)
class ContextRef:
    """A context feature: observable ``space`` before the iteration, all dims or some."""

    space: str
    dims: tuple[int, ...] | None = None

    @property
    def label(self) -> str:
        return self.space if self.dims is None else f"{self.space}[{','.join(map(str, self.dims))}]"

    @property
    def sort_key(self) -> tuple[str, tuple[int, ...]]:
        return (self.space, () if self.dims is None else self.dims)

    def width(self, layout: SpaceLayout) -> int:
        return layout.by_name[self.space].space.dim if self.dims is None else len(self.dims)

    def values(self, dataset: Dataset, rows: np.ndarray | slice) -> np.ndarray:
        v = dataset.befores(self.space, rows)
        return v if self.dims is None else v[:, list(self.dims)]

    def current(self, layout: SpaceLayout, obs_unit: np.ndarray) -> np.ndarray:
        """Its value in one normalised observation, or per row of a batch ``(m, columns)``."""
        v = obs_unit[..., layout.by_name[self.space].columns]
        return v if self.dims is None else v[..., list(self.dims)]


@dataclass(frozen=True)
class ModelStructure:
    """Outcome ← policy, given contexts. Hashable, so it can key caches."""

    outcome: str
    policy: str
    contexts: tuple[ContextRef, ...] = ()
    #: Dimensions of the policy space the model acts through (None: all). A policy
    #: dimension that does not act on the outcome only blurs the neighbour search
    #: that judges and inverts the model.
    policy_dims: tuple[int, ...] | None = None
    #: Predict the outcome's value after the iteration instead of its change (the
    #: default). Where a primitive sets the outcome's value (position control), the value
    #: depends on the command alone; its change also depends on the value before, which
    #: the k-NN must then learn to cancel.
    absolute: bool = False

    @property
    def policy_label(self) -> str:
        return self.policy if self.policy_dims is None else f"{self.policy}[{','.join(map(str, self.policy_dims))}]"

    @property
    def label(self) -> str:
        ctx = ", ".join(c.label for c in self.contexts)
        mode = " (absolute)" if self.absolute else ""
        return f"{self.outcome} <- {self.policy_label}{mode}" + (f" | {ctx}" if ctx else "")

    def sees_own_policy(self, ref: ContextRef) -> bool:
        """Whether context ``ref`` is the whole value of this model's whole policy space
        (``o <- p | p``). The hierarchy update keeps such a context: through it
        the executor asks the policy space to end where the evidence left it, one pursuit instead
        of two, which a data score such as the k-NN gain does not see: so it is never removed
        (docs/decisions/0003-a-model-keeps-its-own-policy-as-context.md)."""
        return self.policy_dims is None and ref.dims is None and ref.space == self.policy

    @property
    def fixed_contexts(self) -> tuple[ContextRef, ...]:
        """The contexts the hierarchy update never takes away (see :meth:`sees_own_policy`)."""
        return tuple(c for c in self.contexts if self.sees_own_policy(c))

    def policy_width(self, layout: SpaceLayout) -> int:
        return layout.by_name[self.policy].space.dim if self.policy_dims is None else len(self.policy_dims)

    def with_contexts(self, contexts: tuple[ContextRef, ...]) -> ModelStructure:
        return replace(self, contexts=tuple(sorted(set(contexts), key=lambda c: c.sort_key)))

    def with_policy(self, policy: str, dims: tuple[int, ...] | None = None) -> ModelStructure:
        """The same model acting through another space, predicting the change: the value after the
        iteration is offered only at creation, for a primitive that may set it (position control)."""
        return replace(self, policy=policy, policy_dims=dims, absolute=False)

    def as_dict(self) -> dict[str, Any]:
        return {
            "outcome": self.outcome,
            "policy": self.policy,
            "policy_dims": None if self.policy_dims is None else list(self.policy_dims),
            "absolute": self.absolute,
            "contexts": [c.label for c in self.contexts],
        }


def model_rows(structure: ModelStructure, dataset: Dataset, start: int = 0) -> np.ndarray:
    """Rows (from ``start``) that are examples of this model.

    A primitive policy only has a value where it was executed; an observable
    policy (its change over the iteration) exists on every row.
    """
    if dataset.layout.is_primitive(structure.policy):
        prim = dataset.column("primitive")[start:]
        return start + np.flatnonzero(prim == dataset.layout.by_name[structure.policy].index)
    return np.arange(start, len(dataset))


def model_arrays(
    structure: ModelStructure, dataset: Dataset, rows: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(policies, outcomes, contexts) of ``rows`` in normalised units."""
    policies = dataset.feature(structure.policy, rows)
    if structure.policy_dims is not None:
        policies = policies[:, list(structure.policy_dims)]
    outcomes = (dataset.afters(structure.outcome, rows) if structure.absolute
                else dataset.deltas(structure.outcome, rows))
    if structure.contexts:
        contexts = np.concatenate([c.values(dataset, rows) for c in structure.contexts], axis=1)
    else:
        contexts = np.empty((len(rows), 0))
    return policies, outcomes, contexts


@dataclass
class LearnedModel:
    """A model in H with its inverse model, interest model and history."""

    structure: ModelStructure
    inverse: InverseModel
    interest: InterestModel
    created_at: int
    synced_rows: int = 0
    competences: deque[float] = field(default_factory=lambda: deque(maxlen=50))
    max_step: np.ndarray | None = None

    @property
    def outcome(self) -> str:
        return self.structure.outcome

    def sync(self, dataset: Dataset) -> None:
        """Feed the inverse model the rows stored since the last sync (one batch).

        Of an observable policy, the rows where the outcome changed but the
        policy did not are left out: changes this policy did not make. The
        model otherwise learns, from rows where another cause changed the
        outcome, that leaving its policy as it is changes the outcome, and
        such an example, made wherever that other cause acted, may be the
        nearest one it acts on. E.g. in the room of the paper, ``r_spots <-
        object1`` would learn to leave object 1 where it lies from the rows
        where object 2 reached a spot.
        """
        rows = model_rows(self.structure, dataset, self.synced_rows)
        self.synced_rows = len(dataset)
        s = self.structure
        if len(rows) and not dataset.layout.is_primitive(s.policy):
            unmade = dataset.changed(s.outcome, rows) & ~dataset.changed(s.policy, rows, s.policy_dims)
            rows = rows[~unmade]
        if len(rows) == 0:
            return
        policies, outcomes, contexts = model_arrays(self.structure, dataset, rows)
        self.inverse.add(policies, outcomes, contexts)
        if self.structure.absolute:
            return  # any value is one command away: no step size to plan with
        step = np.abs(outcomes).max(axis=0)
        self.max_step = step if self.max_step is None else np.maximum(self.max_step, step)

    def context_now(self, layout: SpaceLayout, obs_unit: np.ndarray) -> np.ndarray:
        """The context in one normalised observation, or per row of a batch ``(m, columns)``."""
        if not self.structure.contexts:
            return np.empty((*obs_unit.shape[:-1], 0))
        return np.concatenate([c.current(layout, obs_unit) for c in self.structure.contexts], axis=-1)

    @property
    def recent_competence(self) -> float:
        return float(np.mean(self.competences)) if self.competences else 0.0
