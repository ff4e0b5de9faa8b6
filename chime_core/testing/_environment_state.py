"""The environment check's snapshot part: ``get_state`` / ``set_state`` and pickling the environment.

A snapshot must be detached from the live environment, picklable, and must
fully determine the future: restoring it (live, unpickled, twice, or on a
new instance built by the factory, as resuming a checkpoint does) must
continue exactly like the original run. ``restore_atol`` loosens only the
comparisons between an original and a restored copy.
"""

from __future__ import annotations

import pickle
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from chime_core.interfaces import Environment

from ._common import call, fmt, require, roundtrip
from ._environment_runs import Command, EnvProbe, first_difference, run_env


@dataclass(frozen=True)
class Snapshot:
    """A state taken halfway through the script, and what the environment did after it."""

    state: Any  # whatever get_state() returned: opaque to the kit
    blob: bytes  # the state, pickled right when it was taken
    observation: np.ndarray  # observe() when the state was taken
    original: np.ndarray  # the observations of the rest of the script, run on from there


def _halves(commands: Sequence[Command]) -> tuple[Sequence[Command], Sequence[Command]]:
    half = len(commands) // 2
    return commands[:half], commands[half:]


def _take_snapshot(probe: EnvProbe, env: Environment, commands: Sequence[Command], seed: int) -> Snapshot:
    c = probe.check
    head, tail = _halves(commands)
    run_env(probe, env, head, seed, validate=False)
    state = call(c, "get_state()", env.get_state)
    snap_obs = np.array(env.observe(), dtype=float)
    try:
        blob = pickle.dumps(state)
    except Exception as exc:
        raise AssertionError(
            f"{c}: get_state() returned a {type(state).__name__} that pickle cannot handle "
            f"({type(exc).__name__}: {exc}); snapshots go into checkpoints"
        ) from exc
    original = run_env(probe, env, tail, None, validate=False)
    return Snapshot(state, blob, snap_obs, original)


def check_env_state(
    probe: EnvProbe,
    env: Environment,
    env_factory: Callable[[], Environment],
    commands: Sequence[Command],
    seed: int,
    restore_atol: float,
) -> None:
    """get_state / set_state: snapshots are detached, picklable, and fully determine the future."""
    snapshot = _take_snapshot(probe, env, commands, seed)
    _, tail = _halves(commands)
    _check_live_snapshot(probe, env, snapshot, tail, restore_atol)
    _check_unpickled_snapshot(probe, env, snapshot, tail, restore_atol)
    _check_resumed_instance(probe, env_factory, snapshot, tail, seed, restore_atol)


def _check_live_snapshot(
    probe: EnvProbe, env: Environment, snapshot: Snapshot, tail: Sequence[Command], restore_atol: float
) -> None:
    """The live snapshot, after the environment ran on: it must not have followed the world."""
    c = probe.check
    call(c, "set_state(get_state())", env.set_state, snapshot.state)
    now = np.array(env.observe(), dtype=float)
    snap_obs = snapshot.observation
    require(
        np.allclose(now, snap_obs, rtol=0, atol=restore_atol) if restore_atol else np.array_equal(now, snap_obs),
        c,
        f"after set_state(snapshot), observe() gave {fmt(now)} instead of {fmt(snap_obs)} seen when the "
        "snapshot was taken: get_state() must return copies, not references to live internals",
    )
    restored = run_env(probe, env, tail, None, validate=False)
    diff = first_difference(snapshot.original, restored, probe.layout, restore_atol)
    require(
        diff is None,
        c,
        f"after set_state(get_state()) the same commands gave different observations {diff}; the state must "
        "include everything, the generator too",
    )


def _check_unpickled_snapshot(
    probe: EnvProbe, env: Environment, snapshot: Snapshot, tail: Sequence[Command], restore_atol: float
) -> None:
    """One unpickled snapshot restored twice: bit-identical, whatever restore_atol says."""
    c = probe.check
    unpickled = pickle.loads(snapshot.blob)
    call(c, "set_state(unpickled snapshot)", env.set_state, unpickled)
    first = run_env(probe, env, tail, None, validate=False)
    call(c, "set_state(unpickled snapshot)", env.set_state, unpickled)
    second = run_env(probe, env, tail, None, validate=False)
    diff = first_difference(first, second, probe.layout, 0.0)
    require(
        diff is None,
        c,
        f"restoring the same snapshot twice gave different continuations {diff}: set_state() must copy what it "
        "restores (the snapshot object must not change while the environment runs)",
    )
    diff = first_difference(snapshot.original, first, probe.layout, restore_atol)
    require(diff is None, c, f"a pickled snapshot, restored, diverged from the original run {diff}")


def _check_resumed_instance(
    probe: EnvProbe,
    env_factory: Callable[[], Environment],
    snapshot: Snapshot,
    tail: Sequence[Command],
    seed: int,
    restore_atol: float,
) -> None:
    """A new instance (a resumed run) restores the snapshot too."""
    c = probe.check
    fresh = call(c, "env_factory()", env_factory)
    call(c, f"reset({seed + 1})", fresh.reset, seed + 1)
    call(c, "set_state(snapshot) on a new instance", fresh.set_state, pickle.loads(snapshot.blob))
    resumed = run_env(probe, fresh, tail, None, validate=False)
    diff = first_difference(snapshot.original, resumed, probe.layout, restore_atol)
    require(
        diff is None,
        c,
        f"a new instance given set_state(snapshot) diverged from the original run {diff}; resuming a "
        "checkpoint builds a new environment and restores its state",
    )


def check_env_pickle(
    probe: EnvProbe, env: Environment, commands: Sequence[Command], seed: int, restore_atol: float
) -> None:
    """The environment object itself pickles and continues identically."""
    c = probe.check
    head, tail = _halves(commands)
    run_env(probe, env, head, seed, validate=False)
    clone = roundtrip(c, "the environment", env)
    a = run_env(probe, env, tail, None, validate=False)
    b = run_env(probe, clone, tail, None, validate=False)
    diff = first_difference(a, b, probe.layout, restore_atol)
    require(diff is None, c, f"an unpickled copy of the environment diverged from the original {diff}")
