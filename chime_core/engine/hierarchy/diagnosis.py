"""Why H is as it is: the rule of the update that keeps each unexplained outcome unexplained.

For an observable without a model, or with a model other than the one its
world declares true (:class:`~chime_core.interfaces.GroundTruth`), the
diagnosis asks the update's own questions of D as it stands, in the order the
update asks them: did the outcome change, often enough for a model; which
policy spaces pass the screen; which candidate structures pass creation's
test, and by how much the others miss it; whether the no-cycle rule, the
shuffled-policy null or the proxy rule stops the best one; and, for a model
other than the declared one, how the declared policy scores against it and
what keeps a swap from taking it.

It works on a copy of the updater, so the run is untouched and the same
learner always gets the same diagnosis. The verdicts are those of the rules
as they stand now; what decided an earlier change is in the run's events,
which the diagnosis lists beside them.
"""

from __future__ import annotations

import copy
from dataclasses import asdict, dataclass, field, replace
from typing import Any

import networkx as nx
import numpy as np

from chime_core.engine.config import HierarchyConfig
from chime_core.engine.dataset import Dataset
from chime_core.engine.hierarchy.candidates import EVENTS, FLOOR, ROWS, Candidate, deeper_margin
from chime_core.engine.hierarchy.creation import NULL_TRIALS
from chime_core.engine.hierarchy.events import HierarchyEvent
from chime_core.engine.hierarchy.structure import Hierarchy
from chime_core.engine.hierarchy.updater import MIN_ROWS, HierarchyUpdater
from chime_core.engine.hierarchy.variants import controllable, creation_candidates, swap_candidates
from chime_core.engine.model import ModelStructure
from chime_core.interfaces import GroundTruth

__all__ = [
    "CandidateCheck",
    "Diagnosis",
    "OutcomeDiagnosis",
    "Rule",
    "diagnose",
]

#: Policy spaces shown per outcome, by screen score, when none passes the screen.
SHOWN_SCREEN = 3
#: Candidate structures shown per outcome, nearest to passing first.
SHOWN_CANDIDATES = 4


class Rule:
    """The rules of the update a diagnosis can name as the one that decided."""

    CONSTANT = "constant"  # a space whose bounds are one point never changes
    NEVER_CHANGED = "never changed"
    FEW_CHANGES = "too few changes"  # fewer rows where it changed than statistics.min_events
    NOT_UPDATED = "no update yet"  # D is too short, or the hierarchy update is off
    SCREEN = "screen"  # no policy space passes the distance-correlation screen
    FLOOR = FLOOR  # the best candidate's gain does not reach β or chance's level
    FEW_EVENTS = EVENTS  # the candidate's scored rows hold too few changes of the outcome
    FEW_ROWS = ROWS  # the candidate's policy was used on too few rows
    NO_CYCLE = "no-cycle"  # the candidate would close a cycle in H
    NULL = "shuffled-policy null"  # the gain does not beat the same model with its policy shuffled
    PENDING = "passes now"  # the update would take it: the schedule waits for new evidence
    NO_POLICY_MODEL = "policy has no model"  # the declared policy is an observable with no model yet
    SWAP = "swap margin"  # the declared policy does not beat the current one by what a swap needs
    SWAP_RULE = "swap rule"  # a proxy or direct-parent rule keeps the declared policy from replacing it
    EXPECTED = "as declared"


@dataclass(frozen=True)
class CandidateCheck:
    """One candidate structure, scored on D as creation (or a swap) scores it."""

    structure: str  # its label
    gain: float | None  # None: not scored (it would close a cycle)
    floor: float | None  # the gain it must reach on its rows
    rows: int
    events: int  # rows of its scored sample where the outcome changed
    verdict: str  # a :class:`Rule`, or "passes"
    detail: str = ""  # the cycle it would close, for a no-cycle verdict


