"""A testbench copy of a k-NN inverse model acts from where the outcome's own value stands.

Two examples made the same change of a stick: one from where the stick lies now, one from elsewhere.
With the context counting a fifth as much as the outcome, the look-up answers with the example whose
change is nearer to the goal, wherever it was made; the held copy answers with the one made from here.
A copy of a model of changes also answers a change with an example that made one.
"""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np

from chime_core.engine.exploiting_copy import holding_own_values
from chime_core.engine.hierarchy import Hierarchy
from chime_core.engine.layout import SpaceLayout
from chime_core.engine.model import ContextRef, LearnedModel, ModelStructure
from chime_core.spaces import Space
from chime_plugins_sklearn import KnnInverseModel, KnnParams


def _two_examples() -> KnnInverseModel:
    """Context columns: (hand, stick). Example 0 moved the stick by 0.10 from stick 0.3 (elsewhere), with
    policy 0.2; example 1 by 0.16 from stick 0.1 (where it lies now), with policy 0.7."""
    model = KnnInverseModel(KnnParams(k=1, mode="nearest", context_weight=1.0, inverse_context_weight=0.2),
                            policy_dim=1, outcome_dim=1, context_dim=2, rng=np.random.default_rng(0))
    model.add(np.array([[0.2], [0.7]]), np.array([[0.10], [0.16]]), np.array([[0.5, 0.3], [0.5, 0.1]]))
    return model


def test_the_held_copy_answers_with_the_example_made_from_the_outcomes_own_value():
    model = _two_examples()
    goal, here = np.array([0.10]), np.array([0.5, 0.1])
    assert model.predict(goal, here).policy[0] == 0.2  # the nearer change, made elsewhere
    held = model.holding((1,))
    assert held.predict(goal, here).policy[0] == 0.7  # made from where the stick lies now
    policies, contexts = np.array([[0.2], [0.4]]), np.array([[0.5, 0.3], [0.2, 0.6]])
    np.testing.assert_array_equal(held.forward(policies, contexts), model.forward(policies, contexts))
    assert model.predict(goal, here).policy[0] == 0.2  # the original is as it was
    held.add(np.array([[0.9]]), np.array([[0.10]]), np.array([[0.5, 0.1]]))
    assert held.n_samples == 3 and model.n_samples == 2  # the copy's data are its own
    assert held.predict(goal, here).policy[0] == 0.9


def test_no_copy_when_the_look_up_already_counts_the_context_in_full_or_nothing_is_held():
    model = KnnInverseModel(KnnParams(context_weight=1.0, inverse_context_weight=1.0), policy_dim=1,
                            outcome_dim=1, context_dim=2, rng=np.random.default_rng(0))
    assert model.holding((1,)) is None
    assert _two_examples().holding(()) is None
    assert _two_examples().holding((), changes=True) is None


def _a_still_stick() -> KnnInverseModel:
    """Context columns: (hand, stick). From stick 0.1 (where it lies now), example 0 (policy 0.2) left it
    where it was; example 1 (policy 0.7) moved it by 0.3. From stick 0.4, example 2 (policy 0.5) left it."""
    model = KnnInverseModel(KnnParams(k=1, mode="nearest", context_weight=1.0, inverse_context_weight=0.2),
                            policy_dim=1, outcome_dim=1, context_dim=2, rng=np.random.default_rng(0))
    model.add(np.array([[0.2], [0.7], [0.5]]), np.array([[0.0], [0.3], [0.0]]),
              np.array([[0.5, 0.1], [0.5, 0.1], [0.5, 0.4]]))
    return model


def test_a_copy_of_a_change_model_answers_a_change_with_an_example_that_made_one():
    model = _a_still_stick()
    goal, here = np.array([0.12]), np.array([0.5, 0.1])
    kept = model.holding((1,))
    assert kept.predict(goal, here).policy[0] == 0.2  # the nearest change, none, made from here
    moving = model.holding((1,), changes=True)
    assert moving.predict(goal, here).policy[0] == 0.7  # the nearest that moved the stick
    assert moving.predict(np.array([0.0]), here).policy[0] == 0.2  # asked to keep it still: a still example
    there = np.array([0.5, 0.38])  # example 2 (made from 0.4) is nearest, but moved nothing
    assert kept.predict(np.array([0.05]), there).policy[0] == 0.5
    assert moving.predict(np.array([0.05]), there).policy[0] == 0.7
    only_still = KnnInverseModel(KnnParams(k=1, mode="nearest", context_weight=1.0, inverse_context_weight=0.2),
                                 policy_dim=1, outcome_dim=1, context_dim=1, rng=np.random.default_rng(0))
    only_still.add(np.array([[0.2]]), np.array([[0.0]]), np.array([[0.1]]))
    assert only_still.holding((0,), changes=True).predict(goal, np.array([0.1])).policy[0] == 0.2  # no other


