"""Execution and refinement details: cross-entropy shooting, chained pushes, widening a context,
asking for where the evidence ended."""

import pickle
from contextlib import ExitStack
from types import SimpleNamespace

import numpy as np
import pytest

from chime_core.engine.config import HierarchyConfig, TestingExecution
from chime_core.engine.dataset import Dataset
from chime_core.engine.execution import Executor, Exploiting, Exploring
from chime_core.engine.execution.chain import ChainShooter, chain_for
from chime_core.engine.execution.contexts import reach_context, reach_free_context
from chime_core.engine.execution.pursuit import first_step, pursue
from chime_core.engine.hierarchy import Hierarchy, HierarchyUpdater
from chime_core.engine.layout import SpaceLayout
from chime_core.engine.model import ContextRef, ModelStructure
from chime_core.registry import load_registry
from chime_core.spaces import Space


def _config(**changes) -> TestingExecution:
    """The testbench's execution settings with the mean-only chained search (no spread, a fixed step cost)
    and a tolerance of 0.05, which these scenarios are drawn for; ``changes`` per group, e.g.
    ``chain={"spread": 1.0}``."""
    groups = {"tolerance": 0.05, "chain": {"step_cost": None, "spread": 0.0}}
    for key, value in changes.items():
        groups[key] = {**groups.get(key, {}), **value} if isinstance(value, dict) else value
    return TestingExecution.model_validate(groups)


class Unicycle:
    """An exact forward model of a differential drive in normalised units: it can only move along its heading."""

    def forward(self, policies, contexts):
        left, right = policies[:, 0] * 2 - 1, policies[:, 1] * 2 - 1
        heading = contexts[:, 0] * 2 * np.pi - np.pi
        speed, turn = 0.05 * (left + right), 0.2 * (right - left)
        return np.stack([speed * np.cos(heading), speed * np.sin(heading), turn], axis=1)


def _executor(refinements: int, seed: int) -> tuple[Executor, SimpleNamespace]:
    layout = SpaceLayout(
        [Space("wheels", "primitive", (-1, -1), (1, 1))],
        [Space("pose", "observable", (0, 0, -np.pi), (1, 1, np.pi), periodic=(False, False, True))],
    )
    env = SimpleNamespace(observe=lambda: np.array([0.5, 0.5, 0.0]))
    config = _config(shooting={"refinements": refinements})
    executor = Executor(env, layout, Dataset(layout), Hierarchy(), None, config, np.random.default_rng(seed),
                        on_iteration=lambda row: None, strategy=Exploiting())
    model = SimpleNamespace(inverse=Unicycle(), outcome="pose",
                            structure=ModelStructure("pose", "wheels", (ContextRef("pose", (2,)),)))
    return executor, model


def test_cross_entropy_rounds_find_turn_then_drive_sequences_random_shooting_misses():
    """Facing +x and asked to move sideways, the robot must turn, then drive: a narrow set of
    sequences. The rounds resample around the best ones; they keep every first-round sequence,
    so they can only do better on the same draw, and here they halve the error."""
    weights = np.array([1.0, 1.0, 0.0])  # position matters, heading is free
    plain, refined = [], []
    for seed in range(12):
        wanted = np.array([0.0, np.random.default_rng(seed).uniform(0.04, 0.09), 0.0])
        context = np.array([0.5])  # heading 0
        guess = np.array([0.6, 0.6])
        for refinements, scores in ((0, plain), (3, refined)):
            executor, model = _executor(refinements, seed)
            _, score = executor.shooter().best_sequence(model, wanted, context, weights, guess)
            scores.append(score)
    plain, refined = np.array(plain), np.array(refined)
    assert (refined <= plain + 1e-12).all()
    # squared errors, each with its 1e-4 per extra step: the rounds halve the plain draw's
    assert np.median(refined) < 0.6 * np.median(plain), (plain, refined)


class PushedAhead:
    """An object just ahead of the robot along +x: a pose change with dx > 0.01 pushes it by that change."""

    def forward(self, policies, contexts):
        return np.where(policies[:, :1] > 0.01, policies, 0.0)


def _guarded_first_steps(guard: bool, seed: int, object_wanted=(0.0, 0.05)) -> np.ndarray:
    """The robot's predicted first step when asked to go north-east from facing +x (turn, then drive)."""
    executor, model = _executor(3, seed)
    push = SimpleNamespace(inverse=PushedAhead(), outcome="object", context_now=lambda layout, obs: np.empty(0),
                           structure=ModelStructure("object", "pose", (), policy_dims=(0, 1)))
    wanted, context, weights = np.array([0.06, 0.06, 0.0]), np.array([0.5]), np.array([1.0, 1.0, 0.0])
    with ExitStack() as guarded:
        if guard:  # as reaching the push model's context does
            guarded.enter_context(executor.guards.keeping_still(push, np.array(object_wanted)))
        sequence, _ = executor.shooter().best_sequence(model, wanted, context, weights, np.array([0.6, 0.6]))
    return model.inverse.forward(sequence[:1], context[None])[0]


def test_reaching_an_objects_context_drives_round_the_object_instead_of_pushing_it():
    """Driving straight off toward the pose behind an object can push it away; while the testbench
    reaches a push model's context, the push model's forward prediction of how far each first
    command moves the object, other than the way it is wanted (north here), counts against it."""
    free = np.array([_guarded_first_steps(False, seed) for seed in range(8)])
    guarded = np.array([_guarded_first_steps(True, seed) for seed in range(8)])
    assert (free[:, 0] > 0.01).mean() >= 0.5, free  # unguarded, most first steps drive into it
    assert (guarded[:, 0] <= 0.01 + 0.02).all(), guarded  # guarded: at most a nudge (context_tolerance)
    assert (np.abs(guarded[:, 2]) > 0.05).mean() >= 0.5, guarded  # it turns first instead


