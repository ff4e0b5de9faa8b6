"""Planners on a toy 2-D world with walls: the forward model stops at a wall."""

from __future__ import annotations

import numpy as np
import pytest

from chime_core.errors import NoPlanError
from chime_core.interfaces import StepModel
from chime_core.registry import load_registry
from chime_planners import plugin
from chime_planners.rrt import RRTParams, RRTPlanner
from chime_planners.straight_line import StraightLineParams, StraightLinePlanner


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]


class WallWorld:
    """A StepModel: moves straight toward the target (at most ``max_step``), stopping at any wall."""

    def __init__(self, walls=(), max_step=(0.1, 0.1)):
        self.walls = [(np.asarray(a, float), np.asarray(b, float)) for a, b in walls]
        self._max_step = np.asarray(max_step, float)
        self.calls = 0

    @property
    def max_step(self) -> np.ndarray:
        return self._max_step

    def step(self, states: np.ndarray, targets: np.ndarray) -> np.ndarray:
        self.calls += 1
        states = np.atleast_2d(np.asarray(states, float))
        delta = np.atleast_2d(np.asarray(targets, float)) - states
        with np.errstate(divide="ignore", invalid="ignore"):
            over = np.where(self._max_step > 0, np.abs(delta) / self._max_step, np.where(delta != 0, np.inf, 0))
        delta = delta / np.maximum(1.0, over.max(axis=1, keepdims=True))
        t_stop = np.ones(len(states))
        for a, b in self.walls:
            e = b - a
            denom = _cross(delta, e)
            with np.errstate(divide="ignore", invalid="ignore"):
                t = _cross(a - states, e) / denom
                u = _cross(a - states, delta) / denom
            hit = (np.abs(denom) > 1e-15) & (t >= 0) & (t <= 1) & (u >= 0) & (u <= 1)
            t_stop = np.where(hit, np.minimum(t_stop, np.maximum(0.0, t - 1e-4)), t_stop)
        return states + t_stop[:, None] * delta

    def execute(self, start, waypoints) -> np.ndarray:
        """Closed chain of single steps through the waypoints, as the engine would do."""
        state = np.asarray(start, float)
        for w in waypoints:
            state = self.step(state[None], np.asarray(w)[None])[0]
        return state


WALL = [((0.5, -0.3), (0.5, 0.3))]
BOX_AROUND_GOAL = [
    ((0.8, -0.2), (1.2, -0.2)),
    ((1.2, -0.2), (1.2, 0.2)),
    ((1.2, 0.2), (0.8, 0.2)),
    ((0.8, 0.2), (0.8, -0.2)),
]
START, GOAL = np.array([0.0, 0.0]), np.array([1.0, 0.0])


def test_toy_world_is_a_step_model():
    assert isinstance(WallWorld(), StepModel)


def test_straight_line_equal_waypoints_ending_at_goal():
    plan = StraightLinePlanner().plan(START, GOAL, WallWorld(), np.random.default_rng(0))
    assert len(plan) == 13  # ceil(1.0 / (0.8 * 0.1))
    steps = np.diff(np.vstack([START, *plan]), axis=0)
    assert np.allclose(steps, steps[0]) and np.all(np.abs(steps) <= 0.08 + 1e-12)
    assert np.array_equal(plan[-1], GOAL)


def test_straight_line_long_displacement_gives_many_waypoints():
    goal = np.array([10.0, -4.0])
    plan = StraightLinePlanner(StraightLineParams(step_fraction=0.5)).plan(START, goal, WallWorld(), None)
    assert len(plan) == 200  # ceil(10 / 0.05): no length bound
    assert np.allclose(WallWorld().execute(START, plan), goal)


def test_straight_line_zero_displacement_is_one_waypoint():
    assert np.array_equal(StraightLinePlanner().plan(GOAL, GOAL, WallWorld(), None)[0], GOAL)


