"""Same seed and commands, same observations — across processes, resets, snapshots and pickles."""

from __future__ import annotations

import copy
import hashlib
import pickle
import subprocess
import sys

import numpy as np
import pytest

pytest.importorskip("pymunk")

from chime_plugins_pymunk import RoomEnvironment, RoomParams, WorldChange

# A busy run: random placement, periodic resets, a world change, distractors of every kind,
# and commands that push things around (enough contacts for rounding to show if anything drifts).
BUSY = dict(
    preset="paper",
    random_placement=True,
    changes=[
        WorldChange(at=120, action="remove", target="object2"),
        WorldChange(at=260, action="add", target="object2"),
    ],
)

_RUN = """
import hashlib, numpy as np
from chime_plugins_pymunk import RoomEnvironment, RoomParams, WorldChange
from tests.test_room_determinism import BUSY, run_hash
print(run_hash(RoomEnvironment(RoomParams(**BUSY)), seed=7, n=500))
"""


def commands(n: int, seed: int, names: list[str]):
    rng = np.random.default_rng(seed)
    for _ in range(n):
        name = names[0] if rng.random() < 0.7 else names[rng.integers(1, len(names))]
        yield name, rng.uniform(-1.0, 1.0, 2 if name == "wheels" else 1)


def run(env: RoomEnvironment, n: int, seed: int = 1) -> np.ndarray:
    names = [s.name for s in env.primitive_spaces]
    return np.array([env.step(name, value) for name, value in commands(n, seed, names)])


def run_hash(env: RoomEnvironment, seed: int, n: int) -> str:
    first = env.reset(seed)
    return hashlib.sha256(first.tobytes() + run(env, n).tobytes()).hexdigest()


def test_two_processes_give_bit_identical_runs():
    hashes = [
        subprocess.run(
            [sys.executable, "-c", _RUN], capture_output=True, text=True, check=True, cwd=_repo()
        ).stdout.strip()
        for _ in range(2)
    ]
    assert len(hashes[0]) == 64
    assert hashes[0] == hashes[1]
    assert hashes[0] == run_hash(RoomEnvironment(RoomParams(**BUSY)), seed=7, n=500)  # and this process too


def test_reset_with_a_seed_forgets_the_past():
    env = RoomEnvironment(RoomParams(**BUSY))
    a = run_hash(env, seed=3, n=150)
    run(env, 77, seed=9)  # anything in between
    assert run_hash(env, seed=3, n=150) == a
    assert run_hash(env, seed=4, n=150) != a


def test_a_snapshot_restored_twice_continues_identically_both_times():
    env = RoomEnvironment(RoomParams(**BUSY))
    env.reset(2)
    run(env, 95, seed=5)  # mid-run, in the middle of pushes and resets
    snap = env.get_state()
    obs = env.observe()
    first = run(env, 120, seed=6)
    env.set_state(snap)
    assert np.array_equal(env.observe(), obs)
    second = run(env, 120, seed=6)
    env.set_state(snap)
    third = run(env, 120, seed=6)
    assert np.array_equal(second, third)
    # the original run and the restored ones only differ by rounding from hidden solver caches
    assert np.allclose(first[:, :18], second[:, :18], atol=1e-3)
    assert np.array_equal(first[:, 18:], second[:, 18:])  # the generator state is part of the snapshot


def test_snapshots_pickle_and_restore_in_a_fresh_environment():
    env = RoomEnvironment(RoomParams(**BUSY))
    env.reset(8)
    run(env, 40)
    blob = pickle.dumps(env.get_state())
    expected = run(env, 60, seed=2)
    env.set_state(pickle.loads(blob))
    restored_once = run(env, 60, seed=2)
    other = RoomEnvironment(RoomParams(**BUSY))
    other.set_state(pickle.loads(blob))
    assert np.array_equal(run(other, 60, seed=2), restored_once)
    assert np.allclose(expected[:, :18], restored_once[:, :18], atol=1e-3)


def test_the_environment_itself_pickles_and_deep_copies():
    env = RoomEnvironment(RoomParams(**BUSY))
    env.reset(4)
    run(env, 30)
    blob = pickle.dumps(env)
    a, b, c = pickle.loads(blob), pickle.loads(blob), copy.deepcopy(pickle.loads(blob))
    ra, rb, rc = run(a, 50, seed=3), run(b, 50, seed=3), run(c, 50, seed=3)
    assert np.array_equal(ra, rb) and np.array_equal(ra, rc)
    assert [s.name for s in a.observable_spaces] == [s.name for s in env.observable_spaces]


def test_snapshot_from_another_room_is_refused():
    snap = RoomEnvironment(RoomParams(width=300.0)).get_state()
    with pytest.raises(Exception, match="different parameters"):
        RoomEnvironment().set_state(snap)
    with pytest.raises(Exception, match="RoomSnapshot"):
        RoomEnvironment().set_state({"not": "a snapshot"})


def _repo() -> str:
    from pathlib import Path

    return str(Path(__file__).resolve().parents[1])
