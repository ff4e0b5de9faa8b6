"""Parameters of the ``tool_use`` environment: pydantic only, so that registering the plugin and reading a
spec import neither numpy nor the world.

The defaults are the benchmark: the geometry below, two useless primitive
spaces, four noise and four constant observables, two wandering cats and a
reset of the stick and the toy every 20 steps. ``docs/environments/tool-use.md``
gives the reasons for each default.
"""

from __future__ import annotations

import math

from pydantic import BaseModel, ConfigDict, Field, model_validator

__all__ = ["ToolUseParams"]

Point = tuple[float, float]


class ToolUseParams(BaseModel):
    """A planar 3-link arm with a gripper, a stick on the table and a toy only the stick can reach."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    link_lengths: tuple[float, float, float] = Field(
        (0.5, 0.3, 0.2), description="Lengths of the three links, base first (the arm's reach is their sum)."
    )
    stick_length: float = Field(0.5, gt=0.0, description="Length of the stick, from its handle to its far end.")
    grasp_radius: float = Field(
        0.15, gt=0.0, description="A closing gripper grasps the stick when the hand is at most this far from "
        "the stick's handle."
    )
    capture_radius: float = Field(
        0.3, gt=0.0, description="The toy is carried by the stick's end when the end comes at most this far "
        "from the toy's centre."
    )
    stick_handle: Point = Field((-0.2, 0.6), description="Where the stick's handle lies at a reset (x, y).")
    stick_angle: float = Field(
        3 * math.pi / 4, ge=-math.pi, le=math.pi,
        description="Direction from handle to far end of the stick lying at a reset (rad, counter-clockwise "
        "from +x).",
    )
    toy_position: Point = Field(
        (0.0, 1.2), description="Where the toy lies at a reset (x, y): beyond the arm's reach, within the "
        "stick's."
    )
    reset_every: int = Field(
        20, ge=0, description="Put the stick (released) and the toy back every this many steps, at the end of "
        "the step (0 = never). The arm stays where it is."
    )
    distractor_primitives: int = Field(2, ge=0, le=100, description="Number of primitive spaces with no effect.")
    noise_observables: int = Field(4, ge=0, le=1000, description="Number of white-noise observables, U(0, 1).")
    constant_observables: int = Field(4, ge=0, le=1000, description="Number of constant observables.")
    cats: int = Field(
        2, ge=0, le=100, description="Number of wandering cats: objects on a random walk of their own that "
        "nothing the arm does affects."
    )
    cat_step: float = Field(
        0.03, ge=0.0, description="Standard deviation of a cat's random-walk step per axis and step (its "
        "walk is reflected at the table's edges)."
    )

    @model_validator(mode="after")
    def _a_tool_use_layout(self) -> ToolUseParams:
        """Refuse layouts where the task is not a tool-use task: the stick within the hand's reach, the toy
        beyond it but within the stick's."""
        if any(length <= 0.0 or not math.isfinite(length) for length in self.link_lengths):
            raise ValueError(f"link_lengths must be positive finite numbers, got {self.link_lengths}")
        reach = sum(self.link_lengths)
        handle = math.hypot(*self.stick_handle)
        if handle > reach - self.grasp_radius / 2:
            raise ValueError(f"stick_handle {self.stick_handle} is {handle:.3g} from the base: the hand "
                             f"(reach {reach:.3g}) must be able to come within grasp_radius of it")
        end = (self.stick_handle[0] + self.stick_length * math.cos(self.stick_angle),
               self.stick_handle[1] + self.stick_length * math.sin(self.stick_angle))
        if math.hypot(*end) > reach + self.stick_length:
            raise ValueError(f"the stick lying at {self.stick_handle} along {self.stick_angle:.3g} rad ends at "
                             f"({end[0]:.3g}, {end[1]:.3g}), outside the table "
                             f"(radius {reach + self.stick_length:.3g})")
        toy = math.hypot(*self.toy_position)
        if not reach < toy < reach + self.stick_length:
            raise ValueError(f"toy_position {self.toy_position} is {toy:.3g} from the base: it must lie beyond "
                             f"the hand's reach ({reach:.3g}) and within the stick's end's "
                             f"({reach + self.stick_length:.3g})")
        return self
