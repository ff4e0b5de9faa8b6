"""Write a run's report: figures and ``summary.md`` into ``RUN_DIR/report``.

Each part that cannot be made (no matplotlib for one figure, an environment
plugin no longer installed, no saved episodes) becomes a note in the
summary instead of failing the whole report; only an unusable run folder is
an error.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from chime_core.errors import ChimeError
from chime_core.experiment.atomic import write_bytes_atomic, write_text_atomic
from chime_core.experiment.hierarchy_metrics import TRUTH_SUMMARY_KEYS, compare, first_full_discovery, history
from chime_core.experiment.run_folder import ReportFolder
from chime_core.interfaces.benchmark import DrawableEnvironment, GroundTruth, ground_truth_of
from chime_core.interfaces.environment import Environment
from chime_core.registry import Registry
from chime_core.report.figures import competence_figure, model_order
from chime_core.report.finished_run import FinishedRun, load_run
from chime_core.report.graph import SpaceInfo, hierarchy_figure
from chime_core.report.markdown import summary_markdown
from chime_core.report.style import model_colours, png_bytes
from chime_core.report.trajectory import pick_episodes, rebuild_environment, testbench_environment, trajectory_figure

__all__ = ["Report", "build_report"]


@dataclass
class Report:
    """What :func:`build_report` wrote and found."""

    folder: Path
    files: list[Path] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    comparison: dict[str, Any] | None = None
    discovery: int | None = None


def _environment(run: FinishedRun, registry: Registry | None, notes: list[str]) -> Environment | None:
    if registry is None:
        notes.append("no plugin registry given: no ground truth and no trajectory")
        return None
    try:
        return rebuild_environment(run, registry)
    except ChimeError as exc:
        notes.append(f"could not rebuild the environment ({exc}): no ground truth and no trajectory")
    except Exception as exc:  # a plugin's own failure must not cost the rest of the report
        notes.append(f"building the environment failed ({type(exc).__name__}: {exc}): "
                     "no ground truth and no trajectory")
    return None


def _notes_for_nodes(run: FinishedRun) -> dict[str, str]:
    """Under each controlled space: when its model was created and its latest competence, saying which one."""
    test = run.evaluations[-1]["models"] if run.evaluations else {}
    notes = {}
    for name, record in run.summary.get("models", {}).items():
        text = f"created {record.get('created_at', '?')}"
        if test.get(name, {}).get("present") and test[name].get("competence") is not None:
            text += f" · test {float(test[name]['competence']):.2f}"
        elif record.get("competence") is not None:
            text += f" · train {float(record['competence']):.2f}"
        notes[name] = text
    return notes


def _trajectory(run: FinishedRun, env: Environment, save: Callable[[Any, Path, str], None], path: Path,
                notes: list[str]) -> None:
    picked = pick_episodes(run)
    if not picked:
        notes.append("no evaluation episodes saved (evaluation/iter_*_<model>.pkl): no trajectory figure")
    elif not isinstance(env, DrawableEnvironment):
        notes.append(f"environment {run.spec['environment'].get('type')!r} cannot draw itself: no trajectory figure")
    else:
        names = ", ".join(path.name for path, _ in picked)
        save(trajectory_figure(run, env, [episode for _, episode in picked]), path,
             f"Test-bench goal{'s' if len(picked) > 1 else ''} through the hierarchy ({names})")


def _explanation(run: FinishedRun, registry: Registry | None, notes: list[str]) -> list[str]:
    """The lines of ``chime explain`` for the run, or none (with a note) when its learner cannot be read."""
    if registry is None:
        return []
    if not run.folder.learner.exists():
        notes.append(f"no diagnosis of the hierarchy: the run kept no {run.folder.learner.name} (keep_learner)")
        return []
    from chime_core.experiment.explain import explain_run
    from chime_core.report.explanation import explanation_lines

    try:
        return explanation_lines(explain_run(run.path, registry), run.name)
    except ChimeError as exc:
        notes.append(f"no diagnosis of the hierarchy: {exc}")
        return []


def build_report(run_dir: str | Path, registry: Registry | None = None, output: str | Path | None = None) -> Report:
    """Read the finished run in ``run_dir``; write PNGs and ``summary.md`` to ``output``
    (default ``run_dir/report``)."""
    run = load_run(run_dir)
    layout = ReportFolder(Path(output)) if output is not None else run.folder.report
    report = Report(layout.path)
    notes = report.notes
    env = _environment(run, registry, notes)
    truth: GroundTruth | None = None
    spaces = SpaceInfo()
    if env is not None:
        spaces = SpaceInfo(tuple(s.name for s in env.primitive_spaces), tuple(s.name for s in env.observable_spaces))
        truth = ground_truth_of(env)
    series_names = {n for r in (run.evaluations or run.metrics) for n in r.get("models", {})}
    order = model_order(run, sorted(series_names))
    colours = model_colours(order)
    hist = None
    if truth is not None:
        report.comparison = compare(run.structures, truth)
        hist = history(run.events, truth)
        report.discovery = first_full_discovery(run.events, truth)
    elif isinstance(run.summary.get("truth"), dict):  # no environment here: what the run recorded at its end
        recorded = run.summary["truth"]
        lacking = sorted(TRUTH_SUMMARY_KEYS - recorded.keys())
        if lacking:
            notes.append(f"{run.folder.summary.name}'s 'truth' lacks {', '.join(lacking)}: no comparison with the "
                         "ground truth")
        else:
            report.comparison, report.discovery = recorded, recorded["discovered_at"]
            notes.append("the comparison with the ground truth is the one the run recorded in "
                         f"{run.folder.summary.name}")
    figures: dict[str, str] = {}

    def save(fig: Any, path: Path, caption: str) -> None:
        report.files.append(write_bytes_atomic(path, png_bytes(fig)))
        figures[caption] = path.name

    fig = competence_figure(run, colours, hist, report.discovery)
    if fig is None:
        notes.append(f"no competence recorded ({run.folder.metrics.name} and {run.folder.evaluation.name} empty or "
                     "absent)")
    else:
        save(fig, layout.competence_png, "Competence per model (cf. the paper's Fig. 4, bottom)")
    save(hierarchy_figure(run.structures, truth, spaces, _notes_for_nodes(run),
                          title=f"Hierarchy discovered by {run.name} after {run.summary['iterations']} iterations"),
         layout.hierarchy_png, "Discovered hierarchy (cf. the paper's Fig. 4, top)")
    if env is not None and registry is not None:  # (an environment is only rebuilt through a registry)
        try:
            _trajectory(run, testbench_environment(run, registry, env), save, layout.trajectory_png, notes)
        except ChimeError as exc:  # a torn episode file costs this figure only
            notes.append(f"no trajectory figure: {exc}")
    explanation = _explanation(run, registry, notes)
    text = summary_markdown(run, order, report.comparison, report.discovery, figures, notes, explanation)
    report.files.append(write_text_atomic(layout.markdown, text))
    return report
