"""Telling when a test's pursuit has come back to where it already stood.

A model that chooses what it asks by its inverse look-up alone answers the
same from the same state: where every space the hierarchy reads stands as it
stood before, the pursuit is going round a loop it has been round. Going on
brings it back to each state of the loop in turn and no nearer; the testbench
ends it at the loop's closest approach (:class:`Loops`, used by
``pursuit.pursue`` when the executor's strategy ``ends_loops``).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from chime_core.engine.execution.executor import Executor

__all__ = ["Loops"]


class Loops:
    """Where one pursuit has stood, compared bit for bit, and the gap to its target at each step.

    The state is the value of every observable space a model of the hierarchy reads (the outcomes, the
    observable policy spaces and the contexts), listed once when the pursuit starts: spaces no model
    reads (a distractor that wanders by itself) change no answer, and are left out.
    """

    def __init__(self, ex: Executor) -> None:
        spaces: set[str] = set()
        for model in ex.hierarchy.models.values():
            spaces.add(model.outcome)
            spaces.update(ref.space for ref in model.structure.contexts)
            if not ex.layout.is_primitive(model.structure.policy):
                spaces.add(model.structure.policy)
        self._spaces = sorted(spaces)
        self._first_seen: dict[bytes, int] = {}
        self._gaps: list[float] = []

    def at_closest_of_loop(self, ex: Executor, gap: float) -> bool:
        """Record this step (the state of ``ex``'s world now, ``gap`` to the target); True when the pursuit
        stood exactly there before and no step since came nearer the target than it stands now."""
        key = b"".join(ex.value_of(space).tobytes() for space in self._spaces)
        first = self._first_seen.setdefault(key, len(self._gaps))
        self._gaps.append(gap)
        return first < len(self._gaps) - 1 and gap <= min(self._gaps[first:])
