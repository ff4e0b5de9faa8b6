"""The engine learns: a toy world's chain is found bottom-up, distractors are ignored,
and a run is bit-for-bit reproducible across processes."""

import json
import subprocess
import sys
import textwrap
import warnings
from types import SimpleNamespace

import numpy as np
import pytest
from pydantic import BaseModel, ConfigDict

from chime_core.engine.execution import Executor
from chime_core.experiment.compose import build_learner
from chime_core.hookspecs import hookimpl
from chime_core.interfaces import Environment
from chime_core.registry import load_registry
from chime_core.spaces import Space
from chime_core.spec import validate_spec


class ChainParams(BaseModel):
    model_config = ConfigDict(extra="forbid")


class ChainWorld(Environment):
    """A cart moved by a motor; a lamp lit by the cart's motion; a noise and a constant.

    motor → cart (Δcart = 0.1·motor) → lamp (Δlamp = 0.5·Δcart), plus a
    useless primitive 'dummy', white noise and a constant: the learner must
    find motor → cart → lamp and nothing else.
    """

    def __init__(self, params=None):
        self._prims = (Space("motor", "primitive", (-1,), (1,)), Space("dummy", "primitive", (-1,), (1,)))
        self._obs = (
            Space("cart", "observable", (-1,), (1,)),
            Space("lamp", "observable", (-1,), (1,)),
            Space("noise", "observable", (0,), (1,)),
            Space("constant", "observable", (0.5,), (0.5,)),
        )

    primitive_spaces = property(lambda self: self._prims)
    observable_spaces = property(lambda self: self._obs)

    def reset(self, seed):
        self._rng = np.random.default_rng(seed)
        self._x, self._lamp, self._noise = 0.0, 0.0, 0.5
        return self.observe()

    def observe(self):
        return np.array([self._x, self._lamp, self._noise, 0.5])

    def step(self, primitive, value):
        if primitive == "motor":
            dx = float(np.clip(self._x + 0.1 * value[0], -1, 1)) - self._x
            self._x += dx
            self._lamp = float(np.clip(self._lamp + 0.5 * dx, -1, 1))
        self._noise = float(self._rng.uniform())
        return self.observe()

    def get_state(self):
        return (self._x, self._lamp, self._noise, self._rng.bit_generator.state)

    def set_state(self, state):
        self._x, self._lamp, self._noise, rng = state
        self._rng = np.random.default_rng()
        self._rng.bit_generator.state = rng


class ServoWorld(ChainWorld):
    """A position-controlled joint: the angle goes *to* the command (a servo), not *by* it."""

    def step(self, primitive, value):
        if primitive == "motor":
            self._x = float(np.clip(value[0] + self._rng.normal(0.0, 0.01), -1, 1))
            self._lamp = float(np.clip(0.5 * self._x, -1, 1))
        self._noise = float(self._rng.uniform())
        return self.observe()


@hookimpl
def chime_register(registry):
    registry.add("environment", "chain", ChainWorld, params=ChainParams)
    registry.add("environment", "servo", ServoWorld, params=ChainParams)


toy = SimpleNamespace(chime_register=chime_register)


@pytest.fixture(scope="module")
def registry():
    reg = load_registry(plugins={"toy": toy})
    needed = {("competence", "knn_gain"), ("interest", "sagg_riac"), ("inverse_model", "knn")}
    have = {(c.kind, c.name) for c in reg.components()}
    if not needed <= have:
        pytest.skip(f"first-party components missing: {sorted(needed - have)}")
    return reg


@pytest.mark.slow
def test_chain_is_found_bottom_up_and_distractors_ignored(registry):
    spec = validate_spec(
        {"seed": 3, "iterations": 1200, "environment": {"type": "chain"},
         "learner": {"hierarchy": {"every": 25}}},
        registry,
    )
    learner = build_learner(spec, registry)
    learner.run()
    models = {k: m.structure for k, m in learner.hierarchy.models.items()}
    assert set(models) == {"cart", "lamp"}, models
    assert models["cart"].policy == "motor"
    assert models["lamp"].policy in ("cart", "motor")
    used = {s.policy for s in models.values()} | {c.space for s in models.values() for c in s.contexts}
    assert not used & {"noise", "constant", "dummy"}
    created = [e.iteration for e in learner.events if e.action == "create"]
    assert created == sorted(created)
    # The cart model is competent at reaching requested positions.
    assert learner.hierarchy.models["cart"].recent_competence > 0.5


SCRIPT = textwrap.dedent(
    """
    import json, sys
    from chime_core.registry import load_registry
    from chime_core.spec import validate_spec
    from chime_core.experiment.compose import build_learner
    reg = load_registry()
    spec = validate_spec({"seed": 11, "iterations": 300,
                          "environment": {"type": "room", "preset": "paper", "reset_every": 25},
                          "learner": {"hierarchy": {"every": 50}}}, reg)
    learner = build_learner(spec, reg)
    learner.run()
    print(json.dumps({"events": [e.as_dict() for e in learner.events], "metrics": learner.metrics(),
                      "delta_sum": float(learner.dataset.column("delta_unit").sum())}))
    """
)


