"""Step 2 of Algorithm 1 for what a model looks at: its form and its contexts.

In order, the first that applies: an absolute model predicts the change
instead when that gains ε; some dimensions of a context space widen to the
whole space when it does about as well; a context feature is added that
improves the model's skill by more than ε, or else one replaces a context by
more than ε — either must also beat the null of the new feature shuffled, so
that picking the best of many options does not pick noise; or a context whose
loss costs less than ε/2 is removed (the hysteresis band that stops flapping).
Contexts are judged by the skill of the whole model, the form by the gain
(docs/decisions/0010, 0014, 0015).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from chime_core.engine.config import HierarchyConfig
from chime_core.engine.dataset import Dataset
from chime_core.engine.hierarchy.candidates import SLACK, Candidate, Evaluator
from chime_core.engine.hierarchy.dataset_memo import DatasetMemo
from chime_core.engine.hierarchy.events import ADD_CONTEXT, PREDICT_CHANGE, REMOVE_CONTEXT, REPLACE_CONTEXT
from chime_core.engine.hierarchy.structure import Hierarchy
from chime_core.engine.hierarchy.variants import context_candidates
from chime_core.engine.model import ContextRef, ModelStructure

__all__ = ["WHOLE_SPACES_SPLIT", "ContextRefinement"]

WHOLE_SPACES_SPLIT = 2  # the whole spaces that helped most whose single dimensions are tried too


class ContextRefinement:
    """Finds the best change of a model's form or contexts."""

    def __init__(self, config: HierarchyConfig, evaluator: Evaluator, memo: DatasetMemo) -> None:
        self.config = config
        self.evaluator = evaluator
        self.memo = memo

    def best_change(self, current: ModelStructure, base: float, dataset: Dataset,
                    hierarchy: Hierarchy) -> tuple[Candidate | None, float | None]:
        """The best change of the model's form or contexts, and the model's own skill (None when
        the form changes: that is judged by the gain ``base``)."""
        best = self.as_change(current, base, dataset)
        if best is not None:
            return best, None
        own_skill = self.evaluator.skill(current, dataset)
        best = self.widened(current, own_skill, dataset)
        if best is None and len(current.contexts) < self.config.max_context_spaces + 1:
            best = self._added_or_replaced(current, own_skill, dataset, hierarchy)
        if best is None:
            best = self.removed(current, own_skill, dataset)
        return best, own_skill

    def as_change(self, current: ModelStructure, base: float, dataset: Dataset) -> Candidate | None:
        """An absolute model gives way to the same model predicting the change, when that gains ε.

        Creation may pick the value after the iteration (as for a primitive
        that sets it) on a few hundred rows, before the context that makes the
        change predictable is found; no change of context could undo that
        choice (docs/decisions/0014).
        """
        if not current.absolute:
            return None
        cand = replace(current, absolute=False)
        gain, n_rows, n_events = self.evaluator.evaluate(cand, dataset)
        if gain > base + self.config.epsilon and self.evaluator.accepts(gain, n_rows, n_events):
            return Candidate(cand, gain, PREDICT_CHANGE)
        return None

    def widened(self, current: ModelStructure, base: float, dataset: Dataset) -> Candidate | None:
        """Some dimensions of a context space give way to the whole space when it does about as well
        (``base``: the current model's skill).

        Once one dimension of a context space is in, the whole space overlaps
        it and could never be added; where the dimensions only together say
        where the policy acts from (e.g. in the room of the paper, the two
        coordinates of an object's offset from the robot), a model that sees
        one of them acts badly (docs/decisions/0015).
        """
        best = None
        for space in sorted({c.space for c in current.contexts if c.dims is not None}):
            kept = tuple(c for c in current.contexts if c.space != space)
            cand = current.with_contexts((*kept, ContextRef(space)))
            skill = self.evaluator.skill(cand, dataset)
            if skill >= base - self.config.epsilon * SLACK and (best is None or skill > best.score):
                best = Candidate(cand, skill, ADD_CONTEXT)
        return best

    def replaced(self, current: ModelStructure, base: float, dataset: Dataset, hierarchy: Hierarchy,
                 spaces: list[str]) -> Candidate | None:
        """One context gives way to one of the whole ``spaces`` that helped most when added.

        A model created early on little data can hold a context that merely
        stands in for the right one: adding the right one as a third context
        does not pay, as the neighbour search grows a dimension, and removing
        the wrong one alone loses. Replacing it must win by ε of skill
        (``base``: the current model's; docs/decisions/0015).
        """
        best = None
        for space in spaces:
            for old in current.contexts:
                if old.space == space or old in current.fixed_contexts:
                    continue
                kept = tuple(c for c in current.contexts if c != old and c.space != space)
                cand = current.with_contexts((*kept, ContextRef(space)))
                if not hierarchy.acyclic_with(cand):
                    continue
                skill = self.evaluator.skill(cand, dataset)
                if skill > base + self.config.epsilon and (best is None or skill > best.score):
                    best = Candidate(cand, skill, REPLACE_CONTEXT)
        return best

    def removed(self, current: ModelStructure, own_skill: float, dataset: Dataset) -> Candidate | None:
        """The context whose removal costs least, if it costs less than ε/2 of skill."""
        best = None
        for ref in current.contexts:
            if ref in current.fixed_contexts:
                continue
            cand = current.with_contexts(tuple(c for c in current.contexts if c != ref))
            skill = self.evaluator.skill(cand, dataset)
            if skill >= own_skill - self.config.epsilon * SLACK and (best is None or skill > best.score):
                best = Candidate(cand, skill, REMOVE_CONTEXT)
        return best

    def _added_or_replaced(self, current: ModelStructure, own_skill: float, dataset: Dataset,
                           hierarchy: Hierarchy) -> Candidate | None:
        """The best added context, else the best replaced one; either only if it beats its null."""
        best, top_whole = self._added(current, own_skill, dataset, hierarchy)
        if best is None:
            best = self.replaced(current, base=own_skill, dataset=dataset, hierarchy=hierarchy, spaces=top_whole)
        if best is not None and not self._beats_shuffled_feature(best, current, dataset):
            best = None
        return best

    def _beats_shuffled_feature(self, best: Candidate, current: ModelStructure, dataset: Dataset) -> bool:
        """Does ``best``'s skill beat by more than ε its own with the feature it brings in shuffled?"""
        cand = best.structure
        null = self.evaluator.skill(cand, dataset, permute=cand.contexts.index(next(
            c for c in cand.contexts if c not in current.contexts)))
        return not best.score - null <= self.config.epsilon

    def _added(self, current: ModelStructure, own_skill: float, dataset: Dataset,
               hierarchy: Hierarchy) -> tuple[Candidate | None, list[str]]:
        """The best context feature to add, and the whole spaces that helped most when added.

        Whole spaces first; single dimensions only of the ``WHOLE_SPACES_SPLIT`` whole spaces that
        helped most, and of spaces the model already sees some dimensions of: a dimension rarely
        helps when its whole space does not, and this takes ~16 evaluations instead of ~30.
        """
        candidates = context_candidates(current, dataset, self.memo.stateful_observables(dataset))
        best: Candidate | None = None
        whole_skill: dict[str, float] = {}  # skill with each whole space added
        for ref in candidates:
            if ref.dims is None:
                best, skill = self._try_adding(current, ref, own_skill, whole_skill, best, dataset, hierarchy)
                if skill is not None:
                    whole_skill[ref.space] = skill
        top_whole = sorted(whole_skill, key=lambda space: (whole_skill[space], space), reverse=True)
        top_whole = top_whole[:WHOLE_SPACES_SPLIT]
        promising = set(top_whole) | {c.space for c in current.contexts if c.dims is not None}
        for ref in candidates:
            if ref.dims is not None and ref.space in promising:
                best, _ = self._try_adding(current, ref, own_skill, whole_skill, best, dataset, hierarchy)
        return best, top_whole

    def _try_adding(self, current: ModelStructure, ref: ContextRef, own_skill: float, whole_skill: dict[str, float],
                    best: Candidate | None, dataset: Dataset,
                    hierarchy: Hierarchy) -> tuple[Candidate | None, float | None]:
        """(the better of ``best`` and ``current`` with ``ref`` added, the skill with it added or
        None if that would make H cyclic)."""
        cand = current.with_contexts((*current.contexts, ref))
        if not hierarchy.acyclic_with(cand):
            return best, None
        skill = self.evaluator.skill(cand, dataset)
        # One dimension must beat its whole space by epsilon too: on a few hundred events a k-NN
        # score favours fewer dimensions by chance, and a model that sees one dimension of a context
        # whose dimensions matter together does not know where its policy acts from.
        needed = max(own_skill, whole_skill.get(ref.space, -np.inf) if ref.dims is not None else -np.inf)
        if skill > needed + self.config.epsilon and (best is None or skill > best.score):
            best = Candidate(cand, skill, ADD_CONTEXT)
        return best, skill
