"""The conformance kit on every installed component, and on components broken on purpose.

Three parts: (1) every component the registry finds (first-party plugins and
the chime-arm example) passes :func:`chime_core.testing.check_component`;
(2) small correct reference components, one per kind, pass the kit, so a
failure in (1) is the component's fault, not the kit's; (3) each contract
point the kit claims to check is caught, with a message that names it.
"""

from __future__ import annotations

import itertools
import re
from collections.abc import Callable
from importlib import metadata

import numpy as np
import pytest
from pydantic import BaseModel, ConfigDict, Field

from chime_core.errors import NoPlanError, PluginError
from chime_core.interfaces import (
    CompetenceMeasure,
    Environment,
    InterestModel,
    InverseModel,
    Planner,
    Prediction,
)
from chime_core.registry import Component, PluginLoadError, Registrar, Registry, load_registry
from chime_core.spaces import Space
from chime_core.testing import (
    check_competence,
    check_component,
    check_environment,
    check_interest_model,
    check_inverse_model,
    check_planner,
    parametrize_components,
)

# --------------------------------------------------------------------------- 1. installed components


@pytest.mark.parametrize("component", parametrize_components())
def test_installed_component_conforms(component):
    check_component(component)


def test_the_arm_is_among_the_checked_components():
    ids = [p.id for p in parametrize_components("environment")]
    assert "environment-arm" in ids


def test_only_plugins_not_written_yet_are_missing():
    """A first-party plugin that exists but fails to import must not silently drop out of the run above."""
    modules = {ep.name: ep.value for ep in metadata.entry_points(group="chime")}
    for error in load_registry().errors:
        expected = f"ModuleNotFoundError: No module named '{modules.get(error.plugin)}'"
        assert error.error == expected, f"{error}\n{error.detail}"


# --------------------------------------------------------------------------- 2. reference components


class PointEnv(Environment):
    """A point pushed by a 2-D command, plus a noise observable and a constant one."""

    def __init__(self):
        self._move = Space("move", "primitive", (-1.0, -1.0), (1.0, 1.0))
        self._obs = (
            Space("pos", "observable", (-5.0, -5.0), (5.0, 5.0)),
            Space("noise", "observable", (0.0,), (1.0,)),
            Space("const", "observable", (2.0,), (2.0,)),
        )
        self.reset(0)

    @property
    def primitive_spaces(self):
        return (self._move,)

    @property
    def observable_spaces(self):
        return self._obs

    def reset(self, seed):
        self._rng = np.random.default_rng(seed)
        self._pos = np.zeros(2)
        self._noise = self._rng.uniform(0, 1, 1)
        return self.observe()

    def observe(self):
        return np.concatenate([self._pos, self._noise, [2.0]])

    def step(self, primitive, value):
        self._pos = np.clip(self._pos + 0.5 * np.asarray(value), -5, 5)
        self._noise = self._rng.uniform(0, 1, 1)
        return self.observe()

    def get_state(self):
        return {"pos": self._pos.copy(), "noise": self._noise.copy(), "rng": self._rng.bit_generator.state}

    def set_state(self, state):
        self._pos, self._noise = state["pos"].copy(), state["noise"].copy()
        self._rng = np.random.default_rng()
        self._rng.bit_generator.state = state["rng"]


class LinearInverse(InverseModel):
    """Least squares ``outcome ≈ [policy, context, 1]·W``, inverted with the pseudo-inverse."""

    def __init__(self, policy_dim, outcome_dim, context_dim, rng):
        self.dims = (policy_dim, outcome_dim, context_dim)
        self._rows = np.empty((16, policy_dim + context_dim + outcome_dim))
        self._n = 0

    def add(self, policies, outcomes, contexts):
        batch = np.hstack([policies, contexts, outcomes])
        while self._n + len(batch) > len(self._rows):  # amortised growth
            self._rows = np.vstack([self._rows, np.empty_like(self._rows)])
        self._rows[self._n : self._n + len(batch)] = batch
        self._n += len(batch)

    def _weights(self):
        p, _, c = self.dims
        x = np.hstack([self._rows[: self._n, : p + c], np.ones((self._n, 1))])
        return np.linalg.lstsq(x, self._rows[: self._n, p + c :], rcond=None)[0]

    def predict(self, goal, context):
        if self._n == 0:
            raise ValueError("no example yet")
        p = self.dims[0]
        w = self._weights()
        rhs = goal - np.concatenate([context, [1.0]]) @ w[p:]
        return Prediction(policy=np.linalg.pinv(w[:p].T) @ rhs)

    def forward(self, policies, contexts):
        w = self._weights()
        return np.hstack([policies, contexts, np.ones((len(policies), 1))]) @ w

    @property
    def n_samples(self):
        return self._n


