"""The learner's settings and the testbench's (the ``learner:`` and ``evaluation:`` sections of a spec).

Settings are grouped by what they govern: the exploration loop
(:class:`LearnerConfig`), the hierarchy update (:class:`HierarchyConfig`,
with its statistical guards in :class:`StatisticsConfig`), and execution,
once for the learner's own episodes (:class:`LearningExecution`) and once
for the testbench's (:class:`TestingExecution`), each with only what applies
to it. Every default is what the shipped paper spec uses, so a spec states
only what its world or its experiment changes. Every model is immutable once
built: no shared configuration is mutated while a run goes on.

Distances and tolerances are in normalised units: each observable space's
declared bounds map to [0, 1] per dimension, whatever the world's own units.
"""

from __future__ import annotations

from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field

__all__ = [
    "ChainConfig",
    "ContextConfig",
    "EvaluationConfig",
    "ExecutionConfig",
    "HierarchyConfig",
    "LearnerConfig",
    "LearningChain",
    "LearningContexts",
    "LearningExecution",
    "LearningShooting",
    "PursuitConfig",
    "ShootingConfig",
    "StatisticsConfig",
    "TestingChain",
    "TestingContexts",
    "TestingExecution",
]


class _Frozen(BaseModel):
    # strict: a boolean is not a number here (``iterations: true`` is a mistake, not 1)
    model_config = ConfigDict(extra="forbid", frozen=True, strict=True)


# --------------------------------------------------------------------------- the hierarchy update


class StatisticsConfig(_Frozen):
    """The guards that keep the hierarchy update from mistaking chance for control."""

    screen_threshold: float = Field(
        0.03, ge=0.0, description="Distance correlation a (policy, outcome) pair must pass in the cheap screen "
        "before its candidates are evaluated.")
    screen_samples: int = Field(
        300, ge=50, description="Rows of D in the distance-correlation screen's subsample (rows where a rare "
        "outcome changed are kept first).")
    evaluation_samples: int = Field(
        2000, ge=50, description="Rows of D, at most, on which one candidate model is scored (rows where a rare "
        "outcome changed are kept first).")
    min_events: int = Field(
        20, ge=1, description="Rows where the outcome changed that a candidate model needs: the evidence of a rare "
        "outcome is its changes.")
    min_samples: int = Field(
        30, ge=10, description="Examples a candidate needs before it is judged: below that, chance gains of a "
        "nearest-neighbour score are large.")
    chance_scale: float = Field(
        4.5, ge=0.0, description="A gain on N examples must also reach chance_scale / sqrt(N): the best of many "
        "screened pairs gains that much by chance.")


class HierarchyConfig(_Frozen):
    """Algorithm 1: when to create a model, and to add, replace or remove its contexts or swap its policy."""

    enabled: bool = Field(True, description="Run the adaptive hierarchy update at all.")
    every: int = Field(50, ge=1, description="Iterations between two hierarchy updates.")
    beta: float = Field(0.05, ge=0.0, le=1.0, description="Least competence gain over the context-only baseline "
                        "that creates a model.")
    epsilon: float = Field(
        0.02, ge=0.0, le=1.0, description="Least improvement that adds or replaces a context (in skill) or swaps "
        "a policy (in gain); removing a context may cost up to half of it.")
    policies: Literal["controllable", "primitive"] = Field(
        "controllable", description="Spaces that may serve as policies: 'controllable' (primitive, or already a "
        "model's outcome: CHIME) or 'primitive' only (flat SAGG-RIAC).")
    max_context_spaces: int = Field(2, ge=0, description="Context spaces a model may hold besides its own outcome.")
    statistics: StatisticsConfig = StatisticsConfig()


# --------------------------------------------------------------------------- execution


class ShootingConfig(_Frozen):
    """Shooting MPC: command sequences rolled out through a primitive model's forward model."""

    samples: int = Field(128, ge=0, description="Random command sequences scored (0: the inverse guess alone).")
    horizon: int = Field(4, ge=1, description="Commands per sequence: above one, an agent may turn before it moves.")
    refinements: int = Field(
        3, ge=0, description="Cross-entropy rounds after the random draw, each around the best `elites` so far, "
        "until one is within a quarter of the tolerance (0: plain random shooting).")
    elites: int = Field(8, ge=1, description="Best sequences a cross-entropy round is fitted to.")
    keep_close_guess: bool = Field(
        True, description="Send an absolute model's inverse guess without a search when its forward model says it "
        "lands within a quarter of the tolerance, as a model of changes always does: the guess is an example that "
        "ended there, and a candidate predicted as near lands wherever the world takes it.")


