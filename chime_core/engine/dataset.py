"""D: every iteration the agent lived, as append-only columnar arrays.

One row per iteration: which primitive space was executed and
its value, the observation before and after. Normalised copies of the
before-values and of the changes are kept alongside so that models, the
screen and the hierarchy update read views without recomputing anything.
Growth is amortised (capacity doubles), so appending is O(1).

What each column means is :meth:`Dataset.column_names`' (the run folder's
``dataset.npz`` holds both).
"""

from __future__ import annotations

import numpy as np

from chime_core.engine.layout import Slot, SpaceLayout

__all__ = ["CHANGE_THRESHOLD", "NAME_ARRAYS", "Dataset", "column_labels"]

CHANGE_THRESHOLD = 1e-6  # normalised change above which a space "changed" over an iteration
#: The arrays that name the columns of the others: which array each one names.
NAME_ARRAYS: dict[str, tuple[str, ...]] = {
    "primitive_names": ("primitive",),  # the space of each value of ``primitive``, by index
    "command_columns": ("command",),
    "observation_columns": ("before", "after", "before_unit", "delta_unit"),
}


def column_labels(spaces: tuple[Slot, ...]) -> list[str]:
    """``space[i]`` for each dimension ``i`` of each space, in column order."""
    return [f"{slot.space.name}[{i}]" for slot in spaces for i in range(slot.space.dim)]


class Dataset:
    """Append-only store of iterations with per-space views in normalised units."""

    def __init__(self, layout: SpaceLayout, capacity: int = 1024):
        self.layout = layout
        self._n = 0
        self._cap = 0
        m, p = layout.n_observable_columns, layout.n_primitive_columns
        self._arrays: dict[str, np.ndarray] = {
            "primitive": np.empty(0, dtype=np.int32),
            "command": np.empty((0, p)),  # normalised primitive value, NaN where not executed
            "before": np.empty((0, m)),
            "after": np.empty((0, m)),
            "before_unit": np.empty((0, m)),
            "delta_unit": np.empty((0, m)),
        }
        self._grow(capacity)

    def __len__(self) -> int:
        return self._n

    def _grow(self, capacity: int) -> None:
        for key, arr in self._arrays.items():
            new = np.full((capacity, *arr.shape[1:]), np.nan if arr.dtype.kind == "f" else -1, dtype=arr.dtype)
            new[: self._n] = arr[: self._n]
            self._arrays[key] = new
        self._cap = capacity

    def append(self, primitive: str, value: np.ndarray, before: np.ndarray, after: np.ndarray,
               before_unit: np.ndarray | None = None) -> int:
        """Store one iteration; return its row index. ``before_unit``: ``before`` normalised, when the
        caller has it already."""
        if self._n == self._cap:
            self._grow(max(2 * self._cap, 1024))
        i, lay, a = self._n, self.layout, self._arrays
        slot = lay.by_name[primitive]
        a["primitive"][i] = slot.index
        a["command"][i] = np.nan
        a["command"][i, slot.columns] = lay.normalise_primitive(primitive, value)
        a["before"][i] = before
        a["after"][i] = after
        a["before_unit"][i] = lay.normalise_observation(before) if before_unit is None else before_unit
        a["delta_unit"][i] = lay.normalised_delta(after, before)
        self._n += 1
        return i

    # -- views (no copies beyond fancy indexing) ------------------------------------
    def column(self, key: str) -> np.ndarray:
        return self._arrays[key][: self._n]

    def rows_of_primitive(self, name: str) -> np.ndarray:
        return np.flatnonzero(self.column("primitive") == self.layout.by_name[name].index)

    def deltas(self, name: str, rows: np.ndarray | slice = slice(None)) -> np.ndarray:
        """Normalised change of observable ``name`` over each iteration."""
        return self.column("delta_unit")[rows, self.layout.by_name[name].columns]

    def changed(
        self, name: str, rows: np.ndarray | slice = slice(None), dims: tuple[int, ...] | None = None
    ) -> np.ndarray:
        """Per row: did space ``name`` (its ``dims``) change, or, for a primitive space, was it executed?"""
        slot = self.layout.by_name[name]
        if slot.space.kind == "primitive":
            executed: np.ndarray = self.column("primitive")[rows] == slot.index
            return executed
        delta = self.deltas(name, rows)
        if dims is not None:
            delta = delta[:, list(dims)]
        moved: np.ndarray = np.linalg.norm(delta, axis=1) > CHANGE_THRESHOLD
        return moved

    def befores(self, name: str, rows: np.ndarray | slice = slice(None)) -> np.ndarray:
        """Normalised value of observable ``name`` before each iteration."""
        return self.column("before_unit")[rows, self.layout.by_name[name].columns]

    def afters(self, name: str, rows: np.ndarray | slice = slice(None)) -> np.ndarray:
        """Normalised value of observable ``name`` after each iteration (periodic dimensions wrapped)."""
        return self.layout.wrap_value(self.befores(name, rows) + self.deltas(name, rows), name)

    def feature(self, name: str, rows: np.ndarray | slice = slice(None)) -> np.ndarray:
        """A policy feature: the command of a primitive space, the change of an observable."""
        slot = self.layout.by_name[name]
        if slot.space.kind == "primitive":
            return self.column("command")[rows, slot.columns]
        return self.deltas(name, rows)

    def state_dict(self) -> dict[str, np.ndarray]:
        """Compact copy of the filled rows (for checkpoints and the run folder)."""
        return {k: v[: self._n].copy() for k, v in self._arrays.items()}

    def column_names(self) -> dict[str, np.ndarray]:
        """What the columns of :meth:`state_dict`'s arrays are (:data:`NAME_ARRAYS`): the name of each
        primitive index, ``space[i]`` for each column of ``command`` and of the observations."""
        lay = self.layout
        return {
            "primitive_names": np.array([slot.space.name for slot in lay.primitives]),
            "command_columns": np.array(column_labels(lay.primitives)),
            "observation_columns": np.array(column_labels(lay.observables)),
        }

    def load_state_dict(self, state: dict[str, np.ndarray]) -> None:
        """The rows of ``state`` (:meth:`state_dict`'s arrays; any other array, such as the names, is ignored)."""
        n = len(state["primitive"])
        self._n = 0
        self._grow(max(1024, 1 << int(np.ceil(np.log2(max(n, 1))))))
        for k in self._arrays:
            self._arrays[k][:n] = state[k]
        self._n = n
