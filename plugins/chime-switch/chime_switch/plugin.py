"""Registers the switch-and-lamp world with CHIME (entry point ``switch`` in group ``chime``).

Light: the world itself (and numpy) loads when one is built.
"""

from typing import Any

from chime_core.hookspecs import hookimpl
from chime_switch.params import SwitchLampParams


@hookimpl
def chime_register(registry: Any) -> None:
    registry.add("environment", "switch_lamp", "chime_switch.environment:SwitchLampEnvironment",
                 params=SwitchLampParams,
                 summary="A point agent, a two-pad switch and a lamp that follows the switch in the same step.")
