"""Write the reproduction page (docs/reproduction.md) from finished run folders.

    python tools/reproduction_page.py RUN_DIR [RUN_DIR ...] [--scores NAME]
        [--spec SPEC [--set KEY=VALUE ...]] [--runs-commit COMMIT] [--shown-as DIR] [-o docs/reproduction.md]

For every run folder (one seed each) the page gives the final hierarchy against
the environment's ground truth (each true edge found or not, wrong models,
distractors used), the first iteration at which the hierarchy was exact, and the
final testbench competence of every tested model; then a summary over the
seeds. The scores are the retest ``NAME`` (``chime retest RUN --name NAME``, the
way runs made without their testbench are scored) or, without ``--scores``,
each run's own last evaluation.

With ``--spec`` (and the ``--set`` overrides the runs were made with), every
run's resolved ``spec.json`` is compared with that spec resolved now with the
installed plugins and the run's seed, and the page says whether they agree:
the runs are what the stated command makes.

The page is stamped with what made it: the commit of this repository the page
was generated at, the commit of the code that made the runs (``--runs-commit``:
a run folder does not record it), and the versions each run recorded in
``summary.json`` (``platform``). What the run folders do not record is listed
as such on the page, never guessed.
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import chime_core  # the public API, to read run folders (this page runs nothing, so it pins nothing)

REPO = Path(__file__).resolve().parent.parent
PAGE = REPO / "docs" / "reproduction.md"
GOOD = 0.8  # the paper's "good competence" on a model, the level every tested model is read against
#: What a run's numbers depend on beyond the spec, in the order the page lists them; a run records some in
#: ``summary.json``'s ``platform``, and the page names the others as not recorded.
VERSION_KEYS = ("python", "numpy", "scipy", "pymunk", "chime", "machine", "numpy_simd", "blas")
CODE_KEYS = ("commit", "git_commit")  # where a run would record the commit of the code that made it
IGNORED_SPEC_KEYS = ("output",)  # where a run was written says nothing about what it learned
PROVENANCE = "## Provenance"  # the section that may name commits (tests/test_docs.py lets it)


@dataclass(frozen=True)
class ModelLine:
    """One model of a final hierarchy and its verdict against the ground truth."""

    label: str
    verdict: str


@dataclass(frozen=True)
class TrueEdgeResult:
    """One true edge of the ground truth and what the run's final hierarchy holds for it."""

    outcome: str
    expected: tuple[str, ...]
    model: str | None  # the label of the final model of that outcome, if any
    found: bool


@dataclass
class SeedResult:
    """What the page reports of one run folder."""

    folder: Path
    name: str
    seed: int
    iterations: int
    wall_s: float | None
    exact: bool | None  # None: the environment declares no ground truth
    discovered_at: int | None
    edges: list[TrueEdgeResult]
    wrong: list[str]
    distractors: list[str]
    models: list[ModelLine]
    scores: dict[str, float] | None  # final testbench competence per tested model; None: not measured
    platform: dict[str, str]
    spec: dict[str, Any] = field(repr=False, default_factory=dict)


def _arrow(label: str) -> str:
    return label.replace(" <- ", " ← ")


def model_label(structure: Mapping[str, Any]) -> str:
    """``object1 ← robot[0,1] | object1_offset`` from a ``summary.json`` model structure."""
    dims = structure.get("policy_dims")
    policy = structure["policy"] + (f"[{','.join(str(d) for d in dims)}]" if dims is not None else "")
    if structure.get("absolute"):
        policy += " (absolute)"
    contexts = ", ".join(structure.get("contexts") or ())
    return f"{structure['outcome']} ← {policy}" + (f" | {contexts}" if contexts else "")


def _spaces_of(structure: Mapping[str, Any]) -> set[str]:
    return {structure["outcome"], structure["policy"], *(c.split("[")[0] for c in structure.get("contexts") or ())}


