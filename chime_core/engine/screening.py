"""Stage 1 of candidate evaluation: a cheap, vectorised dependence screen.

With ~110 spaces there are ~10⁴ (outcome, policy) pairs; only the few that
show *any* dependence deserve the k-NN evaluation. DESIGN §9 measured that
bias-corrected distance correlation (Székely & Rizzo 2014) on a 300-row
subsample enriched with the rows where rare outcomes change separates every
true edge from all live distractor pairs at a cut of ≈ 0.03.
"""

from __future__ import annotations

import numpy as np

__all__ = ["u_centered", "distance_correlations", "enriched_subsample"]


def _pairwise(x: np.ndarray) -> np.ndarray:
    """Euclidean distance matrices: ``x`` (k, n, d) → (k, n, n), float32 for speed."""
    x = x.astype(np.float32, copy=False)
    if x.shape[2] == 1:
        return np.abs(x[:, :, None, 0] - x[:, None, :, 0])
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
    if n < 8:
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


def enriched_subsample(
    candidates: np.ndarray, event_masks: list[np.ndarray], size: int, rng: np.random.Generator
) -> np.ndarray:
    """Up to ``size`` rows of ``candidates``: rare-event rows first, then random ones.

    ``event_masks`` flag, over ``candidates``, the rows where a rare outcome
    changed. Half the budget goes to those rows (shared fairly), the rest is
    uniform, so that an object pushed in 1 % of iterations is still seen.
    """
    if len(candidates) <= size:
        return candidates
    chosen: set[int] = set()
    if event_masks:
        per_mask = max(1, (size // 2) // len(event_masks))
        for mask in event_masks:
            hits = np.flatnonzero(mask)
            if len(hits) > per_mask:
                hits = rng.choice(hits, per_mask, replace=False)
            chosen.update(hits.tolist())
    rest = np.setdiff1d(np.arange(len(candidates)), np.fromiter(chosen, int, len(chosen)))
    need = size - len(chosen)
    if need > 0 and len(rest):
        chosen.update(rng.choice(rest, min(need, len(rest)), replace=False).tolist())
    return candidates[np.sort(np.fromiter(chosen, int, len(chosen)))]
