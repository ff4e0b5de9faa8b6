"""Where the robot and the objects start: fixed placements or seeded random ones.

Random placements draw only from the environment's generator, so a seed gives
the same room in any process. Objects keep a margin to the walls wide enough
for the robot to get behind them (a disc against a wall can only be pushed
along it), and nothing starts in contact with anything else.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from chime_core.errors import ChimeError
from chime_plugins_pymunk.params import PLACEMENT_CLEARANCE, Point, RoomParams

__all__ = ["Layout", "object_margin", "random_free_position", "reset_layout"]

#: (robot position, robot heading, [object1 position, object2 position])
Layout = tuple[Point, float, list[Point]]

_MAX_TRIES = 10_000


def object_margin(p: RoomParams) -> float:
    """Distance of an object's centre to the walls that leaves room for the robot behind it."""
    return p.object_radius + 2.0 * p.robot_radius + PLACEMENT_CLEARANCE


def random_free_position(
    rng: np.random.Generator,
    p: RoomParams,
    radius: float,
    margin: float,
    occupied: Sequence[tuple[Point, float]],
) -> Point:
    """A uniform position ``margin`` away from the walls that overlaps nothing in ``occupied`` (rejection sampling)."""
    margin = min(margin, 0.5 * min(p.width, p.height))
    obstacles = [(tuple(o), p.obstacle_radius) for o in p.obstacle_positions]
    for _ in range(_MAX_TRIES):
        x = float(rng.uniform(margin, p.width - margin))
        y = float(rng.uniform(margin, p.height - margin))
        if all(math.dist((x, y), c) >= radius + r + PLACEMENT_CLEARANCE for c, r in [*obstacles, *occupied]):
            return (x, y)
    raise ChimeError(
        f"room: no free place for a body of radius {radius} cm after {_MAX_TRIES} tries; "
        f"the {p.width} x {p.height} cm room is too crowded"
    )


def reset_layout(rng: np.random.Generator, p: RoomParams) -> Layout:
    """The placement of a (periodic) reset: the configured one, or a random one if ``random_placement``."""
    if not p.random_placement:
        return tuple(p.robot_position), p.robot_heading, [tuple(o) for o in p.object_positions]
    robot = random_free_position(rng, p, p.robot_radius, p.robot_radius + PLACEMENT_CLEARANCE, [])
    heading = float(rng.uniform(-math.pi, math.pi))
    occupied: list[tuple[Point, float]] = [(robot, p.robot_radius)]
    objects: list[Point] = []
    for _ in p.object_positions:
        pos = random_free_position(rng, p, p.object_radius, object_margin(p), occupied)
        objects.append(pos)
        occupied.append((pos, p.object_radius))
    return robot, heading, objects
