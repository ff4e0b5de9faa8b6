"""``chime explain``: every miss of a deliberately broken run gets the rule that decided it.

Broken on purpose: too few iterations for the room's pushes and its reward;
a world where no action changes anything; and a truth declared backwards, so
that the declared model would close a cycle with the one the learner built.
"""

from __future__ import annotations

import json
import pickle
from types import SimpleNamespace

import numpy as np
import pytest
from pydantic import BaseModel, ConfigDict

from chime_core.cli import main
from chime_core.engine.hierarchy.diagnosis import Rule, diagnose
from chime_core.experiment.compose import build_learner
from chime_core.experiment.explain import explain_learner
from chime_core.hookspecs import hookimpl
from chime_core.interfaces import Environment, GroundTruth, TrueEdge
from chime_core.registry import load_registry
from chime_core.spaces import Space
from chime_core.spec import validate_spec


class NoParams(BaseModel):
    model_config = ConfigDict(extra="forbid")


class _Toy(Environment):
    """A cart on a line, a lamp at half its position, a noise observable; a motor and a useless primitive."""

    def __init__(self, params=None):
        self._prims = (Space("motor", "primitive", (-1,), (1,)), Space("dummy", "primitive", (-1,), (1,)))
        self._obs = (Space("cart", "observable", (-1,), (1,)), Space("lamp", "observable", (-1,), (1,)),
                     Space("noise", "observable", (0,), (1,)))

    primitive_spaces = property(lambda self: self._prims)
    observable_spaces = property(lambda self: self._obs)

    def reset(self, seed):
        self._rng = np.random.default_rng(seed)
        self._x, self._lamp, self._noise = 0.0, 0.0, 0.5
        return self.observe()

    def observe(self):
        return np.array([self._x, self._lamp, self._noise])

    def get_state(self):
        return (self._x, self._lamp, self._noise, self._rng.bit_generator.state)

    def set_state(self, state):
        self._x, self._lamp, self._noise, rng = state
        self._rng = np.random.default_rng()
        self._rng.bit_generator.state = rng


class LampWorld(_Toy):
    """motor moves the cart; the lamp follows the cart in the same step: motor -> cart -> lamp."""

    def step(self, primitive, value):
        if primitive == "motor":
            self._x = float(np.clip(self._x + 0.1 * value[0], -1, 1))
            self._lamp = 0.5 * self._x
        self._noise = float(self._rng.uniform())
        return self.observe()


class DeadWorld(_Toy):
    """Nothing the learner does changes anything: the cart drifts by itself, the lamp stays dark."""

    def step(self, primitive, value):
        self._x = float(np.clip(self._x + self._rng.normal(0.0, 0.05), -1, 1))
        self._noise = float(self._rng.uniform())
        return self.observe()


@hookimpl
def chime_register(registry):
    registry.add("environment", "lamp_world", LampWorld, params=NoParams)
    registry.add("environment", "dead_world", DeadWorld, params=NoParams)


@pytest.fixture(scope="module")
def registry():
    reg = load_registry(plugins={"toy": SimpleNamespace(chime_register=chime_register)})
    needed = {("competence", "knn_gain"), ("interest", "sagg_riac"), ("inverse_model", "knn")}
    if not needed <= {(c.kind, c.name) for c in reg.components()}:
        pytest.skip("first-party components missing")
    return reg


def _learn(registry, world, iterations, seed=1):
    spec = validate_spec({"seed": seed, "iterations": iterations, "environment": {"type": world},
                          "learner": {"hierarchy": {"every": 25}}}, registry)
    learner = build_learner(spec, registry)
    learner.run()
    return learner


@pytest.fixture(scope="module")
def lamp_learner(registry):
    return _learn(registry, "lamp_world", 600, seed=2)


def _by_outcome(diagnosis):
    return {entry.outcome: entry for entry in diagnosis.outcomes}


def test_a_world_where_nothing_is_controllable_says_why_for_every_observable(registry):
    learner = _learn(registry, "dead_world", 400)
    assert not learner.hierarchy.models
    diagnosis = explain_learner(learner)
    entries = _by_outcome(diagnosis)
    assert diagnosis.exact is None and not diagnosis.models
    assert set(entries) == {"cart", "lamp", "noise"}
    assert entries["lamp"].rule == Rule.NEVER_CHANGED and "never changed in 400 rows" in entries["lamp"].reason
    for name in ("cart", "noise"):  # they change on every row, but no policy explains it
        entry = entries[name]
        assert entry.changes >= 390
        assert entry.rule in (Rule.SCREEN, Rule.FLOOR), entry
        assert entry.screen and {policy for policy, _ in entry.screen} == {"motor", "dummy"}
        assert entry.candidates and all(c.verdict != "passes" for c in entry.candidates)
        if entry.rule == Rule.SCREEN:
            assert all(score <= entry.screen_threshold for _, score in entry.screen)


