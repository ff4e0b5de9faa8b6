"""The exact KD-tree the first-party k-NN components search with, and brute-force distances that match it.

:class:`KdTree` wraps ``pykdtree``: exact k nearest neighbours, nearest
first. It sums squared differences column by column and takes the square
root last, as :func:`distances` does, so a brute scan of rows the tree does
not cover ranks them by the same numbers to the last bit. Its queries run on
one thread: one run is sequential, parallelism comes from running several,
and a parallel region per query of a few dozen rows costs more than it saves.
"""

from __future__ import annotations

import math

import numpy as np
from pykdtree.kdtree import KDTree

__all__ = ["LEAF_SIZE", "KdTree", "distance", "distances"]

LEAF_SIZE = 16  # points per leaf (pykdtree's default)


def distances(diff: np.ndarray) -> np.ndarray:
    """Euclidean norms over the last axis, the squares summed column by column, left to right: the
    tree's own order, so a scan gives the tree's distances to the last bit. (An einsum sums in another
    order: 1 ulp off in about one distance in seven from 3 columns.)"""
    sq = diff * diff
    total = sq[..., 0]
    for j in range(1, sq.shape[-1]):
        total = total + sq[..., j]
    return np.sqrt(total)


def distance(diff: list[float]) -> float:
    """:func:`distances` of one row given as Python floats: the same sums in the same order, the same bits
    (IEEE products, sums and square roots are exact to the rounding in Python as in numpy)."""
    total = 0.0
    for x in diff:
        total = total + x * x
    return math.sqrt(total)


class KdTree:
    """A static KD-tree over ``points`` ``(n, dim)``: the exact nearest neighbours of a batch of queries."""

    def __init__(self, points: np.ndarray) -> None:
        self._tree = KDTree(np.ascontiguousarray(points, dtype=float), leafsize=LEAF_SIZE)

    def query(self, queries: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray]:
        """Distances and indices ``(m, k)`` of the ``k`` nearest points to each of ``queries`` ``(m, dim)``,
        nearest first, and of equally near points the older first (as the brute scan ranks them)."""
        m = queries.shape[0]
        dist, idx = self._tree.query(np.ascontiguousarray(queries, dtype=float), k=k)
        dist, idx = np.reshape(dist, (m, k)), np.reshape(idx, (m, k)).astype(np.intp)
        if k > 1 and np.any(dist[:, 1:] == dist[:, :-1]):  # exact ties: the tree lists them in its own order
            order = np.lexsort((idx, dist), axis=-1)
            rows = np.arange(m)[:, None]
            dist, idx = dist[rows, order], idx[rows, order]
        return dist, idx


def _one_openmp_thread() -> None:
    """Run the OpenMP runtime ``pykdtree`` ships in its wheel (a private copy, its path names the package)
    on one thread; any other runtime the process loaded is left as it is."""
    from threadpoolctl import ThreadpoolController

    for library in ThreadpoolController().select(user_api="openmp").lib_controllers:
        if "pykdtree" in library.filepath:
            library.set_num_threads(1)


_one_openmp_thread()
