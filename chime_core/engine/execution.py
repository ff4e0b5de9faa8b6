"""Hierarchical, closed-loop execution of goals (paper §III-C, §III-E).

``pursue(model, target)`` plans in the model's outcome space, takes the first
waypoint, and decomposes the change it asks for down the hierarchy: each
model's inverse model maps the wanted change of its outcome to a wanted
change of its policy space, until a primitive command comes out, which is
chosen by shooting through the primitive model's *forward* model
(DESIGN §9: inverse look-ups alone navigated poorly). One primitive is
executed per iteration; then everything is re-planned from the new state,
until the target is reached within tolerance or the step budget is spent.
There is no bound on the length of the resulting sequence.

*Context planning*: when the evidence behind an inverse prediction was
gathered in another context (the robot stood behind the object before the
push), and that context is itself controllable, the context is reached first
through the models that control it, then the step is retried. When
exploiting, the policy space's model then re-enacts its own evidence too:
a dimension left free by the caller that it sees as context (the robot's
heading, for a push that asks only where the robot goes) is first brought
to where that evidence was gathered.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from chime_core.engine.config import ExecutionConfig
from chime_core.engine.dataset import Dataset
from chime_core.engine.hierarchy import Hierarchy
from chime_core.engine.layout import SpaceLayout
from chime_core.engine.model import LearnedModel
from chime_core.errors import NoPlanError
from chime_core.interfaces import Environment, Planner

__all__ = ["Executor", "PursuitResult", "ModelStepper"]

MAX_DEPTH = 4
#: A chained shooting acts when its best sequence is predicted to leave at most this share of the
#: squared gap (about 0.7 of the distance): below that the models see no push within the horizon.
CHAIN_GAIN = 0.5


@dataclass(frozen=True)
class PursuitResult:
    start: np.ndarray  # normalised outcome value when the pursuit began
    end: np.ndarray
    goal: np.ndarray  # wanted change (normalised)
    reached: np.ndarray  # obtained change (normalised)
    steps: int
    success: bool
    remaining: np.ndarray | None = None  # target - end, the shortest way round on periodic dimensions

    @property
    def reached_nearest_goal(self) -> np.ndarray:
        """The obtained change, a whole turn nearer the goal on a periodic dimension where that is nearer.

        A heading asked to turn by +179° and turned by +181° has ``reached``
        -179°, a whole turn from the goal: scored on ``reached``, a robot test
        ending 2 cm and 1° from its goal scored 0 (3 of the 20 robot tests of
        seed 12). ``goal - remaining`` is the same change where nothing wraps.
        """
        return self.reached if self.remaining is None else self.goal - self.remaining


class ModelStepper:
    """The :class:`StepModel` a planner sees: one model in one fixed context."""

    def __init__(self, model: LearnedModel, context: np.ndarray):
        self._model = model
        self._context = context
        step = model.max_step if model.max_step is not None else np.zeros(1)
        self._max_step = np.maximum(step, 1e-9)

    @property
    def max_step(self) -> np.ndarray:
        return self._max_step

    def step(self, states: np.ndarray, targets: np.ndarray) -> np.ndarray:
        states = np.atleast_2d(states)
        wanted = np.clip(np.atleast_2d(targets) - states, -self._max_step, self._max_step)
        policies = np.stack([self._model.inverse.predict(w, self._context).policy for w in wanted])
        contexts = np.repeat(self._context[None], len(states), axis=0)
        return states + self._model.inverse.forward(policies, contexts)


class Executor:
    """Turns goals into primitive commands, one iteration at a time."""

    def __init__(
        self,
        env: Environment,
        layout: SpaceLayout,
        dataset: Dataset,
        hierarchy: Hierarchy,
        planner: Planner,
        config: ExecutionConfig,
        rng: np.random.Generator,
        on_iteration: Callable[[int], None],
        explore: bool = False,
    ):
        self.env, self.layout, self.dataset, self.hierarchy = env, layout, dataset, hierarchy
        self.planner, self.config, self.rng = planner, config, rng
        #: The learner's executor explores: it reaches every context of the evidence, with
        #: config.context_noise. An exploiting one (the testbench's) reaches them exactly, and not
        #: those the pursuit below puts in place or undoes (_undone_contexts).
        self.exploring = explore
        self.on_iteration = on_iteration
        self.obs = env.observe()
        self.obs_unit = layout.normalise_observation(self.obs)
        self.budget = 0  # iterations this executor may still spend (set by the learner)
        self.jumped = False  # the world changed by itself (reset, world change) since the last command
        self.last_after_unit = self.obs_unit  # what the last command led to, before any such change
        #: Called after each primitive with (space, value, observation after it): recording episodes.
        self.trajectory_hook: Callable[[str, np.ndarray, np.ndarray], None] | None = None
        #: Models whose context is being reached, with the change wanted of their outcome: until then
        #: it should move that way or not at all (heeded when exploiting only, see _guards).
        self._keep_still: list[tuple[LearnedModel, np.ndarray | None]] = []

    def __setstate__(self, state: dict) -> None:
        state.setdefault("_keep_still", [])  # a learner pickled before the approach guard existed
        config = state.get("config")
        if isinstance(config, ExecutionConfig) and not set(ExecutionConfig.model_fields) <= set(config.__dict__):
            # pickled before some setting existed: the settings it has, the defaults for the others
            state["config"] = ExecutionConfig(**{k: v for k, v in config.__dict__.items() if k in ExecutionConfig.model_fields})
        self.__dict__.update(state)

    # -- acting ---------------------------------------------------------------------
    def execute_primitive(self, name: str, value: np.ndarray) -> None:
        """Run one primitive in the world, store the iteration, notify the learner."""
        space = self.layout.by_name[name].space
        value = space.clip(np.asarray(value, dtype=float).reshape(space.dim))
        before = self.obs
        after = self.env.step(name, value)
        row = self.dataset.append(name, value, before, after)
        now = self.env.observe()
        self.jumped = not np.array_equal(now, after)
        self.last_after_unit = self.layout.normalise_observation(after)
        self.obs = now
        self.obs_unit = self.layout.normalise_observation(now)
        self.budget -= 1
        if self.trajectory_hook is not None:
            self.trajectory_hook(name, value, after)
        self.on_iteration(row)

    def value_of(self, space: str) -> np.ndarray:
        return self.obs_unit[self.layout.by_name[space].columns].copy()

    # -- goals ------------------------------------------------------------------------
    def pursue(
        self,
        model: LearnedModel,
        target: np.ndarray,
        budget: int | None = None,
        weights: np.ndarray | None = None,
        depth: int = 0,
        tolerance: float | None = None,
    ) -> PursuitResult:
        """Reach absolute normalised ``target`` of ``model.outcome`` (closed loop).

        ``weights`` say which outcome dimensions matter (1) and which should
        merely not drift (small); ``None`` means all matter.
        """
        name = model.outcome
        start = self.value_of(name)
        dim = len(start)
        w = np.ones(dim) if weights is None else np.asarray(weights, float)
        mask = w >= 0.5
        budget = self.config.step_budget if budget is None else budget
        tol = self.config.tolerance if tolerance is None else tolerance
        steps = 0
        self.jumped = False
        while steps < budget and self.budget > 0:
            current = self.value_of(name)
            remaining = self.layout.wrap(target - current, name)
            if np.linalg.norm(remaining[mask]) <= tol:
                break
            wanted = self._first_step(model, current, target, remaining)
            wanted = np.where(mask, wanted, 0.0)
            used = self.act(model, wanted, w, depth)
            steps += max(used, 1)
            if self.jumped or used == 0:
                break
        # After a reset the attempt is judged on where it got before the world jumped.
        end = self.last_after_unit[self.layout.by_name[name].columns].copy() if self.jumped else self.value_of(name)
        reached = self.layout.wrap(end - start, name)
        goal = self.layout.wrap(target - start, name)
        remaining = self.layout.wrap(target - end, name)
        ok = bool(np.linalg.norm(remaining[mask]) <= tol)
        return PursuitResult(start, end, goal, reached, steps, ok, remaining)

    def _first_step(self, model: LearnedModel, current, target, remaining) -> np.ndarray:
        """The change wanted now: toward the planner's first waypoint.

        A change one step has been seen to make is asked for whole: a planner's
        waypoint halfway would ask a reward that jumps by 0.5 for a change of
        0.25, which no example shows (the nearest ones: no change at all).
        """
        if model.max_step is None or np.all(np.abs(remaining) <= model.max_step):
            return remaining
        try:
            stepper = ModelStepper(model, model.context_now(self.layout, self.obs_unit))
            waypoints = self.planner.plan(current, current + remaining, stepper, self.rng)
            return self.layout.wrap(waypoints[0] - current, model.outcome)
        except (NoPlanError, ValueError):
            return np.clip(remaining, -model.max_step, model.max_step)

    def act(self, model: LearnedModel, wanted: np.ndarray, weights: np.ndarray, depth: int) -> int:
        """Produce change ``wanted`` of ``model.outcome`` now; returns iterations spent."""
        if self.budget <= 0:
            return 0
        context = model.context_now(self.layout, self.obs_unit)
        policy_space = model.structure.policy
        if self.layout.is_primitive(policy_space):
            unit = self._shoot(model, wanted, context, weights)
            self.execute_primitive(policy_space, self.layout.denormalise_primitive(policy_space, unit))
            return 1
        chain = self._chain(model)
        if chain is not None:
            unit = self._shoot_chain(model, chain, wanted, weights)
            if unit is None and not (self.exploring or self.config.chain_fallback):
                unit = self._shoot_chain(model, chain, wanted, weights, horizon=2 * self.config.chain_horizon)
                if unit is None:
                    return 0  # no push in sight even twice as far: the pursuit ends where it got
            if unit is not None:  # a sequence the forward models say pushes the object on its way
                primitive = chain[0].structure.policy
                self.execute_primitive(primitive, self.layout.denormalise_primitive(primitive, unit))
                return 1
        try:
            prediction = model.inverse.predict(self._query(model, wanted), context)
        except ValueError:
            return 0
        planning = self.config.context_planning and prediction.source_context is not None
        end = self._evidence_end(model, prediction) if planning else None
        if planning and depth < MAX_DEPTH:
            skip = policy_space if end is not None else None  # asked for where the evidence ended instead
            spent = self._reach_context(model, prediction.source_context, depth, skip=skip, wanted_change=wanted)
            if spent:
                return spent  # the world moved: re-plan from the new state
        sub = self.hierarchy.models.get(policy_space)
        if sub is None or depth >= MAX_DEPTH:
            return 0
        wanted_sub, weights_sub = self._policy_change(model, prediction.policy)
        if end is not None:
            wanted_sub = self.layout.wrap(end - self.value_of(policy_space), policy_space)
        if planning and any(ref.space != model.outcome for ref in model.structure.contexts):
            spent = self._reach_free_context(sub, wanted_sub, weights_sub, depth + 1)
            if spent:
                return spent  # turned to where the evidence was made from: re-plan from there
        return self.act(sub, wanted_sub, weights_sub, depth + 1)

    def _evidence_end(self, model: LearnedModel, prediction) -> np.ndarray | None:
        """Where the evidence left the policy space, when the model sees that space's value as context.

        ``r_spots <- object1 | object1``: the example pushed object 1 by ``p``
        from ``c``, at a spot's edge. Reaching ``c`` first and then pushing by
        ``p`` spends two pursuits on one object; asking object 1 to end at
        ``c + p`` is one, and it is the same change of the reward.
        """
        offset = 0
        for ref in model.structure.contexts:
            width = ref.width(self.layout)
            if model.structure.sees_own_policy(ref):
                start = prediction.source_context[offset : offset + width]
                return self.layout.wrap_value(start + prediction.policy, ref.space)
            offset += width
        return None

    def _query(self, model: LearnedModel, wanted: np.ndarray) -> np.ndarray:
        """What the inverse model is asked: the wanted change, or for an absolute model the value it leads to."""
        if not model.structure.absolute:
            return wanted
        return self.layout.wrap_value(self.value_of(model.outcome) + wanted, model.outcome)

    def _policy_change(self, model: LearnedModel, policy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The change asked of the policy space, and which of its dimensions matter.

        A model acting through some dimensions of its policy space (``robot[0,1]``)
        leaves the others free: weight 0, so the sub-model may turn as it likes.
        """
        dims = model.structure.policy_dims
        if dims is None:
            return policy, np.ones(len(policy))
        width = self.layout.by_name[model.structure.policy].space.dim
        wanted, weights = np.zeros(width), np.zeros(width)
        wanted[list(dims)] = policy
        weights[list(dims)] = 1.0
        return wanted, weights

    # -- context planning ---------------------------------------------------------------
    def _reach_context(self, model: LearnedModel, source: np.ndarray, depth: int, skip: str | None = None,
                       wanted_change: np.ndarray | None = None) -> int:
        """Bring controllable context features to where the evidence was gathered (all but ``skip``),
        for ``model`` to make ``wanted_change`` next."""
        spent, offset = 0, 0
        undone = set() if self.exploring else self._undone_contexts(model)
        for ref in model.structure.contexts:
            width = ref.width(self.layout)
            wanted = source[offset : offset + width]
            offset += width
            if ref.space in (model.outcome, skip) or ref.space in undone or ref.space not in self.hierarchy.models:
                continue
            controller = self.hierarchy.models[ref.space]
            current = ref.current(self.layout, self.obs_unit)
            gap = wanted - current
            if ref.dims is None:
                gap = self.layout.wrap(gap, ref.space)
            if np.linalg.norm(gap) <= self.config.context_tolerance:
                continue
            if self.exploring and self.config.context_noise > 0.0:  # a push from a neighbouring pose goes new ways
                gap = gap + self.rng.normal(0.0, self.config.context_noise, len(gap))
            full = self.value_of(ref.space)
            weights = np.full(len(full), 0.1)
            dims = range(len(full)) if ref.dims is None else ref.dims
            for j, d in enumerate(dims):
                full[d] = current[j] + gap[j]
                weights[d] = 1.0
            budget = min(self.config.context_budget, self.budget)
            self._keep_still.append((model, wanted_change))  # going behind the object should not push it away
            try:
                # reached when within half the gap worth reaching: a push needs the pose it was made from
                result = self.pursue(controller, full, budget=budget, weights=weights, depth=depth + 1,
                                     tolerance=self.config.context_tolerance / 2)
            finally:
                self._keep_still.pop()
            spent += result.steps
            if self.jumped or self.budget <= 0:
                break
        return spent

    def _reach_free_context(self, model: LearnedModel, wanted: np.ndarray, weights: np.ndarray, depth: int) -> int:
        """Before ``model`` makes ``wanted`` for a model whose context is in place: bring the dimensions
        of its outcome that the caller leaves free (weight below 0.5) and that it sees as context to
        where its evidence for ``wanted`` was gathered, when farther than ``free_context_tolerance``
        (exploiting only). Returns the iterations spent.

        A push asks the robot for a change of position and leaves its heading
        free; the robot then reached that change by an arc, which pushes the
        object much less than the straight drive of the example: 3.5 cm toward
        the goal per primitive 0.5-1 rad off the heading, 9.4 cm within 0.2 rad
        of it, and a fifth of the test push primitives were such arcs (seeds
        0-3, ``benchmarks/push_budget.py``). The robot model's evidence for the
        change is a straight drive, made facing the way it goes: turning to
        that heading first is the rest of re-enacting it.
        """
        tolerance = self.config.free_context_tolerance
        if self.exploring or tolerance is None:
            return 0  # before any work: the learner's every push step comes through here
        cols, dims, _ = self._own_context(model)  # where the context holds the outcome's own value
        free = weights[dims] < 0.5
        if not free.any():
            return 0
        try:
            prediction = model.inverse.predict(self._query(model, wanted), model.context_now(self.layout, self.obs_unit))
        except ValueError:
            return 0
        if prediction.source_context is None:
            return 0
        current = self.value_of(model.outcome)
        target, reach = current.copy(), np.full(len(current), 0.1)  # the rest should merely not drift
        target[dims[free]] = prediction.source_context[cols[free]]
        reach[dims[free]] = 1.0
        if np.linalg.norm(self.layout.wrap(target - current, model.outcome)[dims[free]]) <= tolerance:
            return 0
        result = self.pursue(model, target, budget=min(self.config.context_budget, self.budget), weights=reach,
                             depth=depth + 1, tolerance=tolerance / 2)
        return result.steps

    def _undone_contexts(self, model: LearnedModel) -> set[str]:
        """Contexts of ``model`` not worth reaching first when exploiting: the pursuit of its policy
        space puts them in place itself, or moves again what reaching them moved.

        ``r_spots <- object1 | object1, robot``: the push of object 1 moves the
        robot (object 1's policy) and reaches object 1's offset (its context)
        on its own; ``object2_offset``, reached by moving the robot, would be
        undone by that push. Driving the robot first to where it stood in the
        example spent the test budget before the push began: such reward
        models scored 0 on their tests. The learner's executor still reaches
        them: re-enacting the example's whole context is how the data show
        whether a context matters, and skipping them while learning changed
        how early proxy and obstacle models act, and so whole runs (engine.md).
        """
        models, policy = self.hierarchy.models, model.structure.policy
        chain = self.hierarchy.below(policy)  # what the pursuit of the policy space moves
        placed = set(chain)
        for space in chain | {policy}:  # and the contexts each model on the way reaches
            if space in models:
                placed.update(ref.space for ref in models[space].structure.contexts if ref.space != space)
        placed &= models.keys()
        return {ref.space for ref in model.structure.contexts
                if placed & ({ref.space} | self.hierarchy.below(ref.space))}

    # -- shooting through a chain of models (exploiting) ------------------------------------
    def _chain(self, model: LearnedModel) -> tuple[LearnedModel, list[LearnedModel]] | None:
        """The model of ``model``'s policy space and the models moving its other contexts, when a
        chained shooting can act for ``model`` (``chain_horizon`` set; exploiting, or learning with
        ``chain_learning``); else None.

        It can when the policy space's model drives primitives and every context of ``model``
        but its own outcome is the outcome of a model on that same policy space: a push,
        ``object1 <- robot[0,1] | object1_offset``, with ``robot <- wheels | robot[2]`` and
        ``object1_offset <- robot[0,1]``. Then one rollout predicts the whole push: where the
        robot goes, how its offset from the object changes, and what that does to the object.
        """
        cfg = self.config
        if cfg.chain_horizon is None or (self.exploring and not cfg.chain_learning) or model.structure.absolute:
            return None
        models, policy = self.hierarchy.models, model.structure.policy
        driver = models.get(policy)
        if driver is None or driver.structure.absolute or not self.layout.is_primitive(driver.structure.policy):
            return None
        movers = []
        for ref in model.structure.contexts:
            if ref.space == model.outcome:
                continue
            mover = models.get(ref.space)
            if mover is None or mover.structure.policy != policy or mover.structure.absolute:
                return None
            movers.append(mover)
        return (driver, movers) if movers else None

    def _shoot_chain(self, model: LearnedModel, chain, wanted: np.ndarray, weights: np.ndarray,
                     horizon: int | None = None) -> np.ndarray | None:
        """The first primitive of the command sequence whose rollout through the chain's forward
        models brings ``model.outcome`` closest to ``wanted``; None when even the best one is
        predicted to close less than ``CHAIN_GAIN`` of the squared gap (the models see no push
        within the horizon: the inverse look-up and context planning take over).

        Re-enacting one example at a time pushed an object 6 cm per example on median: each next
        example began from another pose, so a test re-approached the object after every push,
        and 6.4 of its 10 primitives went on approaches (``benchmarks/push_budget.py``). A
        rollout of approach, turn and push together needs no example of the whole push.
        Sequences hold up to three commands in turn (drive, turn, push); ``chain_refinements``
        cross-entropy rounds refine them as :meth:`best_sequence`'s do, but always all of them:
        the rollouts are optimistic, and stopping once one came within a quarter of the tolerance
        scored 0.632 instead of 0.678 on the object tests of seeds 0-3. ``horizon`` overrides
        ``chain_horizon`` (the longer look of a test before it gives up, see ``chain_fallback``).

        With ``chain_spread``, sequences score by their expected squared error, the outcome model's
        forward variance added: near contact, k-NN neighbours split between a full push and none,
        their mean predicts a small push, and the world made the full one, sending objects pushed
        to within 5-9 cm of their goals 20-50 cm away. The best sequence then acts only when its
        mean still sees a push and its expected error beats standing still (the squared gap): a
        push that is likely to overshoot is not made.
        """
        cfg, rng = self.config, self.rng
        n, horizon = cfg.chain_samples, cfg.chain_horizon if horizon is None else horizon
        dim = self.layout.by_name[chain[0].structure.policy].space.dim
        # each sequence: 1-3 commands (segments), each held from its cut on (which: the command per step)
        segments = rng.integers(1, 4, n)
        commands = rng.uniform(0.0, 1.0, (n, 3, dim))
        cuts = np.sort(rng.integers(1, max(horizon, 2), (n, 2)), axis=1)
        t = np.arange(horizon)[None]
        which = np.minimum((t >= cuts[:, :1]).astype(int) + (t >= cuts[:, 1:]).astype(int), segments[:, None] - 1)
        sequences = commands[np.arange(n)[:, None], which]
        sequences, scores = self._cross_entropy(
            sequences, lambda batch: self._chain_errors(model, chain, batch, wanted, weights)[0],
            cfg.chain_refinements, 2 * cfg.shooting_elites)
        best = int(np.argmin(scores))
        gap = float(((wanted * weights) ** 2).sum())
        if cfg.chain_spread > 0.0:
            # the mean must still see a push, and the expected error beat standing still (the squared gap)
            _, mean_error = self._chain_errors(model, chain, sequences[best : best + 1], wanted, weights)
            acts = mean_error[0] <= CHAIN_GAIN * gap and scores[best] < gap
        else:
            acts = scores[best] <= CHAIN_GAIN * gap
        return np.clip(sequences[best, 0], 0.0, 1.0) if acts else None

    def _chain_errors(self, model: LearnedModel, chain, sequences: np.ndarray, wanted,
                      weights) -> tuple[np.ndarray, np.ndarray]:
        """Per sequence ``(m, horizon, dim)``: the smallest weighted squared error of a prefix's predicted
        change of ``model.outcome``, every model of the chain rolled out on the same commands, plus
        ``chain_spread`` times the outcome model's forward variance summed over the prefix (and over the
        outcome's dimensions, whatever their ``weights``: the interface gives one variance per row), plus a cost
        per command of the prefix (``chain_step_cost``: shorter pushes win ties); and the squared error of
        that prefix's mean prediction alone."""
        driver, movers = chain
        m, horizon = sequences.shape[:2]
        cfg = self.config
        step_cost = 1e-4 if cfg.chain_step_cost is None else cfg.chain_step_cost * float(((wanted * weights) ** 2).sum())
        obs = np.repeat(self.obs_unit[None], m, axis=0)  # each rollout's world, as the models see it
        total = np.zeros((m, len(wanted)))
        unsure = np.zeros(m)  # the outcome model's summed forward variance (chain_spread)
        best, best_mean = np.full(m, np.inf), np.full(m, np.inf)
        for h in range(horizon):
            drive = driver.inverse.forward(sequences[:, h], driver.context_now(self.layout, obs))
            acting, context = self._acting(model, drive), model.context_now(self.layout, obs)
            if cfg.chain_spread > 0.0:
                step, variance = model.inverse.forward_spread(acting, context)
                unsure = unsure + variance
            else:
                step = model.inverse.forward(acting, context)
            moved = [mover.inverse.forward(self._acting(mover, drive), mover.context_now(self.layout, obs)) for mover in movers]
            total = total + step
            mean_error = (((total - wanted) * weights) ** 2).sum(axis=1)
            score = mean_error + cfg.chain_spread * unsure + step_cost * h
            better = score < best
            best, best_mean = np.where(better, score, best), np.where(better, mean_error, best_mean)
            self._move(obs, driver.outcome, drive)
            self._move(obs, model.outcome, step)
            for mover, change in zip(movers, moved):
                self._move(obs, mover.outcome, change)
        return best, best_mean

    @staticmethod
    def _acting(model: LearnedModel, change: np.ndarray) -> np.ndarray:
        dims = model.structure.policy_dims
        return change if dims is None else change[:, list(dims)]

    def _move(self, obs: np.ndarray, space: str, change: np.ndarray) -> None:
        """Add a predicted change of ``space`` to a batch of observations (wrapped, or kept in the box)."""
        columns = self.layout.by_name[space].columns
        obs[:, columns] = self.layout.wrap_value(obs[:, columns] + change, space, clip=True)

    # -- primitive choice ------------------------------------------------------------------
    def _shoot(self, model: LearnedModel, wanted: np.ndarray, context: np.ndarray, weights: np.ndarray) -> np.ndarray:
        """Shooting MPC through the forward model: the first command of the best sequence.

        Sequences of ``shooting_horizon`` commands are rolled out through the
        model's forward predictions, the context dimensions that are the
        model's own outcome (the robot's heading for the pose model) moving
        with them; a sequence scores by how close its best prefix gets to
        ``wanted``. A horizon above one is what lets a differential drive
        turn first when the change it is asked for lies sideways. The random
        draw holds one command, or switches once to a second one held to the
        end (turn, then drive); ``shooting_refinements`` cross-entropy rounds
        then resample around the best sequences. The rounds took the
        approach to an object from 3.9 to 2.7 primitives and test pushes
        from 0.37 to 0.43-0.51 of the asked change (3 seeds, 40 goals each).
        """
        dim = self.layout.by_name[model.structure.policy].space.dim
        cfg = self.config
        query = self._query(model, wanted)
        try:
            guess = model.inverse.predict(query, context).policy
        except ValueError:
            return self.rng.uniform(0.0, 1.0, dim)
        if model.structure.absolute:
            return self._shoot_absolute(model, query, context, weights, guess)
        if cfg.shooting_samples == 0:
            return np.clip(guess, 0.0, 1.0)
        guess = np.clip(guess, 0.0, 1.0)
        predicted = model.inverse.forward(guess[None], context[None])[0]
        close = np.sqrt((((predicted - wanted) * weights) ** 2).sum()) <= 0.25 * cfg.tolerance
        if close and not np.any(self._disturbance(model, predicted[None])):
            return guess  # the inverse guess already gets there (and pushes nothing away): no need to search
        sequence, _ = self.best_sequence(model, wanted, context, weights, guess)
        return np.clip(sequence[0], 0.0, 1.0)

    def best_sequence(self, model: LearnedModel, wanted, context, weights, guess) -> tuple[np.ndarray, float]:
        """The command sequence ``(horizon, dim)`` whose rollout gets closest to ``wanted``, and its error."""
        cfg = self.config
        n, horizon, dim = cfg.shooting_samples, cfg.shooting_horizon, len(guess)
        first = self._candidates(guess, n)
        m = len(first)
        sequences = np.repeat(first[:, None, :], horizon, axis=1)
        switch = np.arange(m) % 2 == 1  # half switch to a second command after the first
        sequences[switch, 1:] = self.rng.uniform(0.0, 1.0, (int(switch.sum()), 1, dim))
        own = self._own_context(model)
        sequences, scores = self._cross_entropy(
            sequences, lambda batch: self._rollout_errors(model, batch, context, wanted, weights, own),
            cfg.shooting_refinements, cfg.shooting_elites, good_enough=(0.25 * cfg.tolerance) ** 2)
        best = int(np.argmin(scores))
        return sequences[best], float(scores[best])

    def _cross_entropy(self, sequences: np.ndarray, errors: Callable[[np.ndarray], np.ndarray], rounds: int,
                       elites: int, good_enough: float = -np.inf) -> tuple[np.ndarray, np.ndarray]:
        """Sequences ``(m, horizon, dim)`` and their ``errors``, with ``rounds`` cross-entropy rounds
        added: each draws ``m`` more around the ``elites`` best so far, until one is ``good_enough``."""
        scores = errors(sequences)
        m = len(sequences)
        for _ in range(rounds):
            if scores.min() <= good_enough:
                break
            elite = sequences[np.argsort(scores)[:elites]]
            spread = elite.std(axis=0) + 0.02  # a floor keeps a round from collapsing on one sequence
            fresh = np.clip(elite.mean(axis=0) + spread * self.rng.normal(size=(m, *sequences.shape[1:])), 0.0, 1.0)
            sequences = np.concatenate([sequences, fresh])
            scores = np.concatenate([scores, errors(fresh)])
        return sequences, scores

    def _rollout_errors(self, model, sequences, context, wanted, weights, own) -> np.ndarray:
        """Per sequence ``(m, horizon, dim)``: the smallest weighted error of a prefix's summed change."""
        cols, dims, periodic = own
        m, horizon = sequences.shape[:2]
        total = np.zeros((m, len(wanted)))
        ctx = np.repeat(context[None], m, axis=0)
        best = np.full(m, np.inf)
        for h in range(horizon):
            step = model.inverse.forward(sequences[:, h], ctx)
            total = total + step
            err = (((total - wanted) * weights) ** 2).sum(axis=1) + 1e-4 * h
            best = np.minimum(best, err)
            if h == 0:
                disturbance = self._disturbance(model, step)
            if h + 1 < horizon and len(cols):
                moved = context[cols] + total[:, dims]
                ctx = ctx.copy()
                ctx[:, cols] = np.where(periodic, np.mod(moved, 1.0), np.clip(moved, 0.0, 1.0))
        return best + disturbance

    def _guards(self, model: LearnedModel) -> list[tuple[LearnedModel, np.ndarray | None]]:
        """The models whose context is being reached and which act through ``model``'s outcome; none
        while exploring, where bumping into things is data."""
        if self.exploring:
            return []
        return [(g, w) for g, w in self._keep_still if g.structure.policy == model.outcome]

    def _disturbance(self, model: LearnedModel, change: np.ndarray) -> np.ndarray | float:
        """Per first command, squared: how much farther than ``context_tolerance`` its predicted
        ``change`` of ``model.outcome`` moves the outcome of a model whose context is being reached
        other than the way that model is wanted to move it, by that model's own forward predictions
        (exploiting only).

        Reaching ``object1_offset`` (standing behind object 1) drives the robot,
        and a straight drive from the wrong side runs into the object. In tests
        of 60 primitives the approach moved the objects 62 cm per test, 19 cm
        of it away from the goal, and pushed some along a wall for a metre
        (``benchmarks/push_budget.py``, docs/engine.md). The push model
        knows when a motion of the robot moves its object: added to the
        approach's error, it makes the shooting drive round. Moving the object
        the way it is wanted, up to the wanted change, is not counted (a reward
        test's push toward the spot gains from such a bump), nor is a nudge
        below the context gap worth reaching: standing behind an object touches it.
        """
        total: np.ndarray | float = 0.0
        for guard, wanted in self._guards(model):
            dims = guard.structure.policy_dims
            policy = change if dims is None else change[:, list(dims)]
            context = np.repeat(guard.context_now(self.layout, self.obs_unit)[None], len(change), axis=0)
            moved = guard.inverse.forward(policy, context)
            size = float(np.linalg.norm(wanted)) if wanted is not None else 0.0
            if size > 0.0:
                way = wanted / size
                moved = moved - np.clip(moved @ way, 0.0, size)[:, None] * way
            total = total + np.maximum(np.linalg.norm(moved, axis=1) - self.config.context_tolerance, 0.0) ** 2
        return total

    def _candidates(self, guess: np.ndarray, n: int) -> np.ndarray:
        """First commands to score: the inverse guess, ``n // 2`` around it, the rest uniform."""
        dim = len(guess)
        return np.concatenate([
            guess[None],
            np.clip(guess + self.rng.normal(0.0, 0.1, (n // 2, dim)), 0.0, 1.0),
            self.rng.uniform(0.0, 1.0, (n - n // 2, dim)),
        ])

    def _shoot_absolute(self, model, target, context, weights, guess) -> np.ndarray:
        """One command scored by where the forward model says the outcome ends (any value is one command away)."""
        guess = np.clip(guess, 0.0, 1.0)
        if self.config.shooting_samples == 0:
            return guess
        candidates = self._candidates(guess, self.config.shooting_samples)
        predicted = model.inverse.forward(candidates, np.repeat(context[None], len(candidates), axis=0))
        err = ((self.layout.wrap(predicted - target, model.outcome) * weights) ** 2).sum(axis=1)
        return candidates[int(np.argmin(err))]

    def _own_context(self, model: LearnedModel) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The context columns that are the outcome's own value, the outcome dimension each holds,
        and whether that dimension wraps: what a rollout moves along with the predicted change."""
        cols, dims, col = [], [], 0
        for ref in model.structure.contexts:
            width = ref.width(self.layout)
            if ref.space == model.outcome:
                own = range(width) if ref.dims is None else ref.dims
                cols.extend(col + j for j in range(width))
                dims.extend(own)
            col += width
        periodic = np.asarray(self.layout.by_name[model.outcome].space.periodic, dtype=bool)
        dims_arr = np.asarray(dims, dtype=int)
        return np.asarray(cols, dtype=int), dims_arr, periodic[dims_arr]
