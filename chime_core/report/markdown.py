"""``summary.md``: the run in one page — what ran, what was discovered, how it compares, the figures."""

from __future__ import annotations

from typing import Any

from chime_core.report.finished_run import FinishedRun

__all__ = ["summary_markdown"]

_COMPONENTS = ("environment", "inverse_model", "competence", "planner", "interest")


def _component(spec: dict[str, Any], kind: str) -> str:
    section = spec.get(kind)
    if not isinstance(section, dict):
        return "?"
    extra = f" (preset {section['preset']})" if section.get("preset") else ""
    return f"`{section.get('type', '?')}`{extra}"


def _verdict(name: str, structure: dict[str, Any], truth_result: dict[str, Any] | None) -> str:
    if truth_result is None:
        return ""
    if any(p == structure["policy"] and o == name for p, o in truth_result["wrong"]):
        return "wrong"
    if name in truth_result["extra"]:
        return "legitimate extra"
    for edge in truth_result["edges"]:
        if edge["outcome"] == name and edge["found"]:
            missing = edge["missing_contexts"]
            return "true edge" + (f", lacks context {', '.join(missing)}" if missing else "")
    return ""


def _wall(seconds: float) -> str:
    return f"{seconds:.1f} s" if seconds < 120 else f"{seconds / 60:.1f} min"


def _retest_lines(run: FinishedRun, order: list[str]) -> list[str]:
    """The final learner's test scores under each ``chime retest`` protocol, beside the run's own."""
    if not run.retests or not run.evaluations:
        return []
    own = run.evaluations[-1]["models"]
    names = list(run.retests)
    models = [m for m in order if m in own] + [m for m in own if m not in order]
    lines = ["## Retests of the final learner", "",
             "The same learner scored on other testbenches afterwards (`chime retest`):", ""]
    lines += [f"- `{name}`: {' '.join(f'`{o}`' for o in run.retests[name].get('overrides', [])) or 'no change'}"
              for name in names]
    lines += ["", "| model | own testbench | " + " | ".join(f"`{n}`" for n in names) + " |",
              "|---|---:|" + "---:|" * len(names)]

    def cell(record: dict[str, Any]) -> str:
        return f"{record['competence']:.2f}" if record.get("present") and "competence" in record else "—"

    for model in models:
        others = [cell(run.retests[n].get("evaluation", {}).get("models", {}).get(model, {})) for n in names]
        lines.append(f"| {model} | {cell(own[model])} | " + " | ".join(others) + " |")
    return [*lines, ""]


def _hierarchy_table(run: FinishedRun, order: list[str], truth_result: dict[str, Any] | None) -> list[str]:
    """One row per model of the final hierarchy, with its test score and verdict where there are some."""
    created = {e["outcome"]: e["iteration"] for e in run.events if e.get("action") == "create"}
    last_eval = run.evaluations[-1]["models"] if run.evaluations else {}
    header = "| model (outcome ← policy) | contexts | created at | training competence |"
    rule = "|---|---|---:|---:|"
    if run.evaluations:
        header += " test competence |"
        rule += "---:|"
    if truth_result is not None:
        header += " vs ground truth |"
        rule += "---|"
    lines = [header, rule]
    for name in order:
        structure = run.structures.get(name)
        if structure is None:
            continue
        record = run.summary["models"][name]
        policy = structure["policy"]
        if structure.get("policy_dims"):
            policy += f"[{','.join(map(str, structure['policy_dims']))}]"
        contexts = ", ".join(structure["contexts"]) or "—"
        row = (f"| {name} ← {policy} | {contexts} | {record.get('created_at', created.get(name, '?'))} | "
               f"{float(record.get('competence', float('nan'))):.2f} |")
        if run.evaluations:
            test = last_eval.get(name, {})
            row += f" {test['competence']:.2f} |" if test.get("present", True) and "competence" in test else " — |"
        if truth_result is not None:
            row += f" {_verdict(name, structure, truth_result)} |"
        lines.append(row)
    if not run.structures:
        lines.append("| (no model was created) | | | |")
    return [*lines, ""]


