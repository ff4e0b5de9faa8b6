"""The room behaves physically: driving, turning, pushing, walls, spots (paper §III-B)."""

from __future__ import annotations

import math

import numpy as np
import pytest

pytest.importorskip("pymunk")

from chime_plugins_pymunk import RoomEnvironment, RoomParams


def room(**kw) -> RoomEnvironment:
    return RoomEnvironment(RoomParams(**kw))


def read(env: RoomEnvironment, obs: np.ndarray, name: str) -> np.ndarray:
    return obs[env.observation_slices()[name]]


def test_full_speed_drives_straight_ahead_by_wheel_speed_times_duration():
    heading = math.pi / 2 + 0.3
    env = room(robot_heading=heading)
    before = read(env, env.observe(), "robot")
    after = read(env, env.step("wheels", [1.0, 1.0]), "robot")
    d = after[:2] - before[:2]
    ahead = d @ np.array([math.cos(heading), math.sin(heading)])
    sideways = d @ np.array([-math.sin(heading), math.cos(heading)])
    # 25 cm/s for 1 s, less the first substep that only accelerates
    assert 24.0 < ahead <= 25.0
    assert abs(sideways) < 1e-9
    assert after[2] == pytest.approx(heading, abs=1e-12)


def test_half_speed_and_backwards_scale_linearly():
    env = room()
    y0 = read(env, env.observe(), "robot")[1]
    y1 = read(env, env.step("wheels", [0.5, 0.5]), "robot")[1]
    y2 = read(env, env.step("wheels", [-1.0, -1.0]), "robot")[1]
    assert y1 - y0 == pytest.approx(12.2, abs=0.4)
    assert y2 - y1 == pytest.approx(-24.4, abs=0.6)


def test_opposite_wheels_turn_in_place():
    env = room()
    before = read(env, env.observe(), "robot")
    after = read(env, env.step("wheels", [1.0, -1.0]), "robot")
    assert np.linalg.norm(after[:2] - before[:2]) < 0.5
    turned = env.observable_spaces[0].delta(after, before)[2]
    # right wheel backwards: clockwise, about 2 * 25 / 20 = 2.5 rad in 1 s
    assert -2.6 < turned < -2.3
    back = read(env, env.step("wheels", [-1.0, 1.0]), "robot")
    assert env.observable_spaces[0].delta(back, after)[2] == pytest.approx(-turned, abs=0.05)


def test_heading_stays_in_half_open_interval_and_is_periodic():
    env = room()
    space = env.observable_spaces[0]
    assert space.periodic == (False, False, True)
    for _ in range(12):
        h = read(env, env.step("wheels", [-1.0, 1.0]), "robot")[2]
        assert -math.pi <= h < math.pi


def test_robot_pushes_an_object_it_drives_into():
    env = room(robot_position=(60.0, 120.0), robot_heading=0.0, object_positions=[(100.0, 120.0), (150.0, 200.0)])
    obs0 = env.observe()
    obs = obs0
    for _ in range(3):
        obs = env.step("wheels", [1.0, 1.0])
    moved = read(env, obs, "object1") - read(env, obs0, "object1")
    assert moved[0] > 30.0  # pushed along +x
    assert abs(moved[1]) < 2.0
    assert np.array_equal(read(env, obs, "object2"), read(env, obs0, "object2"))  # untouched
    robot_x = read(env, obs, "robot")[0]
    assert read(env, obs, "object1")[0] - robot_x == pytest.approx(18.0, abs=1.0)  # in contact, behind it
    assert read(env, obs, "object1_offset")[0] == pytest.approx(read(env, obs, "object1")[0] - robot_x)


def test_objects_do_not_move_unless_pushed():
    env = room(robot_position=(120.0, 180.0))
    obs0 = env.observe()
    obs = obs0
    for cmd in ([1.0, 1.0], [0.3, -0.2], [-1.0, -1.0], [0.0, 1.0]):
        obs = env.step("wheels", cmd)
    assert np.array_equal(obs[3:7], obs0[3:7])  # world frame: Δobject = 0 without contact
    assert not np.array_equal(obs[12:16], obs0[12:16])  # while the robot-relative offsets did change


def test_a_wall_stops_the_robot_and_it_never_passes_through():
    env = room(robot_position=(120.0, 95.0), robot_heading=0.0)
    xs = [read(env, env.step("wheels", [1.0, 1.0]), "robot")[0] for _ in range(10)]
    limit = env.params.width - env.params.robot_radius
    assert max(xs) <= limit + 0.2
    assert xs[-1] == pytest.approx(limit, abs=0.3)
    assert xs[-1] - xs[-2] < 0.05  # pressed against the wall, no longer moving


def test_an_obstacle_stops_the_robot():
    env = room(robot_position=(130.0, 70.0), robot_heading=math.pi)
    xs = [read(env, env.step("wheels", [1.0, 1.0]), "robot")[0] for _ in range(5)]
    stop = 70.0 + env.params.obstacle_radius + env.params.robot_radius
    assert min(xs) >= stop - 0.2
    assert xs[-1] == pytest.approx(stop, abs=0.5)


def test_an_object_cannot_be_pushed_through_a_wall():
    env = room(robot_position=(170.0, 120.0), robot_heading=0.0, object_positions=[(90.0, 120.0), (200.0, 120.0)])
    for _ in range(6):
        obs = env.step("wheels", [1.0, 1.0])
    assert read(env, obs, "object2")[0] <= env.params.width - env.params.object_radius + 0.2
    assert read(env, obs, "robot")[0] <= env.params.width - 2 * env.params.object_radius - env.params.robot_radius + 0.3


