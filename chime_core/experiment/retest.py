"""Score a finished run's learner again, on a testbench other than its own (``chime retest``).

A test protocol is a choice of the study, not of learning: how many
primitives a test may spend, whether the world resets in the middle of one,
how many goals, from which seed. Since the testbench never touches the run
(it executes on copies), the learner kept in ``learner.pkl`` can be scored
under another protocol afterwards, and gives the numbers the run would have
recorded with that protocol, without learning again.

Only ``evaluation.*`` and ``learner.execution.testing.*`` may change: anything
else would describe another run. The record goes to ``retest/<name>.json`` in
the run folder, written atomically, with the overrides, the resolved
evaluation section and the tests' execution settings beside it.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import TYPE_CHECKING, Any

from chime_core.errors import ChimeError
from chime_core.experiment.ablation import NAME_PATTERN
from chime_core.experiment.atomic import write_json_atomic
from chime_core.experiment.checkpoint import load_final_learner
from chime_core.experiment.compose import build_testbench
from chime_core.experiment.folder_lock import hold_folder
from chime_core.experiment.run_folder import RETEST_FOLDER, SPEC_FILE, RunFolder
from chime_core.experiment.runner import one_blas_thread
from chime_core.portable_simd import pin_numpy_simd
from chime_core.registry import Registry

if TYPE_CHECKING:
    from chime_core.engine.learner import Learner
    from chime_core.spec import RunSpec

__all__ = ["RETEST_FOLDER", "check_testbench_overrides", "load_for_retest", "retest_run"]


#: The sections of a spec that describe the test protocol, not learning.
TESTBENCH_SECTIONS = ("evaluation", "learner.execution.testing")


def check_testbench_overrides(overrides: list[str]) -> None:
    """Refuse any ``--set`` outside :data:`TESTBENCH_SECTIONS`, by name."""
    for item in overrides:
        key = item.partition("=")[0].strip()
        if not any(key == section or key.startswith(f"{section}.") for section in TESTBENCH_SECTIONS):
            raise ChimeError(
                f"retest changes only the testbench: {key!r} is not under 'evaluation.' or "
                f"'learner.execution.testing.' (a change of learning is another run: "
                f"`chime run RUN_DIR/{SPEC_FILE} --set ...`)"
            )


def load_for_retest(run_dir: Path, registry: Registry, overrides: list[str]) -> tuple[RunSpec, Learner]:
    """The spec of finished run ``run_dir`` with testbench ``overrides``, and its final learner.

    Every check a retest needs, with errors that say what is wrong: a tool that
    replays the testbench on a kept learner (``benchmarks/push_budget.py``)
    loads it here too.
    """
    from chime_core.spec import load_spec

    run_dir = Path(run_dir)
    folder = RunFolder(run_dir)
    if not folder.spec.exists():
        raise ChimeError(f"{run_dir} is not a run folder: it has no {folder.spec.name}")
    if not folder.is_finished:
        raise ChimeError(
            f"{run_dir} holds no finished run (no {folder.summary.name}); finish it with `chime resume` first"
        )
    check_testbench_overrides(overrides)
    spec = load_spec(folder.spec, registry, overrides)
    return spec, load_final_learner(run_dir, spec, registry)


def retest_run(run_dir: Path, registry: Registry, overrides: list[str], name: str,
               force: bool = False) -> tuple[Path, dict[str, Any]]:
    """Score ``run_dir``'s final learner on the testbench of its spec with ``overrides``; write and return it.

    A record of the same ``name`` is never replaced unless ``force``: it may be the only copy of a result.
    """
    pin_numpy_simd()  # too late here to pin (numpy is loaded): warns if it runs CPU-specific loops
    run_dir = Path(run_dir)
    if not re.match(NAME_PATTERN, name):
        raise ChimeError(f"retest name {name!r}: use letters, digits, '_', '.' and '-' (it names a file)")
    with hold_folder(run_dir, "chime retest"):
        existing = RunFolder(run_dir).retest(name)
        if existing.exists() and not force:
            raise ChimeError(f"{existing} exists: choose another --name, or pass --force to replace it")
        return _retest(run_dir, registry, overrides, name)


def _retest(run_dir: Path, registry: Registry, overrides: list[str], name: str) -> tuple[Path, dict[str, Any]]:
    from chime_core.spec import resolved_spec_dict

    spec, learner = load_for_retest(run_dir, registry, overrides)
    with one_blas_thread():  # as the run itself scored, so a retest with no override repeats its last record
        record, _ = learner.score(build_testbench(spec, registry, learner.layout, learner.competence))
    resolved = resolved_spec_dict(spec)
    result = {
        "name": name,
        "run": run_dir.name,
        "overrides": list(overrides),
        "evaluation_spec": resolved["evaluation"],
        "testing_execution": resolved["learner"]["execution"]["testing"],
        "evaluation": record,
    }
    path = write_json_atomic(RunFolder(run_dir).retest(name), result)
    return path, result
