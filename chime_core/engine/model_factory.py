"""What the engine needs to make the learned parts of a new model, without knowing where they come from.

The learner creates models while it runs (Algorithm 1 adds one whenever an
outcome becomes controllable), so it cannot be handed the models themselves:
it is handed a factory. The composition root
(:mod:`chime_core.experiment.compose`) implements it from a spec and the
plugin registry; a test or a notebook can implement it with two plain
functions.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np

from chime_core.interfaces import InterestModel, InverseModel

__all__ = ["ModelFactory"]


class ModelFactory(Protocol):
    """Makes the inverse model and the interest model of a model the hierarchy creates."""

    def inverse_model(
        self, *, policy_dim: int, outcome_dim: int, context_dim: int, rng: np.random.Generator
    ) -> InverseModel:
        """A fresh, empty inverse model for policies, outcomes and contexts of these widths."""
        ...

    def interest_model(self, *, outcome_dim: int) -> InterestModel:
        """A fresh interest model over the unit box of an outcome space of ``outcome_dim`` dimensions."""
        ...
