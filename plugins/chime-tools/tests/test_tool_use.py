"""Tests of the tool-use world: the conformance kit first, then the physics it cannot know."""

import math
from pathlib import Path

import numpy as np
import pytest
from chime_tools import ToolUseEnvironment, ToolUseParams
from chime_tools.goals import STICK_MOVE, TOY_MOVE, reachable
from chime_tools.kinematics import JOINT_HIGH, JOINT_LOW, hand_pose
from pydantic import ValidationError

from chime_core.interfaces import BenchmarkEnvironment, DrawableEnvironment, GroundTruth, ground_truth_of
from chime_core.testing import check_component, check_environment, parametrize_components

SPEC = Path(__file__).resolve().parents[3] / "specs" / "worlds" / "tool-use.yaml"

# 1. The contract, from CHIME's conformance kit ---------------------------------------


# The kit asks every step() to return what observe() shows next, which a periodic reset (made at the end of
# a step, after its observation, as the Environment contract wants) breaks on purpose: the kit runs
# within one reset period, or on a world without resets; the resets are tested below.
WITHIN_A_PERIOD = ToolUseParams().reset_every - 1


@pytest.mark.parametrize(("params", "n_steps"), [
    (ToolUseParams(), WITHIN_A_PERIOD),
    (ToolUseParams(reset_every=0), 200),
    (ToolUseParams(reset_every=0, distractor_primitives=0, noise_observables=0, constant_observables=0, cats=0),
     200),
    (ToolUseParams(reset_every=0, cats=5, cat_step=0.5), 200),
])
def test_the_world_passes_the_environment_checks(params, n_steps):
    check_environment(lambda: ToolUseEnvironment(params), n_steps=n_steps)


@pytest.mark.parametrize("component", parametrize_components(distribution="chime-tools"))
def test_registered_components_pass_the_kit(component):
    """What CHIME sees once the distribution is installed: entry point, registration, defaults."""
    check_component(component, n_steps=WITHIN_A_PERIOD)


# 2. The physics ------------------------------------------------------------------------


def angles_to(target, *, of="hand", env=None):
    """Joint angles (inside the limits) whose hand, or held stick's end, comes nearest ``target``."""
    env = env or ToolUseEnvironment()
    axes = [np.linspace(lo, hi, 61) for lo, hi in zip(JOINT_LOW, JOINT_HIGH, strict=True)]
    grid = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
    absolute = np.cumsum(grid, axis=1)
    points = np.stack([np.cos(absolute) @ env.lengths, np.sin(absolute) @ env.lengths], axis=1)
    if of == "stick":
        points = points + env.params.stick_length * np.stack([np.cos(absolute[:, -1]), np.sin(absolute[:, -1])], 1)
    return grid[np.argmin(np.linalg.norm(points - np.asarray(target), axis=1))]


def command(angles, closed):
    return np.r_[angles, 1.0 if closed else 0.0]


def quiet_world(**changes):
    """The benchmark world without its periodic reset (tests that script many steps)."""
    return ToolUseEnvironment(ToolUseParams(reset_every=0, **changes))


def test_the_observation_is_hand_stick_toy_then_the_distractors():
    env = ToolUseEnvironment()
    names = [s.name for s in env.observable_spaces]
    assert names[:3] == ["hand", "stick", "toy"]
    assert names[3:] == ["cat_0", "cat_1", *(f"noise_{i}" for i in range(4)), *(f"constant_{i}" for i in range(4))]
    assert [s.name for s in env.primitive_spaces] == ["arm", "distractor_0", "distractor_1"]
    obs = env.reset(0)
    slices = env.observation_slices()
    np.testing.assert_allclose(obs[slices["hand"]], [1.0, 0.0, 0.0, 0.0])  # straight along +x, gripper open
    p = env.params
    end = np.array(p.stick_handle) + p.stick_length * np.array([math.cos(p.stick_angle), math.sin(p.stick_angle)])
    np.testing.assert_allclose(obs[slices["stick"]], [*end, p.stick_angle])
    np.testing.assert_allclose(obs[slices["toy"]], p.toy_position)


