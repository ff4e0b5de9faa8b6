"""Choosing the model to create among the accepted candidates of one outcome.

Spaces derived from the same motion explain an outcome about equally well,
so the highest gain alone does not pick the right policy. Among candidates
close to the best, the one closest to the primitives wins (parsimony), unless
a deeper one screens it off (the space the outcome responds to, not the one
that moves it: :mod:`.mediation`); a proxy gives way to the space it restates;
and a direct parent the screen left out is looked for above the winner
(docs/decisions/0013).
"""

from __future__ import annotations

from chime_core.engine.config import HierarchyConfig
from chime_core.engine.dataset import Dataset
from chime_core.engine.hierarchy.candidates import Candidate, Evaluator, deeper_margin
from chime_core.engine.hierarchy.dataset_memo import DatasetMemo
from chime_core.engine.hierarchy.events import CREATE
from chime_core.engine.hierarchy.proxies import ProxyJudge, is_proxy
from chime_core.engine.hierarchy.structure import Hierarchy
from chime_core.engine.hierarchy.variants import controllable, creation_candidates
from chime_core.engine.model import ContextRef, ModelStructure

__all__ = ["TOP_POLICIES", "CreationChoice", "whole_unless_clearly_beaten"]

TOP_POLICIES = 5  # the best policy spaces whose best candidate is tried with one more context


