"""The component contracts, one small file each.

Plugins import from here (and :mod:`chime_core.spaces`) and nothing else of
the engine.
"""

from chime_core.interfaces.competence import CompetenceMeasure
from chime_core.interfaces.environment import Environment
from chime_core.interfaces.interest import InterestModel
from chime_core.interfaces.inverse_model import InverseModel, Prediction
from chime_core.interfaces.planner import Planner, StepModel

__all__ = [
    "CompetenceMeasure",
    "Environment",
    "InterestModel",
    "InverseModel",
    "Planner",
    "Prediction",
    "StepModel",
]
