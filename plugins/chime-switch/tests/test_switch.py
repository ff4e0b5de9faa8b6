"""Tests of the switch-and-lamp world: the conformance kit first, then the rules it cannot know."""

import json
from pathlib import Path

# ruff: noqa: E402 - numpy's floating point is pinned before numpy loads, as the ``chime`` command does
from chime_core.portable_simd import pin_numpy_simd

pin_numpy_simd()

# isort: split
import numpy as np
import pytest
from chime_switch import SwitchLampEnvironment, SwitchLampParams
from pydantic import ValidationError

from chime_core.errors import ChimeError
from chime_core.interfaces import BenchmarkEnvironment, DrawableEnvironment, ground_truth_of
from chime_core.testing import check_component, check_environment, parametrize_components

# 1. The contract, from CHIME's conformance kit ---------------------------------------


@pytest.mark.parametrize("params", [
    SwitchLampParams(),
    SwitchLampParams(wanderers=0, distractor_primitives=0, noise_observables=0, constant_observables=0),
    SwitchLampParams(lamp_rate=1.0, wanderers=3, wanderer_step=0.5, max_step=1.0),
])
def test_world_passes_the_environment_checks(params):
    check_environment(lambda: SwitchLampEnvironment(params), n_steps=60)


@pytest.mark.parametrize("component", parametrize_components(distribution="chime-switch"))
def test_registered_components_pass_the_kit(component):
    """What CHIME sees once the distribution is installed: entry point, registration, defaults."""
    check_component(component)


# 2. The rules ---------------------------------------------------------------------------


def _world(**params) -> SwitchLampEnvironment:
    env = SwitchLampEnvironment(SwitchLampParams(**params))
    env.reset(0)
    return env


def _walk_to(env: SwitchLampEnvironment, target) -> list[np.ndarray]:
    """Move the agent to ``target`` in as few steps as the world allows; the observations on the way."""
    out = []
    for _ in range(50):
        gap = np.asarray(target, dtype=float) - env.agent
        if np.all(np.abs(gap) < 1e-12):
            break
        out.append(env.step("move", np.clip(gap / env.params.max_step, -1.0, 1.0)))
    return out


def _random_rows(env: SwitchLampEnvironment, n: int, seed: int = 1):
    """``n`` rows of an explorer that walks to random places in the box (with noisy commands, and now and
    then a useless command); per row the observation before, the command and the observation after."""
    rng = np.random.default_rng(seed)
    names = [s.name for s in env.primitive_spaces]
    rows = []
    before = env.observe()
    target = rng.random(2)
    for _ in range(n):
        if np.linalg.norm(target - env.agent) < env.params.max_step:
            target = rng.random(2)
        name = "move" if rng.random() < 0.8 else names[int(rng.integers(len(names)))]
        if name == "move":
            value = np.clip((target - env.agent) / env.params.max_step + rng.normal(0.0, 0.5, 2), -1.0, 1.0)
        else:
            value = rng.uniform(-1.0, 1.0, 1)
        after = env.step(name, value)
        rows.append((before, name, value, after))
        before = after
    return rows


def test_the_agent_moves_by_max_step_times_the_command_and_stays_in_the_box():
    env = _world(max_step=0.1)
    start = env.agent
    env.step("move", np.array([0.5, -1.0]))
    np.testing.assert_allclose(env.agent, np.clip(start + np.array([0.05, -0.1]), 0.0, 1.0))
    for _ in range(20):
        env.step("move", np.array([1.0, 1.0]))
    np.testing.assert_array_equal(env.agent, [1.0, 1.0])
    env.step("distractor_0", np.array([1.0]))
    np.testing.assert_array_equal(env.agent, [1.0, 1.0])


def test_the_switch_changes_only_in_a_step_that_ends_on_the_other_pad():
    env = _world()
    sl = env.observation_slices()
    for before, _, _, after in _random_rows(env, 3000):
        switch_before, switch_after = before[sl["switch"]][0], after[sl["switch"]][0]
        pad = env.on_pad(after[sl["agent"]])
        if pad is None:
            assert switch_after == switch_before
        else:
            assert switch_after == pad
    # and it does take both values, on the pads
    _walk_to(env, env.params.pad_on)
    assert env.switch == 1.0
    _walk_to(env, (0.5, 0.5))
    assert env.switch == 1.0  # leaving the pad keeps it
    _walk_to(env, env.params.pad_off)
    assert env.switch == 0.0


def test_passing_over_a_pad_without_ending_a_step_on_it_does_not_switch():
    env = _world(max_step=0.5)
    state = env.get_state() | {"agent": np.array([0.05, 0.45]), "switch": 0.0}
    env.set_state(state)
    env.step("move", np.array([1.0, 1.0]))  # to (0.55, 0.95), through (0.25, 0.65), inside pad_on
    np.testing.assert_allclose(env.agent, [0.55, 0.95])
    assert env.on_pad(np.array([0.25, 0.65])) == 1.0
    assert env.on_pad(env.agent) is None and env.switch == 0.0


