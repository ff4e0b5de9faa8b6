"""H and its adaptive update (the paper's Algorithm 1).

Every ``every`` iterations the updater

1. *creates* a model for each uncovered observable whose best candidate
   policy beats the context-only baseline by at least β (after a cheap
   distance-correlation screen, DESIGN §9);
2. *refines* one existing model (round robin): adds the context feature
   that improves its skill by more than ε (and beats a permutation null,
   so that picking the best of many options does not pick noise), or else
   replaces a context by a better one by more than ε, removes a
   context whose loss costs less than ε/2 (the hysteresis band that stops
   flapping), or swaps its policy for a controllable one better by ε.

Two judges: the *gain* over the context-only baseline decides whether a
policy controls an outcome (creation, swaps); the *skill* of policy and
contexts together decides what the model looks at (:meth:`HierarchyUpdater.skill`).

Policies come only from controllable spaces — primitive, or already some
model's outcome — so the hierarchy grows bottom-up, and every change keeps
the graph of spaces acyclic. Every change is logged with the competences
behind it.
"""

from __future__ import annotations

from collections.abc import Callable
from contextlib import contextmanager
from dataclasses import asdict, dataclass, replace

import networkx as nx
import numpy as np

from chime_core.engine.config import HierarchyConfig
from chime_core.engine.dataset import CHANGE_THRESHOLD, Dataset
from chime_core.engine.mediation import screens_off
from chime_core.engine.model import ContextRef, LearnedModel, ModelStructure, model_arrays, model_rows
from chime_core.engine.screening import distance_correlations, enriched_subsample
from chime_core.interfaces import CompetenceMeasure

__all__ = ["Hierarchy", "HierarchyEvent", "HierarchyUpdater"]

NULL_TRIALS = 5  # shuffles of the policy a new model's gain must beat, every one


@dataclass(frozen=True)
class HierarchyEvent:
    """One change of H, with the evidence that justified it."""

    iteration: int
    action: str  # create | add_context | replace_context | remove_context | swap_policy | predict_change
    outcome: str
    model: str
    previous: str | None
    # The score that decided it, and the previous model's: the gain over the context-only baseline for
    # create, swap_policy and predict_change, the skill of the whole model for context changes.
    gain: float
    previous_gain: float | None
    samples: int

    def as_dict(self) -> dict:
        return asdict(self)


class Hierarchy:
    """The set of models, keyed by the outcome space each controls."""

    def __init__(self) -> None:
        self.models: dict[str, LearnedModel] = {}
        self.gains: dict[str, float] = {}  # last data competence of each model

    def parsimony_key(self, space: str) -> tuple[int, float]:
        """Smaller is simpler: closer to the primitives, then better controlled."""
        return (self.depth(space), -self.gains.get(space, 1.0))

    def __contains__(self, outcome: str) -> bool:
        return outcome in self.models

    def __len__(self) -> int:
        return len(self.models)

    def structures(self) -> list[ModelStructure]:
        return [m.structure for m in self.models.values()]

    def graph(self, structures: list[ModelStructure] | None = None) -> nx.DiGraph:
        """Spaces as nodes; policy and context edges into each model's outcome."""
        g = nx.DiGraph()
        for s in structures if structures is not None else self.structures():
            g.add_edge(s.policy, s.outcome, role="policy", model=s.label)
            for c in s.contexts:  # a policy's own value as context must not relabel the policy edge
                if c.space != s.outcome and not g.has_edge(c.space, s.outcome):
                    g.add_edge(c.space, s.outcome, role="context", model=s.label)
        return g

    def depth(self, space: str) -> int:
        """0 for a primitive (no model), else 1 + the depth of its model's policy."""
        seen: set[str] = set()
        d = 0
        while space in self.models and space not in seen:
            seen.add(space)
            space = self.models[space].structure.policy
            d += 1
        return d

    def below(self, space: str) -> set[str]:
        """The spaces down the chain of policies under ``space``: object 2 → {robot, wheels}."""
        found: set[str] = set()
        while space in self.models:
            space = self.models[space].structure.policy
            if space in found:
                break
            found.add(space)
        return found

    def acyclic_with(self, structure: ModelStructure) -> bool:
        others = [s for s in self.structures() if s.outcome != structure.outcome]
        return nx.is_directed_acyclic_graph(self.graph([*others, structure]))

    def node_link(self) -> dict:
        return nx.node_link_data(self.graph(), edges="edges")


