"""Interest modules: SAGG-RIAC finds where competence progresses; random goals stay uniform."""

from __future__ import annotations

import numpy as np
import pytest
from pydantic import ValidationError

from chime_core.registry import load_registry
from chime_interest import plugin
from chime_interest.progress import masked_window_progress, window_progress
from chime_interest.random_goals import RandomGoals, RandomGoalsParams
from chime_interest.sagg_riac import SaggRiac, SaggRiacParams

LOW, HIGH = np.zeros(2), np.ones(2)


def _half_improving(model, n: int, seed: int, horizon: int = 3000, noise: float = 0.01):
    """Competence rises over time for x < 0.5 and stays flat at 0.3 elsewhere; returns the goals drawn."""
    rng, crng = np.random.default_rng(seed), np.random.default_rng(seed + 100)
    goals = np.empty((n, model.box.dim))
    for t in range(n):
        goal = model.sample(rng)
        base = 0.1 + 0.8 * min(1.0, t / horizon) if goal[0] < 0.5 else 0.3
        model.update(goal, base + noise * crng.normal())
        goals[t] = goal
    return goals


def test_window_progress_is_the_sagg_riac_derivative():
    assert window_progress(np.zeros(10), 25) == 0.0
    # halves of 2: |(0 + 0) - (1 + 1)| / 4 = 0.5: half the change of mean competence
    assert window_progress(np.array([0.0, 0.0, 1.0, 1.0]), 4) == pytest.approx(0.5)
    ramp = np.linspace(0.0, 1.0, 100)
    assert window_progress(ramp, 20) == pytest.approx(abs(ramp[-20:-10].sum() - ramp[-10:].sum()) / 20)
    masks = np.array([[True, False, True, False, True, True], [False, True, False, True, False, False]])
    comps = np.array([0.0, 1.0, 0.2, 0.5, 0.4, 0.9])
    expected = [window_progress(comps[m], 4) for m in masks]
    assert np.allclose(masked_window_progress(comps, masks, 4), expected)


def test_progress_noise_ignores_flat_noisy_competence_but_keeps_real_progress():
    rng = np.random.default_rng(0)
    flat = rng.choice([0.0, 0.6], size=(200, 24))  # jumps between two values, no trend
    plain = np.array([window_progress(c, 24) for c in flat])
    corrected = np.array([window_progress(c, 24, noise=2.0) for c in flat])
    assert plain.mean() > 0.04  # what the plain derivative reads into noise
    assert corrected.mean() < 0.25 * plain.mean()
    rising = np.concatenate([np.full(12, 0.1), np.full(12, 0.7)]) + rng.normal(0, 0.05, 24)
    assert window_progress(rising, 24, noise=2.0) > 0.2
    masks = rng.random((5, 40)) < 0.6
    comps = rng.random(40)
    expected = [window_progress(comps[m], 10, noise=1.5) for m in masks]
    assert np.allclose(masked_window_progress(comps, masks, 10, noise=1.5), expected)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_sagg_riac_splits_at_the_boundary_and_favours_the_improving_half(seed):
    model = SaggRiac(low=LOW, high=HIGH)
    goals = _half_improving(model, 1500, seed)
    later = goals[750:]
    assert np.mean(later[:, 0] < 0.5) > 0.6  # most goals where competence improves
    cuts = [value for _, dim, value in model.tree.splits() if dim == 0]
    assert min(abs(v - 0.5) for v in cuts) < 0.05  # a region boundary at the competence boundary
    regions = model.regions()
    left = sum(r.interest for r in regions if r.high[0] <= 0.5 + 1e-9)
    right = sum(r.interest for r in regions if r.low[0] >= 0.5 - 1e-9)
    assert left > 5 * right
    assert all(r.n_goals <= model.params.max_points for r in regions)  # leaves stay small


def test_sagg_riac_interest_tracks_progress():
    improving = SaggRiac(low=LOW, high=HIGH)
    _half_improving(improving, 600, seed=3)
    flat = SaggRiac(low=LOW, high=HIGH)
    rng = np.random.default_rng(3)
    for _ in range(600):
        flat.update(flat.sample(rng), 0.3 + 0.01 * rng.normal())
    assert improving.interest > 3 * flat.interest > 0
    assert SaggRiac(low=LOW, high=HIGH).interest == 0.0


