"""Pursuing a goal: closed-loop re-planning and the decomposition of a change down the hierarchy.

:func:`pursue` plans in the model's outcome space, takes the first waypoint
(:func:`first_step`), and :func:`act` decomposes the change it asks for down
the hierarchy: each model's inverse model maps the wanted change of its
outcome to a wanted change of its policy space, until a primitive command
comes out, chosen by shooting through the primitive model's forward model
(``shooting``) or, where a chain of models links the outcome's model to the
primitives, through all their forward models at once (``chain``). One
primitive is executed per iteration; then everything is re-planned from the
new state, until the target is reached within tolerance or the step budget
is spent. There is no bound on the length of the resulting sequence.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from chime_core.engine.execution.chain import ChainShooter, chain_for
from chime_core.engine.execution.contexts import MATTERS, evidence_end, reach_context, reach_free_context
from chime_core.engine.execution.loops import Loops
from chime_core.engine.execution.result import PursuitResult
from chime_core.engine.execution.stepper import ModelStepper
from chime_core.engine.layout import SpaceLayout
from chime_core.engine.model import LearnedModel
from chime_core.errors import NoPlanError

if TYPE_CHECKING:
    from chime_core.engine.execution.executor import Executor

__all__ = ["FURTHER_LOOK", "MAX_DEPTH", "SubGoal", "act", "answers_by_look_up", "first_step", "policy_change", "pursue",
           "widens_gap"]

#: Deepest nesting of the decomposition and of context pursuits: a model this deep neither hands its
#: change down nor reaches its contexts.
MAX_DEPTH = 4
#: When a chained shooting sees no way to the goal and does not fall back, it looks this many times its horizon
#: ahead.
FURTHER_LOOK = 2


@dataclass(frozen=True)
class SubGoal:
    """What a model asks of its policy space's model: a change, and which of its dimensions matter."""

    wanted: np.ndarray
    weights: np.ndarray


def pursue(ex: Executor, model: LearnedModel, target: np.ndarray, budget: int | None = None,
           weights: np.ndarray | None = None, depth: int = 0, tolerance: float | None = None) -> PursuitResult:
    """Reach absolute normalised ``target`` of ``model.outcome`` (closed loop).

    ``weights`` say which outcome dimensions matter (``MATTERS`` and above) and which should
    merely not drift (small); ``None`` means all matter.
    """
    name = model.outcome
    start = ex.value_of(name)
    dim = len(start)
    w = np.ones(dim) if weights is None else np.asarray(weights, float)
    mask = w >= MATTERS
    budget = ex.config.step_budget if budget is None else budget
    tol = ex.config.tolerance if tolerance is None else tolerance
    steps = 0
    ex.jumped = False
    loops = Loops(ex) if depth == 0 and ex.strategy.ends_loops and answers_by_look_up(ex, model) else None
    while steps < budget and ex.budget > 0:
        current = ex.value_of(name)
        remaining = ex.layout.wrap(target - current, name)
        gap = float(np.linalg.norm(remaining[mask]))
        if gap <= tol:
            break
        if loops is not None and loops.at_closest_of_loop(ex, gap):
            break  # back where it stood, nothing nearer on the way round: the same answers would follow
        wanted = first_step(ex, model, current, target, remaining)
        wanted = np.where(mask, wanted, 0.0)
        if depth == 0 and ex.strategy.declines_widening and widens_gap(ex, model, wanted, remaining, mask):
            break  # the closest this model sees how to get: a step that overshoots is not taken
        used = ex.act(model, wanted, w, depth)
        steps += max(used, 1)
        if ex.jumped or used == 0:
            break
    # After a reset the attempt is judged on where it got before the world jumped.
    end = ex.last_after_unit[ex.layout.by_name[name].columns].copy() if ex.jumped else ex.value_of(name)
    reached = ex.layout.wrap(end - start, name)
    goal = ex.layout.wrap(target - start, name)
    remaining = ex.layout.wrap(target - end, name)
    ok = bool(np.linalg.norm(remaining[mask]) <= tol)
    return PursuitResult(start, end, goal, reached, steps, ok, remaining)


def answers_by_look_up(ex: Executor, model: LearnedModel) -> bool:
    """Whether ``model`` chooses what it asks by its inverse look-up alone (an observable policy space and
    no chain), not by a search that draws commands (shooting, the chained search)."""
    return not ex.layout.is_primitive(model.structure.policy) and chain_for(model, ex.hierarchy, ex.layout,
                                                                             ex.config) is None


def widens_gap(ex: Executor, model: LearnedModel, wanted: np.ndarray, remaining: np.ndarray,
               mask: np.ndarray) -> bool:
    """Whether ``model``'s own forward model predicts, from the context now, that every change of its
    policy space it could ask for leaves the outcome further from the target (``remaining`` away) than
    it stands: the change its inverse model proposes for ``wanted``, none, and a full change up and
    down each dimension it acts through.

    Where every step moves the outcome whatever is commanded (a level that keeps following its cause),
    a pursuit that goes on past its closest approach is scored where the budget happens to end it; the
    chained shooting weighs its best sequence against doing nothing likewise (``chain.first_command``).
    A model on primitives, or with a chain, chooses its command by such a comparison already: False.
    """
    if not answers_by_look_up(ex, model):
        return False
    context = model.context_now(ex.layout, ex.obs_unit)
    try:
        proposal = model.inverse.predict(ex.query(model, wanted), context).policy
        eye = np.eye(len(proposal))
        candidates = np.vstack([proposal, np.zeros_like(proposal), eye, -eye])
        changes = model.inverse.forward(candidates, np.repeat(context[None], len(candidates), axis=0))
    except ValueError:
        return False
    if model.structure.absolute:  # an absolute model predicts the value the policy leads to
        changes = changes - ex.value_of(model.outcome)
    after = ex.layout.wrap(remaining[None] - changes, model.outcome)
    return bool(np.all(np.linalg.norm(after[:, mask], axis=1) > np.linalg.norm(remaining[mask])))