def test_reaching_an_objects_context_may_push_it_the_way_it_is_wanted():
    """A bump that moves the object the way the push model is asked to move it is not held against
    the command: with the object wanted east, the guarded robot drives into it as the free one does."""
    free = np.array([_guarded_first_steps(False, seed) for seed in range(8)])
    east = np.array([_guarded_first_steps(True, seed, object_wanted=(0.2, 0.0)) for seed in range(8)])
    np.testing.assert_allclose(east, free)


def test_one_coordinate_of_a_context_gives_way_to_the_whole_space():
    """A push happens only when the robot stands within 15 of the object in both coordinates:
    a model that sees one coordinate of the offset is widened to the whole offset."""
    floor = ((0, 0), (100, 100))
    layout = SpaceLayout(
        [Space("wheels", "primitive", (-1, -1), (1, 1))],
        [Space("robot", "observable", *floor), Space("object", "observable", *floor),
         Space("offset", "observable", (-100, -100), (100, 100))],
    )
    data, rng = Dataset(layout), np.random.default_rng(1)
    for _ in range(1500):
        robot = rng.uniform(20, 80, 2)
        obj = robot + rng.uniform(-30, 30, 2)
        move = rng.uniform(-5, 5, 2)
        before = np.concatenate([robot, obj, obj - robot])
        pushed = np.abs(obj - robot).max() < 15
        after_obj = obj + move if pushed else obj
        after = np.concatenate([robot + move, after_obj, after_obj - robot - move])
        data.append("wheels", rng.uniform(-1, 1, 2), before, after)
    competence = load_registry().build("competence", "knn_gain", None)
    updater = HierarchyUpdater(HierarchyConfig(), competence, np.random.default_rng(0))
    hierarchy = Hierarchy()
    narrow = ModelStructure("object", "robot", (ContextRef("offset", (1,)),))
    hierarchy.models["object"] = SimpleNamespace(structure=narrow, created_at=0)
    build = lambda structure, created, previous=None: SimpleNamespace(structure=structure, created_at=created)  # noqa: E731
    with updater.decision():
        events = updater.refine_model(100, data, hierarchy, build, "object", hierarchy.models["object"])
    assert [e.action for e in events] == ["add_context"]
    assert hierarchy.models["object"].structure.contexts == (ContextRef("offset"),)


def test_a_context_that_stands_in_for_the_right_one_is_replaced_by_it():
    """The push depends on the offset; a model created with a drifting landmark instead is given
    the offset in the landmark's place, and a second landmark replaces nothing."""
    floor = ((0, 0), (100, 100))
    layout = SpaceLayout(
        [Space("wheels", "primitive", (-1, -1), (1, 1))],
        [Space("robot", "observable", *floor), Space("object", "observable", *floor),
         Space("offset", "observable", (-100, -100), (100, 100)), Space("landmark", "observable", (0,), (100,)),
         Space("other", "observable", (0,), (100,))],
    )
    data, rng = Dataset(layout), np.random.default_rng(2)
    marks = np.array([50.0, 50.0])
    for _ in range(1500):
        robot = rng.uniform(20, 80, 2)
        obj = robot + rng.uniform(-30, 30, 2)
        move = rng.uniform(-5, 5, 2)
        pushed = np.abs(obj - robot).max() < 15
        after_obj = obj + move if pushed else obj
        drift = np.clip(marks + rng.normal(0, 1, 2), 0, 100)
        before = np.concatenate([robot, obj, obj - robot, marks])
        after = np.concatenate([robot + move, after_obj, after_obj - robot - move, drift])
        data.append("wheels", rng.uniform(-1, 1, 2), before, after)
        marks = drift
    competence = load_registry().build("competence", "knn_gain", None)
    updater = HierarchyUpdater(HierarchyConfig(), competence, np.random.default_rng(0))
    hierarchy = Hierarchy()
    wrong = ModelStructure("object", "robot", (ContextRef("landmark"),))
    with updater.decision():
        base = updater.evaluate(wrong, data)[0]
        best = updater.contexts.replaced(wrong, base, data, hierarchy, ["offset"])
        assert best is not None and best.action == "replace_context"
        assert best.structure.contexts == (ContextRef("offset"),) and best.score > base + 0.1
        assert updater.contexts.replaced(wrong, base, data, hierarchy, ["other"]) is None


def test_an_absolute_model_of_a_driven_point_gives_way_to_the_change_model():
    """A point driven by velocity commands moves by the command; created absolute (its value after
    the iteration, as for a position-controlled hand), the refinement makes it predict the change.
    A point that goes where it is commanded keeps its absolute model."""
    layout = SpaceLayout(
        [Space("wheels", "primitive", (-1, -1), (1, 1))],
        [Space("driven", "observable", (0, 0), (100, 100)), Space("placed", "observable", (0, 0), (100, 100))],
    )
    data, rng = Dataset(layout), np.random.default_rng(4)
    driven, placed = np.array([50.0, 50.0]), np.array([50.0, 50.0])
    for _ in range(600):
        command = rng.uniform(-1, 1, 2)
        after_driven, after_placed = np.clip(driven + 5.0 * command, 0, 100), 50.0 + 50.0 * command
        data.append("wheels", command, np.concatenate([driven, placed]), np.concatenate([after_driven, after_placed]))
        driven, placed = after_driven, after_placed
    competence = load_registry().build("competence", "knn_gain", None)
    updater = HierarchyUpdater(HierarchyConfig(), competence, np.random.default_rng(0))
    build = lambda structure, created, previous=None: SimpleNamespace(structure=structure, created_at=created)  # noqa: E731
    for name, expected in (("driven", ["predict_change"]), ("placed", [])):
        hierarchy = Hierarchy()
        hierarchy.models[name] = SimpleNamespace(structure=ModelStructure(name, "wheels", absolute=True), created_at=0)
        with updater.decision():
            events = updater.refine_model(100, data, hierarchy, build, name, hierarchy.models[name])
        assert [e.action for e in events][:1] == expected, name
        assert hierarchy.models[name].structure.absolute is (name == "placed")


