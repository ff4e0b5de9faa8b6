"""The rows a judge looks at: a subsample of bounded size that keeps the rare events.

Both stages of candidate evaluation (the distance-correlation screen and the
k-NN gain) read a subsample of D; an outcome that changes on few rows would
drop out of a uniform one.
"""

from __future__ import annotations

import numpy as np

__all__ = ["enriched_subsample"]

RARE_BUDGET_DIVISOR = 2  # the rows of rare events get at most 1/this of the budget, shared by the outcomes


def enriched_subsample(
    candidates: np.ndarray, event_masks: list[np.ndarray], size: int, rng: np.random.Generator
) -> np.ndarray:
    """Up to ``size`` rows of ``candidates``: rare-event rows first, then random ones.

    ``event_masks`` flag, over ``candidates``, the rows where a rare outcome
    changed. Half the budget goes to those rows (shared fairly), the rest is
    uniform, so that an outcome that changes in 1 % of iterations is still seen.
    """
    if len(candidates) <= size:
        return candidates
    chosen: set[int] = set()
    if event_masks:
        per_mask = max(1, (size // RARE_BUDGET_DIVISOR) // len(event_masks))
        for mask in event_masks:
            hits = np.flatnonzero(mask)
            if len(hits) > per_mask:
                hits = rng.choice(hits, per_mask, replace=False)
            chosen.update(hits.tolist())
    rest = np.setdiff1d(np.arange(len(candidates)), np.fromiter(chosen, int, len(chosen)))
    need = size - len(chosen)
    if need > 0 and len(rest):
        chosen.update(rng.choice(rest, min(need, len(rest)), replace=False).tolist())
    subsample: np.ndarray = candidates[np.sort(np.fromiter(chosen, int, len(chosen)))]
    return subsample
