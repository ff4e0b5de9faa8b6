"""An environment's observations are checked at every step: bad data stops the run with a message naming
the component, its distribution, the space, the iteration and the value (exit 2), never a finished run."""

import numpy as np
import pytest

from chime_core.cli import main
from chime_core.hookspecs import hookimpl
from chime_core.registry import load_registry
from chime_core.spaces import Space

GOES_BAD_AT = 50


class _Drifting:
    """One motor moving one cart; from step ``GOES_BAD_AT`` on, the cart's value is replaced by ``bad``."""

    bad: object = np.nan

    def __init__(self, params=None):
        self.primitive_spaces = (Space("motor", "primitive", (-1,), (1,)),)
        self.observable_spaces = (Space("cart", "observable", (-1,), (1,)), Space("noise", "observable", (0,), (1,)))
        self._x, self._steps = 0.0, 0

    def reset(self, seed):
        self._rng = np.random.default_rng(seed)
        self._x, self._steps = 0.0, 0
        return self.observe()

    def observe(self):
        value = self.bad if self._steps >= GOES_BAD_AT else self._x
        if isinstance(value, np.ndarray):
            return value
        return np.array([value, self._rng.uniform() if hasattr(self, "_rng") else 0.5])

    def step(self, primitive, value):
        self._x = float(np.clip(self._x + 0.1 * value[0], -1, 1))
        self._steps += 1
        return self.observe()

    def get_state(self):
        return (self._x, self._steps)

    def set_state(self, state):
        self._x, self._steps = state


class _Worlds:
    @hookimpl
    def chime_register(self, registry):
        for name, bad in (("nan", np.nan), ("inf", np.inf), ("far", 1000.0), ("short", np.zeros(1))):
            registry.add("environment", name, type(name, (_Drifting,), {"bad": bad}))


SPEC = "name: bad\nseed: 0\niterations: 200\nenvironment: {type: %s}\nevaluation: {every: 0}\n"


@pytest.mark.parametrize(("world", "message"), [
    ("nan", "returned nan for space 'cart' dimension 0 at iteration 49: observations must be finite numbers"),
    ("inf", "returned inf for space 'cart' dimension 0 at iteration 49: observations must be finite numbers"),
    ("far", "returned 1000 for space 'cart' dimension 0 at iteration 49, outside its declared bounds [-1, 1]"),
    ("short", "returned float64 of shape (1,) at iteration 49, where its observable spaces declare 2 numbers"),
])
def test_a_bad_observation_stops_the_run_with_its_source_named(tmp_path, capsys, world, message):
    registry = load_registry(plugins={"badworlds": _Worlds()})
    (tmp_path / "s.yaml").write_text(SPEC % world)
    code = main(["run", str(tmp_path / "s.yaml"), "-o", str(tmp_path / "run"), "--no-progress"],
                registry_factory=lambda: registry)
    err = capsys.readouterr().err
    assert code == 2, err
    assert f"environment {world!r} from plugin 'badworlds'" in err and message in err
    assert not (tmp_path / "run" / "summary.json").exists()


class _Jamming(_Drifting):
    """Its step raises from iteration 30 on: a bug in a plugin's own code."""

    def step(self, primitive, value):
        if self._steps >= 30:
            raise RuntimeError("motor jammed")
        return super().step(primitive, value)


class _JammingWorlds:
    @hookimpl
    def chime_register(self, registry):
        registry.add("environment", "jamming", _Jamming)


def test_an_exception_in_a_plugins_code_names_the_component_and_leaves_the_run_resumable(tmp_path, capsys):
    registry = load_registry(plugins={"jamworlds": _JammingWorlds()})
    (tmp_path / "s.yaml").write_text(SPEC % "jamming")
    code = main(["run", str(tmp_path / "s.yaml"), "-o", str(tmp_path / "run"), "--no-progress"],
                registry_factory=lambda: registry)
    err = capsys.readouterr().err
    assert code == 1, err
    assert "chime: error: environment 'jamming' (plugin 'jamworlds') failed at iteration 30: RuntimeError: " \
           "motor jammed" in err
    assert "internal error" not in err and "keeps its last checkpoint" in err
    assert not (tmp_path / "run" / "summary.json").exists() and (tmp_path / "run" / "spec.json").exists()


class _Unbuildable(_Drifting):
    def __init__(self, params=None):
        raise OSError("the simulator's licence server does not answer")


class _UnbuildableWorlds:
    @hookimpl
    def chime_register(self, registry):
        registry.add("environment", "unbuildable", _Unbuildable)


def test_a_component_that_fails_to_build_is_named(tmp_path, capsys):
    registry = load_registry(plugins={"brokenworlds": _UnbuildableWorlds()})
    (tmp_path / "s.yaml").write_text(SPEC % "unbuildable")
    code = main(["run", str(tmp_path / "s.yaml"), "-o", str(tmp_path / "run"), "--no-progress"],
                registry_factory=lambda: registry)
    err = capsys.readouterr().err
    assert code == 1, err
    assert "environment 'unbuildable' (plugin 'brokenworlds') failed to build: OSError: the simulator's" in err