def test_frontier_lift_points_at_the_space_whose_rare_changes_go_with_an_unexplained_one():
    """The robot moves in most rows, the object in one row in ten, and the reward changes only
    on some object rows: the object's lift is high, the robot's about 1, a noise's none."""
    from chime_core.engine.curiosity import FrontierAssociation

    layout = SpaceLayout(
        [Space("wheels", "primitive", (-1, -1), (1, 1))],
        [Space("robot", "observable", (0, 0), (1, 1)), Space("object", "observable", (0, 0), (1, 1)),
         Space("reward", "observable", (0,), (1,)), Space("noise", "observable", (0,), (1,))],
    )
    frontier = FrontierAssociation(layout)
    # the reward's very first change comes before it looks stateful: the row is kept all the same
    frontier.update_unexplained(["robot", "object"], modelled={"robot", "object"})
    for row in range(5):
        frontier.add(row, np.array([0.01, 0.0, 0.0, 0.0, 0.0, 0.3]))
    frontier.add(5, np.array([0.01, 0.0, 0.02, 0.0, 0.5, 0.3]))
    assert frontier.event_rows("object") == []
    frontier.update_unexplained(["robot", "object", "reward"], modelled={"robot", "object"})
    assert frontier.event_rows("object") == [5]
    rng = np.random.default_rng(0)
    for row in range(6, 2000):
        robot = rng.random() < 0.8
        obj = robot and rng.random() < 0.1
        reward = obj and rng.random() < 0.2
        delta = np.array([0.01 * robot, 0.0, 0.02 * obj, 0.0, 0.5 * reward, rng.uniform(-1, 1)])
        frontier.add(row, delta)
    assert frontier.unexplained == ["reward"]
    assert frontier.lift("object") > 5.0
    assert 0.9 < frontier.lift("robot") < 1.5
    assert frontier.lift("noise") < 1.5
    events = frontier.event_rows("object")
    assert events and len(events) == frontier.joint[2, 2]
    # a space stays to be explained while it has no model, even if it looks flat in a recent window
    frontier.update_unexplained([], modelled={"robot", "object"})
    assert frontier.unexplained == ["reward"]
    frontier.update_unexplained([], modelled={"robot", "object", "reward"})
    assert frontier.unexplained == [] and frontier.lift("object") == 0.0


def test_a_reward_that_changed_once_is_to_be_explained_though_it_never_looked_stateful():
    """Its one change came on the last step before a reset: no row's *before* shows the new value,
    so the autocorrelation test never calls it stateful. Changed on some rows, fewer than half, and
    without a model, it is unexplained all the same, and the push that went with it an event."""
    from chime_core.engine.curiosity import FrontierAssociation

    layout = SpaceLayout(
        [Space("wheels", "primitive", (-1, -1), (1, 1))],
        [Space("object", "observable", (0, 0), (1, 1)), Space("reward", "observable", (0,), (1,)),
         Space("noise", "observable", (0,), (1,))],
    )
    frontier = FrontierAssociation(layout)
    for row in range(100):
        frontier.add(row, np.array([0.02 * (row % 10 == 9), 0.0, 0.5 * (row == 49), 0.3]))
    frontier.update_unexplained(["object"], modelled={"object"})
    assert frontier.unexplained == ["reward"]  # noise changed on every row: never to be explained
    assert frontier.event_rows("object") == [49]


def test_a_stateful_space_that_changes_on_most_rows_is_never_to_be_explained():
    """A random walk that nothing moves is stateful and has no model, but it changes on every row: it
    has no events to reproduce, and counting it would put every row among the unexplained changes and
    every lift at 1. The reward's rare changes still point at the object."""
    from chime_core.engine.curiosity import FrontierAssociation

    layout = SpaceLayout(
        [Space("wheels", "primitive", (-1, -1), (1, 1))],
        [Space("object", "observable", (0, 0), (1, 1)), Space("reward", "observable", (0,), (1,)),
         Space("walk", "observable", (0,), (1,))],
    )
    frontier = FrontierAssociation(layout)
    rng = np.random.default_rng(0)
    for row in range(2000):
        obj = rng.random() < 0.1
        reward = obj and rng.random() < 0.2
        frontier.add(row, np.array([0.02 * obj, 0.0, 0.5 * reward, 0.01]))
        if row % 50 == 49:
            frontier.update_unexplained(["object", "walk", "reward"], modelled={"object"})
    assert frontier.unexplained == ["reward"]
    assert frontier.lift("object") > 3.0
    assert frontier.event_rows("object")  # the pushes that went with a reward change, to re-enact
    assert all(changed[0] or changed[1] for _, changed in frontier._events)  # the walk alone is no event


class _Evidence:
    """An inverse model whose every answer rests on one example: pushed by ``policy`` from ``source``."""

    def __init__(self, policy, source):
        self.policy, self.source = np.asarray(policy, float), np.asarray(source, float)
        self.asked = []

    def predict(self, wanted, context):
        from chime_core.interfaces import Prediction

        self.asked.append(np.asarray(wanted, float))
        return Prediction(policy=self.policy, source_context=self.source, distance=0.0)


def _reward_executor():
    """A reward that jumps by 0.5 when a thing is pushed onto a spot; the reward model sees the thing's value."""
    layout = SpaceLayout(
        [Space("push", "primitive", (-1, -1), (1, 1))],
        [Space("thing", "observable", (0, 0), (1, 1)), Space("reward", "observable", (0,), (1,))],
    )
    env = SimpleNamespace(observe=lambda: np.array([0.5, 0.5, 0.0]))
    hierarchy = Hierarchy()
    thing = SimpleNamespace(outcome="thing", structure=ModelStructure("thing", "push"))
    hierarchy.models["thing"] = thing
    executor = Executor(env, layout, Dataset(layout), hierarchy, None, _config(), np.random.default_rng(0),
                        on_iteration=lambda row: None, strategy=Exploiting())
    inverse = _Evidence(policy=[-0.05, 0.1], source=[0.3, 0.6])  # it entered the spot from (0.3, 0.6)
    reward = SimpleNamespace(inverse=inverse, outcome="reward", max_step=np.array([0.5]),
                             structure=ModelStructure("reward", "thing", (ContextRef("thing"),)))
    reward.context_now = lambda layout, obs: obs[:2]
    return executor, reward, thing