def test_the_lamp_follows_the_switch_in_the_same_step_and_nothing_else():
    rate = 0.2
    env = _world(lamp_rate=rate)
    sl = env.observation_slices()
    rows = _random_rows(env, 3000)
    for before, _, _, after in rows:
        lamp_before, switch_after = before[sl["lamp"]][0], after[sl["switch"]][0]
        assert after[sl["lamp"]][0] == pytest.approx(lamp_before + rate * (switch_after - lamp_before), abs=1e-15)
    # the same step: in a row where the switch flips, the lamp moves toward its new value
    flips = [(b, a) for b, _, _, a in rows if b[sl["switch"]][0] != a[sl["switch"]][0]]
    assert len(flips) >= 10
    for b, a in flips:
        assert np.sign(a[sl["lamp"]][0] - b[sl["lamp"]][0]) == np.sign(a[sl["switch"]][0] - 0.5)
    # it never settles: it changes on most rows
    moved = np.mean([abs(a[sl["lamp"]][0] - b[sl["lamp"]][0]) > 1e-6 for b, _, _, a in rows])
    assert moved > 0.5


def test_the_lamp_given_its_level_determines_the_switch():
    """The hard case: one-step rows let the switch be read back from the lamp's change."""
    rate = 0.3
    env = _world(lamp_rate=rate)
    sl = env.observation_slices()
    for before, _, _, after in _random_rows(env, 500):
        lamp, change = before[sl["lamp"]][0], after[sl["lamp"]][0] - before[sl["lamp"]][0]
        assert lamp + change / rate == pytest.approx(after[sl["switch"]][0], abs=1e-9)


def test_wanderers_move_by_themselves_whatever_the_command():
    """Stateful but never controllable: same random stream, same track, whatever was commanded."""
    commands = [("move", np.array([1.0, 0.0])), ("distractor_2", np.array([-1.0])), ("move", np.array([0.0, -1.0]))]
    tracks = []
    for name, value in commands:
        env = _world(wanderers=2)
        sl = env.observation_slices()
        tracks.append(np.stack([env.step(name, value)[sl["wanderer_1"]] for _ in range(200)]))
    np.testing.assert_array_equal(tracks[0], tracks[1])
    np.testing.assert_array_equal(tracks[0], tracks[2])
    steps = np.diff(tracks[0], axis=0)
    assert np.all(np.abs(steps) > 0.0)  # every step, whatever the command
    assert np.all((tracks[0] >= 0.0) & (tracks[0] <= 1.0))
    assert 0.02 < float(np.std(steps)) < 0.04  # the walk's σ, about wanderer_step


def test_noise_is_fresh_each_step_and_constants_never_change():
    env = _world()
    sl = env.observation_slices()
    obs = np.stack([env.step("move", np.zeros(2)) for _ in range(100)])
    noise = obs[:, sl["noise_0"]].ravel()
    assert np.unique(noise).size == 100 and 0.0 <= noise.min() and noise.max() <= 1.0
    constants = obs[:, sl["constant_0"].start:]
    assert np.all(constants == constants[0])
    space = {s.name: s for s in env.observable_spaces}["constant_0"]
    assert space.is_constant


def test_reset_is_seeded_and_draws_a_consistent_start():
    env = SwitchLampEnvironment()
    first = env.reset(7)
    rows = [env.step("move", np.array([0.3, -0.2])) for _ in range(30)]
    again = env.reset(7)
    np.testing.assert_array_equal(first, again)
    np.testing.assert_array_equal(rows, [env.step("move", np.array([0.3, -0.2])) for _ in range(30)])
    assert not np.array_equal(env.reset(8), first)
    for seed in range(200):  # a start on a pad has the switch that pad sets
        env.reset(seed)
        pad = env.on_pad(env.agent)
        assert env.switch in (0.0, 1.0) and (pad is None or env.switch == pad)


def test_bad_commands_and_parameters_get_clear_errors():
    env = _world()
    with pytest.raises(ChimeError, match="did you mean 'move'"):
        env.step("mvoe", np.zeros(2))
    with pytest.raises(ChimeError, match="takes 2 finite"):
        env.step("move", np.zeros(3))
    with pytest.raises(ValidationError, match="overlap"):
        SwitchLampParams(pad_on=(0.5, 0.5), pad_off=(0.6, 0.5))
    with pytest.raises(ValidationError, match="does not fit"):
        SwitchLampParams(pad_on=(0.02, 0.5))
    with pytest.raises(ValidationError, match="Extra inputs"):
        SwitchLampParams(lamp_speed=0.5)


# 3. Ground truth, test goals, picture --------------------------------------------------


