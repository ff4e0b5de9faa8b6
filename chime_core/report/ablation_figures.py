"""The curves of an ablation's summary: each variant's mean ± std over seeds, one colour per variant.

``competence.png`` has one panel per model (competence 0 before a run
creates it), ``models.png`` the number of models, ``evaluation.png`` the mean
test competence where any run evaluated. Each variant's runs are put on the
iterations of its run with the most records (interpolated; a run that
lacks a curve counts as 0 there).
"""

from __future__ import annotations

import io
import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from chime_core.experiment.atomic import write_bytes_atomic
from chime_core.experiment.run_folder import AblationSummaryFolder
from chime_core.experiment.run_results import RunResult

__all__ = ["Band", "band", "write_ablation_figures"]

PNG_DPI = 110  # resolution of the summary's figures
BAND_ALPHA = 0.18  # opacity of the ± std band under each variant's mean
MAX_COLUMNS = 3  # panels per row of the competence figure


@dataclass
class Band:
    """Mean and standard deviation over runs of one curve, on a common grid of iterations."""

    grid: np.ndarray
    mean: np.ndarray
    std: np.ndarray


def band(results: Sequence[RunResult], curve: str) -> Band | None:
    """Mean and std over runs of ``curve`` on the longest run's iterations (0 where a run lacks it)."""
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
    return Band(grid, data.mean(axis=0), data.std(axis=0))


def _png(fig: Any) -> bytes:
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=PNG_DPI, bbox_inches="tight")
    return buffer.getvalue()


@dataclass
class _Canvas:
    """What every figure of one summary shares: pyplot, the runs by variant, their colours."""

    plt: Any
    by_variant: dict[str, list[RunResult]]
    colours: dict[str, Any]
    name: str

    def draw(self, ax: Any, curve: str, clip: tuple[float, float]) -> None:
        """Each variant's mean of ``curve`` with its ± std band, clipped to ``clip``."""
        for variant, runs in self.by_variant.items():
            b = band(runs, curve) if runs else None
            if b is None:
                continue
            lo, hi = np.clip(b.mean - b.std, *clip), np.clip(b.mean + b.std, *clip)
            ax.plot(b.grid, b.mean, color=self.colours[variant], label=f"{variant} (n={len(runs)})", lw=1.4)
            ax.fill_between(b.grid, lo, hi, color=self.colours[variant], alpha=BAND_ALPHA, lw=0)
        ax.grid(alpha=0.3)

    def save(self, fig: Any, path: Path) -> str:
        write_bytes_atomic(path, _png(fig))
        self.plt.close(fig)
        return path.name


def _competence_figure(canvas: _Canvas, models: list[str], path: Path) -> str:
    """One panel per model, ``MAX_COLUMNS`` to a row."""
    cols = min(MAX_COLUMNS, len(models))
    rows = math.ceil(len(models) / cols)
    fig, axes = canvas.plt.subplots(rows, cols, figsize=(4.2 * cols, 3.0 * rows), squeeze=False, layout="constrained")
    for number, (ax, model) in enumerate(zip(axes.flat, models)):
        canvas.draw(ax, f"competence.{model}", (0.0, 1.0))
        ax.set_title(model, fontsize=10)
        ax.set_ylim(-0.02, 1.02)
        if number + cols >= len(models):  # nothing below it
            ax.set_xlabel("iteration")
        if number % cols == 0:
            ax.set_ylabel("competence")
    for ax in list(axes.flat)[len(models):]:
        ax.axis("off")
    axes.flat[0].legend(fontsize=8, loc="upper left")
    fig.suptitle(f"{canvas.name}: competence per model (mean ± std over seeds; 0 before the model exists)",
                 fontsize=11)
    return canvas.save(fig, path)


def _curve_figure(canvas: _Canvas, curve: str, ylabel: str, title: str, path: Path) -> str:
    fig, ax = canvas.plt.subplots(figsize=(6.0, 3.6), layout="constrained")
    canvas.draw(ax, curve, (0.0, 1.0) if curve == "eval_mean" else (0.0, np.inf))
    ax.set_xlabel("iteration")
    ax.set_ylabel(ylabel)
    ax.legend(fontsize=8)
    ax.set_title(f"{canvas.name}: {title} (mean ± std over seeds)", fontsize=11)
    return canvas.save(fig, path)


def write_ablation_figures(
    results: Sequence[RunResult], variants: Sequence[str], name: str, folder: AblationSummaryFolder
) -> list[str]:
    """Write the figures (see the module docstring) into ``folder``; return their file names."""
    finished = [r for r in results if r.status == "finished" and r.curves]
    if not finished:
        return []
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    canvas = _Canvas(
        plt=plt,
        by_variant={v: [r for r in finished if r.job.variant == v] for v in variants},
        colours={v: plt.get_cmap("tab10")(i % 10) for i, v in enumerate(variants)},
        name=name,
    )
    written = []
    models = sorted({c.split(".", 1)[1] for r in finished for c in r.curves if c.startswith("competence.")})
    if models:
        written.append(_competence_figure(canvas, models, folder.competence_png))
    for curve, path, ylabel, title in [
        ("models", folder.models_png, "models in the hierarchy", "number of models"),
        ("eval_mean", folder.evaluation_png, "mean test competence", "evaluation on held-out goals"),
    ]:
        if any(curve in r.curves for r in finished):
            written.append(_curve_figure(canvas, curve, ylabel, title, path))
    return written
