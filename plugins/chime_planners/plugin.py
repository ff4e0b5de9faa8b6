"""Registers the first-party planners through the same hook as any plugin."""

from __future__ import annotations

from chime_core.hookspecs import hookimpl
from chime_planners.rrt import RRTParams, RRTPlanner
from chime_planners.straight_line import StraightLineParams, StraightLinePlanner


@hookimpl
def chime_register(registry) -> None:
    registry.add("planner", "straight_line", StraightLinePlanner, params=StraightLineParams)
    registry.add("planner", "rrt", RRTPlanner, params=RRTParams)
