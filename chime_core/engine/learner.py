"""The CHIME exploration loop (paper §III-C, Fig. 2).

Each episode is ε-greedy: with probability p2 (or while H is empty) a random
policy — a random controllable feature space and a random value in it, a
primitive executed directly or an observable target pursued through its
model — otherwise a goal-oriented episode: a model chosen by interest, a goal
from its interest model, pursued through the hierarchy. After every
iteration the models learn from the new row; the interest models learn from
the competence of every goal; every ``hierarchy.every`` iterations the
hierarchy is updated (Algorithm 1), between episodes.

What the learner does is told to its observers
(:class:`~chime_core.engine.observers.RunObserver`): every iteration, every
change of the hierarchy, every testbench evaluation. They are not part of
its state: neither pickled nor copied with it.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from chime_core.engine.config import LearnerConfig
from chime_core.engine.curiosity import FrontierAssociation
from chime_core.engine.dataset import Dataset
from chime_core.engine.evaluation import Episode, Testbench
from chime_core.engine.execution import Executor, Exploring, PursuitResult
from chime_core.engine.exploiting_copy import exploiting_copy
from chime_core.engine.goals import GoalAttempt, PolicyAnswer, change_to_unit, value_to_unit
from chime_core.engine.hierarchy import Hierarchy, HierarchyEvent, HierarchyUpdater
from chime_core.engine.layout import SpaceLayout
from chime_core.engine.model import LearnedModel, ModelStructure
from chime_core.engine.model_factory import ModelFactory
from chime_core.engine.observers import RunObserver
from chime_core.errors import ChimeError
from chime_core.interfaces import CompetenceMeasure, Environment, Planner

__all__ = ["Learner"]


def _seed_int(seq: np.random.SeedSequence) -> int:
    return int(seq.generate_state(1, dtype=np.uint32)[0])


class Learner:
    """Runs CHIME on the components it is handed.

    The learner builds nothing from a spec: the composition root
    (:func:`chime_core.experiment.compose.build_learner`) makes the
    environment, the competence measure, the planner, the factory of new
    models and the testbench, and hands them over. ``seed`` is the root of
    every generator the learner draws from; the environment is reset from it.
    ``iterations`` is the exploration budget; the testbench, when there is
    one, scores the hierarchy every ``evaluate_every`` iterations and at the end.

    ``observers`` (:class:`~chime_core.engine.observers.RunObserver`) are told of
    every iteration, hierarchy event and evaluation; :meth:`add_observer` attaches one.
    """

    def __init__(
        self,
        environment: Environment,
        *,
        competence: CompetenceMeasure,
        planner: Planner,
        models: ModelFactory,
        config: LearnerConfig,
        seed: int,
        iterations: int,
        testbench: Testbench | None = None,
        evaluate_every: int = 0,
    ):
        self.config = config
        self.iterations = iterations
        self.models = models
        root = np.random.SeedSequence(seed)
        env_seq, loop_seq, hier_seq, exec_seq, self._model_seq = root.spawn(5)
        self.env = environment
        self.layout = SpaceLayout(self.env.primitive_spaces, self.env.observable_spaces)
        self.env.reset(_seed_int(env_seq))
        self.dataset = Dataset(self.layout)
        self.hierarchy = Hierarchy()
        self.competence = competence
        self.rng = np.random.default_rng(loop_seq)
        self.updater = HierarchyUpdater(self.config.hierarchy, self.competence, np.random.default_rng(hier_seq))
        self.executor = Executor(
            self.env, self.layout, self.dataset, self.hierarchy, planner,
            self.config.execution.learning, np.random.default_rng(exec_seq), self._after_iteration,
            Exploring(context_noise=self.config.execution.learning.contexts.noise),
        )
        self.iteration = 0
        #: what goes with unexplained changes; counted only when curiosity uses it
        self.frontier = FrontierAssociation(self.layout) if self.config.curiosity > 0.0 else None
        self.events: list[HierarchyEvent] = []
        self.episodes = 0
        self._next_update = self.config.hierarchy.every
        self._models_built = 0
        self.evaluations: list[dict[str, Any]] = []
        #: told of every iteration, hierarchy event and evaluation, in this order; not pickled nor copied
        self.observers: list[RunObserver] = []
        self.evaluate_every = evaluate_every if testbench is not None else 0
        self._next_evaluation = 0 if self.evaluate_every > 0 else None
        self.testbench = testbench

    # -- observers --------------------------------------------------------------------------
    def add_observer(self, observer: RunObserver) -> RunObserver:
        """Attach ``observer`` after those already attached; returns it."""
        if not isinstance(observer, RunObserver):
            raise ChimeError(f"an observer must be a RunObserver (chime_core.RunObserver), got "
                             f"{type(observer).__name__}")
        self.observers.append(observer)
        return observer

    def __getstate__(self) -> dict[str, Any]:
        """The learner's state without its observers: they watch one process's run (files, bars, plots)."""
        state = self.__dict__.copy()
        state["observers"] = []
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        state.setdefault("observers", [])
        self.__dict__.update(state)

    # -- models -----------------------------------------------------------------------
    def build_model(
        self, structure: ModelStructure, created_at: int, previous: LearnedModel | None = None
    ) -> LearnedModel:
        """A fresh inverse model trained on all of D for ``structure``; interest carried over."""
        lay = self.layout
        seq = self._model_seq.spawn(1)[0]
        self._models_built += 1
        outcome_dim = lay.by_name[structure.outcome].space.dim
        inverse = self.models.inverse_model(
            policy_dim=structure.policy_width(lay),
            outcome_dim=outcome_dim,
            context_dim=sum(c.width(lay) for c in structure.contexts),
            rng=np.random.default_rng(seq),
        )
        interest = previous.interest if previous is not None else self.models.interest_model(outcome_dim=outcome_dim)
        model = LearnedModel(structure, inverse, interest, created_at)
        if previous is not None:
            model.competences.extend(previous.competences)
        model.sync(self.dataset)
        return model

    def _after_iteration(self, row: int) -> None:
        self.iteration += 1
        if self.frontier is not None:
            self.frontier.add(row, self.dataset.column("delta_unit")[row])
        for model in self.hierarchy.models.values():
            model.sync(self.dataset)
        for observer in self.observers:
            observer.on_iteration(self)

    def _update_hierarchy(self) -> None:
        cfg = self.config.hierarchy
        if not cfg.enabled or self.iteration < self._next_update:
            return
        self._next_update = self.iteration + cfg.every
        for event in self.updater.update(self.iteration, self.dataset, self.hierarchy, self.build_model):
            self.events.append(event)
            for observer in self.observers:
                observer.on_event(self, event)
        if self.frontier is not None:
            stateful = self.updater.stateful_observables(self.dataset)
            self.frontier.update_unexplained(stateful, set(self.hierarchy.models))

    # -- episodes ---------------------------------------------------------------------------
    def run(self, until: int | None = None) -> None:
        """Run whole episodes until at least ``until`` iterations (default: the whole budget).

        Only the budget cuts an episode short, so where a caller pauses
        (to record metrics, to checkpoint) never changes what is learned: a
        run paused every 50 iterations is the run of one ``run()`` call.
        """
        stop = self.iterations if until is None else min(until, self.iterations)
        while self.iteration < stop:
            self.episode()
        if self.iteration >= self.iterations and self.testbench is not None:
            if not self.evaluations or self.evaluations[-1]["iteration"] < self.iteration:
                self.evaluate()

    def evaluate(self) -> dict[str, Any]:
        """Score the testbench now (on copies: the run is not changed); the observers are told before and after."""
        if self.testbench is None:
            raise ValueError("this learner has no testbench (evaluation.every = 0)")
        for observer in self.observers:
            observer.on_evaluation_start(self)
        record, episodes = self.score(self.testbench)
        self.evaluations.append(record)
        for observer in self.observers:
            observer.on_evaluation(self, record, episodes)
        return record

    def score(self, testbench: Testbench) -> tuple[dict[str, Any], list[Episode]]:
        """``testbench``'s record and episodes for the hierarchy as it is now, recording nothing.

        The tests act on the hierarchy's exploiting copy (:func:`exploiting_copy`), whose judgement draws
        from a generator of the testbench's seed and the iteration, never from the run's.
        """
        current = self.env.get_state() if testbench.start == "current" else None
        tested = exploiting_copy(self.hierarchy, self.layout, self.dataset, self.competence, self.config.hierarchy,
                                 np.random.default_rng((testbench.seed, self.iteration)),
                                 near=testbench.execution.contexts.free_tolerance)
        return testbench.evaluate(self.iteration, tested, self.executor.planner, current)

    def _maybe_evaluate(self) -> None:
        if self._next_evaluation is not None and self.iteration >= self._next_evaluation:
            every = self.evaluate_every
            self._next_evaluation = (self.iteration // every + 1) * every
            self.evaluate()

    def episode(self) -> PursuitResult | None:
        """The evaluation and hierarchy update now due, then one random or goal episode within the budget."""
        self._maybe_evaluate()
        self._update_hierarchy()
        self.executor.budget = self.iterations - self.iteration
        self.episodes += 1
        models = self.hierarchy.models
        if not models or self.config.p_random >= 1.0 or self.rng.random() < self.config.p_random:
            return self._random_episode()
        return self._goal_episode()

    def _random_episode(self) -> PursuitResult | None:
        spaces = [s.space.name for s in self.layout.primitives]
        if self.config.random_spaces == "controllable":
            spaces += sorted(self.hierarchy.models)
        name = spaces[int(self.rng.integers(len(spaces)))]
        space = self.layout.by_name[name].space
        if space.kind == "primitive":
            self.executor.execute_primitive(name, space.sample(self.rng))
            return None
        model = self.hierarchy.models[name]
        return self._practise(model, self.rng.uniform(0.0, 1.0, space.dim))

    def curious_choice(self) -> tuple[LearnedModel, np.ndarray] | None:
        """A model whose outcome goes with unexplained changes (by lift - 1), and the outcome value
        of one such event to reach again; None when curiosity is off or nothing is associated yet."""
        if self.frontier is None:
            return None
        models = [self.hierarchy.models[k] for k in sorted(self.hierarchy.models)]
        lift = np.array([max(self.frontier.lift(m.outcome) - 1.0, 0.0) for m in models])
        if lift.sum() <= 0.0:
            return None
        model = models[int(self.rng.choice(len(models), p=lift / lift.sum()))]
        rows = self.frontier.event_rows(model.outcome)
        if not rows:
            return None
        row = rows[int(self.rng.integers(len(rows)))]
        return model, self.dataset.afters(model.outcome, np.array([row]))[0].copy()

    def choose_model(self) -> LearnedModel:
        models = [self.hierarchy.models[k] for k in sorted(self.hierarchy.models)]
        if self.rng.random() < self.config.uniform_model_choice:
            return models[int(self.rng.integers(len(models)))]
        interest = np.array([max(float(m.interest.interest), 0.0) for m in models]) + 1e-6
        return models[int(self.rng.choice(len(models), p=interest / interest.sum()))]

    def _goal_episode(self) -> PursuitResult:
        if self.frontier is not None and self.rng.random() < self.config.curiosity:
            curious = self.curious_choice()
            if curious is not None:  # a re-enacted event: not a goal the interest model drew
                return self._practise(*curious, learn_interest=False)
        model = self.choose_model()
        return self._practise(model, np.clip(model.interest.sample(self.rng), 0.0, 1.0))

    def _practise(self, model: LearnedModel, target: np.ndarray, learn_interest: bool = True) -> PursuitResult:
        """Pursue ``target``; the interest model learns the competence at the goal it drew."""
        result = self.executor.pursue(model, target)
        competence = float(np.clip(self.competence.goal_competence(result.goal, result.reached), 0.0, 1.0))
        if learn_interest:
            model.interest.update(target, competence)
        model.competences.append(competence)
        return result

    # -- asking the learned hierarchy, in the environment's units ---------------------------------
    def model(self, outcome: str) -> LearnedModel:
        """The model of ``outcome`` in the hierarchy now; a ChimeError naming the models there are if none."""
        model = self.hierarchy.models.get(outcome)
        if model is None:
            known = ", ".join(sorted(self.hierarchy.models)) or "none yet"
            raise ChimeError(f"the hierarchy has no model of {outcome!r}; models: {known}")
        return model

    def query(self, outcome: str, change: ArrayLike) -> PolicyAnswer:
        """What the model of ``outcome`` proposes, in the world as it is now, to change ``outcome`` by
        ``change`` (the environment's units): a command of a primitive space, or a change of the space it
        acts through. Executes nothing."""
        model = self.model(outcome)
        wanted = self.executor.query(model, change_to_unit(self.layout, outcome, change))
        try:
            prediction = model.inverse.predict(wanted, model.context_now(self.layout, self.executor.obs_unit))
        except ValueError as exc:
            raise ChimeError(f"the model of {outcome!r} cannot answer yet: {exc}") from None
        return PolicyAnswer.of(self.layout, model, prediction)

    def pursue(self, outcome: str, goal: ArrayLike, steps: int | None = None) -> GoalAttempt:
        """Pursue value ``goal`` of ``outcome`` (the environment's units) through the hierarchy, in the
        learner's own world, for at most ``steps`` primitives (default: the learning executor's
        ``step_budget``).

        Each primitive executed is an iteration of the run: recorded in the
        dataset, learned from, told to the observers. They come out of the
        executor's iteration budget (``learner.executor.budget``), which a
        finished :meth:`run` has spent: set it first, or the executor raises
        :class:`~chime_core.engine.execution.executor.BudgetSpentError`.
        """
        model = self.model(outcome)
        if steps is not None and steps < 1:
            raise ChimeError(f"steps must be at least 1 (the primitives the pursuit may execute), got {steps}")
        result = self.executor.pursue(model, value_to_unit(self.layout, outcome, goal), budget=steps)
        return GoalAttempt.of(self.layout, outcome, np.asarray(goal, dtype=float), result)

    # -- reporting -----------------------------------------------------------------------------
    def metrics(self) -> dict[str, Any]:
        return {
            "iteration": self.iteration,
            "episodes": self.episodes,
            "models": {
                name: {
                    "structure": m.structure.as_dict(),
                    "created_at": m.created_at,
                    "competence": round(m.recent_competence, 4),
                    "interest": round(float(m.interest.interest), 6),
                    "samples": m.inverse.n_samples,
                }
                for name, m in sorted(self.hierarchy.models.items())
            },
        }
