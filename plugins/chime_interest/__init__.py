"""chime_interest: first-party interest modules (SAGG-RIAC region tree, random goals)."""

from chime_interest.random_goals import RandomGoals, RandomGoalsParams
from chime_interest.sagg_riac import SaggRiac, SaggRiacParams

__all__ = ["RandomGoals", "RandomGoalsParams", "SaggRiac", "SaggRiacParams"]
