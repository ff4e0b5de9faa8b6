"""The sklearn plugin's inverse models on problems with known answers.

Bounds are the measured errors (seeded, stated next to each test) with a
margin of ≈ 2×; all values are in normalised units unless said otherwise.
"""

from __future__ import annotations

import pickle

import numpy as np
import pytest

from chime_core.interfaces import InverseModel, Prediction
from chime_core.registry import load_registry
from chime_plugins_sklearn import GpInverseModel, GpParams, KnnInverseModel, KnnParams
from chime_plugins_sklearn import plugin as sklearn_plugin
from chime_plugins_sklearn._index import IncrementalKnnIndex

NO_CONTEXT = np.zeros(0)


def _knn(policy_dim: int, outcome_dim: int, context_dim: int = 0, seed: int = 0, **params) -> KnnInverseModel:
    return KnnInverseModel(
        KnnParams(**params),
        policy_dim=policy_dim,
        outcome_dim=outcome_dim,
        context_dim=context_dim,
        rng=np.random.default_rng(seed),
    )


def _gp(policy_dim: int, outcome_dim: int, context_dim: int = 0, seed: int = 0, **params) -> GpInverseModel:
    return GpInverseModel(
        GpParams(**params),
        policy_dim=policy_dim,
        outcome_dim=outcome_dim,
        context_dim=context_dim,
        rng=np.random.default_rng(seed),
    )


def _predict_all(model: InverseModel, goals: np.ndarray, contexts: np.ndarray | None = None) -> np.ndarray:
    if contexts is None:
        contexts = np.zeros((len(goals), 0))
    return np.array([model.predict(g, c).policy for g, c in zip(goals, contexts)])


# -- a linear map y = A p ---------------------------------------------------------

A = np.array([[0.8, 0.3], [-0.2, 0.6]])


@pytest.fixture(scope="module")
def linear_data():
    rng = np.random.default_rng(1)
    policies = rng.uniform(-1, 1, (1000, 2))
    held_out = rng.uniform(-0.9, 0.9, (300, 2))
    return policies, policies @ A.T, held_out, held_out @ A.T


def test_knn_inverts_a_linear_map_and_local_linear_beats_nearest(linear_data):
    policies, outcomes, held_out, goals = linear_data
    errors = {}
    for mode in ("nearest", "local_linear"):
        model = _knn(2, 2, mode=mode)
        model.add(policies, outcomes, np.zeros((len(policies), 0)))
        errors[mode] = np.linalg.norm(_predict_all(model, goals) - held_out, axis=1).mean()
    # measured: nearest 0.034, local_linear 0.0033 (1,000 samples)
    assert errors["nearest"] < 0.06
    assert errors["local_linear"] < 0.008
    assert errors["local_linear"] < 0.5 * errors["nearest"]


def test_forward_prediction_on_the_linear_map(linear_data):
    policies, outcomes, held_out, goals = linear_data
    for mode, bound in (("nearest", 0.03), ("local_linear", 1e-3)):  # measured 0.0155, 1e-4
        model = _knn(2, 2, mode=mode)
        model.add(policies, outcomes, np.zeros((len(policies), 0)))
        predicted = model.forward(held_out, np.zeros((len(held_out), 0)))
        assert predicted.shape == goals.shape
        assert np.linalg.norm(predicted - goals, axis=1).mean() < bound


def test_nearest_mode_returns_a_stored_policy_exactly(linear_data):
    policies, outcomes, _, goals = linear_data
    model = _knn(2, 2, mode="nearest")
    model.add(policies, outcomes, np.zeros((len(policies), 0)))
    prediction = model.predict(goals[0], NO_CONTEXT)
    assert isinstance(prediction, Prediction)
    brute = int(np.argmin(np.linalg.norm(outcomes - goals[0], axis=1)))
    np.testing.assert_array_equal(prediction.policy, policies[brute])  # jitter touches the index only
    assert prediction.distance == pytest.approx(np.linalg.norm(outcomes[brute] - goals[0]), abs=1e-8)
    assert prediction.source_context.shape == (0,)



