"""Wall time and per-iteration cost breakdown of CHIME on the paper room; hierarchy vs truth.

    python benchmarks/paper_run.py [--iterations 5000] [--seeds 1] [--spec specs/paper-chime.yaml]

Times every call into the environment, the inverse models, the planner, the
interest models and the hierarchy update by wrapping those objects' methods,
then compares each seed's final hierarchy with the room's ground truth
(DESIGN §6). Ends with ``paper_run_5000_wall_s: X`` (for the default budget).
"""

from __future__ import annotations

import argparse
import time
from collections import defaultdict

from chime_core.engine.learner import Learner
from chime_core.registry import load_registry
from chime_core.spec import load_spec

# DESIGN §6: wheels → robot; robot → object1/2 (obstacle as context); object1/2 → r_spots (spot as context).
TRUE_POLICY_EDGES = {("wheels", "robot"), ("robot", "object1"), ("robot", "object2")}
REWARD_PARENTS = {"object1", "object2"}
LEGIT_EXTRA = {"object1_offset", "object2_offset", "obstacle_offset", "obstacle", "spot"}
DISTRACTOR_PREFIXES = ("noise_", "constant_", "distractor_")


def timed(obj, methods, bucket, totals):
    for name in methods:
        fn = getattr(obj, name)

        def wrapper(*a, __fn=fn, **k):
            t = time.perf_counter()
            try:
                return __fn(*a, **k)
            finally:
                totals[bucket] += time.perf_counter() - t

        setattr(obj, name, wrapper)


def compare(hierarchy) -> dict:
    edges = {(m.structure.policy, m.structure.outcome) for m in hierarchy.models.values()}
    spaces = {s for m in hierarchy.models.values() for s in (m.structure.policy, m.structure.outcome,
                                                            *(c.space for c in m.structure.contexts))}
    distractors = sorted(s for s in spaces if s.startswith(DISTRACTOR_PREFIXES))
    found = TRUE_POLICY_EDGES & edges
    reward = hierarchy.models.get("r_spots")
    reward_ok = reward is not None and reward.structure.policy in REWARD_PARENTS
    recall = (len(found) + reward_ok) / (len(TRUE_POLICY_EDGES) + 1)
    wrong = [e for e in edges if e not in TRUE_POLICY_EDGES and e[1] not in LEGIT_EXTRA
             and not (e[1] == "r_spots" and reward_ok)]
    precision = 1.0 - len(wrong) / max(len(edges), 1)
    return {"recall": recall, "precision": precision, "distractors": distractors, "wrong": sorted(wrong),
            "exact": recall == 1.0 and not wrong and not distractors}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--spec", default="specs/paper-chime.yaml")
    ap.add_argument("--iterations", type=int, default=5000)
    ap.add_argument("--seeds", type=int, default=1)
    args = ap.parse_args()
    registry = load_registry()
    walls = []
    for seed in range(args.seeds):
        spec = load_spec(args.spec, registry, [f"iterations={args.iterations}", f"seed={seed}"])
        totals: dict[str, float] = defaultdict(float)
        learner = Learner(spec, registry)
        timed(learner.env, ["step", "observe"], "environment", totals)
        timed(learner.executor.planner, ["plan"], "planning", totals)
        timed(learner.updater, ["update"], "hierarchy_update", totals)
        original_build = learner.build_model

        def build(*a, **k):
            model = original_build(*a, **k)
            timed(model.inverse, ["add", "predict", "forward"], "inverse_models", totals)
            timed(model.interest, ["sample", "update"], "interest", totals)
            return model

        learner.build_model = build
        t0 = time.perf_counter()
        learner.run()
        wall = time.perf_counter() - t0
        walls.append(wall)
        result = compare(learner.hierarchy)
        # inverse-model time spent inside planning is counted in both; report it as measured.
        print(f"seed {seed}: wall {wall:.1f} s, {1000 * wall / learner.iteration:.2f} ms/iteration")
        for bucket in ("environment", "inverse_models", "planning", "interest", "hierarchy_update"):
            print(f"  {bucket:17s} {1000 * totals[bucket] / learner.iteration:7.3f} ms/iteration")
        for name, m in sorted(learner.hierarchy.models.items()):
            print(f"  model {m.structure.label:70s} created {m.created_at:5d}  competence {m.recent_competence:.2f}")
        print(f"  recall {result['recall']:.2f} precision {result['precision']:.2f} "
              f"distractors {result['distractors']} wrong {result['wrong']} exact {result['exact']}")
    print(f"paper_run_{args.iterations}_wall_s: {sum(walls) / len(walls):.1f}")


if __name__ == "__main__":
    main()