@dataclass(frozen=True)
class OutcomeDiagnosis:
    """What keeps one outcome from its declared (or any) model, and the evidence."""

    outcome: str
    situation: str  # "no model", "not the declared model", "model of a distractor", "uses a distractor"
    model: str | None  # the current model's label
    declared: tuple[str, ...]  # the declared policy spaces (ground truth), if any
    rule: str  # the :class:`Rule` that decides
    reason: str  # one sentence saying it with the figures
    changes: int  # rows of D where the outcome changed
    min_events: int
    screen: tuple[tuple[str, float], ...] = ()  # (policy space, score), best first
    screen_threshold: float = 0.0
    candidates: tuple[CandidateCheck, ...] = ()
    history: tuple[str, ...] = ()  # the run's events for this outcome, oldest first

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)


@dataclass(frozen=True)
class Diagnosis:
    """The diagnosis of a learner's hierarchy: one entry per unexplained outcome."""

    iteration: int
    rows: int
    models: tuple[str, ...]  # the labels of H's models
    declared: tuple[str, ...]  # the declared edges, as "outcome <- policy | policy"
    exact: bool | None  # every declared edge found and no distractor used (None: no ground truth)
    outcomes: tuple[OutcomeDiagnosis, ...]
    #: observables with no model that the world declares distractors, or constants: as they should be
    quiet: tuple[str, ...] = field(default_factory=tuple)

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)


def diagnose(updater: HierarchyUpdater, dataset: Dataset, hierarchy: Hierarchy, events: list[HierarchyEvent],
             iteration: int, truth: GroundTruth | None = None) -> Diagnosis:
    """The diagnosis of ``hierarchy`` learnt on ``dataset``; ``updater`` is copied, never changed."""
    judge = _Judge(copy.deepcopy(updater), dataset, hierarchy, events)
    layout = dataset.layout
    distractors = truth.distractors if truth is not None else frozenset()
    results: list[OutcomeDiagnosis] = []
    quiet: list[str] = []
    for slot in layout.observables:
        name = slot.space.name
        model = hierarchy.models.get(name)
        edge = truth.edge(name) if truth is not None else None
        if model is None:
            if name in distractors or (slot.space.is_constant and edge is None):
                quiet.append(name)
            elif truth is not None and edge is None and name in truth.legitimate_extra:
                continue  # neither required nor an error
            else:
                results.append(judge.no_model(name, edge.policies if edge else ()))
            continue
        structure = model.structure
        used = {structure.policy, *(c.space for c in structure.contexts)} & distractors
        if name in distractors:
            results.append(judge.unwanted(name, "model of a distractor"))
        elif used:
            results.append(judge.unwanted(name, f"uses a distractor ({', '.join(sorted(used))})"))
        elif edge is not None and structure.policy not in edge.policies:
            results.append(judge.not_declared(name, edge.policies))
    exact = None
    if truth is not None:
        exact = not results and all(e.outcome in hierarchy.models for e in truth.edges)
    declared = tuple(f"{e.outcome} <- {' or '.join(e.policies)}" for e in truth.edges) if truth is not None else ()
    return Diagnosis(iteration, len(dataset), tuple(m.structure.label for m in hierarchy.models.values()),
                     declared, exact, tuple(results), tuple(quiet))