def _testbench_lines(run: FinishedRun) -> list[str]:
    """The last testbench mean, and the cases a change of the world cut short."""
    if not run.evaluations or run.evaluations[-1].get("mean") is None:
        return []
    last_eval = run.evaluations[-1]["models"]
    lines = [f"Mean test-bench competence at iteration {run.evaluations[-1]['iteration']}: "
             f"{run.evaluations[-1]['mean']:.2f}.", ""]
    cut = {name: m.get("interrupted", 0) for name, m in last_eval.items() if m.get("interrupted")}
    if cut:
        listing = ", ".join(f"{name} {n} of {last_eval[name].get('goals', '?')}" for name, n in cut.items())
        lines += [f"Test cases cut short by the environment changing on its own (a periodic reset) "
                  f"before their step budget was spent: {listing}. They are scored where they got; "
                  "`evaluation.environment` can switch the reset off for the testbench.", ""]
    return lines


def _yes_no(flag: object) -> str:
    """``yes`` for a true flag, ``no`` otherwise."""
    return "yes" if flag else "no"


def _truth_lines(truth_result: dict[str, Any] | None, discovery: int | None) -> list[str]:
    """The final hierarchy against the environment's ground truth."""
    lines = ["## Comparison with the ground truth", ""]
    if truth_result is None:
        return [*lines, "The environment does not declare a ground-truth hierarchy.", ""]
    r = truth_result
    return [
        *lines,
        f"- recall {r['recall']:.2f} (true edges found), precision {r['precision']:.2f} "
        f"(models that are not wrong), recall with contexts {r['context_recall']:.2f}",
        f"- exact: {_yes_no(r['exact'])}; exact with the expected contexts: {_yes_no(r['exact_contexts'])}",
        f"- missing true edges: {', '.join(r['missing']) or 'none'}",
        f"- wrong models: {', '.join(f'{o} ← {p}' for p, o in r['wrong']) or 'none'}",
        f"- distractor spaces used: {', '.join(r['distractors']) or 'none'}",
        f"- legitimate extras: {', '.join(r['extra']) or 'none'}",
        "- hierarchy first complete and exact at iteration "
        + (f"{discovery}" if discovery is not None else "— (not within this run)"),
        "",
    ]


def summary_markdown(run: FinishedRun, order: list[str], truth_result: dict[str, Any] | None,
                     discovery: int | None, figures: dict[str, str], notes: list[str],
                     explanation: list[str] | None = None) -> str:
    """The text of ``summary.md``. ``figures``: caption → file name inside the report folder;
    ``explanation``: the lines of ``chime explain`` for the run, if it could be diagnosed."""
    s, spec = run.summary, run.spec
    lines = [f"# Run report: {run.name}", ""]
    lines += [
        f"- run folder: `{run.path}`",
        f"- seed {s.get('seed', spec.get('seed', '?'))}, {s['iterations']} iterations, "
        f"{s.get('episodes', '?')} episodes, wall time {_wall(float(s.get('wall_s', 0.0)))}",
        "- " + ", ".join(f"{kind.replace('_', ' ')} {_component(spec, kind)}" for kind in _COMPONENTS),
        "",
        "## Discovered hierarchy",
        "",
    ]
    lines += _hierarchy_table(run, order, truth_result)
    lines += _testbench_lines(run)
    lines += _retest_lines(run, order)
    lines += _truth_lines(truth_result, discovery)
    if explanation:
        lines += ["## Why the hierarchy is as it is", "", "What `chime explain` says of the final hierarchy: for each "
                  "outcome without its model, the rule of the update that decided and the evidence.", "", "```text",
                  *explanation, "```", ""]
    lines += ["## Figures", ""]
    for caption, file in figures.items():
        lines += [f"### {caption}", "", f"![{caption}]({file})", ""]
    if notes:
        lines += ["## Notes", ""] + [f"- {n}" for n in notes] + [""]
    return "\n".join(lines)
