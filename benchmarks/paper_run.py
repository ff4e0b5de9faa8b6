"""What a paper run costs: learning and evaluation apart, where learning's time goes, how fast the CLI starts.

    python benchmarks/paper_run.py [--iterations 5000] [--seeds 1] [--spec specs/paper-chime.yaml]
                                   [--workers 1] [--no-cli]

For each seed the spec's learner runs its budget without a testbench
(``evaluation.every=0``, as what is learned does not depend on it), in chunks
of ``CHUNK`` iterations so that the cost per iteration can be read at any point
of the run; every call into the environment, the inverse models, the planner,
the interest models and the hierarchy update is timed by wrapping those
objects' methods (inverse-model time spent inside planning counts in both), and
each bucket's cost per iteration is given over the whole run and over the
windows ending at 1,000 iterations and at the end (what grows as H and D grow),
with the forward rows the inverse models are asked per iteration and what each
costs (whether a larger index or more rollouts make the growth).
Then the spec's own testbench scores the learner once, at the end of its
budget, on ``--workers`` processes; the final hierarchy is compared with the
environment's ground truth. Last, ``chime validate SPEC`` is timed as a
subprocess (the median of ``CLI_REPEATS``).

Ends with one line per figure (means over the seeds)::

    paper_learn_5000_s: X            learning wall time
    ms_per_iteration_at_1000: X      over the WINDOW iterations ending there
    ms_per_iteration_at_5000: X
    testbench_evaluation_s: X        one evaluation of the spec's testbench at the end
    learner_to_physics_ratio: X      learning time outside the environment / time inside it
    cli_startup_s: X                 `chime validate SPEC`
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import time
from collections import defaultdict
from pathlib import Path

# ruff: noqa: E402 - the imports below come after the pinning, which must precede numpy
from chime_core.portable_simd import pin_numpy_simd

pin_numpy_simd()  # before numpy loads: one floating-point code path on every CPU

# isort: split
from chime_core.experiment.compose import build_learner, build_testbench
from chime_core.experiment.hierarchy_metrics import compare, first_full_discovery
from chime_core.interfaces import ground_truth_of
from chime_core.registry import load_registry
from chime_core.spec import load_spec

CHUNK = 100  # iterations between two readings of the clock
WINDOW = 500  # iterations the cost per iteration at a point is averaged over (hierarchy updates are periodic)
CLI_REPEATS = 5  # `chime validate` runs timed; the median is reported
BUCKETS = ("environment", "inverse_models", "planning", "interest", "hierarchy_update")


WRAPPED: list[tuple[object, str]] = []  # (object, method) pairs timed, unwrapped before the testbench pickles them


def timed(obj, methods, buckets, totals, rows=None):
    """Time ``obj``'s ``methods`` into ``totals[bucket]`` for each of ``buckets`` (one name or several), by
    instance attributes that shadow them; with ``rows``, also count into ``totals[rows]`` the rows of the
    batch each call is given first."""
    buckets = (buckets,) if isinstance(buckets, str) else tuple(buckets)
    for name in methods:
        fn = getattr(obj, name)

        def wrapper(*a, __fn=fn, **k):
            t = time.perf_counter()
            try:
                return __fn(*a, **k)
            finally:
                spent = time.perf_counter() - t
                for bucket in buckets:
                    totals[bucket] += spent
                if rows is not None:
                    totals[rows] += len(a[0])

        setattr(obj, name, wrapper)
        WRAPPED.append((obj, name))


def untimed() -> None:
    """Remove every timing wrapper: the testbench pickles the models, and a local function does not pickle."""
    while WRAPPED:
        obj, name = WRAPPED.pop()
        vars(obj).pop(name, None)


def timed_builder(build_model, totals):
    """``build_model`` wrapped so that each model it builds has its inverse model and interest model timed."""

    def build(*a, **k):
        model = build_model(*a, **k)
        timed(model.inverse, ["add", "predict"], "inverse_models", totals)
        # the forward rows asked and their cost: whether the inverse models' cost per iteration grows because
        # each row costs more (a larger index) or because more rows are asked (more models to roll out)
        timed(model.inverse, ["forward"], ("inverse_models", "forward_s"), totals, rows="forward_rows")
        timed(model.interest, ["sample", "update"], "interest", totals)
        return model

    return build


def ms_per_iteration_at(clock: dict[int, float], at: int) -> float | None:
    """Mean ms per iteration over the ``WINDOW`` iterations ending at ``at`` (None if the run is shorter)."""
    start = at - WINDOW
    if at not in clock or start not in clock:
        return None
    return 1000 * (clock[at] - clock[start]) / WINDOW


def bucket_ms_at(parts: dict[int, dict[str, float]], at: int) -> dict[str, float]:
    """Mean ms per iteration of each bucket over the ``WINDOW`` iterations ending at ``at`` (empty if shorter)."""
    start = at - WINDOW
    if at not in parts or start not in parts:
        return {}
    return {b: 1000 * (parts[at].get(b, 0.0) - parts[start].get(b, 0.0)) / WINDOW for b in BUCKETS}


def learn(spec_path: str, iterations: int, seed: int, registry):
    """The learner after its budget, the clock at every chunk, the time per bucket, and the time per bucket
    so far at every chunk."""
    spec = load_spec(spec_path, registry, [f"iterations={iterations}", f"seed={seed}", "evaluation.every=0"])
    totals: dict[str, float] = defaultdict(float)
    learner = build_learner(spec, registry)
    timed(learner.env, ["step", "observe"], "environment", totals)
    timed(learner.executor.planner, ["plan"], "planning", totals)
    timed(learner.updater, ["update"], "hierarchy_update", totals)
    learner.build_model = timed_builder(learner.build_model, totals)
    clock = {0: 0.0}
    parts = {0: dict(totals)}  # the time per bucket so far, at every reading of the clock
    t0 = time.perf_counter()
    while learner.iteration < iterations:
        learner.run(until=(learner.iteration // CHUNK + 1) * CHUNK)
        clock[learner.iteration] = time.perf_counter() - t0
        parts[learner.iteration] = dict(totals)
    return learner, clock, totals, parts


def evaluate_once(spec_path: str, seed: int, registry, learner, workers: int) -> tuple[dict, float]:
    """One evaluation of the spec's own testbench on ``learner`` as it is, and its wall time."""
    spec = load_spec(spec_path, registry, [f"seed={seed}", f"evaluation.workers={workers}"])
    testbench = build_testbench(spec, registry, learner.layout, learner.competence)
    untimed()
    t0 = time.perf_counter()
    record, _ = learner.score(testbench)
    return record, time.perf_counter() - t0