class StraightPlanner(Planner):
    """Equal steps on the segment, each within ``max_step``."""

    def plan(self, start, goal, model, rng):
        step = np.asarray(model.max_step, dtype=float)
        span = np.asarray(goal) - np.asarray(start)
        if np.any((np.abs(span) > 1e-9) & (step <= 0)):
            raise NoPlanError("the model never moved a dimension the goal needs")
        n = max(1, int(np.ceil(np.max(np.abs(span) / np.where(step > 0, step, np.inf)))))
        return [start + span * (i / n) for i in range(1, n + 1)]


class RandomInterest(InterestModel):
    """Uniform goals; interest = |change of mean competence| between the last two windows of 10."""

    def __init__(self, low, high):
        self.low, self.high = np.array(low, dtype=float), np.array(high, dtype=float)
        self._competences: list[float] = []

    def sample(self, rng):
        return rng.uniform(self.low, self.high)

    def update(self, goal, competence):
        self._competences.append(float(competence))

    @property
    def interest(self):
        c = self._competences
        return float(abs(np.mean(c[-10:]) - np.mean(c[-20:-10]))) if len(c) >= 20 else 0.0


def _knn_skill(x, y, k=5):
    """Leave-one-out k-NN R² of ``y`` from ``x`` (0 when ``y`` is constant)."""
    var = y.var(axis=0).sum()
    if var <= 1e-12 or x.shape[1] == 0:
        return 0.0
    d = ((x[:, None, :] - x[None, :, :]) ** 2).sum(axis=2)
    np.fill_diagonal(d, np.inf)
    near = np.argsort(d, axis=1)[:, :k]
    return 1.0 - ((y[near].mean(axis=1) - y) ** 2).sum(axis=1).mean() / var


class KnnCompetence(CompetenceMeasure):
    """Reach fraction for goals; k-NN skill gain over the context-only baseline for data."""

    def goal_competence(self, goal, reached):
        size = np.linalg.norm(goal)
        return float(np.clip(1.0 - np.linalg.norm(reached - goal) / size, 0.0, 1.0)) if size else 1.0

    def data_competence(self, outcomes, features, contexts, rng):
        jitter = 1e-9 * rng.standard_normal(features.shape)  # breaks distance ties, from the seeded rng only
        full = _knn_skill(np.hstack([features + jitter, contexts]), outcomes)
        return float(np.clip(full - max(0.0, _knn_skill(contexts, outcomes)), -1.0, 1.0))


def test_reference_components_pass_every_check():
    check_environment(PointEnv)
    check_inverse_model(LinearInverse)
    check_planner(StraightPlanner())
    check_interest_model(RandomInterest)
    check_competence(KnnCompetence())


# --------------------------------------------------------------------------- 3. broken environments


class OutOfBoundsEnv(PointEnv):
    def step(self, primitive, value):
        self._pos = self._pos + 4.0 * np.asarray(value)  # leaves ±5 after two steps, no clipping
        return self.observe()


class UnseededEnv(PointEnv):
    def step(self, primitive, value):
        super().step(primitive, value)
        self._noise = np.random.default_rng().uniform(0, 1, 1)  # not the generator seeded in reset()
        return self.observe()


class ShortObservationEnv(PointEnv):
    def observe(self):
        return super().observe()[:3]


class IntObservationEnv(PointEnv):
    def observe(self):
        return np.round(super().observe()).astype(np.int64)


class BufferEnv(PointEnv):
    def observe(self):
        self._buffer = getattr(self, "_buffer", np.zeros(4))
        self._buffer[:] = np.concatenate([self._pos, self._noise, [2.0]])
        return self._buffer


class LiveStateEnv(PointEnv):
    def step(self, primitive, value):
        self._pos += 0.5 * np.asarray(value)  # in place, so a reference in a snapshot follows along
        np.clip(self._pos, -5, 5, out=self._pos)
        self._noise = self._rng.uniform(0, 1, 1)
        return self.observe()

    def get_state(self):
        return {"pos": self._pos, "noise": self._noise.copy(), "rng": self._rng.bit_generator.state}