def test_a_closing_gripper_grasps_only_within_the_grasp_radius_of_the_handle():
    env = quiet_world()
    start = env.reset(0)
    stick = env.observation_slices()["stick"]
    handle = np.array(env.params.stick_handle)
    at_handle = angles_to(handle)
    # At the handle with the gripper open: nothing.
    assert np.array_equal(env.step("arm", command(at_handle, closed=False))[stick], start[stick])
    assert not env.state.held
    # Closed, but beyond the grasp radius: nothing.
    away = angles_to(handle + np.array([env.params.grasp_radius + 0.05, 0.0]))
    assert np.array_equal(env.step("arm", command(away, closed=True))[stick], start[stick])
    assert env.params.grasp_radius < math.dist(env.hand()[:2], handle) < env.params.grasp_radius + 0.1
    assert not env.state.held
    # Closed at the handle: grasped; the handle comes to the hand and the stick points along the last link.
    after = env.step("arm", command(at_handle, closed=True))
    assert env.state.held
    x, y, direction = env.hand()
    np.testing.assert_allclose(env.state.handle, [x, y])
    np.testing.assert_allclose(after[stick], [x + 0.5 * math.cos(direction), y + 0.5 * math.sin(direction), direction])


def test_a_held_stick_follows_the_hand_and_stays_where_it_is_released():
    env = quiet_world()
    env.reset(0)
    stick = env.observation_slices()["stick"]
    env.step("arm", command(angles_to(env.params.stick_handle), closed=True))
    elsewhere = angles_to((0.5, 0.5))
    held = env.step("arm", command(elsewhere, closed=True))
    x, y, direction = env.hand()
    np.testing.assert_allclose(held[stick][:2], [x + 0.5 * math.cos(direction), y + 0.5 * math.sin(direction)])
    # Opening releases before the arm moves: the stick stays where it was, and then for good.
    released = env.step("arm", command(angles_to((-0.5, 0.2)), closed=False))
    np.testing.assert_array_equal(released[stick], held[stick])
    assert not env.state.held
    for target in ((0.8, 0.1), (0.0, 0.9)):
        assert np.array_equal(env.step("arm", command(angles_to(target), closed=True))[stick], held[stick])


def test_the_hand_alone_never_moves_the_toy():
    env = quiet_world()
    env.reset(0)
    # The toy lies beyond the reach of every hand the joints allow.
    axes = [np.linspace(lo, hi, 41) for lo, hi in zip(JOINT_LOW, JOINT_HIGH, strict=True)]
    hands = np.array([hand_pose(np.array(q), env.lengths)[:2] for q in np.stack(np.meshgrid(*axes), -1).reshape(-1, 3)])
    assert np.min(np.linalg.norm(hands - np.array(env.params.toy_position), axis=1)) > 0.15
    # Random commands that never grasp (the gripper always open) leave the toy where it is.
    rng = np.random.default_rng(1)
    toy = env.observation_slices()["toy"]
    for _ in range(1000):
        value = env.primitive_spaces[0].sample(rng)
        value[3] = 0.0
        assert np.array_equal(env.step("arm", value)[toy], env.params.toy_position)


def test_the_stick_end_catches_the_toy_carries_it_and_leaves_it_after_a_long_jump():
    env = quiet_world()
    env.reset(0)
    slices = env.observation_slices()
    env.step("arm", command(angles_to(env.params.stick_handle), closed=True))
    reach = env.step("arm", command(angles_to(env.params.toy_position, of="stick"), closed=True))
    np.testing.assert_allclose(reach[slices["toy"]], reach[slices["stick"]][:2])  # caught: at the end
    nudge = env.step("arm", command(angles_to((0.15, 1.2), of="stick"), closed=True))
    np.testing.assert_allclose(nudge[slices["toy"]], nudge[slices["stick"]][:2])  # carried along
    assert math.dist(nudge[slices["toy"]], reach[slices["toy"]]) > 0.1
    jump = env.step("arm", command(angles_to((-0.9, 0.6), of="stick"), closed=True))
    np.testing.assert_array_equal(jump[slices["toy"]], nudge[slices["toy"]])  # too far in one step: left behind


def test_the_cats_and_the_noise_never_depend_on_what_the_arm_does():
    worlds = [ToolUseEnvironment(), ToolUseEnvironment()]
    for world in worlds:
        world.reset(7)
    rng = np.random.default_rng(0)
    arm = worlds[0].primitive_spaces[0]
    slices = worlds[0].observation_slices()
    columns = np.arange(sum(s.dim for s in worlds[0].observable_spaces))
    names = ("cat_0", "cat_1", *(f"noise_{i}" for i in range(4)))
    wandering = np.concatenate([columns[slices[name]] for name in names])
    for _ in range(300):
        busy = worlds[0].step("arm", arm.sample(rng))
        idle = worlds[1].step("distractor_0", np.zeros(1))
        np.testing.assert_array_equal(busy[wandering], idle[wandering])
    # They do move on their own, and stay on the table.
    track = np.array([worlds[1].step("distractor_1", np.zeros(1))[slices["cat_0"]] for _ in range(200)])
    assert np.all(np.abs(np.diff(track, axis=0)) > 0.0)
    assert np.all(np.abs(track) <= worlds[1].table)


