"""Registers the first-party interest modules through the same hook as any plugin."""

from __future__ import annotations

from chime_core.hookspecs import hookimpl
from chime_interest.random_goals import RandomGoals, RandomGoalsParams
from chime_interest.sagg_riac import SaggRiac, SaggRiacParams


@hookimpl
def chime_register(registry) -> None:
    registry.add("interest", "sagg_riac", SaggRiac, params=SaggRiacParams)
    registry.add("interest", "random", RandomGoals, params=RandomGoalsParams)