class ForgetfulStateEnv(PointEnv):
    def get_state(self):
        return {"pos": self._pos.copy(), "noise": self._noise.copy()}

    def set_state(self, state):
        self._pos, self._noise = state["pos"].copy(), state["noise"].copy()


class UnpicklableEnv(PointEnv):
    def __init__(self):
        super().__init__()
        self._log = lambda msg: None


class DuplicateNamesEnv(PointEnv):
    @property
    def observable_spaces(self):
        return (Space("move", "observable", (-5.0, -5.0), (5.0, 5.0)), *self._obs[1:])


class WrongKindEnv(PointEnv):
    @property
    def observable_spaces(self):
        return (Space("pos", "primitive", (-5.0, -5.0), (5.0, 5.0)), *self._obs[1:])


class RefusesBoundsEnv(PointEnv):
    def step(self, primitive, value):
        if np.any(np.abs(value) >= 1.0):
            raise ValueError("command out of range")
        return super().step(primitive, value)


class MutatesCommandEnv(PointEnv):
    def step(self, primitive, value):
        value *= 0.5
        return super().step(primitive, value)


class NameForSpaceEnv(PointEnv):
    @property
    def observable_spaces(self):
        return ("pos", *self._obs[1:])


class NoObservablesEnv(PointEnv):
    @property
    def observable_spaces(self):
        return ()


class UnboundedEnv(PointEnv):
    @property
    def observable_spaces(self):
        return (Space("pos", "observable", (-np.inf, -5.0), (5.0, 5.0)), *self._obs[1:])


class ConstantPrimitiveEnv(PointEnv):
    @property
    def primitive_spaces(self):
        return (Space("move", "primitive", (0.0, 0.0), (0.0, 0.0)),)


class ShrinkingSpacesEnv(PointEnv):
    @property
    def observable_spaces(self):
        self._reads = getattr(self, "_reads", 0) + 1
        return self._obs if self._reads == 1 else self._obs[:2]


class ResetDisagreesEnv(PointEnv):
    def reset(self, seed):
        return super().reset(seed) + np.array([0.0, 0.0, 0.01, 0.0])


class ListObservationEnv(PointEnv):
    def reset(self, seed):
        return list(super().reset(seed))


class NanObservationEnv(PointEnv):
    def observe(self):
        obs = super().observe()
        obs[2] = np.nan
        return obs


class NumberedEnv(PointEnv):
    """Each new instance gets the next number, so two instances can differ."""

    _numbers = itertools.count()

    def __init__(self):
        self.number = next(self._numbers)
        super().__init__()


class SpacesPerInstanceEnv(NumberedEnv):
    @property
    def observable_spaces(self):
        const = Space("const", "observable", (2.0,), (2.0 + self.number,))
        return (*self._obs[:2], const)


class InstanceSeededEnv(NumberedEnv):
    def reset(self, seed):
        return super().reset(seed + self.number)  # the instance, not only the seed, decides the noise


class UnpicklableStateEnv(PointEnv):
    def get_state(self):
        return {**super().get_state(), "log": lambda msg: None}


class SharedRestoreEnv(PointEnv):
    """Restores the snapshot's position array itself, then moves it in place: the snapshot changes."""

    def step(self, primitive, value):
        self._pos += 0.5 * np.asarray(value)
        np.clip(self._pos, -5, 5, out=self._pos)
        self._noise = self._rng.uniform(0, 1, 1)
        return self.observe()

    def set_state(self, state):
        super().set_state(state)
        self._pos = state["pos"]


class UnsavedGainEnv(PointEnv):
    """Draws a gain in reset() but leaves it out of the state: a new instance resumes with another gain."""

    def reset(self, seed):
        obs = super().reset(seed)
        self._gain = 0.5 + 0.01 * seed
        return obs

    def step(self, primitive, value):
        self._pos = np.clip(self._pos + self._gain * np.asarray(value), -5, 5)
        self._noise = self._rng.uniform(0, 1, 1)
        return self.observe()


class DriftingPickleEnv(PointEnv):
    def __setstate__(self, state):
        self.__dict__.update(state)
        self._pos = self._pos + 0.1  # as a world rebuilt imperfectly on unpickling


