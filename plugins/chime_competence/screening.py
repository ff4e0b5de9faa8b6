"""Cheap dependence measures for judging candidate models from data alone.

Prototype measurements: a two-stage screen separated every true
edge of the room from ~3,300 distractor pairs —

1. :func:`distance_correlation` (bias-corrected) on a ~300-iteration
   subsample, keep pairs above ≈ 0.03;
2. :func:`knn_skill`, leave-one-out k-NN skill, compared with a context-only
   baseline (see :class:`chime_competence.knn_gain.KnnGain`) on up to
   ~2,000 iterations for the survivors.

Both are plain vectorised functions so the engine can call them on its own
subsamples.
"""

from __future__ import annotations

from collections import OrderedDict

import numpy as np
from scipy.spatial.distance import cdist

from chime_plugins_sklearn.kdtree import KdTree

__all__ = ["NeighbourMemo", "as_columns", "distance_correlation", "knn_skill"]

_ZERO_VARIANCE = 1e-20
_NEIGHBOURS_KEPT = 32  # leave-one-out neighbour lists a memo keeps (the most recently searched)


def as_columns(name: str, values: np.ndarray, rows: int | None = None) -> np.ndarray:
    """``values`` as a 2-D float array (a 1-D array is one column), checking the row count."""
    arr = np.asarray(values, dtype=float)
    if arr.ndim == 1:
        arr = arr[:, None]
    if arr.ndim != 2:
        raise ValueError(f"{name} must be 1-D or 2-D (rows = iterations), got shape {arr.shape}")
    if rows is not None and arr.shape[0] != rows:
        raise ValueError(f"{name} has {arr.shape[0]} rows, expected {rows} (one per iteration, like the outcomes)")
    return arr


class NeighbourMemo:
    """The leave-one-out neighbour lists of the last few inputs searched, kept by their exact content.

    Which rows are a row's nearest depends on the (standardised, weighted,
    jittered) inputs and ``k`` alone, not on the outcome predicted from them;
    a judge that scores several outcomes, or several forms of one outcome,
    on the same inputs drawn with the same random numbers asks for the same
    lists again. A hit is an equal array, compared in full, so an answer
    from the memo is the search's to the last bit. A memo is not pickled
    (a copy searches afresh and finds the same lists).
    """

    def __init__(self, size: int = _NEIGHBOURS_KEPT) -> None:
        self.size = int(size)
        self._kept: OrderedDict[tuple[int, tuple[int, ...], int], tuple[np.ndarray, np.ndarray]] = OrderedDict()

    def neighbours(self, Z: np.ndarray, k: int) -> np.ndarray:
        """The ``(n, k)`` indices of each row's ``k`` nearest other rows of ``Z`` (see :func:`knn_skill`),
        not to be written to."""
        key = (hash(Z.tobytes()), Z.shape, k)
        kept = self._kept.pop(key, None)
        if kept is None or not np.array_equal(kept[0], Z):
            found = _loo_neighbours(Z, k)
            found.flags.writeable = False  # handed out as kept
            kept = (Z.copy(), found)
        self._kept[key] = kept
        if len(self._kept) > self.size:
            self._kept.popitem(last=False)
        return kept[1]

    def __getstate__(self) -> dict:
        return {"size": self.size}

    def __setstate__(self, state: dict) -> None:
        self.__init__(state["size"])


def _loo_neighbours(Z: np.ndarray, k: int) -> np.ndarray:
    """Each row's ``k`` nearest other rows of ``Z`` (a KD-tree query of ``k + 1``, self dropped)."""
    n = Z.shape[0]
    # Exact neighbours; the tree's distances are the squares summed column by column (chime_plugins_sklearn.kdtree),
    # so another tree that sums in another order could rank rows a last bit apart differently.
    _, idx = KdTree(Z).query(Z, k + 1)
    # Drop self wherever it appears (first, unless exact ties remain); else drop the farthest.
    is_self = idx == np.arange(n)[:, None]
    is_self[~is_self.any(axis=1), -1] = True
    neighbours: np.ndarray = idx[~is_self].reshape(n, k)
    return neighbours


