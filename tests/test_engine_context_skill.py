"""Contexts are judged by the skill of the whole model, policies by the gain over the context alone.

Goal-directed pushes drive the robot towards the object, so in D the robot's
motion follows from the object's offset, and that offset alone already
predicts much of the push. The gain over the context-only baseline subtracts
exactly that, and so ranks a stand-in context (another object's offset,
which tells where this object lies only up to a shift) above the right one.
"""

import numpy as np

from chime_core.engine.config import HierarchyConfig, StatisticsConfig
from chime_core.engine.dataset import Dataset
from chime_core.engine.hierarchy import Hierarchy, HierarchyUpdater
from chime_core.engine.hierarchy.events import REPLACE_CONTEXT
from chime_core.engine.layout import SpaceLayout
from chime_core.engine.model import ContextRef, ModelStructure
from chime_core.registry import load_registry
from chime_core.spaces import Space


def _goal_directed_pushes(n: int = 2000, seed: int = 0) -> Dataset:
    """A robot moves; within 0.2 of the object (``offset``) a move towards it pushes the object
    along the contact normal. 80 % of the moves head for the object. ``other_offset`` is the
    offset of another object, which lies at a shift from this one that changes every 10 rows."""
    layout = SpaceLayout(
        [Space("move", "primitive", (-1, -1), (1, 1))],
        [Space("object", "observable", (-1, -1), (1, 1)), Space("offset", "observable", (-1, -1), (1, 1)),
         Space("other_offset", "observable", (-2, -2), (2, 2))],
    )
    data = Dataset(layout)
    rng = np.random.default_rng(seed)
    for i in range(n):
        if i % 10 == 0:
            shift = rng.uniform(-0.1, 0.1, 2)
        offset = rng.uniform(-0.3, 0.3, 2)
        distance = np.linalg.norm(offset)
        move = rng.uniform(-1, 1, 2)
        if rng.random() < 0.8:  # goal-directed: towards the object
            move = np.clip(offset / distance * rng.uniform(0.2, 1) + rng.normal(0, 0.2, 2), -1, 1)
        before = np.concatenate([rng.uniform(-0.5, 0.5, 2), offset, offset + shift])
        after = before.copy()
        if distance < 0.2 and move @ offset > 0:
            after[0:2] += 0.2 * (move @ offset / distance) * offset / distance
        data.append("move", move, before, after)
    return data


def _updater() -> HierarchyUpdater:
    return HierarchyUpdater(HierarchyConfig(statistics=StatisticsConfig(min_events=10)),
                            load_registry().build("competence", "knn_gain"), np.random.default_rng(0))


def test_the_gain_prefers_a_stand_in_context_where_the_skill_prefers_the_right_one():
    data = _goal_directed_pushes()
    updater = _updater()
    own = ModelStructure("object", "move", (ContextRef("offset"),))
    stand_in = own.with_contexts((ContextRef("other_offset"),))
    with updater.decision():
        gains = [updater.evaluate(s, data)[0] for s in (own, stand_in)]
        skills = [updater.skill(s, data) for s in (own, stand_in)]
    assert gains[1] > gains[0], gains  # the failure the gain makes
    assert skills[0] > skills[1] + 0.2, skills


def test_refinement_replaces_a_stand_in_context_with_the_right_one():
    data = _goal_directed_pushes()
    updater = _updater()
    hierarchy = Hierarchy()
    stand_in = ModelStructure("object", "move", (ContextRef("other_offset"),))
    with updater.decision():
        replaced = updater.contexts.replaced(stand_in, updater.skill(stand_in, data), data, hierarchy, ["offset"])
    assert replaced is not None
    assert replaced.structure.contexts == (ContextRef("offset"),) and replaced.action == REPLACE_CONTEXT
