"""Context planning: bring the world to where the evidence behind an inverse prediction was gathered.

When the evidence behind an inverse prediction was gathered in another
context, and that context is itself controllable, the context is reached
first through the models that control it, then the step is retried
(:func:`reach_context`): the prediction holds where its evidence was
gathered. When exploiting, the policy space's model then re-enacts its own
evidence too: a dimension of its outcome left free by the caller that it
sees as context is first brought to where that evidence was gathered
(:func:`reach_free_context`). A model that sees its own policy space as
context asks that space to end where the evidence left it instead
(:func:`evidence_end`).

E.g. in the room of the paper, before a push the robot first goes to stand
behind the object as in the example, and turns to the heading the example's
drive was made from.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from chime_core.engine.execution.shooting import own_context
from chime_core.engine.hierarchy import Hierarchy
from chime_core.engine.layout import SpaceLayout
from chime_core.engine.model import ContextRef, LearnedModel
from chime_core.interfaces import Prediction

if TYPE_CHECKING:
    from chime_core.engine.execution.executor import Executor

__all__ = ["DRIFT_WEIGHT", "MATTERS", "REACHED_SHARE", "evidence_end", "reach_context", "reach_free_context",
           "undone_contexts"]

#: A goal dimension weighted at least this much is to be reached; below, it is left free.
MATTERS = 0.5
#: The weight of the dimensions a context reach does not ask for: they should merely not drift.
DRIFT_WEIGHT = 0.1
#: A context counts as reached within this share of the gap worth reaching (the prediction holds
#: near the context its evidence was gathered in).
REACHED_SHARE = 0.5


def reach_context(ex: Executor, model: LearnedModel, source: np.ndarray, depth: int, skip: str | None = None,
                  wanted_change: np.ndarray | None = None) -> int:
    """Bring controllable context features of ``model`` to ``source``, where its evidence was gathered
    (all but ``skip``), for ``model`` to make ``wanted_change`` next; returns the iterations spent.

    Each context is pursued by the model that controls it, within ``contexts.budget``, while
    ``model`` is guarded (``guards``). The strategy says whether the gap is reached exactly or
    around it, and whether contexts the pursuit of the policy space undoes are skipped.
    """
    spent, offset, layout, config = 0, 0, ex.layout, ex.config
    undone = undone_contexts(model, ex.hierarchy) if ex.strategy.skips_undone_contexts else set()
    for ref in model.structure.contexts:
        width = ref.width(layout)
        wanted = source[offset : offset + width]
        offset += width
        if ref.space in (model.outcome, skip) or ref.space in undone or ref.space not in ex.hierarchy.models:
            continue
        controller = ex.hierarchy.models[ref.space]
        current = ref.current(layout, ex.obs_unit)
        gap = wanted - current
        if ref.dims is None:
            gap = layout.wrap(gap, ref.space)
        if np.linalg.norm(gap) <= config.contexts.tolerance:
            continue
        gap = ex.strategy.context_gap(gap, ex.rng)
        target, weights = _context_goal(ex, ref, current, gap)
        budget = min(config.contexts.budget, ex.budget)
        with ex.guards.keeping_still(model, wanted_change):  # reaching the context should not move the outcome away
            result = ex.pursue(controller, target, budget=budget, weights=weights, depth=depth + 1,
                               tolerance=config.contexts.tolerance * REACHED_SHARE)
        spent += result.steps
        if ex.jumped or ex.budget <= 0:
            break
    return spent


def _context_goal(ex: Executor, ref: ContextRef, current: np.ndarray, gap: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The whole value of ``ref``'s space to pursue (``current + gap`` in the dimensions ``ref`` holds,
    the rest where they are) and the pursuit's weights (the rest should merely not drift)."""
    full = ex.value_of(ref.space)
    weights = np.full(len(full), DRIFT_WEIGHT)
    dims = range(len(full)) if ref.dims is None else ref.dims
    for j, d in enumerate(dims):
        full[d] = current[j] + gap[j]
        weights[d] = 1.0
    return full, weights


