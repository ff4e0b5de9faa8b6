"""Registers the ``knn`` and ``gp`` inverse models through the same hook as any plugin."""

from __future__ import annotations

from chime_core.hookspecs import hookimpl
from chime_plugins_sklearn.gp import GpInverseModel, GpParams
from chime_plugins_sklearn.knn import KnnInverseModel, KnnParams


@hookimpl
def chime_register(registry) -> None:
    registry.add("inverse_model", "knn", KnnInverseModel, params=KnnParams)
    registry.add("inverse_model", "gp", GpInverseModel, params=GpParams)
