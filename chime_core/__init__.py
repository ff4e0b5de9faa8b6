"""CHIME: Continual Hierarchical Intrinsically Motivated Exploration.

``chime_core`` holds the contracts (:mod:`chime_core.spaces`,
:mod:`chime_core.interfaces`), the plugin machinery
(:mod:`chime_core.hookspecs`, :mod:`chime_core.registry`), the spec, the
engine and the experiment tooling. Concrete components come from plugins.
"""

from chime_core.errors import ChimeError, NoPlanError, PluginError, SpecError
from chime_core.interfaces import (
    CompetenceMeasure,
    Environment,
    InterestModel,
    InverseModel,
    Planner,
    Prediction,
    StepModel,
)
from chime_core.spaces import Space

__version__ = "0.1.0"

__all__ = [
    "ChimeError",
    "CompetenceMeasure",
    "Environment",
    "InterestModel",
    "InverseModel",
    "NoPlanError",
    "Planner",
    "PluginError",
    "Prediction",
    "Space",
    "SpecError",
    "StepModel",
    "__version__",
]
