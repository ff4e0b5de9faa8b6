"""One run of a spec: build the learner, run it, record everything in a run folder.

The run folder holds ``spec.json`` (the resolved spec), ``metrics.jsonl``
(one line every report interval), ``events.jsonl`` (every hierarchy change),
``hierarchy/iter_NNNNNN.json`` (node-link snapshots after each change),
``dataset.npz`` and ``summary.json``. Every file is written atomically or
appended line by line, so an interrupted run never leaves a half-written file;
``summary.json`` appears last and marks the run finished.
"""

from __future__ import annotations

import io
import time
from pathlib import Path
from typing import Any

import numpy as np

from chime_core.engine.hierarchy import HierarchyEvent
from chime_core.engine.learner import Learner
from chime_core.errors import ChimeError
from chime_core.experiment.atomic import append_jsonl, write_bytes_atomic, write_json_atomic
from chime_core.experiment.progress import ProgressLine
from chime_core.registry import Registry

__all__ = ["run_from_spec", "write_npz_atomic"]


def write_npz_atomic(path: Path, arrays: dict[str, np.ndarray]) -> None:
    """Compressed arrays, written through :func:`write_bytes_atomic`."""
    buffer = io.BytesIO()
    np.savez_compressed(buffer, **arrays)
    write_bytes_atomic(path, buffer.getvalue())


def _prepare(run_dir: Path) -> None:
    if (run_dir / "summary.json").exists():
        raise ChimeError(f"run folder {run_dir} already holds a finished run; pass another -o DIR or remove it")
    if run_dir.exists() and any(run_dir.iterdir()):
        raise ChimeError(f"run folder {run_dir} is not empty; pass another -o DIR or remove it")
    try:
        (run_dir / "hierarchy").mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ChimeError(f"cannot create run folder {run_dir}: {exc.strerror}") from None


def run_from_spec(spec: Any, registry: Registry, output_dir: Path | None = None, progress: bool = True) -> Path:
    """Run ``spec`` to its iteration budget; return the run folder."""
    from chime_core.spec import resolved_spec_dict

    run_dir = Path(output_dir) if output_dir is not None else spec.run_folder()
    _prepare(run_dir)
    write_json_atomic(run_dir / "spec.json", resolved_spec_dict(spec))
    learner = Learner(spec, registry)
    started = time.perf_counter()

    def on_event(event: HierarchyEvent) -> None:
        append_jsonl(run_dir / "events.jsonl", event.as_dict(), fsync=False)
        write_json_atomic(run_dir / "hierarchy" / f"iter_{event.iteration:06d}.json", learner.hierarchy.node_link())

    learner.on_event = on_event
    bar = ProgressLine(spec.iterations, enabled=progress)
    report_every = max(10, spec.iterations // 100)
    while learner.iteration < spec.iterations:
        learner.run(until=learner.iteration + report_every)
        record = learner.metrics()
        record["wall_s"] = round(time.perf_counter() - started, 3)
        append_jsonl(run_dir / "metrics.jsonl", record, fsync=False)
        bar.update(learner.iteration, f"models: {len(learner.hierarchy)}  {', '.join(sorted(learner.hierarchy.models))}")
    bar.close(learner.iteration, f"models: {len(learner.hierarchy)}")

    write_npz_atomic(run_dir / "dataset.npz", learner.dataset.state_dict())
    summary = {
        "name": spec.name,
        "seed": spec.seed,
        "iterations": learner.iteration,
        "episodes": learner.episodes,
        "wall_s": round(time.perf_counter() - started, 3),
        "models": learner.metrics()["models"],
        "events": [e.as_dict() for e in learner.events],
        "hierarchy": learner.hierarchy.node_link(),
    }
    write_json_atomic(run_dir / "summary.json", summary)
    return run_dir