@pytest.mark.parametrize("planner", [StraightLinePlanner(), RRTPlanner()])
def test_dimension_never_moved_raises(planner):
    with pytest.raises(NoPlanError, match=r"never moved dimension\(s\) 1"):
        planner.plan(START, np.array([1.0, 1.0]), WallWorld(max_step=(0.1, 0.0)), np.random.default_rng(0))


def test_straight_line_gets_stuck_at_the_wall_where_rrt_goes_around():
    world = WallWorld(WALL)
    line = StraightLinePlanner().plan(START, GOAL, world, None)
    stuck = world.execute(START, line)
    assert abs(stuck[0] - 0.5) < 0.01 and np.linalg.norm(stuck - GOAL) > 0.4

    path = RRTPlanner().plan(START, GOAL, world, np.random.default_rng(1))
    end = world.execute(START, path)
    assert np.linalg.norm(end - GOAL) <= 0.05
    assert max(abs(w[1]) for w in path) > 0.3  # it went around the wall's end
    steps = np.diff(np.vstack([START, *path]), axis=0)
    assert np.all(np.abs(steps) <= 0.08 + 1e-9)  # every waypoint within one step


def test_rrt_escapes_a_cup_shaped_trap_with_a_larger_budget():
    cup = [((0.5, -0.4), (0.5, 0.4)), ((0.5, 0.4), (0.2, 0.4)), ((0.5, -0.4), (0.2, -0.4))]
    world = WallWorld(cup)
    path = RRTPlanner(RRTParams(iterations=1500)).plan(START, GOAL, world, np.random.default_rng(5))
    assert np.linalg.norm(world.execute(START, path) - GOAL) <= 0.05


def test_rrt_long_displacement_many_waypoints():
    world, goal = WallWorld(), np.array([3.0, 1.0])
    path = RRTPlanner().plan(START, goal, world, np.random.default_rng(2))
    assert len(path) >= 36  # at least (3.16 - 0.05) / 0.08 steps
    assert np.linalg.norm(world.execute(START, path) - goal) <= 0.05


def test_rrt_enclosed_goal_raises_with_closest_distance():
    world = WallWorld(BOX_AROUND_GOAL)
    with pytest.raises(NoPlanError, match=r"no path within 300 iterations; closest reached 0\.[12]"):
        RRTPlanner().plan(START, GOAL, world, np.random.default_rng(3))


def test_rrt_is_deterministic_given_rng():
    world = WallWorld(WALL)
    a = RRTPlanner().plan(START, GOAL, world, np.random.default_rng(7))
    b = RRTPlanner().plan(START, GOAL, world, np.random.default_rng(7))
    assert len(a) == len(b) and all(np.array_equal(x, y) for x, y in zip(a, b))


def test_rrt_batches_its_model_calls():
    world = WallWorld(BOX_AROUND_GOAL)  # a failing search spends the whole budget of 300 samples
    with pytest.raises(NoPlanError):
        RRTPlanner().plan(START, GOAL, world, np.random.default_rng(0))
    assert world.calls < 300 / 4  # random samples 8 per call; only goal extensions go one by one


def test_rrt_without_shortcut_keeps_every_node():
    world = WallWorld()
    plain = RRTPlanner(RRTParams(shortcut=False)).plan(START, GOAL, world, np.random.default_rng(4))
    short = RRTPlanner().plan(START, GOAL, world, np.random.default_rng(4))
    assert len(short) <= len(plain)
    assert np.linalg.norm(world.execute(START, short) - GOAL) <= 0.05


def test_registered_by_name_with_defaults():
    registry = load_registry(autoload=False, plugins={"planners": plugin})
    assert isinstance(registry.build("planner", "straight_line", {}), StraightLinePlanner)
    rrt = registry.build("planner", "rrt", {"iterations": 50})
    assert isinstance(rrt, RRTPlanner) and rrt.params.iterations == 50
