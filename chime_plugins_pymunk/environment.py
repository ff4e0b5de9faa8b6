"""The room as a CHIME :class:`~chime_core.interfaces.Environment` (paper §III-B, §IV).

One step = one primitive held for ``primitive_duration`` seconds of physics,
then the observation. What the room does by itself — scheduled world changes,
then the periodic reset — happens at the end of :meth:`RoomEnvironment.step`,
after the returned observation was taken (the contract of ``Environment``).
Wandering discs (:mod:`.wanderers`) take their step before the observation,
every step, whatever the primitive.

"On a spot" is decided geometrically (centre distance < spot radius), not by
the sensor shapes: a sensor's contacts are stale until the space has stepped
once after a reset or a teleport, geometry never is.
"""

from __future__ import annotations

import math
import pickle
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from chime_core.errors import ChimeError, did_you_mean
from chime_core.interfaces import Environment, GroundTruth, TrueEdge
from chime_core.spaces import Space
from chime_plugins_pymunk.params import PLACEMENT_CLEARANCE, RoomParams, WorldChange
from chime_plugins_pymunk.placement import Layout, object_margin, random_free_position, reset_layout
from chime_plugins_pymunk.room_spaces import WHEELS, constant_values, observable_spaces, primitive_spaces
from chime_plugins_pymunk.wanderers import Walk, start_walk, walk_step
from chime_plugins_pymunk.world import RoomWorld

__all__ = ["RoomEnvironment", "RoomSnapshot"]

_N_REAL = 18  # robot 3 + objects 4 + obstacle 2 + spot 2 + r_spots 1 + offsets 6


@dataclass
class _RoomState:
    """Everything that changes while the room runs; deep-copied whole by snapshots."""

    world: RoomWorld
    rng: np.random.Generator
    walk: Walk
    steps: int = 0
    noise: np.ndarray = field(default_factory=lambda: np.zeros(0))
    frozen_offsets: np.ndarray = field(default_factory=lambda: np.zeros((2, 2)))
    frozen_spot: np.ndarray = field(default_factory=lambda: np.zeros(2))


@dataclass(frozen=True)
class RoomSnapshot:
    """What :meth:`RoomEnvironment.get_state` returns: picklable, restorable any number of times."""

    params_json: str
    state: _RoomState


def _copied(state: _RoomState) -> _RoomState:
    """A deep copy by a pickle round trip: the same copy as ``copy.deepcopy`` (pymunk spaces copy by
    pickling), in 0.8 ms instead of 1.8 (the testbench restores a snapshot per test case)."""
    return pickle.loads(pickle.dumps(state, protocol=pickle.HIGHEST_PROTOCOL))


