"""Which way an edge between two observables that explain each other points.

When two observables change in the same step and each can be computed from
the other (an effect that follows its cause at once), one-step data score
both orientations about as well: ``Y <- X`` and ``X <- Y`` are both close to
exact, and whichever model was built first would keep its place, since the
other orientation closes a cycle. What tells them apart is the policy that
drives them from below. In a chain ``P -> X -> Y`` whatever ``P`` does to
``Y`` passes through ``X``, and ``Y`` adds dynamics of its own (it settles,
drifts, is noisy): ``P`` predicts ``X``'s change at least as well as
``Y``'s (the data processing inequality). So the model ``Y <- X`` is
reversed when

1. ``X`` acting through ``Y`` explains ``X`` at least as well as ``X``'s own
   model does (the two explain each other), and
2. ``X``'s policy ``P`` predicts ``Y``'s change better than it predicts
   ``X``'s, by the margin a policy further from the primitives must add
   (:func:`.candidates.deeper_margin`): ``Y`` is then the one closer to ``P``.
   Both predictions are the best of the same family of candidate models, so
   that neither orientation is favoured by being searched more.

Both models change at once: ``Y`` acts through ``P`` (in a form creation
would try, with one more context where that helps), ``X`` through ``Y``,
each passing creation's test, and only if H stays acyclic. The margin keeps
the reversed pair from turning back on noise.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

from chime_core.engine.config import HierarchyConfig
from chime_core.engine.dataset import Dataset
from chime_core.engine.hierarchy.candidates import Candidate, Evaluator, deeper_margin
from chime_core.engine.hierarchy.events import REVERSE_EDGE
from chime_core.engine.hierarchy.structure import Hierarchy
from chime_core.engine.hierarchy.variants import creation_candidates, swap_candidates
from chime_core.engine.model import ContextRef, ModelStructure

__all__ = ["Orientation", "Reversal"]


@dataclass(frozen=True)
class Reversal:
    """The two models that replace an edge ``Y <- X``: ``Y`` through ``X``'s former policy, ``X`` through ``Y``."""

    downstream: Candidate  # the new model of Y (the outcome of the reversed model)
    upstream: Candidate  # the new model of X (its former policy)
    gains: tuple[float, float]  # the gains of the models replaced: Y's, X's


class Orientation:
    """Finds the reversal of a model whose policy space explains, and is explained by, its outcome."""

    def __init__(self, config: HierarchyConfig, evaluator: Evaluator) -> None:
        self.config = config
        self.evaluator = evaluator

    def _best(self, forms: list[ModelStructure], dataset: Dataset, pair: tuple[str, ...],
              fixed: ModelStructure | None, hierarchy: Hierarchy) -> Candidate | None:
        """The best of ``forms`` that passes creation's test and keeps H acyclic, the models of the
        ``pair`` of outcomes left out but for ``fixed``."""
        best = None
        for form in forms:
            if not hierarchy.acyclic_among([*([fixed] if fixed else []), form], dropped=pair):
                continue
            gain, rows, events = self.evaluator.evaluate(form, dataset)
            if self.evaluator.accepts(gain, rows, events) and (best is None or gain > best.score):
                best = Candidate(form, gain, REVERSE_EDGE, rows)
        return best

    def _through(self, outcome: str, policy: str, refs: list[ContextRef], dataset: Dataset, hierarchy: Hierarchy,
                 pair: tuple[str, ...], fixed: ModelStructure | None) -> Candidate | None:
        """The best model of ``outcome`` through ``policy`` in a form creation would try, as it is or with
        one of ``refs`` as one more context, that passes creation's test and keeps H acyclic (the models
        of the ``pair`` left out but for ``fixed``)."""
        forms: list[ModelStructure] = []
        for form in creation_candidates(outcome, policy, dataset):
            if form.absolute:
                continue  # what the policy does to a space is its change (a value tells where it was already)
            forms.append(form)
            forms += [form.with_contexts((*form.contexts, ref)) for ref in refs if ref not in form.contexts]
        return self._best(list(dict.fromkeys(forms)), dataset, pair, fixed, hierarchy)

    def _beats(self, score: float, reference: float) -> bool:
        """Does ``P`` predict ``Y`` with ``score`` better than ``reference`` by the margin a policy further
        from the primitives must add?"""
        return score > reference + deeper_margin(reference, self.config.epsilon)

    def reversal(self, current: ModelStructure, base: float, dataset: Dataset,
                 hierarchy: Hierarchy) -> Reversal | None:
        """The reversal of ``current`` (``Y <- X``, whose gain is ``base``), or None when its orientation stands."""
        upstream_model = hierarchy.models.get(current.policy)
        if upstream_model is None:
            return None  # a primitive policy (or one without a model): nothing to reverse
        upstream = upstream_model.structure  # X <- P
        if upstream.policy == current.outcome:
            return None
        pair = (current.outcome, upstream.outcome)
        x_gain = self.evaluator.evaluate(upstream, dataset).gain
        # 1. X acting through Y explains X at least as well as X's own model does (a model acting
        # through an observable predicts the change, whatever form X's model had on its primitive)
        as_change = replace(upstream, absolute=False)
        turned = self._best(swap_candidates(as_change, current.outcome, None, dataset), dataset, pair, None,
                            hierarchy)
        if turned is None or turned.score < x_gain:
            return None
        # 2. X's policy predicts Y's change better than X's, by the margin. Both are measured alike, as
        # the best of the same family (every form creation would try, as it is or with one more context
        # among those the pair's models look at and the spaces P moves: what P does to a space may show
        # only given where it acts from): the best of many candidates against one model would favour
        # whichever orientation H does not have, and the pair would turn back and forth.
        policy = upstream.policy
        moved = [ContextRef(o) for o, m in hierarchy.models.items() if m.structure.policy == policy]
        refs = list(dict.fromkeys((*current.contexts, *upstream.contexts, *moved)))
        through = self._through(current.outcome, policy, refs, dataset, hierarchy, pair, turned.structure)
        if through is None:
            return None
        # the reference is at least X's gain, and a reference plus its margin grows with it: a model of
        # Y that does not beat X's gain by its margin cannot beat the reference, whatever X's best is
        if not self._beats(through.score, x_gain):
            return None
        x_best = self._through(upstream.outcome, policy, refs, dataset, hierarchy, (upstream.outcome,), None)
        reference = max(x_gain, x_best.score if x_best is not None else x_gain)
        if not self._beats(through.score, reference):
            return None
        return Reversal(through, turned, (base, x_gain))
