"""Why a run's hierarchy is as it is (``chime explain RUN_DIR``).

Loads the finished run's learner and hands its updater, data and hierarchy
to :func:`chime_core.engine.hierarchy.diagnosis.diagnose`, with the world's
ground truth when it declares one. Nothing in the run folder is written.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from chime_core.engine.hierarchy.diagnosis import Diagnosis, diagnose
from chime_core.interfaces import ground_truth_of
from chime_core.portable_simd import pin_numpy_simd
from chime_core.registry import Registry

__all__ = ["explain_learner", "explain_run"]


def explain_learner(learner: Any) -> Diagnosis:
    """The diagnosis of a learner's hierarchy (a :class:`~chime_core.engine.learner.Learner`)."""
    return diagnose(learner.updater, learner.dataset, learner.hierarchy, learner.events, learner.iteration,
                    ground_truth_of(learner.env))


def explain_run(run_dir: Path, registry: Registry) -> Diagnosis:
    """The diagnosis of finished run ``run_dir``'s final hierarchy."""
    from chime_core.experiment.retest import load_for_retest

    pin_numpy_simd()  # too late here to pin (numpy is loaded): warns if it runs CPU-specific loops
    _, learner = load_for_retest(Path(run_dir), registry, [])  # the folder's checks and its final learner
    return explain_learner(learner)