@pytest.mark.parametrize(
    "env_class, message",
    [
        (OutOfBoundsEnv, r"space 'pos' leaves its declared bounds"),
        (UnseededEnv, r"gave different observations .*space 'noise'.*all randomness must come from that generator"),
        (ShortObservationEnv, r"returned shape \(3,\), expected \(4,\) = sum of observable dims \(pos 2 \+ noise 1"),
        (IntObservationEnv, r"dtype int64, expected float64"),
        (BufferEnv, r"changed afterwards"),
        (LiveStateEnv, r"get_state\(\) must return copies"),
        (ForgetfulStateEnv, r"the generator too"),
        (UnpicklableEnv, r"pickle round trip of the environment failed"),
        (DuplicateNamesEnv, r"unique .* repeated: \['move'\]"),
        (WrongKindEnv, r"space 'pos' in observable_spaces has kind 'primitive'"),
        (RefusesBoundsEnv, r"step\('move', \[-1\., -1\.\]\) \[command 1\] raised ValueError"),
        (MutatesCommandEnv, r"read-only"),
        (NameForSpaceEnv, r"observable_spaces holds str, expected chime_core\.spaces\.Space"),
        (NoObservablesEnv, r"observable_spaces is empty: an environment needs at least one observable space"),
        (UnboundedEnv, r"space 'pos' has non-finite bounds \[-inf, +-5\.\]\.\.\[5\., 5\.\]: spaces are bounded"),
        (ConstantPrimitiveEnv, r"primitive space 'move' has zero range: nothing to command"),
        (ShrinkingSpacesEnv, r"primitive_spaces / observable_spaces changed between two reads"),
        (ResetDisagreesEnv, r"observe\(\) right after reset\(0\) gave .*, but reset\(0\) returned"),
        (ListObservationEnv, r"reset\(0\) returned list, expected a numpy array"),
        (NanObservationEnv, r"reset\(0\) returned non-finite values at \[\[2\]\]"),
        (SpacesPerInstanceEnv, r"two environments from the same factory declare different spaces"),
        (InstanceSeededEnv, r"two instances after reset\(0\) and the same commands gave different observations"),
        (UnpicklableStateEnv, r"get_state\(\) returned a dict that pickle cannot handle"),
        (SharedRestoreEnv, r"restoring the same snapshot twice gave different continuations .*set_state\(\) must copy"),
        (UnsavedGainEnv, r"a new instance given set_state\(snapshot\) diverged from the original run"),
        (DriftingPickleEnv, r"an unpickled copy of the environment diverged from the original at observation 0"),
    ],
)
def test_check_environment_catches(env_class, message):
    with pytest.raises(AssertionError, match=r"^check_environment: .*" + message):
        check_environment(env_class)


def test_check_environment_wants_a_factory():
    with pytest.raises(TypeError, match="factory"):
        check_environment(PointEnv())


def test_check_environment_names_a_non_environment():
    with pytest.raises(AssertionError, match="returned dict, expected a subclass"):
        check_environment(dict)


class DriftingCopyEnv(PointEnv):
    def set_state(self, state):
        super().set_state(state)
        self._pos = self._pos + 1e-10  # as a physics engine's copy taken mid-contact


def test_restore_atol_tolerates_a_copy_that_drifts_slightly():
    with pytest.raises(AssertionError, match="must return copies"):
        check_environment(DriftingCopyEnv)
    check_environment(DriftingCopyEnv, restore_atol=1e-8)


# --------------------------------------------------------------------------- broken inverse models


class WrongPolicyShape(LinearInverse):
    def predict(self, goal, context):
        pred = super().predict(goal, context)
        return Prediction(policy=np.append(pred.policy, 0.0))


class FlatForward(LinearInverse):
    def forward(self, policies, contexts):
        return super().forward(policies, contexts).ravel()


class SilentWhenEmpty(LinearInverse):
    def predict(self, goal, context):
        if self.n_samples == 0:
            return Prediction(policy=np.zeros(self.dims[0]))
        return super().predict(goal, context)


class IndexErrorWhenEmpty(LinearInverse):
    def predict(self, goal, context):
        if self.n_samples == 0:
            raise IndexError("empty")
        return super().predict(goal, context)


class GlobalRandomInverse(LinearInverse):
    def predict(self, goal, context):
        pred = super().predict(goal, context)
        return Prediction(policy=pred.policy + 1e-6 * np.random.default_rng().standard_normal(self.dims[0]))


class LearnsNothing(LinearInverse):
    def forward(self, policies, contexts):
        return np.zeros((len(policies), self.dims[1]))


class CountsWrong(LinearInverse):
    @property
    def n_samples(self):
        return min(super().n_samples, 10)


