"""A planar N-joint arm: the classic goal-babbling benchmark (explauto's ``simple_arm``).

The arm's base sits at the origin; joint ``i`` turns link ``i`` relative to
link ``i-1`` (link 0 relative to the x axis), so the hand is at

    x = Σ_i l_i cos(θ_0 + … + θ_i),   y = Σ_i l_i sin(θ_0 + … + θ_i).

Link lengths follow explauto's convention: a geometric series with each link
``length_ratio`` times longer than the next, ``l_i ∝ r^(-i)``, normalised to a
total length of 1, so the hand always lies in the unit disc and at (1, 0)
when all angles are zero. With ``r > 1`` the joints near the base move the
hand most, and many joint configurations reach the same hand position: the
redundant reaching task on which SAGG-RIAC goal babbling was introduced
(Baranes & Oudeyer 2013, paper ref. [10]).

A command sets all joint angles at once (a position command, not a
velocity), so the hand depends only on the last command. Optional Gaussian
noise on the observed hand is drawn from the generator seeded in
:meth:`ArmEnvironment.reset`; the noisy hand is clipped to the declared box
``[-1, 1]²`` so the bounds stay honest (near full extension the noise is
therefore one-sided).
"""

from __future__ import annotations

import copy

import numpy as np

from chime_arm.params import ArmParams  # re-exported from the light module
from chime_core.errors import did_you_mean
from chime_core.interfaces import Environment, GroundTruth, TrueEdge
from chime_core.spaces import Space

__all__ = ["ArmEnvironment", "ArmParams", "hand_position", "link_lengths"]

JOINT_LIMIT = np.pi / 3
"""Each joint turns within ``[-π/3, π/3]`` (explauto's ``simple_arm`` default)."""


def link_lengths(n_joints: int, length_ratio: float) -> np.ndarray:
    """``l_i = r^(-i) / Σ_j r^(-j)`` for ``i = 0 … n-1``: geometric, summing to 1."""
    lengths = float(length_ratio) ** -np.arange(n_joints, dtype=float)
    return lengths / lengths.sum()


def hand_position(angles: np.ndarray, lengths: np.ndarray) -> np.ndarray:
    """Forward kinematics: hand ``(..., 2)`` of joint angles ``(..., n)`` (batched)."""
    absolute = np.cumsum(angles, axis=-1)
    return np.stack([np.cos(absolute) @ lengths, np.sin(absolute) @ lengths], axis=-1)


class ArmEnvironment(Environment):
    """A planar N-joint arm reaching in the plane (explauto's simple_arm)."""

    def __init__(self, params: ArmParams | None = None):
        self.params = params or ArmParams()
        n = self.params.n_joints
        self.lengths = link_lengths(n, self.params.length_ratio)
        self._primitives = (
            Space("joints", "primitive", (-JOINT_LIMIT,) * n, (JOINT_LIMIT,) * n,
                  description="joint angles (rad), each relative to the previous link"),
        )
        self._observables = (
            Space("hand", "observable", (-1.0, -1.0), (1.0, 1.0),
                  description="hand position (x, y); total arm length 1, base at the origin"),
        )
        self.reset(0)

    @property
    def primitive_spaces(self) -> tuple[Space, ...]:
        return self._primitives

    @property
    def observable_spaces(self) -> tuple[Space, ...]:
        return self._observables

    def reset(self, seed: int) -> np.ndarray:
        self._rng = np.random.default_rng(seed)
        self._angles = np.zeros(self.params.n_joints)
        self._hand = self._sense()
        return self.observe()

    def observe(self) -> np.ndarray:
        return self._hand.copy()

    def step(self, primitive: str, value: np.ndarray) -> np.ndarray:
        if primitive != "joints":
            raise ValueError(f"unknown primitive space {primitive!r}{did_you_mean(primitive, ['joints'])}; "
                             "the arm has one: 'joints'")
        angles = np.asarray(value, dtype=float)
        if angles.shape != self._angles.shape:
            raise ValueError(f"'joints' takes {self._angles.shape[0]} angles, got shape {angles.shape}")
        # The clip of each angle to its limits (the bounds are not zero, so no signed zero tells the two apart).
        self._angles = np.minimum(np.maximum(angles, -JOINT_LIMIT), JOINT_LIMIT)
        self._hand = self._sense()
        return self._hand.copy()

    def _sense(self) -> np.ndarray:
        """The hand as observed: true position plus noise, clipped to the declared box.

        :func:`hand_position` of one joint vector, operation for operation; the
        noise and the clip are two numbers each, done in Python floats (the
        same IEEE operations as numpy's, so the same bits).
        """
        absolute = np.add.accumulate(self._angles)
        x, y = float(np.cos(absolute) @ self.lengths), float(np.sin(absolute) @ self.lengths)
        noise_x, noise_y = self._rng.standard_normal(2).tolist()  # drawn even when noise is 0: same stream for any σ
        sigma = self.params.noise
        return np.array([min(max(x + sigma * noise_x, -1.0), 1.0), min(max(y + sigma * noise_y, -1.0), 1.0)])

    def ground_truth(self) -> GroundTruth:
        """The one true model: the joints control the hand (optional capability, see chime_core.interfaces)."""
        return GroundTruth(edges=(TrueEdge("hand", ("joints",)),))

    def test_goal(self, outcome: str, rng: np.random.Generator) -> np.ndarray | None:
        """The hand of a random command, joint angles uniform within their limits (explauto's reachable goals).

        A random change of the hand from where a test starts (fully extended, at reset) mostly asks for a place
        outside the unit disc no arm of total length 1 can reach, so a generic test scores the world's geometry
        rather than the learner. Other spaces get ``None`` (the engine's generic goal).
        """
        if outcome != "hand":
            return None
        angles = rng.uniform(-JOINT_LIMIT, JOINT_LIMIT, self.params.n_joints)
        return hand_position(angles, self.lengths)

    def get_state(self) -> dict:
        return {"angles": self._angles.copy(), "hand": self._hand.copy(), "rng": copy.deepcopy(self._rng)}

    def set_state(self, state: dict) -> None:
        self._angles = np.array(state["angles"], dtype=float)
        self._hand = np.array(state["hand"], dtype=float)
        self._rng = copy.deepcopy(state["rng"])
