"""The tool-use world: an arm with a gripper, a stick it can grasp, a toy only the stick can move.

The arm-tool-toy setups of Forestier and Oudeyer's goal-exploration work,
shaped by CHIME's one-step data convention: every effect of a command shows
in the observation its ``step`` returns, and everything an effect depends on
is observable.

One ``arm`` command sets the three joint angles and the gripper at once
(position control). It is executed in this order:

1. a gripper command of 0.5 or less opens the gripper and releases the
   stick where it lies;
2. the arm moves to the commanded angles;
3. a gripper command above 0.5 closes the gripper; it holds the stick when
   it held it already or when the hand is now within ``grasp_radius`` of the
   stick's handle. A held stick has its handle at the hand and points along
   the last link;
4. when the held stick's end is now within ``capture_radius`` of the toy,
   the toy is carried to the end.

The hand is observed with the direction of the last link and the gripper
state, the stick by its end with its direction: a held stick's pose is a
function of the hand's, and whether a closing gripper grasps depends on where
the handle lies, which the stick's end and direction give. The toy lies
beyond the hand's reach, so the hierarchy is ``hand <- arm``, ``stick <-
hand``, ``toy <- stick``.

Distractors: primitive spaces that do nothing (time passes), white-noise and
constant observables, and cats that wander on a random walk of their own. All
randomness comes from the generator seeded in :meth:`ToolUseEnvironment.reset`;
the cats walk and the noise is drawn in every step, whatever was commanded,
so the stream does not depend on the commands. Every ``reset_every`` steps,
after the step's observation was taken, the stick (released) and the toy are
put back where they started.
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from chime_core.errors import did_you_mean
from chime_core.interfaces import Environment, GroundTruth, TrueEdge
from chime_core.spaces import Space
from chime_tools.kinematics import JOINT_HIGH, JOINT_LOW, hand_pose, reachable_ends, wrap_angle
from chime_tools.params import ToolUseParams

__all__ = ["ARM", "GRIPPER_THRESHOLD", "ToolState", "ToolUseEnvironment"]

ARM = "arm"
"""The one primitive space that acts: three joint angles and the gripper."""

GRIPPER_THRESHOLD = 0.5
"""A gripper command above this closes the gripper; at or below it, it opens."""

_DISTRACTOR_PREFIXES = ("distractor_", "noise_", "constant_", "cat_")


@dataclass
class ToolState:
    """Everything that changes: the arm, the stick, the toy, the distractors, the clock and the generator."""

    angles: np.ndarray  # (3,) joint angles
    closed: bool  # the gripper
    held: bool  # the stick is in the gripper
    handle: np.ndarray  # (2,) the stick's handle
    stick_angle: float  # direction from handle to far end
    toy: np.ndarray  # (2,)
    cats: np.ndarray  # (cats, 2)
    noise: np.ndarray  # (noise_observables,)
    steps: int  # steps since reset(), this one included once it is done
    rng: np.random.Generator

    def copy(self) -> ToolState:
        return replace(self, angles=self.angles.copy(), handle=self.handle.copy(), toy=self.toy.copy(),
                       cats=self.cats.copy(), noise=self.noise.copy(), rng=copy.deepcopy(self.rng))


class ToolUseEnvironment(Environment):
    """A 3-link arm with a gripper, a stick to grasp, a toy only the stick reaches, and distractors."""

    def __init__(self, params: ToolUseParams | None = None):
        self.params = params or ToolUseParams()
        p = self.params
        self.lengths = np.array(p.link_lengths, dtype=float)
        self.reach = float(self.lengths.sum())
        self.table = self.reach + p.stick_length  # half-width of the table: where the stick's end can go
        r, b, pi = self.reach, self.table, math.pi
        self._primitives = (
            Space(ARM, "primitive", (*JOINT_LOW, 0.0), (*JOINT_HIGH, 1.0),
                  description="joint angles (rad; base from +x, the others relative to the previous link) and "
                  "the gripper (closed above 0.5)"),
            *(Space(f"distractor_{i}", "primitive", (-1.0,), (1.0,), description="no effect")
              for i in range(p.distractor_primitives)),
        )
        self._observables = (
            Space("hand", "observable", (-r, -r, -pi, 0.0), (r, r, pi, 1.0), periodic=(False, False, True, False),
                  description="hand x, y, direction of the last link (rad) and gripper (1 closed, 0 open)"),
            Space("stick", "observable", (-b, -b, -pi), (b, b, pi), periodic=(False, False, True),
                  description="the stick's far end x, y and its direction from handle to end (rad)"),
            Space("toy", "observable", (-b, -b), (b, b), description="the toy's centre x, y"),
            *(Space(f"cat_{i}", "observable", (-b, -b), (b, b), description="a wandering cat (random walk)")
              for i in range(p.cats)),
            *(Space(f"noise_{i}", "observable", (0.0,), (1.0,), description="white noise U(0, 1)")
              for i in range(p.noise_observables)),
            *(Space(f"constant_{i}", "observable", (c,), (c,), description="a constant")
              for i, c in enumerate(self._constants())),
        )
        self._state = self._initial_state(0)

    # -- the contract -----------------------------------------------------------------------------

    @property
    def primitive_spaces(self) -> tuple[Space, ...]:
        return self._primitives

    @property
    def observable_spaces(self) -> tuple[Space, ...]:
        return self._observables

    def reset(self, seed: int) -> np.ndarray:
        self._state = self._initial_state(seed)
        return self.observe()

    def observe(self) -> np.ndarray:
        st = self._state
        x, y, direction = self.hand()
        end = self.stick_end()
        return np.concatenate([
            [x, y, direction, 1.0 if st.closed else 0.0],
            [end[0], end[1], st.stick_angle],
            st.toy,
            st.cats.reshape(-1),
            st.noise,
            self._constants(),
        ])

    def step(self, primitive: str, value: np.ndarray) -> np.ndarray:
        names = [s.name for s in self._primitives]
        if primitive not in names:
            raise ValueError(f"unknown primitive space {primitive!r}{did_you_mean(primitive, names)}; the tool-use "
                             f"world has {', '.join(map(repr, names))}")
        command = np.asarray(value, dtype=float)
        dim = self._primitives[names.index(primitive)].dim
        if command.shape != (dim,):
            raise ValueError(f"{primitive!r} takes {dim} values, got shape {command.shape}")
        if primitive == ARM:
            self._move_arm(command)
        self._wander()
        observation = self.observe()
        st = self._state
        st.steps += 1
        if self.params.reset_every and st.steps % self.params.reset_every == 0:
            self._put_back()
        return observation

    def get_state(self) -> ToolState:
        return self._state.copy()

    def set_state(self, state: ToolState) -> None:
        if state.cats.shape != (self.params.cats, 2) or state.noise.shape != (self.params.noise_observables,):
            raise ValueError("this snapshot comes from a tool-use world with other distractors")
        self._state = state.copy()

    # -- benchmark capabilities --------------------------------------------------------------------

    def ground_truth(self) -> GroundTruth:
        """The arm moves the hand; the hand, holding it, the stick; the stick's end the toy. Nothing may be
        built on the useless primitives, the noise, the constants or the cats."""
        names = [s.name for s in (*self._primitives, *self._observables)]
        return GroundTruth(
            edges=(
                TrueEdge("hand", (ARM,)),
                TrueEdge("stick", ("hand",), ("hand", "stick")),
                TrueEdge("toy", ("stick",), ("stick", "toy")),
            ),
            distractors=GroundTruth.distractors_by_prefix(names, _DISTRACTOR_PREFIXES),
        )

    def test_goal(self, outcome: str, rng: np.random.Generator) -> np.ndarray | None:
        """A reachable hand state, a reachable pose of the held stick, a move of the toy the stick can make."""
        from chime_tools.goals import test_goal

        return test_goal(self, outcome, rng)

    def draw(self, ax: Any, trajectory: Any = None, title: str | None = None, goal: Any = None) -> Any:
        """The table, the arm, the stick, the toy and the cats on matplotlib ``ax`` (see ``render``)."""
        from chime_tools.render import draw_world  # matplotlib only when drawing

        return draw_world(ax, self, trajectory, title, goal)

    # -- reading the world -------------------------------------------------------------------------

    @property
    def state(self) -> ToolState:
        """The live state (read it; changing it by hand voids determinism guarantees)."""
        return self._state

    def hand(self) -> tuple[float, float, float]:
        """The hand's x, y and the direction of the last link."""
        return hand_pose(self._state.angles, self.lengths)

    def stick_end(self) -> np.ndarray:
        st = self._state
        end: np.ndarray = st.handle + self.params.stick_length * np.array([math.cos(st.stick_angle),
                                                                           math.sin(st.stick_angle)])
        return end

    @property
    def reachable_ends(self) -> np.ndarray:
        """Where a held stick's end can be: the ends of a fine grid of joint angles, ``(n, 2)`` (geometry only)."""
        return reachable_ends(tuple(self.params.link_lengths), self.params.stick_length)

    def observation_slices(self) -> dict[str, slice]:
        """Each observable's columns in the observation vector."""
        slices, start = {}, 0
        for space in self._observables:
            slices[space.name] = slice(start, start + space.dim)
            start += space.dim
        return slices

    # -- the physics -------------------------------------------------------------------------------

    def _move_arm(self, command: np.ndarray) -> None:
        st, p = self._state, self.params
        close = bool(command[3] > GRIPPER_THRESHOLD)
        if not close:
            st.held = False
        st.angles = np.minimum(np.maximum(command[:3], JOINT_LOW), JOINT_HIGH)
        st.closed = close
        if not close:
            return
        x, y, direction = self.hand()
        if not st.held and math.hypot(x - st.handle[0], y - st.handle[1]) > p.grasp_radius:
            return
        st.held = True
        st.handle = np.array([x, y])
        st.stick_angle = direction
        end = self.stick_end()
        if math.hypot(end[0] - st.toy[0], end[1] - st.toy[1]) <= p.capture_radius:
            st.toy = end

    def _wander(self) -> None:
        """One random-walk step of every cat (reflected at the table's edges) and fresh noise."""
        st, b = self._state, self.table
        step = self.params.cat_step * st.rng.standard_normal(st.cats.shape)
        moved = st.cats + step
        moved = np.where(moved > b, 2 * b - moved, moved)
        moved = np.where(moved < -b, -2 * b - moved, moved)
        st.cats = np.minimum(np.maximum(moved, -b), b)
        st.noise = st.rng.uniform(0.0, 1.0, self.params.noise_observables)

    def _put_back(self) -> None:
        """The periodic reset: the stick, released, and the toy where they started; the arm and the cats stay."""
        st, p = self._state, self.params
        st.held = False
        st.handle = np.array(p.stick_handle, dtype=float)
        st.stick_angle = wrap_angle(p.stick_angle)
        st.toy = np.array(p.toy_position, dtype=float)

    def _initial_state(self, seed: int) -> ToolState:
        p = self.params
        rng = np.random.default_rng(seed)
        cats = rng.uniform(-self.table, self.table, (p.cats, 2))
        noise = rng.uniform(0.0, 1.0, p.noise_observables)
        return ToolState(angles=np.zeros(3), closed=False, held=False,
                         handle=np.array(p.stick_handle, dtype=float), stick_angle=wrap_angle(p.stick_angle),
                         toy=np.array(p.toy_position, dtype=float), cats=cats, noise=noise, steps=0, rng=rng)

    def _constants(self) -> np.ndarray:
        """The constant observables' values ``(i + 1) / (n + 1)``."""
        n = self.params.constant_observables
        return (np.arange(n, dtype=float) + 1.0) / (n + 1.0)