def test_a_model_that_sees_its_policy_space_asks_it_for_where_the_evidence_ended():
    """``reward <- thing | thing``: the example pushed the thing by (-0.05, 0.1) from (0.3, 0.6). The
    thing is asked to end at (0.25, 0.7) in one pursuit, not first brought to (0.3, 0.6) and then pushed."""
    executor, reward, thing = _reward_executor()
    asked, reached = [], []
    plain_act = Executor.act

    def act(self, model, wanted, weights, depth):
        if model is thing:
            asked.append(np.asarray(wanted))
            return 1
        return plain_act(self, model, wanted, weights, depth)

    executor.pursue = lambda model, target, **kw: reached.append(model) or SimpleNamespace(steps=1)
    executor.act = act.__get__(executor)
    executor.budget = 10
    assert executor.act(reward, np.array([0.5]), np.ones(1), 0) == 1
    assert reached == []  # the thing's own context (0.3, 0.6) is not reached as a separate step
    np.testing.assert_allclose(asked[0], np.array([0.25, 0.7]) - np.array([0.5, 0.5]))
    assert reach_context(executor, reward, np.array([0.3, 0.6]), depth=0) == 1  # as it would be without
    assert reached == [thing]


def test_a_change_one_step_was_seen_to_make_is_asked_for_whole():
    """The reward only ever jumped by 0.5: a planner's waypoint at 0.25 would ask for a change no
    example shows. A remaining change within the model's largest step is asked for as it is."""
    from chime_planners.straight_line import StraightLinePlanner

    executor, reward, _ = _reward_executor()
    executor.planner = StraightLinePlanner()
    wanted = first_step(executor, reward, np.array([0.0]), np.array([0.5]), np.array([0.5]))
    np.testing.assert_allclose(wanted, [0.5])
    reward.max_step = np.array([0.2])  # a change larger than any seen is still split by the planner
    assert first_step(executor, reward, np.array([0.0]), np.array([0.5]), np.array([0.5]))[0] < 0.5


def _context_reacher(strategy):
    """A push model that saw its evidence with the pusher at (0.3, 0.6); the pusher stands at (0.5, 0.5)."""
    layout = SpaceLayout(
        [Space("drive", "primitive", (-1, -1), (1, 1))],
        [Space("pusher", "observable", (0, 0), (1, 1)), Space("thing", "observable", (0, 0), (1, 1)),
         Space("mark", "observable", (0, 0), (1, 1))],
    )
    env = SimpleNamespace(observe=lambda: np.array([0.5, 0.5, 0.2, 0.2, 0.7, 0.7]))
    hierarchy = Hierarchy()
    hierarchy.models["pusher"] = SimpleNamespace(outcome="pusher", structure=ModelStructure("pusher", "drive"))
    executor = Executor(env, layout, Dataset(layout), hierarchy, None, _config(), np.random.default_rng(0),
                        on_iteration=lambda row: None, strategy=strategy)
    asked = []
    executor.pursue = lambda model, target, **kw: asked.append(np.asarray(target)) or SimpleNamespace(steps=1)
    executor.budget = 10**6
    push = SimpleNamespace(outcome="thing", structure=ModelStructure("thing", "pusher", (ContextRef("pusher"),)))
    return executor, push, asked


def test_while_learning_a_context_is_reached_with_noise_and_the_testbench_reaches_it_exactly():
    """SAGG-RIAC explores around the inverse prediction: the learner's executor asks for a pose near
    the one the evidence was gathered in (a push from there goes a way no example went), with the
    configured spread; an executor that does not explore (the testbench's) asks for the pose itself."""
    source = np.array([0.3, 0.6])
    executor, push, asked = _context_reacher(Exploiting())  # as evaluation.Testbench builds it
    for _ in range(5):
        reach_context(executor, push, source, depth=0)
    np.testing.assert_allclose(np.array(asked), np.tile(source, (5, 1)))

    executor, push, asked = _context_reacher(Exploring(context_noise=0.01))  # as the learner builds it
    for _ in range(400):
        reach_context(executor, push, source, depth=0)
    spread = np.array(asked) - source
    assert 0.008 < spread.std() < 0.012 and np.all(np.abs(spread.mean(axis=0)) < 0.002)

    executor, push, asked = _context_reacher(Exploring(context_noise=0.0))  # off: the learner reaches it exactly
    reach_context(executor, push, source, depth=0)
    np.testing.assert_allclose(asked[0], source)


def _reward_over_push(strategy):
    """``reward <- thing | thing, pusher, mark``: the thing is pushed by the pusher, and the mark (the
    pusher's offset from something) is moved through the pusher too."""
    executor, push, asked = _context_reacher(strategy)
    executor.hierarchy.models["thing"] = push
    executor.hierarchy.models["mark"] = SimpleNamespace(outcome="mark", structure=ModelStructure("mark", "pusher"))
    reward = SimpleNamespace(outcome="reward", structure=ModelStructure(
        "reward", "thing", (ContextRef("thing"), ContextRef("pusher"), ContextRef("mark"))))
    reach_context(executor, reward, np.array([0.2, 0.2, 0.3, 0.6, 0.4, 0.4]), depth=0, skip="thing")
    return executor, push, asked


def test_exploiting_a_context_the_policy_pursuit_puts_in_place_or_undoes_is_not_reached_first():
    """Pushing the thing moves the pusher where that push needs it, and so moves the mark again: the
    testbench's executor does not first drive the pusher to where it stood in the example, nor the mark
    (that spent the test budget: such reward models scored 0). A push model still reaches its pusher."""
    executor, push, asked = _reward_over_push(Exploiting())
    assert asked == []
    reach_context(executor, push, np.array([0.3, 0.6]), depth=0)
    np.testing.assert_allclose(asked[0], [0.3, 0.6])


