"""The structures a decision compares: policy spaces and their options, a new model's form,
a swap's forms, the context features a model may add.

Pure functions of a structure, the layout of D and H; nothing here is scored.
"""

from __future__ import annotations

from dataclasses import replace

from chime_core.engine.dataset import Dataset
from chime_core.engine.hierarchy.structure import Hierarchy
from chime_core.engine.model import ContextRef, ModelStructure

__all__ = [
    "PolicyDims",
    "context_candidates",
    "controllable",
    "creation_candidates",
    "default_structure",
    "policy_options",
    "swap_candidates",
    "swapped",
]

PolicyDims = tuple[int, ...] | None  # the dimensions of a policy space a model acts through (None: all)

MIN_DIMS_TO_DROP_ONE = 3  # an observable policy of this many dimensions or more may leave one out


def controllable(policies: str, dataset: Dataset, hierarchy: Hierarchy) -> list[str]:
    """The spaces that may serve as policies: the primitives, and (``policies="controllable"``)
    every space that already is some model's outcome."""
    prims = [s.space.name for s in dataset.layout.primitives]
    if policies == "primitive":
        return prims
    return prims + list(hierarchy.models)


def policy_options(feature: str, dataset: Dataset) -> list[PolicyDims]:
    """The ways a controllable space can serve as a policy: whole, or (for an
    observable of 3+ dimensions) without one of its dimensions.

    Leaving out a dimension that does not act on the outcome is what lets
    the true parent beat a proxy of lower dimension that restates only the
    dimensions that do: the unused one blurs the true parent's neighbour
    search (e.g. in the room of the paper, the robot's heading change beside
    its x, y, against another object's offset, which changes exactly as the
    robot's x, y). A form without a dimension must beat the whole space by ε to be
    chosen (:func:`.choice.whole_unless_clearly_beaten`): the claim that a dimension
    does not act needs a clear gain.
    """
    space = dataset.layout.by_name[feature].space
    if space.kind == "primitive" or space.dim < MIN_DIMS_TO_DROP_ONE:
        return [None]
    return [None, *(tuple(d for d in range(space.dim) if d != skip) for skip in range(space.dim))]


def default_structure(outcome: str, policy: str, dataset: Dataset, dims: PolicyDims = None) -> ModelStructure:
    """A new model looks at its own value and, for an observable policy, at the policy's value."""
    contexts = [ContextRef(outcome)]
    if not dataset.layout.is_primitive(policy):
        contexts.append(ContextRef(policy))
    return ModelStructure(outcome, policy, tuple(sorted(contexts, key=lambda c: c.sort_key)), dims)


def creation_candidates(outcome: str, feature: str, dataset: Dataset) -> list[ModelStructure]:
    """Every way ``feature`` may explain ``outcome`` at creation: through each of its policy
    options, and — for a primitive, which may be position-controlled — with the outcome's value
    after the iteration instead of its change, looking at its own value or at nothing."""
    structures = [default_structure(outcome, feature, dataset, dims) for dims in policy_options(feature, dataset)]
    if dataset.layout.is_primitive(feature):
        default = default_structure(outcome, feature, dataset)
        structures += [replace(default, absolute=True), replace(default, absolute=True, contexts=())]
    return structures


def swapped(current: ModelStructure, feature: str, dataset: Dataset, dims: PolicyDims = None) -> ModelStructure:
    """``current`` with policy ``feature`` (``dims`` of it): the old policy's own value
    leaves the contexts, the new one's enters (as a new model would have it)."""
    contexts = list(current.contexts)
    if feature != current.policy:
        contexts = [c for c in contexts if c.space != current.policy]
    if not dataset.layout.is_primitive(feature) and all(c.space != feature for c in contexts):
        contexts.append(ContextRef(feature))
    return current.with_policy(feature, dims).with_contexts(tuple(contexts))


def swap_candidates(current: ModelStructure, feature: str, dims: PolicyDims, dataset: Dataset) -> list[ModelStructure]:
    """The swap as a new model would have it, and without the new policy's own value as context
    (a model that already looks at where the new policy stands relative to its outcome needs
    no absolute value of the policy)."""
    full = swapped(current, feature, dataset, dims)
    lean = full.with_contexts(tuple(c for c in full.contexts if c.space != feature or c in current.contexts))
    if lean == full or not lean.contexts or full.fixed_contexts:
        return [full]  # a whole policy's own value is kept (ModelStructure.fixed_contexts)
    return [full, lean]


def _overlaps(a: ContextRef, b: ContextRef) -> bool:
    return a.space == b.space and (a.dims is None or b.dims is None or bool(set(a.dims) & set(b.dims)))


def context_candidates(structure: ModelStructure, dataset: Dataset, stateful: list[str]) -> list[ContextRef]:
    """The context features ``structure`` may add: each ``stateful`` space whole, then each of its
    dimensions, leaving out those that overlap a context it already has."""
    refs = []
    for name in stateful:
        dim = dataset.layout.by_name[name].space.dim
        refs.append(ContextRef(name))
        if dim > 1:
            refs.extend(ContextRef(name, (d,)) for d in range(dim))
    have = set(structure.contexts)
    return [r for r in refs if not any(_overlaps(r, c) for c in have)]
