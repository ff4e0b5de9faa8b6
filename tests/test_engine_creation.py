"""When the hierarchy update creates a model for an outcome that changes rarely (a reward).

Such an outcome needs ``min_events`` changes before any candidate can pass.
What is news about it is a change, not a row: the model must come at the
first update that has enough changes, not after D grew by another tenth.
"""

import numpy as np

from chime_core.engine.config import HierarchyConfig
from chime_core.engine.dataset import Dataset
from chime_core.engine.hierarchy import Hierarchy, HierarchyUpdater
from chime_core.engine.layout import SpaceLayout
from chime_core.registry import load_registry
from chime_core.spaces import Space

EVERY = 50


def _lamp_rows(n_rows: int, flips: set[int], rng: np.random.Generator):
    """A switch that toggles a lamp when pressed hard (only on ``flips`` rows), a useless knob,
    and a white-noise observable; yields (primitive, command, before, after)."""
    lamp = 0.0
    for row in range(n_rows):
        noise = rng.uniform(0, 1)
        if row % 2:
            yield "knob", rng.uniform(-1, 1, 1), np.array([lamp, noise]), np.array([lamp, rng.uniform(0, 1)])
            continue
        press = rng.uniform(0.9, 1.0) if row in flips else rng.uniform(-1.0, 0.8)
        after = 1.0 - lamp if press > 0.9 else lamp
        yield "switch", np.array([press]), np.array([lamp, noise]), np.array([after, rng.uniform(0, 1)])
        lamp = after


def test_a_rare_outcome_gets_its_model_at_the_first_update_with_enough_changes():
    layout = SpaceLayout(
        [Space("switch", "primitive", (-1,), (1,)), Space("knob", "primitive", (-1,), (1,))],
        [Space("lamp", "observable", (0,), (1,)), Space("noise", "observable", (0,), (1,))],
    )
    rng = np.random.default_rng(0)
    # 6 early changes, then none for 1,600 rows, then 14 more within 100 rows: the 20th at row 2,054
    flips = set(range(100, 220, 20)) | set(range(1950, 2062, 8)) | set(range(2400, 3000, 40))
    twentieth = sorted(flips)[19]
    data, hierarchy = Dataset(layout), Hierarchy()
    competence = load_registry().build("competence", "knn_gain", None)
    updater = HierarchyUpdater(HierarchyConfig(every=EVERY), competence, np.random.default_rng(1))
    created = {}

    def build(structure, created_at, previous=None):
        created.setdefault(structure.outcome, (created_at, structure.label))
        return _Model(structure)

    for row, (prim, command, before, after) in enumerate(_lamp_rows(3000, flips, rng), start=1):
        data.append(prim, command, before, after)
        if row % EVERY == 0:
            updater.update(row, data, hierarchy, build)
        if "lamp" in created:
            break
    assert "lamp" in created, "the lamp model was never created"
    at, label = created["lamp"]
    assert label.startswith("lamp <- switch")
    assert "noise" not in created  # white noise explains nothing and is explained by nothing
    # the first update after the 20th change, not the next 10 % of D (about 200 rows later)
    assert twentieth < at <= twentieth + EVERY, (twentieth, at)


class _Model:
    """What the updater needs of a model in H: its structure."""

    def __init__(self, structure):
        self.structure = structure
        self.created_at = 0