def test_sagg_riac_goals_always_inside_the_box():
    low, high = np.array([-2.0, 10.0, 0.0]), np.array([-1.0, 30.0, 0.0])  # one zero-width dimension
    model = SaggRiac(SaggRiacParams(p_region=0.4, p_uniform=0.2, p_low_competence=0.4), low=low, high=high)
    rng = np.random.default_rng(4)
    drawn = []
    for i in range(800):
        goal = model.sample(rng)
        drawn.append(goal)
        model.update(goal + rng.normal(0, 5, 3), float(goal[0] > -1.5) * i / 800)  # updates may fall outside
    drawn = np.array(drawn)
    assert np.all(drawn >= low) and np.all(drawn <= high)
    assert len(model.regions()) > 5 and all(np.all(r.low >= low) and np.all(r.high <= high) for r in model.regions())


def test_sagg_riac_is_deterministic_given_the_rng():
    a, b = SaggRiac(low=LOW, high=HIGH), SaggRiac(low=LOW, high=HIGH)
    assert np.array_equal(_half_improving(a, 400, seed=5), _half_improving(b, 400, seed=5))
    assert a.tree.splits() == b.tree.splits()


def test_sagg_riac_survives_identical_goals_and_no_split_depth():
    model = SaggRiac(SaggRiacParams(max_depth=0), low=LOW, high=HIGH)
    same = SaggRiac(low=LOW, high=HIGH)
    for i in range(300):
        model.update(np.array([0.2, 0.2]), i / 300)
        same.update(np.array([0.7, 0.1]), i / 300)
    assert len(model.regions()) == 1 and len(same.regions()) == 1
    assert same.interest > 0


def test_probabilities_must_sum_to_one():
    message = r"p_region \+ p_uniform \+ p_low_competence must sum to 1, got 0\.7 \+ 0\.2 \+ 0\.2 = 1\.1"
    with pytest.raises(ValidationError, match=message):
        SaggRiacParams(p_uniform=0.2, p_low_competence=0.2)
    with pytest.raises(ValidationError, match="window"):
        SaggRiacParams(window=60)


def test_bad_box_and_bad_updates_are_named():
    with pytest.raises(ValueError, match="high must be >= low"):
        SaggRiac(low=np.ones(2), high=np.zeros(2))
    model = SaggRiac(low=LOW, high=HIGH)
    with pytest.raises(ValueError, match="3 dimensions, the goal box has 2"):
        model.update(np.zeros(3), 0.5)
    with pytest.raises(ValueError, match="competence must be a finite number"):
        model.update(np.zeros(2), float("nan"))


def test_random_goals_are_uniform_and_interest_is_recent_progress():
    model = RandomGoals(low=LOW, high=HIGH)
    rng = np.random.default_rng(6)
    goals = np.array([model.sample(rng) for _ in range(4000)])
    assert np.all((goals >= 0) & (goals <= 1))
    assert abs(np.mean(goals[:, 0] < 0.5) - 0.5) < 0.03
    assert model.interest == 0.0
    for i in range(100):
        model.update(goals[i], 0.3)
    assert model.interest == 0.0
    for i in range(40):
        model.update(goals[i], 0.3 + 0.01 * i)
    expected = window_progress(0.3 + 0.01 * np.arange(15, 40), 25)
    assert model.interest == pytest.approx(expected) and model.interest > 0.05


def test_registered_by_name_with_the_goal_box():
    registry = load_registry(autoload=False, plugins={"interest": plugin})
    sagg = registry.build("interest", "sagg_riac", {"max_points": 80}, low=LOW, high=HIGH)
    assert isinstance(sagg, SaggRiac) and sagg.params.max_points == 80
    rand = registry.build("interest", "random", {}, low=LOW, high=HIGH)
    assert isinstance(rand, RandomGoals) and rand.params == RandomGoalsParams()