def knn_skill(
    X: np.ndarray,
    Y: np.ndarray,
    k: int,
    rng: np.random.Generator,
    jitter: float = 1e-6,
    weights: np.ndarray | None = None,
    memo: NeighbourMemo | None = None,
) -> float:
    """Leave-one-out k-NN skill of predicting ``Y`` from ``X``: 1 − MSE / Var.

    The R² of each outcome dimension, averaged with weights proportional to
    its variance (so ``1 − ΣMSE / ΣVar``). Inputs are standardised per column
    (constant columns dropped) and get a tiny Gaussian jitter from ``rng``
    (``jitter`` in standard deviations) so that tied inputs — objects at
    rest, a discrete reward — do not all share one neighbour list. Each row
    is predicted by the mean of its ``k`` nearest other rows (KD-tree query
    of ``k + 1``, self dropped). 0 means "no better than the mean"; it can
    be negative. No input columns, or a constant ``Y``, give 0.0.
    ``weights`` (one per column of ``X``) scale the standardised columns.
    ``memo`` keeps the neighbour lists of recent inputs (:class:`NeighbourMemo`).
    """
    X = as_columns("X", X)
    Y = as_columns("Y", Y, X.shape[0])
    n = X.shape[0]
    var = Y.var(axis=0)
    if X.shape[1] == 0 or n < 3 or var.sum() <= _ZERO_VARIANCE:
        return 0.0
    mean, sd = X.mean(axis=0), X.std(axis=0)
    live = sd > 1e-12 * (1.0 + np.abs(mean))
    if not live.any():
        return 0.0
    Z = (X[:, live] - mean[live]) / sd[live]
    if weights is not None:
        Z = Z * np.asarray(weights, dtype=float).reshape(-1)[live]
    if jitter > 0:
        Z = Z + rng.normal(0.0, jitter, Z.shape)
    k = max(1, min(int(k), n - 1))
    neighbours = _loo_neighbours(Z, k) if memo is None else memo.neighbours(Z, k)
    pred = Y[neighbours].mean(axis=1)
    mse = ((pred - Y) ** 2).mean(axis=0)
    return float(1.0 - mse.sum() / var.sum())


def distance_correlation(x: np.ndarray, y: np.ndarray) -> float:
    """Bias-corrected distance correlation of ``x`` and ``y`` (rows paired), in [0, 1].

    Székely & Rizzo (2014), "Partial distance correlation with methods for
    dissimilarities", Ann. Statist. 42(6): U-centred distance matrices give
    an unbiased dCov², and their normalised inner product R*ₙ is an
    (approximately) unbiased estimate of the *squared* population distance
    correlation. It is ≈ 0 (either sign, by sampling noise) for independent
    data and detects any dependence, not only linear. Negative estimates
    are returned as 0. O(n²) time and memory: meant for subsamples of a few
    hundred rows (≈ 300). Constant ``x`` or ``y``, or n < 4, give 0.0.
    """
    x = as_columns("x", x)
    y = as_columns("y", y, x.shape[0])
    n = x.shape[0]
    if n < 4:
        return 0.0
    if not (np.all(np.isfinite(x)) and np.all(np.isfinite(y))):
        raise ValueError("distance_correlation: x and y must be finite")
    a = _u_centred(cdist(x, x))
    b = _u_centred(cdist(y, y))
    aa, bb = float(np.vdot(a, a)), float(np.vdot(b, b))
    if aa <= 0.0 or bb <= 0.0:
        return 0.0
    r = float(np.vdot(a, b)) / np.sqrt(aa * bb)  # the 1 / (n(n-3)) factors cancel
    return float(min(max(r, 0.0), 1.0))


def _u_centred(d: np.ndarray) -> np.ndarray:
    """U-centring of a distance matrix (Székely & Rizzo 2014, Definition 1); zero diagonal."""
    n = d.shape[0]
    rows = d.sum(axis=1) / (n - 2)
    total = d.sum() / ((n - 1) * (n - 2))
    u = d - rows[:, None] - rows[None, :] + total
    np.fill_diagonal(u, 0.0)
    return u
