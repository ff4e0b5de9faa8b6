"""Wall time of one ablation on a local process pool (1 and 2 workers) and on a Dask LocalCluster.

Run: ``python benchmarks/bench_ablation.py [--iterations N] [--seeds K]``.
The ablation is specs/ablations/ablation-paper.yaml's four variants (chime, sagg_riac,
rrt, gp) × 5 seeds on the paper room, shortened to a few seconds per run and
without evaluation, each configuration in a fresh temporary folder. The
speed-up is the 1-worker pool's time over the 2-worker time; it is bounded by
the number of free cores and by the longest runs (the gp variant's) that
finish last. Runs are bit-identical across executors, which the script
checks. Because the machine may be shared, the script also measures how much
two processes of plain Python gain over one at that moment.
"""

from __future__ import annotations

import argparse
import csv
import tempfile
import time
from pathlib import Path

from chime_core.experiment.ablation import expand, load_ablation
from chime_core.experiment.pool import run_jobs
from chime_core.experiment.run_folder import AblationFolder
from chime_core.experiment.summary import write_summary
from chime_core.registry import load_registry

SPEC = Path(__file__).resolve().parents[1] / "specs" / "ablations" / "ablation-paper.yaml"


def _metrics(csv_path: Path) -> list[tuple]:
    with open(csv_path, newline="") as handle:
        return sorted((r["variant"], r["seed"], r["metric"], r["value"]) for r in csv.DictReader(handle)
                      if r["metric"] != "wall_s")


def _burn(n: int) -> float:
    started, total = time.perf_counter(), 0
    for i in range(n):
        total += i
    return time.perf_counter() - started


def machine_parallelism() -> float:
    """Speed-up of 2 processes over 1 on pure-Python work right now: what 2 workers can hope for
    on a machine shared with other jobs (2.0 on two idle cores)."""
    from concurrent.futures import ProcessPoolExecutor

    walls = []
    for workers in (1, 2):
        started = time.perf_counter()
        with ProcessPoolExecutor(workers) as pool:
            list(pool.map(_burn, [5_000_000] * 4))
        walls.append(time.perf_counter() - started)
    return walls[0] / walls[1]


def timed(executor: str, workers: int, iterations: int, seeds: int) -> tuple[float, list[tuple], list[float]]:
    ablation, base, _ = load_ablation(SPEC)
    ablation = ablation.model_copy(update={
        "overrides": [*ablation.overrides, f"iterations={iterations}", "evaluation.every=0"],
        "seeds": ablation.seeds.model_copy(update={"count": seeds}),
    })
    with tempfile.TemporaryDirectory() as folder:
        jobs = expand(ablation, base, load_registry(), folder)
        started = time.perf_counter()
        results = run_jobs(jobs, executor, workers, progress=False)
        wall = time.perf_counter() - started
        failed = [r for r in results if r["status"] != "finished"]
        assert not failed, failed
        summary = AblationFolder(folder).summary
        write_summary(summary.path, ablation.name, jobs, list(ablation.variants), plots=False)
        return wall, _metrics(summary.table), [r["wall_s"] for r in results]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--iterations", type=int, default=600)
    parser.add_argument("--seeds", type=int, default=5)
    args = parser.parse_args()
    figures, reference = {}, None
    before = machine_parallelism()
    for name, executor, workers in [("local_1_worker", "local", 1), ("local_2_workers", "local", 2),
                                    ("dask_2_workers", "dask", 2)]:
        wall, metrics, runs = timed(executor, workers, args.iterations, args.seeds)
        if reference is None:
            reference = metrics
            print(f"{len(runs)} runs of {args.iterations} iterations: {sum(runs):.1f} s of runs in total, "
                  f"mean {sum(runs) / len(runs):.1f} s, longest {max(runs):.1f} s")
        assert metrics == reference, f"{name}: results differ from the 1-worker pool's"
        figures[name] = wall
        print(f"{name}: {wall:.1f} s")
    print("results identical on every executor: yes")
    print(f"machine_parallelism_2_procs: {before:.2f} before, {machine_parallelism():.2f} after "
          "(pure-Python speed-up of 2 processes; 2.00 on two idle cores)")
    print(f"wall_local_1_worker: {figures['local_1_worker']:.1f} s")
    print(f"wall_local_2_workers: {figures['local_2_workers']:.1f} s")
    print(f"wall_dask_2_workers: {figures['dask_2_workers']:.1f} s")
    print(f"speedup_local_2_workers: {figures['local_1_worker'] / figures['local_2_workers']:.2f}")
    print(f"speedup_dask_2_workers: {figures['local_1_worker'] / figures['dask_2_workers']:.2f}")


if __name__ == "__main__":
    main()
