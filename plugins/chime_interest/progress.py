"""Competence progress over a window: the interest measure of SAGG-RIAC.

Baranes & Oudeyer (2013), "Active learning of inverse models with
intrinsically motivated goal exploration in robots", §4.1.3: the interest
of a region is the absolute derivative of competence over its last ζ goals,

    interest = | Σ_{older ζ/2} γ_j  −  Σ_{newer ζ/2} γ_j | / ζ,

i.e. half the change of mean competence between the two halves of the
window. With fewer than ζ goals the window is what there is (rounded down
to an even number).
"""

from __future__ import annotations

import numpy as np

__all__ = ["window_progress", "masked_window_progress"]


def window_progress(competences: np.ndarray, window: int) -> float:
    """Progress of a time-ordered competence array over its last ``window`` values."""
    half = min(window, len(competences)) // 2
    if half == 0:
        return 0.0
    n = len(competences)
    newer = competences[n - half :].sum()
    older = competences[n - 2 * half : n - half].sum()
    return abs(float(older - newer)) / (2 * half)


def masked_window_progress(competences: np.ndarray, masks: np.ndarray, window: int) -> np.ndarray:
    """:func:`window_progress` of ``competences[mask]`` for every row of ``masks`` at once.

    ``competences`` is time-ordered, shape ``(n,)``; ``masks`` is ``(m, n)``
    bool. Used to score candidate splits without a Python loop.
    """
    rank = np.cumsum(masks[:, ::-1], axis=1)[:, ::-1]  # 1 = newest member of the row
    half = (np.minimum(window, masks.sum(axis=1)) // 2)[:, None]
    newer = masks & (rank <= half)
    older = masks & (rank > half) & (rank <= 2 * half)
    diff = np.abs(older.astype(float) @ competences - newer.astype(float) @ competences)
    return np.where(half[:, 0] > 0, diff / np.maximum(2 * half[:, 0], 1), 0.0)