class RoomEnvironment(Environment):
    """A differential-drive robot in a room with two pushable objects, two pillars and spots."""

    def __init__(self, params: RoomParams | None = None) -> None:
        self.params = params if params is not None else RoomParams()
        p = self.params
        self._primitives = tuple(primitive_spaces(p))
        self._observables = tuple(observable_spaces(p))
        self._primitive_by_name = {s.name: s for s in self._primitives}
        self._obstacles = np.asarray(p.obstacle_positions, dtype=float)
        self._spots = np.asarray(p.spot_positions, dtype=float)
        self._constants = np.asarray(constant_values(p), dtype=float)
        self._dim = _N_REAL + p.noise_observables + p.constant_observables + 2 * p.wanderers
        self._changes: dict[int, list[WorldChange]] = {}
        for change in p.changes:
            self._changes.setdefault(change.at, []).append(change)
        self._state: _RoomState
        self.reset(0)

    # -- the Environment contract ---------------------------------------------------------

    @property
    def primitive_spaces(self) -> Sequence[Space]:
        return self._primitives

    @property
    def observable_spaces(self) -> Sequence[Space]:
        return self._observables

    def reset(self, seed: int) -> np.ndarray:
        """A fresh room (new pymunk space, so no history survives), the generator seeded with ``seed``
        (and the wandering discs' own generator from the same seed, see :mod:`.wanderers`)."""
        p = self.params
        world = RoomWorld(p)
        st = _RoomState(world=world, rng=np.random.default_rng(seed), walk=start_walk(seed, p, world))
        self._state = st
        if p.random_placement:
            self._place(reset_layout(st.rng, p))
        st.noise = st.rng.random(p.noise_observables)
        return self.observe()

    def observe(self) -> np.ndarray:
        out = np.empty(self._dim)
        self._fill_physical(out)
        p = self.params
        n = _N_REAL + p.noise_observables
        out[_N_REAL:n] = self._state.noise
        m = n + p.constant_observables
        out[n:m] = self._constants
        world = self._state.world
        for i in range(p.wanderers):
            out[m + 2 * i : m + 2 * i + 2] = world.wanderer_position(i)
        return out

    def step(self, primitive: str, value: np.ndarray) -> np.ndarray:
        space = self._primitive_by_name.get(primitive)
        if space is None:
            names = list(self._primitive_by_name)
            raise ChimeError(
                f"room: unknown primitive space {primitive!r}{did_you_mean(primitive, names)}; "
                f"valid: {', '.join(names)}"
            )
        v = np.asarray(value, dtype=float).reshape(-1)
        if v.shape != (space.dim,) or not np.all(np.isfinite(v)):
            raise ChimeError(f"room: primitive {primitive!r} takes {space.dim} finite number(s), got {value!r}")
        p, st = self.params, self._state
        if primitive == WHEELS:
            left, right = np.clip(v, -1.0, 1.0) * p.max_wheel_speed
            st.world.drive(float(left), float(right), p.substeps)
        else:  # a distractor: time passes, the wheels stand still
            st.world.drive(0.0, 0.0, p.substeps)
        st.steps += 1
        if p.noise_observables:
            st.noise = st.rng.random(p.noise_observables)
        walk_step(st.walk, p, st.world)
        obs = self.observe()
        self._end_of_step()
        return obs

    def get_state(self) -> RoomSnapshot:
        return RoomSnapshot(self.params.model_dump_json(), _copied(self._state))

    def set_state(self, state: RoomSnapshot) -> None:
        if not isinstance(state, RoomSnapshot):
            raise ChimeError(f"room: set_state expects a RoomSnapshot from get_state(), got {type(state).__name__}")
        if state.params_json != self.params.model_dump_json():
            raise ChimeError("room: this snapshot was taken from a room with different parameters")
        self._state = _copied(state.state)  # the snapshot itself stays untouched: restorable again

    # -- optional capabilities (chime_core.interfaces.benchmark) ----------------------------

    def test_goal(self, outcome: str, rng: np.random.Generator) -> np.ndarray | None:
        """A meaningful test goal for ``outcome`` from the current state (see :mod:`.testbench`)."""
        from chime_plugins_pymunk.testbench import test_goal

        return test_goal(self, outcome, rng)

    def ground_truth(self) -> GroundTruth:
        """The room's truth: wheels → robot; robot (obstacle as context) → object 1, object 2;
        object 1 or 2 (spot as context) → r_spots. Models of the offsets, the obstacle or the
        spot are legitimate extras; nothing may be built on a distractor (the wandering discs are
        distractors too: they change every step, but nothing the robot does changes them)."""
        names = [s.name for s in (*self._primitives, *self._observables)]
        return GroundTruth(
            edges=(
                TrueEdge("robot", (WHEELS,)),
                TrueEdge("object1", ("robot",), ("obstacle",)),
                TrueEdge("object2", ("robot",), ("obstacle",)),
                TrueEdge("r_spots", ("object1", "object2"), ("spot",)),
            ),
            legitimate_extra=frozenset({"object1_offset", "object2_offset", "obstacle_offset", "obstacle", "spot"}),
            distractors=GroundTruth.distractors_by_prefix(names, ("distractor_", "noise_", "constant_", "wanderer_")
            ),
        )

    def draw(self, ax, trajectory=None, title: str | None = None, goal=None):
        """The room as it is now on matplotlib ``ax``, with episode tracks and a goal (see ``render``)."""
        from chime_plugins_pymunk.render import draw_episode  # matplotlib only when drawing

        return draw_episode(ax, self, trajectory, title, goal)

    # -- helpers for tests, renderers and curious users ---------------------------------

    @property
    def world(self) -> RoomWorld:
        """The live pymunk world (read it; changing it by hand voids determinism guarantees)."""
        return self._state.world

    @property
    def steps_since_reset(self) -> int:
        return self._state.steps

    def observation_slices(self) -> dict[str, slice]:
        """Where each observable sits in the vector of :meth:`observe`."""
        out, i = {}, 0
        for s in self._observables:
            out[s.name] = slice(i, i + s.dim)
            i += s.dim
        return out

    # -- internals ------------------------------------------------------------------------

    def _fill_physical(self, out: np.ndarray) -> None:
        st, p = self._state, self.params
        world = st.world
        rx, ry, heading = world.robot_pose()
        out[0], out[1], out[2] = rx, ry, heading
        robot = np.array((rx, ry))
        objects = np.array([world.object_position(0), world.object_position(1)])
        out[3:7] = objects.ravel()
        d = self._obstacles - robot
        obstacle = self._obstacles[int(np.argmin(np.einsum("ij,ij->i", d, d)))]
        out[7:9] = obstacle
        spot_mask = np.asarray(world.spot_present)
        present = np.array([o.present for o in world.objects])
        if spot_mask.any():
            spots = self._spots[spot_mask]
            d = spots - robot
            out[9:11] = spots[int(np.argmin(np.einsum("ij,ij->i", d, d)))]
            if present.any():
                dist = np.linalg.norm(objects[present][:, None, :] - spots[None, :, :], axis=2)
                out[11] = float(np.mean(np.any(dist < p.spot_radius, axis=1)))
            else:
                out[11] = 0.0
        else:
            out[9:11] = st.frozen_spot
            out[11] = 0.0
        offsets = np.where(present[:, None], objects - robot, st.frozen_offsets)
        out[12:16] = offsets.ravel()
        out[16:18] = obstacle - robot

    def _end_of_step(self) -> None:
        st, p = self._state, self.params
        for change in self._changes.get(st.steps, ()):
            self._apply(change)
        if p.reset_every and st.steps % p.reset_every == 0:
            self._place(reset_layout(st.rng, p))

    def _place(self, layout: Layout) -> None:
        world = self._state.world
        robot, heading, objects = layout
        world.place_robot(robot, heading)
        for i, pos in enumerate(objects):
            if world.objects[i].present:  # an absent object stays frozen where it vanished
                world.place_object(i, pos)

    def _apply(self, change: WorldChange) -> None:
        st = self._state
        world = st.world
        if change.target.startswith("object"):
            i = int(change.target[-1]) - 1
            if change.action == "remove" and world.objects[i].present:
                snap = np.empty(self._dim)
                self._fill_physical(snap)
                st.frozen_offsets[i] = snap[12 + 2 * i : 14 + 2 * i]
                world.remove_object(i)
            elif change.action == "add" and not world.objects[i].present:
                world.add_object(i, self._free_spot_for(i))
        else:
            j = int(change.target[4:]) - 1
            if change.action == "remove" and world.spot_present[j] and sum(world.spot_present) == 1:
                snap = np.empty(self._dim)
                self._fill_physical(snap)
                st.frozen_spot = snap[9:11].copy()
            world.set_spot(j, change.action == "add")

    def _free_spot_for(self, i: int) -> tuple[float, float]:
        """Object ``i``'s initial position if free (and not random placement), else a random free one."""
        p, st = self.params, self._state
        world = st.world
        rx, ry, _ = world.robot_pose()
        occupied = [((rx, ry), p.robot_radius)]
        occupied += [
            (world.object_position(k), p.object_radius) for k, o in enumerate(world.objects) if o.present and k != i
        ]
        home = tuple(p.object_positions[i])
        if not p.random_placement and all(
            math.dist(home, c) >= p.object_radius + r + PLACEMENT_CLEARANCE for c, r in occupied
        ):
            return home
        return random_free_position(st.rng, p, p.object_radius, object_margin(p), occupied)
