"""What an ablation's summary reads of each run folder: its status, scalar metrics and curves.

Read only from the finished run folders (``summary.json``, ``metrics.jsonl``
and, when the run evaluated, ``evaluation.jsonl``; see
:mod:`chime_core.experiment.run_folder`), so a summary can be rebuilt at any
time and never depends on the process that ran the runs. Metrics of one run:

* ``models``: how many models the hierarchy holds at the end;
* ``truth.exact``, ``truth.recall``, ``truth.distractors`` and
  ``truth.discovered_at``, where the environment declares a ground truth
  (``summary.json``'s ``truth``): 1 if the final hierarchy is exact, else 0
  (so its mean is the fraction of exact runs); the fraction of true edges
  found; how many distractor spaces the final models use; the first
  iteration after which the hierarchy was exact, in the runs that got there;
* ``competence.<model>``: final recent competence of each model;
* ``first_create.<model>``: iteration at which a model of that outcome was
  first created (hierarchy events with action ``create``);
* ``eval_mean`` and ``eval.<model>``: the last evaluation, if any;
* ``wall_s``: run time in seconds.

A model that a run never created has no competence and no creation time in
that run; its curve counts it as competence 0 until it exists (what the
agent can do).
"""

from __future__ import annotations

import json
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from chime_core.experiment.ablation import Job
from chime_core.experiment.atomic import read_jsonl
from chime_core.experiment.run_folder import RunFolder

__all__ = ["Curves", "RunResult", "collect", "run_curves", "run_metrics"]

#: A run's curves: name -> (iterations, values).
Curves = dict[str, tuple[np.ndarray, np.ndarray]]


@dataclass
class RunResult:
    """What the summary needs of one run folder."""

    job: Job
    status: str  # finished | failed | interrupted | pending
    metrics: dict[str, float] = field(default_factory=dict)
    curves: Curves = field(default_factory=dict)
    error: str | None = None
    iterations: int | None = None


def _first_creations(events: Iterable[dict[str, Any]]) -> dict[str, int]:
    first: dict[str, int] = {}
    for event in events:
        if (event.get("action") or event.get("kind")) != "create":
            continue
        outcome, iteration = event["outcome"], int(event["iteration"])
        first[outcome] = min(iteration, first.get(outcome, iteration))
    return first


def run_metrics(summary: dict[str, Any], evaluations: Sequence[dict[str, Any]] = ()) -> dict[str, float]:
    """The scalar metrics of one finished run (see the module docstring)."""
    out: dict[str, float] = {"models": float(len(summary["models"]))}
    truth = summary.get("truth")
    if truth:
        out["truth.exact"] = float(bool(truth["exact"]))
        out["truth.recall"] = float(truth["recall"])
        out["truth.distractors"] = float(len(truth["distractors"]))
        if truth.get("discovered_at") is not None:
            out["truth.discovered_at"] = float(truth["discovered_at"])
    for name, model in sorted(summary["models"].items()):
        out[f"competence.{name}"] = float(model["competence"])
    for name, iteration in sorted(_first_creations(summary.get("events", [])).items()):
        out[f"first_create.{name}"] = float(iteration)
    if evaluations:
        last = evaluations[-1]
        if "mean" in last:
            out["eval_mean"] = float(last["mean"])
        for name, model in sorted(last.get("models", {}).items()):
            if isinstance(model, dict) and "competence" in model:
                out[f"eval.{name}"] = float(model["competence"])
    out["wall_s"] = float(summary["wall_s"])
    return out


def run_curves(metrics: list[dict[str, Any]], evaluations: list[dict[str, Any]]) -> Curves:
    """``competence.<model>`` (0 before the model exists), ``models`` and ``eval_mean`` over iterations."""
    curves: Curves = {}
    if metrics:
        its = np.array([r["iteration"] for r in metrics], dtype=float)
        names = sorted({name for r in metrics for name in r.get("models", {})})
        for name in names:
            values = [float(r["models"][name]["competence"]) if name in r.get("models", {}) else 0.0 for r in metrics]
            curves[f"competence.{name}"] = (its, np.array(values))
        curves["models"] = (its, np.array([float(len(r.get("models", {}))) for r in metrics]))
    rows = [r for r in evaluations if "mean" in r and "iteration" in r]
    if rows:
        its = np.array([r["iteration"] for r in rows], dtype=float)
        curves["eval_mean"] = (its, np.array([r["mean"] for r in rows], dtype=float))
    return curves


def _records(path: Path) -> list[dict[str, Any]]:
    """Every record of the log ``path``; none if the run did not write it."""
    return list(read_jsonl(path)) if path.exists() else []


def collect(jobs: Sequence[Job]) -> list[RunResult]:
    """Read every job's run folder."""
    results = []
    for job in jobs:
        folder = RunFolder(Path(job.run_dir))
        status = folder.status()
        result = RunResult(job, status)
        if status == "failed":
            try:
                result.error = json.loads(folder.error.read_text())["error"]
            except (OSError, ValueError, KeyError):
                result.error = f"failed (unreadable {folder.error.name})"
        if status == "finished":
            _read_finished(folder, result)
        results.append(result)
    return results


def _read_finished(folder: RunFolder, result: RunResult) -> None:
    """Fill ``result`` from a finished run folder; a folder whose records cannot be read counts as failed,
    with the file named, so that one damaged run does not take the whole summary down."""
    try:
        summary = json.loads(folder.summary.read_text())
        evaluations = _records(folder.evaluation)
        result.metrics = run_metrics(summary, evaluations)
        result.curves = run_curves(_records(folder.metrics), evaluations)
        result.iterations = summary.get("iterations")
    except (OSError, ValueError, KeyError, TypeError, AttributeError) as exc:
        result.status, result.metrics, result.curves = "failed", {}, {}
        result.error = (f"its records cannot be read ({type(exc).__name__}: {exc}; {folder.summary} or a log beside "
                        f"it is damaged): remove {folder.path} to run it again")