def test_the_learner_still_re_enacts_every_context_of_the_evidence():
    """While learning, the whole context of the example is reached (the data then show whether it matters)."""
    _, _, asked = _reward_over_push(Exploring(context_noise=0.01))
    assert len(asked) == 2
    np.testing.assert_allclose(asked[0], [0.3, 0.6], atol=0.05)  # the pusher, with the context noise


class _StillWorld:
    """A world that pickles (a test's SimpleNamespace of lambdas does not) and never moves."""

    def observe(self):
        return np.array([0.5, 0.5, 0.0])


class _Owner:
    """Stands in for the learner, whose bound method is its executor's ``on_iteration``."""

    def __init__(self):
        self.rows = []

    def after_iteration(self, row):
        self.rows.append(row)


def test_an_executor_pickles_with_its_strategy_and_its_owners_callback():
    """A checkpoint pickles the learner with its executor: the strategy, the guards and ``on_iteration``
    (a bound method of the learner) come back."""
    executor, model = _executor(0, 0)
    for strategy in (Exploring(context_noise=0.01), Exploiting()):
        built = Executor(_StillWorld(), executor.layout, Dataset(executor.layout), Hierarchy(), None,
                         _config(), np.random.default_rng(0), _Owner().after_iteration, strategy)
        copy = pickle.loads(pickle.dumps(built))
        assert copy.strategy == strategy and copy.disturbance(model, np.zeros((1, 3))) == 0.0
        copy.on_iteration(7)
        assert copy.on_iteration.__self__.rows == [7]


class _StraightDrives(Unicycle):
    """The pose model's evidence for any change: a straight drive made facing north (heading pi/2)."""

    def predict(self, wanted, context):
        from chime_core.interfaces import Prediction

        return Prediction(policy=np.array([0.8, 0.8]), source_context=np.array([0.75]), distance=0.0)


# The testbench's strategy with a free-context tolerance wide enough for the pusher's heading (a frozen value).
PUSHER_STRATEGY = Exploiting(free_tolerance=0.08)


def _pusher(strategy=PUSHER_STRATEGY, **config):
    """Facing +x, asked by a push model (whose context is in place) to move north, heading left free."""
    executor, pose = _executor(0, 0)
    executor.config = _config(**config)
    executor.strategy = strategy
    pose.inverse = _StraightDrives()
    pose.context_now = lambda layout, obs: obs[2:3]
    executor.hierarchy.models["pose"] = pose
    turns = []
    executor.pursue = lambda model, target, **kw: (turns.append((model, np.asarray(target), kw))
                                                   or SimpleNamespace(steps=1))
    executor.budget = 10
    return executor, pose, turns


def test_before_a_push_the_robot_turns_to_the_heading_its_evidence_drove_in():
    """A push asks the robot only where to go; reaching that by an arc pushed the object much less
    than the example's straight drive. The testbench's executor first turns the robot (the free
    dimension the robot model sees as context) to where that drive was made from."""
    executor, pose, turns = _pusher()
    wanted, weights = np.array([0.0, 0.06, 0.0]), np.array([1.0, 1.0, 0.0])
    assert reach_free_context(executor, pose, wanted, weights, depth=1) == 1
    model, target, kw = turns[0]
    assert model is pose
    np.testing.assert_allclose(target, [0.5, 0.5, 0.75])  # same place, facing north
    np.testing.assert_allclose(kw["weights"], [0.1, 0.1, 1.0])
    assert kw["tolerance"] == 0.04

    push = SimpleNamespace(inverse=_Evidence(policy=[0.0, 0.06], source=[0.5, 0.5]), outcome="object",
                           context_now=lambda layout, obs: obs[:2],  # it sees where the robot stands
                           structure=ModelStructure("object", "pose", (ContextRef("pose", (0, 1)),),
                                                    policy_dims=(0, 1)))
    # the push's own context is in place (its evidence was gathered where the robot stands): no approach
    assert executor.act(push, np.array([0.0, 0.05]), np.ones(2), 0) == 1
    assert len(turns) == 2 and turns[1][0] is pose
    np.testing.assert_allclose(turns[1][1], [0.5, 0.5, 0.75])  # the turn, not an approach


def test_no_turn_first_while_learning_when_facing_the_way_or_when_off():
    wanted, weights = np.array([0.0, 0.06, 0.0]), np.array([1.0, 1.0, 0.0])
    for executor, pose, turns in (_pusher(Exploring()), _pusher(Exploiting(free_tolerance=None))):
        assert reach_free_context(executor, pose, wanted, weights, depth=1) == 0 and turns == []
    executor, pose, turns = _pusher(Exploiting(free_tolerance=0.3))  # 0.25 of a turn off: within it
    assert reach_free_context(executor, pose, wanted, weights, depth=1) == 0 and turns == []
    executor, pose, turns = _pusher()
    assert reach_free_context(executor, pose, wanted, np.ones(3), depth=1) == 0  # the caller wants the heading kept


def test_a_heading_turned_past_half_a_turn_is_scored_near_its_goal_not_a_turn_away():
    """Asked to turn by +179 deg from heading 0 and ending at -179 deg (+181), the pursuit's
    ``reached`` wraps to -179 deg, a whole turn from the goal; the testbench scores the change
    taken the shortest way from the goal: 2 deg off a 179 deg turn."""
    from chime_core.engine.execution import PursuitResult

    layout = SpaceLayout([Space("wheels", "primitive", (-1, -1), (1, 1))],
                         [Space("pose", "observable", (0, 0, -np.pi), (1, 1, np.pi), periodic=(False, False, True))])
    start = np.array([0.5, 0.5, 0.5])
    target, end = np.array([0.5, 0.5, 0.5 + 179 / 360]), np.array([0.5, 0.5, 0.5 - 179 / 360])
    goal, reached, remaining = (layout.wrap(v, "pose") for v in (target - start, end - start, target - end))
    result = PursuitResult(start, end, goal, reached, 3, True, remaining)
    np.testing.assert_allclose(result.reached, [0.0, 0.0, -179 / 360])
    np.testing.assert_allclose(result.reached_nearest_goal, [0.0, 0.0, 181 / 360])
    competence = load_registry().build("competence", "knn_gain", None)
    assert competence.goal_competence(result.goal, result.reached) == 0.0
    assert competence.goal_competence(result.goal, result.reached_nearest_goal) > 0.98
    plain = PursuitResult(start, end, goal, reached, 3, True)  # built without the remaining error
    np.testing.assert_allclose(plain.reached_nearest_goal, plain.reached)


