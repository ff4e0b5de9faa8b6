"""The hierarchy update (the paper's Algorithm 1), as the learner calls it.

Every ``every`` iterations the updater creates a model for each uncovered
observable that some policy controls (:mod:`.creation`), then refines one
existing model (:mod:`.refinement`, :mod:`.schedule`). This facade composes
the parts, which share the evaluator (and so one random generator), the
verdict memo and the change counts; it keeps no state of its own.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager

import numpy as np

from chime_core.engine.config import HierarchyConfig
from chime_core.engine.dataset import Dataset
from chime_core.engine.hierarchy.adoption import BuildModel
from chime_core.engine.hierarchy.candidates import Evaluation, Evaluator
from chime_core.engine.hierarchy.choice import CreationChoice
from chime_core.engine.hierarchy.contexts import ContextRefinement
from chime_core.engine.hierarchy.creation import Creation
from chime_core.engine.hierarchy.dataset_memo import DatasetMemo
from chime_core.engine.hierarchy.events import HierarchyEvent
from chime_core.engine.hierarchy.orientation import Orientation
from chime_core.engine.hierarchy.policy_swap import PolicySwap
from chime_core.engine.hierarchy.proxies import ProxyJudge
from chime_core.engine.hierarchy.refinement import Refinement
from chime_core.engine.hierarchy.schedule import ChangeCounter, CreationSchedule, RefinementSchedule
from chime_core.engine.hierarchy.screen import ScreenCache
from chime_core.engine.hierarchy.structure import Hierarchy
from chime_core.engine.model import LearnedModel, ModelStructure
from chime_core.interfaces import CompetenceMeasure

__all__ = ["MIN_ROWS", "HierarchyUpdater"]

MIN_ROWS = 20  # rows of D below which an update changes nothing


class HierarchyUpdater:
    """Runs Algorithm 1 on the dataset; its parts own the caches that keep it cheap."""

    def __init__(self, config: HierarchyConfig, competence: CompetenceMeasure, rng: np.random.Generator) -> None:
        self.config = config
        self.evaluator = Evaluator(config, competence, rng)
        self.memo = DatasetMemo()
        self.proxies = ProxyJudge(config, self.memo)
        self.screen = ScreenCache(config, rng)
        self.counter = ChangeCounter()
        self.schedule = RefinementSchedule(self.counter)
        self.retries = CreationSchedule(config, self.counter)
        self.choice = CreationChoice(config, self.evaluator, self.proxies, self.memo)
        self.creation = Creation(config, self.evaluator, self.screen, self.proxies, self.choice, self.retries,
                                 self.schedule)
        self.contexts = ContextRefinement(config, self.evaluator, self.memo)
        self.swaps = PolicySwap(config, self.evaluator, self.screen, self.proxies)
        self.orientation = Orientation(config, self.evaluator)
        self.refinement = Refinement(config, self.evaluator, self.proxies, self.contexts, self.swaps, self.schedule,
                                     self.counter, self.orientation)

    def update(self, iteration: int, dataset: Dataset, hierarchy: Hierarchy,
               build: BuildModel) -> list[HierarchyEvent]:
        """One hierarchy update: creations, then the refinement of one model; the changes made."""
        if len(dataset) < MIN_ROWS:
            return []
        events = self.creation.create(iteration, dataset, hierarchy, build)
        if hierarchy.models:
            events += self.refinement.refine_next(iteration, dataset, hierarchy, build)
        return events

    def stateful_observables(self, dataset: Dataset) -> list[str]:
        """Observables that carry state: the candidate contexts (see :class:`.DatasetMemo`)."""
        return self.memo.stateful_observables(dataset)

    @contextmanager
    def decision(self) -> Iterator[None]:
        """Candidates evaluated inside share one seed (common random numbers)."""
        with self.evaluator.decision():
            yield

    def evaluate(self, structure: ModelStructure, dataset: Dataset, permute: int | None = None,
                 permute_policy: bool = False, trial: int = 0, baseline: bool = True) -> Evaluation:
        """(gain, rows used, rows where the outcome changed) of a structure: :meth:`.Evaluator.evaluate`."""
        return self.evaluator.evaluate(structure, dataset, permute=permute, permute_policy=permute_policy,
                                       trial=trial, baseline=baseline)

    def skill(self, structure: ModelStructure, dataset: Dataset, permute: int | None = None) -> float:
        """The skill of policy and contexts together: :meth:`.Evaluator.skill`."""
        return self.evaluator.skill(structure, dataset, permute=permute)

    def floor(self, n_rows: int) -> float:
        """The gain a candidate on ``n_rows`` examples must reach."""
        return self.evaluator.floor(n_rows)

    def accepts(self, gain: float, n_rows: int, n_events: int) -> bool:
        """Does a gain pass creation's test?"""
        return self.evaluator.accepts(gain, n_rows, n_events)

    def refine_model(self, iteration: int, dataset: Dataset, hierarchy: Hierarchy, build: BuildModel,
                     outcome: str, model: LearnedModel) -> list[HierarchyEvent]:
        """Refine ``outcome``'s ``model`` once, inside a :meth:`decision`: :meth:`.Refinement.refine_model`."""
        return self.refinement.refine_model(iteration, dataset, hierarchy, build, outcome, model)
