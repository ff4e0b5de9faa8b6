"""The engine's data plumbing: layout units, the dataset, the dependence screen."""

from types import SimpleNamespace

import numpy as np
import pytest

from chime_core.engine.dataset import Dataset
from chime_core.engine.hierarchy.dependence import distance_correlations
from chime_core.engine.hierarchy.proxies import is_proxy
from chime_core.engine.hierarchy.subsample import enriched_subsample
from chime_core.engine.layout import SpaceLayout
from chime_core.engine.model import ContextRef, ModelStructure, model_arrays, model_rows
from chime_core.spaces import Space


@pytest.fixture
def layout():
    prims = [Space("wheels", "primitive", (-1, -1), (1, 1)), Space("d0", "primitive", (-1,), (1,))]
    obs = [
        Space("pose", "observable", (0, 0, -np.pi), (100, 100, np.pi), periodic=(False, False, True)),
        Space("const", "observable", (3.0,), (3.0,)),
    ]
    return SpaceLayout(prims, obs)


def test_layout_normalises_and_wraps_headings(layout):
    before = np.array([50.0, 50.0, np.pi - 0.1, 3.0])
    after = np.array([60.0, 50.0, -np.pi + 0.1, 3.0])
    d = layout.normalised_delta(after, before)
    assert d[0] == pytest.approx(0.1)
    assert d[2] == pytest.approx(0.2 / (2 * np.pi))  # the short way round, not almost -1
    assert d[3] == 0.0 and layout.obs_constant.tolist() == [False, False, False, True]
    unit = layout.normalise_primitive("wheels", np.array([1.0, -1.0]))
    assert unit.tolist() == [1.0, 0.0]
    assert layout.denormalise_primitive("wheels", unit).tolist() == [1.0, -1.0]


def test_layout_rejects_duplicate_names():
    s = Space("a", "observable", (0,), (1,))
    with pytest.raises(ValueError, match="unique"):
        SpaceLayout([], [s, s])


def test_dataset_grows_and_gives_model_views(layout):
    data = Dataset(layout, capacity=4)
    rng = np.random.default_rng(0)
    obs = np.array([50.0, 50.0, 0.0, 3.0])
    for i in range(3000):
        name = "wheels" if i % 2 == 0 else "d0"
        value = rng.uniform(-1, 1, 2 if name == "wheels" else 1)
        after = obs + np.array([1.0, 0.0, 0.0, 0.0]) * (name == "wheels")
        data.append(name, value, obs, after)
        obs = after % 100
    assert len(data) == 3000
    structure = ModelStructure("pose", "wheels", (ContextRef("pose", (2,)),))
    rows = model_rows(structure, data)
    assert len(rows) == 1500 and np.all(rows % 2 == 0)
    pol, out, ctx = model_arrays(structure, data, rows)
    assert pol.shape == (1500, 2) and out.shape == (1500, 3) and ctx.shape == (1500, 1)
    assert np.all((pol >= 0) & (pol <= 1))
    assert np.allclose(out[:, 0], 0.01)
    obs_rows = model_rows(ModelStructure("const", "pose"), data)
    assert len(obs_rows) == 3000
    state = data.state_dict()
    other = Dataset(layout)
    other.load_state_dict(state)
    assert len(other) == 3000 and np.array_equal(other.column("delta_unit"), data.column("delta_unit"))


def test_distance_correlation_separates_dependence_from_noise():
    rng = np.random.default_rng(1)
    x = rng.uniform(size=(300, 2))
    noise = [rng.uniform(size=(300, 1)) for _ in range(40)]
    linked = [x[:, :1] * 3 + 0.05 * rng.normal(size=(300, 1)), np.sin(6 * x[:, 1:2])]
    const = [np.zeros((300, 1))]
    scores = distance_correlations(x, noise + linked + const)
    assert scores[:40].max() < 0.03
    assert scores[40:42].min() > 0.2
    assert scores[42] == 0.0


