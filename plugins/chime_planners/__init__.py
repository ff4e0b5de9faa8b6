"""chime_planners: first-party planners (straight line, RRT) in a model's outcome space."""

from chime_planners.rrt import RRTParams, RRTPlanner
from chime_planners.straight_line import StraightLineParams, StraightLinePlanner

__all__ = ["RRTParams", "RRTPlanner", "StraightLineParams", "StraightLinePlanner"]