def test_the_interpolating_copy_predicts_forward_as_local_linear_mode_and_looks_up_as_it_did(linear_data):
    policies, outcomes, held_out, goals = linear_data
    empty = np.zeros((len(held_out), 0))
    nearest, fitted = _knn(2, 2, mode="nearest"), _knn(2, 2, mode="local_linear")
    for model in (nearest, fitted):
        model.add(policies, outcomes, np.zeros((len(policies), 0)))
    assert fitted.interpolating() is None  # its forward model fits already
    twin = nearest.interpolating()
    assert twin.interpolating() is None  # the copy fits already
    np.testing.assert_array_equal(twin.forward(held_out, empty), fitted.forward(held_out, empty))
    np.testing.assert_array_equal(_predict_all(twin, goals[:20]), _predict_all(nearest, goals[:20]))
    before = nearest.forward(held_out, empty)
    twin.add(held_out, goals, empty)
    assert twin.n_samples == len(policies) + len(held_out) and nearest.n_samples == len(policies)
    np.testing.assert_array_equal(nearest.forward(held_out, empty), before)  # the original is as it was
    again = pickle.loads(pickle.dumps(twin))
    np.testing.assert_array_equal(again.forward(held_out, empty), twin.forward(held_out, empty))

# -- inverse kinematics of a planar 3-joint arm ---------------------------------

JOINT_LIMIT = np.pi / 3
LINKS = 0.5 ** np.arange(3) / np.sum(0.5 ** np.arange(3))  # geometric ratio 1/2, total length 1


def hand_position(angles: np.ndarray) -> np.ndarray:
    """Forward kinematics: hand (x, y) of joint angles ``(n, 3)``, base at the origin."""
    absolute = np.cumsum(angles, axis=1)
    return np.stack([(LINKS * np.cos(absolute)).sum(axis=1), (LINKS * np.sin(absolute)).sum(axis=1)], axis=1)


@pytest.mark.parametrize("mode, bound", [("nearest", 0.015), ("local_linear", 0.006)])
def test_knn_learns_the_inverse_kinematics_of_a_3_joint_arm(mode, bound):
    rng = np.random.default_rng(2)
    angle_range, hand_range = 2 * JOINT_LIMIT, 2.0  # normalisation, as the engine divides by space ranges
    angles = rng.uniform(-JOINT_LIMIT, JOINT_LIMIT, (2000, 3))
    model = _knn(3, 2, mode=mode)
    model.add(angles / angle_range, hand_position(angles) / hand_range, np.zeros((2000, 0)))
    targets = hand_position(rng.uniform(-JOINT_LIMIT, JOINT_LIMIT, (300, 3)))  # reachable by construction
    commanded = np.clip(_predict_all(model, targets / hand_range) * angle_range, -JOINT_LIMIT, JOINT_LIMIT)
    hand_error = np.linalg.norm(hand_position(commanded) - targets, axis=1).mean()
    # measured mean hand error (arm length 1): nearest 0.0079, local_linear 0.0030
    assert hand_error < bound


# -- Gaussian process ---------------------------------------------------------------


def smooth_map(p: np.ndarray) -> np.ndarray:
    return np.stack([np.sin(1.5 * p[:, 0]) + 0.3 * p[:, 1], p[:, 1] + 0.3 * p[:, 0] ** 2], axis=1)


def test_gp_does_at_least_as_well_as_knn_with_few_points():
    rng = np.random.default_rng(3)
    policies = rng.uniform(-1, 1, (50, 2))
    outcomes = smooth_map(policies) + rng.normal(0, 0.003, (50, 2))
    held_out = rng.uniform(-0.8, 0.8, (60, 2))
    goals = smooth_map(held_out)
    reach = {}
    for name, model in (("knn", _knn(2, 2)), ("knn_nearest", _knn(2, 2, mode="nearest")), ("gp", _gp(2, 2))):
        model.add(policies, outcomes, np.zeros((50, 0)))
        reach[name] = np.linalg.norm(smooth_map(_predict_all(model, goals)) - goals, axis=1).mean()
    # measured outcome error: knn_nearest 0.15, knn local_linear 0.03, gp 0.003
    assert reach["gp"] <= reach["knn"] <= reach["knn_nearest"]
    assert reach["gp"] < 0.01