class _Judge:
    """Asks the update's questions about one outcome at a time, on the updater's copy."""

    def __init__(self, updater: HierarchyUpdater, dataset: Dataset, hierarchy: Hierarchy,
                 events: list[HierarchyEvent]) -> None:
        self.updater = updater
        self.config: HierarchyConfig = updater.config
        self.dataset = dataset
        self.hierarchy = hierarchy
        self.events = events

    # -- the pieces ---------------------------------------------------------------------
    def history(self, outcome: str) -> tuple[str, ...]:
        def line(e: HierarchyEvent) -> str:
            before = f" (was {e.previous}, {e.previous_gain:.3f})" if e.previous and e.previous_gain is not None else ""
            return f"{e.iteration}: {e.action} {e.model}, gain {e.gain:.3f}{before}"
        return tuple(line(e) for e in self.events if e.outcome == outcome)

    def changes(self, outcome: str) -> int:
        return int(self.dataset.changed(outcome).sum())

    def screen(self, outcome: str) -> list[tuple[str, float]]:
        """The screen score of every controllable space for ``outcome``, best first."""
        scores = []
        for feature in controllable(self.config.policies, self.dataset, self.hierarchy):
            if feature == outcome:
                continue
            score = self.updater.screen.pairs(self.dataset, [outcome], feature).get(outcome)
            if score is not None:
                scores.append((feature, float(score)))
        return sorted(scores, key=lambda fs: -fs[1])

    def cycle(self, structure: ModelStructure) -> str:
        """The cycle ``structure`` would close in H, as ``a -> b -> a``, with the models that make it."""
        others = [s for s in self.hierarchy.structures() if s.outcome != structure.outcome]
        graph = self.hierarchy.graph([*others, structure])
        try:
            edges = nx.find_cycle(graph)
        except nx.NetworkXNoCycle:
            return ""
        path = " -> ".join([edges[0][0], *(v for _, v in edges)])
        models = {graph.edges[u, v]["model"] for u, v in edges}
        through = sorted(models - {structure.label})
        return f"{path} (through {'; '.join(through)})" if through else path

    def check(self, structure: ModelStructure) -> CandidateCheck:
        """``structure`` scored as creation scores it, with the first test it fails."""
        if not self.hierarchy.acyclic_with(structure):
            return CandidateCheck(structure.label, None, None, 0, 0, Rule.NO_CYCLE, self.cycle(structure))
        evaluator = self.updater.evaluator
        gain, rows, events = evaluator.evaluate(structure, self.dataset)
        verdict = evaluator.failed_test(gain, rows, events) or "passes"
        return CandidateCheck(structure.label, float(gain), float(evaluator.floor(rows)), int(rows), int(events),
                              verdict)

    def checks(self, outcome: str, features: list[str]) -> list[CandidateCheck]:
        """Every creation form of each of ``features``, nearest to passing first."""
        found = [self.check(s) for f in features for s in creation_candidates(outcome, f, self.dataset)]
        return sorted(found, key=_nearness)

    # -- the situations -----------------------------------------------------------------
    def no_model(self, outcome: str, declared: tuple[str, ...]) -> OutcomeDiagnosis:
        """Why ``outcome`` has no model: the first of creation's tests it fails."""
        stats = self.config.statistics
        space = self.dataset.layout.by_name[outcome].space
        n, changes = len(self.dataset), self.changes(outcome)
        base = OutcomeDiagnosis(outcome=outcome, situation="no model", model=None, declared=declared, rule="",
                                reason="", changes=changes, min_events=stats.min_events,
                                history=self.history(outcome), screen_threshold=stats.screen_threshold)
        if space.is_constant:
            return replace(base, rule=Rule.CONSTANT, reason="its bounds are one point: it can never change")
        if changes == 0:
            return replace(base, rule=Rule.NEVER_CHANGED,
                           reason=f"it never changed in {n} rows: nothing the learner did moved it (more "
                                  "iterations, or a world where some action changes it)")
        if changes < stats.min_events:
            return replace(base, rule=Rule.FEW_CHANGES,
                           reason=f"it changed on {changes} of {n} rows; creating a model needs "
                                  f"{stats.min_events} (statistics.min_events): more iterations, or "
                                  "exploration that moves it more")
        if len(self.dataset) < MIN_ROWS or not self.config.enabled:
            return replace(base, rule=Rule.NOT_UPDATED, reason="the hierarchy update has not run on these data")
        with self.updater.evaluator.decision():
            return self._no_model_scored(outcome, base)

    def _no_model_scored(self, outcome: str, base: OutcomeDiagnosis) -> OutcomeDiagnosis:
        threshold = self.config.statistics.screen_threshold
        screen = self.screen(outcome)
        passing = [f for f, s in screen if s > threshold]
        shown = tuple(screen[: max(SHOWN_SCREEN, len(passing))])
        features = passing or [f for f, _ in screen[:SHOWN_SCREEN]]
        checks = self.checks(outcome, features)
        base = replace(base, screen=shown, candidates=tuple(checks[:SHOWN_CANDIDATES]))
        if not passing:
            best = f"the best, {screen[0][0]}, scores {screen[0][1]:.3f}" if screen else "no space was screened"
            return replace(base, rule=Rule.SCREEN,
                           reason=f"no policy space passes the screen (distance correlation above "
                                  f"{threshold:g}, statistics.screen_threshold): {best}")
        if not any(c.verdict == "passes" for c in checks):
            nearest = checks[0]
            return replace(base, rule=nearest.verdict, reason=_miss_reason(nearest, self.config))
        creation = self.updater.creation
        chosen: Candidate | None = creation.best(outcome, passing, self.dataset, self.hierarchy)
        if chosen is None:
            passed = next(c for c in checks if c.verdict == "passes")
            return replace(base, rule=Rule.NULL,
                           reason=f"{passed.structure} passes creation's test (gain {passed.gain:.3f}), but "
                                  "does not beat the same model with its policy shuffled by the floor: on these "
                                  "rows its gain may be luck")
        failed = self.updater.retries.last_failure(outcome)
        wait = (f"; the last attempt failed on {failed[0]} rows with {failed[1]} changes, and the next waits for "
                "more of either" if failed else "")
        return replace(base, rule=Rule.PENDING,
                       reason=f"{chosen.structure.label} passes every test now (gain {chosen.score:.3f}): "
                              f"a later update creates it{wait}")

    def not_declared(self, outcome: str, declared: tuple[str, ...]) -> OutcomeDiagnosis:
        """Why ``outcome``'s model acts through another policy than the declared one."""
        model = self.hierarchy.models[outcome]
        current = model.structure
        stats = self.config.statistics
        base = OutcomeDiagnosis(outcome=outcome, situation="not the declared model", model=current.label,
                                declared=declared, rule="", reason="", changes=self.changes(outcome),
                                min_events=stats.min_events, history=self.history(outcome),
                                screen_threshold=stats.screen_threshold)
        usable = set(controllable(self.config.policies, self.dataset, self.hierarchy))
        missing = [p for p in declared if p not in usable]
        if len(missing) == len(declared):
            return replace(base, rule=Rule.NO_POLICY_MODEL,
                           reason=f"the declared policy {' or '.join(missing)} has no model, so it "
                                  "cannot serve as a policy yet (see its own entry)")
        with self.updater.evaluator.decision():
            return self._not_declared_scored(outcome, current, [p for p in declared if p in usable], base)

    def _not_declared_scored(self, outcome: str, current: ModelStructure, declared: list[str],
                             base: OutcomeDiagnosis) -> OutcomeDiagnosis:
        evaluator = self.updater.evaluator
        current_gain = float(evaluator.evaluate(current, self.dataset).gain)
        forms = [s for p in declared for s in swap_candidates(current, p, None, self.dataset)]
        checks = sorted((self.check(s) for s in forms), key=_nearness)
        base = replace(base, candidates=tuple(checks[:SHOWN_CANDIDATES]))
        if all(c.verdict == Rule.NO_CYCLE for c in checks):
            return replace(base, rule=Rule.NO_CYCLE,
                           reason=f"{checks[0].structure} would close a cycle, {checks[0].detail}: "
                                  "H stays acyclic, so the model already there keeps its place")
        swap = self.updater.swaps.best_swap(current, current_gain, self.dataset, self.hierarchy, trust_screen=False)
        if swap is not None and swap.structure.policy in declared:
            return replace(base, rule=Rule.PENDING,
                           reason=f"a swap to {swap.structure.label} passes now (gain {swap.score:.3f} "
                                  f"against {current_gain:.3f}): the model's next refinement takes it")
        scored = [c for c in checks if c.gain is not None]
        best = max(scored, key=lambda c: c.gain or 0.0)
        blocked = self.updater.swaps.blocking_rule(current, current_gain, _structure_of(best, forms),
                                                   self.dataset, self.hierarchy)
        if blocked is not None:
            return replace(base, rule=Rule.SWAP_RULE, reason=f"{best.structure}: {blocked}")
        margin = deeper_margin(current_gain, self.config.epsilon)
        if best.verdict != "passes":
            return replace(base, rule=best.verdict, reason=_miss_reason(best, self.config))
        return replace(base, rule=Rule.SWAP,
                       reason=f"{best.structure} gains {best.gain:.3f} against the current model's "
                              f"{current_gain:.3f}: a swap needs more than the current gain plus ε "
                              f"({self.config.epsilon:g}), or plus {margin:.3f} for a policy further from the "
                              "primitives, or within ε/2 for a simpler one")

    def unwanted(self, outcome: str, situation: str) -> OutcomeDiagnosis:
        """A model that builds on a distractor: the evidence it stands on now."""
        model = self.hierarchy.models[outcome]
        stats = self.config.statistics
        with self.updater.evaluator.decision():
            check = self.check(model.structure)
            null = max(self.updater.evaluator.evaluate(model.structure, self.dataset, permute_policy=True,
                                                        trial=t).gain for t in range(NULL_TRIALS))
        reason = (f"its model scores a gain of {check.gain:.3f} on {check.rows} rows (floor {check.floor:.3f}); with "
                  f"its policy shuffled, {null:.3f}: models are never removed, so a lucky creation stays")
        return OutcomeDiagnosis(outcome=outcome, situation=situation, model=model.structure.label, declared=(),
                                rule=check.verdict, reason=reason, changes=self.changes(outcome),
                                min_events=stats.min_events, candidates=(check,), history=self.history(outcome),
                                screen_threshold=stats.screen_threshold)


