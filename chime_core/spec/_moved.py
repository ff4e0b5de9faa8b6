"""Keys a spec may still carry from an earlier layout of the settings, and where each went.

A spec written for an earlier version must fail with the new place of each
key it uses, not with an unknown-key error that leaves the user guessing.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

__all__ = ["moved_key_problems"]

_LEARN, _TEST = "learner.execution.learning", "learner.execution.testing"


def _both(new: str) -> str:
    return f"moved to {_LEARN}.{new} (the testbench's: {_TEST}.{new})"


#: ``old dotted key -> what became of it``, for every key an earlier layout had.
MOVED: dict[str, str] = {
    "learner.goals": "retired: goals are values of the outcome space (the interest model's own)",
    "learner.goal_change": "retired with learner.goals",
    **{f"learner.hierarchy.{key}": f"moved to learner.hierarchy.statistics.{key}"
       for key in ("screen_threshold", "screen_samples", "evaluation_samples", "min_events", "min_samples",
                   "chance_scale")},
    "learner.execution.step_budget": _both("step_budget"),
    "learner.execution.tolerance": _both("tolerance"),
    "learner.execution.context_planning": _both("contexts.planning"),
    "learner.execution.context_tolerance": _both("contexts.tolerance"),
    "learner.execution.context_budget": _both("contexts.budget"),
    "learner.execution.context_noise": f"moved to {_LEARN}.contexts.noise (tests never add it)",
    "learner.execution.free_context_tolerance": f"moved to {_TEST}.contexts.free_tolerance (learning never "
                                                "uses it)",
    **{f"learner.execution.shooting_{key}": _both(f"shooting.{key}")
       for key in ("samples", "horizon", "refinements", "elites")},
    **{f"learner.execution.chain_{key}": _both(f"chain.{key}")
       for key in ("samples", "horizon", "refinements", "step_cost", "spread")},
    "learner.execution.chain_learning": f"moved to {_LEARN}.chain.enabled",
    "learner.execution.chain_fallback": "retired: a test whose chained search sees no way to its goal looks twice "
                                        "as far, then ends the pursuit; learning always falls back to the "
                                        "inverse model",
    "evaluation.step_budget": f"moved to {_TEST}.step_budget",
    "evaluation.execution": f"moved: the testbench's execution settings are {_TEST} (step_budget, tolerance, "
                            "shooting, contexts, chain), given in full rather than as changes of the learner's",
}


def _present(data: Mapping[str, Any], dotted: str) -> bool:
    node: Any = data
    for part in dotted.split("."):
        if not isinstance(node, Mapping) or part not in node:
            return False
        node = node[part]
    return True


def moved_key_problems(data: Mapping[str, Any]) -> list[str]:
    """One line per key of ``data`` that an earlier layout had, saying where it went."""
    return [f"{old}: {fate}" for old, fate in MOVED.items() if _present(data, old)]
