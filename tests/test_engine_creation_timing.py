"""A rare outcome's model is tried again as soon as its evidence grows, not only D.

The reward of the room changes on ~1 row in 50. Its creation needs
``min_events`` changes; a failed attempt used to wait for 10 % more rows of
D, about 250 iterations at 2,300, though each new change is new evidence.
"""

from types import SimpleNamespace

import numpy as np

from chime_core.engine.config import HierarchyConfig, StatisticsConfig
from chime_core.engine.dataset import Dataset
from chime_core.engine.hierarchy import Hierarchy, HierarchyUpdater
from chime_core.engine.layout import SpaceLayout
from chime_core.registry import load_registry
from chime_core.spaces import Space


class _Switch:
    """A light that a press of more than 0.8 turns on and one of less than -0.8 turns off;
    a second primitive does nothing. 30 % of the rows are presses, so the light changes rarely."""

    def __init__(self, seed: int = 0):
        layout = SpaceLayout([Space("press", "primitive", (-1,), (1,)), Space("wait", "primitive", (-1,), (1,))],
                             [Space("light", "observable", (0,), (1,))])
        self.data, self.rng, self.light = Dataset(layout), np.random.default_rng(seed), 0.0
        self.changes = 0  # rows where the light changed, counted as they are made

    def run_until(self, changes: int) -> None:
        while self.changes < changes:
            if self.rng.random() < 0.3:
                v = self.rng.uniform(-1, 1)
                after = 1.0 if v > 0.8 else 0.0 if v < -0.8 else self.light
                self.data.append("press", np.array([v]), np.array([self.light]), np.array([after]))
                self.changes += after != self.light
                self.light = after
            else:
                self.data.append("wait", self.rng.uniform(-1, 1, 1), np.array([self.light]), np.array([self.light]))


def _build(structure, created_at, previous=None):
    return SimpleNamespace(structure=structure, created_at=created_at)


def test_a_rare_outcome_gets_its_model_once_its_changes_suffice_not_after_ten_percent_more_rows():
    world = _Switch()
    updater = HierarchyUpdater(HierarchyConfig(statistics=StatisticsConfig(min_events=20)),
                               load_registry().build("competence", "knn_gain"), np.random.default_rng(0))
    hierarchy = Hierarchy()
    world.run_until(19)
    assert updater.update(len(world.data), world.data, hierarchy, _build) == []
    rows_then = len(world.data)
    world.run_until(21)
    assert len(world.data) < 1.1 * rows_then + 50  # the old rule would still be waiting
    events = updater.update(len(world.data), world.data, hierarchy, _build)
    assert [(e.action, e.model) for e in events] == [("create", "light <- press | light")]


def test_a_failed_creation_is_tried_again_after_ten_percent_more_changes():
    world = _Switch(seed=1)
    # a floor no gain reaches on these rows: every attempt fails, and is recorded
    updater = HierarchyUpdater(HierarchyConfig(beta=1.0, statistics=StatisticsConfig(min_events=20)),
                               load_registry().build("competence", "knn_gain"), np.random.default_rng(0))
    world.run_until(20)
    assert updater.update(len(world.data), world.data, Hierarchy(), _build) == []
    tried = updater.retries.last_failure("light")
    assert tried == (len(world.data), 20)
    world.run_until(21)
    updater.update(len(world.data), world.data, Hierarchy(), _build)
    assert updater.retries.last_failure("light") == tried  # one more change of 20: not yet
    world.run_until(22)
    updater.update(len(world.data), world.data, Hierarchy(), _build)
    assert updater.retries.last_failure("light") == (len(world.data), 22)
