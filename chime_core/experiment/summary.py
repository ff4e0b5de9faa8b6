"""The summary of an ablation: a long table, a pivot with bootstrap intervals, curves per variant.

Read only from the finished run folders (``summary.json``, ``metrics.jsonl``
and, when the run evaluated, ``evaluation.jsonl``), so it can be rebuilt at
any time (``chime ablate SPEC --summary-only``) and never depends on the
process that ran the runs. Metrics of one run:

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
that run: the pivot says in how many runs each metric exists (``k/n``), and
the curves count it as competence 0 until it exists (what the agent can do).

Intervals are percentile bootstrap intervals of the mean over seeds (Efron &
Tibshirani 1993, ch. 13), drawn from a generator seeded per (variant,
metric), so the tables are the same every time they are rebuilt.
"""

from __future__ import annotations

import csv
import io
import json
import math
import zlib
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from chime_core.experiment.ablation import Job
from chime_core.experiment.atomic import read_jsonl, write_bytes_atomic, write_json_atomic, write_text_atomic
from chime_core.experiment.pool import ERROR_FILE, job_status

__all__ = [
    "RunResult",
    "bootstrap_ci",
    "collect",
    "long_rows",
    "pivot",
    "run_metrics",
    "write_summary",
]

RESAMPLES = 2000
LEVEL = 0.95
BOOTSTRAP_SEED = 0


@dataclass
class RunResult:
    """What the summary needs of one run folder."""

    job: Job
    status: str  # finished | failed | interrupted | pending
    metrics: dict[str, float] = field(default_factory=dict)
    curves: dict[str, tuple[np.ndarray, np.ndarray]] = field(default_factory=dict)  # name -> (iterations, values)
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


Curves = dict[str, tuple[np.ndarray, np.ndarray]]


def _curves(metrics: list[dict[str, Any]], evaluations: list[dict[str, Any]]) -> Curves:
    """``competence.<model>`` (0 before the model exists), ``models`` and ``eval_mean`` over iterations."""
    curves: dict[str, tuple[np.ndarray, np.ndarray]] = {}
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


def collect(jobs: Sequence[Job]) -> list[RunResult]:
    """Read every job's run folder."""
    results = []
    for job in jobs:
        run_dir = Path(job.run_dir)
        status = job_status(run_dir)
        result = RunResult(job, status)
        if status == "failed":
            try:
                result.error = json.loads((run_dir / ERROR_FILE).read_text())["error"]
            except (OSError, ValueError, KeyError):
                result.error = "failed (unreadable error.json)"
        if status == "finished":
            summary = json.loads((run_dir / "summary.json").read_text())
            evaluation_file = run_dir / "evaluation.jsonl"
            evaluations = list(read_jsonl(evaluation_file)) if evaluation_file.exists() else []
            metrics_file = run_dir / "metrics.jsonl"
            metrics = list(read_jsonl(metrics_file)) if metrics_file.exists() else []
            result.metrics = run_metrics(summary, evaluations)
            result.curves = _curves(metrics, evaluations)
            result.iterations = summary.get("iterations")
        results.append(result)
    return results


# --------------------------------------------------------------------------- statistics


def bootstrap_ci(
    values: Sequence[float], rng: np.random.Generator, resamples: int = RESAMPLES, level: float = LEVEL
) -> tuple[float, float]:
    """Percentile bootstrap interval of the mean of ``values``."""
    x = np.asarray(values, dtype=float)
    if x.size == 0:
        return (math.nan, math.nan)
    if x.size == 1:
        return (float(x[0]), float(x[0]))
    means = x[rng.integers(0, x.size, size=(resamples, x.size))].mean(axis=1)
    lo, hi = np.quantile(means, [(1 - level) / 2, (1 + level) / 2])
    return float(lo), float(hi)


def _rng_for(variant: str, metric: str, seed: int) -> np.random.Generator:
    """One generator per cell: adding a variant or a metric changes no other interval."""
    return np.random.default_rng([seed, zlib.crc32(variant.encode()), zlib.crc32(metric.encode())])


def _metric_order(name: str) -> tuple[int, str]:
    prefixes = ["models", "truth.", "competence.", "first_create.", "eval_mean", "eval.", "wall_s"]
    rank = next((i for i, p in enumerate(prefixes) if name == p or name.startswith(p)), len(prefixes))
    return rank, name


def long_rows(results: Sequence[RunResult]) -> list[dict[str, Any]]:
    """``variant, seed_index, seed, metric, value`` for every finished run and metric."""
    rows = []
    for r in results:
        for metric in sorted(r.metrics, key=_metric_order):
            rows.append({"variant": r.job.variant, "seed_index": r.job.seed_index, "seed": r.job.seed,
                         "metric": metric, "value": r.metrics[metric]})
    return rows