def _gp_on_a_smooth_map() -> tuple[GpInverseModel, np.ndarray]:
    """A GP fitted on 80 examples of a smooth map with a context, and 20 queries ``[policy, context]``."""
    rng = np.random.default_rng(4)
    model = _gp(2, 2, context_dim=1)
    policies, contexts = rng.uniform(-1, 1, (80, 2)), rng.uniform(-1, 1, (80, 1))
    model.add(policies, smooth_map(policies) + 0.2 * contexts, contexts)
    return model, np.concatenate([rng.uniform(-1, 1, (20, 2)), rng.uniform(-1, 1, (20, 1))], axis=1)


def test_gp_forward_mean_and_gradient_match_sklearn():
    model, queries = _gp_on_a_smooth_map()
    ours = model.forward(queries[:, :2], queries[:, 2:])
    theirs = model._gp.predict(queries) * model._y_scale + model._y_mean
    np.testing.assert_allclose(ours, theirs, atol=1e-8)
    goal, context = np.array([0.3, -0.2]), np.array([0.1])

    def cost(p):
        return model._cost_and_gradient(p, goal, context)[0]

    point, h = np.array([0.2, 0.4]), 1e-4  # central differences: alpha is large, forward ones are noisy
    central = [(cost(point + h * e) - cost(point - h * e)) / (2 * h) for e in np.eye(2)]
    analytic = model._cost_and_gradient(point, goal, context)[1]
    np.testing.assert_allclose(analytic, central, rtol=1e-5)


@pytest.mark.parametrize("make", [
    pytest.param(lambda: _knn(1, 1, 1, mode="nearest"), id="knn-nearest"),
    pytest.param(lambda: _knn(1, 1, 1), id="knn-local_linear"),
])  # a stationary GP fits the jump as noise, the same everywhere: its spread is checked against sklearn below
def test_forward_spread_is_the_forward_prediction_and_large_where_the_evidence_splits(make):
    """outcome = policy where context > 0, else nothing (a push in contact or none): at context 0 the
    neighbours split between the two, and the spread says so; well inside either side it is small."""
    rng = np.random.default_rng(9)
    policies, contexts = rng.uniform(0, 1, (300, 1)), rng.uniform(-1, 1, (300, 1))
    model = make()
    model.add(policies, policies * (contexts > 0), contexts)
    queries = np.full((3, 1), 0.8)
    where = np.array([[-0.7], [0.0], [0.7]])
    mean, variance = model.forward_spread(queries, where)
    np.testing.assert_array_equal(mean, model.forward(queries, where))
    assert variance.shape == (3,) and (variance >= 0).all()
    assert variance[1] > 10 * max(variance[0], variance[2], 1e-6), variance  # split: about (0.8 / 2)^2


def test_gp_forward_spread_is_sklearns_predictive_variance():
    model, queries = _gp_on_a_smooth_map()
    _, variance = model.forward_spread(queries[:, :2], queries[:, 2:])
    _, std = model._gp.predict(queries, return_std=True)
    std = std if std.ndim == 1 else std[:, 0]  # the outcomes share one kernel
    np.testing.assert_allclose(variance, std**2 * (model._y_scale**2).sum(), rtol=1e-6, atol=1e-12)


def test_gp_active_set_stays_bounded():
    rng = np.random.default_rng(5)
    model = _gp(2, 2, max_points=60, refit_every=10, hyper_points=30)
    for _ in range(20):
        policies = rng.uniform(-1, 1, (10, 2))
        model.add(policies, smooth_map(policies), np.zeros((10, 0)))
        model.predict(np.array([0.2, 0.1]), NO_CONTEXT)
    assert model.n_samples == 200
    assert model.active_size == 60
    assert model._train.shape == (60, 2)


