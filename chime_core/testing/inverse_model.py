"""``check_inverse_model``: an :class:`~chime_core.interfaces.InverseModel` factory against its contract.

The model learns ``outcome = A·policy + B·context``, a problem any learner
gets right with a few hundred examples, once with a context and once with a
context of dimension 0. The same calls are made on a twin built with an
equally seeded generator and on a pickled copy, and must be answered
identically.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from chime_core.interfaces import InverseModel, Prediction

from ._common import call, check_vector, fail, readonly, require, roundtrip

CHECK = "check_inverse_model"  # the prefix of this check's messages
N_INVERSE = 16  # inverse probes: a GP inverts by optimisation, so keep the check fast
N_SMALL = 20  # examples at the first probe: learning is judged from here to the end
N_PROBE = 50  # rows of the probe set every model is asked about
N_EXTRA = 10  # examples added to a model and its pickled copy before they are compared again
FORWARD_SHARE = 0.5  # the final forward error must stay below this share of predicting zero
EXACT_SHARE = 1e-3  # a forward error below this share of predicting zero counts as exact (need not shrink)
INVERSE_SHARE = 0.7  # inverse answers must miss their goals by less than this share of the zero policy's miss


@dataclass(frozen=True)
class Dims:
    """The dimensions a model is built with."""

    policy: int
    outcome: int
    context: int

    @property
    def text(self) -> str:
        return f"policy_dim={self.policy}, outcome_dim={self.outcome}, context_dim={self.context}"


@dataclass(frozen=True)
class Batch:
    """Examples, row by row."""

    policies: np.ndarray
    outcomes: np.ndarray
    contexts: np.ndarray

    def rows(self, start: int, stop: int | None = None) -> Batch:
        return Batch(self.policies[start:stop], self.outcomes[start:stop], self.contexts[start:stop])


@dataclass(frozen=True)
class Answers:
    """What a model said on the probe set: forward outcomes, and inverse policies for its first goals."""

    forward: np.ndarray
    inverse: np.ndarray

    def equals(self, other: Answers) -> bool:
        return np.array_equal(self.forward, other.forward) and np.array_equal(self.inverse, other.inverse)


class LinearProblem:
    """``outcome = A·policy + B·context``: any learner should get this right with a few hundred examples."""

    def __init__(self, dims: Dims, rng: np.random.Generator):
        self.dims = dims
        self.a = np.eye(dims.outcome, dims.policy) + 0.3 * rng.uniform(-1, 1, (dims.outcome, dims.policy))
        self.b = 0.5 * rng.uniform(-1, 1, (dims.outcome, dims.context))

    def outcomes(self, policies: np.ndarray, contexts: np.ndarray) -> np.ndarray:
        result: np.ndarray = policies @ self.a.T + contexts @ self.b.T
        return result

    def sample(self, n: int, rng: np.random.Generator) -> Batch:
        """Examples with policies and contexts uniform in ``[-0.5, 0.5]`` (range 1)."""
        policies = rng.uniform(-0.5, 0.5, (n, self.dims.policy))
        contexts = rng.uniform(-0.5, 0.5, (n, self.dims.context))
        return Batch(policies, self.outcomes(policies, contexts), contexts)


def _build(factory: Callable[..., InverseModel], dims: Dims, seed: int) -> InverseModel:
    p, o, k = dims.policy, dims.outcome, dims.context
    what = f"factory(policy_dim={p}, outcome_dim={o}, context_dim={k}, rng=...)"
    model = call(CHECK, what, factory, policy_dim=p, outcome_dim=o, context_dim=k, rng=np.random.default_rng(seed))
    require(
        isinstance(model, InverseModel),
        CHECK,
        f"{what} returned {type(model).__name__}, expected a subclass of chime_core.interfaces.InverseModel",
    )
    return model


def _add(model: InverseModel, data: Batch) -> None:
    p, o, k = data.policies, data.outcomes, data.contexts
    before = model.n_samples
    call(CHECK, f"add(policies {p.shape}, outcomes {o.shape}, contexts {k.shape})", model.add,
         readonly(p), readonly(o), readonly(k))
    after = model.n_samples
    require(
        isinstance(after, (int, np.integer)) and after == before + len(p),
        CHECK,
        f"n_samples went from {before} to {after!r} after adding {len(p)} examples",
    )


def _predict(model: InverseModel, goal: np.ndarray, context: np.ndarray, dims: Dims) -> Prediction:
    what = f"predict(goal {goal.shape}, context {context.shape})"
    pred = call(CHECK, what, model.predict, readonly(goal), readonly(context))
    require(
        isinstance(pred, Prediction),
        CHECK,
        f"{what} returned {type(pred).__name__}, expected chime_core.interfaces.Prediction",
    )
    check_vector(CHECK, f"{what}.policy", pred.policy, (dims.policy,))
    if pred.source_context is not None:
        check_vector(CHECK, f"{what}.source_context", np.asarray(pred.source_context, dtype=float), (dims.context,))
    require(
        isinstance(pred.distance, (int, float, np.floating, np.integer)) and float(pred.distance) >= 0,
        CHECK,
        f"{what}.distance is {pred.distance!r}, expected a float >= 0 (inf when there is no evidence)",
    )
    return pred


def _forward(model: InverseModel, policies: np.ndarray, contexts: np.ndarray, o: int) -> np.ndarray:
    what = f"forward(policies {policies.shape}, contexts {contexts.shape})"
    out = call(CHECK, what, model.forward, readonly(policies), readonly(contexts))
    return check_vector(CHECK, what, out, (len(policies), o))


def _forward_spread(model: InverseModel, policies: np.ndarray, contexts: np.ndarray, o: int) -> None:
    """``forward_spread`` returns ``forward``'s predictions and a finite variance >= 0 per row."""
    what = f"forward_spread(policies {policies.shape}, contexts {contexts.shape})"
    out: object = call(CHECK, what, model.forward_spread, readonly(policies), readonly(contexts))
    if not (isinstance(out, tuple) and len(out) == 2):
        fail(CHECK, f"{what} returned {type(out).__name__}, expected a "
             "tuple (predictions (n, outcome_dim), variances (n,))")
    mean = check_vector(CHECK, f"{what}[0]", out[0], (len(policies), o))
    variance = check_vector(CHECK, f"{what}[1]", out[1], (len(policies),))
    forward = _forward(model, policies, contexts, o)
    require(np.allclose(mean, forward, rtol=1e-9, atol=1e-12), CHECK, f"{what}'s predictions differ from forward()'s "
            f"(max diff {np.max(np.abs(mean - forward)):.3g}); they must be the same predictions")
    require(bool(np.all(variance >= 0.0)), CHECK, f"{what} returned a negative variance ({variance.min():.3g})")


