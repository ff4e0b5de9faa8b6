"""Final testbench scores of the same CHIME runs under two test protocols, seed by seed, and a figure.

    python benchmarks/compare_testbenches.py ROOT@NAME | ROOT@FIRST:SECOND | BEFORE:AFTER [...] [--labels A,B]
        [--figure PNG] [--title TEXT]

``ROOT@NAME`` compares each CHIME run of a ``reproduce_paper.py`` output
folder with its own retest ``NAME`` (``chime retest RUN --name NAME``, or
``reproduce_paper.py --retest NAME``): the same learner, scored again under
other ``evaluation`` settings, e.g. ``runs/reproduce@finish`` (one reset
period against 20 primitives without a reset in the middle,
``docs/results.md``); ``ROOT@FIRST:SECOND`` compares two retests of each
run. ``BEFORE:AFTER`` is a pair of output folders made with
the same seeds and learning but different ``evaluation`` settings; learning
must be the same in both (the testbench never touches the run), which the
script checks: each pair must have found the same models at the same
iterations. Prints, per ground-truth
model, the range and mean of the final scores under each protocol, draws one
panel per model (a line per seed from its first score to its second), and
ends with::

    reward_tests_at_least_0.9: K/N
    object1_mean_before: X
    object1_mean_after: X
    object2_mean_before: X
    object2_mean_after: X
"""

from __future__ import annotations

import argparse
import io
import sys
from pathlib import Path

from chime_core.experiment.run_folder import RunFolder
from chime_core.report.finished_run import load_run

OUTCOMES = ("robot", "object1", "object2", "r_spots")


def _final(run: Path) -> tuple[dict, list]:
    """The last testbench record of a finished run, and its hierarchy events (what it learned)."""
    folder = load_run(run)
    events = [(e["iteration"], e["action"], e["model"]) for e in folder.events]
    return (folder.evaluations[-1]["models"] if folder.evaluations else {}), events


def _scores(rows, outcome: str) -> list[tuple[float, float]]:
    """(before, after) final competence of ``outcome`` in every run that had a model of it in both."""
    return [(a[outcome]["competence"], b[outcome]["competence"]) for _, a, b in rows
            if a.get(outcome, {}).get("present") and b.get(outcome, {}).get("present")]


def _seed_folders(root: Path) -> list[Path]:
    return sorted(root.glob("chime-seed*"), key=lambda p: int(p.name.removeprefix("chime-seed")))


def _retested(root: str, name: str) -> list[tuple[str, dict, dict]]:
    """(seed name, the run's own final scores, its retest ``name``'s) for every finished run of ``root``;
    ``name`` may be ``FIRST:SECOND``, two retests of the run, to compare those instead."""
    first, sep, second = name.partition(":")
    before_name, after_name = (first, second) if sep else (None, first)  # None: the run's own last record
    rows = []
    for run in _seed_folders(Path(root)):
        if not RunFolder(run).is_finished:
            continue
        folder = load_run(run)
        wanted = [after_name] + ([before_name] if before_name else [])
        if not folder.evaluations or any(n not in folder.retests for n in wanted):
            continue
        before = (folder.retests[before_name]["evaluation"] if before_name else folder.evaluations[-1])["models"]
        rows.append((run.name.removeprefix("chime-"), before, folder.retests[after_name]["evaluation"]["models"]))
    return rows


