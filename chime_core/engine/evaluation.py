"""The testbench: competence on goals the learner did not choose (paper Fig. 4, bottom).

A test case is a start state and a goal for one outcome space, both fixed by
``evaluation.seed`` so every run of a study is scored on the same cases
(``start='current'`` instead starts every case from a copy of the run's world
as it is at the evaluation — goals still seeded — so that a change the world
made during the run shows in the scores). A
case is *really executed* through the hierarchy — planning, decomposition,
context planning, closed loop — but on a separate environment instance and on
deep copies of the models and the planner, so an evaluation never moves the
run's world, its dataset or any generator it draws from.

Goals come from the environment when it knows what a meaningful test is
(``env.test_goal(outcome, rng)``: goals of the sizes its own tasks have);
otherwise a random change of size ``goal_radius``.

A case the world cuts short by changing on its own while primitives were left
(a periodic reset of the world inside a ``step_budget`` longer than its period)
is counted as ``interrupted`` in the record, and warned about once for cases
from reset states: ``evaluation.environment`` can switch the reset off for
the testbench (a case from the run's current world starts wherever the run is
in its period, and must keep the run's parameters).
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from chime_core.engine.config import TestingExecution
from chime_core.engine.dataset import Dataset
from chime_core.engine.execution import Executor, Exploiting
from chime_core.engine.hierarchy import Hierarchy
from chime_core.engine.layout import SpaceLayout
from chime_core.engine.testbench_pool import FrozenCopy, map_cases
from chime_core.errors import SpecError
from chime_core.interfaces import CompetenceMeasure, Environment, Planner

__all__ = ["Episode", "TestCase", "Testbench"]


@dataclass(frozen=True)
class TestCase:
    """Where a test starts and the normalised value of the outcome it asks for."""

    __test__ = False  # not a pytest class

    outcome: str
    state: Any
    goal: np.ndarray


@dataclass
class Episode:
    """One executed test case, kept for pictures (a drawable world with the trajectory)."""

    outcome: str
    goal: np.ndarray  # absolute target in the outcome space's units
    observations: list[np.ndarray] = field(default_factory=list)
    primitives: list[tuple[str, np.ndarray]] = field(default_factory=list)
    env_state: Any = None
    reached: bool = False
    competence: float = 0.0
    interrupted: bool = False  # the world changed on its own before the budget was spent

    def as_dict(self, iteration: int) -> dict[str, Any]:
        return {
            "iteration": iteration,
            "model": self.outcome,
            "goal": self.goal,
            "observations": np.array(self.observations),
            "primitives": self.primitives,
            "env_state": self.env_state,
            "reached": self.reached,
            "competence": self.competence,
            "interrupted": self.interrupted,
        }


class Testbench:
    """Fixed seeded test cases per outcome space, and their execution on copies."""

    __test__ = False
    #: What executes a case: an :class:`Executor` subclass may trace it (``benchmarks/push_budget.py``).
    executor_class: type[Executor] = Executor

    def __init__(
        self,
        env: Environment,
        layout: SpaceLayout,
        competence: CompetenceMeasure,
        execution: TestingExecution,
        *,
        goals: int,
        seed: int,
        outcomes: list[str] | None,
        goal_radius: float,
        start: str = "reset",
        workers: int = 1,
    ):
        self.env = env  # its own instance, never the run's
        observed = [(sp.name, sp.dim) for sp in (*env.primitive_spaces, *env.observable_spaces)]
        if observed != [(slot.space.name, slot.space.dim) for slot in (*layout.primitives, *layout.observables)]:
            raise SpecError(
                "the testbench's environment has other spaces than the run's; evaluation.environment may change "
                "behaviour such as reset_every, not what is observed or commanded"
            )
        self.layout, self.competence = layout, competence
        self.execution = execution
        self.goals, self.seed, self.goal_radius = goals, seed, goal_radius
        self.outcomes = outcomes
        self.start = start
        self.workers = workers  # processes the cases run on (the scores do not depend on it)
        self._warned = False
        self._cases: dict[str, list[TestCase]] = {}
        for name in outcomes or []:
            if name not in layout.by_name or layout.is_primitive(name):
                observables = ", ".join(s.space.name for s in layout.observables[:12])
                raise ValueError(f"evaluation.models names {name!r}, which is not an observable space; "
                                 f"observables are: {observables}, ...")

    def tested(self, hierarchy: Hierarchy) -> list[str]:
        """The outcome spaces scored now: the configured ones, else truth, else every model."""
        if self.outcomes is not None:
            return list(self.outcomes)
        truth = getattr(self.env, "ground_truth", None)
        if callable(truth):
            return [edge.outcome for edge in truth().edges]
        return sorted(hierarchy.models)

    # -- cases ------------------------------------------------------------------------
    def cases(self, outcome: str) -> list[TestCase]:
        if outcome not in self._cases:
            self._cases[outcome] = self._make_cases(outcome)
        return self._cases[outcome]

    def _make_cases(self, outcome: str, current: Any = None, iteration: int = 0) -> list[TestCase]:
        """Seeded cases: from reset states, or (``current`` given) all from that state of the world."""
        index = self.layout.by_name[outcome].index
        key = [self.seed, index] if current is None else [self.seed, index, iteration]
        rng = np.random.default_rng(np.random.SeedSequence(key))
        env, space = self.env, self.layout.by_name[outcome].space
        proposer = getattr(env, "test_goal", None)
        cases = []
        for _ in range(self.goals):
            if current is None:
                env.reset(int(rng.integers(2**31)))
            else:
                env.set_state(current)
            obs_unit = self.layout.normalise_observation(env.observe())
            start = obs_unit[self.layout.by_name[outcome].columns]
            goal_value = proposer(outcome, rng) if callable(proposer) else None
            if goal_value is None:
                goal = self._random_goal(outcome, start, rng)
            else:
                goal = (np.asarray(goal_value, dtype=float) - space.lows) / np.where(space.range > 0, space.range, 1.0)
            cases.append(TestCase(outcome, env.get_state(), goal))
        return cases

    def _random_goal(self, outcome: str, start: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        direction = rng.normal(size=len(start))
        direction /= max(float(np.linalg.norm(direction)), 1e-12)
        goal = start + direction * self.goal_radius * rng.uniform(0.5, 1.0)
        return self.layout.wrap_value(goal, outcome, clip=True)

    # -- execution ------------------------------------------------------------------------
    def evaluate(
        self, iteration: int, hierarchy: Hierarchy, planner: Planner, current: Any = None
    ) -> tuple[dict[str, Any], list[Episode]]:
        """Score every tested outcome; returns the record and one recorded episode per model.

        ``current`` is a snapshot of the run's world, used when cases start from it (``start='current'``).
        Every case starts from the same copy of ``hierarchy`` and ``planner`` (predictions may draw from
        a model's generator), so the cases are independent and run on ``workers`` processes with the
        scores of a serial run. ``hierarchy`` is tested as given: the learner gives the copy its tests act
        with (:func:`chime_core.engine.exploiting_copy.exploiting_copy`, :meth:`Learner.score`).
        """
        frozen = FrozenCopy(hierarchy, planner)
        tested = self.tested(hierarchy)
        cases = {
            outcome: self.cases(outcome) if self.start == "reset" else self._make_cases(outcome, current, iteration)
            for outcome in tested if outcome in hierarchy.models
        }
        jobs = [(case, i) for outcome_cases in cases.values() for i, case in enumerate(outcome_cases)]
        done = iter(map_cases(lambda job: self._run_frozen(frozen, iteration, *job), jobs, self.workers))
        record: dict[str, Any] = {"iteration": iteration, "models": {}}
        episodes = []
        scores = []
        for outcome in tested:
            if outcome not in hierarchy.models:
                record["models"][outcome] = {"competence": 0.0, "goals": 0, "present": False, "reached": 0,
                                             "interrupted": 0}
                scores.append(0.0)
                continue
            outcome_episodes = [next(done) for _ in cases[outcome]]
            values = [episode.competence for episode in outcome_episodes]
            reached = sum(episode.reached for episode in outcome_episodes)
            interrupted = sum(episode.interrupted for episode in outcome_episodes)
            episodes.append(outcome_episodes[0])
            mean = float(np.mean(values))
            record["models"][outcome] = {"competence": round(mean, 4), "goals": len(values), "present": True,
                                         "reached": reached, "interrupted": interrupted}
            scores.append(mean)
            self._warn_interrupted(outcome, interrupted, len(values))
        record["mean"] = round(float(np.mean(scores)), 4) if scores else 0.0
        return record, episodes

    def _run_frozen(self, frozen: FrozenCopy, iteration: int, case: TestCase, i: int) -> Episode:
        """:meth:`run_case` on a fresh copy of the models and planner frozen at the start of the evaluation."""
        models, planner = frozen.thaw()
        return self.run_case(case, models, planner, iteration, i)

    def _warn_interrupted(self, outcome: str, interrupted: int, total: int) -> None:
        if interrupted == 0 or self._warned or self.start != "reset":  # a 'current' case starts mid-period
            return
        self._warned = True
        warnings.warn(
            f"testbench: {interrupted} of {total} {outcome} test cases were cut short by the environment "
            f"changing on its own (a periodic reset?) before their step_budget of {self.execution.step_budget} "
            "was spent; they are scored where they got. evaluation.environment changes the testbench's own "
            "environment (e.g. in the room of the paper, {reset_every: 0} turns its reset off).",
            stacklevel=3,
        )

    def run_case(self, case: TestCase, models: Hierarchy, planner: Planner, iteration: int, i: int) -> Episode:
        """Execute ``case`` on the testbench's own environment with ``models`` and ``planner`` (copies the caller
        owns: :meth:`evaluate` makes them) and return its scored episode. The executor's generator is seeded
        by the run's seed, ``iteration``, the outcome and the case's index ``i``: a case replays exactly."""
        env = self.env
        env.set_state(case.state)
        outcome_index = self.layout.by_name[case.outcome].index
        rng = np.random.default_rng(np.random.SeedSequence([self.seed, iteration, outcome_index, i]))
        executor = self.executor_class(env, self.layout, Dataset(self.layout, capacity=64), models, planner,
                                       self.execution, rng, on_iteration=lambda row: None,
                                       strategy=Exploiting(free_tolerance=self.execution.contexts.free_tolerance))
        space = self.layout.by_name[case.outcome].space
        episode = Episode(case.outcome, space.lows + case.goal * space.range, [executor.obs.copy()],
                          env_state=case.state)
        def record(name: str, value: np.ndarray, after: np.ndarray) -> None:
            episode.primitives.append((name, value.copy()))
            episode.observations.append(after.copy())

        executor.trajectory_hook = record
        executor.budget = self.execution.step_budget
        result = executor.pursue(models.models[case.outcome], case.goal)
        episode.reached = result.success
        episode.interrupted = executor.jumped and executor.budget > 0
        achieved = result.reached_nearest_goal  # a periodic dimension past its wrap is not a whole period off
        episode.competence = float(np.clip(self.competence.goal_competence(result.goal, achieved), 0.0, 1.0))
        return episode
