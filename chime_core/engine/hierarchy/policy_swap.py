"""Step 2 of Algorithm 1 for what a model acts through: swapping its policy for a better one.

Policies are judged by the gain over the context-only baseline, the current
policy scored with each candidate's contexts too, so that a swap is not won
by the context it brings along. A candidate must beat that by ε, or by the
deeper margin when further from the primitives; a simpler one, or a direct
parent, may lose up to ε/2. Restatements (proxies) never win, and a direct
parent is only replaced by another direct one; a proxy goes back to the
simpler space it restates, or to a direct parent above it (docs/decisions/0013).
"""

from __future__ import annotations

from dataclasses import dataclass, field

from chime_core.engine.config import HierarchyConfig
from chime_core.engine.dataset import Dataset
from chime_core.engine.hierarchy.candidates import SLACK, Candidate, Evaluator, back_to_source_needs, deeper_margin
from chime_core.engine.hierarchy.events import SWAP_POLICY
from chime_core.engine.hierarchy.proxies import ProxyJudge, is_proxy
from chime_core.engine.hierarchy.screen import ScreenCache
from chime_core.engine.hierarchy.structure import Hierarchy
from chime_core.engine.hierarchy.variants import PolicyDims, controllable, policy_options, swap_candidates
from chime_core.engine.model import ModelStructure

__all__ = ["PolicySwap"]


@dataclass
class _SwapDecision:
    """What one swap decision knows about the current model, asked of every candidate policy."""

    current: ModelStructure
    base: float  # the current model's gain
    dataset: Dataset
    hierarchy: Hierarchy
    # The spaces below the current policy that it screens off (the spaces that move it, for the
    # outcome it moves): a swap must screen them off too.
    screened: list[ModelStructure]
    # The simpler spaces the current policy restates: a swap back to one of them, or to a direct
    # parent above one, is taken whatever it scores.
    restated: list[ModelStructure]
    # The current policy's gain with each candidate's contexts, computed once per contexts.
    same_context: dict[ModelStructure, float] = field(default_factory=dict)


@dataclass(frozen=True)
class _Standing:
    """How a candidate policy option stands against the current policy."""

    simpler: bool  # closer to the primitives, or as close and better controlled
    deeper: bool  # further from the primitives
    direct: bool  # deeper, and screens the current policy off
    back_to_source: bool  # the current policy restates it, or it screens off a space the current one restates


