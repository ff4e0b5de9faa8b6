"""Named exceptions, so callers can tell a user's mistake from a bug.

Everything derived from :class:`ChimeError` is a *user error*: the CLI prints
its message and exits with status 2, without a traceback.
"""

from __future__ import annotations

import difflib
from collections.abc import Iterable

__all__ = [
    "ChimeError",
    "NoPlanError",
    "ObservationError",
    "PluginError",
    "SpecError",
    "UnknownComponentError",
    "did_you_mean",
]


class ChimeError(Exception):
    """A problem the user can fix (bad spec, missing plugin, bad folder)."""


class SpecError(ChimeError):
    """A spec file that cannot be read or does not validate."""


class PluginError(ChimeError):
    """A plugin that is broken, duplicated or unknown."""


class UnknownComponentError(PluginError):
    """A component name that no installed plugin provides."""


class ObservationError(PluginError):
    """An environment returned an observation that breaks its own declaration: wrong shape, not a finite
    number, or outside its spaces' bounds. Learning from it would corrupt the run, so the run stops."""


class NoPlanError(Exception):
    """A planner found no sequence of sub-goals to the goal.

    Not a user error: the engine catches it and records a failed attempt.
    """


def did_you_mean(word: str, choices: Iterable[str]) -> str:
    """``" (did you mean 'x'?)"`` when a close match exists, else ``""``."""
    close = difflib.get_close_matches(str(word), list(choices), n=1, cutoff=0.6)
    return f" (did you mean {close[0]!r}?)" if close else ""
