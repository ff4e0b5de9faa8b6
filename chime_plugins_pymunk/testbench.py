"""Meaningful test goals in the room (the engine's testbench asks through ``env.test_goal``).

A random change of a normalised outcome is a poor test here: half of them
ask an object to go into a wall or a pillar, and a random change of r_spots
(0, 0.5 or 1) is mostly unreachable. The room knows better:

* ``robot`` — a pose 20–50 cm away on free floor, any heading;
* ``object1`` / ``object2`` — a push of 20–50 cm in any direction to a free
  place (clear of pillars, the robot and the other object) the robot can
  still get behind (the paper's "object pushed by a requested displacement");
* ``r_spots`` — one object more on a spot (one fewer when both already are);
* the robot-relative offsets — the object or pillar brought near the robot
  (the approach skill a push needs).

Other spaces get ``None``: the engine then draws a generic random change.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from chime_plugins_pymunk.params import PLACEMENT_CLEARANCE
from chime_plugins_pymunk.placement import object_margin

if TYPE_CHECKING:
    from chime_plugins_pymunk.environment import RoomEnvironment

__all__ = ["test_goal"]

_MIN_MOVE, _MAX_MOVE = 20.0, 50.0
_TRIES = 500


def _free(env: RoomEnvironment, point: np.ndarray, radius: float, margin: float, moving: str) -> bool:
    """Inside the walls' margin, clear of the pillars and of every other body where it stands now."""
    p, world = env.params, env.world
    if not (margin <= point[0] <= p.width - margin and margin <= point[1] <= p.height - margin):
        return False
    bodies = [(o, p.obstacle_radius) for o in p.obstacle_positions]
    if moving != "robot":
        bodies.append((world.robot_pose()[:2], p.robot_radius))
    bodies += [(world.object_position(i), p.object_radius) for i, obj in enumerate(world.objects)
               if obj.present and moving != f"object{i + 1}"]
    return all(math.dist(point, c) >= radius + r + PLACEMENT_CLEARANCE for c, r in bodies)


def _displaced(env: RoomEnvironment, start: np.ndarray, radius: float, margin: float, rng: np.random.Generator,
               moving: str):
    for _ in range(_TRIES):
        angle = rng.uniform(-math.pi, math.pi)
        distance = rng.uniform(_MIN_MOVE, _MAX_MOVE)
        point = start + distance * np.array([math.cos(angle), math.sin(angle)])
        if _free(env, point, radius, margin, moving):
            return point
    return None


def test_goal(env: RoomEnvironment, outcome: str, rng: np.random.Generator) -> np.ndarray | None:
    """A goal value (in the space's own units) for ``outcome`` from the room's current state."""
    p, world = env.params, env.world
    if outcome == "robot":
        x, y, _ = world.robot_pose()
        point = _displaced(env, np.array([x, y]), p.robot_radius, p.robot_radius + PLACEMENT_CLEARANCE, rng, "robot")
        return None if point is None else np.array([point[0], point[1], rng.uniform(-math.pi, math.pi)])
    if outcome in ("object1", "object2"):
        index = int(outcome[-1]) - 1
        if not world.objects[index].present:
            return None
        start = np.array(world.object_position(index))
        return _displaced(env, start, p.object_radius, object_margin(p), rng, outcome)
    if outcome == "r_spots":
        present = sum(o.present for o in world.objects)
        if not present or not any(world.spot_present):
            return None
        share = 1.0 / present
        now = float(env.observe()[env.observation_slices()["r_spots"]][0])
        return np.array([now + share if now < 1.0 - 1e-9 else now - share])
    if outcome in ("object1_offset", "object2_offset", "obstacle_offset"):
        return np.array([0.0, 0.0]) + rng.normal(0.0, 2.0, 2)  # bring it to the robot (contact)
    return None
