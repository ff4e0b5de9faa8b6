"""The diagnosis of a hierarchy as text: what ``chime explain`` prints and ``summary.md`` holds.

One block per unexplained outcome, the deciding rule in its first line and
the evidence under it (screen scores, the nearest candidates against their
floors, the run's events for that outcome); one line for the observables
that rightly have no model. Fits one screen for a world of a few spaces.
"""

from __future__ import annotations

from chime_core.engine.hierarchy.diagnosis import CandidateCheck, Diagnosis, OutcomeDiagnosis

__all__ = ["explanation_lines"]

#: Events of one outcome listed, the latest ones.
SHOWN_EVENTS = 4


def _candidate(check: CandidateCheck, width: int) -> str:
    if check.gain is None:
        return f"    {check.structure:<{width}}  {check.verdict}: {check.detail}"
    return (f"    {check.structure:<{width}}  gain {check.gain:6.3f} / floor {check.floor:.3f}  "
            f"{check.rows:5d} rows  {check.events:5d} changes  {check.verdict}")


def _outcome_lines(entry: OutcomeDiagnosis) -> list[str]:
    model = f" ({entry.model})" if entry.model else ""
    declared = f", declared: {entry.outcome} <- {' or '.join(entry.declared)}" if entry.declared else ""
    lines = [f"{entry.outcome}: {entry.situation}{model}{declared}", f"  rule: {entry.rule}: {entry.reason}"]
    if entry.screen:
        scores = ", ".join(f"{name} {score:.3f}" for name, score in entry.screen)
        lines.append(f"  screen (passes above {entry.screen_threshold:g}): {scores}")
    if entry.candidates:
        width = max(len(c.structure) for c in entry.candidates)
        lines.append("  candidates, nearest to passing first:")
        lines += [_candidate(c, width) for c in entry.candidates]
    if entry.history:
        shown = entry.history[-SHOWN_EVENTS:]
        more = f" (the last {len(shown)} of {len(entry.history)})" if len(shown) < len(entry.history) else ""
        lines.append(f"  events{more}:")
        lines += [f"    {e}" for e in shown]
    return lines


def explanation_lines(diagnosis: Diagnosis, title: str) -> list[str]:
    """The diagnosis as lines of text, under a first line naming ``title`` (a run folder)."""
    d = diagnosis
    models = f"{len(d.models)} model{'s' if len(d.models) != 1 else ''}" if d.models else "no model"
    lines = [f"{title}: iteration {d.iteration}, {d.rows} rows of data, {models}"]
    if d.exact is None:
        lines.append("no ground truth declared by the world: every changing observable without a model is explained")
    else:
        verdict = "EXACT" if d.exact else "NOT EXACT"
        lines.append(f"ground truth: {verdict} (declared: {'; '.join(d.declared)})")
    if not d.outcomes:
        lines.append("nothing to explain: every observable has the model it should have, or rightly none")
    for entry in d.outcomes:
        lines += ["", *_outcome_lines(entry)]
    if d.quiet:
        many = len(d.quiet) != 1
        lines += ["", f"{len(d.quiet)} observable{'s' if many else ''} without a model, as {'they' if many else 'it'} "
                  "should be (declared distractors, or constant)"]
    return lines
