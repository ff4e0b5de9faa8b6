"""``check_planner``: a :class:`~chime_core.interfaces.Planner` against its contract.

The planner is asked for plans on two step models whose answer is known:
an unobstructed one (each step moves toward the target by at most
``max_step`` per dimension), where a plan must reach the goal in steps the
model can make, and one that has never moved, where the only right answer
is :class:`~chime_core.errors.NoPlanError`.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from chime_core.errors import NoPlanError
from chime_core.interfaces import Planner, StepModel

from ._common import call, check_vector, fail, fmt, readonly, require, roundtrip

CHECK = "check_planner"  # the prefix of this check's messages
MAX_STEP = 0.1  # the unobstructed model's largest move per dimension and step
HOP_STEPS = 1.5  # the longest hop between waypoints, in model steps (norm of max_step)
SLACK = 1e-9  # float slack on the hop and the goal distance


class LinearStepModel:
    """An unobstructed model: each step moves toward the target by at most ``max_step`` per dimension."""

    def __init__(self, max_step: np.ndarray):
        self._max_step = np.asarray(max_step, dtype=float)

    @property
    def max_step(self) -> np.ndarray:
        return self._max_step.copy()

    def step(self, states: np.ndarray, targets: np.ndarray) -> np.ndarray:
        states = np.asarray(states, dtype=float)
        moved: np.ndarray = states + np.clip(np.asarray(targets, dtype=float) - states, -self._max_step,
                                             self._max_step)
        return moved


class StuckStepModel:
    """A model that has never moved: ``max_step`` zero, every step ends where it began."""

    def __init__(self, dim: int):
        self._dim = dim

    @property
    def max_step(self) -> np.ndarray:
        return np.zeros(self._dim)

    def step(self, states: np.ndarray, targets: np.ndarray) -> np.ndarray:
        return np.array(states, dtype=float)


def _plan_text(start: np.ndarray, goal: np.ndarray) -> str:
    return f"plan(start {fmt(start)}, goal {fmt(goal)})"


def _plan(planner: Planner, start: np.ndarray, goal: np.ndarray, model: StepModel, seed: int) -> list[np.ndarray]:
    return call(CHECK, _plan_text(start, goal), planner.plan, readonly(start), readonly(goal), model,
                np.random.default_rng(seed))


def _same_plan(a: list[np.ndarray], b: list[np.ndarray]) -> bool:
    return len(b) == len(a) and all(np.array_equal(x, y) for x, y in zip(a, b))


def _check_path(what: str, start: np.ndarray, goal: np.ndarray, plan: list[np.ndarray], max_step: np.ndarray) -> None:
    """Hops the model can make, ending within one step of the goal."""
    path = np.vstack([start, *plan])
    hops = np.linalg.norm(np.diff(path, axis=0), axis=1)
    limit = HOP_STEPS * float(np.linalg.norm(max_step))
    require(
        hops.max() <= limit + SLACK,
        CHECK,
        f"{what}: hop {int(hops.argmax())} is {hops.max():.3g} long, more than {HOP_STEPS:g} model steps "
        f"({limit:.3g}); each waypoint must be reachable in one step",
    )
    miss = float(np.max(np.abs(plan[-1] - goal)))
    require(
        miss <= float(max_step.max()) + SLACK,
        CHECK,
        f"{what} on an unobstructed model ends at {fmt(plan[-1])}, {miss:.3g} from the goal "
        f"(more than one step, {max_step.max():g})",
    )


def _check_plans_in(planner: Planner, dim: int, seed: int) -> None:
    """One dimension: a well-formed plan, repeated by the same seed and by a pickled copy; none when stuck."""
    start = np.linspace(-0.4, -0.2, dim)
    goal = np.linspace(0.4, 0.1, dim)
    max_step = np.full(dim, MAX_STEP)
    model = LinearStepModel(max_step)
    what = _plan_text(start, goal)
    plan: object = _plan(planner, start, goal, model, seed)
    if not isinstance(plan, list):
        fail(CHECK, f"{what} returned {type(plan).__name__}, expected a list of waypoints")
    require(len(plan) > 0, CHECK, f"{what} returned an empty list; the last waypoint must be at (or near) the goal")
    for i, w in enumerate(plan):
        check_vector(CHECK, f"{what}: waypoint {i}", w, (dim,))
    _check_path(what, start, goal, plan, max_step)
    again = _plan(planner, start, goal, model, seed)
    require(
        _same_plan(plan, again),
        CHECK,
        f"{what} twice with equally seeded generators gave different plans; use only the rng passed in",
    )
    clone = roundtrip(CHECK, "the planner", planner)
    copied = _plan(clone, start, goal, model, seed)
    require(_same_plan(plan, copied), CHECK, f"a pickled copy of the planner planned differently: {what}")
    _check_no_plan(planner, start, goal, dim, seed)


def _check_no_plan(planner: Planner, start: np.ndarray, goal: np.ndarray, dim: int, seed: int) -> None:
    what = f"{_plan_text(start, goal)} on a model that cannot move (max_step 0)"
    try:
        plan = planner.plan(readonly(start), readonly(goal), StuckStepModel(dim), np.random.default_rng(seed))
    except NoPlanError:
        return
    except Exception as exc:
        fail(CHECK, f"{what} raised {type(exc).__name__}: {exc}; expected chime_core.errors.NoPlanError")
    n = len(plan) if isinstance(plan, Sequence) else "?"
    fail(CHECK, f"{what} returned a plan of {n} waypoints; it must raise chime_core.errors.NoPlanError")


def check_planner(planner: Planner, *, dims: Sequence[int] = (2, 3), seed: int = 0) -> None:
    """Check a :class:`~chime_core.interfaces.Planner` against its contract.

    On an unobstructed model whose steps move at most ``max_step = 0.1`` per
    dimension, a plan from ``start`` to a ``goal`` ≈ 0.6–0.8 away must be a
    non-empty ``list`` of finite ``(dim,)`` arrays, hops no longer than
    1.5 steps, ending within one step of the goal; the same seed gives the
    same plan (also from a pickled copy); a model that cannot move
    (``max_step`` zero, ``step`` returns the state) makes it raise
    :class:`~chime_core.errors.NoPlanError`, not another exception.
    """
    require(
        isinstance(planner, Planner),
        CHECK,
        f"got {type(planner).__name__}, expected an instance of a chime_core.interfaces.Planner subclass",
    )
    for dim in dims:
        _check_plans_in(planner, dim, seed)