class CreationChoice:
    """Picks, from the accepted creation candidates of an outcome, the one to create."""

    def __init__(self, config: HierarchyConfig, evaluator: Evaluator, proxies: ProxyJudge, memo: DatasetMemo) -> None:
        self.config = config
        self.evaluator = evaluator
        self.proxies = proxies
        self.memo = memo

    def with_best_context(self, scored: list[Candidate], dataset: Dataset, hierarchy: Hierarchy,
                          top: int = TOP_POLICIES) -> list[Candidate]:
        """``scored`` with the best candidate of each of the ``top`` best policy spaces given the one
        extra context space that helps it most, in its place.

        Which policy explains an outcome best depends on what the model looks
        at: a policy that acts on the outcome only in some contexts predicts it
        poorly from contexts that do not tell those apart, and well from one
        that does (a relative position, say, rather than absolute ones). Judging
        policies on their best single context, not only on the default one,
        keeps a proxy from winning by the choice of context.
        The context is chosen by skill, the policies are then compared
        by their gains. In place of the defaults, a model that sees its policy
        space's value keeps that one: without it the model cannot tell where its
        policy space stands, nor act from there.
        """
        refs = [ContextRef(name) for name in self.memo.stateful_observables(dataset)]
        per_policy: dict[str, Candidate] = {}
        for cand in sorted(scored, key=lambda c: -c.score):
            per_policy.setdefault(cand.structure.policy, cand)  # the best way to use each policy space
        chosen: dict[ModelStructure, Candidate] = {}
        for cand in list(per_policy.values())[:top]:
            better = self._with_one_more_context(cand.structure, refs, dataset, hierarchy)
            if better is not None:
                chosen[cand.structure] = better
        return [chosen.get(c.structure, c) for c in scored]

    def _with_one_more_context(self, structure: ModelStructure, refs: list[ContextRef], dataset: Dataset,
                               hierarchy: Hierarchy) -> Candidate | None:
        """``structure`` with the one of ``refs`` (added to its contexts, or in place of the defaults)
        whose skill beats its own by ε most, if that one's gain passes creation's test; else None."""
        best, best_skill = None, None
        needed = self.evaluator.skill(structure, dataset) + self.config.epsilon
        kept = structure.fixed_contexts
        for ref in refs:
            if ref in structure.contexts:
                continue
            # the extra context added to the default ones, and in their place
            for cand in dict.fromkeys((structure.with_contexts((*structure.contexts, ref)),
                                       structure.with_contexts((*kept, ref)))):
                if not hierarchy.acyclic_with(cand):
                    continue
                skill = self.evaluator.skill(cand, dataset)
                if skill > needed and (best_skill is None or skill > best_skill):
                    g, n_rows, n_events = self.evaluator.evaluate(cand, dataset)
                    if self.evaluator.accepts(g, n_rows, n_events):
                        best, best_skill = Candidate(cand, g, CREATE, n_rows), skill
        return best

    def parsimonious(self, scored: list[Candidate], dataset: Dataset, hierarchy: Hierarchy) -> Candidate | None:
        """Among candidates within the deeper margin of the best gain, the one whose policy is
        closest to the primitives.

        Spaces derived from the same motion (an observable that changes exactly as
        another moves) explain an outcome about equally well; the shallowest
        explanation is the one that reflects how the world is built. Unless a
        deeper candidate screens it off (:meth:`.ProxyJudge.is_direct_over`): the
        space the outcome responds to, not the space that moves it, explains the outcome.
        Of one policy space, the whole space is taken unless some of its dimensions
        explain better by ε (:func:`whole_unless_clearly_beaten`).
        """
        if not scored:
            return None
        top = max(c.score for c in scored)
        near = [c for c in scored if c.score >= top - deeper_margin(top, self.config.epsilon)]
        best = min(near, key=lambda c: (*hierarchy.parsimony_key(c.structure.policy), -c.score))
        best = whole_unless_clearly_beaten(best, near, self.config.epsilon)
        return self.screening_off(best, scored, dataset, hierarchy)

    def screening_off(self, best: Candidate, scored: list[Candidate], dataset: Dataset,
                      hierarchy: Hierarchy) -> Candidate:
        """The best of the ``scored`` candidates that screen ``best``'s policy off, else ``best``.

        Any accepted one, even a little below it: the indirect parent's gain is often lifted by a
        context that holds the direct parent's value beside its own."""
        direct = [c for c in scored if self.proxies.is_direct_over(c.structure, best.structure, dataset, hierarchy)]
        return max(direct, key=lambda c: c.score) if direct else best

    def without_proxies(self, best: Candidate | None, scored: list[Candidate], dataset: Dataset,
                        hierarchy: Hierarchy) -> Candidate | None:
        """``best``, or — if its policy restates a shallower candidate's — that candidate's policy
        on ``best``'s contexts (or the shallower candidate itself when it scores higher); either way
        a scored candidate that screens the restated space off goes first."""
        if best is None:
            return None
        depth = hierarchy.depth(best.structure.policy)
        for cand in sorted(scored, key=lambda c: (hierarchy.depth(c.structure.policy), -c.score)):
            if (hierarchy.depth(cand.structure.policy) >= depth or not is_proxy(best.structure, cand.structure, dataset)
                    or self.proxies.is_direct_over(best.structure, cand.structure, dataset, hierarchy)):
                continue
            moved = best.structure.with_policy(cand.structure.policy, cand.structure.policy_dims)
            restated = cand
            if hierarchy.acyclic_with(moved):
                gain, n_rows, n_events = self.evaluator.evaluate(moved, dataset)
                if self.evaluator.accepts(gain, n_rows, n_events) and gain >= cand.score:
                    restated = Candidate(moved, gain, CREATE, n_rows)
            return self.screening_off(restated, scored, dataset, hierarchy)
        return best

    def direct_instead(self, best: Candidate, features: list[str], dataset: Dataset,
                       hierarchy: Hierarchy) -> Candidate | None:
        """The best accepted candidate on a controllable space above ``best``'s policy that screens it
        off, among those the distance-correlation screen left out; or None.

        The screen runs on a small subsample and may miss a direct parent that
        changes on few rows while passing the more often moving space below it.
        """
        structure = best.structure
        found = None
        for feature in controllable(self.config.policies, dataset, hierarchy):
            if feature in features or feature == structure.outcome or structure.policy not in hierarchy.below(feature):
                continue
            if not self.proxies.is_direct_over(structure.with_policy(feature), structure, dataset, hierarchy):
                continue
            for cand in creation_candidates(structure.outcome, feature, dataset):
                if not hierarchy.acyclic_with(cand):
                    break
                gain, n_rows, n_events = self.evaluator.evaluate(cand, dataset)
                if self.evaluator.accepts(gain, n_rows, n_events) and (found is None or gain > found.score):
                    found = Candidate(cand, gain, CREATE, n_rows)
        return found


def whole_unless_clearly_beaten(best: Candidate, near: list[Candidate], epsilon: float) -> Candidate:
    """``best``, or the best form of its policy space taken whole when ``best`` acts through some of its
    dimensions and does not beat that form by ``epsilon``.

    Leaving a dimension out claims that it does not act on the outcome. A k-NN gain
    cannot tell a dimension that acts on a rare event from one that does not (the
    neighbour search is blurred by one more dimension about as much as it is helped),
    and a model without a dimension that acts cannot ask for it when acting; so the
    claim needs a clear gain, the margin a swap needs.
    """
    if best.structure.policy_dims is None:
        return best
    whole = [c for c in near if c.structure.policy == best.structure.policy and c.structure.policy_dims is None
             and c.structure.absolute == best.structure.absolute]
    if not whole:
        return best
    form = max(whole, key=lambda c: c.score)
    return form if form.score >= best.score - epsilon else best
