"""One change of H and the evidence behind it: what every hierarchy update logs."""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

__all__ = [
    "ADD_CONTEXT",
    "CREATE",
    "PREDICT_CHANGE",
    "REMOVE_CONTEXT",
    "REPLACE_CONTEXT",
    "REVERSE_EDGE",
    "SWAP_POLICY",
    "HierarchyEvent",
]

# The actions of Algorithm 1, as logged in ``events.jsonl``.
CREATE = "create"  # a new model for an uncovered observable
ADD_CONTEXT = "add_context"  # a context feature added, or some dimensions widened to their whole space
REPLACE_CONTEXT = "replace_context"  # one context feature given way to another
REMOVE_CONTEXT = "remove_context"  # a context feature taken out
SWAP_POLICY = "swap_policy"  # the model acts through another policy space
PREDICT_CHANGE = "predict_change"  # an absolute model (value after the iteration) predicts the change instead
REVERSE_EDGE = "reverse_edge"  # two models that explain each other trade places (logged once for each)


@dataclass(frozen=True)
class HierarchyEvent:
    """One change of H, with the evidence that justified it."""

    iteration: int
    action: str  # create | add_context | replace_context | remove_context | swap_policy | predict_change
    #             | reverse_edge
    outcome: str
    model: str
    previous: str | None
    # The score that decided it, and the previous model's: the gain over the context-only baseline for
    # create, swap_policy, predict_change and reverse_edge, the skill of the whole model for context changes.
    gain: float
    previous_gain: float | None
    samples: int

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)