def _pairs(args: list[str]) -> list[tuple[str, dict, dict]]:
    """(seed name, scores before, scores after) for every CHIME run folder both roots hold."""
    rows = []
    for pair in args:
        root, at, name = pair.partition("@")
        if at:
            rows += _retested(root, name)
            continue
        before, sep, after = pair.partition(":")
        if not sep:
            sys.exit(f"compare_testbenches: {pair!r} is neither ROOT@NAME (a reproduce_paper.py --out folder and a "
                     "retest name, or two: ROOT@FIRST:SECOND) nor BEFORE:AFTER (two such folders)")
        for run in _seed_folders(Path(before)):
            other = Path(after) / run.name
            if not RunFolder(run).is_finished or not RunFolder(other).is_finished:
                continue
            (a, events_a), (b, events_b) = _final(run), _final(other)
            if events_a != events_b:
                sys.exit(f"compare_testbenches: {run} and {other} learned differently; compare runs of one learning")
            rows.append((run.name.removeprefix("chime-"), a, b))
    if not rows:
        sys.exit("compare_testbenches: no finished chime-seed* folder is in both roots of any pair, "
                 "nor has the retest named after any ROOT@")
    return rows


def _figure(rows, labels: tuple[str, str], path: Path, title: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from chime_core.experiment.atomic import write_bytes_atomic

    fig, axes = plt.subplots(1, len(OUTCOMES), figsize=(12, 4.2), sharey=True)
    for ax, outcome in zip(axes, OUTCOMES):
        pairs = _scores(rows, outcome)
        for x, y in pairs:
            ax.plot([0, 1], [x, y], color="C0" if y >= x else "C3", alpha=0.45, lw=1.2, marker="o", ms=3)
        ax.axhline(0.8, color="0.4", ls="--", lw=0.9)
        ax.set_xticks([0, 1], labels, fontsize=8)
        ax.set_xlim(-0.3, 1.3)
        ax.set_title(f"{outcome} ({len(pairs)} seeds)", fontsize=10)
        ax.grid(axis="y", alpha=0.3)
    axes[0].set_ylabel("final testbench competence")
    axes[0].set_ylim(-0.03, 1.03)
    fig.suptitle(f"{title} (dashed: the issue's 0.8)", fontsize=11)
    fig.tight_layout()
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=110)
    plt.close(fig)
    write_bytes_atomic(path, buffer.getvalue())


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("pairs", nargs="+", metavar="ROOT@NAME|ROOT@FIRST:SECOND|BEFORE:AFTER")
    ap.add_argument("--labels", default="before,after", help="names of the two protocols, comma-separated")
    ap.add_argument("--figure", default=None, help="PNG to write (e.g. docs/img/results/time_to_finish.png)")
    ap.add_argument("--title", default="The same learners under two test protocols",
                    help="the figure's title (e.g. when the two retests differ by the code that scored them)")
    args = ap.parse_args()
    labels = tuple(args.labels.split(",", 1)) if "," in args.labels else ("before", "after")
    rows = _pairs(args.pairs)

    print(f"{len(rows)} runs, final testbench competence {labels[0]} -> {labels[1]}:")
    means = {}
    for outcome in OUTCOMES:
        pairs = _scores(rows, outcome)
        if not pairs:
            print(f"  {outcome}: scored under both protocols in no run")
            continue
        before, after = zip(*pairs)
        means[outcome] = (sum(before) / len(before), sum(after) / len(after))
        print(f"  {outcome:8s} {len(pairs):2d} models: "
              f"{min(before):.2f}-{max(before):.2f} (mean {means[outcome][0]:.2f})"
              f" -> {min(after):.2f}-{max(after):.2f} (mean {means[outcome][1]:.2f})")
    reward = [b["r_spots"]["competence"] for _, _, b in rows if b.get("r_spots", {}).get("present")]
    if args.figure:
        Path(args.figure).parent.mkdir(parents=True, exist_ok=True)
        _figure(rows, labels, Path(args.figure), args.title)
        print(f"  figure: {args.figure}")
    print(f"\nreward_tests_at_least_0.9: {sum(c >= 0.9 for c in reward)}/{len(reward)}")
    for outcome in ("object1", "object2"):
        if outcome in means:
            print(f"{outcome}_mean_before: {means[outcome][0]:.3f}")
            print(f"{outcome}_mean_after: {means[outcome][1]:.3f}")


if __name__ == "__main__":
    main()
