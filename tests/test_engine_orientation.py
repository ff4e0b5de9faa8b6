"""Two observables that change in the same step and determine each other: the edge between them is
turned the way their common policy says, not left as the first model built had it.

The world: an agent moved by a 2-D displacement; ending a step on pad A sets a switch on, on pad B
off; a lamp moves half-way to the switch's level in the same step, so it keeps changing after the
switch stopped. The lamp's change given its level tells the switch's new value exactly, and the
switch's tells the lamp's: one-step data score both orientations close to exact.
"""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest
from pydantic import BaseModel, ConfigDict

from chime_core.engine.config import HierarchyConfig
from chime_core.engine.dataset import Dataset
from chime_core.engine.hierarchy import Hierarchy, HierarchyUpdater
from chime_core.engine.layout import SpaceLayout
from chime_core.engine.model import ContextRef, ModelStructure
from chime_core.experiment.compose import build_learner
from chime_core.hookspecs import hookimpl
from chime_core.interfaces import Environment, GroundTruth, TrueEdge
from chime_core.registry import load_registry
from chime_core.spaces import Space
from chime_core.spec import validate_spec

PAD_ON, PAD_OFF, PAD_RADIUS, STEP, FOLLOW = (0.2, 0.5), (0.8, 0.5), 0.12, 0.15, 0.5


class SwitchParams(BaseModel):
    model_config = ConfigDict(extra="forbid")


class SwitchWorld(Environment):
    """agent <- move; switch <- agent (or the move it restates); lamp <- switch; 4 noises, 2 dummies."""

    def __init__(self, params=None):
        self._prims = (Space("move", "primitive", (-1, -1), (1, 1)),
                       *(Space(f"dummy{i}", "primitive", (-1,), (1,)) for i in range(2)))
        self._obs = (Space("agent", "observable", (0, 0), (1, 1)), Space("switch", "observable", (0,), (1,)),
                     Space("lamp", "observable", (0,), (1,)),
                     *(Space(f"noise{i}", "observable", (0,), (1,)) for i in range(4)))

    primitive_spaces = property(lambda self: self._prims)
    observable_spaces = property(lambda self: self._obs)

    def reset(self, seed):
        self._rng = np.random.default_rng(seed)
        self._agent, self._switch, self._lamp = np.array([0.5, 0.5]), 0.0, 0.0
        self._noise = self._rng.uniform(size=4)
        return self.observe()

    def observe(self):
        return np.concatenate([self._agent, [self._switch, self._lamp], self._noise])

    def step(self, primitive, value):
        if primitive == "move":
            self._agent = np.clip(self._agent + STEP * np.asarray(value), 0.0, 1.0)
            if np.linalg.norm(self._agent - PAD_ON) < PAD_RADIUS:
                self._switch = 1.0
            elif np.linalg.norm(self._agent - PAD_OFF) < PAD_RADIUS:
                self._switch = 0.0
        self._lamp += FOLLOW * (self._switch - self._lamp)
        self._noise = self._rng.uniform(size=4)
        return self.observe()

    def get_state(self):
        return (self._agent.copy(), self._switch, self._lamp, self._noise.copy(), self._rng.bit_generator.state)

    def set_state(self, state):
        agent, self._switch, self._lamp, noise, rng = state
        self._agent, self._noise = agent.copy(), noise.copy()
        self._rng = np.random.default_rng()
        self._rng.bit_generator.state = rng

    def ground_truth(self):
        return GroundTruth(
            edges=(TrueEdge("agent", ("move",)), TrueEdge("switch", ("agent", "move")), TrueEdge("lamp", ("switch",))),
            distractors=frozenset({"dummy0", "dummy1", "noise0", "noise1", "noise2", "noise3"}))


@hookimpl
def chime_register(registry):
    registry.add("environment", "switch_world", SwitchWorld, params=SwitchParams)


@pytest.fixture(scope="module")
def registry():
    reg = load_registry(plugins={"toy": SimpleNamespace(chime_register=chime_register)})
    needed = {("competence", "knn_gain"), ("interest", "sagg_riac"), ("inverse_model", "knn")}
    if not needed <= {(c.kind, c.name) for c in reg.components()}:
        pytest.skip("first-party components missing")
    return reg