def pivot(
    results: Sequence[RunResult], variants: Sequence[str], seed: int = BOOTSTRAP_SEED,
    resamples: int = RESAMPLES, level: float = LEVEL,
) -> dict[str, dict[str, dict[str, float]]]:
    """``metric -> variant -> {n, runs, mean, std, lo, hi}`` over the finished runs."""
    finished = [r for r in results if r.status == "finished"]
    metrics = sorted({m for r in finished for m in r.metrics}, key=_metric_order)
    table: dict[str, dict[str, dict[str, float]]] = {}
    for metric in metrics:
        table[metric] = {}
        for variant in variants:
            runs = [r for r in finished if r.job.variant == variant]
            values = [r.metrics[metric] for r in runs if metric in r.metrics]
            cell: dict[str, float] = {"n": len(values), "runs": len(runs)}
            if values:
                lo, hi = bootstrap_ci(values, _rng_for(variant, metric, seed), resamples, level)
                std = float(np.std(values, ddof=1)) if len(values) > 1 else math.nan
                cell.update(mean=float(np.mean(values)), std=std, lo=lo, hi=hi)
            table[metric][variant] = cell
    return table


# --------------------------------------------------------------------------- writing


def _fmt(value: float, metric: str) -> str:
    if math.isnan(value):
        return "–"
    if metric in ("models", "truth.discovered_at") or metric.startswith("first_create."):
        return f"{value:.0f}" if abs(value) >= 100 else f"{value:.1f}"
    if metric == "wall_s":
        return f"{value:.1f}"
    return f"{value:.3f}"


def _cell(cell: dict[str, float], metric: str) -> str:
    if not cell["n"]:
        return f"– (0/{cell['runs']})" if cell["runs"] else "–"
    std = "" if math.isnan(cell["std"]) else f" ± {_fmt(cell['std'], metric)}"
    return (f"{_fmt(cell['mean'], metric)}{std} [{_fmt(cell['lo'], metric)}, {_fmt(cell['hi'], metric)}]"
            f" ({cell['n']}/{cell['runs']})")


def _markdown(name: str, results: Sequence[RunResult], variants: Sequence[str], table: dict, plots: list[str]) -> str:
    counts: dict[str, int] = {}
    for r in results:
        counts[r.status] = counts.get(r.status, 0) + 1
    seeds = sorted({r.job.seed_index for r in results})
    lines = [
        f"# Ablation `{name}`",
        "",
        f"{len(variants)} variants × {len(seeds)} seeds = {len(results)} runs: "
        + ", ".join(f"{v} {k}" for k, v in sorted(counts.items())) + ".",
        "",
        f"Each cell: mean ± standard deviation over seeds, [{LEVEL:.0%} percentile bootstrap interval of the mean "
        f"({RESAMPLES} resamples)] (runs where the metric exists / finished runs). A model a run never created "
        "has no competence and no creation time in that run. `truth.*` (environments with a ground truth): "
        "`exact` 1 or 0 (the mean is the fraction of exact hierarchies), `recall` of the true edges, `distractors` "
        "used, `discovered_at` the first iteration after which the hierarchy was exact, in the runs that got "
        "there. `competence.M`: final recent competence of the model of outcome M; `first_create.M`: iteration "
        "of its first creation; `eval_*`: last evaluation; `wall_s`: run time (s, noisy: runs share the machine).",
        "",
        "| metric | " + " | ".join(variants) + " |",
        "|---|" + "---|" * len(variants),
    ]
    for metric, cells in table.items():
        lines.append(f"| `{metric}` | " + " | ".join(_cell(cells[v], metric) for v in variants) + " |")
    if not table:
        lines.append("| (no finished run yet) |" + " |" * len(variants))
    lines += ["", "## Runs", "", "| variant | seed index | seed | status | iterations | models | wall (s) | error |",
              "|---|---|---|---|---|---|---|---|"]
    for r in sorted(results, key=lambda r: (variants.index(r.job.variant), r.job.seed_index)):
        models = f"{r.metrics['models']:.0f}" if "models" in r.metrics else ""
        wall = f"{r.metrics['wall_s']:.1f}" if "wall_s" in r.metrics else ""
        error = (r.error or "").replace("|", "\\|").replace("\n", " ")
        lines.append(f"| {r.job.variant} | {r.job.seed_index} | {r.job.seed} | {r.status} | {r.iterations or ''} "
                     f"| {models} | {wall} | {error} |")
    if plots:
        lines += ["", "## Curves", ""]
        lines += [f"![{Path(p).stem}]({p})" for p in plots]
    return "\n".join(lines) + "\n"


def _csv(rows: list[dict[str, Any]]) -> str:
    out = io.StringIO()
    writer = csv.DictWriter(out, fieldnames=["variant", "seed_index", "seed", "metric", "value"], lineterminator="\n")
    writer.writeheader()
    writer.writerows(rows)
    return out.getvalue()


