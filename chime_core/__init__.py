"""CHIME: Continual Hierarchical Intrinsically Motivated Exploration.

``chime_core`` holds the contracts (:mod:`chime_core.spaces`,
:mod:`chime_core.interfaces`), the plugin machinery
(:mod:`chime_core.hookspecs`, :mod:`chime_core.registry`), the spec, the
engine and the experiment tooling. Concrete components come from plugins.

Importing it first pins numpy to one floating-point code path on every CPU
(:mod:`chime_core.portable_simd`), so that a seed gives the same run on any
machine; ``CHIME_NATIVE_SIMD=1`` opts out.
"""

from chime_core.portable_simd import pin_numpy_simd

pin_numpy_simd()  # before anything imports numpy

from chime_core.errors import ChimeError, NoPlanError, PluginError, SpecError  # noqa: E402
from chime_core.interfaces import (  # noqa: E402
    CompetenceMeasure,
    Environment,
    InterestModel,
    InverseModel,
    Planner,
    Prediction,
    StepModel,
)
from chime_core.spaces import Space  # noqa: E402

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
