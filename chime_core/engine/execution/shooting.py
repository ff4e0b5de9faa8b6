"""Shooting MPC through one model's forward model: the primitive command to send now.

Sequences of ``shooting.horizon`` commands are rolled out through the
model's forward predictions, the context dimensions that are the model's own
outcome moving with them; a sequence scores by how close its best prefix gets
to the wanted change. A horizon above one is what lets a model whose command's
effect depends on its own outcome's value first move that value, when the
change it is asked for is out of one command's reach from where it is (e.g. in
the room of the paper, the robot turns before it drives sideways). The random
draw holds one command, or switches once to a second one held to the end;
``shooting.refinements`` cross-entropy rounds then resample around the best
sequences (docs/decisions/0021). Inverse look-ups alone navigate poorly:
the inverse model's guess only seeds the draw.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from chime_core.engine.config import PursuitConfig
from chime_core.engine.layout import SpaceLayout
from chime_core.engine.model import LearnedModel

__all__ = ["CLOSE_SHARE", "GUESS_NOISE", "SPREAD_FLOOR", "STEP_COST", "OwnContext", "Shooter", "candidates",
           "cross_entropy", "own_context"]

#: Share of ``tolerance`` within which a predicted change is as good as exact: the inverse guess is
#: sent without a search, and the cross-entropy rounds stop.
CLOSE_SHARE = 0.25
#: Floor of the per-dimension spread a cross-entropy round draws with: keeps a round from collapsing
#: on one sequence.
SPREAD_FLOOR = 0.02
#: Cost (squared normalised error) of each command of a sequence after the first: of two prefixes
#: that get as close, the shorter wins.
STEP_COST = 1e-4
#: Standard deviation (normalised) of the candidate first commands drawn around the inverse guess.
GUESS_NOISE = 0.1

#: How much each sequence of a batch ``(m, horizon, dim)`` misses by (smaller is better).
SequenceErrors = Callable[[np.ndarray], np.ndarray]
#: Per first command (a batch of a space's predicted changes): how much it disturbs what is guarded.
Disturbance = Callable[[LearnedModel, np.ndarray], np.ndarray | float]


@dataclass(frozen=True)
class OwnContext:
    """The context columns of a model that hold its outcome's own value: what a rollout moves along."""

    columns: np.ndarray  # indices into the model's context vector
    dims: np.ndarray  # the outcome dimension each column holds
    periodic: np.ndarray  # whether that dimension wraps


def own_context(model: LearnedModel, layout: SpaceLayout) -> OwnContext:
    """The context columns of ``model`` that are its outcome's own value (all or some of its dimensions)."""
    cols: list[int] = []  # context columns holding the outcome's own value
    dims: list[int] = []  # the outcome dimension each of those columns holds
    col = 0
    for ref in model.structure.contexts:
        width = ref.width(layout)
        if ref.space == model.outcome:
            own = range(width) if ref.dims is None else ref.dims
            cols.extend(col + j for j in range(width))
            dims.extend(own)
        col += width
    periodic = np.asarray(layout.by_name[model.outcome].space.periodic, dtype=bool)
    dims_arr = np.asarray(dims, dtype=int)
    return OwnContext(np.asarray(cols, dtype=int), dims_arr, periodic[dims_arr])


