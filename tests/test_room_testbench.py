"""The room's test goals: meaningful, reachable, seeded (what the engine's testbench asks for)."""

import math

import numpy as np

from chime_plugins_pymunk.environment import RoomEnvironment
from chime_plugins_pymunk.params import RoomParams


def _room(**kw):
    env = RoomEnvironment(RoomParams(preset="paper", **kw))
    env.reset(4)
    return env


def test_object_goals_are_pushes_of_20_to_50_cm_to_free_floor():
    env = _room(random_placement=True)
    p, world = env.params, env.world
    rng = np.random.default_rng(0)
    for outcome, index in (("object1", 0), ("object2", 1)):
        start = np.array(world.object_position(index))
        for _ in range(50):
            goal = env.test_goal(outcome, rng)
            assert 20.0 <= np.linalg.norm(goal - start) <= 50.0
            assert all(math.dist(goal, o) > p.obstacle_radius + p.object_radius for o in p.obstacle_positions)
            assert math.dist(goal, world.robot_pose()[:2]) > p.robot_radius + p.object_radius
            assert p.object_radius <= goal[0] <= p.width - p.object_radius
            assert p.object_radius <= goal[1] <= p.height - p.object_radius


def test_robot_reward_and_other_goals():
    env = _room()
    rng = np.random.default_rng(1)
    pose = env.test_goal("robot", rng)
    assert pose.shape == (3,) and -math.pi <= pose[2] <= math.pi
    assert 20.0 <= math.dist(pose[:2], env.world.robot_pose()[:2]) <= 50.0
    now = float(env.observe()[env.observation_slices()["r_spots"]][0])
    reward = env.test_goal("r_spots", rng)
    assert abs(abs(reward[0] - now) - 0.5) < 1e-9 and 0.0 <= reward[0] <= 1.0  # one object more (or fewer)
    assert env.test_goal("noise_3", rng) is None  # the engine then draws a generic change


def test_goals_are_seeded():
    a = [_room().test_goal("object1", np.random.default_rng(9)) for _ in range(2)]
    np.testing.assert_array_equal(a[0], a[1])
