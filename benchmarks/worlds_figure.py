"""The final test competence of every model, seed by seed, on each world of the suite, as one figure.

    python benchmarks/worlds_figure.py WORLD=GLOB[@SCORES] [WORLD=GLOB[@SCORES] ...] [-o PNG]

Each ``WORLD=GLOB`` names the run folders of one world (``chime run specs/worlds/W.yaml --set seed=S
--set evaluation.every=0 -o DIR``), scored by their retest ``SCORES`` (``chime retest DIR --name
SCORES``; ``final`` when omitted). A panel per world: each model its testbench tests (the world's
true models), one dot per run (red under 0.8), the 0.8 line of the paper's competence target, and
in the title how many runs found the exact hierarchy. Prints one line per world and model,
``lowest_test_<world>_<model>: X``.

E.g. the figure of ``docs/worlds.md``::

    python benchmarks/worlds_figure.py room='runs/room-*' tool_use='runs/tool-use-*' -o docs/img/worlds-competence.png
"""

from __future__ import annotations

import argparse
import glob
import json
import sys
from dataclasses import dataclass, field
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

TARGET = 0.8  # the paper's competence target, drawn as a line


@dataclass
class World:
    """The scored runs of one world."""

    name: str
    runs: list[Path]
    scores: str
    tests: dict[str, list[float]] = field(default_factory=dict)  # per model, one score per run
    exact: int = 0


def parse(argument: str) -> World:
    """``WORLD=GLOB[@SCORES]`` as a :class:`World` with its run folders, or exit 2 naming what is wrong."""
    name, sep, rest = argument.partition("=")
    if not sep or not name or not rest:
        sys.exit(f"worlds_figure: {argument!r} is not WORLD=GLOB[@SCORES] (e.g. room='runs/room-*@final')")
    pattern, _, scores = rest.partition("@")
    runs = sorted((Path(p) for p in glob.glob(pattern)), key=lambda p: (len(p.name), p.name))
    runs = [p for p in runs if (p / "summary.json").is_file()]
    if not runs:
        sys.exit(f"worlds_figure: no run folder (with a summary.json) matches {pattern!r} for world {name!r}")
    return World(name, runs, scores or "final")


def read(world: World) -> None:
    """Fill ``world``'s test scores and exact count from its runs' summaries and retests."""
    for run in world.runs:
        summary = json.loads((run / "summary.json").read_text(encoding="utf-8"))
        retest = run / "retest" / f"{world.scores}.json"
        if not retest.is_file():
            sys.exit(f"worlds_figure: {run} has no retest {world.scores!r}: run `chime retest {run} --name "
                     f"{world.scores}` first")
        models = json.loads(retest.read_text(encoding="utf-8"))["evaluation"]["models"]
        for model, record in models.items():
            world.tests.setdefault(model, []).append(float(record["competence"]))
        world.exact += bool((summary.get("truth") or {}).get("exact"))


def draw(worlds: list[World], out: Path) -> None:
    widths = [max(len(w.tests), 1) for w in worlds]
    fig, axes = plt.subplots(1, len(worlds), figsize=(1.1 * sum(widths) + 1.5, 3.2), sharey=True,
                             gridspec_kw={"width_ratios": widths}, squeeze=False)
    for ax, world in zip(axes[0], worlds):
        for i, values in enumerate(world.tests.values()):
            offsets = [(j - (len(values) - 1) / 2) * 0.5 / max(len(values), 1) for j in range(len(values))]
            colours = ["tab:blue" if v >= TARGET else "tab:red" for v in values]
            ax.scatter([i + o for o in offsets], values, s=14, c=colours, zorder=3)
        ax.axhline(TARGET, color="grey", linestyle="--", linewidth=1)
        ax.set_xticks(range(len(world.tests)), list(world.tests), rotation=30, ha="right")
        ax.set_xlim(-0.6, len(world.tests) - 0.4)
        ax.set_title(f"{world.name}\nexact {world.exact} of {len(world.runs)}", fontsize=10)
        ax.grid(axis="y", alpha=0.3)
    axes[0][0].set_ylabel("final test competence")
    axes[0][0].set_ylim(0.0, 1.02)
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=120)
    plt.close(fig)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("worlds", nargs="+", metavar="WORLD=GLOB[@SCORES]")
    ap.add_argument("-o", "--out", type=Path, default=Path("worlds-competence.png"))
    args = ap.parse_args()
    worlds = [parse(a) for a in args.worlds]
    for world in worlds:
        read(world)
    draw(worlds, args.out)
    for world in worlds:
        for model, values in world.tests.items():
            print(f"lowest_test_{world.name}_{model}: {min(values):.3f}")
    print(f"figure: {args.out}")


if __name__ == "__main__":
    main()
