"""The room's primitive and observable spaces, with honest bounds.

Order follows the paper (§III-B): robot, object(s), nearest obstacle, nearest
spot, r_spots; then the robot-relative offsets, kept as
*context* helpers (outcomes are world-frame, so an object's Δ is zero unless it
really moved); then the benchmark distractors (§IV), and last the wandering
discs (distractors that change by themselves).
"""

from __future__ import annotations

import math

from chime_core.spaces import Space
from chime_plugins_pymunk.params import RoomParams

__all__ = ["REAL_OBSERVABLES", "WHEELS", "constant_values", "observable_spaces", "primitive_spaces"]

WHEELS = "wheels"
#: Names of the observables that are not distractors, in observation order.
REAL_OBSERVABLES = (
    "robot", "object1", "object2", "obstacle", "spot", "r_spots",
    "object1_offset", "object2_offset", "obstacle_offset",
)


def primitive_spaces(p: RoomParams) -> list[Space]:
    spaces = [
        Space(
            WHEELS,
            "primitive",
            (-1.0, -1.0),
            (1.0, 1.0),
            f"(left, right) wheel speed as a fraction of {p.max_wheel_speed:g} cm/s, "
            f"held for {p.primitive_duration:g} s",
        )
    ]
    spaces += [
        Space(f"distractor_{i}", "primitive", (-1.0,), (1.0,), "distractor: a command with no effect on the room")
        for i in range(p.distractor_primitives)
    ]
    return spaces


def constant_values(p: RoomParams) -> list[float]:
    """Fixed values of the constant observables: evenly spread in (0, 1), the same for every seed."""
    n = p.constant_observables
    return [(i + 1) / (n + 1) for i in range(n)]


def observable_spaces(p: RoomParams) -> list[Space]:
    w, h = p.width, p.height
    floor = ((0.0, 0.0), (w, h))
    offset = ((-w, -h), (w, h))
    spaces = [
        Space(
            "robot",
            "observable",
            (0.0, 0.0, -math.pi),
            (w, h, math.pi),
            "robot pose: centre x, y (cm, world frame) and heading (rad, 0 = +x, counter-clockwise, in [-pi, pi))",
            periodic=(False, False, True),
        ),
        Space("object1", "observable", *floor, "object 1 centre x, y (cm, world frame); frozen while removed"),
        Space("object2", "observable", *floor, "object 2 centre x, y (cm, world frame); frozen while removed"),
        Space("obstacle", "observable", *floor,
              "centre x, y (cm, world frame) of the fixed obstacle nearest the robot"),
        Space(
            "spot",
            "observable",
            *floor,
            "centre x, y (cm, world frame) of the present spot nearest the robot; frozen while no spot is present",
        ),
        Space(
            "r_spots",
            "observable",
            (0.0,),
            (1.0,),
            "fraction of the present objects whose centre lies on a present spot (0, 0.5 or 1; 0 if none present)",
        ),
        Space("object1_offset", "observable", *offset,
              "object 1 centre minus robot centre (cm, world frame); frozen while removed"),
        Space("object2_offset", "observable", *offset,
              "object 2 centre minus robot centre (cm, world frame); frozen while removed"),
        Space("obstacle_offset", "observable", *offset, "nearest obstacle centre minus robot centre (cm, world frame)"),
    ]
    spaces += [
        Space(f"noise_{i}", "observable", (0.0,), (1.0,), "distractor: white noise, uniform in [0, 1], new every step")
        for i in range(p.noise_observables)
    ]
    spaces += [
        Space(f"constant_{i}", "observable", (c,), (c,), "distractor: a fixed value")
        for i, c in enumerate(constant_values(p))
    ]
    spaces += [
        Space(f"wanderer_{i}", "observable", *floor,
              "distractor: centre x, y (cm, world frame) of a disc that wanders by itself, untouchable")
        for i in range(p.wanderers)
    ]
    return spaces
