"""Checkpoints and ``chime resume``: a killed run, resumed, writes what an uninterrupted run writes."""

from __future__ import annotations

import json
import os
import pickle
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import chime_core.experiment.runner as runner
from chime_core.cli import main
from chime_core.errors import ChimeError
from chime_core.experiment.checkpoint import (
    CHECKPOINT_FILE,
    Checkpoint,
    detached_callbacks,
    dumps_learner,
    load_checkpoint,
    loads_learner,
)

REPO = Path(__file__).resolve().parents[1]

# The plain room, small hierarchy interval: models appear within ~100 iterations,
# so checkpoints carry a real hierarchy (inverse models, interest trees); the
# testbench runs at 0, 150, 300 and 400 (evaluation.jsonl, evaluation/).
TINY = """\
name: tiny
seed: 3
iterations: 400
checkpoint_every: 100
environment: {type: room, preset: plain}
learner:
  hierarchy: {every: 20}
evaluation: {every: 150, goals: 3}
"""


@pytest.fixture(scope="module")
def registry(room_registry):
    return room_registry


@pytest.fixture(scope="module")
def uninterrupted(tmp_path_factory, registry) -> Path:
    """The reference: the same spec, run in one go."""
    folder = tmp_path_factory.mktemp("reference")
    (folder / "tiny.yaml").write_text(TINY)
    assert main(["run", str(folder / "tiny.yaml"), "-o", str(folder / "run"), "--no-progress"],
                registry_factory=lambda: registry) == 0
    return folder / "run"


def _records(path: Path) -> list[dict]:
    records = [json.loads(line) for line in path.read_text().splitlines()]
    for record in records:
        record.pop("wall_s", None)
    return records


def assert_same_run(a: Path, b: Path) -> None:
    """Everything but wall-clock fields is identical."""
    for name in ("metrics.jsonl", "events.jsonl", "evaluation.jsonl"):
        assert _records(a / name) == _records(b / name), name
    assert [r["iteration"] for r in _records(a / "evaluation.jsonl")] == [0, *_boundaries(a, (150, 300)), 400]
    sa, sb = json.loads((a / "summary.json").read_text()), json.loads((b / "summary.json").read_text())
    sa.pop("wall_s"), sb.pop("wall_s")
    assert sa == sb
    assert sa["models"], "the reference run should have found models, or the test proves little"
    da, db = np.load(a / "dataset.npz"), np.load(b / "dataset.npz")
    assert sorted(da) == sorted(db)
    for key in da:
        np.testing.assert_array_equal(da[key], db[key], err_msg=key)
    for sub in ("hierarchy", "evaluation"):  # snapshots, recorded test episodes
        files_a, files_b = sorted((a / sub).iterdir()), sorted((b / sub).iterdir())
        assert files_a and [p.name for p in files_a] == [p.name for p in files_b], sub
        for p, q in zip(files_a, files_b):
            assert _same(_load(p), _load(q)), p.name
    assert not (a / CHECKPOINT_FILE).exists() and not (b / CHECKPOINT_FILE).exists()  # removed when finished


def _boundaries(run_dir: Path, due: tuple[int, ...]) -> list[int]:
    """The iterations at which what was due at ``due`` happened: the first episode boundary on or
    after each (a metrics record falls on every one, as do checkpoints and test-bench scores)."""
    recorded = [r["iteration"] for r in _records(run_dir / "metrics.jsonl")]
    return [min(i for i in recorded if i >= d) for d in due]


def _load(path: Path):
    return json.loads(path.read_text()) if path.suffix == ".json" else pickle.loads(path.read_bytes())


def _same(a, b) -> bool:
    """Deep equality of records holding arrays. A recorded environment state is compared by
    its parameters only: pymunk spaces pickle to different bytes for the same state."""
    if isinstance(a, dict):
        return a.keys() == b.keys() and all(
            (a[k].params_json == b[k].params_json) if k == "env_state" else _same(a[k], b[k]) for k in a)
    if isinstance(a, list | tuple):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b))
    if isinstance(a, np.ndarray):
        return np.array_equal(a, b)
    return a == b


def _lines(path: Path) -> int:
    return path.read_bytes().count(b"\n") if path.exists() else 0


