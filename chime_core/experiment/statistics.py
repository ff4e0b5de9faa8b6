"""The statistics of an ablation's summary: per metric and variant, the mean over seeds and its interval.

Intervals are percentile bootstrap intervals of the mean over seeds (Efron &
Tibshirani 1993, ch. 13), drawn from a generator seeded per (variant,
metric), so the tables are the same every time they are rebuilt. A metric a
run does not have (a model it never created) is left out of that cell: the
cell says in how many runs the metric exists (``n``) out of the finished
ones (``runs``).
"""

from __future__ import annotations

import math
import zlib
from collections.abc import Sequence

import numpy as np

from chime_core.experiment.run_results import RunResult

__all__ = ["BOOTSTRAP_SEED", "LEVEL", "RESAMPLES", "Pivot", "bootstrap_ci", "metric_order", "pivot"]

RESAMPLES = 2000  # bootstrap resamples per interval
LEVEL = 0.95  # coverage of the intervals
BOOTSTRAP_SEED = 0  # root of every cell's generator

#: ``metric -> variant -> {n, runs, mean, std, lo, hi}``.
Pivot = dict[str, dict[str, dict[str, float]]]

# Where each kind of metric goes in the tables: the hierarchy, then its truth, the models, the tests, time.
_METRIC_PREFIXES = ("models", "truth.", "competence.", "first_create.", "eval_mean", "eval.", "wall_s")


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


def metric_order(name: str) -> tuple[int, str]:
    """Sort key of a metric: by kind (see ``_METRIC_PREFIXES``), then by name."""
    rank = next((i for i, p in enumerate(_METRIC_PREFIXES) if name == p or name.startswith(p)), len(_METRIC_PREFIXES))
    return rank, name


def pivot(
    results: Sequence[RunResult], variants: Sequence[str], seed: int = BOOTSTRAP_SEED,
    resamples: int = RESAMPLES, level: float = LEVEL,
) -> Pivot:
    """``metric -> variant -> {n, runs, mean, std, lo, hi}`` over the finished runs."""
    finished = [r for r in results if r.status == "finished"]
    metrics = sorted({m for r in finished for m in r.metrics}, key=metric_order)
    table: Pivot = {}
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