class _PushedWhenTouching:
    """An object pushed along +x by as much of the robot's +x drive as is left once the robot touches it:
    the robot must first close the gap (the offset, object − robot, in x) to 0.03, within 0.03 in y."""

    def forward(self, policies, contexts):
        gap_x, gap_y = contexts[:, 0] - 0.5, contexts[:, 1] - 0.5  # offset space [-0.5, 0.5]²
        lined_up = (gap_x > 0.0) & (np.abs(gap_y) < 0.03)
        dx = np.where(lined_up, np.maximum(policies[:, 0] - np.maximum(gap_x - 0.03, 0.0), 0.0), 0.0)
        return np.stack([dx, np.zeros_like(dx)], axis=1)


class _OffsetFollowsRobot:
    """The offset from an object changes by minus the robot's motion (the object at rest)."""

    def forward(self, policies, contexts):
        return -policies


# The testbench's strategy as it is built by default (a frozen value).
TESTBENCH_STRATEGY = Exploiting()


def _chained_pusher(gap_x: float, strategy=TESTBENCH_STRATEGY, pushes: bool = True, **config):
    """Robot facing +x, the object ``gap_x`` ahead; a push model ``object <- pose[0,1] | offset``."""
    layout = SpaceLayout(
        [Space("wheels", "primitive", (-1, -1), (1, 1))],
        [Space("pose", "observable", (0, 0, -np.pi), (1, 1, np.pi), periodic=(False, False, True)),
         Space("object", "observable", (0, 0), (1, 1)),
         Space("offset", "observable", (-0.5, -0.5), (0.5, 0.5))],
    )
    robot, thing = np.array([0.3, 0.5, 0.0]), np.array([0.3 + gap_x, 0.5])
    env = SimpleNamespace(observe=lambda: np.concatenate([robot, thing, thing - robot[:2]]))
    hierarchy = Hierarchy()
    pose = SimpleNamespace(inverse=Unicycle(), outcome="pose",
                           structure=ModelStructure("pose", "wheels", (ContextRef("pose", (2,)),)))
    offset = SimpleNamespace(inverse=_OffsetFollowsRobot(), outcome="offset",
                             structure=ModelStructure("offset", "pose", (), policy_dims=(0, 1)))
    push = SimpleNamespace(inverse=_PushedWhenTouching() if pushes else SimpleNamespace(forward=lambda p, c: 0 * p),
                           outcome="object",
                           structure=ModelStructure("object", "pose", (ContextRef("offset"),), policy_dims=(0, 1)))
    push.context_now = lambda layout, obs: obs[..., 5:7]  # one observation or a batch of rollouts
    pose.context_now = lambda layout, obs: obs[..., 2:3]
    offset.context_now = lambda layout, obs: obs[..., :0]
    hierarchy.models.update(pose=pose, offset=offset)
    executor = Executor(env, layout, Dataset(layout), hierarchy, None, _config(**config),
                        np.random.default_rng(0), on_iteration=lambda row: None, strategy=strategy)
    executor.budget = 10
    return executor, push, pose


def _chain(executor, push):
    """The chain the executor's act would shoot ``push`` through, if any."""
    return chain_for(push, executor.hierarchy, executor.layout, executor.config)


def _push_command(executor, push, wanted):
    """The first primitive of the chained shooting for change ``wanted`` of the object (None: no push in sight)."""
    shooter = ChainShooter(executor.layout, executor.config, executor.rng, executor.obs_unit)
    return shooter.first_command(push, _chain(executor, push), wanted, np.ones(2))


def test_exploiting_a_push_is_chosen_through_the_robot_offset_and_object_models_at_once():
    """The object stands 0.12 ahead and is wanted 0.05 further east. No single model says how: the
    robot model moves the robot, the offset model says how the gap closes, and only the push model,
    in contact, moves the object. Rolled out together, they drive the robot straight at the object."""
    executor, push, pose = _chained_pusher(0.12)
    chain = _chain(executor, push)
    assert chain is not None and chain.driver is pose and [m.outcome for m in chain.movers] == ["offset"]
    firsts = []
    for seed in range(5):
        executor.rng = np.random.default_rng(seed)
        command = _push_command(executor, push, np.array([0.05, 0.0]))
        assert command is not None
        firsts.append(pose.inverse.forward(command[None], np.array([[0.5]]))[0])
    firsts = np.array(firsts)
    assert (firsts[:, 0] > 0.03).all(), firsts  # it drives toward the object
    assert (np.abs(firsts[:, 2]) < 0.1).all(), firsts  # without turning away from it


def test_a_chained_push_acts_through_the_primitive_and_gives_way_when_no_push_is_in_sight():
    executor, push, _ = _chained_pusher(0.12)
    executed = []
    executor.execute_primitive = lambda name, value: executed.append((name, np.asarray(value)))
    assert executor.act(push, np.array([0.05, 0.0]), np.ones(2), 0) == 1
    assert executed and executed[0][0] == "wheels"

    # a push model that never sees the object move: no sequence closes the gap, the chain gives way
    executor, push, _ = _chained_pusher(0.12, pushes=False)
    assert _push_command(executor, push, np.array([0.05, 0.0])) is None


