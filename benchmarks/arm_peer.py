"""Flat SAGG-RIAC on the planar arm, side by side with explauto's, in the same run.

What is compared, seed by seed (``--seeds``, default 5):

* the arm: explauto's ``simple_arm`` at its 7 joints (``specs/arm-sagg-riac.yaml``):
  links in the ratio 1.5 (total length 1), joints in [-π/3, π/3], Gaussian
  noise of sd 0.02 on each observed hand coordinate, the observed hand held
  in the goal box [-1, 1]² (explauto bounds what its agent perceives to the
  same box, passed to it as its sensory bounds);
* the budget: the spec's iterations (2,000), one joint command each, for
  both learners;
* the learners: ours is the engine's :class:`Learner` on the spec (SAGG-RIAC
  region tree; a k-NN inverse model that fits a local linear map over the
  neighbours of the nearest example and solves it for the goal; its one
  model, hand <- joints, comes at the first hierarchy update, after random
  commands). Explauto 1.4.0's is its ``Agent`` with the interest model
  ``tree`` (its SAGG-RIAC) and the sensorimotor model ``nearest_neighbor``
  (the policy of the nearest stored outcome, with exploration noise while
  learning), both in their ``default`` configurations, run by
  ``benchmarks/explauto_arm.py`` in explauto's own interpreter;
* the time: the wall (and CPU) time of the learning loop only, without
  building, imports or evaluation;
* the error: a fixed bench of 200 reachable goals (the hands of uniformly
  random joint vectors, ``numpy.random.default_rng(2026)``), each tested
  single shot as explauto's ``Evaluation`` does: one inverse prediction
  without exploration noise, one command, the Euclidean distance from the
  goal to the observed hand (its own noise draw per goal); also to the true
  hand. Ours writes nothing to the learner (the arm's snapshot is restored
  afterwards).

The closing lines are ``arm_time_ratio_vs_explauto`` (our mean learning
wall time over the seeds / explauto's) and ``arm_error_ratio_vs_explauto``
(our mean observed error / explauto's). Explauto's seeds seed numpy's global
generator (all it draws from), ours the spec: equal seeds are independent
runs of each, not the same runs.

The first seed also gets the detailed table of earlier versions: the engine's
model asked directly and through shooting, and the same rows fed to a fresh
inverse model as an absolute ``hand <- joints`` map (the engine's data
convention makes the outcome the change of the hand over the iteration and
the context the hand before it, while the arm's hand depends on the command
only); and the cost per iteration on 3 joints.

Explauto is found through ``--explauto-python PATH`` or the environment
variable ``CHIME_EXPLAUTO_PYTHON``; without it, or when it does not start,
the script says how to install it and prints our lines only.

    /work/venv/bin/python benchmarks/arm_peer.py [--explauto-python PATH] [--seeds N] [--set KEY=VALUE ...]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

# ruff: noqa: E402 - the imports below come after the pinning, which must precede numpy
from chime_core.portable_simd import pin_numpy_simd

pin_numpy_simd()  # before numpy loads: one floating-point code path on every CPU

# isort: split
import numpy as np
from chime_arm.environment import JOINT_LIMIT, hand_position

from chime_core.engine.learner import Learner
from chime_core.experiment.compose import build_learner
from chime_core.registry import load_registry
from chime_core.spec import load_spec

SPEC = Path(__file__).resolve().parent.parent / "specs" / "arm-sagg-riac.yaml"
RUNNER = Path(__file__).resolve().with_name("explauto_arm.py")
EXPLAUTO_VARIABLE = "CHIME_EXPLAUTO_PYTHON"  # the interpreter of a venv where explauto 1.4.0 is installed
BENCH_SEED = 2026
BENCH_GOALS = 200
SEEDS = 5
INSTALL = """\
explauto is not measured ({why}). To measure it in the same run, install it in a venv of its own
(explauto 1.4.0 builds only with setuptools < 58 and uses np.float, gone in numpy 1.24):

    python3 -m venv explauto-venv
    explauto-venv/bin/pip install "setuptools<58" wheel setuptools_git numpy==1.23.5 scipy==1.10.1 \\
        scikit-learn==1.2.2 matplotlib==3.7.5
    explauto-venv/bin/pip install --no-build-isolation explauto==1.4.0

