"""Scores both orientations of the switch-and-lamp chain on a finished run's data, as the hierarchy
update scores candidates (gain over the context-only baseline, skill of policy and contexts together).

For each run folder given (made by ``chime run specs/worlds/switch-lamp.yaml``, with its learner kept), the
structures each orientation allows are evaluated on the run's dataset (all of it, or its first ``--at``
rows: what the update saw at that iteration) with common random numbers:

* true orientation: ``switch <- agent | agent, switch`` (or its proxy ``switch <- move``), then
  ``lamp <- switch | lamp, switch``;
* reversed orientation: ``lamp <- move | agent, lamp`` (or ``lamp <- agent``), which may not look at the
  switch (that would close a cycle), then ``switch <- lamp | lamp, switch``.

Each orientation is summed up twice: the sum of its models' gains (what each model explains over its
context-only baseline), and the sum of their *grounded* gains, each model's gain times the grounded gain
of its policy (1 for a primitive): how much of an outcome acting down the chain to the primitives controls.

Usage: ``python benchmarks/switch_orientation.py [--at N] /tmp/switch-0 /tmp/switch-1 ...``. Reads only;
changes nothing of the run.
"""

from __future__ import annotations

import argparse
from dataclasses import replace
from pathlib import Path

from chime_core import pin_numpy_simd

pin_numpy_simd()

import numpy as np  # noqa: E402

from chime_core.engine.dataset import Dataset  # noqa: E402
from chime_core.engine.hierarchy.candidates import Evaluator  # noqa: E402
from chime_core.engine.model import ContextRef, ModelStructure  # noqa: E402
from chime_core.experiment.retest import load_for_retest  # noqa: E402
from chime_core.registry import load_registry  # noqa: E402

SEED = 0  # the evaluator's generator: every orientation is scored on the same subsamples


def _structure(outcome: str, policy: str, *contexts: str) -> ModelStructure:
    return ModelStructure(outcome, policy, tuple(sorted((ContextRef(c) for c in contexts), key=lambda c: c.sort_key)))


AGENT = _structure("agent", "move", "agent")
#: Per orientation, its chains (outcome models in chain order, from the agent up).
ORIENTATIONS = {
    "true (switch <- agent)": [_structure("switch", "agent", "agent", "switch"),
                               _structure("lamp", "switch", "lamp", "switch")],
    "true (switch <- move)": [_structure("switch", "move", "agent", "switch"),
                              _structure("lamp", "switch", "lamp", "switch")],
    "reversed (lamp <- move)": [_structure("lamp", "move", "agent", "lamp"),
                                _structure("switch", "lamp", "lamp", "switch")],
    "reversed (lamp <- agent)": [_structure("lamp", "agent", "agent", "lamp"),
                                 _structure("switch", "lamp", "lamp", "switch")],
    "reversed (lamp <- move abs)": [replace(_structure("lamp", "move", "lamp"), absolute=True),
                                    _structure("switch", "lamp", "lamp", "switch")],
}


def _dataset(full: Dataset, rows: int | None) -> Dataset:
    if rows is None or rows >= len(full):
        return full
    cut = Dataset(full.layout)
    cut.load_state_dict({k: v[:rows] for k, v in full.state_dict().items()})
    return cut


def score(learner, rows: int | None) -> dict[str, tuple[float, float]]:
    """Per orientation: (sum of gains, sum of grounded gains); prints every structure's figures."""
    data = _dataset(learner.dataset, rows)
    evaluator = Evaluator(learner.config.hierarchy, learner.competence, np.random.default_rng(SEED))
    out = {}
    with evaluator.decision():
        agent_gain = evaluator.evaluate(AGENT, data).gain
        print(f"    {AGENT.label:36s} gain {agent_gain:6.3f}")
        for name, chain in ORIENTATIONS.items():
            grounded = {"move": 1.0, "agent": agent_gain}
            total, total_grounded = 0.0, 0.0
            for s in chain:
                gain, n_rows, events = evaluator.evaluate(s, data)
                skill = evaluator.skill(s, data)
                grounded[s.outcome] = max(gain, 0.0) * grounded[s.policy]
                total += gain
                total_grounded += grounded[s.outcome]
                print(f"    {name:28s} {s.label:36s} gain {gain:6.3f}  skill {skill:6.3f}  grounded "
                      f"{grounded[s.outcome]:6.3f}  rows {n_rows:5d}  events {events:5d}")
            out[name] = (total, total_grounded)
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("runs", nargs="+", help="finished run folders of specs/worlds/switch-lamp.yaml")
    parser.add_argument("--at", type=int, default=None, help="score on the first N rows only")
    args = parser.parse_args()
    registry = load_registry()
    for folder in args.runs:
        _, learner = load_for_retest(Path(folder), registry, [])
        print(f"{folder} (rows: {args.at or len(learner.dataset)}); final models: "
              + "; ".join(m.structure.label for m in learner.hierarchy.models.values()))
        for name, (total, grounded) in score(learner, args.at).items():
            print(f"  {name:28s} sum of gains {total:6.3f}   sum of grounded gains {grounded:6.3f}")


if __name__ == "__main__":
    main()