def test_with_warm_start_a_chained_step_draws_the_last_steps_plan_moved_on_by_one_command(monkeypatch):
    """The plan a step acted on is kept for the goal; the next step's first sequence is that plan without
    its first command, its last command held to the horizon. A new goal starts from nothing."""
    executor, push, _ = _chained_pusher(0.12, chain={"warm_start": True})
    executor.execute_primitive = lambda name, value: None
    drawn = []
    errors = ChainShooter.errors
    def spy(self, model, chain, sequences, wanted, weights):
        drawn.append(sequences.copy())
        return errors(self, model, chain, sequences, wanted, weights)

    monkeypatch.setattr(ChainShooter, "errors", spy)
    assert executor.act(push, np.array([0.05, 0.0]), np.ones(2), 0) == 1
    plan = executor.plans["object"]
    first_draw_of_step_two = len(drawn)
    assert executor.act(push, np.array([0.05, 0.0]), np.ones(2), 0) == 1
    moved_on = np.concatenate([plan[1:], plan[-1:]])
    np.testing.assert_array_equal(drawn[first_draw_of_step_two][0], moved_on)
    assert not np.array_equal(drawn[0][0], moved_on)  # the first step drew afresh

    executor.budget = 5
    executor.pursue(push, executor.value_of("object"))  # already there: a new goal, nothing to do
    assert executor.plans == {}


def test_a_step_cost_relative_to_the_gap_lets_a_small_push_far_off_be_accepted():
    """The object 0.25 ahead, wanted 0.02 further: three commands at least to get there and push. An
    absolute cost of 1e-4 per command reaches half the squared gap (2e-4) by the third, so the chain sees
    no push; a cost of a hundredth of the squared gap per command leaves the rollout's error to judge."""
    for seed in range(4):
        executor, push, pose = _chained_pusher(0.25)
        executor.rng = np.random.default_rng(seed)
        assert _push_command(executor, push, np.array([0.02, 0.0])) is None
        executor, push, pose = _chained_pusher(0.25, chain={"step_cost": 0.01})
        executor.rng = np.random.default_rng(seed)
        command = _push_command(executor, push, np.array([0.02, 0.0]))
        assert command is not None
        assert pose.inverse.forward(command[None], np.array([[0.5]]))[0, 0] > 0.05  # driving at the object


class _UnsurePush(_PushedWhenTouching):
    """The same pushes, but in contact the evidence disagrees by 0.1 either way (variance 0.01)."""

    def __init__(self, unsure: bool = True):
        self.unsure = unsure

    def forward_spread(self, policies, contexts):
        change = self.forward(policies, contexts)
        return change, np.where((change[:, 0] > 0) & self.unsure, 0.01, 0.0)


def test_with_chain_spread_a_push_the_evidence_is_split_on_is_not_made_and_a_sure_one_is_unchanged():
    """Wanted: 0.05. A push whose outcome the evidence leaves 0.1 either way has an expected squared error
    of at least 0.01, more than standing still (0.05² = 0.0025): the testbench leaves the object where it
    is. Where the evidence agrees, the spread changes nothing (the same command from the same generator)."""
    for seed in range(3):
        commands = {}
        for name, unsure, spread in (("mean", True, 0.0), ("unsure", True, 1.0), ("sure", False, 1.0)):
            executor, push, _ = _chained_pusher(0.12, chain={"spread": spread})
            push.inverse = _UnsurePush(unsure)
            executor.rng = np.random.default_rng(seed)
            commands[name] = _push_command(executor, push, np.array([0.05, 0.0]))
        assert commands["mean"] is not None and commands["unsure"] is None
        np.testing.assert_array_equal(commands["sure"], commands["mean"])


def _asks_inverse(push) -> list:
    """Make ``push``'s inverse look-up (the fallback's first step) record that it was asked, and fail."""
    asked = []

    def predict(query, context):
        asked.append(query)
        raise ValueError("no examples")
    push.inverse.predict = predict
    return asked


def test_a_test_that_sees_no_push_looks_twice_as_far_and_then_ends(monkeypatch):
    """The testbench never re-approaches through the inverse look-up after a chained search (that knocked
    objects pushed near their goal away again): a second search of twice the horizon, then the pursuit ends."""
    executor, push, _ = _chained_pusher(0.12, pushes=False)
    asked, horizons, executed = _asks_inverse(push), [], []
    shoot = ChainShooter.first_command
    monkeypatch.setattr(ChainShooter, "first_command",
                        lambda self, *args, horizon=None: (horizons.append(horizon)
                                                           or shoot(self, *args, horizon=horizon)))
    executor.execute_primitive = lambda name, value: executed.append(name)
    assert executor.act(push, np.array([0.05, 0.0]), np.ones(2), 0) == 0
    assert horizons == [None, 16] and executed == [] and asked == []

    executor, push, _ = _chained_pusher(0.12)  # a push in sight: acted on at once
    executor.execute_primitive = lambda name, value: executed.append(name)
    assert executor.act(push, np.array([0.05, 0.0]), np.ones(2), 0) == 1 and executed == ["wheels"]

    # the learner falls back: the inverse look-up is asked
    executor, push, _ = _chained_pusher(0.12, Exploring(), pushes=False)
    asked = _asks_inverse(push)
    assert executor.act(push, np.array([0.05, 0.0]), np.ones(2), 0) == 0 and len(asked) == 1


def test_a_model_chains_only_with_the_chained_search_enabled_and_a_model_moving_each_context():
    for strategy in (Exploring(), Exploiting()):
        executor, push, _ = _chained_pusher(0.12, strategy, chain={"enabled": False})
        assert _chain(executor, push) is None
        executor, push, _ = _chained_pusher(0.12, strategy)
        assert _chain(executor, push) is not None
    executor, push, _ = _chained_pusher(0.12)
    del executor.hierarchy.models["offset"]  # a context no model on the robot moves: nothing to roll it out with
    assert _chain(executor, push) is None


