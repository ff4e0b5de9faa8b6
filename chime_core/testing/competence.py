"""``check_competence``: a :class:`~chime_core.interfaces.CompetenceMeasure` against its contract.

``goal_competence`` is scored on reaches whose quality is known (perfect,
none, part of the way, overshoots, misses). ``data_competence`` and
``data_skill`` are scored on data sets whose controllability is known: a
constant outcome, independent noise, white noise seen through its own last
value (predictable from the context alone, so no control), and a linear
function of the features.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
from itertools import pairwise

import numpy as np

from chime_core.interfaces import CompetenceMeasure

from ._common import call, check_scalar, fmt, readonly, require, roundtrip

CHECK = "check_competence"  # the prefix of this check's messages
GOAL_OFFSET = 0.1  # goals are pushed this far further from zero, so "not moving" differs from the goal
STILL_MAX = 0.05  # the most goal_competence may give for not moving ("0, no better than not moving")
PERFECT_TOL = 1e-6  # a perfect reach must score at least 1 minus this
LADDER_STEPS = 11  # reaches from 0 to the whole way to the goal, evenly spaced
LADDER_TOL = 1e-9  # float slack on "non-decreasing along the way"

CONSTANT = "a constant outcome"
NOISE = "independent noise"
WHITE_NOISE = "white noise seen through its own last value"
LINEAR = "a linear function of the features"
# data_skill subtracts no baseline, so the contexts' own share of the prediction counts
SKILL_PREDICTED = (LINEAR, WHITE_NOISE)


@dataclass(frozen=True)
class DataCase:
    """Outcomes to score, with the contexts they come with (the features are shared by every case)."""

    outcomes: np.ndarray
    contexts: np.ndarray


@dataclass(frozen=True)
class DataScore:
    """A data score on one case: the case's label, the call made (for messages), the value it returned."""

    label: str
    what: str
    value: float


def _goal_score(measure: CompetenceMeasure, goal: np.ndarray, reached: np.ndarray, label: str) -> float:
    what = f"goal_competence(goal {fmt(goal)}, reached {fmt(reached)}) [{label}]"
    value = call(CHECK, what, measure.goal_competence, readonly(goal), readonly(reached))
    return check_scalar(CHECK, what, value, 0.0, 1.0)


def _check_goal_competence(measure: CompetenceMeasure, dim: int, rng: np.random.Generator) -> None:
    """1 for a perfect reach, about 0 for not moving, non-decreasing toward the goal, in [0, 1] for misses."""
    goal = rng.uniform(-0.5, 0.5, dim)
    goal += np.sign(goal) * GOAL_OFFSET  # away from zero: "not moving" must differ from the goal
    perfect = _goal_score(measure, goal, goal, "perfect reach")
    require(perfect >= 1 - PERFECT_TOL, CHECK, f"goal_competence of a perfect reach is {perfect:.6g}, expected 1")
    still = _goal_score(measure, goal, np.zeros(dim), "not moving")
    require(
        still <= STILL_MAX,
        CHECK,
        f"goal_competence of not moving is {still:.3g}; the contract says 0 is 'no better than not moving'",
    )
    ladder = [_goal_score(measure, goal, t * goal, f"{t:.1f} of the way") for t in np.linspace(0, 1, LADDER_STEPS)]
    require(
        all(b >= a - LADDER_TOL for a, b in pairwise(ladder)),
        CHECK,
        f"goal_competence must not decrease as the reach nears the goal; along the way: "
        f"{[round(v, 3) for v in ladder]}",
    )
    for label, reached in (("overshoot", 5 * goal), ("wrong way", -3 * goal), ("random", rng.normal(0, 1, dim))):
        _goal_score(measure, goal, reached, label)


def _data_cases(n: int, data_rng: np.random.Generator, features: np.ndarray) -> dict[str, DataCase]:
    """The four data sets, drawn in a fixed order from ``data_rng`` (after the features)."""
    none = np.zeros((n, 0))
    x = data_rng.uniform(-0.5, 0.5, (n + 1, 1))
    a = np.array([[0.8, -0.3], [0.2, 0.7]])
    return {
        CONSTANT: DataCase(np.zeros((n, 1)), none),
        NOISE: DataCase(data_rng.uniform(-0.5, 0.5, (n, 1)), none),
        WHITE_NOISE: DataCase(x[1:] - x[:-1], x[:-1]),
        LINEAR: DataCase(features @ a.T + 0.01 * data_rng.standard_normal((n, 2)), none),
    }


