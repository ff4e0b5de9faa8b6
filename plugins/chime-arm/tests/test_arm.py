"""Tests of the arm: the conformance kit first, then the physics it cannot know."""

import numpy as np
import pytest
from chime_arm import ArmEnvironment, ArmParams, hand_position, link_lengths

from chime_core.testing import check_component, check_environment, parametrize_components

# 1. The contract, from CHIME's conformance kit ---------------------------------------


@pytest.mark.parametrize("params", [ArmParams(), ArmParams(n_joints=1), ArmParams(n_joints=3, noise=0.05)])
def test_arm_passes_the_environment_checks(params):
    check_environment(lambda: ArmEnvironment(params))


@pytest.mark.parametrize("component", parametrize_components(distribution="chime-arm"))
def test_registered_components_pass_the_kit(component):
    """What CHIME sees once the distribution is installed: entry point, registration, defaults."""
    check_component(component)


# 2. The physics ------------------------------------------------------------------------


def test_links_follow_the_geometric_convention():
    lengths = link_lengths(3, 1.5)
    np.testing.assert_allclose(lengths, np.array([9, 6, 4]) / 19)  # 1 : 1/1.5 : 1/1.5², normalised
    np.testing.assert_allclose(link_lengths(4, 1.0), 0.25)
    assert link_lengths(7, 1.5).sum() == pytest.approx(1.0)


def test_hand_at_zero_angles_is_at_full_reach_on_the_x_axis():
    for n in (1, 2, 7):
        env = ArmEnvironment(ArmParams(n_joints=n))
        np.testing.assert_allclose(env.reset(3), [1.0, 0.0], atol=1e-12)
        np.testing.assert_allclose(env.step("joints", np.zeros(n)), [1.0, 0.0], atol=1e-12)


def test_two_equal_links_match_hand_geometry():
    env = ArmEnvironment(ArmParams(n_joints=2, length_ratio=1.0))
    env.reset(0)
    third = np.pi / 3
    # Shoulder up by 60°, elbow straight: hand on the 60° ray at full reach.
    np.testing.assert_allclose(env.step("joints", np.array([third, 0.0])), [0.5, np.sqrt(3) / 2])
    # Elbow bent by 60°: 0.5 along x, then 0.5 at 60°.
    np.testing.assert_allclose(env.step("joints", np.array([0.0, third])), [0.75, np.sqrt(3) / 4])


def test_hand_never_leaves_the_unit_disc_and_matches_the_batched_kinematics():
    env = ArmEnvironment()
    env.reset(0)
    rng = np.random.default_rng(1)
    angles = env.primitive_spaces[0].sample(rng, 500)
    hands = np.stack([env.step("joints", a) for a in angles])
    assert np.all(np.linalg.norm(hands, axis=1) <= 1.0 + 1e-12)
    np.testing.assert_allclose(hands, hand_position(angles, env.lengths), atol=1e-12)
    # The reachable set is wide: 7 joints of ±60° cover a good part of the disc.
    assert hands[:, 0].min() < 0.0 and hands[:, 1].max() > 0.6 and hands[:, 1].min() < -0.6


def test_observation_noise_has_the_requested_sigma():
    sigma = 0.03
    env = ArmEnvironment(ArmParams(n_joints=3, noise=sigma))
    env.reset(5)
    angles = np.array([0.5, -0.3, 0.8])
    true = hand_position(angles, env.lengths)
    hands = np.stack([env.step("joints", angles) for _ in range(4000)])
    np.testing.assert_allclose(hands.mean(axis=0), true, atol=4 * sigma / np.sqrt(4000))
    np.testing.assert_allclose(hands.std(axis=0), sigma, rtol=0.06)
    # Same seed, same noise; another seed, other noise.
    env.reset(5)
    again = np.stack([env.step("joints", angles) for _ in range(10)])
    np.testing.assert_array_equal(again, hands[:10])
    env.reset(6)
    assert not np.array_equal(env.step("joints", angles), hands[0])


def test_noisy_hand_is_clipped_to_the_declared_box():
    env = ArmEnvironment(ArmParams(n_joints=2, noise=0.2))
    env.reset(0)
    hands = np.stack([env.step("joints", np.zeros(2)) for _ in range(200)])
    assert hands[:, 0].max() == 1.0 and np.all(np.abs(hands) <= 1.0)


def test_bad_commands_get_clear_errors():
    env = ArmEnvironment(ArmParams(n_joints=3))
    with pytest.raises(ValueError, match="did you mean 'joints'"):
        env.step("joint", np.zeros(3))
    with pytest.raises(ValueError, match="takes 3 angles"):
        env.step("joints", np.zeros(4))
    with pytest.raises(ValueError, match="n_joints"):
        ArmParams(n_joints=0)


def test_a_geometry_whose_links_overflow_is_refused_at_validation():
    import pytest
    from chime_arm.environment import ArmParams
    from pydantic import ValidationError

    with pytest.raises(ValidationError, match="gives link lengths that are not finite positive numbers"):
        ArmParams(length_ratio=1e-300)
    assert ArmParams(length_ratio=1e-3, n_joints=7).length_ratio == 1e-3  # extreme but computable


def test_test_goals_are_hands_some_command_reaches_and_are_seeded():
    """A test asks for a place the arm can reach: the hand of joint angles within their limits."""
    env = ArmEnvironment(ArmParams(n_joints=3))
    goals = np.array([env.test_goal("hand", np.random.default_rng(seed)) for seed in range(200)])
    assert np.all(np.linalg.norm(goals, axis=1) <= 1.0 + 1e-12)
    assert len({tuple(goal) for goal in goals}) == 200  # not one fixed place
    angles = np.random.default_rng(1).uniform(-np.pi / 3, np.pi / 3, 3)
    np.testing.assert_array_equal(env.test_goal("hand", np.random.default_rng(1)), hand_position(angles, env.lengths))
    assert env.test_goal("joints", np.random.default_rng(0)) is None
