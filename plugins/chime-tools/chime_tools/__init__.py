"""chime-tools: a tool-use benchmark world for CHIME (arm, stick, toy, and distractors)."""

from __future__ import annotations

from typing import TYPE_CHECKING

from chime_core.lazy import lazy_attributes
from chime_tools.params import ToolUseParams

if TYPE_CHECKING:
    from chime_tools.environment import ToolUseEnvironment

__all__ = ["ToolUseEnvironment", "ToolUseParams"]

#: The world itself, imported on first use: registering the plugin imports only its parameters.
_LAZY: dict[str, str] = {"ToolUseEnvironment": "chime_tools.environment"}

__getattr__ = lazy_attributes(__name__, _LAZY)