# -- context ------------------------------------------------------------------------


@pytest.fixture(scope="module")
def sign_data():
    """outcome = policy · sign(context): the same goal needs opposite policies."""
    rng = np.random.default_rng(6)
    policies = rng.uniform(-1, 1, (1000, 1))
    contexts = rng.uniform(-1, 1, (1000, 1))
    return policies, policies * np.sign(contexts), contexts


@pytest.mark.parametrize(
    "make, mean_bound, max_bound",
    [  # measured policy error mean / max: 0.002 / 0.028, 0.022 / 0.048, 0.019 / 0.082
        pytest.param(lambda: _knn(1, 1, 1), 0.01, 0.06, id="knn-local_linear"),
        pytest.param(lambda: _knn(1, 1, 1, mode="nearest"), 0.04, 0.08, id="knn-nearest"),
        # one stationary GP over both signs smooths the jump at context 0 (fits it as noise)
        pytest.param(lambda: _gp(1, 1, 1), 0.04, 0.15, id="gp"),
    ],
)
def test_predictions_use_the_matching_contexts_evidence(sign_data, make, mean_bound, max_bound):
    policies, outcomes, contexts = sign_data
    model = make()
    model.add(policies, outcomes, contexts)
    rng = np.random.default_rng(7)
    errors = []
    for _ in range(40):
        goal = rng.uniform(-0.8, 0.8, 1)
        context = np.array([rng.choice([-1.0, 1.0]) * rng.uniform(0.3, 0.9)])
        prediction = model.predict(goal, context)
        wanted = goal[0] * np.sign(context[0])
        errors.append(abs(prediction.policy[0] - wanted))
        assert np.sign(prediction.policy[0]) == np.sign(wanted) or abs(wanted) < 0.05
        assert abs(prediction.source_context[0] - context[0]) < 0.1  # measured max 0.045
        assert prediction.distance < 0.1
    assert np.mean(errors) < mean_bound
    assert np.max(errors) < max_bound


def test_source_context_reports_where_the_evidence_is():
    rng = np.random.default_rng(8)
    policies = rng.uniform(-1, 1, (300, 1))
    contexts = rng.uniform(0.5, 1.0, (300, 1))  # data only in contexts 0.5 … 1
    model = _knn(1, 1, 1)
    model.add(policies, policies, contexts)
    prediction = model.predict(np.array([0.4]), np.array([-0.8]))
    assert prediction.source_context[0] >= 0.5
    assert prediction.distance > 1.2  # the goal's context is ≥ 1.3 away from any evidence


# -- the incremental index -------------------------------------------------------------


def _brute_knn(points: np.ndarray, queries: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray]:
    dist = np.linalg.norm(points[None, :, :] - queries[:, None, :], axis=2)
    idx = np.argsort(dist, axis=1, kind="stable")[:, :k]
    return np.take_along_axis(dist, idx, axis=1), idx


def test_incremental_index_is_exact_across_rebuilds():
    rng = np.random.default_rng(9)
    index = IncrementalKnnIndex(4, min_tail=16, tail_factor=1.0)
    rebuilds = set()
    for _step in range(60):
        index.add(rng.normal(size=(int(rng.integers(1, 40)), 4)))
        for m, k in ((1, 1), (1, 7), (5, 3), (300, 6)):  # 300 rows: the tail is searched by its own tree
            queries = rng.normal(size=(m, 4))
            dist, idx = index.query(queries, k)
            expected_dist, expected_idx = _brute_knn(index.points, queries, k)
            np.testing.assert_array_equal(idx, expected_idx)
            np.testing.assert_allclose(dist, expected_dist, rtol=1e-12, atol=1e-12)
        rebuilds.add(index.n_tree)
        assert len(index) - index.n_tree <= max(16, np.sqrt(index.n_tree))
    assert len(rebuilds) > 10  # the test crossed many rebuild boundaries