def test_useless_primitives_change_nothing_but_the_wanderers():
    env = ToolUseEnvironment()
    before = env.reset(0)
    after = env.step("distractor_1", np.array([0.7]))
    slices = env.observation_slices()
    for name in ("hand", "stick", "toy"):
        np.testing.assert_array_equal(after[slices[name]], before[slices[name]])
    for i in range(4):
        assert after[slices[f"constant_{i}"]][0] == pytest.approx((i + 1) / 5)


def test_the_periodic_reset_puts_stick_and_toy_back_after_the_steps_observation():
    env = ToolUseEnvironment(ToolUseParams(reset_every=3))
    start = env.reset(0)
    slices = env.observation_slices()
    env.step("arm", command(angles_to(env.params.stick_handle), closed=True))
    env.step("arm", command(angles_to(env.params.toy_position, of="stick"), closed=True))
    third = env.step("arm", command(angles_to((0.2, 1.2), of="stick"), closed=True))
    assert not np.array_equal(third[slices["toy"]], start[slices["toy"]])  # the step shows the carried toy
    now = env.observe()  # the reset happened at the end of the step
    for name in ("stick", "toy"):
        np.testing.assert_array_equal(now[slices[name]], start[slices[name]])
    np.testing.assert_array_equal(now[slices["hand"]], third[slices["hand"]])  # the arm stays, gripper closed
    assert not env.state.held
    # Released: the closed gripper away from the handle does not drag the stick back.
    after = env.step("arm", command(angles_to((0.6, 0.6)), closed=True))
    np.testing.assert_array_equal(after[slices["stick"]], start[slices["stick"]])


def test_a_snapshot_restores_the_stick_in_the_hand_and_the_generator():
    env = quiet_world()
    env.reset(3)
    env.step("arm", command(angles_to(env.params.stick_handle), closed=True))
    snapshot = env.get_state()
    rng = np.random.default_rng(2)
    values = [env.primitive_spaces[0].sample(rng) for _ in range(10)]
    first = [env.step("arm", v) for v in values]
    other = quiet_world()
    other.set_state(snapshot)
    assert other.state.held
    np.testing.assert_array_equal(np.array([other.step("arm", v) for v in values]), np.array(first))
    with pytest.raises(ValueError, match="other distractors"):
        ToolUseEnvironment(ToolUseParams(cats=1)).set_state(snapshot)


def test_the_same_seed_gives_the_same_world_and_another_seed_other_wanderers():
    def trace(seed):
        env = ToolUseEnvironment()
        rows = [env.reset(seed)]
        rng = np.random.default_rng(0)
        for _ in range(100):
            space = env.primitive_spaces[int(rng.integers(3))]
            rows.append(env.step(space.name, space.sample(rng)))
        return np.array(rows)

    np.testing.assert_array_equal(trace(4), trace(4))
    a, b = trace(4), trace(5)
    slices = ToolUseEnvironment().observation_slices()
    assert not np.array_equal(a[:, slices["cat_0"]], b[:, slices["cat_0"]])
    np.testing.assert_array_equal(a[:, slices["hand"]], b[:, slices["hand"]])  # the arm obeys commands only


def test_observations_stay_inside_the_declared_bounds_under_long_babbling():
    env = ToolUseEnvironment(ToolUseParams(cat_step=0.3))
    rows = [env.reset(0)]
    rng = np.random.default_rng(9)
    for _ in range(3000):
        space = env.primitive_spaces[int(rng.integers(3))]
        rows.append(env.step(space.name, space.sample(rng)))
    rows = np.array(rows)
    lows = np.concatenate([s.lows for s in env.observable_spaces])
    highs = np.concatenate([s.highs for s in env.observable_spaces])
    assert np.all(rows >= lows) and np.all(rows <= highs)


# 3. Ground truth, test goals, pictures --------------------------------------------------


def test_the_ground_truth_is_the_tool_chain_and_names_every_distractor():
    env = ToolUseEnvironment(ToolUseParams(distractor_primitives=3, noise_observables=2, constant_observables=1,
                                           cats=2))
    assert isinstance(env, BenchmarkEnvironment) and isinstance(env, DrawableEnvironment)
    truth = ground_truth_of(env)
    assert isinstance(truth, GroundTruth)
    assert [(e.outcome, e.policies) for e in truth.edges] == [("hand", ("arm",)), ("stick", ("hand",)),
                                                               ("toy", ("stick",))]
    names = {s.name for s in (*env.primitive_spaces, *env.observable_spaces)}
    assert truth.spaces() | truth.distractors == names  # every space is in the chain or a distractor
    assert truth.distractors == {"distractor_0", "distractor_1", "distractor_2", "noise_0", "noise_1",
                                 "constant_0", "cat_0", "cat_1"}


