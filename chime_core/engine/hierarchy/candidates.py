"""A candidate change of H and how it is scored from D alone.

Two judges (see :meth:`Evaluator.skill`): the *gain* over the context-only
baseline decides whether a policy controls an outcome (creation, swaps); the
*skill* of policy and contexts together decides what a model looks at
(context changes). A candidate is accepted when its gain reaches the floor
(β, or what chance reaches on that many examples) on enough rows and events.

Candidates compared inside one decision share their random numbers
(:meth:`Evaluator.decision`), so that their difference is not drowned in
subsampling noise.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from chime_core.engine.config import HierarchyConfig
from chime_core.engine.dataset import Dataset
from chime_core.engine.hierarchy.subsample import enriched_subsample
from chime_core.engine.model import ModelStructure, model_arrays, model_rows
from chime_core.interfaces import CompetenceMeasure

__all__ = ["RARE_CHANGE_SHARE", "SLACK", "Candidate", "Evaluation", "Evaluator", "back_to_source_needs",
           "deeper_margin"]

MIN_ROWS = 10  # examples below which a structure is not scored at all (its gain is UNSCORED)
UNSCORED = -1.0  # the gain of a structure with too few examples: below every floor
RARE_CHANGE_SHARE = 0.5  # an outcome changing on fewer than this share of rows has its change rows enriched
SEED_BOUND = 2**63  # a decision's seed is drawn from [0, SEED_BOUND)
DEEPER_MARGIN_SHARE = 0.1  # share of the gain a policy further from the primitives must add, when above ε
SLACK = 0.5  # share of ε a simpler or leaner model may lose and still be taken (the hysteresis band)
# The parts of creation's test (:meth:`Evaluator.failed_test`).
ROWS = "too few rows"  # the policy was used on fewer rows than statistics.min_samples
EVENTS = "too few events"  # the scored rows hold fewer changes of the outcome than statistics.min_events
FLOOR = "gain below floor"  # the gain does not reach β, or what chance reaches on that many rows


@dataclass(frozen=True)
class Candidate:
    """A structure proposed for an outcome, with the score that ranks it and what adopting it is."""

    structure: ModelStructure
    score: float  # the gain (create, swap_policy, predict_change) or the skill (context changes)
    action: str  # one of the actions of :mod:`.events`
    rows: int = 0  # the examples the score was measured on (a creation's floor depends on them)


class Evaluation(NamedTuple):
    """What :meth:`Evaluator.evaluate` measured of a structure."""

    gain: float  # the gain over the context-only baseline, or the skill (``baseline=False``)
    rows: int  # the examples it was measured on
    events: int  # of those, the rows where the outcome changed


def deeper_margin(base: float, epsilon: float) -> float:
    """What a policy further from the primitives must add: ε, or a share of the gain when larger.

    A proxy (an observable that restates a space closer to the primitives) explains an outcome
    about as well as the true parent; noise alone must not promote it."""
    return max(epsilon, DEEPER_MARGIN_SHARE * abs(base))


def back_to_source_needs(base: float, epsilon: float) -> float:
    """The gain the space a policy restates must reach for the model to go back to it, ``base`` being the
    restating policy's gain: that gain less the margin a deeper policy must add (:func:`deeper_margin`).

    A restatement carries nothing its source does not, so the source explains the outcome about as
    well; a "restatement" that beats its source by more than a deeper policy must is no restatement
    (e.g. a feature at rest on most rows where the outcome moved fits any space on those rows, yet the
    outcome follows it), and keeps its place."""
    return base - deeper_margin(base, epsilon)


class Evaluator:
    """Scores structures on D with the competence measure; owns the random numbers of every decision."""

    def __init__(self, config: HierarchyConfig, competence: CompetenceMeasure, rng: np.random.Generator) -> None:
        self.config = config
        self.competence = competence
        self.rng = rng
        self.decision_seed: int | None = None  # set while candidates of one decision are compared

    @contextmanager
    def decision(self) -> Iterator[None]:
        """Candidates compared inside share one seed (common random numbers, see :meth:`evaluate`)."""
        self.decision_seed = int(self.rng.integers(SEED_BOUND))
        try:
            yield
        finally:
            self.decision_seed = None

    def evaluate(
        self,
        structure: ModelStructure,
        dataset: Dataset,
        permute: int | None = None,
        permute_policy: bool = False,
        trial: int = 0,
        baseline: bool = True,
    ) -> Evaluation:
        """(gain, rows used, rows where the outcome changed) of a structure, from D alone.

        ``permute`` shuffles context feature number ``permute``, ``permute_policy``
        the policy column: the nulls that tell a real gain from a lucky one.
        ``baseline=False`` scores the skill of policy and contexts together,
        with no context-only baseline: see :meth:`skill`.
        """
        rows = model_rows(structure, dataset)
        if len(rows) < MIN_ROWS:
            return Evaluation(UNSCORED, len(rows), 0)
        # Common random numbers: candidates compared in one decision see the same
        # subsample, so their difference is not drowned in subsampling noise.
        rng = self.rng if self.decision_seed is None else np.random.default_rng(self.decision_seed)
        shuffle_rng = rng if trial == 0 else np.random.default_rng([self.decision_seed or 0, trial])
        moved = dataset.changed(structure.outcome, rows)
        rare = [moved] if moved.mean() < RARE_CHANGE_SHARE else []
        rows = enriched_subsample(rows, rare, self.config.statistics.evaluation_samples, rng)
        policies, outcomes, contexts = model_arrays(structure, dataset, rows)
        # changes, also for an absolute model (whose outcomes are values: a value held for ten rows is one event)
        n_events = int(dataset.changed(structure.outcome, rows).sum())
        if permute is not None:
            ref = structure.contexts[permute]
            start = sum(c.width(dataset.layout) for c in structure.contexts[:permute])
            stop = start + ref.width(dataset.layout)
            contexts = contexts.copy()
            contexts[:, start:stop] = contexts[shuffle_rng.permutation(len(rows)), start:stop]
        if permute_policy:
            policies = policies[shuffle_rng.permutation(len(rows))]
        judge = self.competence.data_competence if baseline else self.competence.data_skill
        return Evaluation(float(judge(outcomes, policies, contexts, rng)), len(rows), n_events)

    def skill(self, structure: ModelStructure, dataset: Dataset, permute: int | None = None) -> float:
        """How well policy and contexts together predict the outcome: the judge of a model's contexts.

        The gain over the context-only baseline asks whether the *policy*
        matters, and so judges creation and policy swaps. Between contexts it
        favours the wrong one: the context that tells most about the outcome
        also predicts most of it alone, and that baseline is subtracted
        (docs/decisions/0010).
        """
        return self.evaluate(structure, dataset, permute=permute, baseline=False)[0]

    def floor(self, n_rows: int) -> float:
        """The gain a candidate on ``n_rows`` examples must reach: β, or what chance reaches."""
        return max(self.config.beta, self.config.statistics.chance_scale / np.sqrt(max(n_rows, 1)))

    def accepts(self, gain: float, n_rows: int, n_events: int) -> bool:
        """Does a gain pass creation's test: the floor, on enough events and examples?"""
        return self.failed_test(gain, n_rows, n_events) is None

    def failed_test(self, gain: float, n_rows: int, n_events: int) -> str | None:
        """The part of creation's test a gain fails first (``ROWS``, ``EVENTS`` or ``FLOOR``), or None."""
        statistics = self.config.statistics
        if n_rows < statistics.min_samples:
            return ROWS
        if n_events < statistics.min_events:
            return EVENTS
        return FLOOR if gain < self.floor(n_rows) else None