def test_enriched_subsample_keeps_rare_events():
    rng = np.random.default_rng(2)
    rows = np.arange(10_000)
    mask = np.zeros(10_000, bool)
    mask[rng.choice(10_000, 60, replace=False)] = True
    sub = enriched_subsample(rows, [mask], 300, rng)
    assert len(sub) == 300 and len(np.unique(sub)) == 300
    assert mask[sub].sum() == 60  # every rare event kept (budget 150 > 60)


def test_a_feature_that_restates_another_is_a_proxy_a_push_is_not():
    """While object 1 is pushed, object 2 rests: its offset moves exactly as minus the robot
    (between rare jumps) — a proxy of the robot. A pushed object does not move as an affine
    function of the robot: for the reward it pushes, it is no proxy."""
    floor = ((0, 0), (100, 100))
    lay = SpaceLayout(
        [Space("wheels", "primitive", (-1, -1), (1, 1))],
        [Space("robot", "observable", *floor), Space("object", "observable", *floor),
         Space("other_offset", "observable", (-100, -100), (100, 100)), Space("reward", "observable", (0,), (1,))],
    )
    data, rng = Dataset(lay), np.random.default_rng(0)
    robot, obj, other, jump = np.array([50.0, 50.0]), np.array([60.0, 50.0]), np.array([20.0, 80.0]), np.zeros(2)

    def observe():
        return np.concatenate([robot, obj, other - robot + jump, [float(obj[0] > 70)]])

    for _ in range(800):
        before = observe()
        move = rng.normal(0, 3, 2)
        robot = np.clip(robot + move, 0, 100)
        if rng.random() < 0.5:  # a push, its result not an affine function of the robot's motion
            obj = np.clip(obj + rng.uniform(0, 1, 2) * np.abs(move).max() * rng.choice([-1, 1], 2), 0, 100)
        if rng.random() < 0.03:  # the nearest pillar switches: the offset jumps
            jump = rng.normal(0, 30, 2)
        data.append("wheels", rng.uniform(-1, 1, 2), before, observe())
    assert is_proxy(ModelStructure("object", "other_offset"), ModelStructure("object", "robot"), data)
    assert not is_proxy(ModelStructure("reward", "object"), ModelStructure("reward", "robot"), data)
    assert not is_proxy(ModelStructure("object", "wheels"), ModelStructure("object", "robot"), data)


def test_a_model_of_an_observable_policy_learns_only_the_changes_its_policy_made():
    """The reward changed twice: once as the thing moved, once while it lay still (another body
    reached a spot). ``reward <- thing`` learns the first and the rows where nothing changed, not
    the second: from it, doing nothing with the thing would seem to change the reward."""
    from chime_core.engine.model import LearnedModel

    layout = SpaceLayout(
        [Space("push", "primitive", (-1,), (1,))],
        [Space("thing", "observable", (0,), (1,)), Space("reward", "observable", (0,), (1,))],
    )
    data = Dataset(layout)
    rows = [((0.2, 0.0), (0.3, 0.5)), ((0.3, 0.5), (0.3, 0.5)), ((0.3, 0.5), (0.3, 1.0)), ((0.3, 1.0), (0.4, 1.0))]
    for before, after in rows:
        data.append("push", np.array([0.5]), np.array(before), np.array(after))
    added = []
    inverse = SimpleNamespace(add=lambda p, o, c: added.append((p, o)))
    model = LearnedModel(ModelStructure("reward", "thing"), inverse, interest=None, created_at=0)
    model.sync(data)
    policies, outcomes = added[0]
    np.testing.assert_allclose(outcomes[:, 0], [0.5, 0.0, 0.0])  # rows 0, 1 and 3; row 2 left out
    np.testing.assert_allclose(policies[:, 0], [0.1, 0.0, 0.1])
    # a primitive policy's rows are all its executions
    pushed = LearnedModel(ModelStructure("reward", "push"), inverse, interest=None, created_at=0)
    pushed.sync(data)
    assert len(added[1][1]) == 4