class NoContextAllowed(LinearInverse):
    def __init__(self, policy_dim, outcome_dim, context_dim, rng):
        if context_dim == 0:
            raise ValueError("context_dim must be positive")
        super().__init__(policy_dim, outcome_dim, context_dim, rng)


class SpreadOfOtherPredictions(LinearInverse):
    def forward_spread(self, policies, contexts):
        return self.forward(policies, contexts) + 0.1, np.zeros(len(policies))


class NegativeSpread(LinearInverse):
    def forward_spread(self, policies, contexts):
        return self.forward(policies, contexts), -np.ones(len(policies))


class SpreadAsList(LinearInverse):
    def forward_spread(self, policies, contexts):
        return [self.forward(policies, contexts), np.zeros(len(policies))]


class BarePolicy(LinearInverse):
    def predict(self, goal, context):
        return super().predict(goal, context).policy


class NegativeDistance(LinearInverse):
    def predict(self, goal, context):
        return Prediction(policy=super().predict(goal, context).policy, distance=-1.0)


class ForwardOnly(LinearInverse):
    def predict(self, goal, context):
        super().predict(goal, context)
        return Prediction(policy=np.zeros(self.dims[0]))


class StartsCounting(LinearInverse):
    @property
    def n_samples(self):
        return super().n_samples + 1


class ForgetsOnUnpickling(LinearInverse):
    def __setstate__(self, state):
        self.__dict__.update(state)
        self._rows = self._rows.copy()
        self._rows[0, -1] += 1.0  # one stored outcome comes back wrong


@pytest.mark.parametrize(
    "model_class, message",
    [
        (SpreadOfOtherPredictions, r"forward_spread\(.*predictions differ from forward\(\)'s"),
        (NegativeSpread, r"forward_spread\(.*returned a negative variance"),
        (WrongPolicyShape, r"predict\(goal \(2,\), context \(1,\)\)\.policy returned shape \(3,\), expected \(2,\)"),
        (FlatForward, r"forward\(policies \(50, 2\), contexts \(50, 1\)\) returned shape \(100,\), expected \(50, 2\)"),
        (SilentWhenEmpty, r"empty model returned a prediction; it must raise ValueError"),
        (IndexErrorWhenEmpty, r"empty model raised IndexError: empty; expected ValueError"),
        (GlobalRandomInverse, r"equally seeded generators.*answered differently"),
        (LearnsNothing, r"forward\(\) does not learn a linear map"),
        (CountsWrong, r"n_samples went from 1 to 10 after adding 19 examples|n_samples went from 10 to 10"),
        (NoContextAllowed, r"context_dim=0.*raised ValueError"),
        (SpreadAsList, r"forward_spread\(.*\) returned list, expected a tuple \(predictions"),
        (BarePolicy, r"predict\(goal \(2,\), context \(1,\)\) returned ndarray, expected .*\.Prediction"),
        (NegativeDistance, r"\.distance is -1\.0, expected a float >= 0"),
        (ForwardOnly, r"predict\(\) does not invert a linear map .* the zero policy misses by"),
        (StartsCounting, r"a new model reports n_samples=1, expected 0"),
        (ForgetsOnUnpickling, r"a pickled copy of the model \(then given the same extra data\) answered differently"),
    ],
)
def test_check_inverse_model_catches(model_class, message):
    with pytest.raises(AssertionError, match=r"^check_inverse_model: .*" + message):
        check_inverse_model(model_class)


# --------------------------------------------------------------------------- broken planners, interest, competence


class RuntimeErrorPlanner(StraightPlanner):
    def plan(self, start, goal, model, rng):
        if not np.any(model.max_step):
            raise RuntimeError("stuck")
        return super().plan(start, goal, model, rng)


class OptimisticPlanner(StraightPlanner):
    def plan(self, start, goal, model, rng):
        if not np.any(model.max_step):
            return [np.asarray(goal, dtype=float)]  # a plan, even though the model cannot move
        return super().plan(start, goal, model, rng)


class EmptyPlanner(StraightPlanner):
    def plan(self, start, goal, model, rng):
        return []


class JumpPlanner(StraightPlanner):
    def plan(self, start, goal, model, rng):
        if not np.any(model.max_step):
            raise NoPlanError("stuck")
        return [np.asarray(goal, dtype=float)]


class ShortPlanner(StraightPlanner):
    def plan(self, start, goal, model, rng):
        return super().plan(start, goal, model, rng)[:-2]


