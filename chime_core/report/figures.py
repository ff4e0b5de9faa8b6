"""Competence of each model over the iterations, like the paper's Fig. 4 (bottom).

A line per model from the moment it exists (the paper: "when no competence
is present, the model has just not been added yet"); the mean over the
models dashed; creations as triangles on the axis, structure changes as
ticks, removals as vertical lines. The test-bench evaluation
(``evaluation.jsonl``) is used when the run has one, because it measures
every model on the same fixed goals; otherwise each model's running mean of
the competence of its own last goals (``metrics.jsonl``), which depends on
which goals it happened to pick. When the environment knows its ground
truth, a lower panel shows recall and precision of the hierarchy over time.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from chime_core.report.finished_run import FinishedRun
from chime_core.report.style import Colour, new_figure

__all__ = ["CompetenceSeries", "competence_figure", "competence_series", "model_label", "model_order"]


@dataclass
class CompetenceSeries:
    """Competence of every model at each recorded iteration (NaN while a model is absent)."""

    source: str  # "evaluation" (test bench) or "training" (running mean of own goals)
    iterations: np.ndarray
    models: dict[str, np.ndarray]
    mean: np.ndarray


def competence_series(run: FinishedRun) -> CompetenceSeries | None:
    """From ``evaluation.jsonl`` if present, else from ``metrics.jsonl``; ``None`` if neither has data."""
    if run.evaluations:
        records, source = run.evaluations, "evaluation"
    elif run.metrics:
        records, source = run.metrics, "training"
    else:
        return None
    names = sorted({name for r in records for name in r.get("models", {})})
    iterations = np.array([int(r["iteration"]) for r in records])
    models = {name: np.full(len(records), np.nan) for name in names}
    mean = np.full(len(records), np.nan)
    for i, r in enumerate(records):
        for name, m in r.get("models", {}).items():
            if m.get("present", True) and m.get("competence") is not None:
                models[name][i] = float(m["competence"])
        if r.get("mean") is not None:
            mean[i] = float(r["mean"])
        else:
            values = [models[n][i] for n in names if not np.isnan(models[n][i])]
            mean[i] = float(np.mean(values)) if values else np.nan
    return CompetenceSeries(source, iterations, models, mean)


def model_order(run: FinishedRun, extra: Sequence[str] = ()) -> list[str]:
    """Every model of the run (final, removed, in the series), shallow first: the legend's order."""
    names = set(run.structures) | {e["outcome"] for e in run.events} | set(extra)
    return sorted(names, key=lambda n: (run.depth(n) if n in run.structures else 99, n))


def model_label(run: FinishedRun, name: str) -> str:
    s = run.structures.get(name)
    if s is not None:
        return f"{name} ← {s['policy']}"
    return f"{name} (removed)" if any(e["outcome"] == name for e in run.events) else f"{name} (no model)"


def _events_by_kind(run: FinishedRun) -> dict[str, list[tuple[int, str]]]:
    kinds: dict[str, list[tuple[int, str]]] = {"create": [], "remove": [], "change": []}
    for e in run.events:
        if e.get("model") is None or e.get("action") in ("remove_model", "delete"):
            kinds["remove"].append((int(e["iteration"]), e["outcome"]))
        elif e.get("action") == "create":
            kinds["create"].append((int(e["iteration"]), e["outcome"]))
        else:
            kinds["change"].append((int(e["iteration"]), e["outcome"]))
    return kinds


def _draw_curves(
    ax: Any, run: FinishedRun, series: CompetenceSeries, names: list[str], colours: dict[str, Colour]
) -> None:
    x = series.iterations
    marker = dict(marker="o", ms=3.5) if len(x) <= 40 else {}  # few evaluations: show where they were taken
    for name in names:
        if name in series.models:
            ax.plot(x, series.models[name], color=colours[name], lw=1.6, label=model_label(run, name), **marker)
    mean_label = "mean over the test bench" if series.source == "evaluation" else "mean over the models"
    ax.plot(x, series.mean, color="0.25", lw=1.6, ls="--", label=mean_label)
    ax.set_ylim(-0.02, 1.05)
    ax.set_ylabel("competence")
    ax.grid(True, color="0.92", lw=0.6)
    ax.set_axisbelow(True)
    ax.legend(loc="center left", bbox_to_anchor=(1.01, 0.5), fontsize=8, frameon=False,
              title="model (outcome ← policy)", title_fontsize=8, alignment="left")