def test_pushing_an_object_onto_a_spot_raises_r_spots():
    env = room(
        robot_position=(60.0, 120.0),
        robot_heading=0.0,
        object_positions=[(100.0, 120.0), (200.0, 200.0)],
        spot_positions=[(160.0, 120.0), (40.0, 40.0)],
    )
    rewards, dist = [], []
    obs = env.observe()
    rewards.append(read(env, obs, "r_spots")[0])
    for _ in range(3):
        obs = env.step("wheels", [1.0, 1.0])
        rewards.append(read(env, obs, "r_spots")[0])
        dist.append(np.linalg.norm(read(env, obs, "object1") - [160.0, 120.0]))
    assert rewards[0] == 0.0
    assert rewards[-1] == 0.5  # one of the two objects is on a spot
    # geometric definition: on the spot exactly when the centre is within the spot radius
    assert [r == 0.5 for r in rewards[1:]] == [d < env.params.spot_radius for d in dist]
    assert np.array_equal(read(env, obs, "spot"), [160.0, 120.0])  # nearest spot to the robot


def test_both_objects_on_spots_give_one():
    env = room(spot_positions=[(90.0, 120.0), (150.0, 120.0)])
    assert read(env, env.observe(), "r_spots")[0] == 1.0


def test_nearest_obstacle_and_spot_follow_the_robot():
    env = room()
    obs = env.observe()
    # equidistant start resolves to the first; drive towards (170, 170)
    env2 = room(robot_position=(150.0, 150.0))
    obs = env2.observe()
    assert np.array_equal(read(env2, obs, "obstacle"), [170.0, 170.0])
    assert np.allclose(read(env2, obs, "obstacle_offset"), [20.0, 20.0])
    env3 = room(robot_position=(60.0, 100.0))
    obs = env3.observe()
    assert np.array_equal(read(env3, obs, "obstacle"), [70.0, 70.0])
    assert np.array_equal(read(env3, obs, "spot"), [60.0, 180.0])
    assert env.observe().shape == (18,)


def test_distractor_primitives_change_nothing_real():
    env = room(distractor_primitives=3)
    names = [s.name for s in env.primitive_spaces]
    assert names == ["wheels", "distractor_0", "distractor_1", "distractor_2"]
    obs0 = env.observe()
    rng = np.random.default_rng(3)
    for _ in range(20):
        obs = env.step(f"distractor_{rng.integers(3)}", rng.uniform(-1, 1, 1))
        assert np.array_equal(obs, obs0)
    assert env.steps_since_reset == 20


def test_noise_observables_vary_and_constant_ones_do_not():
    env = room(noise_observables=4, constant_observables=3)
    spaces = env.observable_spaces[-7:]
    assert [s.name for s in spaces] == [f"noise_{i}" for i in range(4)] + [f"constant_{i}" for i in range(3)]
    assert not any(s.is_constant for s in spaces[:4]) and all(s.is_constant for s in spaces[4:])
    rows = np.array([env.step("wheels", [0.0, 0.0]) for _ in range(30)])
    noise, const = rows[:, 18:22], rows[:, 22:]
    assert np.all((noise >= 0) & (noise < 1))
    assert np.all(np.abs(np.diff(noise, axis=0)) > 0)  # fresh every step
    assert noise.std(axis=0).min() > 0.15  # uniform on [0, 1]: sd ≈ 0.29
    assert np.all(const == const[0]) and np.allclose(const[0], [s.low[0] for s in spaces[4:]])
    assert np.array_equal(env.observe(), env.observe())  # observing does not draw


def test_observations_stay_inside_their_honest_bounds():
    env = room(noise_observables=2, constant_observables=2, random_placement=True, reset_every=7)
    env.reset(11)
    rng = np.random.default_rng(0)
    for _ in range(150):
        obs = env.step("wheels", rng.uniform(-1, 1, 2))
        i = 0
        for s in env.observable_spaces:
            assert s.contains(obs[i : i + s.dim], atol=0.25), (s.name, obs[i : i + s.dim])
            i += s.dim


def test_a_scripted_pusher_gets_both_objects_onto_the_spots():
    # the default geometry is usable: behind every object there is room for the robot, every spot is reachable
    from chime_plugins_pymunk.scripted import push_commands

    env = room()
    used = 0
    for obj, spot in ((0, (60.0, 180.0)), (1, (180.0, 60.0))):
        used += sum(1 for _ in push_commands(env, obj, spot, max_steps=40))
        assert np.linalg.norm(env.observe()[3 + 2 * obj : 5 + 2 * obj] - spot) < 5.0
    assert env.observe()[11] == 1.0
    assert used < 40


def test_the_scripted_pusher_goes_round_an_object_it_stands_in_front_of():
    # Pushing object 1 south-east, the robot starts east of it, on the side the object must go: it used to
    # shuttle between a point beside the object and a step forward for ever (0 of the push in 60 primitives).
    from chime_plugins_pymunk.scripted import push_commands

    env = room(reset_every=0)
    goal = np.array([102.0, 90.2])
    used = sum(1 for _ in push_commands(env, 0, tuple(goal), max_steps=20))
    assert np.linalg.norm(env.observe()[3:5] - goal) < 5.0
    assert used < 20