@pytest.mark.parametrize("dim", [1, 2, 3, 4, 5, 7, 8, 9, 12])
def test_the_tail_and_the_tree_give_the_same_answers_to_the_last_bit(dim):
    """Where the tree ends never changes an answer: the brute scan sums distances in the tree's order."""
    rng = np.random.default_rng(dim)
    points = rng.random((700, dim))
    split = IncrementalKnnIndex(dim)
    split.add(points[:400])
    split.query(points[:2], 1)  # builds over the 400
    split.add(points[400:])
    split._maybe_rebuild = lambda rows: None  # held: 400 in the tree, 300 in the tail
    whole = IncrementalKnnIndex(dim)
    whole.add(points)
    whole.query(points[:2], 1)
    assert (split.n_tree, whole.n_tree) == (400, 700)
    for m in (1, 20, 128):  # the single path, the brute batch, the tail's own tree
        queries = rng.random((m, dim))
        for a, b in zip(split.query(queries, 6), whole.query(queries, 6)):
            np.testing.assert_array_equal(a, b)


def test_near_duplicates_of_the_query_are_ranked_exactly():
    """Jittered ties (objects at rest) lie 1e-9 apart: |x|² − 2x·q cannot rank them, exact distances can."""
    rng = np.random.default_rng(13)
    centre = np.array([0.7, 0.4, 0.9])
    points = centre + rng.normal(0.0, 1e-9, (200, 3))
    index = IncrementalKnnIndex(3)
    index.add(points)
    for m in (1, 50):
        queries = centre + rng.normal(0.0, 1e-9, (m, 3))
        dist, idx = index.query(queries, 5)
        expected_dist, expected_idx = _brute_knn(points, queries, 5)
        np.testing.assert_array_equal(idx, expected_idx)
        np.testing.assert_allclose(dist, expected_dist, rtol=1e-6)


def test_batched_queries_rebuild_the_tree_long_before_the_tail_outgrows_sqrt_n():
    """Shooting sends ~15 batches per add: the tail's cost to them soon pays for a rebuild."""
    rng = np.random.default_rng(11)
    index = IncrementalKnnIndex(3)
    index.add(rng.random((2000, 3)))
    index.query(rng.random((128, 3)), 5)  # builds over all 2,000
    sqrt_rule = max(index.min_tail, index.tail_factor * np.sqrt(index.n_tree))  # 537 rows
    longest_tail = 0
    for _ in range(40):
        index.add(rng.random((1, 3)))
        for _ in range(15):
            queries = rng.random((128, 3))
            longest_tail = max(longest_tail, len(index) - index.n_tree)
            dist, idx = index.query(queries, 5)
        expected_dist, expected_idx = _brute_knn(index.points, queries, 5)
        np.testing.assert_array_equal(idx, expected_idx)
        np.testing.assert_allclose(dist, expected_dist, rtol=1e-12, atol=1e-12)
    assert index.n_tree > 2000  # rebuilt on the way
    assert longest_tail <= 2 < sqrt_rule
    single = IncrementalKnnIndex(3)  # one query per add: the sqrt rule alone, as before
    single.add(rng.random((2000, 3)))
    single.query_one(rng.random(3), 5)
    for _ in range(40):
        single.add(rng.random((1, 3)))
        single.query_one(rng.random(3), 5)
    assert single.n_tree == 2000


