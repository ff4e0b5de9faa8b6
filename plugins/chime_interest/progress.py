"""Competence progress over a window: the interest measure of SAGG-RIAC.

Baranes & Oudeyer (2013), "Active learning of inverse models with
intrinsically motivated goal exploration in robots", §4.1.3: the interest
of a region is the absolute derivative of competence over its last ζ goals,

    interest = | Σ_{older ζ/2} γ_j  −  Σ_{newer ζ/2} γ_j | / ζ,

i.e. half the change of mean competence between the two halves of the
window. With fewer than ζ goals the window is what there is (rounded down
to an even number).

``noise`` > 0 counts only the progress that stands out of the noise: the
change of mean is first reduced by ``noise`` standard errors of that change
(from the competences' spread in each half), and never goes below 0. Flat
but noisy competence otherwise looks like progress: on the room, the
nearest-pillar and nearest-spot models, whose competence jumps between two
values, drew twice the goal episodes of the object models, whose competence
is flat near 0.1 (the objects need practising for the levels above them).
"""

from __future__ import annotations

import numpy as np

__all__ = ["masked_window_progress", "window_progress"]


def window_progress(competences: np.ndarray, window: int, noise: float = 0.0) -> float:
    """Progress of a time-ordered competence array over its last ``window`` values."""
    half = min(window, len(competences)) // 2
    if half == 0:
        return 0.0
    n = len(competences)
    newer = competences[n - half :]
    older = competences[n - 2 * half : n - half]
    change = abs(float(older.sum() - newer.sum())) / half
    if noise > 0.0:
        change -= noise * float(np.sqrt((older.var() + newer.var()) / half))
    return max(change, 0.0) / 2


def masked_window_progress(
    competences: np.ndarray, masks: np.ndarray, window: int, noise: float = 0.0
) -> np.ndarray:
    """:func:`window_progress` of ``competences[mask]`` for every row of ``masks`` at once.

    ``competences`` is time-ordered, shape ``(n,)``; ``masks`` is ``(m, n)``
    bool. Used to score candidate splits without a Python loop.
    """
    rank = np.cumsum(masks[:, ::-1], axis=1)[:, ::-1]  # 1 = newest member of the row
    half = np.minimum(window, masks.sum(axis=1)) // 2
    h = np.maximum(half, 1)
    newer = (masks & (rank <= half[:, None])).astype(float)
    older = (masks & (rank > half[:, None]) & (rank <= 2 * half[:, None])).astype(float)
    mean_new, mean_old = newer @ competences / h, older @ competences / h
    change = np.abs(mean_old - mean_new)
    if noise > 0.0:
        squares = competences**2
        var_new = np.maximum(newer @ squares / h - mean_new**2, 0.0)
        var_old = np.maximum(older @ squares / h - mean_old**2, 0.0)
        change = change - noise * np.sqrt((var_new + var_old) / h)
    return np.where(half > 0, np.maximum(change, 0.0) / 2, 0.0)
