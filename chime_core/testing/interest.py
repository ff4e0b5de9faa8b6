"""``check_interest_model``: an :class:`~chime_core.interfaces.InterestModel` factory against its contract.

The model samples goals and is told a synthetic competence for each: one
that improves in one half of the goal box and stays low in the other,
enough for a region tree to split. Now and then the goal is a corner of the
box and the competence an extreme (0 or 1), as random exploration and
perfect reaches produce. Two equally seeded runs, and a pickled copy
continuing a run, must sample and score identically.
"""

from __future__ import annotations

import pickle
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from chime_core.interfaces import InterestModel

from ._common import call, check_scalar, check_vector, fmt, readonly, require, roundtrip

CHECK = "check_interest_model"  # the prefix of this check's messages
EDGE_EVERY = 50  # every this many updates (at offset EDGE_OFFSET) the goal is a corner of the box
EDGE_OFFSET = 7  # where in each period the corner goal comes
SKILL_RAMP = 200  # updates over which the competence in the learnable half rises to 1
LOW_SKILL = 0.1  # the competence in the half that is never learnt
COMPETENCE_NOISE = 0.05  # standard deviation of the noise on the synthetic competence
N_UPDATES_1D = 60  # the most updates run on the one-dimensional box


@dataclass(frozen=True)
class TraceStep:
    """One update of a run: the goal given, and the interest reported after it."""

    goal: np.ndarray
    interest: float


def _interest(model: InterestModel, when: str) -> float:
    value = call(CHECK, "interest", lambda: model.interest)
    return check_scalar(CHECK, f"interest {when}", value, 0.0, np.inf)


def _goal_and_competence(
    model: InterestModel, low: np.ndarray, high: np.ndarray, t: int, rng: np.random.Generator
) -> tuple[np.ndarray, float]:
    """Update ``t``'s goal (sampled, or a corner of the box) and its synthetic competence."""
    if t % EDGE_EVERY == EDGE_OFFSET:  # goals on the box's edges (from random exploration), extreme competences
        at_low = t % (2 * EDGE_EVERY) == EDGE_OFFSET
        return (low if at_low else high).copy(), float(at_low)
    goal = call(CHECK, "sample(rng)", model.sample, rng)
    check_vector(CHECK, "sample(rng)", goal, (len(low),))
    require(
        np.all(goal >= low) and np.all(goal <= high),
        CHECK,
        f"sample(rng) returned {fmt(goal)}, outside the goal box {fmt(low)}..{fmt(high)}",
    )
    mid = (low[0] + high[0]) / 2
    skill = min(1.0, t / SKILL_RAMP) if goal[0] > mid else LOW_SKILL
    return goal, float(np.clip(skill + COMPETENCE_NOISE * rng.standard_normal(), 0.0, 1.0))


def _interest_run(
    model: InterestModel, low: np.ndarray, high: np.ndarray, n: int, rng: np.random.Generator, start: int = 0
) -> list[TraceStep]:
    """Sample, score with a synthetic competence that improves in one half of the box, update."""
    trace = []
    for t in range(start, start + n):
        goal, competence = _goal_and_competence(model, low, high, t, rng)
        call(CHECK, f"update({fmt(goal)}, {competence:.3g})", model.update, readonly(goal), competence)
        trace.append(TraceStep(goal.copy(), _interest(model, f"after {t + 1} updates")))
    return trace


def _same_trace(a: list[TraceStep], b: list[TraceStep], who: str) -> None:
    for i, (sa, sb) in enumerate(zip(a, b)):
        require(
            np.array_equal(sa.goal, sb.goal) and sa.interest == sb.interest,
            CHECK,
            f"{who} diverged at update {i}: goal {fmt(sa.goal)} vs {fmt(sb.goal)}, interest {sa.interest:.6g} vs "
            f"{sb.interest:.6g}; use only the rng passed to sample()",
        )


def _build(
    factory: Callable[..., InterestModel],
    what: str,
    lo: np.ndarray,
    hi: np.ndarray,
    given_low: np.ndarray,
    given_high: np.ndarray,
) -> InterestModel:
    """A model over the box, given as copies of ``lo``/``hi`` which it must leave alone."""
    m = call(CHECK, what, factory, low=given_low, high=given_high)
    require(
        isinstance(m, InterestModel),
        CHECK,
        f"{what} returned {type(m).__name__}, expected a subclass of chime_core.interfaces.InterestModel",
    )
    require(
        np.array_equal(given_low, lo) and np.array_equal(given_high, hi),
        CHECK,
        f"{what} modified the low/high arrays passed to it; copy them",
    )
    _interest(m, "before any update")
    return m


def _check_box(factory: Callable[..., InterestModel], lo: np.ndarray, hi: np.ndarray, n: int, seed: int) -> None:
    """``n`` updates on one box: two equally seeded runs, then a pickled copy continuing the first."""
    what = f"factory(low={fmt(lo)}, high={fmt(hi)})"
    given_low, given_high = lo.copy(), hi.copy()
    models = [_build(factory, what, lo, hi, given_low, given_high) for _ in range(2)]
    half = n // 2
    rng_a, rng_b = np.random.default_rng(seed), np.random.default_rng(seed)
    trace_a = _interest_run(models[0], lo, hi, half, rng_a)
    trace_b = _interest_run(models[1], lo, hi, half, rng_b)
    _same_trace(trace_a, trace_b, "two equally seeded runs")
    clone = roundtrip(CHECK, "the interest model", models[0])
    rng_clone = pickle.loads(pickle.dumps(rng_a))
    rest_a = _interest_run(models[0], lo, hi, n - half, rng_a, start=half)
    rest_clone = _interest_run(clone, lo, hi, n - half, rng_clone, start=half)
    _same_trace(rest_a, rest_clone, "a pickled copy of the interest model")
    require(
        np.array_equal(given_low, lo) and np.array_equal(given_high, hi),
        CHECK,
        "the low/high arrays passed to the factory were modified while the model ran; copy them",
    )


def check_interest_model(
    factory: Callable[..., InterestModel],
    *,
    low: Sequence[float] = (-0.5, 0.0, -1.0),
    high: Sequence[float] = (0.5, 0.2, 1.0),
    n_updates: int = 300,
    seed: int = 0,
) -> None:
    """Check an :class:`~chime_core.interfaces.InterestModel` factory against its contract.

    ``factory(low=, high=)`` builds a model over the goal box (arrays, what
    the registry passes). Over ``n_updates`` goals scored by a synthetic
    competence that improves in half of the box (enough for region trees to
    split), checked: goals have shape ``(dim,)`` and lie in ``[low, high]``;
    ``update`` accepts competences in [0, 1] (0 and 1 included) and goals on
    the box's edges; ``interest`` is a finite float ≥ 0 throughout; equally
    seeded runs and a pickled copy behave identically; ``low``/``high`` are
    not modified; a one-dimensional box works.
    """
    low_a, high_a = np.asarray(low, dtype=float), np.asarray(high, dtype=float)
    for lo, hi, n in ((low_a, high_a, n_updates), (low_a[:1], high_a[:1], min(n_updates, N_UPDATES_1D))):
        _check_box(factory, lo, hi, n, seed)