def _verdict(structure: Mapping[str, Any], truth: Mapping[str, Any]) -> str:
    outcome = structure["outcome"]
    edges = {e["outcome"]: e for e in truth.get("edges", ())}
    wrong = {tuple(w) for w in truth.get("wrong", ())}
    used = sorted(_spaces_of(structure) & set(truth.get("distractors", ())))
    if outcome in edges:
        edge = edges[outcome]
        verdict = "true edge" if edge["found"] else f"wrong policy (true: {' or '.join(edge['expected_policies'])})"
        if edge["found"] and edge.get("missing_contexts"):
            verdict += f", without the context {', '.join(edge['missing_contexts'])}"
    elif outcome in truth.get("extra", ()):
        verdict = "legitimate extra"
    elif (structure["policy"], outcome) in wrong:
        verdict = "wrong"
    else:
        verdict = "not judged"
    return verdict + (f"; uses the distractor {', '.join(used)}" if used else "")


def _scores(run: Any, name: str | None) -> dict[str, float] | None:
    """The final competence per tested model: retest ``name``, or the run's last evaluation (None: neither)."""
    if name is not None:
        record = run.retests.get(name)
        if record is None:
            return None
        evaluation = record.get("evaluation") or {}
    else:
        evaluation = run.summary.get("evaluation") or {}
    models = evaluation.get("models") or {}
    return {m: float(r["competence"]) for m, r in models.items()} if models else None


def read_run(folder: Path, scores: str | None) -> SeedResult:
    """One finished run folder, read through the public :func:`chime_core.load_run`."""
    run = chime_core.load_run(folder)
    summary = run.summary
    truth = summary.get("truth")
    structures = [record["structure"] for _, record in sorted(summary.get("models", {}).items())]
    labels = {s["outcome"]: model_label(s) for s in structures}
    edges = [TrueEdgeResult(e["outcome"], tuple(e["expected_policies"]), labels.get(e["outcome"]), bool(e["found"]))
             for e in (truth or {}).get("edges", ())]
    return SeedResult(
        folder=folder,
        name=run.name,
        seed=int(summary.get("seed", run.spec.get("seed", 0))),
        iterations=int(summary["iterations"]),
        wall_s=summary.get("wall_s"),
        exact=None if truth is None else bool(truth.get("exact")),
        discovered_at=None if truth is None else truth.get("discovered_at"),
        edges=edges,
        wrong=[f"{o} ← {p}" for p, o in (truth or {}).get("wrong", ())],
        distractors=list((truth or {}).get("distractors", ())),
        models=[ModelLine(model_label(s), _verdict(s, truth) if truth else "no ground truth") for s in structures],
        scores=_scores(run, scores),
        platform={str(k): str(v) for k, v in (summary.get("platform") or {}).items()},
        spec=run.spec,
    )


# --------------------------------------------------------------------------- checks of what made the runs


#: Retired keys of the earlier settings layout, and the one value each may have had for the run to mean what
#: the present code does (record 0001): goals were absolute values, learning always fell back from a chained
#: search to the inverse look-up and tests never did.
RETIRED = {"learner.goals": "absolute", "learner.execution.chain_fallback": True,
           "evaluation.execution.chain_fallback": False}
RETIRED_WITH = ("learner.goal_change",)  # meaningless once its retired key has its one value
_SHARED = {"step_budget": "step_budget", "tolerance": "tolerance", "context_planning": "contexts.planning",
           "context_tolerance": "contexts.tolerance", "context_budget": "contexts.budget",
           **{f"shooting_{k}": f"shooting.{k}" for k in ("samples", "horizon", "refinements", "elites")},
           **{f"chain_{k}": f"chain.{k}" for k in ("samples", "horizon", "refinements", "step_cost", "spread")}}
_STATISTICS = ("screen_threshold", "screen_samples", "evaluation_samples", "min_events", "min_samples",
               "chance_scale")


def _set(data: dict[str, Any], dotted: str, value: Any) -> None:
    node = data
    *parents, last = dotted.split(".")
    for part in parents:
        node = node.setdefault(part, {})
    node[last] = value


