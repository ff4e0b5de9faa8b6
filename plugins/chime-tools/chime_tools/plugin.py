"""Registers the tool-use world with CHIME (entry point ``tools`` in group ``chime``).

Light: the world itself (and numpy) loads when one is built.
"""

from chime_core.hookspecs import hookimpl
from chime_core.registry import Registrar
from chime_tools.params import ToolUseParams


@hookimpl
def chime_register(registry: Registrar) -> None:
    registry.add("environment", "tool_use", "chime_tools.environment:ToolUseEnvironment", params=ToolUseParams,
                 summary="An arm with a gripper, a stick to grasp and a toy only the stick reaches (tool use).")