def _band(results: Sequence[RunResult], curve: str) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """Mean and std over runs of ``curve`` on the first run's iterations (0 where a run lacks it)."""
    grids = [r.curves["models"][0] for r in results if "models" in r.curves]
    if curve == "eval_mean":
        grids = [r.curves[curve][0] for r in results if curve in r.curves]
    if not grids:
        return None
    grid = max(grids, key=len)
    stack = []
    for r in results:
        if curve in r.curves:
            its, values = r.curves[curve]
            stack.append(np.interp(grid, its, values, left=values[0] if curve == "eval_mean" else 0.0))
        elif "models" in r.curves:
            stack.append(np.zeros_like(grid))
    data = np.array(stack)
    return grid, data.mean(axis=0), data.std(axis=0)


def _png(fig: Any) -> bytes:
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=110, bbox_inches="tight")
    return buffer.getvalue()


def _plots(results: Sequence[RunResult], variants: Sequence[str], name: str, folder: Path) -> list[str]:
    """competence.png (one panel per model), models.png, evaluation.png (if any run evaluated)."""
    finished = [r for r in results if r.status == "finished" and r.curves]
    if not finished:
        return []
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    colours = {v: plt.get_cmap("tab10")(i % 10) for i, v in enumerate(variants)}
    by_variant = {v: [r for r in finished if r.job.variant == v] for v in variants}
    written = []

    def draw(ax: Any, curve: str, clip: tuple[float, float]) -> None:
        for variant, runs in by_variant.items():
            band = _band(runs, curve) if runs else None
            if band is None:
                continue
            grid, mean, std = band
            lo, hi = np.clip(mean - std, *clip), np.clip(mean + std, *clip)
            ax.plot(grid, mean, color=colours[variant], label=f"{variant} (n={len(runs)})", lw=1.4)
            ax.fill_between(grid, lo, hi, color=colours[variant], alpha=0.18, lw=0)
        ax.grid(alpha=0.3)

    models = sorted({c.split(".", 1)[1] for r in finished for c in r.curves if c.startswith("competence.")})
    if models:
        cols = min(3, len(models))
        rows = math.ceil(len(models) / cols)
        fig, axes = plt.subplots(rows, cols, figsize=(4.2 * cols, 3.0 * rows), squeeze=False, layout="constrained")
        for number, (ax, model) in enumerate(zip(axes.flat, models)):
            draw(ax, f"competence.{model}", (0.0, 1.0))
            ax.set_title(model, fontsize=10)
            ax.set_ylim(-0.02, 1.02)
            if number + cols >= len(models):  # nothing below it
                ax.set_xlabel("iteration")
            if number % cols == 0:
                ax.set_ylabel("competence")
        for ax in list(axes.flat)[len(models):]:
            ax.axis("off")
        axes.flat[0].legend(fontsize=8, loc="upper left")
        fig.suptitle(f"{name}: competence per model (mean ± std over seeds; 0 before the model exists)", fontsize=11)
        write_bytes_atomic(folder / "competence.png", _png(fig))
        plt.close(fig)
        written.append("competence.png")

    for curve, file, ylabel, title in [
        ("models", "models.png", "models in the hierarchy", "number of models"),
        ("eval_mean", "evaluation.png", "mean test competence", "evaluation on held-out goals"),
    ]:
        if not any(curve in r.curves for r in finished):
            continue
        fig, ax = plt.subplots(figsize=(6.0, 3.6), layout="constrained")
        draw(ax, curve, (0.0, 1.0) if curve == "eval_mean" else (0.0, np.inf))
        ax.set_xlabel("iteration")
        ax.set_ylabel(ylabel)
        ax.legend(fontsize=8)
        ax.set_title(f"{name}: {title} (mean ± std over seeds)", fontsize=11)
        write_bytes_atomic(folder / file, _png(fig))
        plt.close(fig)
        written.append(file)
    return written


def write_summary(
    folder: str | Path, name: str, jobs: Sequence[Job], variants: Sequence[str], plots: bool = True
) -> dict[str, Path]:
    """Write ``summary.md``, ``metrics.csv`` (long), ``summary.json`` (pivot) and the PNGs into ``folder``.

    Returns the files written by role. Everything is written atomically.
    """
    folder = Path(folder)
    results = collect(jobs)
    variants = list(variants)
    table = pivot(results, variants)
    written = {"csv": write_text_atomic(folder / "metrics.csv", _csv(long_rows(results)))}
    pngs = _plots(results, variants, name, folder) if plots else []
    written["markdown"] = write_text_atomic(folder / "summary.md", _markdown(name, results, variants, table, pngs))
    runs = [{"variant": r.job.variant, "seed_index": r.job.seed_index, "seed": r.job.seed, "status": r.status,
             "error": r.error, "run_dir": r.job.run_dir} for r in results]
    clean = {m: {v: {k: (None if isinstance(x, float) and math.isnan(x) else x) for k, x in c.items()}
                 for v, c in cells.items()} for m, cells in table.items()}
    written["json"] = write_json_atomic(folder / "summary.json", {"name": name, "pivot": clean, "runs": runs})
    for png in pngs:
        written[png] = folder / png
    return written
