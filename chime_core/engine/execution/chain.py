"""Chained shooting: a change of an outcome chosen by rolling command sequences out through several models at once.

A model may act through a learned policy space, with contexts that are themselves
outcomes of models on that same policy space, while the policy space's own model acts
through primitives. No single one of these models says how to change the outcome from a
context far from the one its evidence was gathered in. Rolled out together on the same
primitive commands, the policy space's model says how the policy changes, the context
models how each context changes, and the outcome's model what that does to the outcome;
one rollout predicts reaching the context and the change from it, and needs no example of
the whole sequence. Re-enacting one example at a time instead spends most of a test's
primitives on reaching contexts again (docs/decisions/0022). E.g. in the room of the paper,
``object1 <- robot[0,1] | object1_offset`` with ``robot <- wheels | robot[2]`` and
``object1_offset <- robot[0,1]``: one rollout predicts the approach, the turn and the push.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from chime_core.engine.config import PursuitConfig
from chime_core.engine.execution.shooting import STEP_COST, cross_entropy
from chime_core.engine.hierarchy import Hierarchy
from chime_core.engine.layout import SpaceLayout
from chime_core.engine.model import LearnedModel

__all__ = ["CHAIN_ELITE_SCALE", "CHAIN_GAIN", "SEGMENTS", "Chain", "ChainErrors", "ChainShooter", "acting_policy",
           "chain_for", "move_observations"]

#: A chained shooting acts when its best sequence is predicted to leave at most this share of the
#: squared gap (about 0.7 of the distance): below that the models see no change of the outcome within the horizon.
CHAIN_GAIN = 0.5
#: Most commands a chained sequence holds in turn (e.g. reach a context, orient, then act), each held from its cut on.
SEGMENTS = 3
#: A chained cross-entropy round is fitted to this many times ``shooting_elites`` best sequences.
CHAIN_ELITE_SCALE = 2


@dataclass(frozen=True)
class Chain:
    """The models a chained rollout runs through, besides the model of the outcome to change."""

    driver: LearnedModel  # the model of the policy space: it turns primitives into the policy's change
    movers: tuple[LearnedModel, ...]  # the models moving the outcome's other contexts, on the same policy


@dataclass(frozen=True)
class ChainErrors:
    """Per rolled-out sequence: its score (the best prefix's) and that prefix's mean squared error alone."""

    score: np.ndarray
    mean_error: np.ndarray


def chain_for(model: LearnedModel, hierarchy: Hierarchy, layout: SpaceLayout, config: PursuitConfig) -> Chain | None:
    """The chain a chained shooting can act through for ``model`` (when ``chain.enabled``), else None.

    It can when the policy space's model drives primitives and every context of ``model``
    but its own outcome is the outcome of a model on that same policy space.
    """
    if not config.chain.enabled or model.structure.absolute:
        return None
    models, policy = hierarchy.models, model.structure.policy
    driver = models.get(policy)
    if driver is None or driver.structure.absolute or not layout.is_primitive(driver.structure.policy):
        return None
    movers = []
    for ref in model.structure.contexts:
        if ref.space == model.outcome:
            continue
        mover = models.get(ref.space)
        if mover is None or mover.structure.policy != policy or mover.structure.absolute:
            return None
        movers.append(mover)
    return Chain(driver, tuple(movers)) if movers else None


def acting_policy(model: LearnedModel, change: np.ndarray) -> np.ndarray:
    """The columns of a batch of policy-space changes that ``model`` acts through (``policy_dims``)."""
    dims = model.structure.policy_dims
    return change if dims is None else change[:, list(dims)]


def move_observations(obs: np.ndarray, space: str, change: np.ndarray, layout: SpaceLayout) -> None:
    """Add a predicted change of ``space`` to a batch of observations (wrapped, or kept in the box)."""
    columns = layout.by_name[space].columns
    obs[:, columns] = layout.wrap_value(obs[:, columns] + change, space, clip=True)


@dataclass(frozen=True)
class ChainShooter:
    """Chooses the primitive for a chained change by shooting command sequences through a chain's forward models,
    each rollout starting from the normalised observation ``obs_unit``."""

    layout: SpaceLayout
    config: PursuitConfig
    rng: np.random.Generator
    obs_unit: np.ndarray
    #: The sequence each model's last chained step chose (``chain.warm_start``), by outcome: read to seed the
    #: next draw, written when a step acts.
    plans: dict[str, np.ndarray] | None = None

    def first_command(self, model: LearnedModel, chain: Chain, wanted: np.ndarray, weights: np.ndarray,
                      horizon: int | None = None) -> np.ndarray | None:
        """The first primitive of the command sequence whose rollout through the chain's forward
        models brings ``model.outcome`` closest to ``wanted``; None when even the best one is
        predicted to close less than ``CHAIN_GAIN`` of the squared gap (the models see no change
        of the outcome within the horizon: the inverse look-up and context planning take over).

        ``chain.refinements`` cross-entropy rounds refine the sequences as the
        single-model shooting's do, but always all of them: the rollouts are
        optimistic. ``horizon`` overrides ``chain.horizon`` (the longer look of a
        test before it gives up, see ``chain_fallback``).

        With ``chain.spread``, sequences score by their expected squared error, the outcome model's
        forward variance added: where the outcome's change is all-or-nothing (on the edge of the
        contexts where it happens at all), k-NN neighbours split between a full change and none,
        and their mean predicts a small change where the world makes the full one. The best
        sequence then acts only when its mean still sees a change and its expected error beats
        doing nothing (the squared gap): a change that is likely to overshoot is not made.
        """
        cfg = self.config
        horizon = cfg.chain.horizon if horizon is None else horizon
        dim = self.layout.by_name[chain.driver.structure.policy].space.dim
        sequences = self.draw_sequences(cfg.chain.samples, horizon, dim)
        kept = self._kept_plan(model.outcome, horizon)
        if kept is not None:
            sequences[0] = kept  # the last step's plan, moved on by one command, competes with the fresh draw
        mean_errors: list[np.ndarray] = []  # each batch's, in the order cross_entropy scores them

        def score(batch: np.ndarray) -> np.ndarray:
            errors = self.errors(model, chain, batch, wanted, weights)
            mean_errors.append(errors.mean_error)
            return errors.score

        sequences, scores = cross_entropy(sequences, score, cfg.chain.refinements,
                                          CHAIN_ELITE_SCALE * cfg.shooting.elites, self.rng)
        best = int(np.argmin(scores))
        gap = float(((wanted * weights) ** 2).sum())
        if cfg.chain.spread > 0.0:
            # the mean must still see a change, and the expected error beat doing nothing (the squared gap)
            mean_error = np.concatenate(mean_errors)[best]
            acts = mean_error <= CHAIN_GAIN * gap and scores[best] < gap
        else:
            acts = scores[best] <= CHAIN_GAIN * gap
        if not acts:
            return None
        if self.plans is not None and cfg.chain.warm_start:
            self.plans[model.outcome] = sequences[best]
        first: np.ndarray = np.clip(sequences[best, 0], 0.0, 1.0)
        return first

    def _kept_plan(self, outcome: str, horizon: int) -> np.ndarray | None:
        """The sequence the last step chose for ``outcome``, its first command dropped and its last held to
        ``horizon`` commands; None without ``chain.warm_start`` or such a step."""
        if not self.config.chain.warm_start or self.plans is None or outcome not in self.plans:
            return None
        rest = self.plans[outcome][1:]
        if len(rest) == 0:
            return None
        held = np.concatenate([rest, np.repeat(rest[-1:], max(horizon - len(rest), 0), axis=0)])
        return held[:horizon]

    def draw_sequences(self, n: int, horizon: int, dim: int) -> np.ndarray:
        """``n`` random sequences ``(n, horizon, dim)`` of 1 to ``SEGMENTS`` commands, each held from its cut on."""
        rng = self.rng
        segments = rng.integers(1, SEGMENTS + 1, n)
        commands = rng.uniform(0.0, 1.0, (n, SEGMENTS, dim))
        # SEGMENTS - 1 cuts per sequence, within the horizon (a horizon of 1 still has a range to draw from)
        cuts = np.sort(rng.integers(1, max(horizon, 2), (n, SEGMENTS - 1)), axis=1)
        t = np.arange(horizon)[None]
        passed = (t[:, None, :] >= cuts[:, :, None]).sum(axis=1)  # cuts passed by each step
        which = np.minimum(passed, segments[:, None] - 1)  # the command of each step
        held: np.ndarray = commands[np.arange(n)[:, None], which]
        return held

    def errors(self, model: LearnedModel, chain: Chain, sequences: np.ndarray, wanted: np.ndarray,
               weights: np.ndarray) -> ChainErrors:
        """Per sequence ``(m, horizon, dim)``: the smallest weighted squared error of a prefix's predicted
        change of ``model.outcome``, every model of the chain rolled out on the same commands, plus
        ``chain.spread`` times the outcome model's forward variance summed over the prefix (and over the
        outcome's dimensions, whatever their ``weights``: the interface gives one variance per row), plus a cost
        per command of the prefix (``chain.step_cost``: shorter sequences win ties); and the squared error of
        that prefix's mean prediction alone."""
        driver, movers, layout = chain.driver, chain.movers, self.layout
        m, horizon = sequences.shape[:2]
        cfg = self.config
        step_cost = (STEP_COST if cfg.chain.step_cost is None
                     else cfg.chain.step_cost * float(((wanted * weights) ** 2).sum()))
        obs = np.repeat(self.obs_unit[None], m, axis=0)  # each rollout's world, as the models see it
        total = np.zeros((m, len(wanted)))
        unsure = np.zeros(m)  # the outcome model's summed forward variance (chain.spread)
        best, best_mean = np.full(m, np.inf), np.full(m, np.inf)
        for h in range(horizon):
            drive = driver.inverse.forward(sequences[:, h], driver.context_now(layout, obs))
            acting, context = acting_policy(model, drive), model.context_now(layout, obs)
            if cfg.chain.spread > 0.0:
                step, variance = model.inverse.forward_spread(acting, context)
                unsure = unsure + variance
            else:
                step = model.inverse.forward(acting, context)
            moved = [mover.inverse.forward(acting_policy(mover, drive), mover.context_now(layout, obs))
                     for mover in movers]
            total = total + step
            mean_error = (((total - wanted) * weights) ** 2).sum(axis=1)
            score = mean_error + cfg.chain.spread * unsure + step_cost * h
            better = score < best
            best, best_mean = np.where(better, score, best), np.where(better, mean_error, best_mean)
            move_observations(obs, driver.outcome, drive, layout)
            move_observations(obs, model.outcome, step, layout)
            for mover, change in zip(movers, moved):
                move_observations(obs, mover.outcome, change, layout)
        return ChainErrors(best, best_mean)
