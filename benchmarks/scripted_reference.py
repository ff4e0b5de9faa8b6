"""What a hand-written pusher scores on the testbench's object cases: a reference for the learned skill.

    python benchmarks/scripted_reference.py [--spec specs/paper-chime.yaml] [--budgets 10,20,60]
                                            [--tolerance 4.0] [--goals 20]

The paper spec's testbench asks each object for a push of 20–50 cm from
fixed start states, within 10 primitives (one reset period of the room),
and scores the fraction of the asked change achieved. This runs the same
cases (the same ``evaluation.seed``, the testbench's own room) with the
room's scripted pusher (``chime_plugins_pymunk/scripted.py``: it knows the
kinematics, drives behind the object, turns, pushes; no learning) instead
of a learned hierarchy, with each budget of ``--budgets`` and the room's
resets switched off for budgets beyond its period, and scores it with the
spec's competence measure. It says how much of the learned skill's
shortfall the budget itself explains. Ends with one line per object and
budget, e.g. ``scripted_object1_competence_10: 0.71``.
"""

from __future__ import annotations

import argparse

import chime_core  # noqa: F401, I001 - first, so numpy runs one SIMD code path on every CPU
import numpy as np

from chime_core.engine.learner import Learner
from chime_core.registry import load_registry
from chime_core.spec import load_spec
from chime_plugins_pymunk.scripted import push_commands

OBJECTS = ("object1", "object2")


class _LastObservation:
    """The room, remembering what its last step observed: a case ending on the room's periodic reset is
    judged on where it got before the reset, as the testbench judges a learned pursuit."""

    def __init__(self, env):
        self.env, self.params = env, env.params
        self.last = env.observe()

    def observe(self) -> np.ndarray:
        return self.env.observe()

    def step(self, primitive: str, value: np.ndarray) -> np.ndarray:
        self.last = self.env.step(primitive, value)
        return self.last


def score_cases(spec_path: str, budget: int, tolerance: float, goals: int) -> dict[str, list[float]]:
    """Competence of the scripted pusher on every object case of the spec's testbench, per object."""
    registry = load_registry()
    overrides = [f"evaluation.goals={goals}", f"evaluation.step_budget={budget}"]
    if budget > 10:
        overrides.append("evaluation.environment={reset_every: 0}")
    spec = load_spec(spec_path, registry, overrides)
    learner = Learner(spec, registry)
    bench, layout = learner.testbench, learner.layout
    env = bench.env
    scores: dict[str, list[float]] = {}
    for outcome in OBJECTS:
        slot = layout.by_name[outcome]
        space = slot.space
        for case in bench.cases(outcome):
            env.set_state(case.state)
            start = layout.normalise_observation(env.observe())[slot.columns]
            goal_xy = space.lows + case.goal * space.range
            recording = _LastObservation(env)
            for _ in push_commands(recording, int(outcome[-1]) - 1, tuple(goal_xy), budget, tolerance):
                pass  # exhausting the generator executes at most ``budget`` primitives
            reached = layout.normalise_observation(recording.last)[slot.columns]
            value = bench.competence.goal_competence(case.goal - start, reached - start)
            scores.setdefault(outcome, []).append(float(np.clip(value, 0.0, 1.0)))
    return scores


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--spec", default="specs/paper-chime.yaml")
    ap.add_argument("--budgets", default="10,20,60", help="comma-separated primitives per case")
    ap.add_argument("--tolerance", type=float, default=4.0, help="cm from the goal at which the pusher stops")
    ap.add_argument("--goals", type=int, default=20, help="cases per object (the spec's evaluation.goals: 20)")
    args = ap.parse_args()
    budgets = [int(b) for b in args.budgets.split(",")]
    results = {b: score_cases(args.spec, b, args.tolerance, args.goals) for b in budgets}
    for b in budgets:
        for outcome, values in results[b].items():
            print(f"{outcome}, {b} primitives: mean {np.mean(values):.3f}, {sum(v >= 0.8 for v in values)} of "
                  f"{len(values)} cases at 0.8 or more; " + " ".join(f"{v:.2f}" for v in values))
    print()
    for b in budgets:
        for outcome, values in results[b].items():
            print(f"scripted_{outcome}_competence_{b}: {np.mean(values):.3f}")


if __name__ == "__main__":
    main()
