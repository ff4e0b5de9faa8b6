"""CHIME, flat SAGG-RIAC and random exploration on every world of the suite, with the default learner.

    python benchmarks/worlds.py [--seeds 10] [--worlds room,arm,...] [--workers 2] [--out runs/worlds]
                                [--iterations N] [--methods chime,sagg_riac,random]

The suite is ``specs/worlds/*.yaml``: one spec per world, which differ in
their environment and iteration budget only, so that every world meets the
same learner. Each world runs as an ablation (the machinery of ``chime
ablate``): its spec as the base, seeds 0 to N-1, and one variant per method:

* ``chime``: the spec as it is;
* ``sagg_riac``: flat SAGG-RIAC (policies from primitive spaces only, no
  context planning, no chained search, no curiosity);
* ``random``: random motor babbling (random primitive commands only; the
  hierarchy update still watches the data).

Each run is scored once by its world's testbench at the end of its budget
(``evaluation.every`` set to the budget). Finished runs in ``--out`` are
reused, so an interrupted benchmark continues where it stopped. Per world
and method the script prints the seeds whose final hierarchy is exact, the
median iteration of discovery over them, the seeds that used a distractor,
and the lowest final test competence of a true model (a missing model
scores 0); it ends with one line per world for CHIME::

    world_exact_<name>: K/N
    world_discovery_median_<name>: X
"""

from __future__ import annotations

import argparse
import statistics
import sys
from pathlib import Path
from typing import Any

# ruff: noqa: E402 - the imports below come after the pinning, which must precede numpy
from chime_core.portable_simd import pin_numpy_simd

pin_numpy_simd()  # before numpy loads: one floating-point code path on every CPU

# isort: split
import json

from chime_core.experiment.ablation import AblationSpec, expand
from chime_core.experiment.pool import run_jobs
from chime_core.experiment.run_folder import AblationFolder, RunFolder
from chime_core.experiment.summary import write_summary
from chime_core.registry import load_registry
from chime_core.spec import load_spec_file, validate_spec

WORLDS = Path(__file__).resolve().parents[1] / "specs" / "worlds"

#: What turns a world's spec into each method (the KEY=VALUE syntax of ``chime run --set``).
METHODS: dict[str, list[str]] = {
    "chime": [],
    "sagg_riac": ["learner.hierarchy.policies=primitive", "learner.execution.learning.contexts.planning=false",
                  "learner.execution.testing.contexts.planning=false", "learner.execution.learning.chain.enabled=false",
                  "learner.curiosity=0"],
    "random": ["interest.type=random", "learner.p_random=1.0", "learner.random_spaces=primitive",
               "learner.curiosity=0"],
}


def world_specs() -> dict[str, Path]:
    """The suite: world name (the file's stem, ``-`` as ``_``) -> its spec."""
    return {path.stem.replace("-", "_"): path for path in sorted(WORLDS.glob("*.yaml"))}


def run_world(name: str, spec_path: Path, seeds: int, methods: list[str], out: Path, workers: int,
              iterations: int | None, registry: Any) -> dict[str, list[dict[str, Any]]]:
    """Run (or reuse) every method x seed of one world; each run's ``summary.json`` per method."""
    base = load_spec_file(spec_path)
    if iterations is not None:
        base["iterations"] = iterations
    budget = int(validate_spec(base, registry, source=str(spec_path)).iterations)
    ablation = AblationSpec(name=f"world-{name}", base=base, overrides=[f"evaluation.every={budget}"],
                            seeds=list(range(seeds)), variants={m: METHODS[m] for m in methods})
    folder = out / name
    jobs = expand(ablation, base, registry, folder)
    run_jobs(jobs, "local", workers, progress=True)
    write_summary(AblationFolder(folder).summary.path, ablation.name, jobs, methods)
    results: dict[str, list[dict[str, Any]]] = {m: [] for m in methods}
    for job in jobs:
        summary = RunFolder(Path(job.run_dir)).summary
        if summary.exists():
            results[job.variant].append(json.loads(summary.read_text()))
    return results