def _draw_events(ax: Any, run: FinishedRun, names: list[str], colours: dict[str, Colour]) -> None:
    """One lane per model that ever existed: ▲ created, | structure changed (context or policy), ✕ removed."""
    events = _events_by_kind(run)
    had = {name for kind in events.values() for _, name in kind}
    lane = {name: i for i, name in enumerate(reversed([n for n in names if n in had]))}
    for it, name in events["change"]:
        ax.plot(it, lane[name], marker="|", ms=7, mew=1.3, color=colours[name], ls="none")
    for it, name in events["create"]:
        ax.plot(it, lane[name], marker="^", ms=7, color=colours[name], mec="white", mew=0.5, ls="none", zorder=3)
    for it, name in events["remove"]:
        ax.plot(it, lane[name], marker="x", ms=7, mew=1.6, color=colours[name], ls="none", zorder=3)
        ax.axvline(it, color=colours[name], ls=":", lw=1.0)
    for i in lane.values():
        ax.axhline(i, color="0.93", lw=0.6, zorder=0)
    ax.set_yticks(list(lane.values()), list(lane.keys()), fontsize=7)
    ax.tick_params(axis="y", length=0)
    for tick, name in zip(ax.get_yticklabels(), lane):
        tick.set_color(colours[name])
    ax.set_ylim(-0.7, len(lane) - 0.3)
    ax.set_ylabel("events", fontsize=8)
    ax.text(1.01, 0.5, "▲ created\n| changed\n✕ removed", transform=ax.transAxes, fontsize=8, va="center",
            color="0.3", linespacing=1.6)


def _draw_discovery(ax: Any, run: FinishedRun, history: list[dict[str, Any]], discovery: int | None) -> None:
    end = int(run.summary["iterations"])
    history = list({h["iteration"]: h for h in history}.values())  # the state after each update, not within it
    it = [0] + [h["iteration"] for h in history] + [end]
    for key, colour, style, lw, label in (("recall", "#2ca02c", "-", 2.8, "recall (true edges found)"),
                                          ("context_recall", "#1f77b4", "--", 1.4, "recall with contexts"),
                                          ("precision", "#d62728", "-", 1.4, "precision")):
        values = [0.0 if key != "precision" else 1.0] + [h[key] for h in history]
        values.append(values[-1])
        ax.step(it, values, where="post", color=colour, lw=lw, ls=style, label=label)
    if discovery is not None:
        ax.axvline(discovery, color="k", lw=1.0, ls="--")
        late = discovery > 0.7 * end  # label on the left of the line, so it stays inside the axes
        ax.annotate(f"hierarchy found at {discovery}", (discovery, 0.5), xytext=(-4 if late else 4, 0),
                    textcoords="offset points", fontsize=8, va="center", ha="right" if late else "left",
                    backgroundcolor="white")
    ax.set_ylim(-0.05, 1.08)
    ax.set_ylabel("vs truth", fontsize=9)
    ax.grid(True, color="0.92", lw=0.6)
    ax.legend(loc="center left", bbox_to_anchor=(1.01, 0.5), fontsize=8, frameon=False)


def competence_figure(run: FinishedRun, colours: dict[str, Colour], history: list[dict[str, Any]] | None = None,
                      discovery: int | None = None) -> Any | None:
    """The figure, or ``None`` when the run recorded no competence at all."""
    series = competence_series(run)
    if series is None:
        return None
    names = [n for n in model_order(run, list(series.models)) if n in colours]
    lanes = len({e["outcome"] for e in run.events} & set(names))
    heights = [3.4, 0.2 * max(lanes, 1) + 0.3] + ([1.2] if history is not None else [])
    fig = new_figure(9.5, sum(heights) + 0.9)
    axes = fig.subplots(len(heights), 1, sharex=True, height_ratios=heights)
    _draw_curves(axes[0], run, series, names, colours)
    _draw_events(axes[1], run, names, colours)
    if history is not None:
        _draw_discovery(axes[2], run, history, discovery)
    end = max(int(run.summary["iterations"]), int(series.iterations.max()) if len(series.iterations) else 1)
    axes[0].set_xlim(0, end * 1.015)  # room for the last evaluation's marker
    if series.source == "evaluation":
        axes[0].set_title("Test-bench competence per model", fontsize=11, loc="left")
    else:
        axes[0].set_title("Training competence per model (running mean over each model's last goals; "
                          "no test-bench evaluation in this run)", fontsize=9.5, loc="left")
    axes[-1].set_xlabel("iteration")
    return fig
