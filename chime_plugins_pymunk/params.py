"""Parameters of the room (paper §III-B, §IV), validated once, immutable after.

The geometry defaults are the benchmark room, fixed once and kept the same
for every preset, for CHIME and its baselines alike (tune the learner, not
the world). Every position is a parameter so that results can
be checked in a rearranged room. ``docs/environments/room.md`` gives the reasons
for each default.
"""

from __future__ import annotations

import math
from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator

__all__ = ["PAPER_PRESET", "PAPER_WANDERING_PRESET", "PRESETS", "Point", "RoomParams", "WorldChange"]

Point = tuple[float, float]

#: What ``preset="paper"`` sets, field by field, unless the field is given explicitly:
#: the paper's 9 primitive spaces with no effect and 94 observables of white noise
#: or fixed values (§IV), and the authors' reset period (resets every 10
#: iterations were necessary and beat 50 and none).
PAPER_PRESET: dict[str, int] = {
    "distractor_primitives": 9,
    "noise_observables": 47,
    "constant_observables": 47,
    "reset_every": 10,
}

#: What ``preset="paper_wandering"`` sets: the paper's benchmark plus one wandering disc, a
#: distractor that changes by itself every step (predictable from its past, never controllable).
PAPER_WANDERING_PRESET: dict[str, int] = {**PAPER_PRESET, "wanderers": 1}

#: Every preset but ``plain`` (which sets nothing), by name.
PRESETS: dict[str, dict[str, int]] = {"paper": PAPER_PRESET, "paper_wandering": PAPER_WANDERING_PRESET}

#: Gap (cm) kept between any two bodies placed at a reset, so nothing starts in contact.
PLACEMENT_CLEARANCE = 2.0


