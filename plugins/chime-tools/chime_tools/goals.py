"""Meaningful test goals in the tool-use world (the engine's testbench asks through ``env.test_goal``).

A random change of a normalised outcome is a poor test here: most changes of
the toy's position ask for a place the stick's end cannot bring it to, and a
random change of the stick's pose is usually no pose a held stick can take.
The world knows better:

* ``hand`` — the hand state of a random command: joint angles drawn inside
  their limits, the gripper open or closed;
* ``stick`` — the pose of the stick held by the hand of random joint angles,
  its end moved by a distance in ``STICK_MOVE`` from where it is now (grasp,
  then bring; the room's pushes ask for a move of a set size likewise);
* ``toy`` — a move of ``TOY_MOVE`` in any direction to a place the held
  stick's end can reach (fetch the stick, reach the toy, carry it).

Other spaces get ``None``: the engine then draws a generic random change.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from chime_tools.kinematics import JOINT_HIGH, JOINT_LOW, hand_pose

if TYPE_CHECKING:
    from chime_tools.environment import ToolUseEnvironment

__all__ = ["STICK_MOVE", "TOY_MOVE", "reachable", "test_goal"]

STICK_MOVE = (0.2, 0.5)
"""A stick goal moves the stick's end by a distance in this range: a real move, not a nudge, nor a sweep
across the table."""

TOY_MOVE = (0.2, 0.4)
"""A toy goal moves the toy by a distance in this range (in units of the arm's length scale)."""

REACH_TOLERANCE = 0.03
"""A place counts as reachable by the stick's end when a held stick's end in a fine joint grid is this close."""

_TRIES = 500


def reachable(env: ToolUseEnvironment, point: np.ndarray) -> bool:
    """Whether a held stick's end can be brought to ``point`` (to within ``REACH_TOLERANCE``)."""
    cloud = env.reachable_ends
    return bool(np.min(np.sum((cloud - point) ** 2, axis=1)) <= REACH_TOLERANCE**2)


def _random_angles(rng: np.random.Generator) -> np.ndarray:
    return rng.uniform(JOINT_LOW, JOINT_HIGH)


def test_goal(env: ToolUseEnvironment, outcome: str, rng: np.random.Generator) -> np.ndarray | None:
    """A goal value (in the space's own units) for ``outcome`` from the world's current state."""
    if outcome == "hand":
        x, y, direction = hand_pose(_random_angles(rng), env.lengths)
        return np.array([x, y, direction, float(rng.integers(2))])
    if outcome == "stick":
        now = env.stick_end()
        for _ in range(_TRIES):
            x, y, direction = hand_pose(_random_angles(rng), env.lengths)
            end = np.array([x, y]) + env.params.stick_length * np.array([math.cos(direction), math.sin(direction)])
            if STICK_MOVE[0] <= math.dist(end, now) <= STICK_MOVE[1]:
                return np.array([end[0], end[1], direction])
        return None
    if outcome == "toy":
        toy = env.state.toy
        for _ in range(_TRIES):
            angle = rng.uniform(-math.pi, math.pi)
            point: np.ndarray = toy + rng.uniform(*TOY_MOVE) * np.array([math.cos(angle), math.sin(angle)])
            if np.all(np.abs(point) <= env.table) and reachable(env, point):
                return point
        return None
    return None
