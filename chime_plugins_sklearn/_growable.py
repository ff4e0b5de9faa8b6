"""Append-only rows in a preallocated buffer that doubles when full.

Why: the dataset D grows by one row per iteration for tens of thousands of
iterations; ``np.append`` would copy everything every step (the explauto
pitfall STYLE.md warns about). Doubling keeps appends amortised O(1).
"""

from __future__ import annotations

import numpy as np

__all__ = ["GrowableRows"]


class GrowableRows:
    """``(n, dim)`` float rows; :attr:`data` is a view of the filled part."""

    def __init__(self, dim: int, capacity: int = 256):
        self._dim = int(dim)
        self._buf = np.empty((max(1, int(capacity)), self._dim))
        self._n = 0

    def __len__(self) -> int:
        return self._n

    @property
    def dim(self) -> int:
        return self._dim

    @property
    def data(self) -> np.ndarray:
        """The filled rows (a view: do not keep it across :meth:`extend`)."""
        return self._buf[: self._n]

    def extend(self, rows: np.ndarray) -> None:
        """Append ``rows`` (shape ``(m, dim)``), growing the buffer ×2 as needed."""
        m = rows.shape[0]
        need = self._n + m
        if need > self._buf.shape[0]:
            capacity = self._buf.shape[0]
            while capacity < need:
                capacity *= 2
            grown = np.empty((capacity, self._dim))
            grown[: self._n] = self._buf[: self._n]
            self._buf = grown
        self._buf[self._n : need] = rows
        self._n = need

    def __getstate__(self) -> dict:
        return {"dim": self._dim, "rows": self.data.copy()}

    def __setstate__(self, state: dict) -> None:
        rows = state["rows"]
        self._dim = state["dim"]
        self._buf = np.empty((max(256, rows.shape[0]), self._dim))
        self._n = 0
        self.extend(rows)
