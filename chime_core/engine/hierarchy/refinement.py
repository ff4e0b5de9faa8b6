"""Step 2 of Algorithm 1: refine one existing model per update.

The order of questions: a proxy goes back to the space it restates first; an
edge between two observables that explain each other is turned the way their
common policy says (:mod:`.orientation`); a
model that no longer passes creation's test looks for another policy (heard
from every space) before changing its contexts; otherwise its form and
contexts are settled first (:mod:`.contexts`) and a swap (trusting the
creation screen) is looked for only when no context change is. A refinement
that changes nothing settles the model (:mod:`.schedule`; docs/decisions/0018).
"""

from __future__ import annotations

from chime_core.engine.config import HierarchyConfig
from chime_core.engine.dataset import Dataset
from chime_core.engine.hierarchy.adoption import BuildModel, adopt
from chime_core.engine.hierarchy.candidates import Candidate, Evaluator, back_to_source_needs
from chime_core.engine.hierarchy.contexts import ContextRefinement
from chime_core.engine.hierarchy.events import PREDICT_CHANGE, SWAP_POLICY, HierarchyEvent
from chime_core.engine.hierarchy.orientation import Orientation
from chime_core.engine.hierarchy.policy_swap import PolicySwap
from chime_core.engine.hierarchy.proxies import ProxyJudge
from chime_core.engine.hierarchy.schedule import ChangeCounter, RefinementSchedule
from chime_core.engine.hierarchy.structure import Hierarchy
from chime_core.engine.model import LearnedModel, ModelStructure

__all__ = ["Refinement"]


class Refinement:
    """Refines the model the schedule picks: its policy, form or contexts."""

    def __init__(self, config: HierarchyConfig, evaluator: Evaluator, proxies: ProxyJudge,
                 contexts: ContextRefinement, swaps: PolicySwap, schedule: RefinementSchedule,
                 counter: ChangeCounter, orientation: Orientation) -> None:
        self.config = config
        self.evaluator = evaluator
        self.proxies = proxies
        self.contexts = contexts
        self.swaps = swaps
        self.schedule = schedule
        self.counter = counter
        self.orientation = orientation

    def refine_next(self, iteration: int, dataset: Dataset, hierarchy: Hierarchy,
                    build: BuildModel) -> list[HierarchyEvent]:
        """Refine the model the schedule picks, if any, in one decision."""
        outcome = self.schedule.next_model(dataset, hierarchy)
        if outcome is None:
            return []
        with self.evaluator.decision():
            return self.refine_model(iteration, dataset, hierarchy, build, outcome, hierarchy.models[outcome])

    def _back_to_source(self, current: ModelStructure, base: float, dataset: Dataset,
                        hierarchy: Hierarchy) -> Candidate | None:
        """``current`` (whose gain is ``base``) acting through the space its policy restates, if that passes
        creation's test and explains the outcome about as well (:func:`.candidates.back_to_source_needs`)."""
        source = self.proxies.proxy_source(current, dataset, hierarchy)
        if source is not None and hierarchy.acyclic_with(source):
            gain, rows_s, events_s = self.evaluator.evaluate(source, dataset)
            if self.evaluator.accepts(gain, rows_s, events_s) and gain >= back_to_source_needs(base,
                                                                                                self.config.epsilon):
                return Candidate(source, gain, SWAP_POLICY)
        return None

    def refine_model(self, iteration: int, dataset: Dataset, hierarchy: Hierarchy, build: BuildModel,
                     outcome: str, model: LearnedModel) -> list[HierarchyEvent]:
        """Refine ``outcome``'s ``model`` once (inside a decision); the change made, if any."""
        current = model.structure
        base, n_rows, n_events = self.evaluator.evaluate(current, dataset)
        controllable = self.config.policies == "controllable"
        source = self._back_to_source(current, base, dataset, hierarchy) if controllable else None
        if source is not None:  # a proxy goes back to the space it restates first
            return [adopt(hierarchy, build, self.schedule, iteration, source, current.label, base, n_rows)]
        reversal = self.orientation.reversal(current, base, dataset, hierarchy) if controllable else None
        if reversal is not None:  # an edge between two observables that explain each other points the other way
            upstream = hierarchy.models[current.policy].structure
            return [adopt(hierarchy, build, self.schedule, iteration, reversal.downstream, current.label, base,
                          n_rows),
                    adopt(hierarchy, build, self.schedule, iteration, reversal.upstream, upstream.label,
                          reversal.gains[1], reversal.upstream.rows)]
        # A model that no longer passes creation's test has a policy problem before a context one:
        # it looks for another policy first, so changes of context cannot keep pre-empting the swap.
        dead = controllable and not self.evaluator.accepts(base, n_rows, n_events)
        best = self.swaps.best_swap(current, base, dataset, hierarchy, trust_screen=False) if dead else None
        own_skill = None
        if best is None:
            best, own_skill = self.contexts.best_change(current, base, dataset, hierarchy)
        if best is None and controllable and not dead:
            best = self.swaps.best_swap(current, base, dataset, hierarchy, trust_screen=True)
        hierarchy.gains[outcome] = base
        if best is None:
            self.schedule.settled(outcome, len(dataset), self.counter.changes_of(outcome, dataset))
            return []
        if best.action in (SWAP_POLICY, PREDICT_CHANGE):
            return [adopt(hierarchy, build, self.schedule, iteration, best, current.label, base, n_rows)]
        # A context change is logged with the skills that decided it; H keeps the new model's gain.
        event = adopt(hierarchy, build, self.schedule, iteration, best, current.label, own_skill, n_rows)
        hierarchy.gains[outcome] = self.evaluator.evaluate(best.structure, dataset).gain
        return [event]
