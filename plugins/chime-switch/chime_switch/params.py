"""Parameters of the ``switch_lamp`` environment: pydantic only, so that registering the plugin and reading a
spec import neither numpy nor the world.

The defaults are the benchmark: the world with its 17 distractor spaces (6 useless primitives, 5 noise and
5 constant observables, 1 wanderer). Lengths are in units of the box's side, which is 1.
"""

from __future__ import annotations

import math

from pydantic import BaseModel, ConfigDict, Field, model_validator

__all__ = ["Point", "SwitchLampParams"]

Point = tuple[float, float]


class SwitchLampParams(BaseModel):
    """A point agent in the unit box, a switch set by two pads, a lamp that follows the switch."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    max_step: float = Field(
        0.1, gt=0.0, le=1.0,
        description="Displacement of the agent per axis for a 'move' command of 1 (box side 1); the agent is "
        "clipped to the box.",
    )
    pad_on: Point = Field(
        (0.25, 0.75), description="Centre of the pad that sets the switch to 1 when a step ends on it."
    )
    pad_off: Point = Field(
        (0.75, 0.25), description="Centre of the pad that sets the switch to 0 when a step ends on it."
    )
    pad_radius: float = Field(
        0.15, gt=0.0, le=0.5, description="Radius of each pad: a step ends on a pad when the agent lies within it."
    )
    lamp_rate: float = Field(
        0.2, gt=0.0, le=1.0,
        description="Share of the way from its level toward the switch's new value that the lamp goes in each "
        "step (1: the lamp copies the switch).",
    )
    wanderers: int = Field(
        1, ge=0, le=20,
        description="Distractor points 'wanderer_i' that random-walk in the box by themselves (never controllable).",
    )
    wanderer_step: float = Field(
        0.03, gt=0.0, le=0.5,
        description="Standard deviation per axis of a wanderer's step, reflected at the walls.",
    )
    distractor_primitives: int = Field(
        6, ge=0, le=200, description="Number of 1-D primitive spaces 'distractor_i' in [-1, 1] that have no effect."
    )
    noise_observables: int = Field(
        5, ge=0, le=200,
        description="Number of 1-D observables 'noise_i' of white noise in [0, 1], drawn anew each step.",
    )
    constant_observables: int = Field(
        5, ge=0, le=200, description="Number of 1-D observables 'constant_i' with a fixed value (low == high)."
    )

    @model_validator(mode="after")
    def _pads_fit_apart(self) -> SwitchLampParams:
        """Both pads lie in the box, and apart: a step cannot end on both at once."""
        r = self.pad_radius
        for name, (x, y) in (("pad_on", self.pad_on), ("pad_off", self.pad_off)):
            if not (r <= x <= 1.0 - r and r <= y <= 1.0 - r):
                raise ValueError(f"{name} {(x, y)} with pad_radius {r:g} does not fit in the unit box "
                                 f"(its centre must lie in [{r:g}, {1.0 - r:g}]²)")
        if math.dist(self.pad_on, self.pad_off) <= 2.0 * r:
            raise ValueError(f"pad_on {self.pad_on} and pad_off {self.pad_off} overlap with pad_radius {r:g}; "
                             f"their centres must be more than {2.0 * r:g} apart")
        return self
