"""The inverse-model contract: L_M of the paper (§III-A), plus its forward twin.

A model M(Ω_A → F_A) learns from examples ``(policy, context) → outcome`` and
answers the inverse question (which policy reaches this outcome here?) and
the forward one (what does this policy do here?). Planners use the forward
answer to check steps; competence measures use it to score the model.

Conventions the engine guarantees:

* every array is in *normalised units*: each dimension divided by its
  space's range, so distances across spaces are comparable;
* ``outcome`` is the change of the outcome space over one iteration
  (after − before), ``context`` the value of the context spaces before it,
  ``policy`` the executed primitive value or the change of the policy
  observable over the same iteration;
* arrays are 2-D ``(n, dim)`` for batches; a context of dimension 0 is an
  array of shape ``(n, 0)``.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass

import numpy as np

__all__ = ["InverseModel", "Prediction"]


@dataclass(frozen=True)
class Prediction:
    """An inverse prediction and the evidence it rests on.

    ``source_context`` is the context in which the supporting examples were
    gathered (``None`` if the model claims to generalise over contexts). The
    engine compares it with the current context to decide whether to reach
    that context first (*context planning*: stand behind an object before
    pushing it). ``distance`` is how far, in normalised outcome+context
    units, the goal was from that evidence (``inf`` when there is none).
    """

    policy: np.ndarray
    source_context: np.ndarray | None = None
    distance: float = float("inf")


class InverseModel(ABC):
    """Learns ``(policy, context) → outcome`` and inverts it.

    Factories receive the parameters model and ``policy_dim``,
    ``outcome_dim``, ``context_dim`` and ``rng`` (a
    :class:`numpy.random.Generator`) as keyword arguments. Adding data must be
    cheap: per-iteration cost stays flat as the dataset grows.
    """

    @abstractmethod
    def add(self, policies: np.ndarray, outcomes: np.ndarray, contexts: np.ndarray) -> None:
        """Append a batch of examples (shapes ``(n, p)``, ``(n, o)``, ``(n, c)``)."""

    @abstractmethod
    def predict(self, goal: np.ndarray, context: np.ndarray) -> Prediction:
        """The policy (shape ``(p,)``) expected to produce ``goal`` in ``context``.

        Raises :class:`ValueError` when the model holds no example yet.
        """

    @abstractmethod
    def forward(self, policies: np.ndarray, contexts: np.ndarray) -> np.ndarray:
        """Predicted outcomes ``(n, o)`` of policies ``(n, p)`` in contexts ``(n, c)``."""

    def forward_spread(self, policies: np.ndarray, contexts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`forward`'s predictions and how unsure each is: its variance ``(n,)``, summed over the
        outcome dimensions, in squared normalised units.

        A search that scores rollouts by their expected squared error (the
        engine's ``chain_spread``) adds it to the squared error of the mean:
        where the evidence disagrees, between a full push and none, the mean
        predicts a small push that the world may not make. Optional: this
        default claims certainty (zeros), which leaves such a search as it
        would be without it.
        """
        predictions = self.forward(policies, contexts)
        return predictions, np.zeros(len(predictions))

    def holding(self, columns: tuple[int, ...], *, changes: bool = False,
                near: float | None = None) -> InverseModel | None:
        """A copy of this model whose inverse look-ups act from where the context ``columns`` stand, or None.

        An executor that exploits what was learned (the testbench's) can bring
        a controllable context to where an example was gathered before
        re-enacting it (context planning), but not the outcome's own value
        (``columns``): changing that is what acting is for. A look-up that lets
        the context count less than the outcome (to pick examples by what they
        achieved) should then count these columns as fully as its forward
        look-ups do, so that the example it answers with was made from where
        the outcome stands now (``columns`` are listed in the order of the
        outcome dimensions they hold). With ``changes`` the outcomes it was
        given are changes (zero where the outcome did not move, not values): a
        look-up for a change should then answer with an example that made one
        (the nearest are those made from where the outcome lies, and most of
        them show a command the world ignores from there), and may judge an
        example by where it left the outcome rather than by the change it made
        (one that brought the outcome here from elsewhere made half the change
        wanted, and re-enacting it moves nothing). ``near`` (normalised, in every
        context column): an example made that near the context now may be
        corrected to here instead of having its context reached first; the
        prediction then gives the context now as its source. The copy is the caller's: what
        it is given later does not reach this model, nor the reverse.
        Optional: this default returns None (the model is used as it is).
        """
        del columns, changes, near  # a model that weighs no context apart has nothing to change
        return None

    def interpolating(self) -> InverseModel | None:
        """A copy of this model whose forward predictions interpolate between its examples, or None.

        An executor that ranks candidate commands by where the forward model
        says each leaves the outcome (the testbench's, for a model whose
        outcome is the value one command sets) needs predictions that tell
        apart commands lying among the same few examples; a mean of
        neighbours predicts about the same value for all of them, and the
        ranking then follows which examples each is nearest, not the command.
        A model that averages neighbours should fit, in this copy, what they
        show around the command (a local linear fit); inverse look-ups stay
        as they are. The copy is the caller's: what it is given later does
        not reach this model, nor the reverse. Optional: this default returns
        None (the forward model interpolates already, or cannot).
        """
        return None

    @property
    @abstractmethod
    def n_samples(self) -> int:
        """How many examples the model holds."""
