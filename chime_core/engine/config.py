"""The learner's own parameters (the ``learner:`` section of a spec).

Defaults are DESIGN §5's starting points. Every knob lives here, validated,
immutable once built: no shared config dict mutated at run time.
"""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, ConfigDict, Field

__all__ = ["HierarchyConfig", "LearnerConfig", "ExecutionConfig"]


class _Frozen(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class HierarchyConfig(_Frozen):
    """Algorithm 1: when to create a model, add or remove one of its feature spaces."""

    enabled: bool = Field(True, description="Run the adaptive hierarchy update at all.")
    every: int = Field(50, ge=1, description="Iterations between two hierarchy updates.")
    beta: float = Field(0.05, ge=0.0, le=1.0, description="Minimal competence gain to create a model.")
    epsilon: float = Field(0.02, ge=0.0, le=1.0, description="Minimal improvement to add or replace a context (in skill) or swap a policy (in gain); "
        "removing a context may cost up to half of it.")
    policies: Literal["controllable", "primitive"] = Field(
        "controllable",
        description="Which spaces may serve as policies: 'controllable' (primitive or already a model's "
        "outcome: CHIME) or 'primitive' only (flat SAGG-RIAC).",
    )
    screen_threshold: float = Field(0.03, ge=0.0, description="Distance-correlation cut of the cheap screen.")
    screen_samples: int = Field(300, ge=50, description="Iterations in the screening subsample.")
    evaluation_samples: int = Field(2000, ge=50, description="Iterations used to evaluate a candidate.")
    min_events: int = Field(20, ge=1, description="Minimal iterations where the outcome changed.")
    min_samples: int = Field(
        30,
        ge=10,
        description="Minimal examples before a candidate is judged (chance k-NN gains are large on fewer; "
        "chance_scale/sqrt(N) and the policy-shuffle null guard from there on). 30, not 50: the wheels are "
        "one primitive space in ten, so 50 wheel rows took ~550 babbling iterations.",
    )
    chance_scale: float = Field(
        4.5,
        ge=0.0,
        description="A gain must also reach chance_scale/sqrt(N) on N examples: with ~10^3 distractor pairs "
        "screened the best chance gain on 64 rows reached 0.52 (DESIGN §9's 1.7 held for 10 distractors).",
    )
    max_context_spaces: int = Field(2, ge=0, description="Context spaces a model may hold.")


class ExecutionConfig(_Frozen):
    """Hierarchical, closed-loop execution of a goal (paper §III-C, §III-E)."""

    step_budget: int = Field(20, ge=1, description="Primitives allowed to reach one goal.")
    tolerance: float = Field(0.05, gt=0.0, description="Reached when within this normalised distance.")
    context_planning: bool = Field(True, description="Reach the context of the evidence before acting.")
    shooting_samples: int = Field(128, ge=0, description="Random command sequences scored by the forward model.")
    shooting_horizon: int = Field(
        4, ge=1, description="Commands per shooting sequence (>1 lets a robot turn before it drives)."
    )
    shooting_refinements: int = Field(
        3,
        ge=0,
        description="Cross-entropy rounds after the random draw: each samples shooting_samples new sequences "
        "around the best shooting_elites so far, until one is within tolerance / 4 (0: plain random shooting).",
    )
    shooting_elites: int = Field(8, ge=1, description="Best sequences a cross-entropy round is fitted to.")
    context_tolerance: float = Field(0.02, gt=0.0, description="Context gap (normalised) worth reaching first.")
    context_budget: int = Field(8, ge=1, description="Primitives allowed to reach one context.")
    free_context_tolerance: float | None = Field(
        0.08,
        gt=0.0,
        description="When exploiting (the testbench), the gap (normalised) worth closing first, within half of it, "
        "in a dimension a model's caller leaves free and the model sees as its own context: the robot turns to "
        "the heading its evidence drove in before a push, instead of reaching the asked position by an arc that "
        "pushes the object less. None: never. The learner's executor never does.",
    )
    chain_horizon: int | None = Field(
        8,
        ge=1,
        description="When exploiting (the testbench), a model acting through a learned space whose model drives "
        "primitives, and whose other contexts are that space's models' outcomes too (a push: object <- robot | "
        "object_offset), chooses its primitive by shooting sequences of this many commands through all their "
        "forward models at once: where the robot goes, what that does to the offset, and so to the object. None: "
        "never (inverse look-up, context planning, then the robot's own shooting). The learner's executor does "
        "only with chain_learning.",
    )
    chain_samples: int = Field(256, ge=1, description="Random command sequences a chained shooting draws first.")
    chain_refinements: int = Field(
        3, ge=0, description="Cross-entropy rounds of a chained shooting, each as many sequences again around the "
        "2 x shooting_elites best so far (always all of them: its rollouts are optimistic).",
    )
    chain_learning: bool = Field(
        False,
        description="The learner's executor chains too (chain_horizon must be set): its pushes then come from "
        "rollouts through the models instead of from re-enacting one example at a time.",
    )
    chain_step_cost: float | None = Field(
        None,
        ge=0.0,
        description="Cost of each command of a chained rollout's prefix, as a fraction of the squared gap to "
        "close: shorter pushes win ties. None: 1e-4 per command whatever the gap (the learners of docs/results.md), "
        "which within about 8 cm of a goal outweighs half the squared gap after a few commands, so that no "
        "slow fine push is ever accepted there.",
    )
    chain_spread: float = Field(
        0.0,
        ge=0.0,
        description="Weight of the outcome model's forward spread (InverseModel.forward_spread) in a chained "
        "rollout's error, summed over its commands: 1 scores a rollout by its expected squared error, so a push "
        "the evidence is split on (a full push or none) loses to one it agrees on. Above 0, a test acts when the "
        "mean still sees a push (CHAIN_GAIN) and the expected error is below the squared gap (standing still). "
        "0: the mean alone.",
    )
    chain_fallback: bool = Field(
        True,
        description="When exploiting, what a chained shooting that sees no push closing the gap gives way to: "
        "True, the inverse look-up and context planning (a re-approach to an example's pose, which can knock an "
        "object just pushed near its goal away again); False, a second search twice as far, and if that sees "
        "none either, the end of the pursuit where it got. The learner's executor always falls back.",
    )
    context_noise: float = Field(
        0.0,
        ge=0.0,
        description="Standard deviation (normalised) of the noise added to a context to reach while learning "
        "(SAGG-RIAC's exploration around the inverse prediction): a push from a neighbouring pose goes in a "
        "direction no example shows yet. The testbench never adds it. 0: off.",
    )


class LearnerConfig(_Frozen):
    """The exploration loop: ε-greedy between random policies (p2) and goals (p1)."""

    p_random: float = Field(0.2, ge=0.0, le=1.0, description="p2: probability of random policy exploration.")
    random_spaces: Literal["controllable", "primitive"] = Field(
        "controllable",
        description="Spaces random exploration draws from: 'controllable' (primitives and model outcomes, "
        "the paper) or 'primitive' only (random motor babbling).",
    )
    uniform_model_choice: float = Field(
        0.3, ge=0.0, le=1.0, description="Probability of choosing the model to practise uniformly, not by interest."
    )
    curiosity: float = Field(
        0.0,
        ge=0.0,
        le=1.0,
        description="Probability that a goal episode practises a model whose outcome's changes go with changes "
        "no model explains yet (chosen by lift - 1, see chime_core/engine/curiosity.py), toward the value its "
        "outcome had at one of those events: the object pushed to where the reward changed. 0: off (the paper).",
    )
    goals: Literal["absolute", "change"] = Field(
        "absolute",
        description="What a model's interest model draws: 'absolute' values of its outcome space (the paper), or "
        "'change': a change of at most goal_change from where the outcome is (DESIGN §4's 'reach +10 cm "
        "anywhere'); goals an object can reach within a reset period.",
    )
    goal_change: float = Field(
        0.25, gt=0.0, le=1.0, description="Largest change per dimension (normalised) a 'change' goal asks for."
    )
    hierarchy: HierarchyConfig = HierarchyConfig()
    execution: ExecutionConfig = ExecutionConfig()
