"""Exact k-nearest-neighbour search over a growing point set.

A static KD-tree (:class:`~chime_plugins_sklearn.kdtree.KdTree`) indexes the *head* of the data;
the rows added since the last build (the *tail*) are searched by brute force
and the two answers are merged, so every query is exact. The tree is rebuilt
lazily, at query time, once the tail outgrows ``max(min_tail, tail_factor ·
√n_tree)`` rows, or once what the tail costs the queries pays for a build
(the *rent*, below).

Why √n and not a fixed fraction of n: a rebuild costs ≈ n log n and is paid
once per tail length T of adds, while every query pays ≈ T for the tail, so
the amortised per-iteration cost ``n log n / T + T`` is smallest for T ≈ √n.

Batches (random-shooting MPC sends 64–256 rows) would make the brute scan
quadratic, so for large ``rows × tail`` the tail gets its own small tree,
cached until the next add.

The √n rule prices a tail by one query per add, but the engine's shooting
sends many batches per add, and then a tail costs more than a rebuild. So
the index also counts the *rent* of the queries, what the tail adds to them
by a cost model (``_tail_cost``), and rebuilds at a query once a build is
cheaper: when the part of the rent that grows with the tail, paid since the
last build, reaches the cost of a build (rent until the rent has paid for
buying: the √n rule's balance, for any number of queries per add), or when
the queries between the previous two adds rented for more than a build
(they predict the next ones, and rebuilding at the first of them spares all
their rent). A testbench's copy, queried without adds, rebuilds once. The
measurements behind the cost model are in docs/decisions/0096.

The tree and the brute scan find the same neighbours at the same
distances, to the last bit (:func:`~chime_plugins_sklearn.kdtree.distances`), so when the index rebuilds
never changes an answer. For the same reason a single query asked again
after a few adds can start from its remembered answer and scan only the rows
added since (:class:`_Recall`): the engine asks the same goal, and the same
anchor of a local fit, once per attempt while it pursues a goal.
"""

from __future__ import annotations

import bisect
import math
from collections import OrderedDict

import numpy as np

from chime_plugins_sklearn._growable import GrowableRows
from chime_plugins_sklearn.kdtree import KdTree, distance, distances

__all__ = ["IncrementalKnnIndex"]

_BRUTE_BATCH_LIMIT = 16_384  # rows × tail above which a batch searches the tail by a tree
_RECALLED = 32  # single queries whose answers an index remembers (the most recently asked)
_RECALL_SCAN = 64  # rows added since a remembered answer beyond which a fresh search is asked instead

# The cost model of the rent (µs; only the ratios matter: docs/decisions/0096).
_BUILD_US_PER_NLOGN = 0.008
_TAIL_US_ONE, _TAIL_US_ONE_PER_ROW = 10.0, 0.004  # what a tail adds to a single query
_TAIL_US_BATCH, _TAIL_US_BATCH_PER_PAIR = 60.0, 0.015  # ... and to a batch, per query row × tail row
_TAIL_US_BATCH_MAX = 250.0  # past _BRUTE_BATCH_LIMIT pairs the tail's own tree caps it


def _tail_cost(rows: int, tail: int, fixed: bool = True) -> float:
    """What a tail of ``tail`` rows adds to a query of ``rows`` rows (µs, the cost model above).

    ``fixed=False``: only the part that grows with the tail, which a rebuild
    removes for good; the fixed part comes back with the next add.
    """
    if tail == 0:
        return 0.0
    if rows == 1:
        return _TAIL_US_ONE * fixed + _TAIL_US_ONE_PER_ROW * tail
    return min(_TAIL_US_BATCH * fixed + _TAIL_US_BATCH_PER_PAIR * rows * tail, _TAIL_US_BATCH_MAX)


