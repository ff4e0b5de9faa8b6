"""The ``chime`` command: parses, calls, prints — the work happens elsewhere.

Every subcommand is one entry of :data:`COMMANDS`: a function that adds its
arguments to its sub-parser and a function ``(args, context) -> exit status``
that does the job. Adding a command is writing those two and one line in the
table.

The command starts at once: this module imports no spec, registry, engine or
report module at its top; each handler imports what its command needs. A
command that builds components (:attr:`Command.builds`) first pins numpy to
its portable floating point (:func:`chime_core.portable_simd.pin_numpy_simd`),
before anything has imported numpy.

Results go to stdout; messages go through the ``chime`` logger to stderr
(warnings by default, ``-q`` errors only, ``-v`` / ``-vv`` more). Two
commands give their results as JSON for programs, in shapes kept stable
(new keys may be added, none removed or changed):

* ``chime plugins --json``: ``{"components": [C, ...], "errors": [{"plugin",
  "distribution", "error"}, ...]}``, where a component ``C`` is ``{"kind",
  "name", "plugin", "distribution", "version", "summary"}`` (distribution and
  version ``null`` for an in-process plugin; with ``--debug`` an error also
  has its ``"traceback"``);
* ``chime validate --json``: ``{"valid": true, "spec": <the resolved spec,
  as --resolved prints it>, "components": [C for each kind], "run_folder"}``,
  or ``{"valid": false, "error": <the message>}`` with exit status 2.

Exit status: 0 on success, 2 for a user error (any :class:`ChimeError`, or
bad command-line usage), 1 for a bug, 130 when interrupted. User errors print
``chime: error: <message>`` without a traceback unless ``--debug`` is given.
"""

from __future__ import annotations

import argparse
import json
import logging
import os
import sys
import traceback
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from chime_core import __version__
from chime_core.errors import ChimeError, SpecError
from chime_core.experiment.run_folder import ERROR_FILE, LEARNER_FILE, RETEST_FOLDER, AblationFolder, RunFolder
from chime_core.log import configure_stderr_logging, logger_for
from chime_core.report.command import HELP as _REPORT_HELP
from chime_core.report.command import configure_report, run_report

if TYPE_CHECKING:
    from chime_core.registry import Component, Registry
    from chime_core.spec import RunSpec

__all__ = ["COMMANDS", "Command", "Context", "add_spec_arguments", "build_parser", "main"]

_log = logger_for(__name__)

USER_ERROR = 2
BUG = 1
INTERRUPTED = 130


def _load_registry() -> Registry:
    from chime_core.registry import load_registry

    return load_registry()


@dataclass
class Context:
    """What a command handler gets besides its arguments: the registry, loaded on first use."""

    registry_factory: Callable[[], Registry] = _load_registry
    debug: bool = False
    _registry: Registry | None = field(default=None, repr=False)

    @property
    def registry(self) -> Registry:
        if self._registry is None:
            self._registry = self.registry_factory()
        return self._registry

    def load_spec(self, args: argparse.Namespace) -> RunSpec:
        """The spec named by :func:`add_spec_arguments`' arguments, validated, overrides applied."""
        from chime_core.spec import load_spec

        return load_spec(args.spec, self.registry, args.overrides)


@dataclass(frozen=True)
class Command:
    help: str
    configure: Callable[[argparse.ArgumentParser], None]
    run: Callable[[argparse.Namespace, Context], int]
    #: The command builds components (a run, a retest, a report's world): numpy's floating point is pinned
    #: before it loads anything, so that it computes what the same command computes on any other CPU.
    builds: bool = False


def add_spec_arguments(parser: argparse.ArgumentParser) -> None:
    """``SPEC`` and repeated ``--set KEY=VALUE``, shared by every command that reads a spec."""
    parser.add_argument("spec", metavar="SPEC", type=Path, help="spec file (.yaml, .yml, .toml or .json)")
    parser.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override a spec value, e.g. --set planner.type=straight_line (repeatable; VALUE is YAML)",
    )