def cli_startup(spec_path: str) -> float:
    """Median wall time of ``chime validate SPEC`` as a fresh process."""
    chime = Path(sys.executable).with_name("chime")
    times = []
    for _ in range(CLI_REPEATS):
        t0 = time.perf_counter()
        subprocess.run([str(chime), "validate", spec_path], check=True, capture_output=True)
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def forward_rows_at(parts: dict[int, dict[str, float]], at: int) -> tuple[float, float] | None:
    """Forward rows asked per iteration and µs per row over the ``WINDOW`` iterations ending at ``at``."""
    start = at - WINDOW
    if at not in parts or start not in parts:
        return None
    rows = parts[at].get("forward_rows", 0.0) - parts[start].get("forward_rows", 0.0)
    spent = parts[at].get("forward_s", 0.0) - parts[start].get("forward_s", 0.0)
    return rows / WINDOW, 1e6 * spent / rows if rows else 0.0


def report_seed(seed: int, learner, clock, totals, parts, record, evaluation_s) -> None:
    wall = clock[learner.iteration]
    truth = ground_truth_of(learner.env)
    print(f"seed {seed}: learning {wall:.1f} s, {1000 * wall / learner.iteration:.2f} ms/iteration; "
          f"testbench {evaluation_s:.1f} s")
    windows = {at: bucket_ms_at(parts, at) for at in (1000, learner.iteration)}
    heads = "".join(f"  at {at:5d}" for at, ms in windows.items() if ms)
    print(f"  {'ms/iteration':17s}    whole run{heads}")
    for bucket in BUCKETS:
        cells = "".join(f"  {ms[bucket]:8.3f}" for ms in windows.values() if ms)
        print(f"  {bucket:17s} {1000 * totals[bucket] / learner.iteration:12.3f}{cells}")
    rows = [forward_rows_at(parts, at) for at in windows if windows[at]]
    whole_rows = totals["forward_rows"] / learner.iteration
    whole_us = 1e6 * totals["forward_s"] / totals["forward_rows"] if totals["forward_rows"] else 0.0
    print(f"  {'forward rows/it':17s} {whole_rows:12.1f}" + "".join(f"  {r[0]:8.1f}" for r in rows if r))
    print(f"  {'us/forward row':17s} {whole_us:12.2f}" + "".join(f"  {r[1]:8.2f}" for r in rows if r))
    for _name, m in sorted(learner.hierarchy.models.items()):
        tested = record["models"].get(m.structure.outcome, {}).get("competence")
        score = f"test {tested:.2f}" if tested is not None else f"practice {m.recent_competence:.2f}"
        print(f"  model {m.structure.label:70s} created {m.created_at:5d}  {score}")
    if truth is not None:
        result = compare([m.structure for m in learner.hierarchy.models.values()], truth)
        first = first_full_discovery([e.as_dict() for e in learner.events], truth)
        print(f"  recall {result['recall']:.2f} precision {result['precision']:.2f} "
              f"distractors {result['distractors']} wrong {result['wrong']} exact {result['exact']} "
              f"full discovery at {first}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--spec", default="specs/paper-chime.yaml")
    ap.add_argument("--iterations", type=int, default=5000)
    ap.add_argument("--seeds", type=int, default=1)
    ap.add_argument("--workers", type=int, default=1, help="processes of the testbench evaluation")
    ap.add_argument("--no-cli", action="store_true", help="do not time `chime validate`")
    args = ap.parse_args()
    registry = load_registry()
    figures: dict[str, list[float]] = defaultdict(list)
    for seed in range(args.seeds):
        learner, clock, totals, parts = learn(args.spec, args.iterations, seed, registry)
        record, evaluation_s = evaluate_once(args.spec, seed, registry, learner, args.workers)
        report_seed(seed, learner, clock, totals, parts, record, evaluation_s)
        wall = clock[learner.iteration]
        figures[f"paper_learn_{args.iterations}_s"].append(wall)
        for at in (1000, args.iterations):
            ms = ms_per_iteration_at(clock, at)
            if ms is not None:
                figures[f"ms_per_iteration_at_{at}"].append(ms)
        figures["testbench_evaluation_s"].append(evaluation_s)
        figures["learner_to_physics_ratio"].append((wall - totals["environment"]) / totals["environment"])
    if not args.no_cli:
        figures["cli_startup_s"].append(cli_startup(args.spec))
    for name, values in figures.items():
        print(f"{name}: {statistics.fmean(values):.3f}")


if __name__ == "__main__":
    main()
