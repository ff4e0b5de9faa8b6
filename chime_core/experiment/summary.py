"""The summary of an ablation: a long table, a pivot with bootstrap intervals, curves per variant.

:func:`write_summary` reads the run folders of an ablation's jobs
(:mod:`chime_core.experiment.run_results`, which lists the metrics of a run),
computes the pivot (:mod:`chime_core.experiment.statistics`), and writes
``metrics.csv``, the figures (:mod:`chime_core.report.ablation_figures`),
``summary.md`` and ``summary.json`` (:mod:`chime_core.experiment.summary_tables`)
into the summary folder (:class:`~chime_core.experiment.run_folder.AblationSummaryFolder`).
It reads only finished run folders, so the summary can be rebuilt at any
time (``chime ablate SPEC --summary-only``). Every file is written atomically.

The names below are re-exported so that ``from chime_core.experiment.summary
import ...`` keeps working.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from chime_core.experiment.ablation import Job
from chime_core.experiment.atomic import write_json_atomic, write_text_atomic
from chime_core.experiment.run_folder import AblationSummaryFolder
from chime_core.experiment.run_results import RunResult, collect, run_metrics
from chime_core.experiment.statistics import bootstrap_ci, pivot
from chime_core.experiment.summary_tables import ablation_markdown, long_rows, metrics_csv, summary_record

__all__ = [
    "RunResult",
    "bootstrap_ci",
    "collect",
    "long_rows",
    "pivot",
    "run_metrics",
    "write_summary",
]


def write_summary(
    folder: str | Path, name: str, jobs: Sequence[Job], variants: Sequence[str], plots: bool = True
) -> dict[str, Path]:
    """Write ``summary.md``, ``metrics.csv`` (long), ``summary.json`` (pivot) and the PNGs into ``folder``.

    Returns the files written by role (``csv``, ``markdown``, ``json``, and
    each figure by its file name).
    """
    layout = AblationSummaryFolder(Path(folder))
    results = collect(jobs)
    variants = list(variants)
    table = pivot(results, variants)
    written = {"csv": write_text_atomic(layout.table, metrics_csv(long_rows(results)))}
    pngs: list[str] = []
    if plots:  # imported here: drawing (matplotlib, the report package) only when asked for
        from chime_core.report.ablation_figures import write_ablation_figures

        pngs = write_ablation_figures(results, variants, name, layout)
    written["markdown"] = write_text_atomic(layout.markdown, ablation_markdown(name, results, variants, table, pngs))
    written["json"] = write_json_atomic(layout.pivot, summary_record(name, results, table))
    for png in pngs:
        written[png] = layout.path / png
    return written