def present_layout(spec: Mapping[str, Any]) -> tuple[dict[str, Any], list[str]]:
    """``spec`` in the present settings layout, and what could not be carried over.

    A run folder written before the settings were grouped (record 0001) holds
    ``learner.execution.chain_samples`` and the like, and the tests' execution as
    changes of the learner's (``evaluation.execution``, ``evaluation.step_budget``).
    Each goes to its present place, as the earlier code read it; a spec already in
    the present layout comes back unchanged.
    """
    import copy

    data = copy.deepcopy(dict(spec))
    learner, evaluation = data.get("learner", {}), data.get("evaluation", {})
    old_exec = learner.get("execution", {})
    if not any(k in old_exec for k in (*_SHARED, "context_noise", "chain_learning", "chain_fallback")):
        return data, []
    flat = _flatten(spec)
    problems = [f"{key}: {flat[key]!r}, which the present code cannot express (it means {want!r})"
                for key, want in RETIRED.items() if key in flat and flat[key] != want]
    hierarchy = learner.get("hierarchy", {})
    for key in _STATISTICS:
        if key in hierarchy:
            hierarchy.setdefault("statistics", {})[key] = hierarchy.pop(key)
    tests = dict(old_exec)
    tests.update(evaluation.pop("execution", None) or {})
    if "step_budget" in evaluation:
        tests["step_budget"] = evaluation.pop("step_budget")
    execution: dict[str, Any] = {}
    for old, new in _SHARED.items():
        if old in old_exec:
            _set(execution, f"learning.{new}", old_exec[old])
        if old in tests:
            _set(execution, f"testing.{new}", tests[old])
    if "context_noise" in old_exec:
        _set(execution, "learning.contexts.noise", old_exec["context_noise"])
    if "free_context_tolerance" in tests:
        _set(execution, "testing.contexts.free_tolerance", tests["free_context_tolerance"])
    if "chain_learning" in old_exec:
        _set(execution, "learning.chain.enabled", old_exec["chain_learning"])
    _set(execution, "testing.chain.enabled", tests.get("chain_horizon") is not None)  # tests chained when set
    learner["execution"] = execution
    for key in ("goals", *(k.split(".", 1)[1] for k in RETIRED_WITH)):
        learner.pop(key, None)
    return data, problems



def _flatten(data: Any, prefix: str = "") -> dict[str, Any]:
    if isinstance(data, Mapping):
        out: dict[str, Any] = {}
        for key, value in data.items():
            out.update(_flatten(value, f"{prefix}{key}."))
        return out
    return {prefix[:-1]: data}


def spec_differences(run: SeedResult, spec: Path, overrides: Sequence[str], registry: Any) -> list[str]:
    """The dotted keys where ``run``'s resolved spec differs from ``spec`` with ``overrides`` and its seed."""
    from chime_core.spec import resolved_spec_dict, without_speed_settings

    expected = resolved_spec_dict(chime_core.load_spec(spec, registry, [*overrides, f"seed={run.seed}"]))
    translated, problems = present_layout(run.spec)
    have, want = _flatten(without_speed_settings(translated)), _flatten(without_speed_settings(expected))
    have = {**_added_defaults(translated, registry, have), **have}
    keys = sorted(k for k in set(have) | set(want) if k.split(".")[0] not in IGNORED_SPEC_KEYS)
    return problems + [f"{k}: {have.get(k)!r} in the run, {want.get(k)!r} now"
                       for k in keys if have.get(k) != want.get(k)]


def _added_defaults(translated: dict[str, Any], registry: Any, have: Mapping[str, Any]) -> dict[str, Any]:
    """The settings added since ``translated`` was recorded, at their present defaults: a setting is added
    with the default that does what the code did before it existed. Nothing when the present code cannot
    read the spec (a retired setting, reported as such)."""
    from chime_core.spec import resolved_spec_dict, without_speed_settings

    try:
        filled = resolved_spec_dict(chime_core.validate_spec(translated, registry))
    except (chime_core.ChimeError, ValueError):
        return {}
    return {k: v for k, v in _flatten(without_speed_settings(filled)).items() if k not in have}