# --------------------------------------------------------------------------- plugins


def _configure_plugins(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--json", action="store_true",
                        help='print {"components": [...], "errors": [...]} as JSON instead of a table')


def _format_table(rows: Sequence[tuple[str, ...]]) -> list[str]:
    widths = [max(len(row[i]) for row in rows) for i in range(len(rows[0]) - 1)]
    return ["  ".join(cell.ljust(w) for cell, w in zip(row, widths)) + "  " + row[-1] for row in rows]


def _component_json(component: Component) -> dict[str, str | None]:
    """A component as ``chime plugins --json`` and ``chime validate --json`` show it (``None``: in-process)."""
    return {"kind": component.kind, "name": component.name, "plugin": component.plugin,
            "distribution": component.distribution, "version": component.version, "summary": component.summary}


def _print_json(value: Any) -> None:
    print(json.dumps(value, indent=2))


def _run_plugins(args: argparse.Namespace, context: Context) -> int:
    from chime_core.registry import KINDS

    registry = context.registry
    components = sorted(registry.components(), key=lambda c: (KINDS.index(c.kind), c.name))
    if args.json:
        _print_json({
            "components": [_component_json(c) for c in components],
            "errors": [{"plugin": e.plugin, "distribution": e.distribution, "error": e.error,
                        **({"traceback": e.detail} if context.debug and e.detail else {})} for e in registry.errors],
        })
        return 0
    if components:
        rows = [("KIND", "NAME", "PLUGIN", "DISTRIBUTION", "VERSION", "SUMMARY")]
        rows += [
            (c.kind, c.name, c.plugin, c.distribution or "(in-process)", c.version or "-", c.summary)
            for c in components
        ]
        print("\n".join(line.rstrip() for line in _format_table(rows)))
    else:
        print("no components installed")
    if registry.errors:
        count = len(registry.errors)
        print(f"\n{count} plugin{'s' if count > 1 else ''} failed to load:")
        for failure in registry.errors:
            print(f"  {failure}")
            if context.debug and failure.detail:
                print("    " + failure.detail.rstrip().replace("\n", "\n    "))
    return 0


# --------------------------------------------------------------------------- validate


def _configure_validate(parser: argparse.ArgumentParser) -> None:
    add_spec_arguments(parser)
    parser.add_argument("--resolved", action="store_true", help="also print the spec with every default, as JSON")
    parser.add_argument("--json", action="store_true",
                        help='print {"valid": true, "spec": ..., "components": [...], "run_folder": ...} as JSON, '
                        'or {"valid": false, "error": ...} (exit status 2)')


def _run_validate(args: argparse.Namespace, context: Context) -> int:
    if args.json:
        return _validate_json(args, context)
    from chime_core.registry import KINDS
    from chime_core.spec import resolved_spec_dict

    spec = context.load_spec(args)
    others = ", ".join(f"{kind} {spec.component_type(kind)}" for kind in KINDS if kind != "environment")
    print(
        f"{args.spec} is valid: {spec.component_type('environment')}, {spec.iterations} iterations, seed {spec.seed}; "
        f"{others}; run folder {spec.run_folder()}"
    )
    if args.resolved:
        print(json.dumps(resolved_spec_dict(spec), indent=2))
    return 0


def _validate_json(args: argparse.Namespace, context: Context) -> int:
    """``chime validate --json``: the resolved spec and the components it uses, or the error (exit 2; the
    message also goes to stderr as for any user error)."""
    from chime_core.registry import KINDS
    from chime_core.spec import resolved_spec_dict

    try:
        spec = context.load_spec(args)
    except (ChimeError, OSError) as exc:
        message = str(exc) if isinstance(exc, ChimeError) else _os_error_message(exc)
        _print_json({"valid": False, "error": message})
        raise
    components = [_component_json(context.registry.get(kind, spec.component_type(kind))) for kind in KINDS]
    _print_json({"valid": True, "spec": resolved_spec_dict(spec), "components": components,
                 "run_folder": str(spec.run_folder())})
    return 0