def test_a_run_killed_after_a_checkpoint_resumes_to_the_same_result(tmp_path, registry, uninterrupted, capsys):
    (tmp_path / "tiny.yaml").write_text(TINY)
    run_dir = tmp_path / "run"
    proc = subprocess.Popen(
        [sys.executable, "-m", "chime_core.cli", "run", "tiny.yaml", "-o", "run", "--no-progress"],
        cwd=tmp_path, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
        env={**os.environ, "PYTHONPATH": str(REPO)},
    )
    deadline = time.monotonic() + 60
    try:
        # Kill it for real once the first checkpoint exists and it has logged past it.
        while not ((run_dir / CHECKPOINT_FILE).exists() and _lines(run_dir / "metrics.jsonl") >= 13):
            assert proc.poll() is None, f"the run ended before it could be killed: {proc.stderr.read().decode()}"
            assert time.monotonic() < deadline, "no checkpoint within 60 s"
            time.sleep(0.005)
        proc.send_signal(signal.SIGKILL)
    finally:
        proc.wait()
    assert proc.returncode == -signal.SIGKILL
    assert not (run_dir / "summary.json").exists()
    checkpoint = load_checkpoint(run_dir)
    assert checkpoint.iteration >= 100
    assert _lines(run_dir / "metrics.jsonl") > checkpoint.jsonl_lines["metrics.jsonl"]  # records to rewind

    status = main(["resume", str(run_dir), "--no-progress"], registry_factory=lambda: registry)
    out = capsys.readouterr().out
    assert status == 0, out
    assert f"resumed from iteration {checkpoint.iteration}" in out
    assert_same_run(uninterrupted, run_dir)


def test_an_exception_mid_run_then_resume_gives_the_same_result(tmp_path, registry, uninterrupted, monkeypatch):
    """Fails after the third checkpoint, with records already written past it.

    The testbench, due at 300, scores right after the checkpoint due at 300
    (both at the first episode boundary on or after 300, when the next episode
    opens): a record of the checkpoint's own iteration that the checkpoint
    does not cover, so rewinding by iteration would keep it twice.
    """
    due = _boundaries(uninterrupted, (100, 200, 300))
    real_checkpoint, real_append = runner.checkpoint_and_reload, runner.append_jsonl
    checkpoints = []

    def counting_checkpoint(*args, **kwargs):
        learner = real_checkpoint(*args, **kwargs)
        checkpoints.append(learner.iteration)
        return learner

    def failing_append(path, record, **kwargs):
        real_append(path, record, **kwargs)
        if len(checkpoints) == 3 and Path(path).name == "metrics.jsonl" and record["iteration"] >= 330:
            raise RuntimeError("injected crash")

    monkeypatch.setattr(runner, "checkpoint_and_reload", counting_checkpoint)
    monkeypatch.setattr(runner, "append_jsonl", failing_append)
    (tmp_path / "tiny.yaml").write_text(TINY)
    spec_path, run_dir = tmp_path / "tiny.yaml", tmp_path / "run"
    assert main(["run", str(spec_path), "-o", str(run_dir), "--no-progress"], registry_factory=lambda: registry) == 1
    monkeypatch.setattr(runner, "checkpoint_and_reload", real_checkpoint)
    monkeypatch.setattr(runner, "append_jsonl", real_append)
    checkpoint = load_checkpoint(run_dir)
    assert checkpoints == due and checkpoint.iteration == due[2]
    recorded = [r["iteration"] for r in _records(uninterrupted / "metrics.jsonl")]
    written_past = [i for i in recorded if due[2] < i <= min(i for i in recorded if i >= 330)]
    assert len(written_past) >= 2
    assert _lines(run_dir / "metrics.jsonl") == checkpoint.jsonl_lines["metrics.jsonl"] + len(written_past)
    assert _lines(run_dir / "evaluation.jsonl") == checkpoint.jsonl_lines["evaluation.jsonl"] + 1
    assert f"evaluation/iter_{due[2]:06d}_robot.pkl" not in checkpoint.files and (run_dir / "evaluation").exists()

    folder, start = runner.resume_run(run_dir, registry, progress=False)
    assert (folder, start) == (run_dir, due[2])
    assert_same_run(uninterrupted, run_dir)


def test_a_run_killed_before_its_first_checkpoint_starts_again(tmp_path, registry, uninterrupted, capsys):
    run_dir = tmp_path / "run"
    (run_dir / "hierarchy").mkdir(parents=True)
    (run_dir / "spec.json").write_text((uninterrupted / "spec.json").read_text())
    metrics = (uninterrupted / "metrics.jsonl").read_text().splitlines(keepends=True)
    (run_dir / "metrics.jsonl").write_text("".join(metrics[:4]) + metrics[4][:20])  # a torn last line
    (run_dir / "events.jsonl").write_text((uninterrupted / "events.jsonl").read_text().splitlines()[0] + "\n")
    assert main(["resume", str(run_dir), "--no-progress"], registry_factory=lambda: registry) == 0
    assert "no checkpoint yet: ran again from the start" in capsys.readouterr().out
    assert_same_run(uninterrupted, run_dir)