def _git(*args: str) -> str | None:
    try:
        out = subprocess.run(["git", *args], cwd=REPO, capture_output=True, text=True, check=True)
    except (OSError, subprocess.CalledProcessError):
        return None
    return out.stdout.strip()


def page_commit(page: Path) -> str:
    """The commit of this repository the page is generated at, and whether the tree differed from it."""
    head = _git("rev-parse", "--short=12", "HEAD")
    if head is None:
        return "not in a git checkout"
    try:
        exclude = f":(exclude){page.resolve().relative_to(REPO)}"
    except ValueError:
        exclude = ":(exclude)docs/reproduction.md"
    dirty = _git("status", "--porcelain", "--", ".", exclude)
    return f"`{head}`" + (" with uncommitted changes" if dirty else "")


def runs_commit(runs: Sequence[SeedResult], given: str | None) -> str:
    if given:
        return f"`{given}` (as given to the script: a run folder does not record it)"
    recorded = sorted({r.platform[k] for r in runs for k in CODE_KEYS if k in r.platform})
    if recorded:
        return ", ".join(f"`{c}`" for c in recorded) + " (recorded by the runs)"
    return "not recorded by the run folders (give it with `--runs-commit`)"


def versions(runs: Sequence[SeedResult]) -> tuple[list[str], list[str]]:
    """(``key: value`` lines of the versions the runs recorded, the keys none of them recorded)."""
    lines, missing = [], []
    keys = [*VERSION_KEYS, *sorted({k for r in runs for k in r.platform} - set(VERSION_KEYS) - set(CODE_KEYS))]
    for key in keys:
        values = sorted({r.platform[key] for r in runs if key in r.platform})
        if not values:
            missing.append(key)
            continue
        lacking = [r.seed for r in runs if key not in r.platform]
        note = f" (not recorded by seeds {', '.join(map(str, lacking))})" if lacking else ""
        lines.append(f"{key} {' / '.join(values)}{note}")
    return lines, missing


# --------------------------------------------------------------------------- the page


def _f(value: float | None, digits: int = 2) -> str:
    return "—" if value is None else f"{value:.{digits}f}"


def _seeds(runs: Sequence[SeedResult]) -> str:
    seeds = [r.seed for r in runs]
    if seeds == list(range(seeds[0], seeds[0] + len(seeds))) and len(seeds) > 2:
        return f"{seeds[0]}–{seeds[-1]}"
    return ", ".join(map(str, seeds))


def tested_models(runs: Sequence[SeedResult]) -> list[str]:
    """The tested models, true outcomes first in the ground truth's order."""
    order = [e.outcome for e in runs[0].edges] if runs[0].edges else []
    scored = {m for r in runs if r.scores for m in r.scores}
    return [m for m in order if m in scored] + sorted(scored - set(order))


def summary_rows(runs: Sequence[SeedResult], models: Sequence[str]) -> list[tuple[str, str]]:
    n = len(runs)
    rows = [("seeds", _seeds(runs)), ("iterations per run", ", ".join(sorted({str(r.iterations) for r in runs})))]
    judged = [r for r in runs if r.exact is not None]
    if judged:
        rows.append(("exact hierarchy", f"{sum(bool(r.exact) for r in judged)} of {len(judged)}"))
        rows.append(("no distractor used", f"{sum(not r.distractors for r in judged)} of {len(judged)}"))
        found = sorted(r.discovered_at for r in judged if r.discovered_at is not None)
        if found:
            rows.append(("iteration of discovery: median (range)",
                         f"{statistics.median(found):g} ({found[0]}–{found[-1]}), in {len(found)} of {len(judged)}"))
    for m in models:
        values = [r.scores[m] for r in runs if r.scores and m in r.scores]
        if values:
            rows.append((f"final test competence, {m}: mean (range)",
                         f"{statistics.mean(values):.3f} ({min(values):.2f}–{max(values):.2f})"))
    scored = [r for r in runs if r.scores]
    if scored and models:
        good = sum(all(r.scores.get(m, 0.0) >= GOOD for m in models) for r in scored if r.scores)
        rows.append((f"every tested model at {GOOD} or more", f"{good} of {len(scored)}"))
    if n and all(r.wall_s is not None for r in runs):
        rows.append(("wall time per run: median", f"{statistics.median(float(r.wall_s or 0) for r in runs):.0f} s"))
    return rows