def _check_data_competence(
    measure: CompetenceMeasure, n: int, seed: int, noise_tol: float, control_min: float
) -> None:
    data_rng = np.random.default_rng(seed + 1)
    features = data_rng.uniform(-0.5, 0.5, (n, 2))
    cases = _data_cases(n, data_rng, features)
    clone = roundtrip(CHECK, "the competence measure", measure)
    for s in _data_scores("data_competence", measure, clone, features, cases, seed):
        if s.label == LINEAR:
            require(s.value >= control_min, CHECK,
                    f"{s.what} is {s.value:.3g}; a controllable outcome must score >= {control_min:g}")
        else:
            require(
                s.value <= noise_tol,
                CHECK,
                f"{s.what} is {s.value:.3g}; an uncontrollable outcome must score <= {noise_tol:g} (compare with the "
                "context-only baseline: skill(features + context) - max(0, skill(context)))",
            )
    for s in _data_scores("data_skill", measure, clone, features, cases, seed):
        if s.label in SKILL_PREDICTED:
            require(s.value >= control_min, CHECK, f"{s.what} is {s.value:.3g}; an outcome the features and "
                    f"contexts predict must score >= {control_min:g} (data_skill subtracts no context-only baseline)")
        else:
            require(s.value <= noise_tol, CHECK,
                    f"{s.what} is {s.value:.3g}; an outcome nothing predicts must score <= {noise_tol:g}")


def _data_score(
    name: str, m: CompetenceMeasure, what: str, case: DataCase, features: np.ndarray, seed: int
) -> float:
    """Method ``name`` of ``m`` on one case, with a freshly seeded generator: a value in [-1, 1]."""
    value = call(CHECK, what, getattr(m, name), readonly(case.outcomes), readonly(features), readonly(case.contexts),
                 np.random.default_rng(seed))
    return check_scalar(CHECK, what, value, -1.0, 1.0)


def _data_scores(
    name: str,
    measure: CompetenceMeasure,
    clone: CompetenceMeasure,
    features: np.ndarray,
    cases: dict[str, DataCase],
    seed: int,
) -> Iterator[DataScore]:
    """The score of method ``name`` on each case; once the caller has judged the value, the same call is
    checked to repeat, also on a pickled copy."""
    for label, case in cases.items():
        what = (f"{name}(outcomes {case.outcomes.shape}, features {features.shape}, contexts {case.contexts.shape}) "
                f"[{label}]")
        value = _data_score(name, measure, what, case, features, seed)
        yield DataScore(label, what, value)
        require(_data_score(name, measure, what, case, features, seed) == value, CHECK,
                f"{what} differs between two equally seeded calls; use only the rng passed in")
        require(_data_score(name, clone, what, case, features, seed) == value, CHECK,
                f"{what} differs for a pickled copy of the measure")


def check_competence(
    measure: CompetenceMeasure,
    *,
    n: int = 400,
    seed: int = 0,
    noise_tol: float = 0.15,
    control_min: float = 0.3,
) -> None:
    """Check a :class:`~chime_core.interfaces.CompetenceMeasure` against its contract.

    ``goal_competence``: a float in [0, 1]; 1 for a perfect reach; at most
    0.05 for not moving (the docstring's "0, no better than not moving");
    non-decreasing as the reach goes from 0 to the goal; in [0, 1] for
    overshoots and misses. ``data_competence`` on ``n`` examples: in
    [−1, 1]; at most ``noise_tol`` for a constant outcome, for independent
    noise, and for white noise seen through its own last value (the
    context-only baseline must cancel what the context alone predicts); at
    least ``control_min`` for a linear function of the features; identical
    for equally seeded generators and for a pickled copy; zero-column
    contexts accepted. ``data_skill`` on the same cases: at most
    ``noise_tol`` for what nothing predicts, at least ``control_min`` for
    the linear function and for the white noise seen through its last value
    (no baseline is subtracted), repeatable.
    """
    require(
        isinstance(measure, CompetenceMeasure),
        CHECK,
        f"got {type(measure).__name__}, expected an instance of a chime_core.interfaces.CompetenceMeasure subclass",
    )
    rng = np.random.default_rng(seed)
    for dim in (1, 2, 3):
        _check_goal_competence(measure, dim, rng)
    _check_data_competence(measure, n, seed, noise_tol, control_min)