def test_too_few_iterations_name_the_events_seen_against_those_needed(registry):
    learner = _learn(registry, "lamp_world", 30)
    entries = _by_outcome(explain_learner(learner))
    cart = entries["cart"]
    assert cart.situation == "no model"
    assert cart.rule == Rule.FEW_CHANGES and cart.changes < cart.min_events
    assert f"changed on {cart.changes} of 30 rows" in cart.reason and f"needs {cart.min_events}" in cart.reason


def test_a_declared_model_that_would_close_a_cycle_is_blamed_on_the_no_cycle_rule(lamp_learner):
    models = lamp_learner.hierarchy.models
    lamp = models["lamp"].structure
    assert models["cart"].structure.policy == "motor"
    assert "cart" in {lamp.policy, *(c.space for c in lamp.contexts)}  # lamp <- motor | cart, in this run
    backwards = GroundTruth(edges=(TrueEdge("cart", ("lamp",)), TrueEdge("lamp", ("motor",))),
                            distractors=frozenset({"noise", "dummy"}))
    diagnosis = diagnose(lamp_learner.updater, lamp_learner.dataset, lamp_learner.hierarchy, lamp_learner.events,
                         lamp_learner.iteration, backwards)
    entries = _by_outcome(diagnosis)
    assert diagnosis.exact is False
    cart = entries["cart"]
    assert cart.situation == "not the declared model" and cart.model == models["cart"].structure.label
    assert cart.rule == Rule.NO_CYCLE
    assert "cart -> lamp -> cart" in cart.reason or "lamp -> cart -> lamp" in cart.reason
    assert any(line.split(": ")[1].startswith("create cart <- motor") for line in cart.history)
    assert "lamp" not in entries  # lamp <- motor is as declared


def test_the_diagnosis_changes_nothing_and_repeats_itself(lamp_learner):
    before = pickle.dumps(lamp_learner.updater)
    truth = GroundTruth(edges=(TrueEdge("cart", ("dummy",)),))
    first = diagnose(lamp_learner.updater, lamp_learner.dataset, lamp_learner.hierarchy, lamp_learner.events,
                     lamp_learner.iteration, truth)
    second = diagnose(lamp_learner.updater, lamp_learner.dataset, lamp_learner.hierarchy, lamp_learner.events,
                      lamp_learner.iteration, truth)
    assert pickle.dumps(lamp_learner.updater) == before
    assert first == second
    cart = _by_outcome(first)["cart"]
    assert cart.situation == "not the declared model"
    assert cart.candidates and cart.candidates[0].structure.startswith("cart <- dummy")
    assert cart.rule in (Rule.FLOOR, Rule.SWAP, Rule.FEW_EVENTS), cart
    json.dumps(first.as_dict())  # plain data


@pytest.mark.slow
def test_chime_explain_on_a_room_run_cut_short(tmp_path, capsys):
    registry = load_registry()
    if ("environment", "room") not in {(c.kind, c.name) for c in registry.components()}:
        pytest.skip("room environment not installed")
    run = tmp_path / "short"
    assert main(["run", "specs/paper-chime.yaml", "--set", "iterations=600", "--set", "evaluation.every=0",
                 "--no-progress", "-o", str(run)]) == 0
    capsys.readouterr()
    assert main(["explain", str(run)]) == 0
    text = capsys.readouterr().out
    assert "ground truth: NOT EXACT" in text
    assert "r_spots: no model" in text
    assert "94 observables without a model, as they should be" in text
    assert main(["explain", str(run), "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    entries = {e["outcome"]: e for e in data["outcomes"]}
    assert set(entries) == {"object1", "object2", "r_spots"}
    for entry in entries.values():  # each with the rule that stopped it and the figures behind it
        assert entry["rule"] in (Rule.FEW_CHANGES, Rule.NEVER_CHANGED, Rule.SCREEN, Rule.FLOOR, Rule.FEW_EVENTS,
                                 Rule.NULL, Rule.PENDING), entry
        if entry["rule"] == Rule.FEW_CHANGES:
            assert entry["changes"] < entry["min_events"]
    assert entries["r_spots"]["rule"] == Rule.NEVER_CHANGED


def test_chime_explain_refuses_a_folder_that_is_not_a_finished_run(tmp_path, capsys):
    assert main(["explain", str(tmp_path)]) == 2
    assert "is not a run folder" in capsys.readouterr().err