class _Recall:
    """The answers to the last few single queries, each brought up to date from the rows added since.

    The ``k`` nearest of ``n`` points are the ``k`` nearest of the remembered
    answer over the first ``n_seen`` points and the rows added after them, so
    scanning those rows (:func:`~chime_plugins_sklearn.kdtree.distances`, the tree's own sums) gives what
    a fresh search gives. Entries are keyed by the query's bytes and ``k``;
    the least recently asked is forgotten first.
    """

    def __init__(self) -> None:
        self._answers: OrderedDict[tuple[bytes, int], tuple[int, np.ndarray, np.ndarray]] = OrderedDict()

    def answer(self, key: tuple[bytes, int], query: np.ndarray,
               points: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
        """The remembered answer for ``key`` over all of ``points`` (kept as the most recent), or None
        (never asked, forgotten, or too many rows added since: a search is cheaper)."""
        kept = self._answers.pop(key, None)
        if kept is None:
            return None
        n_seen, dist, idx = kept
        n = points.shape[0]
        if n != n_seen:
            if n - n_seen > _RECALL_SCAN:
                return None
            dist, idx = _brought_up(dist, idx, query, points, n_seen, min(key[1], n))
        self._answers[key] = (n, dist, idx)
        return dist, idx

    def keep(self, key: tuple[bytes, int], n: int, dist: np.ndarray, idx: np.ndarray) -> None:
        """Remember a searched answer over the first ``n`` points; its arrays become read-only (they are
        handed out as they are kept)."""
        dist.flags.writeable = idx.flags.writeable = False
        self._answers[key] = (n, dist, idx)
        if len(self._answers) > _RECALLED:
            self._answers.popitem(last=False)


def _brought_up(dist: np.ndarray, idx: np.ndarray, query: np.ndarray, points: np.ndarray, n_seen: int,
                limit: int) -> tuple[np.ndarray, np.ndarray]:
    """The ``limit`` nearest of ``points`` from the answer (``dist``, ``idx``) over its first ``n_seen``."""
    n = points.shape[0]
    if n - n_seen == 1:  # one row since (an attempt's example): insert it, after any equal distance
        new = distance([a - b for a, b in zip(points[n_seen].tolist(), query.tolist())])
        if len(dist) == limit and not new < dist[-1]:
            return dist, idx  # not nearer than the farthest kept: the answer stands
        at = bisect.bisect_right(dist.tolist(), new)
        dist = np.concatenate((dist[:at], (new,), dist[at : limit - 1]))
        idx = np.concatenate((idx[:at], (n_seen,), idx[at : limit - 1]))
    else:
        dist = np.concatenate([dist, distances(points[n_seen:] - query)])
        idx = np.concatenate([idx, np.arange(n_seen, n)])
        order = np.argsort(dist, kind="stable")[:limit]  # a tie goes to the older row, as in a search
        dist, idx = dist[order], idx[order]
    dist.flags.writeable = idx.flags.writeable = False
    return dist, idx


class IncrementalKnnIndex:
    """Append points, query exact k nearest neighbours (Euclidean)."""

    def __init__(self, dim: int, min_tail: int = 256, tail_factor: float = 12.0, recall: bool = True):
        """``recall``: remember single answers (:class:`_Recall`). Only exact ties between distances
        tell a remembered answer from a search (which of the tied points comes first); points jittered
        apart have none."""
        if dim < 1:
            raise ValueError(f"a neighbour index needs at least one dimension, got {dim}")
        self._points = GrowableRows(dim)
        self.min_tail = int(min_tail)
        self.tail_factor = float(tail_factor)
        self._tree: KdTree | None = None
        self._n_tree = 0
        self._tail_tree: tuple[int, KdTree] | None = None  # (n at build, tree)
        self._debt = 0.0  # the rent paid since the last build, its part that grows with the tail
        # The rent of the queries since the last add (at the tail they began with) and of those before it.
        self._rent, self._last_rent = 0.0, 0.0
        self._interval_tail: int | None = None  # the tail the first query since the last add saw
        self.recall = recall
        self._recall = _Recall()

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
        if self._interval_tail is not None:  # the queries since the last add predict the next ones
            self._last_rent, self._rent, self._interval_tail = self._rent, 0.0, None

    def query(self, queries: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray]:
        """Distances and indices ``(m, min(k, n))`` of the nearest points, nearest first."""
        n = len(self)
        if n == 0:
            raise ValueError("the neighbour index is empty: add points before querying")
        k = min(int(k), n)
        m = queries.shape[0]
        self._maybe_rebuild(m)
        if m == 1:
            d, i = self._query_one(queries[0], k)
            return d[None], i[None]
        parts_d, parts_i = [], []
        if self._n_tree:
            kt = min(k, self._n_tree)
            d, i = self._tree.query(queries, kt)
            parts_d.append(d)
            parts_i.append(i)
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
        """:meth:`query` for one point ``(dim,)``: distances and indices ``(min(k, n),)``, not to be
        written to (a remembered answer is handed out as it is kept).

        A query asked again (the same point, the same ``k``) after a few adds
        starts from its remembered answer and scans only the rows added since
        (:class:`_Recall`): a goal pursued over several attempts, and the
        anchor of its local fit, are asked once per attempt.
        """
        n = len(self)
        if n == 0:
            raise ValueError("the neighbour index is empty: add points before querying")
        query = np.asarray(query, dtype=float)
        if self.recall:
            key = (query.tobytes(), int(k))
            answer = self._recall.answer(key, query, self._points.data)
            if answer is not None:
                return answer
        self._maybe_rebuild(1)
        answer = self._query_one(query, min(int(k), n))
        if self.recall:
            self._recall.keep(key, n, *answer)
        return answer

    def _query_one(self, query: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray]:
        """The single-query path (the engine's predict): no batch bookkeeping."""
        n = len(self)
        n_tree = self._n_tree
        if n_tree:
            d, i = self._tree.query(query[None], min(k, n_tree))
            tree_d, tree_i = d[0], i[0]
            if n == n_tree:
                return tree_d, tree_i  # the tree answers nearest first
        tail = self._points.data[n_tree:]
        dist = distances(tail - query)  # exact, so that near-duplicates (jittered ties) rank right
        if k == 1:  # the nearest only: no partition, no merge (a tie goes to the tree, as in the merge below)
            j = int(dist.argmin())
            if n_tree and not dist[j] < tree_d[0]:
                return tree_d, tree_i
            return dist[j : j + 1], np.array([j + n_tree])
        kk = min(k, tail.shape[0])
        idx = np.argpartition(dist, kk - 1)[:kk] if kk < tail.shape[0] else np.arange(tail.shape[0])
        tail_d, tail_i = dist[idx], idx + n_tree
        if n_tree:
            tail_d, tail_i = np.concatenate([tree_d, tail_d]), np.concatenate([tree_i, tail_i])
        order = np.argsort(tail_d, kind="stable")[:k]
        return tail_d[order], tail_i[order]

    def _maybe_rebuild(self, rows: int) -> None:
        """Rebuild before a query of ``rows`` rows when the tail outgrew √n or rents for more than a build."""
        n = len(self)
        tail = n - self._n_tree
        if self._interval_tail is None:
            self._interval_tail = tail
        self._rent += _tail_cost(rows, self._interval_tail)  # what this query would pay had nothing been rebuilt
        if tail == 0:
            return
        self._debt += _tail_cost(rows, tail, fixed=False)
        if (tail > max(self.min_tail, self.tail_factor * math.sqrt(self._n_tree))
                or max(self._debt, self._last_rent) >= _BUILD_US_PER_NLOGN * n * math.log2(max(n, 2))):
            self._build(n)

    def rebuild(self) -> None:
        """Put every point in the KD-tree now (an index filled at once, to be copied before it is asked)."""
        self._build(len(self))

    def _build(self, n_tree: int) -> None:
        self._tree = KdTree(self._points.data[:n_tree]) if n_tree else None
        self._n_tree = n_tree
        self._tail_tree = None
        self._debt = 0.0

    def _query_tail(self, queries: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray]:
        n = len(self)
        tail = self._points.data[self._n_tree :]
        m = queries.shape[0]
        if m * tail.shape[0] > _BRUTE_BATCH_LIMIT:
            if self._tail_tree is None or self._tail_tree[0] != n:
                self._tail_tree = (n, KdTree(tail))
            return self._tail_tree[1].query(queries, k)
        # Exact distances to every tail row (at most _BRUTE_BATCH_LIMIT of them): ranking by
        # |x|² − 2 x·q instead loses points within ~1e-8 of the query, the jittered ties, to rounding.
        every = distances(tail[None, :, :] - queries[:, None, :])
        rows = np.arange(m)[:, None]
        if k < tail.shape[0]:
            idx = np.argpartition(every, k - 1, axis=1)[:, :k]
        else:
            idx = np.broadcast_to(np.arange(tail.shape[0]), (m, tail.shape[0]))
        dist = every[rows, idx]
        order = np.argsort(dist, axis=1, kind="stable")
        return dist[rows, order], idx[rows, order]

    def __getstate__(self) -> dict:
        return {
            "points": self._points,
            "min_tail": self.min_tail,
            "tail_factor": self.tail_factor,
            "n_tree": self._n_tree,
            "rent": (self._debt, self._rent, self._last_rent, self._interval_tail),
            "recall": self.recall,
        }

    def __setstate__(self, state: dict) -> None:
        # Trees are not pickled (they would double the size); rebuilding over the
        # same head gives the same answers.
        self._points = state["points"]
        self.min_tail = state["min_tail"]
        self.tail_factor = state["tail_factor"]
        self._tail_tree = None
        self.recall = state.get("recall", True)
        self._recall = _Recall()  # remembered answers are not pickled: a copy asks afresh, same answers
        self._build(state["n_tree"])
        # a copy rebuilds when the original would (an index pickled before the rent existed starts at none)
        self._debt, self._rent, self._last_rent, self._interval_tail = state.get("rent", (0.0, 0.0, 0.0, None))
