"""chime-switch: a point agent, a two-pad switch and a lamp that follows it in the same step, for CHIME."""

from __future__ import annotations

from typing import TYPE_CHECKING

from chime_core.lazy import lazy_attributes
from chime_switch.params import SwitchLampParams

if TYPE_CHECKING:
    from chime_switch.environment import SwitchLampEnvironment

__all__ = ["SwitchLampEnvironment", "SwitchLampParams"]

#: The world itself, imported on first use: registering the plugin imports only its parameters.
_LAZY: dict[str, str] = {"SwitchLampEnvironment": "chime_switch.environment"}

__getattr__ = lazy_attributes(__name__, _LAZY)