def test_resume_refuses_what_it_cannot_resume(tmp_path, registry, uninterrupted, capsys):
    assert main(["resume", str(uninterrupted)], registry_factory=lambda: registry) == 2
    assert "holds a finished run (summary.json); nothing to resume" in capsys.readouterr().err
    assert main(["resume", str(tmp_path)], registry_factory=lambda: registry) == 2
    assert "is not a run folder: it has no spec.json" in capsys.readouterr().err
    (tmp_path / "spec.json").write_text((uninterrupted / "spec.json").read_text())
    (tmp_path / CHECKPOINT_FILE).write_bytes(b"not a pickle")
    assert main(["resume", str(tmp_path)], registry_factory=lambda: registry) == 2
    assert "not a readable checkpoint" in capsys.readouterr().err
    # a checkpoint of an earlier format (the learner's state had another shape): refused by name
    (tmp_path / CHECKPOINT_FILE).write_bytes(pickle.dumps(Checkpoint(iteration=10, wall_s=0.0, learner=b"", format=1)))
    assert main(["resume", str(tmp_path)], registry_factory=lambda: registry) == 2
    assert "not a checkpoint of this version of CHIME" in capsys.readouterr().err


class _Spec:
    pass


class _Inner:
    def __init__(self):
        self.fine = np.arange(3)
        self.hook = lambda: None  # a closure the checkpoint cannot pickle


class _FakeLearner:
    def __init__(self):
        self.spec = _Spec()
        self.iteration = 7
        self.on_event = lambda event: None
        self.on_anything_else = print
        self.executor = _Inner()


def test_unpicklable_state_is_named_and_callbacks_are_detached_then_restored():
    learner = _FakeLearner()
    with pytest.raises(ChimeError, match=r"cannot checkpoint the run: learner\.executor\.hook does not pickle"):
        dumps_learner(learner, learner.spec, None)
    assert callable(learner.on_event) and learner.on_anything_else is print  # restored after the failure
    learner.executor.hook = None
    other_spec = _Spec()
    restored = loads_learner(dumps_learner(learner, learner.spec, None), other_spec, None)
    assert restored.on_event is None and restored.on_anything_else is None and restored.iteration == 7
    assert restored.spec is other_spec  # the spec is not in the pickle: the resuming process supplies it
    with detached_callbacks(learner) as saved:
        assert set(saved) == {"on_event", "on_anything_else"} and learner.on_event is None
    assert learner.on_anything_else is print


def test_checkpoint_every_zero_takes_no_checkpoint(tmp_path, registry, monkeypatch):
    taken = []
    monkeypatch.setattr(runner, "checkpoint_and_reload", lambda *a, **k: taken.append(1))
    (tmp_path / "s.yaml").write_text(TINY.replace("iterations: 400", "iterations: 60")
                                     .replace("checkpoint_every: 100", "checkpoint_every: 0"))
    assert main(["run", str(tmp_path / "s.yaml"), "-o", str(tmp_path / "r"), "--no-progress"],
                registry_factory=lambda: registry) == 0
    assert taken == [] and (tmp_path / "r" / "summary.json").exists()


def test_a_real_learner_with_an_unpicklable_part_is_named(registry):
    from chime_core.experiment.compose import build_learner
    from chime_core.spec import validate_spec

    spec = validate_spec({"iterations": 10, "environment": {"type": "room"}, "evaluation": {"every": 0}}, registry)
    learner = build_learner(spec, registry)
    loads_learner(dumps_learner(learner, spec, registry), spec, registry)  # the spec's run-time models and the registry are fine
    learner.executor.trajectory_hook = lambda *args: None
    with pytest.raises(ChimeError, match=r"learner\.executor\.trajectory_hook does not pickle"):
        dumps_learner(learner, spec, registry)


@pytest.mark.parametrize("pauses", [(), (37, 38, 151, 152, 299)], ids=["one call", "odd pauses"])
def test_where_a_run_pauses_does_not_change_what_it_learns(tmp_path, registry, uninterrupted, pauses):
    """The runner pauses every report interval (10 iterations here) to record metrics; a learner
    run in one ``run()`` call, or paused anywhere else, learns the same dataset, events and scores.

    Pausing used to cut the episode in progress, so a run's path hung on its metrics interval.
    """
    from chime_core.experiment.compose import build_learner
    from chime_core.spec import load_spec

    (tmp_path / "tiny.yaml").write_text(TINY)
    learner = build_learner(load_spec(tmp_path / "tiny.yaml", registry), registry)
    for until in pauses:
        learner.run(until=until)
        assert learner.iteration >= until
    learner.run()
    assert learner.iteration == 400
    reference = np.load(uninterrupted / "dataset.npz")
    state = learner.dataset.state_dict()
    assert sorted(state) == sorted(reference)
    for key in reference:
        np.testing.assert_array_equal(state[key], reference[key], err_msg=key)
    assert [e.as_dict() for e in learner.events] == _records(uninterrupted / "events.jsonl")
    assert learner.evaluations == _records(uninterrupted / "evaluation.jsonl")