def _lowest_competence(summary: dict[str, Any]) -> float | None:
    """The lowest final test competence of a true model (0 for a missing one), or None without a testbench."""
    evaluation = summary.get("evaluation") or {}
    truth = summary.get("truth") or {}
    tested = evaluation.get("models") or {}
    outcomes = [e["outcome"] for e in truth.get("edges", [])] or list(tested)
    if not tested or not outcomes:
        return None
    return min(float(tested[o]["competence"]) if tested.get(o, {}).get("present") else 0.0 for o in outcomes)


def method_row(runs: list[dict[str, Any]]) -> dict[str, Any]:
    """Exact seeds, discovery median, seeds that used a distractor, the lowest final test competence."""
    truths = [r.get("truth") or {} for r in runs]
    exact = sum(bool(t.get("exact")) for t in truths)
    found = [t["discovered_at"] for t in truths if t.get("exact") and t.get("discovered_at") is not None]
    lowest = [c for c in (_lowest_competence(r) for r in runs) if c is not None]
    return {
        "runs": len(runs),
        "exact": exact,
        "discovery_median": statistics.median(found) if found else None,
        "with_distractor": sum(bool(t.get("distractors")) for t in truths),
        "lowest_competence": min(lowest) if lowest else None,
    }


def _cell(value: Any, fmt: str = "{}") -> str:
    return "-" if value is None else fmt.format(value)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seeds", type=int, default=10, help="seeds 0..N-1 per world and method (default 10)")
    parser.add_argument("--worlds", default=None, help="comma-separated world names (default: every spec of "
                        "specs/worlds)")
    parser.add_argument("--methods", default=",".join(METHODS), help="comma-separated methods (default: all)")
    parser.add_argument("--workers", type=int, default=2, help="runs at once (default 2)")
    parser.add_argument("--out", type=Path, default=Path("runs/worlds"), help="folder of the runs (default "
                        "runs/worlds); finished runs there are reused")
    parser.add_argument("--iterations", type=int, default=None, help="every world's budget (default: its spec's)")
    args = parser.parse_args(argv)
    suite = world_specs()
    names = list(suite) if args.worlds is None else [w.strip().replace("-", "_") for w in args.worlds.split(",")]
    unknown = [w for w in names if w not in suite]
    methods = [m.strip() for m in args.methods.split(",")]
    bad = [m for m in methods if m not in METHODS]
    if unknown or bad:
        what = (f"unknown world(s) {', '.join(unknown)}; the suite: {', '.join(suite)}" if unknown else
                f"unknown method(s) {', '.join(bad)}; valid: {', '.join(METHODS)}")
        print(f"worlds.py: {what}", file=sys.stderr)
        return 2
    registry = load_registry()
    rows: dict[str, dict[str, dict[str, Any]]] = {}
    for name in names:
        results = run_world(name, suite[name], args.seeds, methods, args.out, args.workers, args.iterations, registry)
        rows[name] = {m: method_row(results[m]) for m in methods}
    print()
    print(f"{'world':<14s} {'method':<10s} {'exact':>7s} {'discovery median':>17s} {'with distractor':>16s} "
          f"{'lowest test competence':>23s}")
    for name, by_method in rows.items():
        for method, row in by_method.items():
            print(f"{name:<14s} {method:<10s} {row['exact']:>3d}/{row['runs']:<3d} "
                  f"{_cell(row['discovery_median'], '{:.0f}'):>17s} {row['with_distractor']:>12d}/{row['runs']:<3d} "
                  f"{_cell(row['lowest_competence'], '{:.2f}'):>23s}")
    print()
    for name, by_method in rows.items():
        row = by_method.get("chime")
        if row is None:
            continue
        print(f"world_exact_{name}: {row['exact']}/{row['runs']}")
        print(f"world_discovery_median_{name}: {_cell(row['discovery_median'], '{:.0f}')}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