def test_ground_truth_names_the_chain_and_every_distractor():
    env = SwitchLampEnvironment()
    assert isinstance(env, BenchmarkEnvironment) and isinstance(env, DrawableEnvironment)
    truth = ground_truth_of(env)
    assert truth is not None
    assert {(e.outcome, e.policies) for e in truth.edges} == {
        ("agent", ("move",)), ("switch", ("agent", "move")), ("lamp", ("switch",))}
    names = {s.name for s in (*env.primitive_spaces, *env.observable_spaces)}
    assert truth.spaces() <= names
    assert truth.distractors == names - {"move", "agent", "switch", "lamp"}
    assert len(truth.distractors) == 17  # the default world is the benchmark
    assert "wanderer_0" in truth.distractors


def test_ground_truth_matches_the_rules():
    """Each true edge's policy and contexts predict its outcome exactly over random rows; the reversed
    edge needs the switch's own value, which is what the direction rests on in the world itself."""
    env = _world()
    sl = env.observation_slices()
    rows = _random_rows(env, 2000)
    p = env.params
    for before, name, value, after in rows:
        agent_before, switch_before = before[sl["agent"]], before[sl["switch"]][0]
        moved = np.zeros(2) if name != "move" else p.max_step * np.clip(value, -1, 1)
        # agent <- move
        np.testing.assert_allclose(after[sl["agent"]], np.clip(agent_before + moved, 0.0, 1.0))
        # switch <- agent | agent, switch
        pad = env.on_pad(after[sl["agent"]])
        assert after[sl["switch"]][0] == (switch_before if pad is None else pad)
        # lamp <- switch | lamp, switch
        switch_after = after[sl["switch"]][0]
        lamp_before = before[sl["lamp"]][0]
        assert after[sl["lamp"]][0] == pytest.approx(lamp_before + p.lamp_rate * (switch_after - lamp_before))


def test_test_goals_ask_for_something_meaningful():
    env = SwitchLampEnvironment()
    rng = np.random.default_rng(0)
    for seed in range(50):
        env.reset(seed)
        agent = env.test_goal("agent", rng)
        assert agent is not None and np.all((agent >= 0.0) & (agent <= 1.0))
        assert 0.15 - 1e-9 <= np.linalg.norm(agent - env.agent) <= 0.4 + 1e-9
        np.testing.assert_array_equal(env.test_goal("switch", rng), [1.0 - env.switch])
        lamp = float(env.test_goal("lamp", rng)[0])
        assert 0.0 <= lamp <= 1.0 and abs(lamp - env.lamp) >= 0.3 * min(abs(1 - env.switch - env.lamp),
                                                                       abs(env.switch - env.lamp)) - 1e-12
        other = 1.0 - env.switch
        if abs(other - env.lamp) >= 0.25:  # the switch must be set first: the goal lies toward the other value
            assert np.sign(lamp - env.lamp) == np.sign(other - env.lamp)
        assert env.test_goal("wanderer_0", rng) is None


def test_draw_renders_a_picture(tmp_path):
    pytest.importorskip("matplotlib")
    from chime_switch.render import render_world

    env = SwitchLampEnvironment()
    env.reset(3)
    start = env.get_state()
    track = [env.observe(), *_walk_to(env, env.params.pad_on)]
    env.set_state(start)
    out = render_world(env, tmp_path / "world.png", trajectory=np.array(track), title="t", goal=("lamp", [0.8]))
    assert out.stat().st_size > 5000
    with pytest.raises(ValueError, match="trajectory must be"):
        render_world(env, tmp_path / "bad.png", trajectory=np.zeros((3, 5)))


# 4. A short real run ---------------------------------------------------------------------


SPEC = Path(__file__).resolve().parents[3] / "specs" / "worlds" / "switch-lamp.yaml"


@pytest.mark.slow
@pytest.mark.skipif(not SPEC.exists(), reason="the benchmark spec lives in the CHIME checkout")
def test_a_short_run_of_the_benchmark_spec_learns_the_agent_on_no_distractor(tmp_path):
    import yaml

    from chime_core.experiment.runner import run_from_spec
    from chime_core.registry import load_registry
    from chime_core.spec import validate_spec

    registry = load_registry()
    data = yaml.safe_load(SPEC.read_text()) | {"iterations": 800, "seed": 1, "evaluation": {"every": 0}}
    folder = run_from_spec(validate_spec(data, registry), registry, tmp_path / "run", progress=False)
    summary = json.loads((Path(folder) / "summary.json").read_text())
    assert summary["truth"]["edges"][0] == {"outcome": "agent", "expected_policies": ["move"], "policy": "move",
                                            "found": True, "contexts_ok": True, "missing_contexts": []}
    agent = summary["models"]["agent"]["structure"]
    used = {agent["policy"], *(c.split("[")[0] for c in agent["contexts"])}
    assert not used & set(SwitchLampEnvironment().ground_truth().distractors)
    # (the upper levels, on a short budget, may still hold a wanderer as a context for a while: a slow random
    # walk passes for a clock; at the spec's budget no model uses one)
