"""Checkpoints of a whole run, so that ``chime resume RUN_DIR`` continues a killed run.

A checkpoint is the whole :class:`~chime_core.engine.learner.Learner` pickled
(its dataset, models, generators, environment) plus what the run folder held
at that moment: the number of lines of every ``*.jsonl`` file and the list of
the other files (hierarchy snapshots, recorded evaluation episodes). Resuming
rewinds the folder to exactly that — each log cut back to its line count
(records written after the checkpoint go, such as the events of the hierarchy
update that opens the next episode at the same iteration), files written
since deleted — and runs the same loop on.

Three things in a learner do not pickle, or must not be pickled, and are
handled without changing what the engine learns:

* the spec's component sections (and the spec itself) are instances of
  pydantic models built at run time from the registry
  (:func:`chime_core.spec.build_spec_model`), which pickle cannot find by
  name. They are written as *persistent ids* and resolved on loading against
  the spec re-validated from ``spec.json``;
* the registry (plugin manager, factories) is written the same way and
  becomes the registry of the resuming process, which loads its own plugins
  (``load_registry()``), as a worker of an ablation does;
* the learner's observers (:class:`~chime_core.engine.observers.RunObserver`:
  the run folder's recorder, the progress bar, a user's) watch one process's
  run and may hold open files or plots: the learner leaves them out of its
  pickled state (``Learner.__getstate__``), and the runner attaches the same
  observers again to every learner it loads back. Any other callable
  ``on_*`` attribute set on a learner is set to ``None`` while pickling
  (:func:`detached_callbacks`) and restored after.

A world's physics engine may not survive a pickle round trip bit for bit
(e.g. in the room of the paper, a restored pymunk space solves simultaneous
contacts in another order, and the trajectories part after a few hundred
steps). A run therefore always
*continues from its own checkpoint* (:func:`checkpoint_and_reload`), so that a
resumed run and an uninterrupted one go on from the same bytes and stay
identical.
"""

from __future__ import annotations

import io
import os
import pickle
import sys
import zlib
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from pydantic import BaseModel

from chime_core.errors import ChimeError
from chime_core.experiment.atomic import write_bytes_atomic
from chime_core.experiment.checked_file import frame, read_checked
from chime_core.experiment.run_folder import CHECKPOINT_FILE, LEARNER_FILE, LOG_SUFFIX, SPEC_FILE, RunFolder
from chime_core.registry import KINDS, Registry

__all__ = [
    "CHECKPOINT_FILE",
    "LEARNER_FILE",
    "Checkpoint",
    "checkpoint_and_reload",
    "detached_callbacks",
    "dumps_learner",
    "load_checkpoint",
    "load_final_learner",
    "loads_learner",
    "rewind_run_folder",
    "save_checkpoint",
    "save_final_learner",
]

#: Version of what a checkpoint and a learner file hold; a file of another version is refused with a message.
#: 6: checked files (a header with the payload's length and SHA-256, :mod:`.checked_file`); 5: the learner is
#: handed its components; 4: the testbench counts cases the world cut short; 3: the executor knows whether it
#: explores; 2: the updater keeps (rows, changes) per settled model.
FORMAT = 6
CHECKPOINT_KIND, LEARNER_KIND = "checkpoint", "learner"
#: What to do with a checkpoint that cannot be trusted.
_RESTART = (f"resume cannot go on from it: delete it and `chime resume` starts the run again from the beginning, "
            f"or run its {SPEC_FILE} again with `chime run`")
_REGISTRY = "registry"


@dataclass
class Checkpoint:
    """What ``checkpoint.pkl`` holds: the pickled learner and the run folder's state at that moment."""

    iteration: int
    wall_s: float  # run time spent before the checkpoint, so that resumed wall times keep counting
    learner: bytes  # :func:`dumps_learner`
    jsonl_lines: dict[str, int] = field(default_factory=dict)  # file name -> complete lines
    files: list[str] = field(default_factory=list)  # every other file of the run folder, relative
    format: int = FORMAT