def test_the_testbench_holds_the_outcomes_own_value_of_each_model_that_sees_it():
    layout = SpaceLayout([Space("arm", "primitive", (0,), (1,))],
                         [Space("hand", "observable", (0,), (1,)), Space("stick", "observable", (0, 0), (1, 1))])
    stick = LearnedModel(ModelStructure("stick", "hand", (ContextRef("hand"), ContextRef("stick"))),
                         SimpleNamespace(holding=lambda columns, changes, near: ("held", columns, changes, near)), None,
                         created_at=100)
    hand = LearnedModel(ModelStructure("hand", "arm"), SimpleNamespace(holding=None), None, created_at=50)
    hierarchy = Hierarchy()
    hierarchy.models = {"hand": hand, "stick": stick}
    hierarchy.gains = {"hand": 0.9, "stick": 0.4}
    held = holding_own_values(hierarchy, layout, near=0.08)
    assert held.models["hand"] is hand  # no own value among its contexts
    assert held.models["stick"].inverse == ("held", (1, 2), True, 0.08)  # the stick's two columns, after the hand's
    assert hierarchy.models["stick"] is stick and held.gains == hierarchy.gains


def test_a_copy_of_a_change_model_keys_examples_by_where_they_left_the_outcome():
    """Stick at 0.5, goal +0.2. Example 0 brought it from 0.4 to here (policy 0.3); example 1 took it from
    0.62 to 0.72 (policy 0.8). By their changes, example 0 is nearer (half-way to the goal, from about
    here); by where each ended, example 1 is: it left the stick next to the target."""
    model = KnnInverseModel(KnnParams(k=1, mode="nearest", context_weight=1.0, inverse_context_weight=0.2),
                            policy_dim=1, outcome_dim=1, context_dim=2, rng=np.random.default_rng(0))
    model.add(np.array([[0.3], [0.8]]), np.array([[0.1], [0.1]]), np.array([[0.5, 0.4], [0.5, 0.62]]))
    goal, here = np.array([0.2]), np.array([0.5, 0.5])
    assert model.holding((1,)).predict(goal, here).policy[0] == 0.3
    ended = model.holding((1,), changes=True)
    assert ended.predict(goal, here).policy[0] == 0.8
    ended.add(np.array([[0.6]]), np.array([[0.19]]), np.array([[0.5, 0.5]]))  # from here to 0.69: keyed alike
    assert ended.predict(goal, here).policy[0] == 0.6


def _a_held_stick(k: int = 1) -> KnnInverseModel:
    """A stick that moves by half the hand's move (policy), from hands near 0.5 and sticks near 0.3: context
    columns (hand, stick), 30 examples on a grid; ``k`` the model's neighbours."""
    model = KnnInverseModel(KnnParams(k=k, mode="nearest", context_weight=1.0, inverse_context_weight=0.2),
                            policy_dim=1, outcome_dim=1, context_dim=2, rng=np.random.default_rng(0))
    moves = np.linspace(-0.2, 0.2, 10)
    policies = np.tile(moves, 3)[:, None]
    contexts = np.array([[0.5, 0.3 + d] for d in (0.0, 0.01, 0.02) for _ in moves])
    model.add(policies, 0.5 * policies, contexts)
    return model


def test_a_copy_corrects_to_here_an_example_made_near_here_and_reenacts_one_made_far():
    model = _a_held_stick()
    near = model.holding((1,), changes=True, near=0.08)
    here = np.array([0.53, 0.33])  # 0.03 from the examples' hand and stick
    answer = near.predict(np.array([0.07]), here)
    assert abs(answer.policy[0] - 0.14) < 1e-4  # half of it moves the stick: the local map solved for the goal
    np.testing.assert_array_equal(answer.source_context, here)  # its evidence is the context now
    plain = model.holding((1,), changes=True)
    assert plain.predict(np.array([0.07]), here).source_context[1] != here[1]  # re-enacted: reach its context
    far = np.array([0.7, 0.33])  # the hand 0.2 from every example: re-enact it, its context reached first
    assert near.predict(np.array([0.07]), far).source_context[0] == 0.5


def test_a_correction_is_fitted_over_examples_made_where_the_example_was_made():
    """The held stick's moves near hand 0.5, and beside them in the forward keys grasps made from a hand 0.09
    off (the stick jumps by 0.1 whatever the move), among the 20 nearest a fit takes: the correction of an
    example made near here fits the held moves only. Without enough examples made where the chosen one
    was, it is re-enacted."""
    model = _a_held_stick(k=20)
    moves = np.linspace(-0.2, 0.2, 10)
    model.add(moves[:, None], np.full((10, 1), 0.1), np.array([[0.59, 0.3] for _ in moves]))  # grasps
    near = model.holding((1,), changes=True, near=0.08)
    here = np.array([0.53, 0.33])
    answer = near.predict(np.array([0.07]), here)
    assert abs(answer.policy[0] - 0.14) < 1e-4  # the held moves' map, as without the grasps beside them
    lone = KnnInverseModel(KnnParams(k=1, mode="nearest", context_weight=1.0, inverse_context_weight=0.2),
                           policy_dim=1, outcome_dim=1, context_dim=2, rng=np.random.default_rng(0))
    lone.add(np.array([[0.1], [-0.1]]), np.array([[0.05], [-0.05]]), np.array([[0.5, 0.3], [0.5, 0.3]]))
    lone.add(moves[:, None], np.full((10, 1), 0.3), np.array([[0.7, 0.3] for _ in moves]))  # made 0.2 off
    answer = lone.holding((1,), changes=True, near=0.08).predict(np.array([0.07]), here)
    assert answer.policy[0] == 0.1 and answer.source_context[0] == 0.5  # re-enacted, its context reached first