def _behaviour(model: InverseModel, probe: Batch, dims: Dims) -> Answers:
    """Forward outcomes and inverse policies on a fixed probe set, to compare two models."""
    fwd = _forward(model, probe.policies, probe.contexts, dims.outcome)
    inv = np.stack([_predict(model, g, x, dims).policy
                    for g, x in zip(probe.outcomes[:N_INVERSE], probe.contexts)])
    return Answers(fwd, inv)


def _check_empty_predict(model: InverseModel, dims: Dims) -> None:
    """A new model counts no examples and refuses to predict with ValueError."""
    require(model.n_samples == 0, CHECK, f"a new model reports n_samples={model.n_samples!r}, expected 0")
    try:
        model.predict(readonly(np.zeros(dims.outcome)), readonly(np.zeros(dims.context)))
    except ValueError:
        pass
    except Exception as exc:
        fail(CHECK, f"predict() on an empty model raised {type(exc).__name__}: {exc}; expected ValueError")
    else:
        fail(CHECK, "predict() on an empty model returned a prediction; it must raise ValueError")


def _feed(model: InverseModel, data: Batch, probe: Batch, dims: Dims) -> tuple[Answers, Answers]:
    """Add 1, then 19, then the rest of ``data``, probing after 20 and at the end (same calls for every model).

    Returns the answers after ``N_SMALL`` examples and at the end.
    """
    for batch in (data.rows(0, 1), data.rows(1, N_SMALL)):
        _add(model, batch)
    small = _behaviour(model, probe, dims)
    _forward(model, probe.policies[:1], probe.contexts[:1], dims.outcome)
    _add(model, data.rows(N_SMALL))
    large = _behaviour(model, probe, dims)
    _forward_spread(model, probe.policies, probe.contexts, dims.outcome)
    return small, large


def _same_behaviour(a: InverseModel, b: InverseModel, probe: Batch, dims: Dims, who: str) -> None:
    _same_answers(_behaviour(a, probe, dims), _behaviour(b, probe, dims), who)


def _same_answers(ra: Answers, rb: Answers, who: str) -> None:
    require(
        ra.equals(rb),
        CHECK,
        f"{who} answered differently (forward max diff {np.max(np.abs(ra.forward - rb.forward)):.3g}, inverse max "
        f"diff {np.max(np.abs(ra.inverse - rb.inverse)):.3g}); all randomness must come from the rng passed to "
        "the factory",
    )