def test_a_copy_of_the_index_rebuilds_when_the_original_does():
    """The rent travels with a pickle (checkpoints, the testbench's copies): same trees, same answers."""
    rng = np.random.default_rng(12)
    index = IncrementalKnnIndex(3)
    index.add(rng.random((1000, 3)))
    index.query(rng.random((64, 3)), 5)
    index.add(rng.random((3, 3)))
    index.query(rng.random((64, 3)), 5)  # some rent, not yet a rebuild
    copy_ = pickle.loads(pickle.dumps(index))
    for _ in range(20):
        queries = rng.random((64, 3))
        dist, idx = index.query(queries, 5)
        copy_dist, copy_idx = copy_.query(queries, 5)
        assert copy_.n_tree == index.n_tree
        np.testing.assert_array_equal(copy_dist, dist)
        np.testing.assert_array_equal(copy_idx, idx)
    assert index.n_tree == 1003


def test_index_answers_fewer_than_k_when_it_holds_fewer_points():
    index = IncrementalKnnIndex(2)
    index.add(np.array([[0.0, 0.0], [1.0, 0.0]]))
    dist, idx = index.query(np.array([[0.9, 0.0]]), 5)
    np.testing.assert_array_equal(idx, [[1, 0]])
    np.testing.assert_allclose(dist, [[0.1, 0.9]])


def test_model_neighbours_match_brute_force_as_data_arrive_one_by_one():
    rng = np.random.default_rng(10)
    model = _knn(2, 3, 2, context_weight=0.5)
    policies, outcomes, contexts = rng.normal(size=(1500, 2)), rng.normal(size=(1500, 3)), rng.normal(size=(1500, 2))
    for i in range(1500):
        model.add(policies[i : i + 1], outcomes[i : i + 1], contexts[i : i + 1])
        if i % 97 == 0:
            goal, context = rng.normal(size=3), rng.normal(size=2)
            _, idx = model.nearest(goal, context, 4)
            joint = np.concatenate([outcomes[: i + 1], 0.5 * contexts[: i + 1]], axis=1)
            _, expected = _brute_knn(joint, np.concatenate([goal, 0.5 * context])[None], 4)
            np.testing.assert_array_equal(idx, expected[0])


def test_jitter_gives_tied_examples_their_own_neighbour_lists():
    """Objects at rest: many examples with the very same outcome."""
    lists = {}
    for jitter in (0.0, 1e-9):
        model = _knn(1, 1, jitter=jitter)
        model.add(np.linspace(-1, 1, 100)[:, None], np.zeros((100, 1)), np.zeros((100, 0)))
        index = model._inverse_index
        lists[jitter] = {tuple(sorted(index.query(key[None], 3)[1][0])) for key in index.points}
    assert len(lists[0.0]) == 1  # every example shares one neighbour list
    assert len(lists[1e-9]) > 50


@pytest.mark.parametrize("mode", ["nearest", "local_linear"])
def test_a_handful_of_examples_give_finite_answers(mode):
    rng = np.random.default_rng(16)
    model = _knn(3, 2, 2, mode=mode)
    for _ in range(5):  # one example more each time, up to five
        model.add(rng.normal(size=(1, 3)), rng.normal(size=(1, 2)), rng.normal(size=(1, 2)))
        prediction = model.predict(rng.normal(size=2), rng.normal(size=2))
        assert np.all(np.isfinite(prediction.policy)) and np.isfinite(prediction.distance)
        lo, hi = model.policies.min(axis=0), model.policies.max(axis=0)
        assert np.all(prediction.policy >= lo - 0.5 * (hi - lo) - 1e-12)
        assert np.all(prediction.policy <= hi + 0.5 * (hi - lo) + 1e-12)
        assert np.all(np.isfinite(model.forward(rng.normal(size=(4, 3)), rng.normal(size=(4, 2)))))


# -- persistence and determinism ----------------------------------------------------


def _fill(model: InverseModel, seed: int, n: int = 400) -> None:
    rng = np.random.default_rng(seed)
    policies, contexts = rng.uniform(-1, 1, (n, 2)), rng.uniform(-1, 1, (n, 1))
    model.add(policies, smooth_map(policies) * (1 + 0.3 * contexts), contexts)


