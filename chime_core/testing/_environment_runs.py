"""Driving an environment through a script of commands and comparing the observations of two runs.

:func:`run_env` is the one way the environment check talks to an
environment after its spaces are read: reset (or not), step through the
commands, and, when asked, validate every observation on the way.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from itertools import pairwise

import numpy as np

from chime_core.interfaces import Environment
from chime_core.spaces import Space

from ._common import call, check_vector, fail, fmt, readonly, require

# Absolute slack added to the relative bounds tolerance, so a value exactly on a zero-range bound passes.
BOUNDS_SLACK = 1e-9


@dataclass(frozen=True)
class Command:
    """One ``step(primitive, value)`` of a script."""

    primitive: str
    value: np.ndarray


@dataclass(frozen=True)
class ObservationLayout:
    """Where each observable space sits in the observation vector."""

    spaces: list[Space]
    dim: int
    slices: list[slice]

    @classmethod
    def of(cls, spaces: list[Space]) -> ObservationLayout:
        bounds = np.cumsum([0] + [s.dim for s in spaces])
        return cls(spaces, sum(s.dim for s in spaces), [slice(int(a), int(b)) for a, b in pairwise(bounds)])

    @property
    def dims_text(self) -> str:
        return " + ".join(f"{s.name} {s.dim}" for s in self.spaces)

    def space_at(self, index: int) -> Space:
        for s, sl in zip(self.spaces, self.slices):
            if sl.start <= index < sl.stop:
                return s
        raise IndexError(index)


@dataclass(frozen=True)
class EnvProbe:
    """What every run of one environment check shares: the check's name, the layout, the bounds tolerance."""

    check: str
    layout: ObservationLayout
    bounds_tol: float


def check_observation(probe: EnvProbe, what: str, obs: object) -> None:
    """``obs`` is a float64 vector of the layout's shape, finite, inside every space's bounds."""
    check, layout, bounds_tol = probe.check, probe.layout, probe.bounds_tol
    if not isinstance(obs, np.ndarray):
        fail(check, f"{what} returned {type(obs).__name__}, expected a numpy array")
    require(
        obs.shape == (layout.dim,),
        check,
        f"{what} returned shape {obs.shape}, expected ({layout.dim},) = sum of observable dims ({layout.dims_text})",
    )
    check_vector(check, what, obs, (layout.dim,), float64=True)
    for s, sl in zip(layout.spaces, layout.slices):
        tol = bounds_tol * s.range + BOUNDS_SLACK
        v = obs[sl]
        if np.any(v < s.lows - tol) or np.any(v > s.highs + tol):
            fail(
                check,
                f"{what}: observation {fmt(v)} of space {s.name!r} leaves its declared bounds "
                f"{fmt(s.lows)}..{fmt(s.highs)} (tolerance {bounds_tol:g} of the range); declare honest bounds",
            )


def env_commands(prims: list[Space], n_steps: int, seed: int) -> list[Command]:
    """Each primitive at its low and high bounds and one mixed corner, then ``n_steps`` uniform commands."""
    rng = np.random.default_rng(seed)
    commands: list[Command] = []
    for s in prims:
        commands += [Command(s.name, s.lows), Command(s.name, s.highs)]
        if s.dim > 1:
            commands.append(Command(s.name, np.where(np.arange(s.dim) % 2 == 0, s.lows, s.highs)))
    for i in rng.integers(len(prims), size=n_steps):
        commands.append(Command(prims[i].name, prims[i].sample(rng)))
    return commands


def run_env(
    probe: EnvProbe,
    env: Environment,
    commands: Sequence[Command],
    seed: int | None,
    validate: bool = True,
) -> np.ndarray:
    """Observations ``(1 + len(commands), dim)``: after ``reset(seed)`` (or now) and after each step.

    With ``validate``, every observation is checked, ``observe()`` is called
    after each to confirm it repeats what was returned, and at the end each
    returned array must still hold what it held when returned.
    """
    check = probe.check
    if seed is None:
        first = call(check, "observe()", env.observe)
        what0 = "observe()"
    else:
        first = call(check, f"reset({seed})", env.reset, seed)
        what0 = f"reset({seed})"
    returned = [first]
    if validate:
        check_observation(probe, what0, first)
        again = call(check, "observe()", env.observe)
        require(
            np.array_equal(again, first),
            check,
            f"observe() right after {what0} gave {fmt(again)}, but {what0} returned {fmt(first)}",
        )
    copies = [np.array(first, dtype=float)]
    for k, command in enumerate(commands, 1):
        what = f"step({command.primitive!r}, {fmt(command.value)}) [command {k}]"
        obs = call(check, what, env.step, command.primitive, readonly(command.value))
        if validate:
            check_observation(probe, what, obs)
            again = call(check, "observe()", env.observe)
            require(
                np.array_equal(again, obs),
                check,
                f"observe() after {what} gave {fmt(again)}, but step() returned {fmt(obs)}: "
                "step() must return observe(), and observe() must not change the world",
            )
        returned.append(obs)
        copies.append(np.array(obs, dtype=float))
    if validate:
        _check_returned_unchanged(check, returned, copies)
    return np.stack(copies)


def _check_returned_unchanged(check: str, returned: list[np.ndarray], copies: list[np.ndarray]) -> None:
    for k, (r, c) in enumerate(zip(returned, copies)):
        require(
            np.array_equal(r, c),
            check,
            f"the array returned at command {k} changed afterwards: return a fresh array "
            "(e.g. .copy()), not an internal buffer the engine's dataset would share",
        )


def first_difference(a: np.ndarray, b: np.ndarray, layout: ObservationLayout, atol: float) -> str | None:
    """``None`` if the runs agree within ``atol``, else where they first differ."""
    if a.shape != b.shape:
        return f"runs have shapes {a.shape} and {b.shape}"
    bad = np.abs(a - b) > atol
    if not bad.any():
        return None
    k, j = (int(x) for x in np.argwhere(bad)[0])
    s = layout.space_at(j)
    sl = layout.slices[layout.spaces.index(s)]
    return f"at observation {k} (0 = start), space {s.name!r}: {fmt(a[k, sl])} vs {fmt(b[k, sl])}"
