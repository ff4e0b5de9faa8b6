"""Reproduce the paper's claims (§IV, Fig. 4) on the benchmark room: CHIME vs SAGG-RIAC, and adaptation.

    python benchmarks/reproduce_paper.py [--seeds 10] [--iterations 5000] [--workers 2] [--out runs/reproduce]
                                         [--adaptation-seeds 3] [--figures docs/img/results]

Runs every seed of ``specs/paper-chime.yaml`` and ``specs/paper-sagg-riac.yaml``
through ``chime run``'s own runner (one run folder each, testbench scored every
``evaluation.every`` iterations), then an adaptation run per seed in which
object 1 is taken out of the room and later put back (the room's world-change
schedule), its testbench cases starting from the run's world as it is
(``evaluation.start=current``) so that the absence shows. Prints, seed by seed, the hierarchy against the room's ground truth
(DESIGN §6), the first iteration of full discovery, the final testbench
competence of every ground-truth model and what SAGG-RIAC learned; then the
adaptation figures; and ends with the headline lines::

    exact_hierarchy: K/N
    iterations_to_discovery_median: X
    iterations_to_discovery_var: X
    min_final_competence: X
    sagg_riac_models_learned: X

Finished run folders are reused (delete ``--out`` to start again), so an
interrupted reproduction continues where it stopped.
"""

from __future__ import annotations

import argparse
import json
import statistics
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from chime_core.experiment.hierarchy_metrics import compare, first_full_discovery
from chime_core.interfaces import ground_truth_of
from chime_core.registry import load_registry
from chime_core.spec import load_spec

SPECS = {"chime": "specs/paper-chime.yaml", "sagg_riac": "specs/paper-sagg-riac.yaml"}
REMOVED_AT, ADDED_AT = 3000, 3500  # adaptation: object 1 leaves the room, then comes back
LEARNED = 0.2  # testbench competence from which a model counts as learned (CHIME's objects: 0.3-0.5)


def _run(job: tuple[str, list[str], str]) -> str:
    """One run in a worker process (the worker builds its own registry)."""
    spec_path, overrides, folder = job
    from chime_core.experiment.runner import run_from_spec

    if (Path(folder) / "summary.json").exists():
        return folder
    if Path(folder).exists():  # an unfinished folder from an interrupted reproduction
        import shutil

        shutil.rmtree(folder)
    registry = load_registry()
    run_from_spec(load_spec(spec_path, registry, overrides), registry, Path(folder), progress=False)
    return folder


def _read(folder: str) -> dict:
    root = Path(folder)
    summary = json.loads((root / "summary.json").read_text())
    evaluations = [json.loads(line) for line in (root / "evaluation.jsonl").read_text().splitlines() if line]
    return {"summary": summary, "evaluations": evaluations}


def _final_competence(run: dict, outcomes) -> dict[str, float]:
    last = run["evaluations"][-1]["models"] if run["evaluations"] else {}
    return {o: float(last.get(o, {}).get("competence", 0.0)) for o in outcomes}


def _running(folder: str, outcome: str) -> list[tuple[int, float]]:
    """The model's competence on its own recent goals, in the world as it is (metrics.jsonl)."""
    out = []
    for line in (Path(folder) / "metrics.jsonl").read_text().splitlines():
        record = json.loads(line)
        model = record["models"].get(outcome)
        out.append((record["iteration"], model["competence"] if model else 0.0))
    return out


def _running_recovery(curve: list[tuple[int, float]]) -> tuple[float, float, int | None]:
    """Running competence before removal, while removed, and iterations after the return to get
    back to 90 % of the level before removal."""
    before = [c for i, c in curve if REMOVED_AT - 500 <= i <= REMOVED_AT]
    during = [c for i, c in curve if ADDED_AT - 250 <= i <= ADDED_AT]
    level = sum(before) / len(before) if before else 0.0
    for i, c in curve:
        if i > ADDED_AT and c >= 0.9 * level:
            return level, (sum(during) / len(during) if during else 0.0), i - ADDED_AT
    return level, (sum(during) / len(during) if during else 0.0), None


def _adaptation_figure(folders: list[str], path: Path) -> None:
    """Running and testbench competence of object1 over the adaptation runs, the absence shaded."""
    import io

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from chime_core.experiment.atomic import write_bytes_atomic

    fig, axes = plt.subplots(1, 2, figsize=(12, 4.2), sharey=True)
    for k, folder in enumerate(folders):
        run = _read(folder)
        curve = _running(folder, "object1")
        tests = [(e["iteration"], e["models"].get("object1", {}).get("competence", 0.0)) for e in run["evaluations"]]
        colour = f"C{k}"
        axes[0].plot(*zip(*curve), color=colour, lw=1.2, label=f"seed {k}")
        axes[1].plot(*zip(*tests), color=colour, lw=1.2, marker=".", label=f"seed {k}")
    for ax, title in zip(axes, ("object1: competence on its own goals (the world as it is)",
                                "object1: testbench competence (cases start from the run's world)")):
        ax.axvspan(REMOVED_AT, ADDED_AT, color="0.85", zorder=0, label="object1 out of the room")
        ax.set_title(title, fontsize=10)
        ax.set_ylim(-0.02, 1.0)
        ax.set_xlabel("iteration")
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("competence")
    axes[0].legend(fontsize=8, loc="upper left")
    fig.tight_layout()
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=110)
    plt.close(fig)
    write_bytes_atomic(path, buffer.getvalue())