def test_test_goals_are_reachable_and_ask_for_real_moves():
    env = ToolUseEnvironment()
    rng = np.random.default_rng(0)
    spaces = {s.name: s for s in env.observable_spaces}
    for _ in range(40):
        env.reset(int(rng.integers(1000)))
        hand = env.test_goal("hand", rng)
        assert hand[3] in (0.0, 1.0)
        stick = env.test_goal("stick", rng)
        handle = stick[:2] - 0.5 * np.array([math.cos(stick[2]), math.sin(stick[2])])
        assert np.linalg.norm(handle) <= env.reach + 1e-9  # a pose the hand holding the stick can take
        assert STICK_MOVE[0] <= math.dist(stick[:2], env.stick_end()) <= STICK_MOVE[1]
        toy = env.test_goal("toy", rng)
        assert TOY_MOVE[0] <= math.dist(toy, env.params.toy_position) <= TOY_MOVE[1]
        assert reachable(env, toy)
        for name, goal in (("hand", hand), ("stick", stick), ("toy", toy)):
            assert np.all(goal >= spaces[name].lows) and np.all(goal <= spaces[name].highs)
    assert env.test_goal("cat_0", rng) is None
    assert env.test_goal("noise_1", rng) is None


def test_the_world_draws_itself_with_tracks_and_a_goal(tmp_path):
    pytest.importorskip("matplotlib")
    from chime_tools.render import render_world

    env = ToolUseEnvironment()
    rows = [env.reset(0)]
    rng = np.random.default_rng(0)
    for _ in range(5):
        rows.append(env.step("arm", env.primitive_spaces[0].sample(rng)))
    for name in ("hand", "stick", "toy", "cat_0"):
        path = render_world(env, tmp_path / f"{name}.png", trajectory=np.array(rows), title=name,
                            goal=(name, env.test_goal(name, rng) if name != "cat_0" else np.zeros(2)))
        assert path.stat().st_size > 5000
    with pytest.raises(ValueError, match="observations of this world"):
        render_world(env, tmp_path / "bad.png", trajectory=np.zeros((3, 2)))


def test_layouts_that_are_no_tool_use_task_are_refused():
    with pytest.raises(ValidationError, match="beyond the hand's reach"):
        ToolUseParams(toy_position=(0.0, 0.8))
    with pytest.raises(ValidationError, match="within the stick's end's"):
        ToolUseParams(toy_position=(0.0, 1.6))
    with pytest.raises(ValidationError, match="come within grasp_radius"):
        ToolUseParams(stick_handle=(0.0, 1.1))
    with pytest.raises(ValidationError, match="positive"):
        ToolUseParams(link_lengths=(0.5, 0.0, 0.2))
    with pytest.raises(ValidationError, match="Extra inputs"):
        ToolUseParams(toy=(0.0, 1.2))


def test_bad_commands_get_clear_errors():
    env = ToolUseEnvironment()
    with pytest.raises(ValueError, match="did you mean 'arm'"):
        env.step("arms", np.zeros(4))
    with pytest.raises(ValueError, match="takes 4 values"):
        env.step("arm", np.zeros(3))


# 4. On the spec ------------------------------------------------------------------------


def test_the_spec_is_the_paper_learner_on_this_world():
    """The default learner must work on every world: the spec changes the world, not the learner."""
    from chime_core.spec import load_spec_file

    spec, paper = load_spec_file(SPEC), load_spec_file(SPEC.parents[1] / "paper-chime.yaml")
    for section in ("inverse_model", "competence", "planner", "interest"):
        assert spec[section] == paper[section], section
    assert "learner" not in spec and "learner" not in paper
    assert spec["environment"] == {"type": "tool_use"}
    assert spec["evaluation"] == {"every": 10000, "environment": {"reset_every": 0}}  # a test a tenth of the way


@pytest.mark.slow
@pytest.mark.filterwarnings("ignore:numpy was imported with CPU-specific SIMD loops")  # pytest loaded numpy first
def test_the_spec_finds_the_hand_model_within_a_short_run():
    from chime_core import build_learner, load_registry
    from chime_core.spec import load_spec

    registry = load_registry()
    spec = load_spec(SPEC, registry, ["iterations=400", "evaluation.every=0"])
    learner = build_learner(spec, registry)
    learner.run()
    models = learner.hierarchy.models
    assert "hand" in models and models["hand"].structure.policy == "arm"
    hand = models["hand"].structure
    # the hand's model uses no distractor; on a budget this short a stick model may still hold a cat as
    # a context for a while (a slow random walk passes for a clock); at the spec's budget none does
    assert not {hand.policy, *(c.space for c in hand.contexts)} & ground_truth_of(learner.env).distractors