def candidates(guess: np.ndarray, n: int, rng: np.random.Generator) -> np.ndarray:
    """First commands to score: the inverse guess, ``n // 2`` around it, the rest uniform."""
    dim = len(guess)
    return np.concatenate([
        guess[None],
        np.clip(guess + rng.normal(0.0, GUESS_NOISE, (n // 2, dim)), 0.0, 1.0),
        rng.uniform(0.0, 1.0, (n - n // 2, dim)),
    ])


def cross_entropy(sequences: np.ndarray, errors: SequenceErrors, rounds: int, elites: int,
                  rng: np.random.Generator, good_enough: float = -np.inf) -> tuple[np.ndarray, np.ndarray]:
    """Sequences ``(m, horizon, dim)`` and their ``errors``, with ``rounds`` cross-entropy rounds
    added: each draws ``m`` more around the ``elites`` best so far, until one is ``good_enough``."""
    scores = errors(sequences)
    m = len(sequences)
    for _ in range(rounds):
        if scores.min() <= good_enough:
            break
        elite = sequences[np.argsort(scores)[:elites]]
        spread = elite.std(axis=0) + SPREAD_FLOOR
        fresh = np.clip(elite.mean(axis=0) + spread * rng.normal(size=(m, *sequences.shape[1:])), 0.0, 1.0)
        sequences = np.concatenate([sequences, fresh])
        scores = np.concatenate([scores, errors(fresh)])
    return sequences, scores


@dataclass(frozen=True)
class Shooter:
    """Chooses a model's primitive command by shooting through its forward model.

    ``disturbance`` is the executor's guard (``guards``): added to a sequence's
    error for how far its first command would move a guarded outcome away.
    """

    layout: SpaceLayout
    config: PursuitConfig
    rng: np.random.Generator
    disturbance: Disturbance

    def command(self, model: LearnedModel, wanted: np.ndarray, query: np.ndarray, context: np.ndarray,
                weights: np.ndarray) -> np.ndarray:
        """The first command of the best sequence for change ``wanted`` (``query``: what the inverse model is
        asked for it), or the inverse guess when that already gets there; uniform when there is no guess."""
        dim = self.layout.by_name[model.structure.policy].space.dim
        cfg = self.config
        try:
            guess = model.inverse.predict(query, context).policy
        except ValueError:
            return self.rng.uniform(0.0, 1.0, dim)
        if model.structure.absolute:
            return self.absolute_command(model, query, context, weights, guess)
        unit_guess: np.ndarray = np.clip(guess, 0.0, 1.0)
        if cfg.shooting.samples == 0:
            return unit_guess
        predicted = model.inverse.forward(unit_guess[None], context[None])[0]
        close = np.sqrt((((predicted - wanted) * weights) ** 2).sum()) <= CLOSE_SHARE * cfg.tolerance
        if close and not np.any(self.disturbance(model, predicted[None])):
            return unit_guess  # the inverse guess already gets there, disturbing no guarded outcome: no search
        sequence, _ = self.best_sequence(model, wanted, context, weights, unit_guess)
        first: np.ndarray = np.clip(sequence[0], 0.0, 1.0)
        return first

    def best_sequence(self, model: LearnedModel, wanted: np.ndarray, context: np.ndarray, weights: np.ndarray,
                      guess: np.ndarray) -> tuple[np.ndarray, float]:
        """The command sequence ``(horizon, dim)`` whose rollout gets closest to ``wanted``, and its error."""
        cfg = self.config
        n, horizon, dim = cfg.shooting.samples, cfg.shooting.horizon, len(guess)
        first = candidates(guess, n, self.rng)
        m = len(first)
        sequences = np.repeat(first[:, None, :], horizon, axis=1)
        switch = np.arange(m) % 2 == 1  # half switch to a second command after the first
        sequences[switch, 1:] = self.rng.uniform(0.0, 1.0, (int(switch.sum()), 1, dim))
        own = own_context(model, self.layout)
        sequences, scores = cross_entropy(
            sequences, lambda batch: self.rollout_errors(model, batch, context, wanted, weights, own),
            cfg.shooting.refinements, cfg.shooting.elites, self.rng, good_enough=(CLOSE_SHARE * cfg.tolerance) ** 2)
        best = int(np.argmin(scores))
        return sequences[best], float(scores[best])

    def rollout_errors(self, model: LearnedModel, sequences: np.ndarray, context: np.ndarray, wanted: np.ndarray,
                       weights: np.ndarray, own: OwnContext) -> np.ndarray:
        """Per sequence ``(m, horizon, dim)``: the smallest weighted error of a prefix's summed change, plus
        ``STEP_COST`` per command after the first and what its first command disturbs."""
        cols, dims, periodic = own.columns, own.dims, own.periodic
        m, horizon = sequences.shape[:2]
        total = np.zeros((m, len(wanted)))
        ctx = np.repeat(context[None], m, axis=0)
        best = np.full(m, np.inf)
        for h in range(horizon):
            step = model.inverse.forward(sequences[:, h], ctx)
            total = total + step
            err = (((total - wanted) * weights) ** 2).sum(axis=1) + STEP_COST * h
            best = np.minimum(best, err)
            if h == 0:
                disturbance = self.disturbance(model, step)
            if h + 1 < horizon and len(cols):
                moved = context[cols] + total[:, dims]
                ctx = ctx.copy()
                ctx[:, cols] = np.where(periodic, np.mod(moved, 1.0), np.clip(moved, 0.0, 1.0))
        errors: np.ndarray = best + disturbance
        return errors

    def absolute_command(self, model: LearnedModel, target: np.ndarray, context: np.ndarray, weights: np.ndarray,
                         guess: np.ndarray) -> np.ndarray:
        """One command scored by where the forward model says the outcome ends (any value is one command away),
        or, with ``shooting.keep_close_guess``, the inverse guess when that already gets there, as in
        :meth:`command`.

        Without that exit the guess is one candidate among many: where it is an example that ended at the
        target, a candidate whose prediction happens to fall as near is sent in its place, and lands
        wherever the world takes it. Practice searches anyway: sent again, the guess adds a copy of its
        example.
        """
        unit_guess: np.ndarray = np.clip(guess, 0.0, 1.0)
        if self.config.shooting.samples == 0:
            return unit_guess
        if self.config.shooting.keep_close_guess:
            predicted = model.inverse.forward(unit_guess[None], context[None])
            if self._error(model, predicted, target, weights)[0] <= (CLOSE_SHARE * self.config.tolerance) ** 2:
                return unit_guess
        first = candidates(unit_guess, self.config.shooting.samples, self.rng)
        predicted = model.inverse.forward(first, np.repeat(context[None], len(first), axis=0))
        err = self._error(model, predicted, target, weights)
        best: np.ndarray = first[int(np.argmin(err))]
        return best

    def _error(self, model: LearnedModel, predicted: np.ndarray, target: np.ndarray,
               weights: np.ndarray) -> np.ndarray:
        """Per row of ``predicted`` (values of ``model``'s outcome): the weighted squared distance to ``target``."""
        error: np.ndarray = ((self.layout.wrap(predicted - target, model.outcome) * weights) ** 2).sum(axis=1)
        return error
