"""The knn_gain competence measure and the dependence screens."""

from __future__ import annotations

import pickle

import numpy as np
import pytest

from chime_competence import plugin
from chime_competence.knn_gain import KnnGain, KnnGainParams
from chime_competence.screening import NeighbourMemo, distance_correlation, knn_skill
from chime_core.registry import load_registry

N = 2000
NO_CONTEXT = np.empty((N, 0))


@pytest.fixture
def measure() -> KnnGain:
    return KnnGain()


@pytest.mark.parametrize(
    ("goal", "reached", "expected"),
    [
        ([0.2, 0.0], [0.2, 0.0], 1.0),  # perfect
        ([0.2, 0.0], [0.0, 0.0], 0.0),  # did not move
        ([0.2, 0.0], [0.1, 0.0], 0.5),  # half way
        ([0.2, 0.0], [0.0, 0.1], 1 - np.sqrt(0.05) / 0.2),  # sideways: clipped below at 0
        ([0.2, 0.0], [-0.2, 0.0], 0.0),  # wrong way
        ([0.2, 0.0], [0.4, 0.0], 0.0),  # overshoot by the whole goal
        ([0.01, 0.0], [0.0, 0.0], 0.8),  # tiny goal judged against the floor 0.05
        ([0.0, 0.0], [0.0, 0.0], 1.0),  # asked to stay, stayed
    ],
)
def test_goal_competence_simple_cases(measure, goal, reached, expected):
    assert measure.goal_competence(np.array(goal), np.array(reached)) == pytest.approx(max(expected, 0.0))


def test_goal_competence_bad_input(measure):
    with pytest.raises(ValueError, match="goal has 2 dimensions but reached has 3"):
        measure.goal_competence(np.zeros(2), np.zeros(3))
    assert measure.goal_competence(np.ones(2), np.array([np.nan, 0.0])) == 0.0


def test_constant_outcome_is_never_controllable(measure):
    rng = np.random.default_rng(0)
    feature = rng.uniform(-1, 1, N)
    assert measure.data_competence(np.zeros((N, 2)), feature, rng.random(N), rng) == 0.0
    assert measure.data_competence(np.full(N, 3.0), feature, NO_CONTEXT, rng) == 0.0


@pytest.mark.parametrize("seed", [1, 2])
def test_white_noise_is_not_controllable_even_with_its_own_past_as_context(measure, seed):
    rng = np.random.default_rng(seed)
    x = rng.random(N + 1)
    delta, before = np.diff(x), x[:-1]  # mean-reverting change of a white-noise observable
    feature = rng.uniform(-1, 1, N)
    # The trap of a changing outcome: the change is half predictable from the value before.
    assert knn_skill(before, delta, 7, rng) > 0.4
    assert measure.data_competence(delta, feature, before, rng) < 0.05
    assert measure.data_competence(rng.random(N), feature, NO_CONTEXT, rng) < 0.05


def test_controllable_outcome_scores_high(measure):
    rng = np.random.default_rng(3)
    feature = rng.uniform(-1, 1, (N, 2))
    outcome = 2.0 * feature + 0.01 * rng.normal(size=(N, 2))
    assert measure.data_competence(outcome, feature, NO_CONTEXT, rng) > 0.8
    assert measure.data_competence(outcome, feature, rng.random(N), rng) > 0.8  # irrelevant context


def test_feature_that_needs_the_right_context(measure):
    rng = np.random.default_rng(4)
    feature, context = rng.uniform(-1, 1, N), rng.uniform(-1, 1, N)
    outcome = feature * np.sign(context)  # push direction depends on which side the robot stands
    assert measure.data_competence(outcome, feature, context, rng) > 0.8
    assert measure.data_competence(outcome, feature, NO_CONTEXT, rng) < 0.1
    assert measure.data_competence(outcome, context, NO_CONTEXT, rng) < 0.1


def test_ties_from_objects_at_rest(measure):
    rng = np.random.default_rng(5)
    pushed = rng.random(N) < 0.1  # the object moves in 10 % of iterations, rests otherwise
    feature = np.where(pushed, rng.uniform(-1, 1, N), 0.0)
    outcome = 2.0 * feature
    assert measure.data_competence(outcome, feature, np.zeros(N), rng) > 0.8
    reward = (rng.random(N) < 0.05).astype(float)  # a discrete reward unrelated to anything
    assert measure.data_competence(reward, np.round(rng.random(N), 1), NO_CONTEXT, rng) < 0.05


