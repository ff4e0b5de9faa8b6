"""Registers the room as environment ``room`` (entry point ``room`` in group ``chime``)."""

from __future__ import annotations

from chime_core.hookspecs import hookimpl
from chime_plugins_pymunk.environment import RoomEnvironment
from chime_plugins_pymunk.params import RoomParams


def build_room(params: RoomParams) -> RoomEnvironment:
    """Top-down pymunk room: a two-wheeled robot, two pushable objects, two obstacles, spots (paper §III-B)."""
    return RoomEnvironment(params)


@hookimpl
def chime_register(registry) -> None:
    registry.add("environment", "room", build_room, params=RoomParams)
