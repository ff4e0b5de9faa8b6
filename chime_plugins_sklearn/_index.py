"""Exact k-nearest-neighbour search over a growing point set.

A static KD-tree (``scipy.spatial.cKDTree``) indexes the *head* of the data;
the rows added since the last build (the *tail*) are searched by brute force
and the two answers are merged, so every query is exact. The tree is rebuilt
lazily, at query time, once the tail outgrows ``max(min_tail, tail_factor ·
√n_tree)`` rows.

Why √n and not a fixed fraction of n: a rebuild costs ≈ n log n and is paid
once per tail length T of adds, while every query pays ≈ T for the tail, so
the amortised per-iteration cost ``n log n / T + T`` is smallest for T ≈ √n.
Measured on 5-D points (2 cores): a single cKDTree query costs ≈ 14 µs at any
size from 1k to 100k, a build ≈ 0.3 ms at 1k and ≈ 18 ms at 100k, a brute
scan ≈ 4 µs + 4 ns per tail row; a 10 % tail would cost ≈ 50 µs per query at
100k, the √n tail (≤ ≈ 3,800 rows) ≈ 20 µs.

Batches (random-shooting MPC sends 64–256 rows) would make the brute scan
quadratic, so for large ``rows × tail`` the tail gets its own small tree,
cached until the next add.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.spatial import cKDTree

from chime_plugins_sklearn._growable import GrowableRows

__all__ = ["IncrementalKnnIndex"]

_BRUTE_BATCH_LIMIT = 16_384  # rows × tail above which a batch searches the tail by a tree


def _tree(points: np.ndarray) -> cKDTree:
    # Sliding-midpoint, uncompacted: builds ≈ 2× faster, queries as fast (measured).
    return cKDTree(points, balanced_tree=False, compact_nodes=False)


class IncrementalKnnIndex:
    """Append points, query exact k nearest neighbours (Euclidean)."""

    def __init__(self, dim: int, min_tail: int = 256, tail_factor: float = 12.0):
        if dim < 1:
            raise ValueError(f"a neighbour index needs at least one dimension, got {dim}")
        self._points = GrowableRows(dim)
        self._sqnorms = GrowableRows(1)
        self.min_tail = int(min_tail)
        self.tail_factor = float(tail_factor)
        self._tree: cKDTree | None = None
        self._n_tree = 0
        self._tail_tree: tuple[int, cKDTree] | None = None  # (n at build, tree)

    def __len__(self) -> int:
        return len(self._points)

    @property
    def dim(self) -> int:
        return self._points.dim

    @property
    def points(self) -> np.ndarray:
        """All indexed points (a view)."""
        return self._points.data

    @property
    def n_tree(self) -> int:
        """How many leading points the KD-tree covers (the rest is the tail)."""
        return self._n_tree

    def add(self, points: np.ndarray) -> None:
        """Append ``points`` (shape ``(m, dim)``). O(m) amortised; no rebuild here."""
        self._points.extend(points)
        self._sqnorms.extend(np.einsum("ij,ij->i", points, points)[:, None])

    def query(self, queries: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray]:
        """Distances and indices ``(m, min(k, n))`` of the nearest points, nearest first."""
        n = len(self)
        if n == 0:
            raise ValueError("the neighbour index is empty: add points before querying")
        k = min(int(k), n)
        self._maybe_rebuild()
        if queries.shape[0] == 1:
            d, i = self._query_one(queries[0], k)
            return d[None], i[None]
        parts_d, parts_i = [], []
        m = queries.shape[0]
        if self._n_tree:
            kt = min(k, self._n_tree)
            d, i = self._tree.query(queries, k=kt)
            parts_d.append(np.reshape(d, (m, kt)))
            parts_i.append(np.reshape(i, (m, kt)))
        if n > self._n_tree:
            d, i = self._query_tail(queries, min(k, n - self._n_tree))
            parts_d.append(d)
            parts_i.append(i + self._n_tree)
        if len(parts_d) == 1:
            return parts_d[0], parts_i[0]
        dist = np.concatenate(parts_d, axis=1)
        idx = np.concatenate(parts_i, axis=1)
        rows = np.arange(m)[:, None]
        order = np.argsort(dist, axis=1, kind="stable")[:, :k]
        return dist[rows, order], idx[rows, order]

    def query_one(self, query: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`query` for one point ``(dim,)``: distances and indices ``(min(k, n),)``."""
        n = len(self)
        if n == 0:
            raise ValueError("the neighbour index is empty: add points before querying")
        k = min(int(k), n)
        self._maybe_rebuild()
        return self._query_one(query, k)

    def _query_one(self, query: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray]:
        """The single-query path (the engine's predict): no batch bookkeeping."""
        n = len(self)
        parts_d, parts_i = [], []
        if self._n_tree:
            d, i = self._tree.query(query, k=min(k, self._n_tree))
            parts_d.append(np.atleast_1d(d))
            parts_i.append(np.atleast_1d(i))
        if n > self._n_tree:
            tail = self._points.data[self._n_tree :]
            kk = min(k, tail.shape[0])
            score = self._sqnorms.data[self._n_tree :, 0] - 2.0 * (tail @ query)
            idx = np.argpartition(score, kk - 1)[:kk] if kk < tail.shape[0] else np.arange(tail.shape[0])
            diff = tail[idx] - query
            parts_d.append(np.sqrt(np.einsum("kd,kd->k", diff, diff)))
            parts_i.append(idx + self._n_tree)
        dist = np.concatenate(parts_d) if len(parts_d) > 1 else parts_d[0]
        idx = np.concatenate(parts_i) if len(parts_i) > 1 else parts_i[0]
        order = np.argsort(dist, kind="stable")[:k]
        return dist[order], idx[order]

    def _maybe_rebuild(self) -> None:
        n = len(self)
        if n - self._n_tree > max(self.min_tail, self.tail_factor * math.sqrt(self._n_tree)):
            self._build(n)

    def _build(self, n_tree: int) -> None:
        self._tree = _tree(self._points.data[:n_tree]) if n_tree else None
        self._n_tree = n_tree
        self._tail_tree = None

    def _query_tail(self, queries: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray]:
        n = len(self)
        tail = self._points.data[self._n_tree :]
        m = queries.shape[0]
        if m * tail.shape[0] > _BRUTE_BATCH_LIMIT:
            if self._tail_tree is None or self._tail_tree[0] != n:
                self._tail_tree = (n, _tree(tail))
            d, i = self._tail_tree[1].query(queries, k=k)
            return np.reshape(d, (m, k)), np.reshape(i, (m, k))
        # |x|² − 2 x·q ranks like |x − q|² and is one BLAS call; exact distances
        # are recomputed below for the k rows kept.
        score = self._sqnorms.data[self._n_tree :, 0][None, :] - 2.0 * (queries @ tail.T)
        if k < tail.shape[0]:
            idx = np.argpartition(score, k - 1, axis=1)[:, :k]
        else:
            idx = np.broadcast_to(np.arange(tail.shape[0]), (m, tail.shape[0]))
        diff = tail[idx] - queries[:, None, :]
        dist = np.sqrt(np.einsum("mkd,mkd->mk", diff, diff))
        rows = np.arange(m)[:, None]
        order = np.argsort(dist, axis=1, kind="stable")
        return dist[rows, order], idx[rows, order]

    def __getstate__(self) -> dict:
        return {
            "points": self._points,
            "sqnorms": self._sqnorms,
            "min_tail": self.min_tail,
            "tail_factor": self.tail_factor,
            "n_tree": self._n_tree,
        }

    def __setstate__(self, state: dict) -> None:
        # Trees are not pickled (they would double the size); rebuilding over the
        # same head gives the same answers.
        self._points = state["points"]
        self._sqnorms = state["sqnorms"]
        self.min_tail = state["min_tail"]
        self.tail_factor = state["tail_factor"]
        self._tail_tree = None
        self._build(state["n_tree"])