def render(runs: Sequence[SeedResult], *, scores: str | None, commands: Sequence[str], spec_note: str | None,
           page_at: str, made_by: str, regenerate: str) -> str:
    models = tested_models(runs)
    name = runs[0].name
    out = [f"# Reproduction: `{name}`, seeds {_seeds(runs)}", "",
           f"Generated by `tools/reproduction_page.py` from {len(runs)} finished run folders; do not edit it by "
           "hand, run the script again (the command is under *Provenance*). What is measured and why is in "
           "[results.md](results.md); how the hierarchy is scored against the ground truth is in "
           "[concepts](concepts.md#the-testbench).", "", "## How the runs were made", "", "```bash", *commands, "```",
           ""]
    if spec_note:
        out += [spec_note, ""]
    source = (f"the retest `{scores}` of each run (`retest/{scores}.json`)" if scores is not None
              else "each run's own last testbench evaluation")
    out += [f"The final test competences are {source}. {GOOD} is the paper's \"good competence\" on a model.", "",
            "## Summary", "", "| | |", "|---|---|"]
    out += [f"| {k} | {v} |" for k, v in summary_rows(runs, models)]
    out += ["", "## Per seed", ""]
    header = ["seed", "exact", "discovered at", *models, "wrong models", "distractors used"]
    out += ["| " + " | ".join(header) + " |", "|" + "---:|" * 3 + "---:|" * len(models) + "---|---|"]
    for r in runs:
        cells = [str(r.seed), "—" if r.exact is None else ("yes" if r.exact else "no"),
                 "—" if r.discovered_at is None else str(r.discovered_at),
                 *[_f(r.scores.get(m)) if r.scores else "—" for m in models],
                 ", ".join(f"`{w}`" for w in r.wrong) or "none", ", ".join(r.distractors) or "none"]
        out.append("| " + " | ".join(cells) + " |")
    if runs[0].edges:
        out += ["", "### The true edges", "",
                "The final model of each outcome of the ground truth (✓: its policy is a true one).", ""]
        outcomes = [e.outcome for e in runs[0].edges]
        out += ["| seed | " + " | ".join(f"`{o}`" for o in outcomes) + " |", "|---:|" + "---|" * len(outcomes)]
        for r in runs:
            by = {e.outcome: e for e in r.edges}
            cells = []
            for o in outcomes:
                e = by.get(o)
                cells.append("no model" if e is None or e.model is None
                             else f"{'✓' if e.found else '✗'} `{e.model.replace('|', chr(92) + '|')}`")
            out.append(f"| {r.seed} | " + " | ".join(cells) + " |")
    out += ["", "## Final hierarchies", ""]
    for r in runs:
        out += [f"### Seed {r.seed}", "", "| model | against the ground truth |", "|---|---|"]
        out += [f"| `{m.label.replace('|', chr(92) + '|')}` | {m.verdict} |" for m in r.models]
        out.append("")
    lines, missing = versions(runs)
    out += [PROVENANCE, "",
            f"- Page generated from this repository at commit {page_at}.",
            f"- The runs were made by the code at commit {made_by}.",
            f"- Versions the runs recorded (`summary.json`, `platform`): {'; '.join(lines) or 'none'}."]
    if missing:
        out.append(f"- Not recorded by the run folders: {', '.join(missing)}.")
    out += [f"- Regenerate: `{regenerate}`", ""]
    return "\n".join(out)