# --------------------------------------------------------------------------- pickling the learner


def _callback_names(learner: Any) -> list[str]:
    return [name for name, value in vars(learner).items() if name.startswith("on_") and callable(value)]


@contextmanager
def detached_callbacks(learner: Any) -> Iterator[dict[str, Any]]:
    """Set every callable ``on_*`` attribute of ``learner`` to ``None`` for the block; yield them."""
    saved = {name: getattr(learner, name) for name in _callback_names(learner)}
    for name in saved:
        setattr(learner, name, None)
    try:
        yield saved
    finally:
        for name, value in saved.items():
            setattr(learner, name, value)


def _spec_parts(spec: Any) -> dict[int, str]:
    """``id -> path`` of the spec and of its sections (``""`` is the spec itself)."""
    parts = {id(spec): ""}
    for name in (*KINDS, "learner", "evaluation"):
        value = getattr(spec, name, None)
        if isinstance(value, BaseModel):
            parts[id(value)] = name
    return parts


def _is_run_time_model(obj: Any) -> bool:
    """An instance of a pydantic class that pickle cannot find by module and name."""
    cls = type(obj)
    if not isinstance(obj, BaseModel):
        return False
    module = sys.modules.get(cls.__module__)
    return getattr(module, cls.__qualname__, None) is not cls


class _LearnerPickler(pickle.Pickler):
    def __init__(self, buffer: io.BytesIO, spec: Any, registry: Any, opaque: frozenset[int] = frozenset()):
        super().__init__(buffer, protocol=pickle.HIGHEST_PROTOCOL)
        self._opaque = opaque  # objects not to descend into (the diagnosis's ancestors)
        self._parts = _spec_parts(spec)
        self._sections = {type(getattr(spec, kind)): kind for kind in KINDS if hasattr(spec, kind)}
        self._registry = id(registry) if registry is not None else None

    def persistent_id(self, obj: Any) -> Any:
        key = id(obj)
        if key in self._opaque:
            return ("opaque",)
        if key == self._registry:
            return (_REGISTRY,)
        if key in self._parts:
            return ("spec", self._parts[key])
        if _is_run_time_model(obj):  # a copy of a section, kept by a component: rebuilt from its values
            kind = self._sections.get(type(obj))
            if kind is not None:
                return ("section_copy", kind, obj.model_dump(mode="python", by_alias=True))
        return None


class _LearnerUnpickler(pickle.Unpickler):
    def __init__(self, buffer: io.BytesIO, spec: Any, registry: Registry):
        super().__init__(buffer)
        self._spec, self._registry = spec, registry

    def persistent_load(self, pid: Any) -> Any:
        if pid[0] == _REGISTRY:
            return self._registry
        if pid[0] == "spec":
            return self._spec if pid[1] == "" else getattr(self._spec, pid[1])
        if pid[0] == "section_copy":
            return type(getattr(self._spec, pid[1])).model_validate(pid[2])
        raise pickle.UnpicklingError(f"unknown persistent id {pid!r} in a checkpoint")


def _unpicklable_path(obj: Any, path: str, dump: Any, ancestors: frozenset[int] = frozenset()) -> str:
    """The deepest attribute under ``obj`` that ``dump`` cannot pickle, for the error message.

    Ancestors are opaque to the trial pickles, so that a bound method of the
    learner (the executor's ``on_iteration``) is not blamed for the learner.
    """
    ancestors = ancestors | {id(obj)}
    if len(ancestors) > 12:
        return path
    if isinstance(obj, dict):
        items = [(f"{path}[{k!r}]", v) for k, v in obj.items()]
    elif isinstance(obj, list | tuple):
        items = [(f"{path}[{i}]", v) for i, v in enumerate(obj)]
    elif isinstance(getattr(obj, "__dict__", None), dict):
        items = [(f"{path}.{k}", v) for k, v in vars(obj).items()]
    else:
        return path
    for sub_path, value in items:
        try:
            dump(value, ancestors)
        except Exception:  # any failure: look deeper
            return _unpicklable_path(value, sub_path, dump, ancestors)
    return path