def first_step(ex: Executor, model: LearnedModel, current: np.ndarray, target: np.ndarray,
               remaining: np.ndarray) -> np.ndarray:
    """The change wanted now: toward the planner's first waypoint.

    A change one step has been seen to make is asked for whole: a planner's
    waypoint halfway would ask an outcome that only jumps (by 0.5, say) for
    a change of 0.25, which no example shows (the nearest ones: no change at all).
    """
    if model.max_step is None or np.all(np.abs(remaining) <= model.max_step):
        return remaining
    try:
        stepper = ModelStepper(model, model.context_now(ex.layout, ex.obs_unit))
        waypoints = ex.planner.plan(current, current + remaining, stepper, ex.rng)
        return ex.layout.wrap(waypoints[0] - current, model.outcome)
    except (NoPlanError, ValueError):
        clipped: np.ndarray = np.clip(remaining, -model.max_step, model.max_step)
        return clipped


def act(ex: Executor, model: LearnedModel, wanted: np.ndarray, weights: np.ndarray, depth: int) -> int:
    """Produce change ``wanted`` of ``model.outcome`` now; returns iterations spent.

    A model on a primitive space shoots its command; a model with a chain shoots through it; any
    other model asks its inverse model for a change of its policy space and hands that down.
    """
    if ex.budget <= 0:
        return 0
    context = model.context_now(ex.layout, ex.obs_unit)
    policy_space = model.structure.policy
    if ex.layout.is_primitive(policy_space):
        unit = ex.shooter().command(model, wanted, ex.query(model, wanted), context, weights)
        ex.execute_primitive(policy_space, ex.layout.denormalise_primitive(policy_space, unit))
        return 1
    spent = _act_through_chain(ex, model, wanted, weights)
    if spent is not None:
        return spent
    return _act_through_policy_space(ex, model, wanted, weights, depth, context)


def _act_through_chain(ex: Executor, model: LearnedModel, wanted: np.ndarray, weights: np.ndarray) -> int | None:
    """The iterations a chained shooting spent on ``wanted`` (1: it acted; 0: it gave up, ending the
    pursuit), or None when there is no chain or it gave way to the inverse look-up."""
    chain = chain_for(model, ex.hierarchy, ex.layout, ex.config)
    if chain is None:
        return None
    shooter = ChainShooter(ex.layout, ex.config, ex.rng, ex.obs_unit, ex.plans)
    unit = shooter.first_command(model, chain, wanted, weights)
    if unit is None and not ex.strategy.chain_falls_back:
        unit = shooter.first_command(model, chain, wanted, weights, horizon=FURTHER_LOOK * ex.config.chain.horizon)
        if unit is None:
            return 0  # no way to the goal in sight even twice as far: the pursuit ends where it got
    if unit is None:
        return None
    primitive = chain.driver.structure.policy  # a sequence the forward models say moves the outcome on its way
    ex.execute_primitive(primitive, ex.layout.denormalise_primitive(primitive, unit))
    return 1


def _act_through_policy_space(ex: Executor, model: LearnedModel, wanted: np.ndarray, weights: np.ndarray,
                              depth: int, context: np.ndarray) -> int:
    """Ask ``model``'s inverse model for the change of its policy space that makes ``wanted``, reach the
    contexts its evidence was gathered in, and hand the change down to the policy space's model."""
    policy_space = model.structure.policy
    try:
        prediction = model.inverse.predict(ex.query(model, wanted), context)
    except ValueError:
        return 0
    source = prediction.source_context
    planning = ex.config.contexts.planning and source is not None
    end = evidence_end(model, prediction, ex.layout) if planning else None
    if planning and source is not None and depth < MAX_DEPTH:
        skip = policy_space if end is not None else None  # asked for where the evidence ended instead
        spent = reach_context(ex, model, source, depth, skip=skip, wanted_change=wanted)
        if spent:
            return spent  # the world moved: re-plan from the new state
    sub = ex.hierarchy.models.get(policy_space)
    if sub is None or depth >= MAX_DEPTH:
        return 0
    sub_goal = policy_change(model, prediction.policy, ex.layout)
    wanted_sub, weights_sub = sub_goal.wanted, sub_goal.weights
    if end is not None:
        wanted_sub = ex.layout.wrap(end - ex.value_of(policy_space), policy_space)
    if planning and any(ref.space != model.outcome for ref in model.structure.contexts):
        spent = reach_free_context(ex, sub, wanted_sub, weights_sub, depth + 1)
        if spent:
            return spent  # the free dimensions moved to where the evidence was made from: re-plan from there
    return ex.act(sub, wanted_sub, weights_sub, depth + 1)


def policy_change(model: LearnedModel, policy: np.ndarray, layout: SpaceLayout) -> SubGoal:
    """The change asked of the policy space, and which of its dimensions matter.

    A model acting through some dimensions of its policy space (``policy_dims``)
    leaves the others free: weight 0, so the sub-model may move them as it likes.
    """
    dims = model.structure.policy_dims
    if dims is None:
        return SubGoal(policy, np.ones(len(policy)))
    width = layout.by_name[model.structure.policy].space.dim
    wanted, weights = np.zeros(width), np.zeros(width)
    wanted[list(dims)] = policy
    weights[list(dims)] = 1.0
    return SubGoal(wanted, weights)