class WorldChange(BaseModel):
    """A scheduled change of the world: an object or a spot disappears or comes back (paper §I, goal 4)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    at: int = Field(
        ...,
        ge=1,
        description="Number of steps since reset() after which the change applies: at the end of that step, "
        "after its observation was returned (so the next observe() shows it).",
    )
    action: Literal["remove", "add"] = Field(
        ..., description="'remove' takes the thing out of the room; 'add' puts it back."
    )
    target: Literal["object1", "object2", "spot1", "spot2"] = Field(..., description="What is removed or added.")


class RoomParams(BaseModel):
    """The room: a differential-drive robot, two pushable objects, two pillars, spots on the floor."""

    model_config = ConfigDict(extra="forbid")

    preset: Literal["plain", "paper", "paper_wandering"] = Field(
        "plain",
        description="'plain': the room alone. 'paper': the paper's benchmark (§IV) — 9 distractor primitives, "
        "47 noise and 47 constant observables and reset_every=10, each unless given explicitly. "
        "'paper_wandering': 'paper' plus one wandering disc (wanderers=1). "
        "The geometry is the same for all.",
    )
    width: float = Field(240.0, gt=0.0, description="Inner width of the room along x (cm).")
    height: float = Field(240.0, gt=0.0, description="Inner height of the room along y (cm).")
    robot_radius: float = Field(10.0, gt=0.0, description="Radius of the round robot (cm).")
    wheel_base: float = Field(20.0, gt=0.0, description="Distance between the two wheels (cm).")
    max_wheel_speed: float = Field(
        25.0, gt=0.0, description="Wheel speed for a command of 1 (cm/s); [1, 1] drives this far per second."
    )
    primitive_duration: float = Field(1.0, gt=0.0, description="How long one wheel command is held (s).")
    substep_hz: float = Field(60.0, gt=0.0, description="Physics substeps per second (fixed dt = 1/substep_hz).")
    object_radius: float = Field(8.0, gt=0.0, description="Radius of the two movable discs (cm).")
    object_mass: float = Field(1.0, gt=0.0, description="Mass of each movable disc (kg).")
    object_floor_friction: float = Field(
        0.5,
        gt=0.0,
        description="Floor friction coefficient of the discs: they resist with mu*m*g and stop within "
        "a few substeps once no longer pushed.",
    )
    obstacle_positions: list[Point] = Field(
        [(70.0, 70.0), (170.0, 170.0)], min_length=1, description="Centres of the fixed round obstacles (cm)."
    )
    obstacle_radius: float = Field(15.0, gt=0.0, description="Radius of the fixed obstacles (cm).")
    spot_positions: list[Point] = Field(
        [(60.0, 180.0), (180.0, 60.0)], min_length=1, description="Centres of the spots on the floor (cm)."
    )
    spot_radius: float = Field(
        30.0, gt=0.0, description="Radius of a spot (cm): an object whose centre is closer than this is on it."
    )
    robot_position: Point = Field((120.0, 120.0), description="Initial centre of the robot (cm).")
    robot_heading: float = Field(
        math.pi / 2, ge=-math.pi, le=math.pi, description="Initial heading of the robot (rad, 0 = +x, pi/2 = +y)."
    )
    object_positions: list[Point] = Field(
        [(90.0, 120.0), (150.0, 120.0)],
        min_length=2,
        max_length=2,
        description="Initial centres of object1 and object2 (cm).",
    )
    random_placement: bool = Field(
        False,
        description="Place the robot (and its heading) and the objects at random, non-overlapping, from the "
        "environment's seeded generator at every reset instead of the positions above.",
    )
    reset_every: int = Field(
        0,
        ge=0,
        description="Put the robot and the objects back every k steps (0 = never); applied at the end of "
        "step(), after its observation was returned.",
    )
    distractor_primitives: int = Field(
        0, ge=0, description="Number of 1-D primitive spaces 'distractor_i' in [-1, 1] that have no effect."
    )
    noise_observables: int = Field(
        0, ge=0, description="Number of 1-D observables 'noise_i' of white noise in [0, 1], drawn anew each step."
    )
    constant_observables: int = Field(
        0, ge=0, description="Number of 1-D observables 'constant_i' with a fixed value (low == high)."
    )
    wanderers: int = Field(
        0,
        ge=0,
        description="Number of wandering discs 'wanderer_i': distractors that walk at random by themselves, "
        "observed by their centre x, y; they touch nothing and nothing the robot does changes their walk.",
    )
    wanderer_radius: float = Field(8.0, gt=0.0, description="Radius of a wandering disc (cm), for drawing and walls.")
    wanderer_step: float = Field(
        6.0, gt=0.0, description="Distance a wandering disc moves each step (cm), in its current direction."
    )
    wanderer_turn: float = Field(
        0.5,
        ge=0.0,
        description="Standard deviation of the change of a wandering disc's direction each step (rad): "
        "small values walk in long straight runs, large ones jitter in place.",
    )
    changes: list[WorldChange] = Field(
        [], description="Scheduled world changes (remove / add an object or a spot), in order of application."
    )

    @model_validator(mode="before")
    @classmethod
    def _apply_preset(cls, data: object) -> object:
        """Fill in what the preset sets before validation, so frozen subclasses work too."""
        if isinstance(data, dict) and isinstance(data.get("preset"), str) and data["preset"] in PRESETS:
            data = {**{k: v for k, v in PRESETS[data["preset"]].items() if k not in data}, **data}
        return data

    @model_validator(mode="after")
    def _apply_preset_and_check_geometry(self) -> RoomParams:
        steps = self.primitive_duration * self.substep_hz
        if abs(steps - round(steps)) > 1e-9 or round(steps) < 1:
            raise ValueError(
                f"primitive_duration * substep_hz must be a whole number of substeps >= 1, "
                f"got {self.primitive_duration} * {self.substep_hz} = {steps}"
            )
        self._check_inside("robot_position", [self.robot_position], self.robot_radius)
        self._check_inside("object_positions", self.object_positions, self.object_radius)
        self._check_inside("obstacle_positions", self.obstacle_positions, self.obstacle_radius)
        self._check_inside("spot_positions", self.spot_positions, 0.0)
        if self.wanderers and 2.0 * self.wanderer_radius >= min(self.width, self.height):
            raise ValueError(
                f"wanderer_radius {self.wanderer_radius} cm: a wandering disc does not fit in the "
                f"{self.width} x {self.height} cm room"
            )
        bodies = [("robot", self.robot_position, self.robot_radius)]
        bodies += [(f"object{i + 1}", p, self.object_radius) for i, p in enumerate(self.object_positions)]
        bodies += [(f"obstacle{i + 1}", p, self.obstacle_radius) for i, p in enumerate(self.obstacle_positions)]
        for i, (na, pa, ra) in enumerate(bodies):
            for nb, pb, rb in bodies[i + 1 :]:
                if math.dist(pa, pb) < ra + rb:
                    raise ValueError(f"initial placement: {na} at {pa} overlaps {nb} at {pb}")
        for change in self.changes:
            if change.target.startswith("spot") and int(change.target[4:]) > len(self.spot_positions):
                raise ValueError(
                    f"change {change.action} {change.target!r}: the room has only {len(self.spot_positions)} spot(s)"
                )
        return self

    def _check_inside(self, field: str, points: list[Point], radius: float) -> None:
        for p in points:
            x, y = p
            if not (radius <= x <= self.width - radius and radius <= y <= self.height - radius):
                raise ValueError(
                    f"{field}: {p} does not fit in the {self.width} x {self.height} cm room "
                    f"(centre must lie in [{radius}, {self.width - radius}] x [{radius}, {self.height - radius}])"
                )

    @property
    def substeps(self) -> int:
        """Physics substeps per primitive."""
        return round(self.primitive_duration * self.substep_hz)