def _check_copies(model: InverseModel, problem: LinearProblem, probe: Batch, dims: Dims,
                  rng: np.random.Generator) -> None:
    """``interpolating()``, and with a context ``holding((0,))``, ``holding((0,), changes=True)`` and with
    ``near=0.1``, give None or a model of the same dimensions that answers, and neither it nor data given to
    the copy change the original's answers."""
    asks: list[tuple[str, Callable[[], InverseModel | None]]] = [("interpolating()", model.interpolating)]
    if dims.context:
        asks += [(f"holding((0,), changes={changes}, near={near})",
                  functools.partial(model.holding, (0,), changes=changes, near=near))
                 for changes, near in ((False, None), (True, None), (True, 0.1))]
    before = _behaviour(model, probe, dims)
    for asked, make in asks:
        copy = call(CHECK, asked, make)
        if copy is None:
            continue
        require(isinstance(copy, InverseModel), CHECK,
                f"{asked} must return an InverseModel or None, got {type(copy).__name__}")
        _behaviour(copy, probe, dims)  # shapes and finiteness, as for the model itself
        _add(copy, problem.sample(N_EXTRA, rng))
        _same_answers(_behaviour(model, probe, dims), before,
                      f"the model, after {asked} made a copy that was then given more data,")


def _rms(pred: np.ndarray, outcomes: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.sum((pred - outcomes) ** 2, axis=1))))


def _check_learning(problem: LinearProblem, probe: Batch, small: Answers, large: Answers, n_samples: int) -> None:
    """The forward error shrinks with data and ends well below predicting zero; inverse answers beat not moving."""
    outcomes, contexts = probe.outcomes, probe.contexts
    dims_text = problem.dims.text
    baseline = float(np.sqrt(np.mean(np.sum(outcomes**2, axis=1))))
    err_small, err_large = _rms(small.forward, outcomes), _rms(large.forward, outcomes)
    require(
        (err_large < err_small or err_large <= EXACT_SHARE * baseline) and err_large < FORWARD_SHARE * baseline,
        CHECK,
        f"forward() does not learn a linear map ({dims_text}): RMS error {err_small:.3g} with {N_SMALL} examples, "
        f"{err_large:.3g} with {n_samples}; predicting zero gives {baseline:.3g}",
    )
    goals, where = outcomes[:N_INVERSE], contexts[:N_INVERSE]
    reached = problem.outcomes(large.inverse, where)
    err_inv = float(np.mean(np.linalg.norm(reached - goals, axis=1)))
    still = float(np.mean(np.linalg.norm(problem.outcomes(np.zeros_like(large.inverse), where) - goals, axis=1)))
    require(
        err_inv < INVERSE_SHARE * still,
        CHECK,
        f"predict() does not invert a linear map ({dims_text}): its policies miss their goals by {err_inv:.3g} "
        f"on average after {n_samples} examples; the zero policy misses by {still:.3g}",
    )


def check_inverse_model(
    factory: Callable[..., InverseModel],
    *,
    policy_dim: int = 2,
    outcome_dim: int = 2,
    context_dim: int = 1,
    n_samples: int = 200,
    seed: int = 0,
) -> None:
    """Check an :class:`~chime_core.interfaces.InverseModel` factory against its contract.

    ``factory(policy_dim=, outcome_dim=, context_dim=, rng=)`` builds a model
    (what the registry passes at run time). Checked: ``predict`` raises
    ``ValueError`` while empty; ``add`` counts examples; ``predict`` returns a
    :class:`Prediction` whose policy has shape ``(policy_dim,)``; ``forward``
    returns ``(n, outcome_dim)``, and ``forward_spread`` the same predictions
    with a variance ``>= 0`` per row; a context of dimension 0 works; two models
    with equally seeded generators and the same data behave identically, and
    so does a pickled copy, also after more data; on ``outcome = A·policy +
    B·context`` in normalised units the forward error shrinks from 20 to
    ``n_samples`` examples and ends below half of predicting zero, and the
    inverse answers reach their goals better than not moving (a model
    already exact with 20 examples passes); ``holding`` and ``interpolating``
    give None or a copy that answers, and neither it nor data given to it
    change the original's answers.
    """
    rng = np.random.default_rng(seed)
    for dims in (Dims(policy_dim, outcome_dim, context_dim), Dims(policy_dim, outcome_dim, 0)):
        problem = LinearProblem(dims, rng)
        data = problem.sample(n_samples, rng)
        probe = problem.sample(N_PROBE, rng)
        model = _build(factory, dims, seed)
        _check_empty_predict(model, dims)

        small, large = _feed(model, data, probe, dims)
        _check_learning(problem, probe, small, large, n_samples)
        twin_small, twin_large = _feed(_build(factory, dims, seed), data, probe, dims)
        require(
            small.equals(twin_small) and large.equals(twin_large),
            CHECK,
            "two models built with equally seeded generators, given the same data and queries, answered "
            "differently; all randomness must come from the rng passed to the factory",
        )

        clone = roundtrip(CHECK, "an inverse model holding data", model)
        extra = problem.sample(N_EXTRA, rng)
        _add(model, extra)
        _add(clone, extra)
        _same_behaviour(model, clone, probe, dims, "a pickled copy of the model (then given the same extra data)")
        _check_copies(model, problem, probe, dims, rng)