class _Follower:
    """A level that goes a fifth of the way toward its switch each step, whatever is commanded: the exact
    forward model of ``lamp <- switch | lamp, switch`` in normalised units; its inverse proposes the switch's
    change toward the wanted sign."""

    def forward(self, policies, contexts):
        lamp, switch = contexts[:, 0], contexts[:, 1]
        return (0.2 * (np.clip(switch + policies[:, 0], 0.0, 1.0) - lamp))[:, None]

    def predict(self, wanted, context):
        from chime_core.interfaces import Prediction

        switch = 1.0 if wanted[0] > 0 else 0.0
        return Prediction(policy=np.array([switch - context[1]]), source_context=context.copy(), distance=0.0)


def _level_on_switch(layout: SpaceLayout, env, inverse, strategy) -> tuple[Executor, SimpleNamespace]:
    """An executor over ``env`` (observing the switch, then the lamp) with ``lamp <- switch | lamp, switch``
    acting through ``inverse`` and a switch model on the primitive ``move``; the executor and the lamp's
    model."""
    hierarchy = Hierarchy()
    hierarchy.models["switch"] = SimpleNamespace(outcome="switch", structure=ModelStructure("switch", "move"))
    model = SimpleNamespace(inverse=inverse, outcome="lamp", max_step=None,
                            structure=ModelStructure("lamp", "switch", (ContextRef("lamp"), ContextRef("switch"))))
    model.context_now = lambda layout, obs: obs[..., [1, 0]]
    hierarchy.models["lamp"] = model
    executor = Executor(env, layout, Dataset(layout), hierarchy, None, _config(tolerance=0.01),
                        np.random.default_rng(0), on_iteration=lambda row: None, strategy=strategy)
    return executor, model


def _lamp_pursuit(strategy, lamp: float, switch: float, target: float) -> tuple[int, list]:
    """Pursue ``target`` of a following level from ``lamp`` with the switch at ``switch``: the steps spent
    and the changes handed to the lamp's model."""
    layout = SpaceLayout(
        [Space("move", "primitive", (-1, -1), (1, 1))],
        [Space("switch", "observable", (0,), (1,)), Space("lamp", "observable", (0,), (1,))],
    )
    level = {"lamp": lamp}  # falls by 0.01 a step: the switch is off
    env = SimpleNamespace(observe=lambda: np.array([switch, level["lamp"]]))
    executor, model = _level_on_switch(layout, env, _Follower(), strategy)
    acted = []

    def act(model, wanted, weights, depth):
        acted.append(wanted)
        level["lamp"] -= 0.01
        executor.obs_unit = layout.normalise_observation(env.observe())
        return 1

    executor.act = act
    executor.budget = 3
    result = pursue(executor, model, np.array([target]), budget=3)
    return result.steps, acted


def test_a_test_ends_where_every_change_it_could_ask_for_would_widen_the_gap():
    """The level stands 0.044 above its goal and falls by 0.11 with the switch off; on, it rises: no change
    of the switch brings it closer, so the test keeps where it stands. Further off, falling helps: it acts.
    The learner acts either way (what an overshoot does is data)."""
    steps, acted = _lamp_pursuit(Exploiting(), lamp=0.552, switch=0.0, target=0.508)
    assert steps == 0 and acted == []
    steps, acted = _lamp_pursuit(Exploiting(), lamp=0.70, switch=0.0, target=0.508)
    assert steps == 3 and len(acted) == 3
    steps, acted = _lamp_pursuit(Exploring(), lamp=0.552, switch=0.0, target=0.508)
    assert steps == 3


class _RoundTrip:
    """The inverse and forward model of a level moved by its switch: the forward model sees any change of
    the switch bringing the level straight to its goal (so no change is seen to widen the gap), whatever
    the world then does."""

    def forward(self, policies, contexts):
        return np.full((len(policies), 1), 0.5) - contexts[:, :1]

    def predict(self, wanted, context):
        from chime_core.interfaces import Prediction

        return Prediction(policy=np.array([0.1]), source_context=context.copy(), distance=0.0)


def _round_pursuit(strategy, lamps: list[float], budget: int = 12) -> tuple[int, float]:
    """Pursue 0.5 of a level the world takes round ``lamps`` (one step each, then again from the first),
    the switch and a wandering space no model reads changing every step; the steps spent and the level
    where the pursuit ended."""
    layout = SpaceLayout(
        [Space("move", "primitive", (-1, -1), (1, 1))],
        [Space("switch", "observable", (0,), (1,)), Space("lamp", "observable", (0,), (1,)),
         Space("cat", "observable", (0,), (1,))],
    )
    state = {"step": 0}
    env = SimpleNamespace(observe=lambda: np.array([state["step"] % len(lamps) / 10,
                                                    lamps[state["step"] % len(lamps)], state["step"] / 100]))
    executor, model = _level_on_switch(layout, env, _RoundTrip(), strategy)

    def act(model, wanted, weights, depth):
        state["step"] += 1
        executor.obs_unit = layout.normalise_observation(env.observe())
        return 1

    executor.act = act
    executor.budget = budget
    result = pursue(executor, model, np.array([0.5]), budget=budget)
    return result.steps, float(result.end[0])


def test_a_test_that_comes_back_where_it_stood_ends_at_the_closest_approach_of_its_loop():
    """The look-ups take the level round 0.8, 0.6, 0.7 and back: the test goes round once, then ends the
    second time it stands at 0.6 (a wandering space no model reads does not hide the loop). A way that
    never comes back is followed to the end of the budget, and the learner goes on round the loop."""
    steps, end = _round_pursuit(Exploiting(), [0.8, 0.6, 0.7])
    assert (steps, end) == (4, pytest.approx(0.6))
    steps, end = _round_pursuit(Exploiting(), [0.8, 0.6, 0.7, 0.65, 0.62, 0.61, 0.9, 0.95, 0.85, 0.75, 0.72, 0.71])
    assert steps == 12
    steps, end = _round_pursuit(Exploring(), [0.8, 0.6, 0.7])
    assert steps == 12