class LearningShooting(ShootingConfig):
    """Shooting MPC while learning: an absolute model's guess is searched around too (what is sent is data)."""

    keep_close_guess: bool = Field(
        False, description="Send an absolute model's inverse guess without a search when it lands within a quarter "
        "of the tolerance. Off while learning: the guess sent again would add a copy of its example, a candidate "
        "near it adds what no example shows yet.")


class ContextConfig(_Frozen):
    """Context planning: reaching the context the evidence of an inverse prediction was gathered in."""

    planning: bool = Field(True, description="Reach the context of the evidence before acting.")
    tolerance: float = Field(
        0.02, gt=0.0, description="Gap (normalised distance) between the current context and the one the evidence "
        "was gathered in beyond which that context is reached first, to within half of it.")
    budget: int = Field(8, ge=1, description="Primitives allowed to reach one context.")


class LearningContexts(ContextConfig):
    """Context planning while learning: contexts are reached with some noise, so actions try new ways."""

    noise: float = Field(
        0.01, ge=0.0, description="Standard deviation (normalised) of the noise added to a context to reach "
        "(SAGG-RIAC's exploration around the inverse prediction): acting from a neighbouring context tries what "
        "no example shows yet. 0: off.")


class TestingContexts(ContextConfig):
    """Context planning in tests: contexts are reached exactly, free dimensions first where the evidence says."""

    __test__ = False  # not a pytest class

    free_tolerance: float | None = Field(
        0.08, gt=0.0, description="Gap (normalised) in a dimension the caller leaves free but the acting model "
        "sees as its own context, closed first to within half of it: act from where the evidence acted from. "
        "None: never.")


class ChainConfig(_Frozen):
    """The chained search: a model acting through a learned space chooses primitives by rolling command
    sequences out through every forward model between them at once."""

    enabled: bool = Field(
        True, description="Chain where a model acts through a learned space whose model drives primitives and "
        "whose other contexts are outcomes of that space's models; otherwise the inverse look-up and context "
        "planning decide.")
    samples: int = Field(128, ge=1, description="Random command sequences drawn first.")
    horizon: int = Field(8, ge=1, description="Commands per sequence.")
    refinements: int = Field(3, ge=0, description="Cross-entropy rounds, each as many sequences again, always all.")
    step_cost: float | None = Field(
        0.01, ge=0.0, description="Cost of each command of a rollout's prefix, as a share of the squared gap to "
        "close: of two sequences that close it alike, the shorter wins. None: a fixed 1e-4 per command.")
    spread: float = Field(
        1.0, ge=0.0, description="Weight of the outcome model's forward variance in a rollout's error: 1 scores "
        "the expected squared error, so an action the evidence is split on loses to one it agrees on. 0: the "
        "mean prediction alone.")
    warm_start: bool = Field(
        True, description="Seed each step's draw with the sequence chosen at the previous step of the same "
        "pursuit, moved on by one command: a search keeps what the last one found.")


class LearningChain(ChainConfig):
    """The chained search while learning: lighter, and blind to the evidence's spread (an unsure action is data)."""

    samples: int = Field(64, ge=1, description="Random command sequences drawn first.")
    horizon: int = Field(6, ge=1, description="Commands per sequence.")
    refinements: int = Field(2, ge=0, description="Cross-entropy rounds, each as many sequences again, always all.")
    step_cost: float | None = Field(
        None, ge=0.0, description="Cost of each command of a rollout's prefix, as a share of the squared gap to "
        "close. None: a fixed 1e-4 per command.")
    spread: float = Field(0.0, ge=0.0, description="Weight of the outcome model's forward variance in a rollout's "
                          "error (0: the mean alone; while learning, an unsure action is data).")
    warm_start: bool = Field(
        False, description="Seed each step's draw with the previous step's plan (off while learning: each step "
        "draws afresh, and explores other sequences).")