class PolicySwap:
    """Finds the best other policy for a model, or none."""

    def __init__(self, config: HierarchyConfig, evaluator: Evaluator, screen: ScreenCache, proxies: ProxyJudge) -> None:
        self.config = config
        self.evaluator = evaluator
        self.screen = screen
        self.proxies = proxies

    def best_swap(self, current: ModelStructure, base: float, dataset: Dataset, hierarchy: Hierarchy,
                  trust_screen: bool) -> Candidate | None:
        """The best other policy for the model (judged by gain), or None. ``trust_screen``: skip the
        spaces whose creation screen fell under the threshold (taken while the outcome had no model,
        and not again), except the space the model acts through, whose other dimensions are always
        heard (the model itself is the evidence against that verdict); a model that no longer passes
        creation's test hears every policy (docs/decisions/0018)."""
        swap = self._swap_decision(current, base, dataset, hierarchy)
        best = None
        for feature in controllable(self.config.policies, dataset, hierarchy):
            if feature == current.outcome:
                continue
            simpler = hierarchy.parsimony_key(feature) < hierarchy.parsimony_key(current.policy)
            deeper = hierarchy.depth(feature) > hierarchy.depth(current.policy)
            if trust_screen and feature != current.policy and self._screened_out(swap, feature, deeper):
                continue  # the screen's verdict, unless the data say this space screens the current one off
            for dims in policy_options(feature, dataset):
                if (feature, dims) == (current.policy, current.policy_dims):
                    continue
                # the whole of the space a model acts through some dimensions of: the simpler claim
                whole_again = feature == current.policy and dims is None
                standing = self._standing(swap, current.with_policy(feature, dims), simpler or whole_again, deeper)
                if standing is not None:
                    best = self._best_form(swap, feature, dims, standing, best)
        return best

    def blocking_rule(self, current: ModelStructure, base: float, option: ModelStructure, dataset: Dataset,
                      hierarchy: Hierarchy) -> str | None:
        """Why ``option`` (the model with another policy) may not replace ``current`` whatever it scores,
        in words; None when only its gain decides. What :meth:`best_swap` asks of every candidate."""
        swap = self._swap_decision(current, base, dataset, hierarchy)
        simpler = hierarchy.parsimony_key(option.policy) < hierarchy.parsimony_key(current.policy)
        deeper = hierarchy.depth(option.policy) > hierarchy.depth(current.policy)
        return self._refusal(swap, current.with_policy(option.policy, option.policy_dims), simpler, deeper)

    def _swap_decision(self, current: ModelStructure, base: float, dataset: Dataset,
                       hierarchy: Hierarchy) -> _SwapDecision:
        """What every candidate of this decision is asked against: the spaces the current policy
        screens off and those it restates."""
        screened = [current.with_policy(space) for space in sorted(hierarchy.below(current.policy))
                    if self.proxies.is_direct_over(current, current.with_policy(space), dataset, hierarchy)]
        restated = [current.with_policy(space, dims) for space in controllable(self.config.policies, dataset, hierarchy)
                    if hierarchy.parsimony_key(space) < hierarchy.parsimony_key(current.policy)
                    for dims in policy_options(space, dataset)
                    if is_proxy(current, current.with_policy(space, dims), dataset)]
        return _SwapDecision(current, base, dataset, hierarchy, screened, restated)

    def _over_restated(self, swap: _SwapDecision, option: ModelStructure) -> bool:
        """Does ``option`` screen off one of the simpler spaces the current policy restates?"""
        return any(self.proxies.is_direct_over(option, r, swap.dataset, swap.hierarchy) for r in swap.restated)

    def _screened_out(self, swap: _SwapDecision, feature: str, deeper: bool) -> bool:
        """Did the creation screen rule ``feature`` out, with no evidence from the data against it?"""
        score = self.screen.score(swap.current.outcome, feature)
        option = swap.current.with_policy(feature)
        return score is not None and score <= self.config.statistics.screen_threshold and not (
            deeper and self.proxies.is_direct_over(option, swap.current, swap.dataset, swap.hierarchy)
        ) and not self._over_restated(swap, option)

    def _refusal(self, swap: _SwapDecision, option: ModelStructure, simpler: bool, deeper: bool) -> str | None:
        """Why ``option`` may not replace the current policy whatever it scores, in words; None if it may."""
        current, dataset, hierarchy = swap.current, swap.dataset, swap.hierarchy
        if simpler and self.proxies.is_direct_over(current, option, dataset, hierarchy):
            return (f"{current.policy} screens {option.policy} off (it is the direct parent), and never gives "
                    "way to it")
        if swap.screened and not all(self.proxies.is_direct_over(option, s, dataset, hierarchy) for s in swap.screened):
            return (f"{current.policy} screens off {', '.join(s.policy for s in swap.screened)}; only a policy "
                    "that screens those off too may replace it")
        direct = deeper and self.proxies.is_direct_over(option, current, dataset, hierarchy)
        if not direct and ((deeper and is_proxy(option, current, dataset)) or (
            not simpler and self.proxies.proxy_source(option, dataset, hierarchy) is not None
        )):
            return f"{option.policy} restates a space below it (a proxy), and a restatement never wins"
        return None

    def _standing(self, swap: _SwapDecision, option: ModelStructure, simpler: bool, deeper: bool) -> _Standing | None:
        """How ``option`` stands against the current policy, or None if it may not replace it
        (:meth:`_refusal`).

        Whether a policy restates another depends on the policies alone, not on the contexts:
        judged once per policy option, for all its swap candidates.
        """
        if self._refusal(swap, option, simpler, deeper) is not None:
            return None
        direct = deeper and self.proxies.is_direct_over(option, swap.current, swap.dataset, swap.hierarchy)
        back_to_source = option in swap.restated or self._over_restated(swap, option)
        return _Standing(simpler, deeper, direct, back_to_source)

    def _needed(self, standing: _Standing, ref: float) -> float:
        """The gain a candidate must exceed, ``ref`` being the current policy's on its contexts."""
        eps = self.config.epsilon
        if standing.back_to_source:
            return back_to_source_needs(ref, eps)  # the current policy restates this one: go back to the source
        if standing.simpler or standing.direct:
            return ref - eps * SLACK
        return ref + (deeper_margin(ref, eps) if standing.deeper else eps)

    def _current_with(self, swap: _SwapDecision, cand: ModelStructure) -> float:
        """The better of the current policy's gain and its gain with ``cand``'s contexts."""
        same = swap.current.with_contexts(cand.contexts)
        if same not in swap.same_context:
            swap.same_context[same] = swap.base if same == swap.current else self.evaluator.evaluate(
                same, swap.dataset).gain
        return max(swap.base, swap.same_context[same])

    def _best_form(self, swap: _SwapDecision, feature: str, dims: PolicyDims, standing: _Standing,
                   best: Candidate | None) -> Candidate | None:
        """The better of ``best`` and the forms of the swap to ``feature`` (``dims`` of it) that pass."""
        for cand in swap_candidates(swap.current, feature, dims, swap.dataset):
            if not swap.hierarchy.acyclic_with(cand):
                break
            gain, rows_c, events_c = self.evaluator.evaluate(cand, swap.dataset)
            # Judge the policy, not the context it brings along: the current policy
            # is also scored with the candidate's contexts.
            needed = self._needed(standing, self._current_with(swap, cand))
            if gain > needed and self.evaluator.accepts(gain, rows_c, events_c) and (best is None or gain > best.score):
                best = Candidate(cand, gain, SWAP_POLICY)
        return best
