"""The component contracts, one small file each.

Plugins import from here (and :mod:`chime_core.spaces`) and nothing else of
the engine.
"""

from chime_core.interfaces.benchmark import (
    BenchmarkEnvironment,
    DrawableEnvironment,
    GroundTruth,
    TrueEdge,
    ground_truth_of,
)
from chime_core.interfaces.competence import CompetenceMeasure
from chime_core.interfaces.environment import Environment
from chime_core.interfaces.interest import InterestModel
from chime_core.interfaces.inverse_model import InverseModel, Prediction
from chime_core.interfaces.planner import Planner, StepModel

__all__ = [
    "BenchmarkEnvironment",
    "CompetenceMeasure",
    "DrawableEnvironment",
    "Environment",
    "GroundTruth",
    "InterestModel",
    "InverseModel",
    "Planner",
    "Prediction",
    "StepModel",
    "TrueEdge",
    "ground_truth_of",
]
