"""How close a discovered hierarchy is to an environment's ground truth.

Works on plain structure dicts as run folders hold them (``summary.json``,
``metrics.jsonl``: ``{"outcome", "policy", "policy_dims", "contexts":
["p[2]", ...]}``), on model labels (``"o <- p | c, p[2]"``, as in
``events.jsonl`` and hierarchy snapshots) or on anything
with an ``as_dict()`` (the engine's ``ModelStructure``), so reports and
benchmarks need no engine objects.

The scoring follows the paper's claim (§IV, Fig. 4): every true edge found,
nothing built on a distractor. A true edge counts as found when a model of
its outcome uses one of its policy spaces; whether that model also looks at
the expected contexts is reported separately (``context_recall``), because
the paper does not state its contexts as part of the result. Precision is
``1 - wrong / models``, where a model is wrong if it controls a true outcome
through another policy or controls a space that is neither a true outcome nor
a legitimate extra.
"""

from __future__ import annotations

import re
from collections.abc import Iterable, Iterator, Mapping
from typing import Any

from chime_core.interfaces.benchmark import GroundTruth

__all__ = ["TRUTH_SUMMARY_KEYS", "compare", "first_found", "first_full_discovery", "history", "parse_label", "space_of",
           "structure_dict", "structures_at", "truth_summary"]

ABSOLUTE_MARK = " (absolute)"  # what a model label adds when its outcome is the value after, not the change
_SELECTION = re.compile(r"^(?P<space>.+?)(?:\[(?P<dims>[\d,\s]*)\])?$")


def space_of(feature: str) -> str:
    """``"p[2]"`` → ``"p"``: the space of a feature label."""
    match = _SELECTION.match(feature.strip())
    return match.group("space") if match else feature.strip()


def _dims_of(feature: str) -> list[int] | None:
    match = _SELECTION.match(feature.strip())
    if not match or match.group("dims") is None:
        return None
    return [int(d) for d in match.group("dims").split(",") if d.strip()]


def parse_label(label: str) -> dict[str, Any]:
    """A model label ``"outcome <- policy[dims] | ctx, ctx[d]"`` as a structure dict."""
    head, _, ctx = label.partition("|")
    outcome, arrow, policy = head.partition("<-")
    if not arrow or not outcome.strip() or not policy.strip():
        raise ValueError(f"not a model label (expected 'outcome <- policy | contexts'): {label!r}")
    contexts = [c.strip() for c in ctx.split(",") if c.strip()]
    policy, absolute = policy.strip(), policy.strip().endswith(ABSOLUTE_MARK)
    if absolute:
        policy = policy[: -len(ABSOLUTE_MARK)]
    return {
        "outcome": outcome.strip(),
        "policy": space_of(policy),
        "policy_dims": _dims_of(policy),
        "absolute": absolute,
        "contexts": contexts,
    }


def structure_dict(structure: Any) -> dict[str, Any]:
    """Any accepted form of a model structure as a dict with ``outcome``, ``policy``, ``contexts``."""
    if isinstance(structure, str):
        return parse_label(structure)
    if hasattr(structure, "as_dict"):
        structure = structure.as_dict()
    if isinstance(structure, Mapping) and "structure" in structure and "outcome" not in structure:
        structure = structure["structure"]  # a summary.json model record
    if not isinstance(structure, Mapping) or "outcome" not in structure or "policy" not in structure:
        raise ValueError(f"not a model structure: {structure!r}")
    return {
        "outcome": str(structure["outcome"]),
        "policy": space_of(str(structure["policy"])),
        "policy_dims": structure.get("policy_dims"),
        "contexts": [str(c) for c in structure.get("contexts", ())],
    }


def _structures(structures: Any) -> list[dict[str, Any]]:
    if isinstance(structures, Mapping):  # {outcome: structure or model record}
        structures = structures.values()
    return [structure_dict(s) for s in structures]


def compare(structures: Any, truth: GroundTruth) -> dict[str, Any]:
    """Score ``structures`` (a list, or a mapping outcome → structure/record) against ``truth``.

    Returns recall and precision of the policy edges, context recall, the
    distractor spaces used anywhere, the wrong and missing edges, the
    legitimate extras present, per-true-edge detail, and ``exact`` (every
    true edge, nothing wrong, no distractor; contexts not required) with
    ``exact_contexts`` (the same and every expected context present).
    """
    models = _structures(structures)
    by_outcome = {m["outcome"]: m for m in models}
    used = {s for m in models for s in (m["outcome"], m["policy"], *map(space_of, m["contexts"]))}
    distractors = sorted(used & truth.distractors)
    edges: list[dict[str, Any]] = []
    for true in truth.edges:
        model = by_outcome.get(true.outcome)
        found = model is not None and model["policy"] in true.policies
        seen = {space_of(c) for c in model["contexts"]} if model is not None else set()
        missing_contexts = [c for c in true.contexts if c not in seen]
        edges.append({
            "outcome": true.outcome,
            "expected_policies": list(true.policies),
            "policy": None if model is None else model["policy"],
            "found": found,
            "contexts_ok": found and not missing_contexts,
            "missing_contexts": missing_contexts if model is not None else list(true.contexts),
        })
    true_policies = {e.outcome: e.policies for e in truth.edges}  # one edge per outcome: GroundTruth checks it
    wrong = sorted(
        (m["policy"], m["outcome"])
        for m in models
        if (m["outcome"] in true_policies and m["policy"] not in true_policies[m["outcome"]])
        or (m["outcome"] not in true_policies and m["outcome"] not in truth.legitimate_extra)
    )
    n_true = max(len(truth.edges), 1)
    recall = sum(e["found"] for e in edges) / n_true
    context_recall = sum(e["contexts_ok"] for e in edges) / n_true
    precision = 1.0 - len(wrong) / max(len(models), 1)
    exact = recall == 1.0 and not wrong and not distractors
    return {
        "recall": recall,
        "precision": precision,
        "context_recall": context_recall,
        "distractors": distractors,
        "wrong": wrong,
        "missing": [e["outcome"] for e in edges if not e["found"]],
        "extra": sorted(m["outcome"] for m in models if m["outcome"] in truth.legitimate_extra),
        "edges": edges,
        "exact": exact,
        "exact_contexts": exact and context_recall == 1.0,
    }