def _recovery(run: dict, outcome: str) -> tuple[float, float, int | None]:
    """Competence before removal, right after the return, and iterations after the return to get
    back to 90 % of the level before removal (None if it never does within the run)."""
    ev = [(e["iteration"], e["models"].get(outcome, {}).get("competence", 0.0)) for e in run["evaluations"]]
    before = [c for i, c in ev if REMOVED_AT - 1000 <= i <= REMOVED_AT]
    level = max(before) if before else 0.0
    after = [(i, c) for i, c in ev if i > ADDED_AT]
    first_after = after[0][1] if after else 0.0
    for i, c in after:
        if c >= 0.9 * level:
            return level, first_after, i - ADDED_AT
    return level, first_after, None


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=10)
    ap.add_argument("--iterations", type=int, default=5000)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--out", default="runs/reproduce")
    ap.add_argument("--adaptation-seeds", type=int, default=3)
    ap.add_argument("--figures", default=None, help="folder for adaptation.png (e.g. docs/img/results)")
    args = ap.parse_args()

    registry = load_registry()
    truth = ground_truth_of(registry.build("environment", "room", load_spec(SPECS["chime"], registry).environment))
    out = Path(args.out)
    common = [f"iterations={args.iterations}"]
    jobs = [(SPECS[v], [*common, f"seed={s}"], str(out / f"{v}-seed{s}")) for v in SPECS for s in range(args.seeds)]
    changes = json.dumps([{"at": REMOVED_AT, "action": "remove", "target": "object1"},
                          {"at": ADDED_AT, "action": "add", "target": "object1"}])
    adaptation_iterations = max(args.iterations, ADDED_AT + 2000)
    jobs += [(SPECS["chime"], [f"iterations={adaptation_iterations}", f"seed={s}", f"environment.changes={changes}",
                               "evaluation.every=250", "evaluation.start=current"], str(out / f"adaptation-seed{s}"))
             for s in range(args.adaptation_seeds)]
    with ProcessPoolExecutor(max_workers=args.workers) as pool:
        for done, folder in enumerate(pool.map(_run, jobs), 1):
            print(f"[{done}/{len(jobs)}] {folder}", flush=True)

    print("\nCHIME on the paper room, seed by seed (testbench competence at the end):")
    exact, discovery, minima = 0, [], []
    outcomes = truth.outcomes
    for s in range(args.seeds):
        run = _read(str(out / f"chime-seed{s}"))
        score = compare(run["summary"]["models"], truth)
        first = first_full_discovery(run["summary"]["events"], truth)
        final = _final_competence(run, outcomes)
        exact += bool(score["exact"])
        if first is not None:
            discovery.append(first)
        minima.append(min(final.values()))
        comp = "  ".join(f"{o} {c:.2f}" for o, c in final.items())
        print(f"  seed {s}: recall {score['recall']:.2f} precision {score['precision']:.2f} "
              f"exact {score['exact']} full discovery at {first}  distractors {score['distractors'] or 'none'}  "
              f"| {comp}")
        if score["wrong"]:
            print(f"          wrong edges: {score['wrong']}")
    print(f"\nSAGG-RIAC (flat: primitive policies only); a model counts as learned at testbench "
          f"competence >= {LEARNED}:")
    sagg_counts = []
    for s in range(args.seeds):
        run = _read(str(out / f"sagg_riac-seed{s}"))
        final = _final_competence(run, outcomes)
        models = run["summary"]["models"]
        learned = sorted(o for o, c in final.items() if c >= LEARNED)
        sagg_counts.append(len(learned))
        tested = "  ".join(f"{o} {c:.2f}" for o, c in final.items())
        print(f"  seed {s}: learned {learned or 'none'} | {tested} | models {sorted(models)}")

    print(f"\nAdaptation: object1 removed at {REMOVED_AT}, added back at {ADDED_AT} (testbench every 250):")
    recoveries = []
    for s in range(args.adaptation_seeds):
        folder = str(out / f"adaptation-seed{s}")
        run = _read(folder)
        level, during, recover = _running_recovery(_running(folder, "object1"))
        recoveries.append(recover)
        t_level, right_after, t_recover = _recovery(run, "object1")
        curve = " ".join(f"{e['iteration']}:{e['models'].get('object1', {}).get('competence', 0):.2f}"
                         for e in run["evaluations"] if REMOVED_AT - 500 <= e["iteration"])
        print(f"  seed {s}: own goals: competence {level:.2f} before removal, {during:.2f} while out, "
              f"back to 90 % {recover} iterations after the return")
        print(f"          testbench (from the run's world): {t_level:.2f} before, {right_after:.2f} first after the "
              f"return, back to 90 % after {t_recover}: {curve}")
        changes = [f"{e['iteration']} {e['action']} {e['model']}" for e in run["summary"]["events"]
                   if e["outcome"] == "object1" and REMOVED_AT <= e["iteration"] <= ADDED_AT + 1000]
        print(f"          object1 model changes meanwhile: {changes or 'none'}")
    if args.figures:
        Path(args.figures).mkdir(parents=True, exist_ok=True)
        _adaptation_figure([str(out / f"adaptation-seed{s}") for s in range(args.adaptation_seeds)],
                           Path(args.figures) / "adaptation.png")
        print(f"  figure: {Path(args.figures) / 'adaptation.png'}")

    median = statistics.median(discovery) if discovery else float("nan")
    var = statistics.pvariance(discovery) if len(discovery) > 1 else float("nan")
    print(f"\nexact_hierarchy: {exact}/{args.seeds}")
    print(f"iterations_to_discovery_median: {median}")
    print(f"iterations_to_discovery_var: {var}")
    print(f"min_final_competence: {min(minima):.3f}")
    print(f"sagg_riac_models_learned: {max(sagg_counts) if sagg_counts else 0}")
    recovered = [r for r in recoveries if r is not None]
    print(f"adaptation_recovered: {len(recovered)}/{len(recoveries)}")
    if recovered:
        print(f"adaptation_iterations_to_recover_median: {statistics.median(recovered)}")


if __name__ == "__main__":
    main()
