"""Stage 1 of candidate evaluation: a cheap, vectorised dependence screen.

With n spaces there are about n² (outcome, policy) pairs; only the few that
show *any* dependence deserve the k-NN evaluation of stage 2. The screen is
the bias-corrected squared distance correlation (Székely & Rizzo 2014) of a
policy space's changes with each outcome's, on a small subsample enriched
with the rows where rare outcomes change (:mod:`.subsample`); pairs under
``screen_threshold`` are not evaluated (docs/decisions/0017).
"""

from __future__ import annotations

import numpy as np

__all__ = ["distance_correlations", "u_centered"]

MIN_ROWS = 8  # rows below which every correlation is reported as 0: too few to U-centre meaningfully


def _pairwise(x: np.ndarray) -> np.ndarray:
    """Euclidean distance matrices: ``x`` (k, n, d) → (k, n, n), float32 for speed."""
    x = x.astype(np.float32, copy=False)
    if x.shape[2] == 1:
        dist: np.ndarray = np.abs(x[:, :, None, 0] - x[:, None, :, 0])
        return dist
    sq = np.zeros((x.shape[0], x.shape[1], x.shape[1]), dtype=np.float32)
    for d in range(x.shape[2]):
        diff = x[:, :, None, d] - x[:, None, :, d]
        sq += diff * diff
    return np.sqrt(sq)


def u_centered(dist: np.ndarray) -> np.ndarray:
    """U-centre distance matrices (k, n, n) in place; the diagonal is set to 0."""
    n = dist.shape[-1]
    row = dist.sum(axis=-1, keepdims=True) / (n - 2)
    col = dist.sum(axis=-2, keepdims=True) / (n - 2)
    tot = dist.sum(axis=(-1, -2), keepdims=True) / ((n - 1) * (n - 2))
    dist -= row
    dist -= col
    dist += tot
    idx = np.arange(n)
    dist[..., idx, idx] = 0.0
    return dist


def distance_correlations(feature: np.ndarray, outcomes: list[np.ndarray], chunk: int = 16) -> np.ndarray:
    """Bias-corrected squared distance correlation of ``feature`` with each outcome.

    ``feature`` is (n, d); each outcome (n, d_k). Returns one value per
    outcome, clipped to [0, 1]; 0 for a constant outcome.
    """
    n = feature.shape[0]
    if n < MIN_ROWS:
        return np.zeros(len(outcomes))
    a = u_centered(_pairwise(feature[None]))[0]
    aa = float(np.sum(a.astype(np.float64) ** 2))
    out = np.zeros(len(outcomes))
    # Group outcomes by dimension so each chunk is one array operation.
    by_dim: dict[int, list[int]] = {}
    for i, y in enumerate(outcomes):
        by_dim.setdefault(y.shape[1], []).append(i)
    for idx in by_dim.values():
        for s in range(0, len(idx), chunk):
            part = idx[s : s + chunk]
            y = np.stack([outcomes[i] for i in part])
            b = u_centered(_pairwise(y))
            flat = b.reshape(len(part), -1)
            ab = flat @ a.reshape(-1)
            bb = np.einsum("kj,kj->k", flat, flat)
            denom = np.sqrt(np.maximum(aa * bb, 0.0))
            val = np.divide(ab, denom, out=np.zeros_like(ab), where=denom > 1e-300)
            out[part] = np.clip(val, 0.0, 1.0)
    return out