# --------------------------------------------------------------------------- schema


def _configure_schema(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("-o", "--output", type=Path, metavar="FILE", help="write to FILE instead of stdout")


def _run_schema(args: argparse.Namespace, context: Context) -> int:
    from chime_core.experiment.atomic import write_text_atomic
    from chime_core.spec import spec_json_schema

    text = json.dumps(spec_json_schema(context.registry), indent=2) + "\n"
    if args.output is None:
        sys.stdout.write(text)
    else:
        write_text_atomic(args.output, text)
        print(f"wrote the spec schema to {args.output}")
    return 0


# --------------------------------------------------------------------------- run


def _configure_run(parser: argparse.ArgumentParser) -> None:
    add_spec_arguments(parser)
    parser.add_argument("-o", "--output", type=Path, metavar="DIR", help="run folder (overrides the spec's output)")
    parser.add_argument("--no-progress", action="store_true", help="do not show a progress bar")
    _add_workers_argument(parser)


def _add_workers_argument(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--workers", type=int, metavar="N",
                        help="processes the testbench runs its cases on (same scores for any N): "
                        "--set evaluation.workers=N")


def _with_workers(args: argparse.Namespace) -> list[str]:
    """The overrides, with ``--workers N`` as ``evaluation.workers=N``."""
    if args.workers is None:
        return list(args.overrides)
    if args.workers < 1:
        raise SpecError(f"--workers {args.workers}: the testbench needs at least 1 process")
    return [*args.overrides, f"evaluation.workers={args.workers}"]


def _run_run(args: argparse.Namespace, context: Context) -> int:
    args.overrides = _with_workers(args)
    spec = context.load_spec(args)
    from chime_core.experiment.runner import run_from_spec  # the engine loads only when a run starts

    folder = run_from_spec(spec, context.registry, output_dir=args.output, progress=not args.no_progress)
    summary_file = RunFolder(folder).summary
    if summary_file.exists():
        summary = json.loads(summary_file.read_text())
        _print_hierarchy(summary)
        truth = summary.get("truth")
        if not summary.get("models") or (isinstance(truth, dict) and not truth.get("exact")):
            print(f"why: `chime explain {folder}` names the rule that stopped each missing model")
    print(f"run finished: {folder}")
    return 0


def _print_hierarchy(summary: dict[str, Any]) -> None:
    """The end-of-run summary: the hierarchy from the primitives up, test and practice competences, and the
    verdict against the ground truth when the environment declares one
    (:func:`chime_core.experiment.run_summary.summary_lines`)."""
    from chime_core.experiment.run_summary import summary_lines

    print("\n".join(summary_lines(summary)))


# --------------------------------------------------------------------------- ablate


def _default_workers() -> int:
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not Linux
        return max(1, os.cpu_count() or 1)


def _configure_ablate(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("spec", metavar="SPEC", type=Path, help="ablation file: a base spec, variants and seeds")
    parser.add_argument("-o", "--output", type=Path, metavar="DIR", help="ablation folder (overrides its output)")
    parser.add_argument(
        "--executor", choices=("local", "dask", "serial"), default="local",
        help="local: a process pool (default); dask: Dask distributed; serial: one run after the other, here",
    )
    parser.add_argument("--workers", type=int, default=None, metavar="N",
                        help="runs at once (default: the CPUs this process may use)")
    parser.add_argument("--scheduler", metavar="ADDRESS",
                        help="with --executor dask: a running scheduler, e.g. tcp://10.0.0.5:8786 "
                        "(default: a local cluster of --workers processes)")
    parser.add_argument("--summary-only", action="store_true",
                        help="rebuild the summary from finished runs; run nothing")
    parser.add_argument("--no-progress", action="store_true", help="do not show the progress line")


def _run_ablate(args: argparse.Namespace, context: Context) -> int:
    from chime_core.experiment.ablation import load_ablation
    from chime_core.experiment.folder_lock import hold_folder

    ablation, base, source = load_ablation(args.spec)
    folder = args.output if args.output is not None else ablation.folder()
    with hold_folder(Path(folder), "chime ablate"):
        return _ablate_in(args, context, ablation, base, source, folder)


def _check_ablation_folder(layout: AblationFolder, asked: dict[str, Any], source: str) -> None:
    """Refuse a folder that holds something else: a run, or another ablation (whose record and summary
    this one would replace)."""
    if RunFolder(layout.path).spec.exists():
        raise ChimeError(f"{layout.path} is a run folder (it has {RunFolder(layout.path).spec.name}); "
                         "pass another -o DIR for the ablation")
    if not layout.record.exists():
        return
    try:
        recorded = json.loads(layout.record.read_text(encoding="utf-8"))
        same = recorded["ablation"] == asked and recorded["base"] == source
    except (OSError, ValueError, KeyError, TypeError):
        raise ChimeError(f"{layout.record} cannot be read; remove it or pass another -o DIR") from None
    if not same:
        raise ChimeError(f"{layout.path} holds another ablation ({recorded['ablation'].get('name')!r}, recorded "
                         f"in {layout.record.name}); pass another -o DIR, or remove that folder to start again")


def _ablate_in(args: argparse.Namespace, context: Context, ablation: Any, base: dict[str, Any], source: str,
               folder: Path) -> int:
    """Run and summarise ``ablation`` in ``folder``, which this process holds (one writer per folder)."""
    from chime_core.experiment.ablation import check_run_folders, expand
    from chime_core.experiment.summary import write_summary

    layout = AblationFolder(folder)
    _check_ablation_folder(layout, ablation.model_dump(mode="json"), source)
    jobs = expand(ablation, base, context.registry, folder)  # every variant validated before any run
    mismatched = check_run_folders(jobs, strict=not args.summary_only)
    if mismatched:
        _log.warning(f"{len(mismatched)} run folder(s) hold a spec other than the ablation's now "
                     f"(first: {mismatched[0]}); summarising them anyway")
    variants = list(ablation.variants)
    if args.scheduler and args.executor != "dask":
        raise ChimeError("--scheduler needs --executor dask")
    if not args.summary_only:
        from chime_core.experiment.atomic import write_json_atomic
        from chime_core.experiment.pool import run_jobs

        write_json_atomic(layout.record, {
            "ablation": ablation.model_dump(mode="json"), "base": source,
            "runs": [{k: v for k, v in job.as_dict().items() if k != "spec"} for job in jobs],
        })
        workers = args.workers if args.workers is not None else _default_workers()
        print(f"{ablation.name}: {len(variants)} variants x {len(jobs) // len(variants)} seeds = {len(jobs)} runs, "
              f"{args.executor} executor, {workers} worker{'s' if workers > 1 else ''}; folder {folder}")
        run_jobs(jobs, args.executor, workers, args.scheduler, progress=not args.no_progress,
                 registry=context.registry if args.executor == "serial" else None)
    written = write_summary(layout.summary.path, ablation.name, jobs, variants)
    statuses = json.loads(written["json"].read_text())["runs"]
    failed = [r for r in statuses if r["status"] == "failed"]
    finished = sum(r["status"] == "finished" for r in statuses)
    print(f"{finished} of {len(jobs)} runs finished, {len(failed)} failed; summary: {written['markdown']}")
    for run in failed:
        _log.error(f"failed: {run['variant']} seed index {run['seed_index']}: {run['error']}")
    if failed:
        _log.error(f"{len(failed)} run{'s' if len(failed) > 1 else ''} failed ({ERROR_FILE} in each run folder); "
                   "run the same command again to retry them")
        return BUG
    return 0


# --------------------------------------------------------------------------- resume


def _configure_resume(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("run_dir", metavar="RUN_DIR", type=Path, help="folder of an interrupted run")
    parser.add_argument("--no-progress", action="store_true", help="do not show a progress bar")


def _run_resume(args: argparse.Namespace, context: Context) -> int:
    from chime_core.experiment.runner import resume_run

    folder, start = resume_run(args.run_dir, context.registry, progress=not args.no_progress)
    _print_hierarchy(json.loads(RunFolder(folder).summary.read_text()))
    how = f"resumed from iteration {start}" if start else "no checkpoint yet: ran again from the start"
    print(f"run finished ({how}): {folder}")
    return 0


# --------------------------------------------------------------------------- retest


def _configure_retest(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("run_dirs", metavar="RUN_DIR", type=Path, nargs="+",
                        help=f"folder of a finished run (with {LEARNER_FILE}); several, e.g. the runs of an ablation")
    parser.add_argument(
        "--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
        help="change the testbench, e.g. --set learner.execution.testing.step_budget=20 (repeatable; only "
        "evaluation.* and learner.execution.testing.* keys)",
    )
    parser.add_argument("--name", default="retest", help=f"the record goes to RUN_DIR/{RETEST_FOLDER}/NAME.json "
                        "(default: retest)")
    parser.add_argument("--force", action="store_true", help="replace a record of the same name")
    _add_workers_argument(parser)


def _run_retest(args: argparse.Namespace, context: Context) -> int:
    from chime_core.experiment.retest import retest_run

    args.overrides = _with_workers(args)
    for run_dir in args.run_dirs:
        path, result = retest_run(run_dir, context.registry, args.overrides, args.name, force=args.force)
        record = result["evaluation"]
        print(f"{run_dir} at iteration {record['iteration']}, "
              f"{' '.join(args.overrides) if args.overrides else 'its own testbench'}:")
        for outcome, score in record["models"].items():
            if not score["present"]:
                print(f"  {outcome:<16s} no model")
                continue
            print(f"  {outcome:<16s} competence {score['competence']:.2f}  reached {score['reached']}/{score['goals']}"
                  + (f"  interrupted {score['interrupted']}" if score["interrupted"] else ""))
        print(f"  {'mean':<16s} {record['mean']:.2f}")
        print(f"wrote {path}")
    return 0


def _configure_explain(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("run_dir", metavar="RUN_DIR", type=Path, help=f"folder of a finished run (with {LEARNER_FILE})")
    parser.add_argument("--json", action="store_true", help="print the diagnosis as JSON")


def _run_explain(args: argparse.Namespace, context: Context) -> int:
    from chime_core.experiment.explain import explain_run
    from chime_core.report.explanation import explanation_lines

    diagnosis = explain_run(args.run_dir, context.registry)
    if args.json:
        _print_json(diagnosis.as_dict())
    else:
        print("\n".join(explanation_lines(diagnosis, str(args.run_dir))))
    return 0


# --------------------------------------------------------------------------- table and entry point

COMMANDS: dict[str, Command] = {
    "plugins": Command("list installed components and plugins that failed to load", _configure_plugins, _run_plugins),
    "validate": Command("check a spec file without running it", _configure_validate, _run_validate),
    "schema": Command("print the JSON Schema of specs for the installed plugins", _configure_schema, _run_schema),
    "run": Command("run a spec", _configure_run, _run_run, builds=True),
    "report": Command(_REPORT_HELP, configure_report, run_report, builds=True),
    "resume": Command("continue an interrupted run from its last checkpoint", _configure_resume, _run_resume,
                      builds=True),
    "retest": Command("score a finished run's learner again on a changed testbench", _configure_retest, _run_retest,
                      builds=True),
    "explain": Command("say why a finished run's hierarchy misses what it misses (rule by rule, with the evidence)",
                       _configure_explain, _run_explain, builds=True),
    "ablate": Command("run variants x seeds of a spec and summarise them", _configure_ablate, _run_ablate,
                      builds=True),
}


def _add_global_options(parser: argparse.ArgumentParser, default: Any) -> None:
    """``--debug``, ``-q`` and ``-v``: on the top-level parser with their defaults, and on every sub-parser
    with ``default`` SUPPRESSed, so that they are accepted after the command name too without resetting
    the value given before it."""
    parser.add_argument("--debug", action="store_true", default=default, help="show tracebacks")
    parser.add_argument("-q", "--quiet", action="store_true", default=default, help="show errors only")
    parser.add_argument("-v", "--verbose", action="count", default=default,
                        help="show what is done (-v), and details (-vv)")


def build_parser() -> argparse.ArgumentParser:
    common = argparse.ArgumentParser(add_help=False)
    _add_global_options(common, argparse.SUPPRESS)
    parser = argparse.ArgumentParser(
        prog="chime",
        description="Continual Hierarchical Intrinsically Motivated Exploration.",
        epilog="Environment: CHIME_DISABLE_PLUGIN_AUTOLOAD=1 skips installed plugins; "
        "CHIME_BLOCK_PLUGINS=a,b skips plugins by entry-point name.",
    )
    _add_global_options(parser, None)
    parser.set_defaults(debug=False, quiet=False, verbose=0)
    parser.add_argument("--version", action="version", version=f"chime {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for name, command in COMMANDS.items():
        command.configure(sub.add_parser(name, help=command.help, description=command.help, parents=[common]))
    return parser


def _log_level(args: argparse.Namespace) -> int:
    """WARNING by default; ``-q`` ERROR; ``-v`` INFO; ``-vv`` DEBUG."""
    if args.quiet:
        return logging.ERROR
    return {0: logging.WARNING, 1: logging.INFO}.get(args.verbose or 0, logging.DEBUG)


def _silence_stdout() -> None:
    """Point stdout at /dev/null so the interpreter's final flush does not fail again."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError, AttributeError):  # not a real file (tests capture it)
        pass


def main(argv: Sequence[str] | None = None, *, registry_factory: Callable[[], Registry] | None = None) -> int:
    """Run the ``chime`` command line; returns the exit status.

    ``registry_factory`` builds the plugin registry (default: the installed
    plugins; tests pass one with in-process plugins).
    """
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # --help, --version, usage errors (argparse uses status 2)
        return exc.code if isinstance(exc.code, int) else USER_ERROR
    configure_stderr_logging(_log_level(args))
    command = COMMANDS[args.command]
    if command.builds:
        from chime_core.portable_simd import pin_numpy_simd

        pin_numpy_simd()  # before the command imports numpy, the engine or a plugin's implementation
    context = Context(registry_factory=registry_factory or _load_registry, debug=args.debug)
    try:
        return command.run(args, context)
    except ChimeError as exc:
        if args.debug:
            traceback.print_exc()
        print(f"chime: error: {exc}", file=sys.stderr)
        return USER_ERROR
    except BrokenPipeError:  # `chime plugins | head`: the reader left, nothing to report
        _silence_stdout()
        return BUG
    except KeyboardInterrupt:
        print("chime: interrupted", file=sys.stderr)
        return INTERRUPTED
    except OSError as exc:  # a path the user gave: missing, not a folder, not writable, a full disk
        if args.debug:
            traceback.print_exc()
        print(f"chime: error: {_os_error_message(exc)}", file=sys.stderr)
        return USER_ERROR
    except Exception as exc:
        from chime_core.experiment.blame import ComponentFailure  # here: it loads the registry

        if args.debug:
            traceback.print_exc()
        hint = "" if args.debug else " (run with --debug for the traceback)"
        if isinstance(exc, ComponentFailure):  # a plugin's code raised: named, with its distribution
            print(f"chime: error: {exc}{hint}", file=sys.stderr)
        else:  # a bug: say so, and how to see where
            print(f"chime: internal error: {type(exc).__name__}: {exc}{hint}", file=sys.stderr)
        return BUG


def _os_error_message(exc: OSError) -> str:
    where = f"{exc.filename}: " if exc.filename else ""
    return f"{where}{exc.strerror or exc}"


if __name__ == "__main__":
    sys.exit(main())
