"""Wandering discs: distractors that walk by themselves and that nothing in the room can influence.

A wandering disc is a *persistent* random walk: each step it turns by a
normal draw and moves ``wanderer_step`` cm in its new direction, bouncing off
the walls like light off a mirror. Its next position is well predicted by its
last one (it is stateful, unlike white noise), yet no command changes it:

* its draws come from a generator of its own, seeded in ``reset`` from the
  room's seed as a separate stream, and are made every step, the same number
  whatever the primitive, so no other draw of the room (random placements,
  re-added objects, noise) can shift them;
* its body touches nothing (``world.add_wanderer``: a sensor shape whose
  collision mask is empty), so it glides over pillars, the robot and the
  objects, and none of them over it;
* periodic resets and world changes leave it where it is.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from chime_plugins_pymunk.params import RoomParams
from chime_plugins_pymunk.world import RoomWorld

__all__ = ["WANDER_STREAM", "Walk", "start_walk", "walk_step"]

#: Spawn key of the wandering discs' generator under the room's seed: a stream apart from the room's own.
WANDER_STREAM = 1


@dataclass
class Walk:
    """The state of the wandering discs besides their positions (kept by their bodies in the world)."""

    rng: np.random.Generator
    headings: np.ndarray  # (n,) direction of travel of each disc (rad)


def _generator(seed: int) -> np.random.Generator:
    return np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(WANDER_STREAM,)))


def start_walk(seed: int, p: RoomParams, world: RoomWorld) -> Walk:
    """Put the discs at uniform random places with random directions, from the seed's wandering stream."""
    rng = _generator(seed)
    r = p.wanderer_radius
    for i in range(p.wanderers):
        x = float(rng.uniform(r, p.width - r))
        y = float(rng.uniform(r, p.height - r))
        world.place_wanderer(i, (x, y))
    return Walk(rng, rng.uniform(-math.pi, math.pi, p.wanderers))


def _bounce(value: float, heading: float, low: float, high: float, mirror: float) -> tuple[float, float]:
    """``value`` reflected back into [low, high] and ``heading`` mirrored (``mirror - heading``) if it was out."""
    if value < low:
        return min(2.0 * low - value, high), mirror - heading
    if value > high:
        return max(2.0 * high - value, low), mirror - heading
    return value, heading


def walk_step(walk: Walk, p: RoomParams, world: RoomWorld) -> None:
    """One step of every disc: turn by a normal draw, move ``wanderer_step`` cm, bounce off the walls."""
    if not p.wanderers:
        return
    turns = walk.rng.normal(0.0, p.wanderer_turn, p.wanderers)  # drawn every step, whatever happened
    r = p.wanderer_radius
    for i in range(p.wanderers):
        heading = float(walk.headings[i] + turns[i])
        x, y = world.wanderer_position(i)
        x, heading = _bounce(x + p.wanderer_step * math.cos(heading), heading, r, p.width - r, math.pi)
        y, heading = _bounce(y + p.wanderer_step * math.sin(heading), heading, r, p.height - r, 0.0)
        walk.headings[i] = (heading + math.pi) % (2.0 * math.pi) - math.pi
        world.place_wanderer(i, (x, y))