class HierarchyUpdater:
    """Runs Algorithm 1 on the dataset; owns the caches that keep it cheap."""

    def __init__(self, config: HierarchyConfig, competence: CompetenceMeasure, rng: np.random.Generator):
        self.config = config
        self.competence = competence
        self.rng = rng
        self._screen: dict[tuple[str, str], tuple[int, float]] = {}
        self._decision_seed: int | None = None  # set while candidates of one decision are compared
        self._unsettled: set[str] = set()  # models changed at their last refinement: eligible until they settle
        # (rows of D, rows where the outcome had changed) when a model's refinement last changed nothing
        self._settled_at: dict[str, tuple[int, int]] = {}
        self._changes: dict[str, tuple[int, int]] = {}  # per outcome: (rows counted, rows where it changed)
        self._judged_at: dict[str, int] = {}  # rows of D when a model was last refined
        # (rows of D, rows where the outcome had changed) when creating a model for it last failed
        self._tried_at: dict[str, tuple[int, int]] = {}
        self._moved: np.ndarray | None = None  # per observable column: has it ever changed?
        # Verdicts that depend on D alone, asked many times per update: kept while D keeps its length.
        self._memo_key: tuple[int, int] | None = None  # (which D, its length) the verdicts are about
        self._stateful: list[str] | None = None
        self._screened_off: dict[tuple, bool] = {}
        self._moved_upto = 0

    # -- public -------------------------------------------------------------------
    def update(
        self,
        iteration: int,
        dataset: Dataset,
        hierarchy: Hierarchy,
        build: Callable[[ModelStructure, int], LearnedModel],
    ) -> list[HierarchyEvent]:
        if len(dataset) < 20:
            return []
        events = self._create(iteration, dataset, hierarchy, build)
        if hierarchy.models:
            events += self._refine(iteration, dataset, hierarchy, build)
        return events

    # -- evaluation -----------------------------------------------------------------
    def evaluate(
        self,
        structure: ModelStructure,
        dataset: Dataset,
        permute: int | None = None,
        permute_policy: bool = False,
        trial: int = 0,
        baseline: bool = True,
    ) -> tuple[float, int, int]:
        """(gain, rows used, rows where the outcome changed) of a structure, from D alone.

        ``permute`` shuffles context feature number ``permute``, ``permute_policy``
        the policy column: the nulls that tell a real gain from a lucky one.
        ``baseline=False`` scores the skill of policy and contexts together,
        with no context-only baseline: see :meth:`skill`.
        """
        rows = model_rows(structure, dataset)
        if len(rows) < 10:
            return -1.0, len(rows), 0
        # Common random numbers: candidates compared in one decision see the same
        # subsample, so their difference is not drowned in subsampling noise.
        rng = self.rng if self._decision_seed is None else np.random.default_rng(self._decision_seed)
        shuffle_rng = rng if trial == 0 else np.random.default_rng([self._decision_seed or 0, trial])
        moved = dataset.changed(structure.outcome, rows)
        rows = enriched_subsample(rows, [moved] if moved.mean() < 0.5 else [], self.config.statistics.evaluation_samples, rng)
        policies, outcomes, contexts = model_arrays(structure, dataset, rows)
        # changes, also for an absolute model (whose outcomes are values: a reward held for ten rows is one event)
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
        return float(judge(outcomes, policies, contexts, rng)), len(rows), n_events

    def skill(self, structure: ModelStructure, dataset: Dataset, permute: int | None = None) -> float:
        """How well policy and contexts together predict the outcome: the judge of a model's contexts.

        The gain over the context-only baseline asks whether the *policy*
        matters, and so judges creation and policy swaps. Between contexts it
        favours the wrong one: the context that tells most about the outcome
        also predicts most of it alone, and that baseline is subtracted. On
        seed 29's final data ``object2 <- robot[0,1] | object2_offset``
        predicts the push with skill 0.92 (baseline 0.46, gain 0.46), the
        stand-in ``| object1_offset[0], obstacle`` with 0.53 (baseline 0.04,
        gain 0.50); the gain kept the stand-in, which pushes at 0.10.
        """
        return self.evaluate(structure, dataset, permute=permute, baseline=False)[0]

    @contextmanager
    def _decision(self):
        """Candidates compared inside share one seed (common random numbers, see :meth:`evaluate`)."""
        self._decision_seed = int(self.rng.integers(2**63))
        try:
            yield
        finally:
            self._decision_seed = None

    def _adopt(self, iteration, hierarchy, build, outcome, structure, gain, action, previous, base, n_rows):
        """Put ``structure`` in H for ``outcome`` (a new model, or one rebuilt from ``previous``); log it."""
        old = hierarchy.models.get(outcome) if previous else None
        created = iteration if old is None else old.created_at
        hierarchy.models[outcome] = build(structure, created) if old is None else build(structure, created, previous=old)
        hierarchy.gains[outcome] = gain
        self._unsettled.add(outcome)
        return HierarchyEvent(iteration, action, outcome, structure.label, previous, gain, base, n_rows)

    def floor(self, n_rows: int) -> float:
        """The gain a candidate on ``n_rows`` examples must reach: β, or what chance reaches."""
        return max(self.config.beta, self.config.statistics.chance_scale / np.sqrt(max(n_rows, 1)))

    def accepts(self, gain: float, n_rows: int, n_events: int) -> bool:
        floor = self.floor(n_rows)
        return gain >= floor and n_events >= self.config.statistics.min_events and n_rows >= self.config.statistics.min_samples

    # -- creation ---------------------------------------------------------------------
    def controllable(self, dataset: Dataset, hierarchy: Hierarchy) -> list[str]:
        prims = [s.space.name for s in dataset.layout.primitives]
        if self.config.policies == "primitive":
            return prims
        return prims + list(hierarchy.models)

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

    def _screen_pairs(self, dataset: Dataset, outcomes: list[str], feature: str) -> dict[str, float]:
        """Distance-correlation screen, recomputed only when a pair's data grew by 25 %."""
        rows_all = model_rows(ModelStructure("", feature), dataset)
        n = len(rows_all)
        stale = [o for o in outcomes if (o, feature) not in self._screen or n >= 1.25 * self._screen[(o, feature)][0] + 10]
        if stale and n >= 20:
            deltas = dataset.column("delta_unit")[rows_all]  # gathered once, not once per outcome
            rare = []
            for o in stale:
                moved = np.linalg.norm(deltas[:, dataset.layout.by_name[o].columns], axis=1) > CHANGE_THRESHOLD
                if 0 < moved.mean() < 0.5:
                    rare.append(moved)
            rows = enriched_subsample(rows_all, rare, self.config.statistics.screen_samples, self.rng)
            feat = dataset.feature(feature, rows)
            deltas_o = [dataset.deltas(o, rows) for o in stale]
            # a policy may act through some of its dimensions: screen each way, keep the best
            scores = np.max([distance_correlations(feat if dims is None else feat[:, list(dims)], deltas_o)
                             for dims in self.policy_options(feature, dataset)], axis=0)
            for o, s in zip(stale, scores):
                self._screen[(o, feature)] = (n, float(s))
        return {o: self._screen[(o, feature)][1] for o in outcomes if (o, feature) in self._screen}

    @staticmethod
    def policy_options(feature: str, dataset: Dataset) -> list[tuple[int, ...] | None]:
        """The ways a controllable space can serve as a policy: whole, or (for an
        observable of 3+ dimensions) without one of its dimensions.

        Leaving out a dimension that does not matter (the heading change when
        pushing) is what lets the true parent beat a proxy of lower dimension
        (another object's offset, which changes exactly as the robot's x, y).
        """
        space = dataset.layout.by_name[feature].space
        if space.kind == "primitive" or space.dim < 3:
            return [None]
        return [None, *(tuple(d for d in range(space.dim) if d != skip) for skip in range(space.dim))]

    def _creation_candidates(self, outcome: str, feature: str, dataset: Dataset) -> list[ModelStructure]:
        """Every way ``feature`` may explain ``outcome`` at creation: through each of its policy
        options, and — for a primitive, which may be position-controlled — with the outcome's value
        after the iteration instead of its change, looking at its own value or at nothing."""
        structures = [self.default_structure(outcome, feature, dataset, dims)
                      for dims in self.policy_options(feature, dataset)]
        if dataset.layout.is_primitive(feature):
            default = self.default_structure(outcome, feature, dataset)
            structures += [replace(default, absolute=True), replace(default, absolute=True, contexts=())]
        return structures

    def default_structure(
        self, outcome: str, policy: str, dataset: Dataset, dims: tuple[int, ...] | None = None
    ) -> ModelStructure:
        """A new model looks at its own value and, for an observable policy, at the policy's value."""
        contexts = [ContextRef(outcome)]
        if not dataset.layout.is_primitive(policy):
            contexts.append(ContextRef(policy))
        return ModelStructure(outcome, policy, tuple(sorted(contexts, key=lambda c: c.sort_key)), dims)

    def _create(self, iteration, dataset, hierarchy, build) -> list[HierarchyEvent]:
        outcomes = self.live_outcomes(dataset, hierarchy)
        if not outcomes:
            return []
        passing: dict[str, list[str]] = {}
        for feature in self.controllable(dataset, hierarchy):
            for outcome, score in self._screen_pairs(dataset, outcomes, feature).items():
                if score > self.config.statistics.screen_threshold:
                    passing.setdefault(outcome, []).append(feature)
        events = []
        for outcome, features in sorted(passing.items()):
            if not self._new_evidence(outcome, dataset):
                continue
            with self._decision():
                best = self._best_creation(outcome, features, dataset, hierarchy)
            if best is None:
                self._tried_at[outcome] = (len(dataset), self.changes_of(outcome, dataset))
            else:
                structure, gain, n_rows = best
                events.append(self._adopt(iteration, hierarchy, build, outcome, structure, gain, "create",
                                          None, None, n_rows))
        return events

    def _new_evidence(self, outcome: str, dataset: Dataset) -> bool:
        """Is a failed creation worth trying again: 10 % more rows, or 10 % more changes of the outcome?

        The changes are the evidence of a rare outcome. Waiting for 10 % more
        rows of D after a failed attempt (230-280 rows at 2,300) kept the
        room's reward model a median of 165 iterations behind its 20th change
        over 40 seeds; 25 with this rule.
        """
        changed = self.changes_of(outcome, dataset)
        if changed < self.config.statistics.min_events:
            return False  # no candidate could pass
        rows, changes = self._tried_at.get(outcome, (0, -1))
        if len(dataset) >= 1.1 * rows + 50:
            return True
        return changed >= changes + max(1, int(np.ceil(0.1 * changes)))

    def _best_creation(self, outcome, features, dataset, hierarchy):
        """(structure, gain, rows) of the model to create for ``outcome``, or None."""
        scored = []
        for feature in features:
            for structure in self._creation_candidates(outcome, feature, dataset):
                if not hierarchy.acyclic_with(structure):
                    break
                gain, n_rows, n_events = self.evaluate(structure, dataset)
                if self.accepts(gain, n_rows, n_events):
                    scored.append((structure, gain, n_rows))
        if scored:
            scored = self._with_best_context(scored, dataset, hierarchy)
        best = self._without_proxies(self._parsimonious(scored, dataset, hierarchy), scored, dataset, hierarchy)
        if best is not None:
            best = self._direct_instead(best, features, dataset, hierarchy) or best
        source = None if best is None else self.proxy_source(best[0], dataset, hierarchy)
        if source is not None and hierarchy.acyclic_with(source):
            gain, n_rows, n_events = self.evaluate(source, dataset)
            if self.accepts(gain, n_rows, n_events):
                best = (source, gain, n_rows)  # the space it restates, even if a little worse
        if best is not None:
            # On few rows a k-NN gain can be luck (noise ← a useless primitive on 20 rows
            # reached 0.6; on 64 rows 0.5, one of ~850 distractor pairs): the gain must also beat
            # the same structure with the policy shuffled, the best of several shuffles.
            null = max(self.evaluate(best[0], dataset, permute_policy=True, trial=t)[0] for t in range(NULL_TRIALS))
            if best[1] - max(null, 0.0) < self.floor(best[2]):
                best = None
        return best

    def _with_best_context(self, scored, dataset: Dataset, hierarchy: Hierarchy, top: int = 5):
        """``scored`` with the best candidate of each of the few best policy spaces given the one
        extra context space that helps it most, in its place.

        Which policy explains an outcome best depends on what the model looks
        at: with absolute positions as context the robot's motion predicts a
        push poorly, with the object's offset from the robot it predicts it
        well. Judging policies on their best single context, not only on the
        default one, keeps a proxy from winning by the choice of context.
        The context is chosen by :meth:`skill`, the policies are then compared
        by their gains. In place of the defaults, a model that sees its policy
        space's value keeps that one: ``r_spots <- object1`` with the other
        object's offset alone cannot tell where object 1 lies, nor act from it.
        """
        refs = [ContextRef(name) for name in self.stateful_observables(dataset)]
        per_policy: dict[str, tuple] = {}
        for cand in sorted(scored, key=lambda c: -c[1]):
            per_policy.setdefault(cand[0].policy, cand)  # the best way to use each policy space
        chosen: dict[ModelStructure, tuple] = {}
        for structure, _, _ in list(per_policy.values())[:top]:
            best, needed = None, self.skill(structure, dataset) + self.config.epsilon
            kept = structure.fixed_contexts
            for ref in refs:
                if ref in structure.contexts:
                    continue
                # the extra context added to the default ones, and in their place
                for cand in dict.fromkeys((structure.with_contexts((*structure.contexts, ref)),
                                           structure.with_contexts((*kept, ref)))):
                    if not hierarchy.acyclic_with(cand):
                        continue
                    skill = self.skill(cand, dataset)
                    if skill > needed and (best is None or skill > best[0]):
                        g, n_rows, n_events = self.evaluate(cand, dataset)
                        if self.accepts(g, n_rows, n_events):
                            best = (skill, (cand, g, n_rows))
            if best is not None:
                chosen[structure] = best[1]
        return [chosen.get(c[0], c) for c in scored]

    def is_proxy(self, policy: ModelStructure, other: ModelStructure, dataset: Dataset) -> bool:
        """Does ``policy``'s feature merely restate ``other``'s where the outcome moves?

        ``object2_offset`` changes by exactly minus the robot's (x, y) motion
        whenever object 2 rests, ``obstacle_offset`` likewise between the
        jumps of the nearest pillar. On the rows where the outcome changed,
        such a feature is an affine function of the other one on most rows
        (residual within 5 % of its typical change on ≥ 60 % of them, the
        jumps being the rest): it restates the shallower space and must not
        stand in for it.
        A true parent is not a restatement: an object's push is not an affine
        function of the robot's motion.
        """
        layout = dataset.layout
        if layout.is_primitive(policy.policy):
            return False
        rows = model_rows(other, dataset)  # primitive rows, or all rows
        moved = dataset.changed(policy.outcome, rows)
        rows = rows[moved][-2000:]
        if len(rows) < 20:
            return False
        y = model_arrays(policy, dataset, rows)[0]
        x = np.column_stack([model_arrays(other, dataset, rows)[0], np.ones(len(rows))])
        keep = np.ones(len(rows), dtype=bool)
        for _ in range(3):  # fit, keep the better half, fit again: jumps do not bend the fit
            coef, *_ = np.linalg.lstsq(x[keep], y[keep], rcond=None)
            residual = np.linalg.norm(y - x @ coef, axis=1)
            keep = residual <= np.quantile(residual, 0.5)
        scale = float(np.median(np.linalg.norm(y - y.mean(axis=0), axis=1)))
        # a restatement fits (almost) exactly on most rows; a push or a turn fits exactly on few
        return bool(scale > 0 and (residual <= 0.05 * scale).mean() >= 0.6)

    def proxy_source(self, structure: ModelStructure, dataset: Dataset, hierarchy: Hierarchy) -> ModelStructure | None:
        """``structure`` acting through the space its policy restates, if it restates one.

        Walks down the models below the policy (``object2_offset ← robot[0,1] ← …``) and returns
        the structure with the first ancestor its feature is a proxy of, contexts unchanged.
        """
        seen, space = {structure.outcome}, structure.policy
        while space in hierarchy.models and space not in seen:
            seen.add(space)
            below = hierarchy.models[space].structure
            candidate = structure.with_policy(below.policy, below.policy_dims)
            # a straight push moves the object as the robot moves: affine, yet the object is the direct parent
            if (below.policy != structure.outcome and self.is_proxy(structure, candidate, dataset)
                    and not self.is_direct_over(structure, candidate, dataset, hierarchy)):
                return candidate
            space = below.policy
        return None

    def _without_proxies(self, best, scored, dataset: Dataset, hierarchy: Hierarchy):
        """``best``, or — if its policy restates a shallower candidate's — that candidate's policy
        on ``best``'s contexts (or the shallower candidate itself when it scores higher); either way
        a scored candidate that screens the restated space off goes first (seed 20: ``r_spots <-
        object1_offset`` became ``r_spots <- robot[0,1]``, though all 25 reward changes came with
        object 2, and ``r_spots <- object2`` was a candidate)."""
        if best is None:
            return None
        depth = hierarchy.depth(best[0].policy)
        for cand in sorted(scored, key=lambda c: (hierarchy.depth(c[0].policy), -c[1])):
            if (hierarchy.depth(cand[0].policy) >= depth or not self.is_proxy(best[0], cand[0], dataset)
                    or self.is_direct_over(best[0], cand[0], dataset, hierarchy)):
                continue
            moved = best[0].with_policy(cand[0].policy, cand[0].policy_dims)
            restated = cand
            if hierarchy.acyclic_with(moved):
                gain, n_rows, n_events = self.evaluate(moved, dataset)
                if self.accepts(gain, n_rows, n_events) and gain >= cand[1]:
                    restated = (moved, gain, n_rows)
            return self._screening_off(restated, scored, dataset, hierarchy)
        return best

    def _parsimonious(self, scored, dataset: Dataset, hierarchy: Hierarchy):
        """Among candidates within ε of the best gain, the one whose policy is closest to the primitives.

        Spaces derived from the same motion (an offset changes exactly as the
        robot moves) explain an outcome about equally well; the shallowest
        explanation is the one that reflects how the world is built. Unless a
        deeper candidate screens it off (:meth:`is_direct_over`): the object
        that the robot pushes onto the spot, not the robot, explains the reward.
        """
        if not scored:
            return None
        top = max(g for _, g, _ in scored)
        near = [c for c in scored if c[1] >= top - self._deeper_margin(top)]
        best = min(near, key=lambda c: (*hierarchy.parsimony_key(c[0].policy), -c[1]))
        return self._screening_off(best, scored, dataset, hierarchy)

    def _screening_off(self, best, scored, dataset: Dataset, hierarchy: Hierarchy):
        """The best of the ``scored`` candidates that screen ``best``'s policy off, else ``best``.

        Any accepted one, even a little below it: the indirect parent's gain is often lifted by a
        context (seed 8: the robot with object 1's position)."""
        direct = [c for c in scored if self.is_direct_over(c[0], best[0], dataset, hierarchy)]
        return max(direct, key=lambda c: c[1]) if direct else best

    def _direct_instead(self, best, features, dataset: Dataset, hierarchy: Hierarchy):
        """The best accepted candidate on a controllable space above ``best``'s policy that screens it
        off, among those the distance-correlation screen left out; or None.

        The screen runs on a 300-row subsample and may miss the object behind
        the reward while passing the robot that pushes it (seed 3 created
        ``r_spots ← robot[0,1]`` with object 1 screening the robot off 35 to 5).
        """
        structure = best[0]
        found = None
        for feature in self.controllable(dataset, hierarchy):
            if feature in features or feature == structure.outcome or structure.policy not in hierarchy.below(feature):
                continue
            if not self.is_direct_over(structure.with_policy(feature), structure, dataset, hierarchy):
                continue
            for cand in self._creation_candidates(structure.outcome, feature, dataset):
                if not hierarchy.acyclic_with(cand):
                    break
                gain, n_rows, n_events = self.evaluate(cand, dataset)
                if self.accepts(gain, n_rows, n_events) and (found is None or gain > found[1]):
                    found = (cand, gain, n_rows)
        return found

    def is_direct_over(self, deep: ModelStructure, shallow: ModelStructure, dataset: Dataset,
                       hierarchy: Hierarchy) -> bool:
        """Is ``deep``'s policy the direct parent where ``shallow``'s, below it, is an indirect one?

        The object, not the robot that pushes it, for the reward: the deeper
        policy screens off the shallower (see :mod:`chime_core.engine.mediation`).
        """
        if deep.policy == shallow.policy or shallow.policy not in hierarchy.below(deep.policy):
            return False
        self._fresh_memo(dataset)
        key = (deep.outcome, deep.policy, deep.policy_dims, shallow.policy, shallow.policy_dims)
        if key not in self._screened_off:
            # A mirror of the outcome (a lamp at half the cart's position) screens everything off too,
            # since it changes exactly when the outcome does; a parent is not an affine copy of its child.
            self._screened_off[key] = screens_off(
                dataset, deep.outcome, (shallow.policy, shallow.policy_dims), (deep.policy, deep.policy_dims),
                max(1, self.config.statistics.min_events // 2),
            ) and not self.is_proxy(deep, deep.with_policy(deep.outcome), dataset)
        return self._screened_off[key]

    def _fresh_memo(self, dataset: Dataset) -> None:
        """Forget the verdicts on D once D has grown (they are asked again within one update only)."""
        if self._memo_key != (id(dataset), len(dataset)):
            self._memo_key = (id(dataset), len(dataset))
            self._stateful = None
            self._screened_off.clear()

    # -- refinement -----------------------------------------------------------------------
    def stateful_observables(self, dataset: Dataset) -> list[str]:
        """Observables that carry state (lag-1 autocorrelation > 0.5): candidate contexts.

        White noise carries none and constants have no range, so neither is
        ever offered as a context. Computed once per length of D: an update
        asks for it once per refined model and creation, and curiosity after it.
        """
        self._fresh_memo(dataset)
        if self._stateful is None:
            self._stateful = self._stateful_now(dataset)
        return list(self._stateful)

    @staticmethod
    def _stateful_now(dataset: Dataset) -> list[str]:
        before = dataset.column("before_unit")[-2000:]
        if len(before) < 20:
            return []
        x, y = before[:-1], before[1:]
        xc, yc = x - x.mean(0), y - y.mean(0)
        denom = np.sqrt((xc**2).sum(0) * (yc**2).sum(0))
        auto = np.divide((xc * yc).sum(0), denom, out=np.zeros(denom.shape), where=denom > 0)
        names = []
        for slot in dataset.layout.observables:
            if not slot.space.is_constant and auto[slot.columns].mean() > 0.5:
                names.append(slot.space.name)
        return names

    def _context_candidates(self, structure: ModelStructure, dataset: Dataset) -> list[ContextRef]:
        refs = []
        for name in self.stateful_observables(dataset):
            dim = dataset.layout.by_name[name].space.dim
            refs.append(ContextRef(name))
            if dim > 1:
                refs.extend(ContextRef(name, (d,)) for d in range(dim))
        have = set(structure.contexts)

        def overlaps(a: ContextRef, b: ContextRef) -> bool:
            return a.space == b.space and (a.dims is None or b.dims is None or bool(set(a.dims) & set(b.dims)))

        return [r for r in refs if not any(overlaps(r, c) for c in have)]

    @staticmethod
    def _swapped(
        current: ModelStructure, feature: str, dataset: Dataset, dims: tuple[int, ...] | None = None
    ) -> ModelStructure:
        """``current`` with policy ``feature`` (``dims`` of it): the old policy's own value
        leaves the contexts, the new one's enters (as a new model would have it)."""
        contexts = list(current.contexts)
        if feature != current.policy:
            contexts = [c for c in contexts if c.space != current.policy]
        if not dataset.layout.is_primitive(feature) and all(c.space != feature for c in contexts):
            contexts.append(ContextRef(feature))
        return current.with_policy(feature, dims).with_contexts(tuple(contexts))

    def _swap_candidates(self, current: ModelStructure, feature: str, dims, dataset: Dataset) -> list[ModelStructure]:
        """The swap as a new model would have it, and without the new policy's own value as context
        (a model that already looks at the object's offset needs no absolute robot position)."""
        full = self._swapped(current, feature, dataset, dims)
        lean = full.with_contexts(tuple(c for c in full.contexts if c.space != feature or c in current.contexts))
        if lean == full or not lean.contexts or full.fixed_contexts:
            return [full]  # a whole policy's own value is kept (ModelStructure.fixed_contexts)
        return [full, lean]

    def _refine(self, iteration, dataset, hierarchy, build) -> list[HierarchyEvent]:
        """Refine one model: of those that changed at their last refinement (refined again until
        they settle) and those due, the one judged longest ago.

        A model is due when its data grew by a quarter since it last settled and its outcome changed
        since: refining a settled model on the same data would only re-roll the noise, and rows where
        the outcome could not move (object 1 out of the room, its offset frozen) would talk a push
        model out of the context it pushes from. Unsettled models went first outright before; while
        new models kept arriving they took every update, and the robot, settled at 500 rows without
        its heading, waited until 1,400 for the refinement that adds it.
        """
        self._unsettled &= set(hierarchy.models)
        n = len(dataset)
        settled = {o: self._settled_at.get(o, (0, -1)) for o in hierarchy.models}
        eligible = [o for o in sorted(hierarchy.models) if o in self._unsettled
                    or (n >= 1.25 * settled[o][0] + 50 and self.changes_of(o, dataset) > settled[o][1])]
        if not eligible:
            return []
        outcome = min(eligible, key=lambda o: self._judged_at.get(o, 0))
        self._judged_at[outcome] = n
        with self._decision():
            return self._refine_model(iteration, dataset, hierarchy, build, outcome, hierarchy.models[outcome])

    def changes_of(self, outcome: str, dataset: Dataset) -> int:
        """Rows of D where ``outcome`` changed, counted incrementally (only new rows are read)."""
        upto, count = self._changes.get(outcome, (0, 0))
        n = len(dataset)
        if n < upto:  # another dataset: count afresh
            upto, count = 0, 0
        if n > upto:
            count += int(dataset.changed(outcome, slice(upto, n)).sum())
        self._changes[outcome] = (n, count)
        return count

    def _as_change(self, current: ModelStructure, base: float, dataset: Dataset):
        """An absolute model gives way to the same model predicting the change, when that gains ε.

        Creation may pick the value after the iteration (a position-controlled
        arm's hand) on a few hundred rows, before the context that makes the
        change predictable is found. Seed 14 created ``object1_offset <- wheels
        (absolute) | robot`` at 550, before the robot's heading was a context;
        no refinement could undo the choice, its offset models never brought
        the robot behind an object (test pushes 0.15), and the reward changed 7
        times in 5,000 iterations.
        """
        if not current.absolute:
            return None
        cand = replace(current, absolute=False)
        gain, n_rows, n_events = self.evaluate(cand, dataset)
        if gain > base + self.config.epsilon and self.accepts(gain, n_rows, n_events):
            return cand, gain, "predict_change"
        return None

    def _widened(self, current: ModelStructure, base: float, dataset: Dataset):
        """Some dimensions of a context space give way to the whole space when it does about as well
        (``base``: the current model's :meth:`skill`).

        Once one coordinate of the object's offset is in, the whole offset
        (where to stand to push) overlaps it and could never be added; a push
        model that sees one coordinate pushes badly (test pushes 0.1 instead of 0.4).
        """
        best = None
        for space in sorted({c.space for c in current.contexts if c.dims is not None}):
            kept = tuple(c for c in current.contexts if c.space != space)
            cand = current.with_contexts((*kept, ContextRef(space)))
            skill = self.skill(cand, dataset)
            if skill >= base - self.config.epsilon / 2 and (best is None or skill > best[1]):
                best = (cand, skill, "add_context")
        return best

    def _replaced(self, current: ModelStructure, base: float, dataset: Dataset, hierarchy: Hierarchy,
                  spaces: list[str]):
        """One context gives way to one of the whole ``spaces`` that helped most when added.

        A model created early on little data can hold a context that merely
        stands in for the right one (object 1 pushed with ``object2_offset[1]``
        and the nearest pillar, test pushes 0.07): adding the right one as a
        third context does not pay, as the neighbour search grows a dimension,
        and removing the wrong one alone loses. Replacing it must win by ε of
        :meth:`skill` (``base``: the current model's).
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
                skill = self.skill(cand, dataset)
                if skill > base + self.config.epsilon and (best is None or skill > best[1]):
                    best = (cand, skill, "replace_context")
        return best

    def _deeper_margin(self, base: float) -> float:
        """What a policy further from the primitives must add: ε, or 10 % of the gain when larger.
        A proxy (another object's offset, which moves exactly as the robot) explains an outcome
        about as well as the true parent; noise alone must not promote it."""
        return max(self.config.epsilon, 0.1 * abs(base))

    def _context_change(self, current: ModelStructure, base: float, dataset: Dataset, hierarchy: Hierarchy):
        """The best change of the model's form or contexts (judged by skill), and the model's own skill."""
        eps = self.config.epsilon
        best = self._as_change(current, base, dataset)
        # Contexts are judged by the skill of the whole model, policies by the gain (see skill()).
        own_skill = None
        if best is None:
            own_skill = self.skill(current, dataset)
            best = self._widened(current, own_skill, dataset)

        if best is None and len(current.contexts) < self.config.max_context_spaces + 1:
            # Whole spaces first; single dimensions only of the two whole spaces that helped most
            # (a dimension rarely helps when its whole space does not): ~16 evaluations, not ~30.
            candidates = self._context_candidates(current, dataset)
            whole_gain: dict[str, float] = {}  # skill with each whole space added

            def try_adding(ref: ContextRef) -> float | None:
                nonlocal best
                cand = current.with_contexts((*current.contexts, ref))
                if not hierarchy.acyclic_with(cand):
                    return None
                skill = self.skill(cand, dataset)
                # One dimension must beat its whole space by epsilon too: on a few hundred events
                # a k-NN score favours fewer dimensions by chance, and a push model that sees one
                # coordinate of the object's offset does not know where to stand (test pushes 0.1).
                needed = max(own_skill, whole_gain.get(ref.space, -np.inf) if ref.dims is not None else -np.inf) + eps
                if skill > needed and (best is None or skill > best[1]):
                    best = (cand, skill, "add_context")
                return skill

            for ref in candidates:
                if ref.dims is None and (gain := try_adding(ref)) is not None:
                    whole_gain[ref.space] = gain
            top_whole = sorted(whole_gain, key=lambda space: (whole_gain[space], space), reverse=True)[:2]
            promising = set(top_whole) | {c.space for c in current.contexts if c.dims is not None}
            for ref in candidates:
                if ref.dims is not None and ref.space in promising:
                    try_adding(ref)
            if best is None:
                best = self._replaced(current, base=own_skill, dataset=dataset, hierarchy=hierarchy,
                                      spaces=top_whole)
            if best is not None:
                cand = best[0]
                null = self.skill(cand, dataset, permute=cand.contexts.index(next(
                    c for c in cand.contexts if c not in current.contexts)))
                if best[1] - null <= eps:
                    best = None
        if best is None:
            for ref in current.contexts:
                if ref in current.fixed_contexts:
                    continue
                cand = current.with_contexts(tuple(c for c in current.contexts if c != ref))
                skill = self.skill(cand, dataset)
                if skill >= own_skill - eps / 2 and (best is None or skill > best[1]):
                    best = (cand, skill, "remove_context")
        return best, own_skill

    def _policy_swap(self, current: ModelStructure, base: float, dataset: Dataset, hierarchy: Hierarchy,
                     trust_screen: bool):
        """The best other policy for the model (judged by gain), or None. ``trust_screen``: skip the
        spaces whose creation screen fell under the threshold (taken while the outcome had no model,
        and not again); a model that no longer passes creation's test hears every policy
        (docs/engine.md, swap policy)."""
        outcome, eps, best = current.outcome, self.config.epsilon, None
        same_context: dict[ModelStructure, float] = {}
        # The spaces below the current policy that it screens off (the robot, for the object
        # that moves the reward): a swap must screen them off too. Object 1 may replace object 2,
        # but object 1's offset, which moves with the robot and so covers both objects' pushes
        # with a higher gain, may not.
        screened = [current.with_policy(space) for space in sorted(hierarchy.below(current.policy))
                    if self.is_direct_over(current, current.with_policy(space), dataset, hierarchy)]
        # A proxy goes back to a simpler space it restates, or to a direct parent above that space:
        # seed 9's r_spots <- object1_offset went to the robot for good, though all 25 reward
        # changes came with object 2 moving, which screens the robot off.
        restated = [current.with_policy(space, dims) for space in self.controllable(dataset, hierarchy)
                    if hierarchy.parsimony_key(space) < hierarchy.parsimony_key(current.policy)
                    for dims in self.policy_options(space, dataset)
                    if self.is_proxy(current, current.with_policy(space, dims), dataset)]

        def over_restated(option: ModelStructure) -> bool:
            return any(self.is_direct_over(option, r, dataset, hierarchy) for r in restated)

        for feature in self.controllable(dataset, hierarchy):
            if feature == current.outcome:
                continue
            simpler = hierarchy.parsimony_key(feature) < hierarchy.parsimony_key(current.policy)
            deeper = hierarchy.depth(feature) > hierarchy.depth(current.policy)
            score = self._screen.get((outcome, feature))
            if trust_screen and score is not None and score[1] <= self.config.statistics.screen_threshold and not (
                deeper and self.is_direct_over(current.with_policy(feature), current, dataset, hierarchy)
            ) and not over_restated(current.with_policy(feature)):
                continue  # the screen's verdict, unless the data say this space screens the current one off
            for dims in self.policy_options(feature, dataset):
                if (feature, dims) == (current.policy, current.policy_dims):
                    continue
                # Whether a policy restates another depends on the policies alone, not on the
                # contexts: judged once per policy option, for all its swap candidates.
                option = current.with_policy(feature, dims)
                if simpler and self.is_direct_over(current, option, dataset, hierarchy):
                    continue  # the current policy is the direct parent: never back to the indirect one
                direct = deeper and self.is_direct_over(option, current, dataset, hierarchy)
                if screened and not all(self.is_direct_over(option, s, dataset, hierarchy) for s in screened):
                    continue  # the current policy is a direct parent: only another direct one may replace it
                if not direct and ((deeper and self.is_proxy(option, current, dataset)) or (
                    not simpler and self.proxy_source(option, dataset, hierarchy) is not None
                )):
                    continue  # a restatement (of the current policy, or of any space below) never wins
                back_to_source = option in restated or over_restated(option)
                for cand in self._swap_candidates(current, feature, dims, dataset):
                    if not hierarchy.acyclic_with(cand):
                        break
                    gain, rows_c, events_c = self.evaluate(cand, dataset)
                    # Judge the policy, not the context it brings along: the current policy
                    # is also scored with the candidate's contexts.
                    same = current.with_contexts(cand.contexts)
                    if same not in same_context:
                        same_context[same] = base if same == current else self.evaluate(same, dataset)[0]
                    ref = max(base, same_context[same])
                    needed = ref - eps / 2 if simpler or direct else ref + (self._deeper_margin(ref) if deeper else eps)
                    if back_to_source:
                        needed = -np.inf  # the current policy restates this one: go back to the source
                    if gain > needed and self.accepts(gain, rows_c, events_c) and (best is None or gain > best[1]):
                        best = (cand, gain, "swap_policy")
        return best

    def _refine_model(self, iteration, dataset, hierarchy, build, outcome, model) -> list[HierarchyEvent]:
        current = model.structure
        base, n_rows, n_events = self.evaluate(current, dataset)
        controllable = self.config.policies == "controllable"
        source = self.proxy_source(current, dataset, hierarchy) if controllable else None
        if source is not None and hierarchy.acyclic_with(source):
            gain, rows_s, events_s = self.evaluate(source, dataset)
            if self.accepts(gain, rows_s, events_s):  # a proxy goes back to the space it restates first
                return [self._adopt(iteration, hierarchy, build, outcome, source, gain, "swap_policy",
                                    current.label, base, n_rows)]
        # A model that no longer passes creation's test has a policy problem before a context one:
        # it looks for another policy first, so changes of context cannot keep pre-empting the swap.
        dead = controllable and not self.accepts(base, n_rows, n_events)
        best = self._policy_swap(current, base, dataset, hierarchy, trust_screen=False) if dead else None
        own_skill = None
        if best is None:
            best, own_skill = self._context_change(current, base, dataset, hierarchy)
        if best is None and controllable and not dead:
            best = self._policy_swap(current, base, dataset, hierarchy, trust_screen=True)
        hierarchy.gains[outcome] = base
        if best is None:
            self._unsettled.discard(outcome)
            self._settled_at[outcome] = (len(dataset), self.changes_of(outcome, dataset))
            return []
        cand, score, action = best
        if action in ("swap_policy", "predict_change"):
            return [self._adopt(iteration, hierarchy, build, outcome, cand, score, action, current.label, base, n_rows)]
        # A context change is logged with the skills that decided it; H keeps the new model's gain.
        event = self._adopt(iteration, hierarchy, build, outcome, cand, score, action, current.label, own_skill, n_rows)
        hierarchy.gains[outcome] = self.evaluate(cand, dataset)[0]
        return [event]