def test_deterministic_and_subsampled(measure):
    rng = np.random.default_rng(6)
    feature = rng.uniform(-1, 1, 5000)
    outcome = np.sin(3 * feature) + 0.3 * rng.normal(size=5000)
    small, none = KnnGain(KnnGainParams(max_samples=500)), np.empty((5000, 0))
    a = small.data_competence(outcome, feature, none, np.random.default_rng(9))
    b = small.data_competence(outcome, feature, none, np.random.default_rng(9))
    assert a == b and 0.7 < a < 0.95
    with pytest.raises(ValueError, match="features has 10 rows, expected 5000"):
        measure.data_competence(outcome, feature[:10], none, rng)


def test_knn_skill_edge_cases():
    rng = np.random.default_rng(7)
    y = rng.random(100)
    assert knn_skill(np.empty((100, 0)), y, 7, rng) == 0.0
    assert knn_skill(np.ones((100, 3)), y, 7, rng) == 0.0  # constant inputs tell nothing
    assert knn_skill(y, y, 7, rng) > 0.95
    # Variance-weighted: the large, predictable dimension dominates the small, unpredictable one.
    x = rng.random(100)
    assert knn_skill(x, np.column_stack([10 * x, rng.random(100)]), 7, rng) > 0.9


def test_distance_correlation_independent_and_dependent():
    rng = np.random.default_rng(8)
    null = [distance_correlation(rng.normal(size=300), rng.normal(size=(300, 2))) for _ in range(20)]
    assert max(null) < 0.03  # the default screen threshold (learner.hierarchy.statistics)
    x = rng.normal(size=300)
    assert distance_correlation(x, x) == pytest.approx(1.0)
    assert distance_correlation(x, -3 * x + 1) == pytest.approx(1.0)
    assert distance_correlation(x, x**2) > 0.2  # dependent but uncorrelated
    assert distance_correlation(x, np.zeros(300)) == 0.0
    assert 0.0 <= distance_correlation(rng.random((300, 3)), rng.random(300)) <= 1.0


def test_registered_by_name():
    registry = load_registry(autoload=False, plugins={"competence": plugin})
    measure = registry.build("competence", "knn_gain", {"k": 5})
    assert isinstance(measure, KnnGain) and measure.params.k == 5


def test_neighbour_memo_gives_the_search_s_answers_and_is_not_pickled():
    rng = np.random.default_rng(3)
    x = rng.random((500, 3))
    y1, y2 = x @ [1.0, -2.0, 0.5], np.sin(4 * x[:, 0])
    memo = NeighbourMemo(size=2)
    for y in (y1, y2, y1):  # the same inputs with the same random numbers: the lists are read from the memo
        fresh = knn_skill(x, y, 7, np.random.default_rng(9))
        assert knn_skill(x, y, 7, np.random.default_rng(9), memo=memo) == fresh
    assert len(memo._kept) == 1
    other = knn_skill(x, y1, 7, np.random.default_rng(10), memo=memo)  # other jitter: searched again
    assert other == knn_skill(x, y1, 7, np.random.default_rng(10)) and len(memo._kept) == 2
    knn_skill(x[:100], y1[:100], 7, np.random.default_rng(9), memo=memo)
    assert len(memo._kept) == 2  # the oldest is forgotten
    copy = pickle.loads(pickle.dumps(memo))
    assert copy.size == 2 and not copy._kept


def test_a_measure_s_memo_does_not_change_its_scores():
    rng = np.random.default_rng(4)
    policy, context = rng.uniform(-1, 1, (800, 2)), rng.uniform(-1, 1, (800, 1))
    change = policy[:, :1] * (context > 0) + 0.05 * rng.normal(size=(800, 1))
    remembering, fresh = KnnGain(), KnnGain()
    for _ in range(2):
        fresh._neighbours = NeighbourMemo()  # forget: every search made afresh
        for outcome in (change, np.abs(change)):
            assert (remembering.data_competence(outcome, policy, context, np.random.default_rng(5))
                    == fresh.data_competence(outcome, policy, context, np.random.default_rng(5)))