class JitteryPlanner(StraightPlanner):
    def plan(self, start, goal, model, rng):
        noise = np.random.default_rng()
        return [w + 1e-9 * noise.standard_normal(w.shape) for w in super().plan(start, goal, model, rng)]


class TuplePlanner(StraightPlanner):
    def plan(self, start, goal, model, rng):
        return tuple(super().plan(start, goal, model, rng))


class PaddedPlanner(StraightPlanner):
    def plan(self, start, goal, model, rng):
        return [np.append(w, 0.0) for w in super().plan(start, goal, model, rng)]


class NoneWhenStuckPlanner(StraightPlanner):
    def plan(self, start, goal, model, rng):
        if not np.any(model.max_step):
            return None
        return super().plan(start, goal, model, rng)


@pytest.mark.parametrize(
    "planner, message",
    [
        (RuntimeErrorPlanner(), r"raised RuntimeError: stuck; expected chime_core\.errors\.NoPlanError"),
        (OptimisticPlanner(), r"cannot move .* returned a plan of 1 waypoints; it must raise"),
        (EmptyPlanner(), r"returned an empty list"),
        (JumpPlanner(), r"hop 0 is .* more than 1\.5 model steps"),
        (ShortPlanner(), r"ends at .* from the goal"),
        (JitteryPlanner(), r"different plans"),
        (TuplePlanner(), r"returned tuple, expected a list of waypoints"),
        (PaddedPlanner(), r"waypoint 0 returned shape \(3,\), expected \(2,\)"),
        (NoneWhenStuckPlanner(), r"cannot move .* returned a plan of \? waypoints"),
        (object(), r"got object, expected an instance of a chime_core\.interfaces\.Planner subclass"),
    ],
)
def test_check_planner_catches(planner, message):
    with pytest.raises(AssertionError, match=r"^check_planner: .*" + message):
        check_planner(planner)


class OutsideInterest(RandomInterest):
    def sample(self, rng):
        return rng.uniform(self.low, self.high + 0.5)


class NegativeInterest(RandomInterest):
    @property
    def interest(self):
        c = self._competences
        return float(np.mean(c[-10:]) - np.mean(c[-20:-10])) if len(c) >= 20 else 0.0


class RejectsPerfectScores(RandomInterest):
    def update(self, goal, competence):
        if not 0.0 < competence < 1.0:
            raise ValueError("competence must be in (0, 1)")
        super().update(goal, competence)


class InPlaceInterest(RandomInterest):
    def __init__(self, low, high):
        super().__init__(low, high)
        low -= 0.0  # harmless
        high *= 2.0  # but this changes the caller's array


class NanInterest(RandomInterest):
    @property
    def interest(self):
        return float("nan") if len(self._competences) > 5 else 0.0


class ExtraDimensionInterest(RandomInterest):
    def sample(self, rng):
        return np.append(super().sample(rng), 0.0)


class ForgetsNothingOnUnpickling(RandomInterest):
    def __setstate__(self, state):
        self.__dict__.update(state)
        self._competences.append(1.0)  # a competence that was never reported


class LaterInPlaceInterest(RandomInterest):
    def __init__(self, low, high):
        super().__init__(low, high)
        self._given_high = high

    def update(self, goal, competence):
        super().update(goal, competence)
        if len(self._competences) == 50:
            self._given_high *= 2.0  # the caller's array, long after construction


@pytest.mark.parametrize(
    "factory, message",
    [
        (OutsideInterest, r"sample\(rng\) returned .* outside the goal box"),
        (NegativeInterest, r"interest after \d+ updates returned -?\d.*outside \[0, inf\]"),
        (RejectsPerfectScores, r"update\(.*, 0\) raised ValueError"),
        (InPlaceInterest, r"factory\(low=.*\) modified the low/high arrays passed to it"),
        (NanInterest, r"interest after 6 updates returned nan, expected a finite float"),
        (ExtraDimensionInterest, r"sample\(rng\) returned shape \(4,\), expected \(3,\)"),
        (ForgetsNothingOnUnpickling, r"a pickled copy of the interest model diverged at update 0"),
        (LaterInPlaceInterest, r"the low/high arrays passed to the factory were modified while the model ran"),
        (lambda low, high: 3, r"factory\(low=.*\) returned int, expected a subclass of chime_core\.interfaces"),
    ],
)
def test_check_interest_model_catches(factory, message):
    with pytest.raises(AssertionError, match=r"^check_interest_model: .*" + message):
        check_interest_model(factory)


