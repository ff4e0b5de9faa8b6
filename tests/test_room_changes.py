"""What the room does by itself: periodic resets, scheduled world changes, random placements."""

from __future__ import annotations

import math

import numpy as np
import pytest

pytest.importorskip("pymunk")

from chime_plugins_pymunk import RoomEnvironment, RoomParams, WorldChange

# Facing object1 (90, 120) from the right: [1, 1] pushes it to the left.
PUSHER = dict(robot_position=(120.0, 120.0), robot_heading=math.pi)


def room(**kw) -> RoomEnvironment:
    return RoomEnvironment(RoomParams(**kw))


def test_periodic_reset_restores_placements_after_the_returned_observation():
    env = room(reset_every=3, **PUSHER)
    start = env.observe()
    obs = [env.step("wheels", [1.0, 1.0]) for _ in range(3)]
    assert obs[2][3] < start[3] - 20  # the third step's observation still shows the push
    assert np.array_equal(env.observe(), start)  # ...and the reset happened right after it
    again = [env.step("wheels", [1.0, 1.0]) for _ in range(3)]
    # same placement, same physics -- up to rounding: the solver's contact cache and spatial
    # index remember the past (a fresh room from reset(seed) is bit-identical, see test_room_determinism)
    assert np.allclose(np.array(again), np.array(obs), rtol=0, atol=1e-8)
    assert np.array_equal(env.observe(), start)


def test_no_reset_by_default():
    env = room(**PUSHER)
    start = env.observe()
    for _ in range(12):
        env.step("wheels", [0.0, 0.0])
    env.step("wheels", [1.0, 1.0])
    assert not np.array_equal(env.observe()[:2], start[:2])


def test_random_placement_is_seeded_non_overlapping_and_redrawn_at_each_reset():
    p = RoomParams(random_placement=True, reset_every=1)
    env = RoomEnvironment(p)
    a = env.reset(5)
    b = RoomEnvironment(p).reset(5)
    c = env.reset(6)
    assert np.array_equal(a, b) and not np.array_equal(a, c)
    seen = set()
    for _ in range(40):
        env.step("wheels", [0.0, 0.0])
        o = env.observe()
        robot, o1, o2 = o[0:2], o[3:5], o[5:7]
        seen.add(tuple(np.round(robot, 6)))
        assert np.linalg.norm(robot - o1) >= p.robot_radius + p.object_radius
        assert np.linalg.norm(robot - o2) >= p.robot_radius + p.object_radius
        assert np.linalg.norm(o1 - o2) >= 2 * p.object_radius
        for c in p.obstacle_positions:
            for pos, r in ((robot, p.robot_radius), (o1, p.object_radius), (o2, p.object_radius)):
                assert np.linalg.norm(pos - c) >= r + p.obstacle_radius
        for pos in (o1, o2):  # room behind every object for the robot to push it from any side
            assert min(pos[0], pos[1], p.width - pos[0], p.height - pos[1]) >= p.object_radius + 2 * p.robot_radius
    assert len(seen) == 40


def test_removed_object_freezes_leaves_the_space_and_stops_counting():
    changes = [WorldChange(at=2, action="remove", target="object1"), WorldChange(at=5, action="add", target="object1")]
    # object2 sits on a spot; object1 does not
    env = room(changes=changes, spot_positions=[(150.0, 120.0)], **PUSHER)
    sl = env.observation_slices()
    assert env.observe()[sl["r_spots"]][0] == 0.5
    env.step("wheels", [0.0, 0.0])
    obs2 = env.step("wheels", [0.0, 0.0])  # step 2: removal happens after this observation
    assert env.world.objects[0].present is False
    assert env.world.objects[0].body.space is None
    frozen = env.observe()
    assert np.array_equal(frozen[sl["object1"]], obs2[sl["object1"]])
    assert frozen[sl["r_spots"]][0] == 1.0  # only the present object counts, and it is on the spot
    obs3 = env.step("wheels", [1.0, 1.0])  # drive through where object1 was: nothing to push
    assert obs3[sl["robot"]][0] < 100.0
    assert np.array_equal(obs3[sl["object1"]], frozen[sl["object1"]])
    assert np.array_equal(obs3[sl["object1_offset"]], frozen[sl["object1_offset"]])  # frozen too
    env.step("wheels", [-1.0, -1.0])
    env.step("wheels", [-1.0, -1.0])  # step 5: object1 comes back at its initial place (now free)
    assert env.world.objects[0].present
    assert np.array_equal(env.observe()[sl["object1"]], [90.0, 120.0])
    assert env.observe()[sl["r_spots"]][0] == 0.5


def test_readded_object_avoids_the_robot_standing_on_its_home():
    changes = [WorldChange(at=1, action="remove", target="object1"), WorldChange(at=3, action="add", target="object1")]
    env = room(changes=changes, **PUSHER)
    env.step("wheels", [0.0, 0.0])
    env.step("wheels", [1.0, 1.0])
    env.step("wheels", [0.3, 0.3])  # the robot now stands about where object1 lived
    o = env.observe()
    assert np.linalg.norm(o[3:5] - o[0:2]) >= env.params.robot_radius + env.params.object_radius
    assert not np.array_equal(o[3:5], [90.0, 120.0])


def test_removing_all_objects_gives_zero_reward():
    changes = [WorldChange(at=1, action="remove", target="object1"),
               WorldChange(at=1, action="remove", target="object2")]
    env = room(changes=changes, spot_positions=[(90.0, 120.0), (150.0, 120.0)])
    assert env.observe()[11] == 1.0
    env.step("wheels", [0.0, 0.0])
    assert env.observe()[11] == 0.0


def test_removed_spot_stops_counting_and_nearest_spot_skips_it():
    changes = [WorldChange(at=1, action="remove", target="spot1"), WorldChange(at=2, action="remove", target="spot2"),
               WorldChange(at=3, action="add", target="spot1")]
    env = room(changes=changes, spot_positions=[(90.0, 120.0), (200.0, 200.0)])
    sl = env.observation_slices()
    o = env.observe()
    assert o[sl["r_spots"]][0] == 0.5 and np.array_equal(o[sl["spot"]], [90.0, 120.0])
    env.step("wheels", [0.0, 0.0])
    o = env.observe()
    assert o[sl["r_spots"]][0] == 0.0 and np.array_equal(o[sl["spot"]], [200.0, 200.0])
    env.step("wheels", [0.0, 0.0])
    o = env.observe()  # no spot left: the spot observable freezes at its last value
    assert o[sl["r_spots"]][0] == 0.0 and np.array_equal(o[sl["spot"]], [200.0, 200.0])
    env.step("wheels", [0.0, 0.0])
    o = env.observe()
    assert o[sl["r_spots"]][0] == 0.5 and np.array_equal(o[sl["spot"]], [90.0, 120.0])


def test_reset_replays_the_schedule_from_the_start():
    env = room(changes=[WorldChange(at=1, action="remove", target="object2")])
    env.step("wheels", [0.0, 0.0])
    assert not env.world.objects[1].present
    env.reset(0)
    assert env.world.objects[1].present
    env.step("wheels", [0.0, 0.0])
    assert not env.world.objects[1].present


def test_periodic_reset_leaves_removed_objects_frozen():
    env = room(reset_every=2, changes=[WorldChange(at=1, action="remove", target="object1")], **PUSHER)
    env.step("wheels", [0.0, 0.0])
    before = env.observe()[3:5]
    env.step("wheels", [1.0, 1.0])
    assert not env.world.objects[0].present
    assert np.array_equal(env.observe()[3:5], before)
