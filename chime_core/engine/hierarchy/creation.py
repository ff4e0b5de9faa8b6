"""Step 1 of Algorithm 1: a model for each uncovered observable that some policy controls.

An observable is a candidate outcome once it has changed; the screen
(:mod:`.screen`) picks the policy spaces worth evaluating for it; each
passing space is evaluated in every form (:func:`.variants.creation_candidates`),
and those whose gain passes creation's test are compared
(:class:`.choice.CreationChoice`). The winner must also beat the same
structure with its policy shuffled, the best of ``NULL_TRIALS`` shuffles:
on few rows a k-NN gain can be luck (docs/decisions/0012).
"""

from __future__ import annotations

import numpy as np

from chime_core.engine.config import HierarchyConfig
from chime_core.engine.dataset import CHANGE_THRESHOLD, Dataset
from chime_core.engine.hierarchy.adoption import BuildModel, adopt
from chime_core.engine.hierarchy.candidates import Candidate, Evaluator
from chime_core.engine.hierarchy.choice import CreationChoice
from chime_core.engine.hierarchy.events import CREATE, HierarchyEvent
from chime_core.engine.hierarchy.proxies import ProxyJudge
from chime_core.engine.hierarchy.schedule import CreationSchedule, RefinementSchedule
from chime_core.engine.hierarchy.screen import ScreenCache
from chime_core.engine.hierarchy.structure import Hierarchy
from chime_core.engine.hierarchy.variants import controllable, creation_candidates

__all__ = ["NULL_TRIALS", "Creation"]

NULL_TRIALS = 5  # shuffles of the policy a new model's gain must beat, every one


class Creation:
    """Creates the models of the outcomes that have none yet."""

    def __init__(self, config: HierarchyConfig, evaluator: Evaluator, screen: ScreenCache, proxies: ProxyJudge,
                 choice: CreationChoice, retries: CreationSchedule, schedule: RefinementSchedule) -> None:
        self.config = config
        self.evaluator = evaluator
        self.screen = screen
        self.proxies = proxies
        self.choice = choice
        self.retries = retries
        self.schedule = schedule
        self._moved: np.ndarray | None = None  # per observable column: has it ever changed?
        self._moved_upto = 0  # rows of D already scanned for it

    def live_outcomes(self, dataset: Dataset, hierarchy: Hierarchy) -> list[str]:
        """Uncovered, non-constant observables that have changed at least once."""
        # Incremental: only the rows stored since the last call are scanned.
        fresh = dataset.column("delta_unit")[self._moved_upto :]
        self._moved_upto = len(dataset)
        moved_now = np.any(np.abs(fresh) > CHANGE_THRESHOLD, axis=0)
        self._moved = moved_now if self._moved is None else self._moved | moved_now
        return [
            slot.space.name
            for slot in dataset.layout.observables
            if slot.space.name not in hierarchy and not slot.space.is_constant and self._moved[slot.columns].any()
        ]

    def _screened_policies(self, dataset: Dataset, hierarchy: Hierarchy, outcomes: list[str]) -> dict[str, list[str]]:
        """Per outcome, the controllable spaces whose screen score passes the threshold."""
        passing: dict[str, list[str]] = {}
        for feature in controllable(self.config.policies, dataset, hierarchy):
            for outcome, score in self.screen.pairs(dataset, outcomes, feature).items():
                if score > self.config.statistics.screen_threshold:
                    passing.setdefault(outcome, []).append(feature)
        return passing

    def create(self, iteration: int, dataset: Dataset, hierarchy: Hierarchy, build: BuildModel) -> list[HierarchyEvent]:
        """Create the model of each live outcome whose creation is due and finds a winner; log them."""
        outcomes = self.live_outcomes(dataset, hierarchy)
        if not outcomes:
            return []
        events = []
        for outcome, features in sorted(self._screened_policies(dataset, hierarchy, outcomes).items()):
            if not self.retries.due(outcome, dataset):
                continue
            with self.evaluator.decision():
                best = self.best(outcome, features, dataset, hierarchy)
            if best is None:
                self.retries.failed(outcome, dataset)
            else:
                events.append(adopt(hierarchy, build, self.schedule, iteration, best, None, None, best.rows))
        return events

    def _accepted(self, outcome: str, features: list[str], dataset: Dataset, hierarchy: Hierarchy) -> list[Candidate]:
        """Every form of every screened policy space whose gain passes creation's test."""
        scored = []
        for feature in features:
            for structure in creation_candidates(outcome, feature, dataset):
                if not hierarchy.acyclic_with(structure):
                    break
                gain, n_rows, n_events = self.evaluator.evaluate(structure, dataset)
                if self.evaluator.accepts(gain, n_rows, n_events):
                    scored.append(Candidate(structure, gain, CREATE, n_rows))
        return scored

    def best(self, outcome: str, features: list[str], dataset: Dataset, hierarchy: Hierarchy) -> Candidate | None:
        """The model to create for ``outcome`` from the screened policy spaces ``features``, or None."""
        scored = self._accepted(outcome, features, dataset, hierarchy)
        if scored:
            scored = self.choice.with_best_context(scored, dataset, hierarchy)
        best = self.choice.without_proxies(self.choice.parsimonious(scored, dataset, hierarchy), scored, dataset,
                                           hierarchy)
        if best is not None:
            found = self.choice.direct_instead(best, features, dataset, hierarchy)
            best = found if found is not None else best
        source = None if best is None else self.proxies.proxy_source(best.structure, dataset, hierarchy)
        if source is not None and hierarchy.acyclic_with(source):
            gain, n_rows, n_events = self.evaluator.evaluate(source, dataset)
            if self.evaluator.accepts(gain, n_rows, n_events):
                best = Candidate(source, gain, CREATE, n_rows)  # the space it restates, even if a little worse
        if best is not None and not self._beats_shuffled_policy(best, dataset):
            best = None
        return best

    def _beats_shuffled_policy(self, best: Candidate, dataset: Dataset) -> bool:
        """Does ``best``'s gain beat, by its floor, the best of ``NULL_TRIALS`` with its policy shuffled?"""
        null = max(self.evaluator.evaluate(best.structure, dataset, permute_policy=True, trial=t).gain
                   for t in range(NULL_TRIALS))
        return not best.score - max(null, 0.0) < self.evaluator.floor(best.rows)
