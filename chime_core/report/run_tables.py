"""A finished run's records as tidy tables: lists of flat rows that all have the same keys.

The run folder's logs nest (a metrics record holds every model's figures, an
evaluation record every tested model's score); analysis wants one
observation per row, each value a number, a string, a boolean or ``None``,
so that ``pandas.DataFrame(rows)`` (or a CSV writer) takes a table as it is.
pandas is not needed to read them.

* ``metrics``: one row per metrics record (the run as a whole);
* ``model_metrics``: one row per model per metrics record (long form);
* ``events``: one row per hierarchy event;
* ``evaluations``: one row per tested model per testbench evaluation.

:class:`RunDataset` is the run's dataset ``dataset.npz`` with the names of
its columns.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from chime_core.errors import ChimeError

__all__ = ["RunDataset", "RunTables", "tidy"]

Row = dict[str, Any]

#: The columns of each table, in order (a record without one of them gives ``None`` there).
METRICS_COLUMNS = ("iteration", "episodes", "wall_s", "models")
MODEL_METRICS_COLUMNS = ("iteration", "model", "policy", "contexts", "absolute", "created_at", "competence",
                         "interest", "samples")
EVENT_COLUMNS = ("iteration", "action", "outcome", "model", "previous", "gain", "previous_gain", "samples")
EVALUATION_COLUMNS = ("iteration", "model", "competence", "goals", "present", "reached", "interrupted")
#: The arrays of ``dataset.npz`` whose columns the names name, and the array of names of each.
_NAMED_BY = {"primitive": "primitive_names", "command": "command_columns", "before": "observation_columns",
             "after": "observation_columns", "before_unit": "observation_columns",
             "delta_unit": "observation_columns"}


def tidy(rows: Iterable[Mapping[str, Any]], columns: Iterable[str] = ()) -> list[Row]:
    """``rows`` with the same keys each: ``columns`` first, then any other key in the order first met;
    a row without a key has ``None`` there."""
    rows = [dict(row) for row in rows]
    keys = list(dict.fromkeys([*columns, *(key for row in rows for key in row)]))
    return [{key: row.get(key) for key in keys} for row in rows]


def _policy_label(structure: Mapping[str, Any]) -> str:
    dims = structure.get("policy_dims")
    return str(structure["policy"]) if dims is None else f"{structure['policy']}[{','.join(map(str, dims))}]"


def _metrics(records: Sequence[Mapping[str, Any]]) -> list[Row]:
    rows = [{"iteration": r.get("iteration"), "episodes": r.get("episodes"), "wall_s": r.get("wall_s"),
             "models": len(r.get("models") or {})} for r in records]
    return tidy(rows, METRICS_COLUMNS)


def _model_metrics(records: Sequence[Mapping[str, Any]]) -> list[Row]:
    rows = []
    for record in records:
        for name, model in sorted((record.get("models") or {}).items()):
            structure = model.get("structure") or {}
            rows.append({
                "iteration": record.get("iteration"),
                "model": name,
                "policy": _policy_label(structure) if "policy" in structure else None,
                "contexts": ", ".join(structure.get("contexts") or []),
                "absolute": bool(structure.get("absolute", False)),
                **{key: model.get(key) for key in ("created_at", "competence", "interest", "samples")},
            })
    return tidy(rows, MODEL_METRICS_COLUMNS)


def _evaluations(records: Sequence[Mapping[str, Any]]) -> list[Row]:
    rows = [{"iteration": record.get("iteration"), "model": name, **score}
            for record in records for name, score in (record.get("models") or {}).items()]
    return tidy(rows, EVALUATION_COLUMNS)


@dataclass(frozen=True)
class RunTables:
    """The tidy tables of one finished run (see the module's docstring)."""

    metrics: list[Row]
    model_metrics: list[Row]
    events: list[Row]
    evaluations: list[Row]

    @classmethod
    def of(cls, metrics: Sequence[Mapping[str, Any]], events: Sequence[Mapping[str, Any]],
           evaluations: Sequence[Mapping[str, Any]]) -> RunTables:
        """The tables of a run folder's records (``metrics.jsonl``, ``events.jsonl``, ``evaluation.jsonl``)."""
        return cls(_metrics(metrics), _model_metrics(metrics), tidy(events, EVENT_COLUMNS), _evaluations(evaluations))


class RunDataset:
    """A run's dataset (``dataset.npz``): one row per iteration, with the names of its columns.

    ``dataset["after"]`` is an array (iterations × observation columns), and
    ``dataset.columns("after")`` the names of its columns (``<space>[0]``, ...);
    ``dataset.primitives()`` the primitive space executed at each iteration.
    The arrays: ``primitive`` (index of the executed primitive space),
    ``command`` (its normalised value, NaN in the other spaces' columns),
    ``before``/``after`` (the observation around the iteration, in the
    environment's units), ``before_unit`` and ``delta_unit`` (normalised).
    """

    def __init__(self, path: Path) -> None:
        self.path = path
        try:
            with np.load(path) as data:
                self.arrays: dict[str, np.ndarray] = {key: data[key] for key in data.files}
        except FileNotFoundError:
            raise ChimeError(f"{path}: the run's dataset is missing") from None
        except (OSError, ValueError) as exc:
            raise ChimeError(f"cannot read the run's dataset {path}: {exc}") from None

    def __getitem__(self, name: str) -> np.ndarray:
        if name not in self.arrays:
            raise ChimeError(f"{self.path} has no array {name!r}; arrays: {', '.join(self.arrays)}")
        return self.arrays[name]

    def __len__(self) -> int:
        return len(self["primitive"])

    def _names(self, key: str) -> list[str]:
        if key not in self.arrays:
            raise ChimeError(f"{self.path} holds no column names ({key}): it was written by an earlier version "
                             "of CHIME; its arrays are still there by name (dataset[...])")
        return [str(name) for name in self.arrays[key]]

    def columns(self, name: str) -> list[str]:
        """The names of the columns of array ``name`` (``space[i]``); for ``primitive``, the primitive spaces by
        index."""
        if name not in _NAMED_BY:
            raise ChimeError(f"no column names for {name!r}; arrays with named columns: {', '.join(_NAMED_BY)}")
        return self._names(_NAMED_BY[name])

    def primitives(self) -> list[str]:
        """The name of the primitive space executed at each iteration."""
        names = self._names("primitive_names")
        return [names[int(index)] for index in self["primitive"]]
