"""Registers the first-party competence measure through the same hook as any plugin."""

from __future__ import annotations

from chime_competence.knn_gain import KnnGain, KnnGainParams
from chime_core.hookspecs import hookimpl


@hookimpl
def chime_register(registry) -> None:
    registry.add("competence", "knn_gain", KnnGain, params=KnnGainParams)