def _answers(model: InverseModel) -> np.ndarray:
    goals = np.array([[0.2, 0.1], [-0.5, 0.3], [0.7, -0.6]])
    contexts = np.array([[0.0], [0.5], [-0.5]])
    inverse = _predict_all(model, goals, contexts)
    forward = model.forward(np.array([[0.1, 0.2], [-0.3, 0.4]]), np.array([[0.2], [-0.1]]))
    return np.concatenate([inverse.ravel(), forward.ravel()])


MODELS = [
    pytest.param(lambda seed: _knn(2, 2, 1, seed=seed), id="knn-local_linear"),
    pytest.param(lambda seed: _knn(2, 2, 1, seed=seed, mode="nearest"), id="knn-nearest"),
    pytest.param(lambda seed: _gp(2, 2, 1, seed=seed, max_points=150, refit_every=50), id="gp"),
]


@pytest.mark.parametrize("make", MODELS)
def test_pickle_round_trip_gives_identical_predictions(make):
    model = make(11)
    _fill(model, 12)
    _answers(model)  # build indices and fit before pickling
    clone = pickle.loads(pickle.dumps(model))
    np.testing.assert_array_equal(_answers(clone), _answers(model))
    _fill(model, 13, 60)  # and they keep agreeing as data arrive (rng state travels too)
    _fill(clone, 13, 60)
    np.testing.assert_array_equal(_answers(clone), _answers(model))


@pytest.mark.parametrize("make", MODELS)
def test_same_seed_same_answers(make):
    first, second = make(14), make(14)
    for model in (first, second):
        _fill(model, 15)
    np.testing.assert_array_equal(_answers(first), _answers(second))


# -- errors and registration ---------------------------------------------------------


@pytest.mark.parametrize("make", [lambda: _knn(2, 2), lambda: _gp(2, 2)])
def test_predict_without_data_says_so(make):
    model = make()
    assert model.n_samples == 0
    with pytest.raises(ValueError, match=r"holds no example yet: add .* before calling predict"):
        model.predict(np.zeros(2), NO_CONTEXT)
    with pytest.raises(ValueError, match="before calling forward"):
        model.forward(np.zeros((3, 2)), np.zeros((3, 0)))


def test_bad_shapes_name_the_argument():
    model = _knn(2, 3, 1)
    with pytest.raises(ValueError, match=r"outcomes must have shape \(n, 3\)"):
        model.add(np.zeros((4, 2)), np.zeros((4, 2)), np.zeros((4, 1)))
    with pytest.raises(ValueError, match="contexts has 3 rows, expected 4"):
        model.add(np.zeros((4, 2)), np.zeros((4, 3)), np.zeros((3, 1)))
    with pytest.raises(ValueError, match="policies contains NaN"):
        model.add(np.full((1, 2), np.nan), np.zeros((1, 3)), np.zeros((1, 1)))
    model.add(np.zeros((1, 2)), np.zeros((1, 3)), np.zeros((1, 1)))
    with pytest.raises(ValueError, match=r"goal must have shape \(3,\)"):
        model.predict(np.zeros(2), np.zeros(1))
    with pytest.raises(TypeError, match=r"numpy\.random\.Generator"):
        KnnInverseModel(policy_dim=1, outcome_dim=1, rng=0)


def test_plugin_registers_both_models_buildable_from_empty_params():
    registry = load_registry(autoload=False, plugins={"sklearn": sklearn_plugin})
    assert registry.names("inverse_model") == ["gp", "knn"]
    for name, cls in (("knn", KnnInverseModel), ("gp", GpInverseModel)):
        model = registry.build("inverse_model", name, {}, policy_dim=2, outcome_dim=3, context_dim=0,
                               rng=np.random.default_rng(0))
        assert isinstance(model, cls)
        model.add(np.zeros((2, 2)), np.ones((2, 3)), np.zeros((2, 0)))
        assert model.predict(np.ones(3), NO_CONTEXT).policy.shape == (2,)
        assert model.forward(np.zeros((5, 2)), np.zeros((5, 0))).shape == (5, 3)