def default_commands(runs: Sequence[SeedResult], spec: str | None, overrides: Sequence[str],
                     scores: str | None, shown_as: str | None) -> list[str]:
    """The commands that make these run folders, as far as the arguments say (``shown_as``: the folder
    the run folders are shown in, instead of where they are on this machine)."""
    sets = "".join(f" --set {o if ' ' not in o else repr(o)}" for o in overrides)
    lines = []
    for r in runs:
        folder = f"{shown_as.rstrip('/')}/{r.folder.name}" if shown_as else str(r.folder)
        lines.append(f"chime run {spec or 'SPEC'} --set seed={r.seed}{sets} -o {folder}")
        if scores is not None:
            lines.append(f"chime retest {folder} --name {scores}")
    return lines


def _spec_note(runs: Sequence[SeedResult], spec: str, overrides: Sequence[str]) -> str:
    registry = chime_core.load_registry()
    stated = f"`{spec}`" + "".join(f" `--set {o}`" for o in overrides)
    differing = {r.seed: spec_differences(r, Path(spec), overrides, registry) for r in runs}
    earlier = [r.seed for r in runs if present_layout(r.spec)[0] != r.spec]
    layout = (" The run folders hold their specs in the settings layout before "
              "[record 0001](decisions/0001-settings-layout.md); each key was read at its present place "
              "for the comparison." if earlier else "")
    if not any(differing.values()):
        return (f"Every run's resolved `spec.json` equals {stated} with its seed, resolved with the plugins installed "
                f"when this page was generated: the runs are what these commands make.{layout}")
    lines = [f"The runs' resolved specs differ from {stated} with their seeds:"]
    for seed, diff in differing.items():
        lines += [f"- seed {seed}: " + ("the same" if not diff else "; ".join(diff))]
    return "\n".join(lines)


def build_page(folders: Iterable[Path], *, scores: str | None, spec: str | None, overrides: Sequence[str],
               runs_at: str | None, output: Path, argv: Sequence[str], shown_as: str | None = None) -> str:
    runs = sorted((read_run(Path(f), scores) for f in folders), key=lambda r: r.seed)
    if not runs:
        raise SystemExit("reproduction_page: no run folders given")
    commands = default_commands(runs, spec, overrides, scores, shown_as)
    note = _spec_note(runs, spec, overrides) if spec else None
    regenerate = "python tools/reproduction_page.py " + " ".join(argv)
    return render(runs, scores=scores, commands=commands, spec_note=note, page_at=page_commit(output),
                  made_by=runs_commit(runs, runs_at), regenerate=regenerate)


def main(argv: Sequence[str] | None = None) -> int:
    args_list = list(sys.argv[1:] if argv is None else argv)
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("runs", nargs="+", type=Path, metavar="RUN_DIR", help="finished run folders, one seed each")
    ap.add_argument("--scores", default=None, metavar="NAME",
                    help="final scores from retest NAME (retest/NAME.json); default: each run's last evaluation")
    ap.add_argument("--spec", default=None, help="the spec the runs were made from, to check their spec.json against")
    ap.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                    help="an override the runs were made with (repeatable), as given to chime run")
    ap.add_argument("--runs-commit", default=None, metavar="COMMIT",
                    help="the commit of the code that made the runs (a run folder does not record it)")
    ap.add_argument("--shown-as", default=None, metavar="DIR",
                    help="show the run folders in DIR in the page's commands (e.g. runs/paper-chime)")
    ap.add_argument("-o", "--output", type=Path, default=PAGE, help=f"page to write (default {PAGE.relative_to(REPO)})")
    args = ap.parse_args(args_list)
    try:
        text = build_page(args.runs, scores=args.scores, spec=args.spec, overrides=args.overrides,
                          runs_at=args.runs_commit, output=args.output, argv=args_list,
                          shown_as=args.shown_as)
    except chime_core.ChimeError as exc:
        print(f"reproduction_page: {exc}", file=sys.stderr)
        return 2
    args.output.write_text(text, encoding="utf-8")
    print(f"wrote {args.output}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