class NoBaselineCompetence(KnnCompetence):
    def data_competence(self, outcomes, features, contexts, rng):
        return float(np.clip(_knn_skill(np.hstack([features, contexts]), outcomes), -1, 1))


class ConstantIsControlled(KnnCompetence):
    """The naive distance competence: zero change predicted perfectly looks perfectly controlled."""

    def data_competence(self, outcomes, features, contexts, rng):
        if outcomes.var() == 0:
            return 1.0
        return super().data_competence(outcomes, features, contexts, rng)


class ExpCompetence(KnnCompetence):
    def goal_competence(self, goal, reached):
        return float(np.exp(-np.linalg.norm(reached - goal) / np.linalg.norm(goal)))


class SignedCompetence(KnnCompetence):
    def goal_competence(self, goal, reached):
        return float(1.0 - np.linalg.norm(reached - goal) / np.linalg.norm(goal))


class BlindCompetence(KnnCompetence):
    def data_competence(self, outcomes, features, contexts, rng):
        return 0.0


class HalfHearted(KnnCompetence):
    def goal_competence(self, goal, reached):
        return 0.5 * super().goal_competence(goal, reached)


class DipsOnTheWay(KnnCompetence):
    def goal_competence(self, goal, reached):
        value = super().goal_competence(goal, reached)
        return 0.2 if 0.5 <= value <= 0.7 else value


class BoolCompetence(KnnCompetence):
    def goal_competence(self, goal, reached):
        return bool(super().goal_competence(goal, reached) > 0.5)


class NanDataCompetence(KnnCompetence):
    def data_competence(self, outcomes, features, contexts, rng):
        return float("nan")


class GlobalRandomCompetence(KnnCompetence):
    def data_competence(self, outcomes, features, contexts, rng):
        return super().data_competence(outcomes, features, contexts, rng) + 1e-6 * np.random.default_rng().random()


class SkillWithBaseline(KnnCompetence):
    """data_skill that still subtracts the context-only baseline: it would keep stand-in contexts."""

    def data_skill(self, outcomes, features, contexts, rng):
        return self.data_competence(outcomes, features, contexts, rng)


@pytest.mark.parametrize(
    "measure, message",
    [
        (NoBaselineCompetence(), r"\[white noise seen through its own last value\] is 0\.\d+; an uncontrollable"),
        (ConstantIsControlled(), r"\[a constant outcome\] is 1; an uncontrollable outcome must score <= 0\.15"),
        (ExpCompetence(), r"not moving is 0\.368; the contract says 0 is 'no better than not moving'"),
        (SignedCompetence(), r"\[overshoot\] returned -3, outside \[0, 1\]"),
        (BlindCompetence(), r"\[a linear function of the features\] is 0; a controllable outcome must score >= 0\.3"),
        (SkillWithBaseline(), r"data_skill\(.*\[white noise seen through its own last value\] is -?0\.\d+; an outcome "
                              r"the features and contexts predict must score >= 0\.3"),
        (HalfHearted(), r"goal_competence of a perfect reach is 0\.5, expected 1"),
        (DipsOnTheWay(), r"must not decrease as the reach nears the goal; along the way: \[0\.0, 0\.1"),
        (BoolCompetence(), r"\[perfect reach\] returned bool True, expected a float"),
        (NanDataCompetence(), r"\[a constant outcome\] returned nan, expected a finite float"),
        (GlobalRandomCompetence(), r"\[a constant outcome\] differs between two equally seeded calls"),
    ],
)
def test_check_competence_catches(measure, message):
    with pytest.raises(AssertionError, match=r"^check_competence: .*" + message):
        check_competence(measure)


# --------------------------------------------------------------------------- check_component and parametrize_components


class GoodParams(BaseModel):
    model_config = ConfigDict(extra="forbid")
    gain: float = Field(0.5, description="How far one command moves the point.")


class NoDefaultParams(BaseModel):
    model_config = ConfigDict(extra="forbid")
    gain: float = Field(description="How far one command moves the point.")


class LaxParams(BaseModel):
    gain: float = Field(0.5, description="How far one command moves the point.")


class UndocumentedParams(BaseModel):
    model_config = ConfigDict(extra="forbid")
    gain: float = 0.5


class NoSchemaParams(BaseModel):
    model_config = ConfigDict(extra="forbid")
    on_step: Callable[[], None] = Field(default=print, description="Called after each step.")


