"""The arm's geometry: joint limits, forward kinematics, where the stick's end can go.

The base sits at the origin; joint 0 turns link 0 from the +x axis, joint
``i`` turns link ``i`` relative to link ``i-1``. The base joint sweeps the
upper half-plane (the table lies in front of the arm), the two others bend
by up to 120° either way, so three joints set the hand's position *and* the
direction of the last link, which is what a held stick points along.
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np

__all__ = ["JOINT_HIGH", "JOINT_LOW", "arm_points", "hand_pose", "reachable_ends", "wrap_angle"]

#: Lower joint limits (rad): the base joint sweeps the upper half-plane, the others bend up to 120° either way.
JOINT_LOW = np.array([0.0, -2 * math.pi / 3, -2 * math.pi / 3])
#: Upper joint limits (rad).
JOINT_HIGH = np.array([math.pi, 2 * math.pi / 3, 2 * math.pi / 3])

#: Joint angles per axis in the grid that samples where the stick's end can be.
_GRID = 31


def wrap_angle(angle: float) -> float:
    """``angle`` in ``[-π, π)``."""
    return (angle + math.pi) % (2 * math.pi) - math.pi


def hand_pose(angles: np.ndarray, lengths: np.ndarray) -> tuple[float, float, float]:
    """The hand's ``(x, y, direction of the last link)`` for one joint vector (the direction in ``[-π, π)``)."""
    absolute = np.add.accumulate(angles)
    x, y = float(np.cos(absolute) @ lengths), float(np.sin(absolute) @ lengths)
    return x, y, wrap_angle(float(absolute[-1]))


def arm_points(angles: np.ndarray, lengths: np.ndarray) -> np.ndarray:
    """The base, the two elbows and the hand, ``(4, 2)``, for drawing."""
    absolute = np.cumsum(angles)
    steps = np.stack([np.cos(absolute), np.sin(absolute)], axis=1) * lengths[:, None]
    return np.vstack([np.zeros(2), np.cumsum(steps, axis=0)])


@lru_cache(maxsize=8)
def reachable_ends(lengths: tuple[float, ...], stick_length: float) -> np.ndarray:
    """Stick-end positions ``(n, 2)`` of a regular grid of joint angles inside the limits (a held stick).

    Computed once per geometry and shared, read-only: a world never carries it in its pickles.
    """
    axes = [np.linspace(lo, hi, _GRID) for lo, hi in zip(JOINT_LOW, JOINT_HIGH, strict=True)]
    grid = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
    absolute = np.cumsum(grid, axis=1)
    links = np.array(lengths, dtype=float)
    hand = np.stack([np.cos(absolute) @ links, np.sin(absolute) @ links], axis=1)
    ends: np.ndarray = hand + stick_length * np.stack([np.cos(absolute[:, -1]), np.sin(absolute[:, -1])], axis=1)
    ends.setflags(write=False)
    return ends