def dumps_learner(learner: Any, spec: Any, registry: Registry | None) -> bytes:
    """``learner`` as bytes: without observers, callable ``on_*`` attributes detached, ``spec`` and
    ``registry`` (which its components keep by reference, see
    :class:`~chime_core.experiment.compose.SpecModelFactory`) as persistent ids."""

    def dump(obj: Any, opaque: frozenset[int] = frozenset()) -> bytes:
        buffer = io.BytesIO()
        _LearnerPickler(buffer, spec, registry, opaque).dump(obj)
        return buffer.getvalue()

    with detached_callbacks(learner):
        try:
            return dump(learner)
        except (pickle.PicklingError, TypeError, AttributeError) as exc:
            where = _unpicklable_path(learner, "learner", dump)
            raise ChimeError(f"cannot checkpoint the run: {where} does not pickle ({exc})") from exc


def loads_learner(blob: bytes, spec: Any, registry: Registry) -> Any:
    """The learner of :func:`dumps_learner`, bound to ``spec`` and ``registry``, without observers."""
    return _LearnerUnpickler(io.BytesIO(blob), spec, registry).load()


# --------------------------------------------------------------------------- the run folder


def _jsonl_lines(path: Path) -> int:
    """Complete lines of ``path`` (a torn last line does not count); fsynced first."""
    with open(path, "rb+") as handle:
        os.fsync(handle.fileno())  # the appends skip fsync; the checkpoint must not outlive them
        data = handle.read()
    return data.count(b"\n")


_KEPT = {SPEC_FILE, CHECKPOINT_FILE}  # never rewound: the run's identity and the checkpoint itself


def _other_files(run_dir: Path) -> list[str]:
    """Files of the run folder besides the top-level logs, ``spec.json`` and the checkpoint."""
    return sorted(
        p.relative_to(run_dir).as_posix()
        for p in run_dir.rglob("*")
        if p.is_file() and not (p.parent == run_dir and (p.suffix == LOG_SUFFIX or p.name in _KEPT))
    )


def save_checkpoint(run_dir: Path, learner: Any, wall_s: float, spec: Any, registry: Registry) -> bytes:
    """Write ``checkpoint.pkl`` atomically; return the learner's bytes."""
    run_dir = Path(run_dir)
    blob = dumps_learner(learner, spec, registry)
    checkpoint = Checkpoint(
        iteration=learner.iteration,
        wall_s=wall_s,
        learner=blob,
        jsonl_lines={p.name: _jsonl_lines(p) for p in RunFolder(run_dir).logs()},
        files=_other_files(run_dir),
    )
    data = frame(pickle.dumps(checkpoint, protocol=pickle.HIGHEST_PROTOCOL), CHECKPOINT_KIND, FORMAT)
    path = RunFolder(run_dir).checkpoint
    # Written beside the last checkpoint and read back before it replaces it: a write that went wrong
    # leaves the last good checkpoint, never a damaged one in its place.
    fresh = write_bytes_atomic(path.with_name(path.name + ".new"), data)
    read_checked(fresh, CHECKPOINT_KIND, FORMAT, _RESTART)
    os.replace(fresh, path)
    return blob


def checkpoint_and_reload(run_dir: Path, learner: Any, wall_s: float, spec: Any, registry: Registry) -> Any:
    """Checkpoint ``learner`` and return the learner loaded back from the checkpoint's bytes.

    The run goes on with the loaded copy, exactly as a resumed run would
    (see the module docstring: a pickle round trip is not neutral for every
    environment). Observers must be attached again by the caller.
    """
    blob = save_checkpoint(run_dir, learner, wall_s, spec, registry)
    return loads_learner(blob, spec, registry)


