"""The executor: what it knows of the world now, the one place primitives are sent, and its parts put together.

An :class:`Executor` holds the world as the engine sees it (the last
observation, normalised), the iteration budget, its random generator, its
:class:`ExecutionStrategy` (``Exploring`` for the learner, ``Exploiting`` for
the testbench) and the guards of the context reaches under way. Pursuing a
goal (``pursuit``), reaching contexts (``contexts``) and choosing commands
(``shooting``, ``chain``) work through it; nested pursuits and every
primitive go through its :meth:`pursue`, :meth:`act` and
:meth:`execute_primitive`, so that a subclass can trace them
(``benchmarks/push_budget.py``).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from chime_core.engine.config import PursuitConfig
from chime_core.engine.dataset import Dataset
from chime_core.engine.execution import guards, pursuit
from chime_core.engine.execution.guards import Guards
from chime_core.engine.execution.result import PursuitResult
from chime_core.engine.execution.shooting import Shooter
from chime_core.engine.execution.strategy import ExecutionStrategy
from chime_core.engine.hierarchy import Hierarchy
from chime_core.engine.layout import SpaceLayout
from chime_core.engine.model import LearnedModel
from chime_core.engine.observation_check import ObservationCheck
from chime_core.errors import ChimeError
from chime_core.interfaces import Environment, Planner

__all__ = ["BudgetSpentError", "Executor"]


class BudgetSpentError(ChimeError):
    """A goal asked of an executor that has no iteration left to spend.

    A learner's executor may spend what is left of the learner's
    ``iterations``; once :meth:`Learner.run <chime_core.engine.learner.Learner.run>`
    has used them all, a pursuit would do nothing and report zero steps, which
    reads like a model that cannot move. It is refused instead.
    """


class Executor:
    """Turns goals into primitive commands, one iteration at a time (paper §III-C, §III-E)."""

    def __init__(
        self,
        env: Environment,
        layout: SpaceLayout,
        dataset: Dataset,
        hierarchy: Hierarchy,
        planner: Planner,
        config: PursuitConfig,
        rng: np.random.Generator,
        on_iteration: Callable[[int], None],
        strategy: ExecutionStrategy,
    ) -> None:
        self.env, self.layout, self.dataset, self.hierarchy = env, layout, dataset, hierarchy
        self.planner, self.config, self.rng = planner, config, rng
        self.strategy = strategy  # exploring (the learner's) or exploiting (the testbench's)
        self.on_iteration = on_iteration
        self.obs = env.observe()
        self.check_observation = ObservationCheck(layout)
        self.check_observation(self.obs, len(dataset), "observe")
        self.obs_unit = layout.normalise_observation(self.obs)
        self.budget = 0  # iterations this executor may still spend (set by the learner)
        self.jumped = False  # the world changed by itself (reset, world change) since the last command
        self.last_after_unit = self.obs_unit  # what the last command led to, before any such change
        #: Called after each primitive with (space, value, observation after it): recording episodes.
        self.trajectory_hook: Callable[[str, np.ndarray, np.ndarray], None] | None = None
        #: Models whose context is being reached: until then their outcomes should not be moved away.
        self.guards = Guards()
        #: Per outcome, the command sequence its last chained step chose (``chain.warm_start``): a goal's own.
        self.plans: dict[str, np.ndarray] = {}

    def __setstate__(self, state: dict[str, Any]) -> None:
        state.setdefault("plans", {})  # an executor pickled before chained steps kept their plans
        self.__dict__.update(state)

    # -- the world ----------------------------------------------------------------------
    def execute_primitive(self, name: str, value: np.ndarray) -> None:
        """Run one primitive in the world, store the iteration, notify the learner."""
        value = self.layout.clip_primitive(name, np.asarray(value, dtype=float))
        before = self.obs
        after = self.env.step(name, value)
        self.check_observation(after, len(self.dataset), "step", name)
        row = self.dataset.append(name, value, before, after, before_unit=self.obs_unit)
        now = self.env.observe()
        self.jumped = not np.array_equal(now, after)
        self.last_after_unit = self.layout.normalise_observation(after)
        if self.jumped:  # else ``now`` is ``after``, checked and normalised already
            self.check_observation(now, row, "observe")
            self.obs_unit = self.layout.normalise_observation(now)
        else:
            self.obs_unit = self.last_after_unit
        self.obs = now
        self.budget -= 1
        if self.trajectory_hook is not None:
            self.trajectory_hook(name, value, after)
        self.on_iteration(row)

    def value_of(self, space: str) -> np.ndarray:
        """The normalised value of ``space`` now (a copy)."""
        return self.obs_unit[self.layout.by_name[space].columns].copy()

    def query(self, model: LearnedModel, wanted: np.ndarray) -> np.ndarray:
        """What ``model``'s inverse model is asked for change ``wanted``: the change, or for an absolute
        model the value it leads to."""
        if not model.structure.absolute:
            return wanted
        return self.layout.wrap_value(self.value_of(model.outcome) + wanted, model.outcome)

    # -- goals ----------------------------------------------------------------------------
    def pursue(self, model: LearnedModel, target: np.ndarray, budget: int | None = None,
               weights: np.ndarray | None = None, depth: int = 0, tolerance: float | None = None) -> PursuitResult:
        """Reach absolute normalised ``target`` of ``model.outcome`` (closed loop; :func:`pursuit.pursue`).

        Raises :class:`BudgetSpentError` when a goal is asked (``depth`` 0) of an executor whose iteration
        budget is spent; the nested pursuits of a goal stop quietly when it runs out on the way.
        """
        if depth == 0 and self.budget <= 0:
            raise BudgetSpentError(
                f"cannot pursue a goal of {model.outcome!r}: this executor's iteration budget is spent "
                f"(executor.budget = {self.budget}; a learner's run() spends all of its `iterations`). Give it "
                "more first, e.g. `learner.executor.budget = 100`: each primitive it executes is then one more "
                "iteration of the run, recorded in its dataset and learned from")
        if depth == 0:
            self.plans.clear()  # what was planned for another goal
        return pursuit.pursue(self, model, target, budget=budget, weights=weights, depth=depth, tolerance=tolerance)

    def act(self, model: LearnedModel, wanted: np.ndarray, weights: np.ndarray, depth: int) -> int:
        """Produce change ``wanted`` of ``model.outcome`` now; returns iterations spent (:func:`pursuit.act`)."""
        return pursuit.act(self, model, wanted, weights, depth)

    # -- choosing commands -------------------------------------------------------------------
    def shooter(self) -> Shooter:
        """Shooting through one model's forward model, with this executor's settings, generator and guards."""
        return Shooter(self.layout, self.config, self.rng, self.disturbance)

    def disturbance(self, model: LearnedModel, change: np.ndarray) -> np.ndarray | float:
        """Per first command (a batch of predicted changes of ``model.outcome``), squared: how much it moves
        away the outcome a context reach under way is for (:func:`guards.disturbance`); 0.0 when the strategy
        heeds no guards."""
        active = self.guards.acting_through(model.outcome) if self.strategy.guards_reached_contexts else []
        return guards.disturbance(active, change, self.layout, self.obs_unit, self.config.contexts.tolerance)
