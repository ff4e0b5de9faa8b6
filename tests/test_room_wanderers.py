"""Wandering discs: they move every step, by themselves, and nothing the robot does changes them."""

from __future__ import annotations

import math
import pickle

import numpy as np
import pytest
from pydantic import ValidationError

pytest.importorskip("pymunk")

from chime_core.testing import check_environment
from chime_plugins_pymunk import PAPER_PRESET, RoomEnvironment, RoomParams

STEPS = 60


def _wandering(**extra) -> RoomEnvironment:
    return RoomEnvironment(RoomParams(preset="paper_wandering", **extra))


def _track(env: RoomEnvironment, rows: list[np.ndarray], name: str = "wanderer_0") -> np.ndarray:
    sl = env.observation_slices()[name]
    return np.array([row[sl] for row in rows])


def _run(env: RoomEnvironment, commands: list[tuple[str, np.ndarray]], seed: int = 5) -> list[np.ndarray]:
    rows = [env.reset(seed)]
    rows += [env.step(name, value) for name, value in commands]
    return rows


def _random_wheels(seed: int, n: int = STEPS) -> list[tuple[str, np.ndarray]]:
    rng = np.random.default_rng(seed)
    return [("wheels", rng.uniform(-1.0, 1.0, 2)) for _ in range(n)]


def test_the_preset_is_the_paper_plus_one_wandering_disc_observed_last():
    p = RoomParams(preset="paper_wandering")
    paper = RoomParams(preset="paper")
    assert p.wanderers == 1 and paper.wanderers == 0 and RoomParams().wanderers == 0
    assert all(getattr(p, k) == getattr(paper, k) for k in PAPER_PRESET)
    assert RoomParams(preset="paper_wandering", wanderers=0).wanderers == 0  # explicit values win
    env = RoomEnvironment(p)
    spaces = env.observable_spaces
    assert spaces[-1].name == "wanderer_0" and spaces[-1].dim == 2
    assert spaces[-1].low == (0.0, 0.0) and spaces[-1].high == (240.0, 240.0)
    assert [s.name for s in spaces[:-1]] == [s.name for s in RoomEnvironment(paper).observable_spaces]
    assert env.observe().shape == (18 + 94 + 2,)
    assert RoomParams.model_validate(p.model_dump()) == p


def test_it_is_a_distractor_of_the_ground_truth():
    truth = _wandering(wanderers=2).ground_truth()
    assert {"wanderer_0", "wanderer_1"} <= truth.distractors
    assert all("wanderer_0" not in (e.outcome, *e.policies, *e.contexts) for e in truth.edges)


def test_it_moves_every_step_by_its_step_and_stays_in_the_room():
    env = _wandering(wanderer_step=9.0)
    track = _track(env, _run(env, _random_wheels(0, 400)))
    moves = np.linalg.norm(np.diff(track, axis=0), axis=1)
    assert np.all(moves > 0.0)
    assert np.all(moves <= 9.0 + 1e-9)
    assert np.mean(np.isclose(moves, 9.0)) > 0.8  # shorter only when it bounced off a wall
    r = env.params.wanderer_radius
    assert np.all(track >= r - 1e-9) and np.all(track <= 240.0 - r + 1e-9)
    # a persistent walk: its last position predicts the next one far better than the room's spread
    assert np.max(moves) < 0.1 * np.std(track, axis=0).sum()


def test_its_walk_is_the_same_whatever_the_robot_does():
    """Same seed, different commands (wheels, distractors, a world change that may draw from the
    room's generator): the same trajectory of the disc, bit for bit."""
    change = [{"at": 7, "action": "remove", "target": "object1"}, {"at": 23, "action": "add", "target": "object1"}]
    a, b = _wandering(changes=change), _wandering(changes=change)
    still = [("distractor_3", np.array([0.4]))] * STEPS
    for commands in (_random_wheels(1), _random_wheels(2), still):
        rows_a = _run(a, _random_wheels(0))
        rows_b = _run(b, commands)
        assert np.array_equal(_track(a, rows_a), _track(b, rows_b))
    assert not np.array_equal(_track(a, _run(a, still, seed=5)), _track(a, _run(a, still, seed=6)))


def test_it_touches_nothing():
    """The robot, the objects and every other observable behave exactly as in the room without the disc,
    even with the disc put right on the robot and on an object's path."""
    with_disc, without = _wandering(wanderer_step=3.0), RoomEnvironment(RoomParams(preset="paper"))
    commands = [("wheels", np.array([1.0, 1.0]))] * 4 + [("wheels", np.array([1.0, -1.0]))] * 2
    commands += _random_wheels(3, 300)
    with_disc.reset(4)
    without.reset(4)
    world = with_disc.world
    rows_a, rows_b, contacts = [], [], []
    for k, (name, value) in enumerate(commands):
        if k % 5 == 0:  # put it where it is in the way: on the robot, then on object 2
            target = world.robot_pose()[:2] if k % 10 == 0 else world.object_position(1)
            world.place_wanderer(0, target)
        rows_a.append(with_disc.step(name, value))
        rows_b.append(without.step(name, value))
        world.wanderers[0].each_arbiter(contacts.append)
    assert contacts == []
    assert np.array_equal(np.array(rows_a)[:, :-2], np.array(rows_b))
    shape = next(iter(world.wanderers[0].shapes))
    assert shape.sensor and shape.filter.mask == 0


def test_snapshots_carry_its_position_its_direction_and_its_generator():
    env = _wandering()
    env.reset(9)
    for name, value in _random_wheels(4, 13):
        env.step(name, value)
    snap = env.get_state()
    commands = _random_wheels(5, 25)
    first = _track(env, [env.step(n, v) for n, v in commands])
    for restored in (env, pickle.loads(pickle.dumps(env))):
        restored.set_state(pickle.loads(pickle.dumps(snap)))
        assert np.array_equal(_track(restored, [restored.step(n, v) for n, v in commands]), first)
    env.set_state(snap)  # other commands after the restore: still the same walk
    assert np.array_equal(_track(env, [env.step("distractor_0", np.array([0.0])) for _ in commands]), first)


def test_the_room_with_wandering_discs_passes_the_conformance_kit():
    # without periodic resets: the kit compares step()'s observation with the next observe()
    check_environment(lambda: _wandering(wanderers=2, reset_every=0), n_steps=25)


def test_periodic_resets_leave_it_where_it_is():
    env = _wandering(wanderer_turn=0.0, wanderer_step=1.0)
    rows = _run(env, [("distractor_0", np.array([0.0]))] * 25)
    moves = np.linalg.norm(np.diff(_track(env, rows), axis=0), axis=1)
    assert np.allclose(moves, 1.0)  # no jump at steps 10 and 20


def test_it_is_drawn():
    from matplotlib.figure import Figure

    from chime_plugins_pymunk.render import draw_room

    env = _wandering()
    rows = _run(env, _random_wheels(6, 5))
    ax = Figure().add_subplot(1, 1, 1)
    draw_room(ax, env, trajectory=np.array(rows))
    centre = env.world.wanderer_position(0)
    discs = [patch for patch in ax.patches if getattr(patch, "radius", None) == env.params.wanderer_radius
             and math.dist(patch.center, centre) < 1e-9]
    assert len(discs) == 1
    assert len(ax.lines) >= 4  # robot, two objects, the disc's track


def test_a_disc_that_does_not_fit_is_refused():
    with pytest.raises(ValidationError, match="wanderer_radius"):
        RoomParams(wanderers=1, wanderer_radius=130.0)
    RoomParams(wanderers=0, wanderer_radius=130.0)  # no disc, nothing to fit