def _component(kind, factory, params=GoodParams):
    return Component(kind, "thing", factory, params, plugin="test-plugin", distribution="chime-test", version="9.9")


def test_check_component_builds_each_kind_with_its_runtime_kwargs():
    check_component(_component("environment", lambda params: PointEnv()))
    check_component(_component("inverse_model", lambda params, **runtime: LinearInverse(**runtime)))
    check_component(_component("planner", lambda params: StraightPlanner()))
    check_component(_component("interest", lambda params, low, high: RandomInterest(low, high)))
    check_component(_component("competence", lambda params: KnnCompetence()))


@pytest.mark.parametrize(
    "params, message",
    [
        (NoDefaultParams, r"cannot be built from \{\}: every field needs a default"),
        (LaxParams, r"set model_config = ConfigDict\(extra='forbid'\)"),
        (UndocumentedParams, r"fields without Field\(description=\.\.\.\): \['gain'\]"),
    ],
)
def test_check_component_checks_the_params_model(params, message):
    with pytest.raises(AssertionError, match=r"^environment 'thing' from plugin 'test-plugin' \(chime-test 9\.9\): "
                       r"check_component: params model \w+: " + message):
        check_component(_component("environment", lambda params: PointEnv(), params))


def test_check_component_names_the_component_that_failed():
    prefix = "environment 'thing' from plugin 'test-plugin' (chime-test 9.9): check_environment: "
    with pytest.raises(AssertionError, match=re.escape(prefix)):
        check_component(_component("environment", lambda params: OutOfBoundsEnv()))


def test_check_component_wants_a_json_schema_of_the_params_model():
    with pytest.raises(AssertionError, match=r"check_component: params model NoSchemaParams\.model_json_schema\(\) "
                       r"raised PydanticInvalidForJsonSchema"):
        check_component(_component("environment", lambda params: PointEnv(), NoSchemaParams))


def _cannot_build(params):
    raise RuntimeError("cannot build")


@pytest.mark.parametrize(
    "kind, message",
    [
        ("planner", r"check_planner: building with default params raised RuntimeError: cannot build"),
        ("competence", r"check_competence: building with default params raised RuntimeError: cannot build"),
        ("environment", r"check_environment: env_factory\(\) raised RuntimeError: cannot build"),
        ("weird", r"check_component: unknown kind 'weird'; known: environment, inverse_model, interest, planner"),
    ],
)
def test_check_component_names_a_component_that_cannot_be_built(kind, message):
    prefix = rf"^{kind} 'thing' from plugin 'test-plugin' \(chime-test 9\.9\): "
    with pytest.raises(AssertionError, match=prefix + message):
        check_component(_component(kind, _cannot_build))


def test_check_component_passes_options_to_the_kind_check():
    check_component(_component("environment", lambda params: PointEnv()), n_steps=3, seed=7)


def _registry_with(*components, errors=()):
    """A registry holding ``components``, added as ``chime_register`` adds them, and load ``errors``."""
    registry = Registry()
    for c in components:
        Registrar(registry, c.plugin, c.distribution, c.version).add(c.kind, c.name, c.factory, c.params)
    registry.errors.extend(errors)
    return registry


def test_parametrize_components_gives_one_param_per_component():
    registry = _registry_with(
        _component("environment", lambda params: PointEnv()),
        _component("planner", lambda params: StraightPlanner()),
    )
    params = parametrize_components(registry=registry)
    assert [p.id for p in params] == ["environment-thing", "planner-thing"]
    assert [p.id for p in parametrize_components("planner", registry=registry)] == ["planner-thing"]
    assert parametrize_components(distribution="chime_test", registry=registry)[0].values[0].kind == "environment"


def test_parametrize_components_fails_loudly_for_a_missing_distribution():
    registry = _registry_with(_component("planner", lambda params: StraightPlanner()))
    with pytest.raises(PluginError, match=r"no component from distribution 'chime-nope' is registered .*chime-test"):
        parametrize_components(distribution="chime-nope", registry=registry)
    with pytest.raises(ValueError, match="unknown kind 'planers'"):
        parametrize_components("planers", registry=registry)


def test_parametrize_components_reports_a_distribution_that_failed_to_load():
    registry = _registry_with(errors=[PluginLoadError("mine", "chime-mine", "ImportError: boom", "Traceback ...")])
    with pytest.raises(PluginError, match=r"plugin 'mine' \(from chime-mine\) failed to load: ImportError: boom"):
        parametrize_components(distribution="chime-mine", registry=registry)
