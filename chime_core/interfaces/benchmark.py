"""Optional environment capabilities for benchmarks and reports.

A benchmark environment knows the hierarchy a learner *should* discover
(the paper's Fig. 4 top for the room, §IV); reports and benchmarks compare
the discovered hierarchy with it. An environment that can picture itself
lets ``chime report`` draw trajectories in it. Neither is required: an
environment opts in by defining the methods, no base class needed, and
callers test for them with :func:`ground_truth_of` / ``isinstance(env,
DrawableEnvironment)``.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, field
from typing import Any, Protocol, runtime_checkable

__all__ = ["BenchmarkEnvironment", "DrawableEnvironment", "GroundTruth", "TrueEdge", "ground_truth_of"]


@dataclass(frozen=True)
class TrueEdge:
    """A model the learner should build: ``outcome`` controlled through one of ``policies``.

    ``policies`` are alternatives (object 1 *or* object 2 can put something
    on a spot); ``contexts`` are the spaces the model is expected to look at
    (may be empty). Names are space names, without dimension selections.
    """

    outcome: str
    policies: tuple[str, ...]
    contexts: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        object.__setattr__(self, "policies", tuple(self.policies))
        object.__setattr__(self, "contexts", tuple(self.contexts))
        if not self.policies:
            raise ValueError(f"true edge for {self.outcome!r} names no policy space")
        if self.outcome in self.policies:
            raise ValueError(f"true edge for {self.outcome!r} has its own outcome as policy")


@dataclass(frozen=True)
class GroundTruth:
    """The true hierarchy of a benchmark environment.

    ``edges``: the models that must be found, one per outcome space.
    ``legitimate_extra``: outcome spaces whose models are neither required
    nor errors (in the room, the robot-relative offsets: approaching an object
    is a real, learnable skill). ``distractors``: spaces nothing may be built
    on — as outcome, policy or context (the paper's useless primitives and
    noise/constant observables).
    """

    edges: tuple[TrueEdge, ...]
    legitimate_extra: frozenset[str] = field(default_factory=frozenset)
    distractors: frozenset[str] = field(default_factory=frozenset)

    def __post_init__(self) -> None:
        object.__setattr__(self, "edges", tuple(self.edges))
        object.__setattr__(self, "legitimate_extra", frozenset(self.legitimate_extra))
        object.__setattr__(self, "distractors", frozenset(self.distractors))
        outcomes = [e.outcome for e in self.edges]
        doubled = sorted({o for o in outcomes if outcomes.count(o) > 1})
        if doubled:
            raise ValueError(f"ground truth has more than one edge into {', '.join(doubled)}")
        tainted = sorted(
            {e.outcome for e in self.edges if e.outcome in self.distractors}
            | {p for e in self.edges for p in (*e.policies, *e.contexts) if p in self.distractors}
        )
        if tainted:
            raise ValueError(f"ground truth builds on spaces it calls distractors: {', '.join(tainted)}")

    @property
    def outcomes(self) -> tuple[str, ...]:
        return tuple(e.outcome for e in self.edges)

    def edge(self, outcome: str) -> TrueEdge | None:
        """The true edge into ``outcome``, if any."""
        return next((e for e in self.edges if e.outcome == outcome), None)

    def spaces(self) -> frozenset[str]:
        """Every space named by a true edge (outcomes, policy alternatives, contexts)."""
        return frozenset(s for e in self.edges for s in (e.outcome, *e.policies, *e.contexts))

    @staticmethod
    def distractors_by_prefix(names: Iterable[str], prefixes: tuple[str, ...]) -> frozenset[str]:
        """The names that start with one of ``prefixes`` (a convenience for environments)."""
        return frozenset(n for n in names if n.startswith(prefixes))


@runtime_checkable
class BenchmarkEnvironment(Protocol):
    """An environment that knows the hierarchy a learner should discover in it."""

    def ground_truth(self) -> GroundTruth:
        """The true hierarchy of this environment as built (distractor counts included)."""
        ...


@runtime_checkable
class DrawableEnvironment(Protocol):
    """An environment that can draw itself on matplotlib axes (for run reports)."""

    def draw(self, ax: Any, trajectory: Any = None, title: str | None = None, goal: Any = None) -> Any:
        """Draw the current state on ``ax``.

        ``trajectory``: ``(T, observation dim)`` observations of an episode,
        drawn as tracks. ``goal``: optional ``(outcome space name, target
        value in the space's units)`` to mark; an environment may ignore
        goals it cannot picture. Returns ``ax``.
        """
        ...


def ground_truth_of(env: Any) -> GroundTruth | None:
    """``env.ground_truth()`` if the environment offers one, else ``None``."""
    if isinstance(env, BenchmarkEnvironment):
        truth = env.ground_truth()
        if not isinstance(truth, GroundTruth):
            raise TypeError(f"{type(env).__name__}.ground_truth() returned {type(truth).__name__}, not GroundTruth")
        return truth
    return None