@pytest.mark.slow
def test_same_spec_and_seed_give_identical_history_in_two_processes():
    reg = load_registry()
    if ("environment", "room") not in {(c.kind, c.name) for c in reg.components()}:
        pytest.skip("room environment not installed")
    outs = [subprocess.run([sys.executable, "-c", SCRIPT], capture_output=True, text=True, check=True).stdout
            for _ in range(2)]
    first, second = (json.loads(o) for o in outs)
    assert first == second
    assert first["metrics"]["iteration"] == 300


@pytest.mark.slow
@pytest.mark.parametrize("start", ["reset", "current"])
def test_testbench_evaluation_never_changes_the_run(start):
    """Evaluating really executes goals — on copies: the run is the same with it on or off."""
    reg = load_registry()
    if ("environment", "room") not in {(c.kind, c.name) for c in reg.components()}:
        pytest.skip("room environment not installed")
    base = {
        "name": "eval-isolation", "seed": 3, "iterations": 700,
        "environment": {"type": "room", "preset": "paper"},
        "inverse_model": {"type": "knn", "mode": "nearest"},
        "learner": {"hierarchy": {"every": 50}, "execution": {"testing": {"step_budget": 10}}},
    }
    runs = {}
    for every in (0, 200):
        spec = validate_spec({**base, "evaluation": {"every": every, "goals": 4, "start": start}}, reg)
        learner = build_learner(spec, reg)
        learner.run()
        runs[every] = learner
    off, on = runs[0], runs[200]
    assert [e.as_dict() for e in off.events] == [e.as_dict() for e in on.events]
    for column in ("command", "before", "after"):
        np.testing.assert_array_equal(off.dataset.column(column), on.dataset.column(column))
    assert not off.evaluations
    assert [r["iteration"] for r in on.evaluations] == [0, 200, 400, 600, 700]
    robot = on.evaluations[-1]["models"]["robot"]
    assert robot["present"] and robot["goals"] == 4 and 0.0 <= robot["competence"] <= 1.0
    assert set(on.evaluations[-1]["models"]) == {"robot", "object1", "object2", "r_spots"}  # the room's truth


@pytest.mark.slow
def test_a_test_budget_longer_than_the_reset_period_is_reported_or_given_room():
    """The room resets every 10 steps; 20-primitive test cases are cut short (warned, counted)
    unless evaluation.environment switches the testbench's own reset off. The run is the same."""
    reg = load_registry()
    if ("environment", "room") not in {(c.kind, c.name) for c in reg.components()}:
        pytest.skip("room environment not installed")
    base = {"seed": 3, "iterations": 400, "environment": {"type": "room", "reset_every": 10},
            # a tolerance no pursuit meets, so every test case wants its whole budget
            "learner": {"hierarchy": {"every": 50}, "execution": {"testing": {"tolerance": 0.001, "step_budget": 20}}}}
    runs = {}
    for name, extra in (("cut", {}), ("free", {"environment": {"reset_every": 0}})):
        spec = validate_spec({**base, "evaluation": {"every": 400, "goals": 4, **extra}}, reg)
        learner = build_learner(spec, reg)
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            learner.run()
        runs[name] = learner, [str(w.message) for w in caught if "cut short" in str(w.message)]
    (cut, cut_warnings), (free, free_warnings) = runs["cut"], runs["free"]
    assert cut.evaluations[-1]["models"]["robot"]["interrupted"] > 0
    assert len(cut_warnings) == 1 and "reset_every: 0" in cut_warnings[0]
    assert free.evaluations[-1]["models"]["robot"]["interrupted"] == 0 and not free_warnings
    assert free.env.params.reset_every == 10 and free.testbench.env.params.reset_every == 0
    np.testing.assert_array_equal(cut.dataset.column("after"), free.dataset.column("after"))


def test_a_position_controlled_joint_gets_an_absolute_model_a_velocity_one_does_not(registry):
    """The change-of-outcome convention fits the cart; a servo's angle is the command itself."""
    found = {}
    for world in ("chain", "servo"):
        spec = validate_spec({"seed": 5, "iterations": 600, "environment": {"type": world},
                              "learner": {"hierarchy": {"every": 25}}, "evaluation": {"every": 0}}, registry)
        learner = build_learner(spec, registry)
        learner.run()
        found[world] = learner.hierarchy.models["cart"]
    assert not found["chain"].structure.absolute
    servo = found["servo"]
    assert servo.structure.absolute and servo.structure.policy == "motor"
    assert "(absolute)" in servo.structure.label and servo.structure.as_dict()["absolute"] is True
    # it reaches values in one command: ask for 0.8 from wherever the joint is
    learner.executor.budget = 5
    result = learner.executor.pursue(servo, np.array([0.9]))  # normalised: 0.8 in [-1, 1]
    assert abs(result.end[0] - 0.9) < 0.05 and result.steps <= 2


@pytest.mark.slow
def test_a_testbench_runs_its_cases_with_the_executor_class_it_is_given(small_room_learner):
    """``Testbench.executor_class`` lets a tool trace test cases (push_budget.py): same cases, same scores."""
    learner = small_room_learner
    commands = []

    class Counting(Executor):
        def execute_primitive(self, name, value):
            commands.append(name)
            super().execute_primitive(name, value)

    testbench = learner.testbench
    testbench.executor_class = Counting
    record, _ = learner.score(testbench)
    assert record == learner.evaluations[-1]
    assert commands and len(commands) <= 6 * 3 * len(testbench.tested(learner.hierarchy))
