"""chime_plugins_pymunk: the room of the paper (§III-B, §IV), simulated with pymunk.

A two-wheeled robot pushes two discs around a walled room with two fixed
obstacles and spots on the floor; ``r_spots`` rewards discs lying on spots.
Registered as environment ``room`` by :mod:`chime_plugins_pymunk.plugin`.
"""

from chime_plugins_pymunk.environment import RoomEnvironment, RoomSnapshot
from chime_plugins_pymunk.params import PAPER_PRESET, RoomParams, WorldChange

__all__ = ["PAPER_PRESET", "RoomEnvironment", "RoomParams", "RoomSnapshot", "WorldChange"]