def reach_free_context(ex: Executor, model: LearnedModel, wanted: np.ndarray, weights: np.ndarray, depth: int) -> int:
    """Before ``model`` makes ``wanted`` for a model whose context is in place: bring the dimensions
    of its outcome that the caller leaves free (weight below ``MATTERS``) and that it sees as context to
    where its evidence for ``wanted`` was gathered, when farther than the strategy's ``free_context_tolerance``
    (when the strategy re-enacts free contexts). Returns the iterations spent.

    A caller's model learned what the example of a change of its policy did
    to its outcome; the same change reached another way, from elsewhere in the
    dimensions the caller leaves free, may do much less (docs/decisions/0024).
    The policy space's model gathered its evidence for the change from some
    value of those free dimensions: bringing them there first is the rest of
    re-enacting the example.
    """
    tolerance = ex.strategy.free_context_tolerance
    if tolerance is None:
        return 0  # before any work: the learner's every step through a learned policy comes through here
    own = own_context(model, ex.layout)  # where the context holds the outcome's own value
    cols, dims = own.columns, own.dims
    free = weights[dims] < MATTERS
    if not free.any():
        return 0
    try:
        prediction = model.inverse.predict(ex.query(model, wanted), model.context_now(ex.layout, ex.obs_unit))
    except ValueError:
        return 0
    if prediction.source_context is None:
        return 0
    current = ex.value_of(model.outcome)
    target, reach = current.copy(), np.full(len(current), DRIFT_WEIGHT)  # the rest should merely not drift
    target[dims[free]] = prediction.source_context[cols[free]]
    reach[dims[free]] = 1.0
    if np.linalg.norm(ex.layout.wrap(target - current, model.outcome)[dims[free]]) <= tolerance:
        return 0
    result = ex.pursue(model, target, budget=min(ex.config.contexts.budget, ex.budget), weights=reach,
                       depth=depth + 1, tolerance=tolerance * REACHED_SHARE)
    return result.steps


def evidence_end(model: LearnedModel, prediction: Prediction, layout: SpaceLayout) -> np.ndarray | None:
    """Where the evidence left the policy space, when the model sees that space's value as context.

    ``o <- p | p``: the example changed ``p`` by ``d`` from ``c``. Reaching
    ``c`` first and then changing ``p`` by ``d`` spends two pursuits on one
    space; asking ``p`` to end at ``c + d`` is one, and where the outcome
    follows the value of ``p`` (a state observable), it is the same change of
    the outcome.
    """
    source = prediction.source_context
    if source is None:  # no example behind the prediction: no evidence to end at
        return None
    offset = 0
    for ref in model.structure.contexts:
        width = ref.width(layout)
        if model.structure.sees_own_policy(ref):
            start = source[offset : offset + width]
            return layout.wrap_value(start + prediction.policy, ref.space)
        offset += width
    return None


def undone_contexts(model: LearnedModel, hierarchy: Hierarchy) -> set[str]:
    """Contexts of ``model`` not worth reaching first when exploiting: the pursuit of its policy
    space puts them in place itself, or moves again what reaching them moved.

    Pursuing the policy space moves the spaces below it and reaches the
    contexts of the models on the way on its own; a context reached by moving
    one of those spaces would be moved again by that pursuit. Reaching them
    first spends the test budget before the model acts. The learner's
    executor still reaches them: re-enacting the example's whole context is
    how the data show whether a context matters (docs/decisions/0025).
    """
    models, policy = hierarchy.models, model.structure.policy
    chain = hierarchy.below(policy)  # what the pursuit of the policy space moves
    placed = set(chain)
    for space in chain | {policy}:  # and the contexts each model on the way reaches
        if space in models:
            placed.update(ref.space for ref in models[space].structure.contexts if ref.space != space)
    placed &= models.keys()
    return {ref.space for ref in model.structure.contexts
            if placed & ({ref.space} | hierarchy.below(ref.space))}
