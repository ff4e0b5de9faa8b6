"""Meaningful test goals in the switch-and-lamp world (the engine's testbench asks through ``env.test_goal``).

A random change of the switch (0 or 1) is mostly unreachable, and a random change of the lamp mostly asks
for a level the lamp drifts to anyway. The world knows better:

* ``agent`` — a point 0.15–0.4 away in the box;
* ``switch`` — the other value (the agent must end a step on the other pad);
* ``lamp`` — a level ``LAMP_SHARE`` of the way toward the value the switch is *not* at, so that the
  switch must be set first; when the lamp already lies near that value (its level is random after a
  reset), a level that far toward the switch's own value instead (the switch must then be left alone).

Other spaces get ``None``: the engine then draws a generic random change.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from chime_switch.environment import SwitchLampEnvironment

__all__ = ["AGENT_MOVE", "LAMP_SHARE", "test_goal"]

AGENT_MOVE = (0.15, 0.4)  # distance of an agent goal from where the agent stands (box side 1)
AGENT_MARGIN = 0.02  # an agent goal keeps this far from the walls
LAMP_SHARE = (0.3, 0.7)  # a lamp goal lies this share of the way toward the value it is asked to approach
LAMP_LEAST_GAP = 0.25  # a gap below this toward the value the switch is not at is too small to ask for
_TRIES = 200


def _agent_goal(env: SwitchLampEnvironment, rng: np.random.Generator) -> np.ndarray | None:
    start = env.agent
    for _ in range(_TRIES):
        angle = rng.uniform(-np.pi, np.pi)
        point: np.ndarray = start + rng.uniform(*AGENT_MOVE) * np.array([np.cos(angle), np.sin(angle)])
        if np.all(point >= AGENT_MARGIN) and np.all(point <= 1.0 - AGENT_MARGIN):
            return point
    return None


def test_goal(env: SwitchLampEnvironment, outcome: str, rng: np.random.Generator) -> np.ndarray | None:
    """A goal value (in the space's own units) for ``outcome`` from the world's current state."""
    if outcome == "agent":
        return _agent_goal(env, rng)
    if outcome == "switch":
        return np.array([1.0 - env.switch])
    if outcome == "lamp":
        other = 1.0 - env.switch
        toward = other if abs(other - env.lamp) >= LAMP_LEAST_GAP else env.switch
        return np.array([env.lamp + rng.uniform(*LAMP_SHARE) * (toward - env.lamp)])
    return None
