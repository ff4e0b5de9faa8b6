"""The composition root: a run's components built from its spec and the plugin registry.

The engine runs on components it is handed and never reads a spec or a
registry; this module is where the two meet. :func:`build_learner` makes the
environment, the competence measure, the planner, the factory of new models
and, when the spec evaluates, the testbench, then hands them to a
:class:`~chime_core.engine.learner.Learner`. :func:`build_testbench` makes a
testbench for an existing learner from a (possibly changed) spec, which is
what ``chime retest`` does.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from chime_core.engine.evaluation import Testbench
from chime_core.engine.layout import SpaceLayout
from chime_core.engine.learner import Learner
from chime_core.interfaces import CompetenceMeasure, Environment, InterestModel, InverseModel
from chime_core.portable_simd import pin_numpy_simd
from chime_core.registry import Registry

__all__ = ["SpecModelFactory", "build_learner", "build_testbench"]


class SpecModelFactory:
    """New models' inverse and interest models, of the types and parameters the spec names.

    It keeps the spec and the registry by reference; a checkpoint writes
    both as references and binds them again on loading
    (:mod:`chime_core.experiment.checkpoint`).
    """

    def __init__(self, spec: Any, registry: Registry):
        self.spec = spec
        self.registry = registry
        # Imported now, with the learner's other components: the first models come at the first hierarchy
        # update, and a plugin that cannot be imported should stop the run before it starts, not there.
        registry.get("inverse_model", spec.inverse_model.type).load()
        registry.get("interest", spec.interest.type).load()

    def inverse_model(
        self, *, policy_dim: int, outcome_dim: int, context_dim: int, rng: np.random.Generator
    ) -> InverseModel:
        section = self.spec.inverse_model
        return self.registry.build(
            "inverse_model", section.type, section,
            policy_dim=policy_dim, outcome_dim=outcome_dim, context_dim=context_dim, rng=rng,
        )

    def interest_model(self, *, outcome_dim: int) -> InterestModel:
        section = self.spec.interest
        return self.registry.build(
            "interest", section.type, section, low=np.zeros(outcome_dim), high=np.ones(outcome_dim)
        )


def build_environment(spec: Any, registry: Registry, section: Any = None) -> Environment:
    """The spec's environment (or one built from ``section``, a changed copy of its section)."""
    return registry.build("environment", spec.environment.type, spec.environment if section is None else section)


def build_testbench(spec: Any, registry: Registry, layout: SpaceLayout, competence: CompetenceMeasure) -> Testbench:
    """A testbench from ``spec``'s ``evaluation`` section, on its own instance of the environment.

    The run's own comes from its spec; ``chime retest`` builds another from a
    changed one for a finished learner (``layout`` and ``competence`` are the
    learner's).
    """
    ev = spec.evaluation
    return Testbench(
        build_environment(spec, registry, spec.test_environment()), layout,
        competence, spec.test_execution(), goals=ev.goals, seed=ev.seed, outcomes=ev.models,
        goal_radius=ev.goal_radius, start=ev.start, workers=ev.workers,
    )


def build_learner(spec: Any, registry: Registry, learner_class: type[Learner] = Learner, **extra: Any) -> Learner:
    """A learner for ``spec``, every component made from its section through ``registry``.

    ``learner_class`` (a subclass of :class:`Learner`, given ``extra`` keyword arguments too) lets a
    diagnostic tool change how episodes are chosen while the components stay the spec's.
    """
    pin_numpy_simd()  # too late here to pin (numpy is loaded): warns if it runs CPU-specific loops
    environment = build_environment(spec, registry)
    competence = registry.build("competence", spec.competence.type, spec.competence)
    planner = registry.build("planner", spec.planner.type, spec.planner)
    testbench = None
    if spec.evaluation.every > 0:
        layout = SpaceLayout(environment.primitive_spaces, environment.observable_spaces)
        testbench = build_testbench(spec, registry, layout, competence)
    return learner_class(
        environment, competence=competence, planner=planner, models=SpecModelFactory(spec, registry),
        config=spec.learner, seed=spec.seed, iterations=spec.iterations,
        testbench=testbench, evaluate_every=spec.evaluation.every, **extra,
    )
