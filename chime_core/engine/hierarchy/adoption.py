"""Putting a chosen candidate into H: build its model, record its gain, log the event.

A model rebuilt from a previous one keeps its creation time and whatever the
builder carries over; every adopted model is refined again until it settles.
"""

from __future__ import annotations

from collections.abc import Callable

from chime_core.engine.hierarchy.candidates import Candidate
from chime_core.engine.hierarchy.events import HierarchyEvent
from chime_core.engine.hierarchy.schedule import RefinementSchedule
from chime_core.engine.hierarchy.structure import Hierarchy
from chime_core.engine.model import LearnedModel

__all__ = ["BuildModel", "adopt"]

# build(structure, created_at) for a new model, build(structure, created_at, previous=old) for a rebuilt one
BuildModel = Callable[..., LearnedModel]


def adopt(
    hierarchy: Hierarchy,
    build: BuildModel,
    schedule: RefinementSchedule,
    iteration: int,
    chosen: Candidate,
    previous: str | None,
    previous_gain: float | None,
    samples: int,
) -> HierarchyEvent:
    """Put ``chosen`` in H for its outcome (a new model, or one rebuilt from the model labelled
    ``previous``) with its score as the model's gain; log it with ``previous_gain`` and ``samples``."""
    outcome, structure = chosen.structure.outcome, chosen.structure
    old = hierarchy.models.get(outcome) if previous else None
    created = iteration if old is None else old.created_at
    hierarchy.models[outcome] = build(structure, created) if old is None else build(structure, created, previous=old)
    hierarchy.gains[outcome] = chosen.score
    schedule.changed(outcome)
    return HierarchyEvent(iteration, chosen.action, outcome, structure.label, previous, chosen.score,
                          previous_gain, samples)
