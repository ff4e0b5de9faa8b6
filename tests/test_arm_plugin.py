"""The chime-arm example plugin, reached only through public routes (entry points → registry).

If these fail with "unknown environment 'arm'", the example distribution is
not installed: ``pip install -e plugins/chime-arm``.
"""

import numpy as np
import pytest

from chime_core.errors import PluginError
from chime_core.interfaces import Environment
from chime_core.registry import load_registry


@pytest.fixture(scope="module")
def registry():
    return load_registry()


def test_registry_lists_the_arm_from_its_own_distribution(registry):
    arm = registry.get("environment", "arm")
    assert arm.distribution == "chime-arm"
    assert arm.version == "0.1.0"
    assert arm.plugin == "arm"
    assert "arm" in arm.summary
    assert registry.plugins["arm"] == ("chime-arm", "0.1.0")
    assert not [e for e in registry.errors if e.plugin == "arm"]


def test_the_arm_builds_from_spec_parameters(registry):
    env = registry.build("environment", "arm", {"n_joints": 3, "length_ratio": 2.0, "noise": 0.0})
    assert isinstance(env, Environment)
    assert [(s.name, s.kind, s.dim) for s in env.primitive_spaces] == [("joints", "primitive", 3)]
    assert [(s.name, s.kind, s.dim) for s in env.observable_spaces] == [("hand", "observable", 2)]
    np.testing.assert_allclose(env.reset(0), [1.0, 0.0])
    # Lengths 4/7, 2/7, 1/7: the first joint at 60° swings the whole arm.
    hand = env.step("joints", np.array([np.pi / 3, 0.0, 0.0]))
    np.testing.assert_allclose(hand, [0.5, np.sqrt(3) / 2])


def test_bad_arm_parameters_name_the_field_and_the_provider(registry):
    with pytest.raises(PluginError, match=r"(?s)environment 'arm' from plugin 'arm' \(chime-arm 0\.1\.0\).*n_joints"):
        registry.build("environment", "arm", {"n_joints": 0})
    with pytest.raises(PluginError, match=r"(?s)chime-arm.*n_jionts"):
        registry.build("environment", "arm", {"n_jionts": 3})


def test_blocking_the_arm_removes_it(monkeypatch):
    monkeypatch.setenv("CHIME_BLOCK_PLUGINS", "arm")
    blocked = load_registry()
    assert "arm" not in blocked.names("environment")
    with pytest.raises(PluginError, match=r"unknown environment 'arm'"):
        blocked.get("environment", "arm")