def _structure_of(check: CandidateCheck, forms: list[ModelStructure]) -> ModelStructure:
    return next(s for s in forms if s.label == check.structure)


def _nearness(check: CandidateCheck) -> tuple[int, float]:
    """Sort key: passing first, then by how far the gain is from its floor; unscored (cycles) last."""
    if check.gain is None or check.floor is None:
        return (2, 0.0)
    return (0 if check.verdict == "passes" else 1, -(check.gain - check.floor))


def _miss_reason(check: CandidateCheck, config: HierarchyConfig) -> str:
    """One sentence: by how much ``check`` misses the test it fails."""
    stats = config.statistics
    if check.verdict == Rule.NO_CYCLE:
        return f"{check.structure} would close a cycle, {check.detail}"
    if check.verdict == Rule.FEW_ROWS:
        return (f"the nearest candidate, {check.structure}, has {check.rows} rows; a model needs "
                f"{stats.min_samples} (statistics.min_samples)")
    if check.verdict == Rule.FEW_EVENTS:
        return (f"the nearest candidate, {check.structure}, sees the outcome change on {check.events} of its "
                f"{check.rows} scored rows; a model needs {stats.min_events} (statistics.min_events)")
    gain, floor = float(check.gain or 0.0), float(check.floor or 0.0)
    chance = stats.chance_scale / np.sqrt(max(check.rows, 1))
    which = "β (beta)" if config.beta >= chance else f"chance's level on {check.rows} rows"
    return (f"the nearest candidate, {check.structure}, gains {gain:.3f} over its contexts alone; a model needs "
            f"{floor:.3f} ({which}): the policy does not predict the outcome's change better than its context does")