then run this script with --explauto-python explauto-venv/bin/python (or set {variable})."""


@dataclass(frozen=True)
class RunResult:
    """One seeded learning run of either learner: its cost and its single-shot errors on the bench."""

    seed: int
    iterations: int
    learn_s: float  # wall time of the learning loop
    learn_cpu_s: float
    mean_error: float  # to the observed (noisy) hand
    mean_true_error: float  # to the true hand

    @property
    def ms_per_iteration(self) -> float:
        return self.learn_s / max(self.iterations, 1) * 1e3


def run(spec, registry) -> tuple[Learner, float, float]:
    """The learner after its full budget, and the wall and CPU time of the learning (s)."""
    learner = build_learner(spec, registry)
    started, cpu = time.perf_counter(), time.process_time()
    learner.run()
    return learner, time.perf_counter() - started, time.process_time() - cpu


def testbench(n_joints: int, lengths: np.ndarray) -> np.ndarray:
    """Reachable goals: the hands of uniform random joint vectors (fixed seed)."""
    rng = np.random.default_rng(BENCH_SEED)
    return hand_position(rng.uniform(-JOINT_LIMIT, JOINT_LIMIT, (BENCH_GOALS, n_joints)), lengths)


def shoot(model, wanted: np.ndarray, context: np.ndarray, n: int, rng: np.random.Generator) -> np.ndarray:
    """The engine's own one-step choice (Executor._shoot), replayed with a private generator."""
    guess = model.inverse.predict(wanted, context).policy
    dim = len(guess)
    candidates = np.concatenate([
        guess[None],
        np.clip(guess + rng.normal(0.0, 0.1, (n // 2, dim)), 0.0, 1.0),
        rng.uniform(0.0, 1.0, (n - n // 2, dim)),
    ])
    predicted = model.inverse.forward(candidates, np.repeat(context[None], len(candidates), axis=0))
    return np.clip(candidates[int(np.argmin(((predicted - wanted) ** 2).sum(axis=1)))], 0.0, 1.0)


def evaluate(learner: Learner, goals: np.ndarray, choose) -> tuple[np.ndarray, np.ndarray]:
    """Observed (noisy) and true hand errors, one command per goal, the learner's state left as it was.

    ``choose(goal_unit, hand_unit)`` returns a normalised joint command. The
    arm's hand depends on the last command only, so the goals are tried one
    after the other, each observation with its own noise draw (as in
    explauto's evaluation), and the arm's snapshot is restored at the end.
    """
    env, layout = learner.env, learner.layout
    hand = layout.by_name["hand"]
    snapshot = env.get_state()
    hand_unit = layout.normalise_observation(env.observe())[hand.columns]
    goals_unit = (goals - hand.space.lows) / hand.space.range
    observed, true = np.empty(len(goals)), np.empty(len(goals))
    for i, goal_unit in enumerate(goals_unit):
        angles = layout.denormalise_primitive("joints", np.clip(choose(goal_unit, hand_unit), 0.0, 1.0))
        seen = env.step("joints", angles)[hand.columns]
        observed[i] = np.linalg.norm(seen - goals[i])
        true[i] = np.linalg.norm(hand_position(np.clip(angles, -JOINT_LIMIT, JOINT_LIMIT), env.lengths) - goals[i])
    env.set_state(snapshot)
    return observed, true


def absolute_model(learner: Learner, spec, registry):
    """The same rows as an absolute map hand_after <- joints (no context): the arm's natural form."""
    lay, data = learner.layout, learner.dataset
    rows = data.rows_of_primitive("joints")
    after_unit = data.befores("hand", rows) + data.deltas("hand", rows)
    model = registry.build("inverse_model", spec.inverse_model.type, spec.inverse_model,
                           policy_dim=lay.by_name["joints"].space.dim, outcome_dim=2, context_dim=0,
                           rng=np.random.default_rng(1))
    model.add(data.feature("joints", rows), after_unit, np.empty((len(rows), 0)))
    return model


def hand_model(learner: Learner):
    models = learner.hierarchy.models
    if "hand" not in models:
        raise SystemExit("no hand model was created: nothing to evaluate")
    return models["hand"]


def inverse_only(learner: Learner):
    """The headline choice: the hand model's inverse prediction, as the engine would ask it now."""
    model = hand_model(learner)

    def choose(goal_unit: np.ndarray, hand_unit: np.ndarray) -> np.ndarray:
        wanted = goal_unit if model.structure.absolute else goal_unit - hand_unit
        return model.inverse.predict(wanted, model.context_now(learner.layout, learner.executor.obs_unit)).policy

    return choose


def ours(spec, registry, seed: int) -> tuple[Learner, RunResult]:
    learner, wall, cpu = run(spec, registry)
    observed, true = evaluate(learner, testbench(spec.environment.n_joints, learner.env.lengths),
                              inverse_only(learner))
    return learner, RunResult(seed, learner.iteration, wall, cpu, float(observed.mean()), float(true.mean()))


def details(learner: Learner, spec, registry, goals: np.ndarray) -> None:
    """The first seed's table: how the learned rows reach the goals when asked in three ways."""
    model = hand_model(learner)
    print(f"spec {spec.name}: {spec.environment.n_joints} joints, {learner.iteration} iterations, "
          f"{learner.episodes} episodes, inverse {spec.inverse_model.type}/{spec.inverse_model.mode}")
    for e in learner.events:
        print(f"  event {e.as_dict()}")
    print(f"  models: {[m.structure.label for m in learner.hierarchy.models.values()]}")
    n_shoot = spec.learner.execution.learning.shooting.samples
    shoot_rng = np.random.default_rng(BENCH_SEED + 1)
    absolute = absolute_model(learner, spec, registry)

    def query(g, h):  # what the model is asked: the hand's change, or its value for an absolute model
        return g if model.structure.absolute else g - h

    rows = {
        "engine model, inverse only (headline)": inverse_only(learner),
        f"engine model, shooting {n_shoot} via forward": lambda g, h: shoot(
            model, query(g, h), model.context_now(learner.layout, learner.executor.obs_unit), n_shoot, shoot_rng),
        "same rows as absolute hand <- joints": lambda g, h: absolute.predict(g, np.empty(0)).policy,
    }
    print(f"testbench: {BENCH_GOALS} reachable goals (seed {BENCH_SEED}); noise sd {spec.environment.noise}; "
          f"hand now at {np.round(learner.env.observe(), 3)}")
    print(f"{'single-shot reaching':44s} {'mean obs':>9s} {'median':>8s} {'mean true':>10s}")
    for label, choose in rows.items():
        observed, true = evaluate(learner, goals, choose)
        print(f"{label:44s} {observed.mean():9.4f} {np.median(observed):8.4f} {true.mean():10.4f}")


class Explauto:
    """Explauto's learner in its own interpreter (``benchmarks/explauto_arm.py``), one run per request."""

    def __init__(self, python: str, spec, lengths: np.ndarray, goals: np.ndarray, hand_box: tuple):
        self._goals_file = tempfile.NamedTemporaryFile(suffix=".npy", delete=False)
        np.save(self._goals_file, goals)
        self._goals_file.close()
        low, high = hand_box
        command = [python, str(RUNNER), "--goals", self._goals_file.name,
                   "--n-joints", str(spec.environment.n_joints), "--length-ratio", repr(spec.environment.length_ratio),
                   "--noise", repr(spec.environment.noise), "--joint-limit", repr(JOINT_LIMIT),
                   "--hand-low", *(repr(float(x)) for x in low), "--hand-high", *(repr(float(x)) for x in high),
                   "--iterations", str(spec.iterations)]
        try:
            self._process = subprocess.Popen(command, stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                             stderr=subprocess.PIPE, text=True)
        except OSError:
            Path(self._goals_file.name).unlink(missing_ok=True)
            raise
        self.versions = self._answer()

    def _answer(self) -> dict:
        line = self._process.stdout.readline() if self._process.stdout else ""
        if not line:
            error = self._process.stderr.read() if self._process.stderr else ""
            self.close()
            last = error.strip().splitlines()[-1] if error.strip() else "it exited without a word"
            raise RuntimeError(f"the explauto runner failed: {last}")
        return json.loads(line)

    def run(self, seed: int, interest: str = "tree") -> RunResult:
        assert self._process.stdin is not None
        self._process.stdin.write(json.dumps({"seed": seed, "interest": interest}) + "\n")
        self._process.stdin.flush()
        a = self._answer()
        return RunResult(seed, a["iterations"], a["learn_s"], a["learn_cpu_s"], a["mean_error"], a["mean_true_error"])

    def close(self) -> None:
        if self._process.poll() is None:
            self._process.communicate(timeout=60)
        Path(self._goals_file.name).unlink(missing_ok=True)


def start_explauto(python: str | None, spec, env, goals: np.ndarray) -> Explauto | None:
    """The explauto runner, or None after saying why and how to install it."""
    if not python:
        print(INSTALL.format(why=f"no --explauto-python and no {EXPLAUTO_VARIABLE}", variable=EXPLAUTO_VARIABLE))
        return None
    hand = next(s for s in env.observable_spaces if s.name == "hand")
    try:
        return Explauto(python, spec, env.lengths, goals, (hand.lows, hand.highs))
    except (OSError, RuntimeError) as error:
        print(INSTALL.format(why=str(error), variable=EXPLAUTO_VARIABLE))
        return None


def means(results: list[RunResult]) -> tuple[float, float, float, float]:
    """Mean learning wall time, CPU time, observed error and true error over the runs."""
    return (float(np.mean([r.learn_s for r in results])), float(np.mean([r.learn_cpu_s for r in results])),
            float(np.mean([r.mean_error for r in results])), float(np.mean([r.mean_true_error for r in results])))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--spec", default=str(SPEC))
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="spec override")
    parser.add_argument("--seeds", type=int, default=SEEDS, help="runs of each learner (seeds 0 … N-1)")
    parser.add_argument("--explauto-python", default=os.environ.get(EXPLAUTO_VARIABLE),
                        help=f"python of a venv with explauto 1.4.0 (default: ${EXPLAUTO_VARIABLE})")
    parser.add_argument("--explauto-random", action="store_true",
                        help="also run explauto's random goal babbling (its interest model 'random')")
    args = parser.parse_args()
    registry = load_registry()
    load = os.getloadavg()
    print(f"load average at start: {load[0]:.2f} {load[1]:.2f} {load[2]:.2f} ({os.cpu_count()} cores)")

    spec = load_spec(args.spec, registry, args.set)
    probe = build_learner(spec, registry)
    goals = testbench(spec.environment.n_joints, probe.env.lengths)
    explauto = start_explauto(args.explauto_python, spec, probe.env, goals)
    if explauto is not None:
        print(f"explauto {explauto.versions['explauto']} (numpy {explauto.versions['numpy']}, "
              f"python {explauto.versions['python']}), sensorimotor model nearest_neighbor, interest model tree")

    mine, theirs, theirs_random = [], [], []
    try:
        for seed in range(args.seeds):  # the two learners in turn, so that a change of load meets both
            seeded = load_spec(args.spec, registry, [*args.set, f"seed={seed}"])
            learner, result = ours(seeded, registry, seed)
            mine.append(result)
            if seed == 0:
                details(learner, seeded, registry, goals)
                print(f"\n{'run':22s} {'seed':>4s} {'learn s':>8s} {'cpu s':>7s} {'ms/it':>7s} {'error':>7s} "
                      f"{'true':>7s}")
            rows = [("ours", result)]
            if explauto is not None:
                theirs.append(explauto.run(seed))
                rows.append(("explauto sagg-riac", theirs[-1]))
                if args.explauto_random:
                    theirs_random.append(explauto.run(seed, "random"))
                    rows.append(("explauto random goals", theirs_random[-1]))
            for label, r in rows:
                print(f"{label:22s} {r.seed:4d} {r.learn_s:8.3f} {r.learn_cpu_s:7.3f} {r.ms_per_iteration:7.3f} "
                      f"{r.mean_error:7.4f} {r.mean_true_error:7.4f}")
    finally:
        if explauto is not None:
            explauto.close()

    spec3 = load_spec(args.spec, registry, [*args.set, "environment.n_joints=3"])
    learner3, wall3, _ = run(spec3, registry)
    load = os.getloadavg()
    print(f"load average at end: {load[0]:.2f} {load[1]:.2f} {load[2]:.2f}")

    wall, cpu, error, true = means(mine)
    iterations = mine[0].iterations
    print(f"\nmeans over {len(mine)} seeds: ours {wall:.3f} s ({cpu:.3f} s CPU), error {error:.4f} (true {true:.4f})")
    for label, runs in (("explauto sagg-riac", theirs), ("explauto random goals", theirs_random)):
        if runs:
            w, c, e, t = means(runs)
            print(f"  {label}: {w:.3f} s ({c:.3f} s CPU), error {e:.4f} (true {t:.4f}); "
                  f"ours / theirs: time {wall / w:.2f}, CPU {cpu / c:.2f}, error {error / e:.2f}")
    print(f"arm3_ms_per_iteration: {wall3 / max(learner3.iteration, 1) * 1e3:.3f}")
    print(f"arm_mean_error: {error:.4f}")
    print(f"arm_ms_per_iteration: {wall / max(iterations, 1) * 1e3:.3f}")
    if theirs:
        w, c, e, t = means(theirs)
        print(f"explauto_mean_error: {e:.4f}")
        print(f"explauto_ms_per_iteration: {w / max(theirs[0].iterations, 1) * 1e3:.3f}")
        print(f"arm_cpu_time_ratio_vs_explauto: {cpu / c:.3f}")
        print(f"arm_true_error_ratio_vs_explauto: {true / t:.3f}")
        print(f"arm_time_ratio_vs_explauto: {wall / w:.3f}")
        print(f"arm_error_ratio_vs_explauto: {error / e:.3f}")
    sys.stdout.flush()


if __name__ == "__main__":
    main()