class TestingChain(ChainConfig):
    """The chained search in tests: the full search, scored by the expected error."""

    __test__ = False  # not a pytest class


class PursuitConfig(_Frozen):
    """How one goal is pursued: the settings the learner's and the testbench's execution share."""

    step_budget: int = Field(20, ge=1, description="Primitives allowed to reach one goal.")
    tolerance: float = Field(0.02, gt=0.0, description="A goal is reached within this normalised distance.")
    shooting: ShootingConfig = ShootingConfig()
    contexts: ContextConfig = ContextConfig()
    chain: ChainConfig = ChainConfig()


class LearningExecution(PursuitConfig):
    """The learner's own episodes: they explore, so what happens on the way is data."""

    step_budget: int = Field(10, ge=1, description="Primitives allowed to reach one goal.")
    tolerance: float = Field(0.05, gt=0.0, description="A goal is reached within this normalised distance.")
    shooting: LearningShooting = LearningShooting()
    contexts: LearningContexts = LearningContexts()
    chain: LearningChain = LearningChain()


class TestingExecution(PursuitConfig):
    """The testbench's episodes: they exploit what was learned, and nothing they do is learned from."""

    __test__ = False  # not a pytest class

    contexts: TestingContexts = TestingContexts()
    chain: TestingChain = TestingChain()


class ExecutionConfig(_Frozen):
    """Hierarchical, closed-loop execution of goals (paper §III-C, §III-E), learning and testing."""

    learning: LearningExecution = LearningExecution()
    testing: TestingExecution = TestingExecution()


# --------------------------------------------------------------------------- the loop and the testbench


class LearnerConfig(_Frozen):
    """The exploration loop: ε-greedy between random policies (p2) and goals (p1)."""

    p_random: float = Field(
        0.2, ge=0.0, le=1.0, description="Probability that an episode tries a random value of a random "
        "controllable space instead of pursuing a goal (the paper's p2).")
    random_spaces: Literal["controllable", "primitive"] = Field(
        "controllable", description="Spaces random exploration draws from: 'controllable' (primitives and model "
        "outcomes: the paper) or 'primitive' only (random motor babbling).")
    uniform_model_choice: float = Field(
        0.3, ge=0.0, le=1.0, description="Probability of choosing the model to practise uniformly, not by interest.")
    curiosity: float = Field(
        0.8, ge=0.0, le=1.0, description="Probability that a goal episode practises a model whose outcome's "
        "changes go with changes no model explains yet (chosen by lift - 1), toward the value its outcome had at "
        "one of those events. 0: off (the paper's choice by interest alone).")
    hierarchy: HierarchyConfig = HierarchyConfig()
    execution: ExecutionConfig = ExecutionConfig()


class EvaluationConfig(_Frozen):
    """The testbench: when the learner is tested, on which cases."""

    every: int = Field(500, ge=0, description="Iterations between two evaluations (0 = never evaluate).")
    goals: int = Field(20, ge=1, description="Test goals per model at each evaluation.")
    seed: int = Field(12345, ge=0, description="Seed of the test cases, the same for every run to compare.")
    models: list[str] | None = Field(
        None, description="Outcome spaces tested (default: the environment's ground-truth outcomes if it declares "
        "them, else every model present). A space without a model yet scores 0.")
    goal_radius: float = Field(
        0.2, gt=0.0, le=1.0, description="Size (normalised) of the requested changes when the environment proposes "
        "no test goals.")
    start: Literal["reset", "current"] = Field(
        "reset", description="Where test cases start: 'reset' (fixed states from evaluation.seed, the same at every "
        "evaluation) or 'current' (a copy of the run's world as it is now, goals still seeded: a change of the "
        "world shows in the scores).")
    workers: int = Field(
        1, ge=1, description="Processes the test cases are executed in at once; every case starts from the same "
        "copy of the models, so the scores are the same for any number.")
    environment: dict[str, Any] = Field(
        default_factory=dict, description="Parameters of the environment changed for the testbench's own instance "
        "only, such as a periodic reset that would cut a test short. Checked against the environment's "
        "parameters; needs start: reset.")