def _rows(n: int = 2000, seed: int = 0) -> Dataset:
    """The world's rows under moves toward a pad or at random (the agent, the switch and the lamp only)."""
    layout = SpaceLayout([Space("move", "primitive", (-1, -1), (1, 1))],
                         [Space("agent", "observable", (0, 0), (1, 1)), Space("switch", "observable", (0,), (1,)),
                          Space("lamp", "observable", (0,), (1,))])
    world, data, rng = SwitchWorld(), Dataset(layout), np.random.default_rng(seed)
    world.reset(seed)
    for _ in range(n):
        before = world.observe()[:4]
        pad = np.asarray(PAD_ON if rng.random() < 0.5 else PAD_OFF)
        aim = np.clip((pad - before[:2]) / STEP, -1, 1)
        value = aim if rng.random() < 0.5 else rng.uniform(-1, 1, 2)
        after = world.step("move", value)[:4]
        data.append("move", value, before, after)
    return data


def test_the_reversed_edge_is_turned_and_both_models_change_at_once(registry):
    data = _rows()
    competence = registry.build("competence", "knn_gain")
    updater = HierarchyUpdater(HierarchyConfig(), competence, np.random.default_rng(0))
    hierarchy = Hierarchy()
    lamp = ModelStructure("lamp", "move", (ContextRef("agent"), ContextRef("lamp")))
    switch = ModelStructure("switch", "lamp", (ContextRef("lamp"),))  # what a run that built the lamp first kept
    for s in (lamp, switch):
        hierarchy.models[s.outcome] = SimpleNamespace(structure=s, created_at=0)
    with updater.decision():
        base = updater.evaluate(switch, data).gain
        reversal = updater.orientation.reversal(switch, base, data, hierarchy)
        assert reversal is not None
        assert reversal.downstream.structure.outcome == "switch" and reversal.downstream.structure.policy == "move"
        assert reversal.upstream.structure.outcome == "lamp" and reversal.upstream.structure.policy == "switch"
        # and once turned, the pair stays: the lamp's model is not reversed back
        turned = Hierarchy()
        for s in (reversal.downstream.structure, reversal.upstream.structure):
            turned.models[s.outcome] = SimpleNamespace(structure=s, created_at=0)
        lamp_now = reversal.upstream.structure
        assert updater.orientation.reversal(lamp_now, updater.evaluate(lamp_now, data).gain, data, turned) is None


@pytest.mark.slow
@pytest.mark.parametrize("seed", [0, 3])
def test_the_learner_ends_with_the_lamp_on_the_switch(registry, seed):
    spec = validate_spec({"seed": seed, "iterations": 2000, "environment": {"type": "switch_world"},
                          "inverse_model": {"type": "knn", "k": 5, "mode": "nearest", "inverse_context_weight": 0.2},
                          "interest": {"type": "sagg_riac", "progress_noise": 2}}, registry)
    learner = build_learner(spec, registry)
    learner.run()
    models = {o: m.structure for o, m in learner.hierarchy.models.items()}
    assert models["lamp"].policy == "switch", models["lamp"].label
    assert models["switch"].policy in ("agent", "move"), models["switch"].label
    used = {s.policy for s in models.values()} | {c.space for s in models.values() for c in s.contexts}
    assert not used & SwitchWorld().ground_truth().distractors



def test_a_restatement_goes_back_to_its_source_only_where_the_source_explains_about_as_well(registry, monkeypatch):
    """A restatement carries nothing its source does not, so the source scores about as well; a policy
    that beats its "source" by more than a deeper policy must is no restatement and keeps its place."""
    data = _rows()
    updater = HierarchyUpdater(HierarchyConfig(), registry.build("competence", "knn_gain"), np.random.default_rng(0))
    hierarchy = Hierarchy()
    switch = ModelStructure("switch", "agent", (ContextRef("agent"), ContextRef("switch")))
    lamp = ModelStructure("lamp", "switch", (ContextRef("lamp"), ContextRef("switch")))
    for s in (ModelStructure("agent", "move", (ContextRef("agent"),)), switch, lamp):
        hierarchy.models[s.outcome] = SimpleNamespace(structure=s, created_at=0)
    # the verdicts, forced: the switch's change restating the move (as it does away from the walls), and a
    # degenerate one, the lamp's policy at rest on most rows where the lamp moved "restating" the move
    cases = {switch: switch.with_policy("move"),
             lamp: ModelStructure("lamp", "move", (ContextRef("agent"), ContextRef("lamp")))}
    for current, source in cases.items():
        monkeypatch.setattr(updater.proxies, "proxy_source", lambda *a, _source=source: _source)
        with updater.decision():
            base, source_gain = updater.evaluate(current, data).gain, updater.evaluate(source, data)
            assert updater.evaluator.accepts(*source_gain)  # the source passes creation's test in both
            back = updater.refinement._back_to_source(current, base, data, hierarchy)
        if current is switch:
            assert source_gain.gain >= base - 0.1 * base and back is not None and back.structure == source
        else:
            assert source_gain.gain < 0.6 * base and back is None, (base, source_gain)