def load_checkpoint(run_dir: Path) -> Checkpoint | None:
    """The checkpoint of ``run_dir``, or ``None`` if it has none."""
    path = RunFolder(run_dir).checkpoint
    if not path.exists():
        return None
    payload = read_checked(path, CHECKPOINT_KIND, FORMAT, _RESTART)
    try:
        checkpoint = pickle.loads(payload)
    except Exception as exc:  # checked bytes that do not unpickle: written by other code
        raise ChimeError(f"{path}: not a readable checkpoint ({type(exc).__name__}: {exc}); {_RESTART}") from None
    if not isinstance(checkpoint, Checkpoint) or checkpoint.format != FORMAT:
        raise ChimeError(f"{path}: not a checkpoint of this version of CHIME; {_RESTART}")
    return checkpoint


def save_final_learner(run_dir: Path, learner: Any, spec: Any, registry: Registry) -> Path:
    """Write the finished run's learner to ``learner.pkl`` atomically (zlib-compressed: a third of the size)."""
    blob = zlib.compress(dumps_learner(learner, spec, registry), 1)
    record = {"format": FORMAT, "iteration": learner.iteration, "learner": blob}
    data = frame(pickle.dumps(record, protocol=pickle.HIGHEST_PROTOCOL), LEARNER_KIND, FORMAT)
    return write_bytes_atomic(RunFolder(run_dir).learner, data)


def load_final_learner(run_dir: Path, spec: Any, registry: Registry) -> Any:
    """The learner :func:`save_final_learner` kept, bound to ``spec`` and ``registry``."""
    path = RunFolder(run_dir).learner
    if not path.exists():
        raise ChimeError(
            f"{run_dir} has no {LEARNER_FILE}: the run is not finished, was run with keep_learner: false, or "
            f"was run by a version of CHIME that did not keep its learner; run its {SPEC_FILE} again with `chime run`"
        )
    remedy = f"run its {SPEC_FILE} again with `chime run`"
    payload = read_checked(path, LEARNER_KIND, FORMAT, remedy)
    try:
        record = pickle.loads(payload)
        blob = zlib.decompress(record["learner"])
    except Exception as exc:  # checked bytes that do not unpickle: written by other code
        raise ChimeError(f"{path}: not a readable learner file ({type(exc).__name__}: {exc}); {remedy}") from None
    return loads_learner(blob, spec, registry)


def rewind_run_folder(run_dir: Path, checkpoint: Checkpoint | None) -> None:
    """Put the run folder back as it was at ``checkpoint`` (``None``: as a fresh run's).

    Every ``*.jsonl`` is cut to the lines it had (a file born later is
    removed), and every other file written since (hierarchy snapshots,
    evaluation episodes, the ``dataset.npz`` of a run killed while finishing,
    an ``error.json``) is deleted.
    """
    run_dir = Path(run_dir)
    kept = checkpoint.jsonl_lines if checkpoint else {}
    for path in RunFolder(run_dir).logs():
        lines = kept.get(path.name, 0)
        if lines == 0:
            path.unlink()
            continue
        data = path.read_bytes()
        cut = 0
        for _ in range(lines):
            cut = data.find(b"\n", cut) + 1
            if cut == 0:
                raise ChimeError(
                    f"{path}: holds fewer records than when the checkpoint was taken ({lines}); "
                    "the run folder was changed or damaged, so the run cannot be resumed exactly"
                )
        with open(path, "rb+") as handle:
            handle.truncate(cut)
    kept_files = set(checkpoint.files) if checkpoint else set()
    for name in _other_files(run_dir):
        if name not in kept_files:
            (run_dir / name).unlink()
    if checkpoint is None:
        RunFolder(run_dir).checkpoint.unlink(missing_ok=True)