def _event_dict(event: Any) -> Mapping[str, Any]:
    record: Mapping[str, Any] = event.as_dict() if hasattr(event, "as_dict") else event
    return record


def structures_at(events: Iterable[Any], iteration: int | None = None) -> dict[str, dict[str, Any]]:
    """The hierarchy (outcome → structure) after replaying ``events`` up to ``iteration`` (all if ``None``).

    Every event names the model of its outcome as it is afterwards (a label);
    an event without a model (``model`` null, or action ``remove_model``/``delete``) removes it.
    """
    current: dict[str, dict[str, Any]] = {}
    for event in events:
        e = _event_dict(event)
        if iteration is not None and e["iteration"] > iteration:
            break
        _apply(current, e)
    return current


def _apply(current: dict[str, dict[str, Any]], e: Mapping[str, Any]) -> None:
    if e.get("model") is None or e.get("action") in ("remove_model", "delete"):
        current.pop(e["outcome"], None)
    else:
        current[e["outcome"]] = parse_label(e["model"])


def history(events: Iterable[Any], truth: GroundTruth) -> list[dict[str, Any]]:
    """After each event: iteration, recall, precision, context recall, exact, number of models."""
    current: dict[str, dict[str, Any]] = {}
    out = []
    for event in events:
        e = _event_dict(event)
        _apply(current, e)
        result = compare(current, truth)
        out.append({
            "iteration": int(e["iteration"]),
            "recall": result["recall"],
            "precision": result["precision"],
            "context_recall": result["context_recall"],
            "exact": result["exact"],
            "models": len(current),
        })
    return out


def _after_each_update(events: Iterable[Any]) -> Iterator[tuple[int, dict[str, dict[str, Any]]]]:
    """The hierarchy after each iteration's events, all of them applied together (events in
    iteration order): a momentary state inside one hierarchy update is never yielded."""
    current: dict[str, dict[str, Any]] = {}
    pending: int | None = None
    for event in events:
        e = _event_dict(event)
        if pending is not None and e["iteration"] != pending:
            yield pending, current
        _apply(current, e)
        pending = int(e["iteration"])
    if pending is not None:
        yield pending, current


def first_full_discovery(events: Iterable[Any], truth: GroundTruth, *, contexts: bool = False) -> int | None:
    """The first iteration after which the hierarchy was exact (``contexts``: with every expected context).

    Events of one iteration are applied together before judging, so a
    momentary state inside one hierarchy update does not count.
    """
    key = "exact_contexts" if contexts else "exact"
    return next((it for it, current in _after_each_update(events) if compare(current, truth)[key]), None)


def first_found(events: Iterable[Any], truth: GroundTruth, outcomes: Iterable[str]) -> int | None:
    """The first iteration after which a true edge into each of ``outcomes`` stood (found as
    :func:`compare` counts it), whatever else the hierarchy held: when a part of it was discovered."""
    wanted = set(outcomes)
    for iteration, current in _after_each_update(events):
        found = {edge["outcome"] for edge in compare(current, truth)["edges"] if edge["found"]}
        if wanted <= found:
            return iteration
    return None


#: The keys of a :func:`truth_summary` record: :func:`compare`'s and the two discovery iterations. A reader
#: of an older or hand-made ``summary.json`` checks for them (``chime report`` without the environment).
TRUTH_SUMMARY_KEYS = frozenset({"recall", "precision", "context_recall", "distractors", "wrong", "missing", "extra",
                                "edges", "exact", "exact_contexts", "discovered_at", "discovered_with_contexts_at"})


def truth_summary(structures: Any, events: Iterable[Any], truth: GroundTruth) -> dict[str, Any]:
    """What a finished run's ``summary.json`` records against its environment's ground truth (``truth``).

    The final hierarchy ``structures`` scored by :func:`compare` (all its keys:
    ``exact``, ``recall``, the ``distractors`` used, the ``missing`` and
    ``wrong`` edges, ...) and, from the run's ``events``, ``discovered_at``:
    the first iteration after which the hierarchy was exact (``None`` if
    never), with ``discovered_with_contexts_at`` its counterpart that also asks
    for every expected context. An ablation summarises these per variant, and a
    report shows them, without building the environment.
    """
    events = list(events)
    record = compare(structures, truth)
    record["wrong"] = [list(edge) for edge in record["wrong"]]  # as JSON gives it back
    record["discovered_at"] = first_full_discovery(events, truth)
    record["discovered_with_contexts_at"] = first_full_discovery(events, truth, contexts=True)
    return record
