"""The conformance kit: the interface contracts, as checks a plugin author runs.

Modelled on scikit-learn's ``check_estimator`` / ``parametrize_with_checks``
and Gymnasium's ``check_env``: each ``check_*`` function exercises one
interface of :mod:`chime_core.interfaces` on small problems whose answer is
known, and raises :class:`AssertionError` whose message starts with the
check's name and says which contract point failed, e.g.
``check_environment: step('joints', …) returned shape (5,), expected (7,) =
sum of observable dims (hand 2 + …)``.

In a plugin's own test suite::

    from chime_core.testing import check_component, check_environment, parametrize_components

    def test_arm_conforms():
        check_environment(lambda: ArmEnvironment())

    @pytest.mark.parametrize("component", parametrize_components(distribution="chime-arm"))
    def test_registered_components(component):
        check_component(component)

Every check is deterministic (its own seeded generators) and meant to take
well under two seconds on a reasonable component. The checks never use
``assert`` statements, so they also work under ``python -O``.
"""

from __future__ import annotations

import functools
import pickle
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING, Any, NoReturn

import numpy as np

from chime_core.errors import NoPlanError, PluginError
from chime_core.interfaces import (
    CompetenceMeasure,
    Environment,
    InterestModel,
    InverseModel,
    Planner,
    Prediction,
    StepModel,
)
from chime_core.spaces import Space

if TYPE_CHECKING:
    from chime_core.registry import Component, Registry

__all__ = [
    "check_competence",
    "check_component",
    "check_environment",
    "check_interest_model",
    "check_inverse_model",
    "check_planner",
    "parametrize_components",
]


# --------------------------------------------------------------------------- helpers


def _fail(check: str, message: str) -> NoReturn:
    raise AssertionError(f"{check}: {message}")


def _require(condition: Any, check: str, message: str) -> None:
    if not condition:
        _fail(check, message)


def _fmt(value: Any) -> str:
    """A short rendering of an array for messages."""
    return np.array2string(np.asarray(value, dtype=float), precision=4, separator=", ", threshold=8)


def _call(check: str, what: str, fn: Callable[..., Any], *args: Any, **kwargs: Any) -> Any:
    """Call ``fn``; an unexpected exception becomes an AssertionError naming the call."""
    try:
        return fn(*args, **kwargs)
    except Exception as exc:  # any failure of the component is a contract failure
        hint = ""
        if "read-only" in str(exc):
            hint = " (the kit passes read-only arrays: a component must not modify its inputs in place)"
        raise AssertionError(f"{check}: {what} raised {type(exc).__name__}: {exc}{hint}") from exc


def _readonly(value: Any) -> np.ndarray:
    """A float64 copy the component cannot write to (inputs belong to the caller)."""
    arr = np.array(value, dtype=float)
    arr.setflags(write=False)
    return arr


def _roundtrip(check: str, what: str, obj: Any) -> Any:
    """``pickle`` round trip; checkpoints and process pools depend on it."""
    try:
        return pickle.loads(pickle.dumps(obj))
    except Exception as exc:
        raise AssertionError(
            f"{check}: pickle round trip of {what} failed with {type(exc).__name__}: {exc} "
            "(components must pickle for checkpoints and worker processes: keep callbacks module-level, "
            "no open files or lambdas in attributes)"
        ) from exc


def _check_vector(check: str, what: str, value: Any, shape: tuple[int, ...], float64: bool = False) -> np.ndarray:
    """``value`` is a finite floating ndarray of ``shape``."""
    _require(
        isinstance(value, np.ndarray), check, f"{what} returned {type(value).__name__}, expected a numpy array"
    )
    _require(value.shape == shape, check, f"{what} returned shape {value.shape}, expected {shape}")
    if float64:
        _require(value.dtype == np.float64, check, f"{what} returned dtype {value.dtype}, expected float64")
    else:
        _require(
            np.issubdtype(value.dtype, np.floating), check, f"{what} returned dtype {value.dtype}, expected floats"
        )
    bad = ~np.isfinite(value)
    _require(not bad.any(), check, f"{what} returned non-finite values at {np.argwhere(bad).tolist()[:5]}")
    return value


def _check_scalar(check: str, what: str, value: Any, low: float, high: float) -> float:
    """``value`` is a real scalar inside ``[low, high]``."""
    _require(
        np.ndim(value) == 0 and isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(value, bool),
        check,
        f"{what} returned {type(value).__name__} {value!r}, expected a float",
    )
    v = float(value)
    _require(np.isfinite(v), check, f"{what} returned {v}, expected a finite float")
    _require(low <= v <= high, check, f"{what} returned {v:.6g}, outside [{low:g}, {high:g}]")
    return v


# --------------------------------------------------------------------------- environment


def _check_spaces(check: str, spaces: Any, kind: str, attr: str) -> list[Space]:
    _require(
        isinstance(spaces, Sequence) and not isinstance(spaces, str),
        check,
        f"{attr} returned {type(spaces).__name__}, expected a list or tuple of Space",
    )
    _require(len(spaces) > 0, check, f"{attr} is empty: an environment needs at least one {kind} space")
    for s in spaces:
        _require(isinstance(s, Space), check, f"{attr} holds {type(s).__name__}, expected chime_core.spaces.Space")
        _require(s.kind == kind, check, f"space {s.name!r} in {attr} has kind {s.kind!r}, expected {kind!r}")
        _require(
            np.all(np.isfinite(s.lows)) and np.all(np.isfinite(s.highs)),
            check,
            f"space {s.name!r} has non-finite bounds {_fmt(s.lows)}..{_fmt(s.highs)}: spaces are bounded boxes",
        )
    return list(spaces)


def _env_spaces(check: str, env: Environment) -> tuple[list[Space], list[Space]]:
    prims = _check_spaces(check, _call(check, "primitive_spaces", lambda: env.primitive_spaces), "primitive",
                          "primitive_spaces")
    obs = _check_spaces(check, _call(check, "observable_spaces", lambda: env.observable_spaces), "observable",
                        "observable_spaces")
    for s in prims:
        _require(not s.is_constant, check, f"primitive space {s.name!r} has zero range: nothing to command")
    names = [s.name for s in prims + obs]
    dupes = sorted({n for n in names if names.count(n) > 1})
    _require(not dupes, check, f"space names must be unique across primitive and observable spaces; repeated: {dupes}")
    _require(
        list(env.primitive_spaces) == prims and list(env.observable_spaces) == obs,
        check,
        "primitive_spaces / observable_spaces changed between two reads: spaces are fixed for an environment's life",
    )
    return prims, obs


class _Layout:
    """Where each observable space sits in the observation vector."""

    def __init__(self, spaces: list[Space]):
        self.spaces = spaces
        self.dim = sum(s.dim for s in spaces)
        bounds = np.cumsum([0] + [s.dim for s in spaces])
        self.slices = [slice(int(a), int(b)) for a, b in zip(bounds[:-1], bounds[1:])]

    @property
    def dims_text(self) -> str:
        return " + ".join(f"{s.name} {s.dim}" for s in self.spaces)

    def space_at(self, index: int) -> Space:
        for s, sl in zip(self.spaces, self.slices):
            if sl.start <= index < sl.stop:
                return s
        raise IndexError(index)


def _check_observation(check: str, what: str, obs: Any, layout: _Layout, bounds_tol: float) -> None:
    _require(isinstance(obs, np.ndarray), check, f"{what} returned {type(obs).__name__}, expected a numpy array")
    _require(
        obs.shape == (layout.dim,),
        check,
        f"{what} returned shape {obs.shape}, expected ({layout.dim},) = sum of observable dims ({layout.dims_text})",
    )
    _check_vector(check, what, obs, (layout.dim,), float64=True)
    for s, sl in zip(layout.spaces, layout.slices):
        tol = bounds_tol * s.range + 1e-9
        v = obs[sl]
        if np.any(v < s.lows - tol) or np.any(v > s.highs + tol):
            _fail(
                check,
                f"{what}: observation {_fmt(v)} of space {s.name!r} leaves its declared bounds "
                f"{_fmt(s.lows)}..{_fmt(s.highs)} (tolerance {bounds_tol:g} of the range); declare honest bounds",
            )


def _env_commands(prims: list[Space], n_steps: int, seed: int) -> list[tuple[str, np.ndarray]]:
    """Each primitive at its low and high bounds and one mixed corner, then ``n_steps`` uniform commands."""
    rng = np.random.default_rng(seed)
    commands: list[tuple[str, np.ndarray]] = []
    for s in prims:
        commands += [(s.name, s.lows), (s.name, s.highs)]
        if s.dim > 1:
            commands.append((s.name, np.where(np.arange(s.dim) % 2 == 0, s.lows, s.highs)))
    for i in rng.integers(len(prims), size=n_steps):
        commands.append((prims[i].name, prims[i].sample(rng)))
    return commands


def _run_env(
    check: str,
    env: Environment,
    commands: Sequence[tuple[str, np.ndarray]],
    layout: _Layout,
    bounds_tol: float,
    seed: int | None,
    validate: bool = True,
) -> np.ndarray:
    """Observations ``(1 + len(commands), dim)``: after ``reset(seed)`` (or now) and after each step."""
    if seed is None:
        first = _call(check, "observe()", env.observe)
        what0 = "observe()"
    else:
        first = _call(check, f"reset({seed})", env.reset, seed)
        what0 = f"reset({seed})"
    returned = [first]
    if validate:
        _check_observation(check, what0, first, layout, bounds_tol)
        again = _call(check, "observe()", env.observe)
        _require(
            np.array_equal(again, first),
            check,
            f"observe() right after {what0} gave {_fmt(again)}, but {what0} returned {_fmt(first)}",
        )
    copies = [np.array(first, dtype=float)]
    for k, (name, value) in enumerate(commands, 1):
        what = f"step({name!r}, {_fmt(value)}) [command {k}]"
        obs = _call(check, what, env.step, name, _readonly(value))
        if validate:
            _check_observation(check, what, obs, layout, bounds_tol)
            again = _call(check, "observe()", env.observe)
            _require(
                np.array_equal(again, obs),
                check,
                f"observe() after {what} gave {_fmt(again)}, but step() returned {_fmt(obs)}: "
                "step() must return observe(), and observe() must not change the world",
            )
        returned.append(obs)
        copies.append(np.array(obs, dtype=float))
    if validate:
        for k, (r, c) in enumerate(zip(returned, copies)):
            _require(
                np.array_equal(r, c),
                check,
                f"the array returned at command {k} changed afterwards: return a fresh array "
                "(e.g. .copy()), not an internal buffer the engine's dataset would share",
            )
    return np.stack(copies)


def _first_difference(a: np.ndarray, b: np.ndarray, layout: _Layout, atol: float) -> str | None:
    """``None`` if the runs agree within ``atol``, else where they first differ."""
    if a.shape != b.shape:
        return f"runs have shapes {a.shape} and {b.shape}"
    bad = np.abs(a - b) > atol
    if not bad.any():
        return None
    k, j = (int(x) for x in np.argwhere(bad)[0])
    s = layout.space_at(j)
    sl = layout.slices[layout.spaces.index(s)]
    return f"at observation {k} (0 = start), space {s.name!r}: {_fmt(a[k, sl])} vs {_fmt(b[k, sl])}"


def check_environment(
    env_factory: Callable[[], Environment],
    *,
    n_steps: int = 30,
    seed: int = 0,
    bounds_tol: float = 0.01,
    restore_atol: float = 0.0,
) -> None:
    """Check an :class:`~chime_core.interfaces.Environment` against its contract.

    ``env_factory()`` must build a fresh environment (it is called several
    times). Checked: spaces well-formed, of the right kind, with unique names;
    observations of shape ``(sum of observable dims,)``, float64, finite and
    within the declared bounds (± ``bounds_tol`` of each range); ``step()``
    accepts values at the bounds, returns ``observe()`` and a fresh array,
    does not modify its input; ``reset(seed)`` makes runs bit-identical for
    the same commands, on the same or a new instance; ``get_state`` /
    ``set_state`` (also through pickle, also on a new instance) continue
    exactly like the original; the environment itself pickles and its copy
    behaves the same. ``restore_atol`` loosens only the comparisons between
    an original and a restored copy, for engines that cannot copy exactly
    (pymunk mid-contact, DESIGN §6); restoring one snapshot twice must still
    agree bit for bit.
    """
    c = "check_environment"
    if isinstance(env_factory, Environment) or not callable(env_factory):
        raise TypeError(
            "check_environment takes a factory (e.g. lambda: MyEnv()), not an instance, so it can build fresh copies"
        )
    env = _call(c, "env_factory()", env_factory)
    _require(
        isinstance(env, Environment),
        c,
        f"env_factory() returned {type(env).__name__}, expected a subclass of chime_core.interfaces.Environment",
    )
    prims, obs_spaces = _env_spaces(c, env)
    layout = _Layout(obs_spaces)
    commands = _env_commands(prims, n_steps, seed)

    # Shapes, bounds, step() at the bounds; then reset determinism.
    run = _run_env(c, env, commands, layout, bounds_tol, seed)
    diff = _first_difference(run, _run_env(c, env, commands, layout, bounds_tol, seed), layout, 0.0)
    _require(
        diff is None,
        c,
        f"reset({seed}) twice on the same instance, then the same commands, gave different observations {diff}; "
        "reset() must restore the whole initial state and reseed the generator, and all randomness must come "
        "from that generator (no global RNG, no clock)",
    )
    other = _call(c, "env_factory()", env_factory)
    _require(
        [s for s in other.primitive_spaces] == prims and [s for s in other.observable_spaces] == obs_spaces,
        c,
        "two environments from the same factory declare different spaces",
    )
    diff = _first_difference(run, _run_env(c, other, commands, layout, bounds_tol, seed), layout, 0.0)
    _require(
        diff is None,
        c,
        f"two instances after reset({seed}) and the same commands gave different observations {diff}; all "
        "randomness must come from a generator seeded in reset() (no global RNG, no clock)",
    )

    _check_env_state(c, env, env_factory, commands, layout, bounds_tol, seed, restore_atol)

    # The environment object itself pickles and continues identically.
    half = len(commands) // 2
    head, tail = commands[:half], commands[half:]
    _run_env(c, env, head, layout, bounds_tol, seed, validate=False)
    clone = _roundtrip(c, "the environment", env)
    a = _run_env(c, env, tail, layout, bounds_tol, None, validate=False)
    b = _run_env(c, clone, tail, layout, bounds_tol, None, validate=False)
    diff = _first_difference(a, b, layout, restore_atol)
    _require(diff is None, c, f"an unpickled copy of the environment diverged from the original {diff}")


def _check_env_state(c, env, env_factory, commands, layout, bounds_tol, seed, restore_atol) -> None:
    """get_state / set_state: snapshots are detached, picklable, and fully determine the future."""
    half = len(commands) // 2
    head, tail = commands[:half], commands[half:]
    _run_env(c, env, head, layout, bounds_tol, seed, validate=False)
    state = _call(c, "get_state()", env.get_state)
    snap_obs = np.array(env.observe(), dtype=float)
    try:
        blob = pickle.dumps(state)
    except Exception as exc:
        raise AssertionError(
            f"{c}: get_state() returned a {type(state).__name__} that pickle cannot handle "
            f"({type(exc).__name__}: {exc}); snapshots go into checkpoints"
        ) from exc
    original = _run_env(c, env, tail, layout, bounds_tol, None, validate=False)

    # The live snapshot, after the environment ran on: it must not have followed the world.
    _call(c, "set_state(get_state())", env.set_state, state)
    now = np.array(env.observe(), dtype=float)
    _require(
        np.allclose(now, snap_obs, rtol=0, atol=restore_atol) if restore_atol else np.array_equal(now, snap_obs),
        c,
        f"after set_state(snapshot), observe() gave {_fmt(now)} instead of {_fmt(snap_obs)} seen when the "
        "snapshot was taken: get_state() must return copies, not references to live internals",
    )
    restored = _run_env(c, env, tail, layout, bounds_tol, None, validate=False)
    diff = _first_difference(original, restored, layout, restore_atol)
    _require(
        diff is None,
        c,
        f"after set_state(get_state()) the same commands gave different observations {diff}; the state must "
        "include everything, the generator too",
    )

    # One unpickled snapshot restored twice: bit-identical, whatever restore_atol says.
    snapshot = pickle.loads(blob)
    _call(c, "set_state(unpickled snapshot)", env.set_state, snapshot)
    first = _run_env(c, env, tail, layout, bounds_tol, None, validate=False)
    _call(c, "set_state(unpickled snapshot)", env.set_state, snapshot)
    second = _run_env(c, env, tail, layout, bounds_tol, None, validate=False)
    diff = _first_difference(first, second, layout, 0.0)
    _require(
        diff is None,
        c,
        f"restoring the same snapshot twice gave different continuations {diff}: set_state() must copy what it "
        "restores (the snapshot object must not change while the environment runs)",
    )
    diff = _first_difference(original, first, layout, restore_atol)
    _require(diff is None, c, f"a pickled snapshot, restored, diverged from the original run {diff}")

    # A new instance (a resumed run) restores the snapshot too.
    fresh = _call(c, "env_factory()", env_factory)
    _call(c, f"reset({seed + 1})", fresh.reset, seed + 1)
    _call(c, "set_state(snapshot) on a new instance", fresh.set_state, pickle.loads(blob))
    resumed = _run_env(c, fresh, tail, layout, bounds_tol, None, validate=False)
    diff = _first_difference(original, resumed, layout, restore_atol)
    _require(
        diff is None,
        c,
        f"a new instance given set_state(snapshot) diverged from the original run {diff}; resuming a "
        "checkpoint builds a new environment and restores its state",
    )


# --------------------------------------------------------------------------- inverse model


class _LinearProblem:
    """``outcome = A·policy + B·context``: any learner should get this right with a few hundred examples."""

    def __init__(self, policy_dim: int, outcome_dim: int, context_dim: int, rng: np.random.Generator):
        self.dims = (policy_dim, outcome_dim, context_dim)
        self.a = np.eye(outcome_dim, policy_dim) + 0.3 * rng.uniform(-1, 1, (outcome_dim, policy_dim))
        self.b = 0.5 * rng.uniform(-1, 1, (outcome_dim, context_dim))

    def outcomes(self, policies: np.ndarray, contexts: np.ndarray) -> np.ndarray:
        return policies @ self.a.T + contexts @ self.b.T

    def sample(self, n: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(policies, outcomes, contexts)``, policies and contexts uniform in ``[-0.5, 0.5]`` (range 1)."""
        p, _, c = self.dims
        policies = rng.uniform(-0.5, 0.5, (n, p))
        contexts = rng.uniform(-0.5, 0.5, (n, c))
        return policies, self.outcomes(policies, contexts), contexts


def _build_inverse(c: str, factory: Callable[..., InverseModel], dims: tuple[int, int, int], seed: int) -> InverseModel:
    p, o, k = dims
    what = f"factory(policy_dim={p}, outcome_dim={o}, context_dim={k}, rng=...)"
    model = _call(c, what, factory, policy_dim=p, outcome_dim=o, context_dim=k, rng=np.random.default_rng(seed))
    _require(
        isinstance(model, InverseModel),
        c,
        f"{what} returned {type(model).__name__}, expected a subclass of chime_core.interfaces.InverseModel",
    )
    return model


def _add(c: str, model: InverseModel, data: tuple[np.ndarray, np.ndarray, np.ndarray]) -> None:
    p, o, k = data
    before = model.n_samples
    _call(c, f"add(policies {p.shape}, outcomes {o.shape}, contexts {k.shape})", model.add,
          _readonly(p), _readonly(o), _readonly(k))
    after = model.n_samples
    _require(
        isinstance(after, (int, np.integer)) and after == before + len(p),
        c,
        f"n_samples went from {before} to {after!r} after adding {len(p)} examples",
    )


def _predict(c: str, model: InverseModel, goal: np.ndarray, context: np.ndarray, dims) -> Prediction:
    p, o, k = dims
    what = f"predict(goal {goal.shape}, context {context.shape})"
    pred = _call(c, what, model.predict, _readonly(goal), _readonly(context))
    _require(
        isinstance(pred, Prediction),
        c,
        f"{what} returned {type(pred).__name__}, expected chime_core.interfaces.Prediction",
    )
    _check_vector(c, f"{what}.policy", pred.policy, (p,))
    if pred.source_context is not None:
        _check_vector(c, f"{what}.source_context", np.asarray(pred.source_context, dtype=float), (k,))
    _require(
        isinstance(pred.distance, (int, float, np.floating, np.integer)) and float(pred.distance) >= 0,
        c,
        f"{what}.distance is {pred.distance!r}, expected a float >= 0 (inf when there is no evidence)",
    )
    return pred


def _forward(c: str, model: InverseModel, policies: np.ndarray, contexts: np.ndarray, o: int) -> np.ndarray:
    what = f"forward(policies {policies.shape}, contexts {contexts.shape})"
    out = _call(c, what, model.forward, _readonly(policies), _readonly(contexts))
    return _check_vector(c, what, out, (len(policies), o))


def _forward_spread(c: str, model: InverseModel, policies: np.ndarray, contexts: np.ndarray, o: int) -> None:
    """``forward_spread`` returns ``forward``'s predictions and a finite variance >= 0 per row."""
    what = f"forward_spread(policies {policies.shape}, contexts {contexts.shape})"
    out = _call(c, what, model.forward_spread, _readonly(policies), _readonly(contexts))
    _require(isinstance(out, tuple) and len(out) == 2, c, f"{what} returned {type(out).__name__}, expected a "
             "tuple (predictions (n, outcome_dim), variances (n,))")
    mean = _check_vector(c, f"{what}[0]", out[0], (len(policies), o))
    variance = _check_vector(c, f"{what}[1]", out[1], (len(policies),))
    forward = _forward(c, model, policies, contexts, o)
    _require(np.allclose(mean, forward, rtol=1e-9, atol=1e-12), c, f"{what}'s predictions differ from forward()'s "
             f"(max diff {np.max(np.abs(mean - forward)):.3g}); they must be the same predictions")
    _require(bool(np.all(variance >= 0.0)), c, f"{what} returned a negative variance ({variance.min():.3g})")


_N_INVERSE = 16  # inverse probes: a GP inverts by optimisation, so keep the check fast


def _behaviour(c: str, model: InverseModel, probe, dims) -> tuple[np.ndarray, np.ndarray]:
    """Forward outcomes and inverse policies on a fixed probe set, to compare two models."""
    policies, outcomes, contexts = probe
    fwd = _forward(c, model, policies, contexts, dims[1])
    inv = np.stack([_predict(c, model, g, x, dims).policy for g, x in zip(outcomes[:_N_INVERSE], contexts)])
    return fwd, inv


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
    already exact with 20 examples passes).
    """
    c = "check_inverse_model"
    rng = np.random.default_rng(seed)
    for dims in ((policy_dim, outcome_dim, context_dim), (policy_dim, outcome_dim, 0)):
        problem = _LinearProblem(*dims, rng)
        data = problem.sample(n_samples, rng)
        probe = problem.sample(50, rng)
        p, o, k = dims
        model = _build_inverse(c, factory, dims, seed)
        _require(model.n_samples == 0, c, f"a new model reports n_samples={model.n_samples!r}, expected 0")
        try:
            model.predict(_readonly(np.zeros(o)), _readonly(np.zeros(k)))
        except ValueError:
            pass
        except Exception as exc:
            _fail(c, f"predict() on an empty model raised {type(exc).__name__}: {exc}; expected ValueError")
        else:
            _fail(c, "predict() on an empty model returned a prediction; it must raise ValueError")

        model, small, large = _feed(c, model, data, probe, dims)
        _check_learning(c, problem, probe, small, large, dims, n_samples)
        twin, *twin_answers = _feed(c, _build_inverse(c, factory, dims, seed), data, probe, dims)
        _require(
            all(np.array_equal(x, y) for x, y in zip((*small, *large), (*twin_answers[0], *twin_answers[1]))),
            c,
            "two models built with equally seeded generators, given the same data and queries, answered "
            "differently; all randomness must come from the rng passed to the factory",
        )

        clone = _roundtrip(c, "an inverse model holding data", model)
        extra = problem.sample(10, rng)
        _add(c, model, extra)
        _add(c, clone, extra)
        _same_behaviour(c, model, clone, probe, dims, "a pickled copy of the model (then given the same extra data)")


def _feed(c: str, model: InverseModel, data, probe, dims):
    """Add 1, then 19, then the rest of ``data``, probing after 20 and at the end (same calls for every model)."""
    for batch in (tuple(a[:1] for a in data), tuple(a[1:20] for a in data)):
        _add(c, model, batch)
    small = _behaviour(c, model, probe, dims)
    _forward(c, model, probe[0][:1], probe[2][:1], dims[1])
    _add(c, model, tuple(a[20:] for a in data))
    large = _behaviour(c, model, probe, dims)
    _forward_spread(c, model, probe[0], probe[2], dims[1])
    return model, small, large


def _same_behaviour(c: str, a: InverseModel, b: InverseModel, probe, dims, who: str) -> None:
    fa, ia = _behaviour(c, a, probe, dims)
    fb, ib = _behaviour(c, b, probe, dims)
    _require(
        np.array_equal(fa, fb) and np.array_equal(ia, ib),
        c,
        f"{who} answered differently (forward max diff {np.max(np.abs(fa - fb)):.3g}, inverse max diff "
        f"{np.max(np.abs(ia - ib)):.3g}); all randomness must come from the rng passed to the factory",
    )


def _check_learning(c: str, problem: _LinearProblem, probe, small, large, dims, n_samples: int) -> None:
    policies, outcomes, contexts = probe
    dims_text = f"policy_dim={dims[0]}, outcome_dim={dims[1]}, context_dim={dims[2]}"

    def rms(pred: np.ndarray) -> float:
        return float(np.sqrt(np.mean(np.sum((pred - outcomes) ** 2, axis=1))))

    baseline = float(np.sqrt(np.mean(np.sum(outcomes**2, axis=1))))
    err_small, err_large = rms(small[0]), rms(large[0])
    _require(
        (err_large < err_small or err_large <= 1e-3 * baseline) and err_large < 0.5 * baseline,
        c,
        f"forward() does not learn a linear map ({dims_text}): RMS error {err_small:.3g} with 20 examples, "
        f"{err_large:.3g} with {n_samples}; predicting zero gives {baseline:.3g}",
    )
    goals, where = outcomes[:_N_INVERSE], contexts[:_N_INVERSE]
    reached = problem.outcomes(large[1], where)
    err_inv = float(np.mean(np.linalg.norm(reached - goals, axis=1)))
    still = float(np.mean(np.linalg.norm(problem.outcomes(np.zeros_like(large[1]), where) - goals, axis=1)))
    _require(
        err_inv < 0.7 * still,
        c,
        f"predict() does not invert a linear map ({dims_text}): its policies miss their goals by {err_inv:.3g} "
        f"on average after {n_samples} examples; the zero policy misses by {still:.3g}",
    )


# --------------------------------------------------------------------------- planner


class _LinearStepModel:
    """An unobstructed model: each step moves toward the target by at most ``max_step`` per dimension."""

    def __init__(self, max_step: np.ndarray):
        self._max_step = np.asarray(max_step, dtype=float)

    @property
    def max_step(self) -> np.ndarray:
        return self._max_step.copy()

    def step(self, states: np.ndarray, targets: np.ndarray) -> np.ndarray:
        states = np.asarray(states, dtype=float)
        return states + np.clip(np.asarray(targets, dtype=float) - states, -self._max_step, self._max_step)


class _StuckStepModel:
    """A model that has never moved: ``max_step`` zero, every step ends where it began."""

    def __init__(self, dim: int):
        self._dim = dim

    @property
    def max_step(self) -> np.ndarray:
        return np.zeros(self._dim)

    def step(self, states: np.ndarray, targets: np.ndarray) -> np.ndarray:
        return np.array(states, dtype=float)


def _plan(c: str, planner: Planner, start, goal, model: StepModel, seed: int) -> Any:
    what = f"plan(start {_fmt(start)}, goal {_fmt(goal)})"
    return what, _call(c, what, planner.plan, _readonly(start), _readonly(goal), model, np.random.default_rng(seed))


def check_planner(planner: Planner, *, dims: Sequence[int] = (2, 3), seed: int = 0) -> None:
    """Check a :class:`~chime_core.interfaces.Planner` against its contract.

    On an unobstructed model whose steps move at most ``max_step = 0.1`` per
    dimension, a plan from ``start`` to a ``goal`` ≈ 0.6–0.8 away must be a
    non-empty ``list`` of finite ``(dim,)`` arrays, hops no longer than
    1.5 steps, ending within one step of the goal; the same seed gives the
    same plan (also from a pickled copy); a model that cannot move
    (``max_step`` zero, ``step`` returns the state) makes it raise
    :class:`~chime_core.errors.NoPlanError`, not another exception.
    """
    c = "check_planner"
    _require(
        isinstance(planner, Planner),
        c,
        f"got {type(planner).__name__}, expected an instance of a chime_core.interfaces.Planner subclass",
    )
    for dim in dims:
        start = np.linspace(-0.4, -0.2, dim)
        goal = np.linspace(0.4, 0.1, dim)
        max_step = np.full(dim, 0.1)
        model = _LinearStepModel(max_step)
        what, plan = _plan(c, planner, start, goal, model, seed)
        _require(isinstance(plan, list), c, f"{what} returned {type(plan).__name__}, expected a list of waypoints")
        _require(len(plan) > 0, c, f"{what} returned an empty list; the last waypoint must be at (or near) the goal")
        for i, w in enumerate(plan):
            _check_vector(c, f"{what}: waypoint {i}", w, (dim,))
        path = np.vstack([start, *plan])
        hops = np.linalg.norm(np.diff(path, axis=0), axis=1)
        limit = 1.5 * float(np.linalg.norm(max_step))
        _require(
            hops.max() <= limit + 1e-9,
            c,
            f"{what}: hop {int(hops.argmax())} is {hops.max():.3g} long, more than 1.5 model steps "
            f"({limit:.3g}); each waypoint must be reachable in one step",
        )
        miss = float(np.max(np.abs(plan[-1] - goal)))
        _require(
            miss <= float(max_step.max()) + 1e-9,
            c,
            f"{what} on an unobstructed model ends at {_fmt(plan[-1])}, {miss:.3g} from the goal "
            f"(more than one step, {max_step.max():g})",
        )
        _, again = _plan(c, planner, start, goal, model, seed)
        _require(
            len(again) == len(plan) and all(np.array_equal(a, b) for a, b in zip(plan, again)),
            c,
            f"{what} twice with equally seeded generators gave different plans; use only the rng passed in",
        )
        clone = _roundtrip(c, "the planner", planner)
        _, copied = _plan(c, clone, start, goal, model, seed)
        _require(
            len(copied) == len(plan) and all(np.array_equal(a, b) for a, b in zip(plan, copied)),
            c,
            f"a pickled copy of the planner planned differently: {what}",
        )
        _check_no_plan(c, planner, start, goal, dim, seed)


def _check_no_plan(c: str, planner: Planner, start, goal, dim: int, seed: int) -> None:
    what = f"plan(start {_fmt(start)}, goal {_fmt(goal)}) on a model that cannot move (max_step 0)"
    try:
        plan = planner.plan(_readonly(start), _readonly(goal), _StuckStepModel(dim), np.random.default_rng(seed))
    except NoPlanError:
        return
    except Exception as exc:
        _fail(c, f"{what} raised {type(exc).__name__}: {exc}; expected chime_core.errors.NoPlanError")
    n = len(plan) if isinstance(plan, Sequence) else "?"
    _fail(c, f"{what} returned a plan of {n} waypoints; it must raise chime_core.errors.NoPlanError")


# --------------------------------------------------------------------------- interest


def _interest(c: str, model: InterestModel, when: str) -> float:
    value = _call(c, "interest", lambda: model.interest)
    return _check_scalar(c, f"interest {when}", value, 0.0, np.inf)


def _interest_run(c: str, model: InterestModel, low, high, n: int, rng: np.random.Generator, start: int = 0):
    """Sample, score with a synthetic competence that improves in one half of the box, update."""
    dim = len(low)
    trace = []
    for t in range(start, start + n):
        if t % 50 == 7:  # goals on the box's edges (from random exploration), and the extreme competences
            goal, competence = (low if t % 100 == 7 else high).copy(), float(t % 100 == 7)
        else:
            goal = _call(c, "sample(rng)", model.sample, rng)
            _check_vector(c, "sample(rng)", goal, (dim,))
            _require(
                np.all(goal >= low) and np.all(goal <= high),
                c,
                f"sample(rng) returned {_fmt(goal)}, outside the goal box {_fmt(low)}..{_fmt(high)}",
            )
            mid = (low[0] + high[0]) / 2
            skill = min(1.0, t / 200) if goal[0] > mid else 0.1
            competence = float(np.clip(skill + 0.05 * rng.standard_normal(), 0.0, 1.0))
        _call(c, f"update({_fmt(goal)}, {competence:.3g})", model.update, _readonly(goal), competence)
        trace.append((goal.copy(), _interest(c, model, f"after {t + 1} updates")))
    return trace


def _same_trace(c: str, a, b, who: str) -> None:
    for i, ((ga, ia), (gb, ib)) in enumerate(zip(a, b)):
        _require(
            np.array_equal(ga, gb) and ia == ib,
            c,
            f"{who} diverged at update {i}: goal {_fmt(ga)} vs {_fmt(gb)}, interest {ia:.6g} vs {ib:.6g}; "
            "use only the rng passed to sample()",
        )


def check_interest_model(
    factory: Callable[..., InterestModel],
    *,
    low: Sequence[float] = (-0.5, 0.0, -1.0),
    high: Sequence[float] = (0.5, 0.2, 1.0),
    n_updates: int = 300,
    seed: int = 0,
) -> None:
    """Check an :class:`~chime_core.interfaces.InterestModel` factory against its contract.

    ``factory(low=, high=)`` builds a model over the goal box (arrays, what
    the registry passes). Over ``n_updates`` goals scored by a synthetic
    competence that improves in half of the box (enough for region trees to
    split), checked: goals have shape ``(dim,)`` and lie in ``[low, high]``;
    ``update`` accepts competences in [0, 1] (0 and 1 included) and goals on
    the box's edges; ``interest`` is a finite float ≥ 0 throughout; equally
    seeded runs and a pickled copy behave identically; ``low``/``high`` are
    not modified; a one-dimensional box works.
    """
    c = "check_interest_model"
    low_a, high_a = np.asarray(low, dtype=float), np.asarray(high, dtype=float)
    for lo, hi, n in ((low_a, high_a, n_updates), (low_a[:1], high_a[:1], min(n_updates, 60))):
        what = f"factory(low={_fmt(lo)}, high={_fmt(hi)})"
        given_low, given_high = lo.copy(), hi.copy()
        models = []
        for _ in range(2):
            m = _call(c, what, factory, low=given_low, high=given_high)
            _require(
                isinstance(m, InterestModel),
                c,
                f"{what} returned {type(m).__name__}, expected a subclass of chime_core.interfaces.InterestModel",
            )
            _require(
                np.array_equal(given_low, lo) and np.array_equal(given_high, hi),
                c,
                f"{what} modified the low/high arrays passed to it; copy them",
            )
            _interest(c, m, "before any update")
            models.append(m)
        half = n // 2
        rng_a, rng_b = np.random.default_rng(seed), np.random.default_rng(seed)
        trace_a = _interest_run(c, models[0], lo, hi, half, rng_a)
        trace_b = _interest_run(c, models[1], lo, hi, half, rng_b)
        _same_trace(c, trace_a, trace_b, "two equally seeded runs")
        clone = _roundtrip(c, "the interest model", models[0])
        rng_clone = pickle.loads(pickle.dumps(rng_a))
        rest_a = _interest_run(c, models[0], lo, hi, n - half, rng_a, start=half)
        rest_clone = _interest_run(c, clone, lo, hi, n - half, rng_clone, start=half)
        _same_trace(c, rest_a, rest_clone, "a pickled copy of the interest model")
        _require(
            np.array_equal(given_low, lo) and np.array_equal(given_high, hi),
            c,
            "the low/high arrays passed to the factory were modified while the model ran; copy them",
        )


# --------------------------------------------------------------------------- competence


def check_competence(
    measure: CompetenceMeasure,
    *,
    n: int = 400,
    seed: int = 0,
    noise_tol: float = 0.15,
    control_min: float = 0.3,
) -> None:
    """Check a :class:`~chime_core.interfaces.CompetenceMeasure` against its contract.

    ``goal_competence``: a float in [0, 1]; 1 for a perfect reach; at most
    0.05 for not moving (the docstring's "0, no better than not moving");
    non-decreasing as the reach goes from 0 to the goal; in [0, 1] for
    overshoots and misses. ``data_competence`` on ``n`` examples: in
    [−1, 1]; at most ``noise_tol`` for a constant outcome, for independent
    noise, and for white noise seen through its own last value (the
    context-only baseline, DESIGN §5); at least ``control_min`` for a linear
    function of the features; identical for equally seeded generators and
    for a pickled copy; zero-column contexts accepted. ``data_skill`` on the
    same cases: at most ``noise_tol`` for what nothing predicts, at least
    ``control_min`` for the linear function and for the white noise seen
    through its last value (no baseline is subtracted), repeatable.
    """
    c = "check_competence"
    _require(
        isinstance(measure, CompetenceMeasure),
        c,
        f"got {type(measure).__name__}, expected an instance of a chime_core.interfaces.CompetenceMeasure subclass",
    )
    rng = np.random.default_rng(seed)
    for dim in (1, 2, 3):
        goal = rng.uniform(-0.5, 0.5, dim)
        goal += np.sign(goal) * 0.1  # away from zero: "not moving" must differ from the goal

        def score(reached: np.ndarray, label: str) -> float:
            what = f"goal_competence(goal {_fmt(goal)}, reached {_fmt(reached)}) [{label}]"
            value = _call(c, what, measure.goal_competence, _readonly(goal), _readonly(reached))
            return _check_scalar(c, what, value, 0.0, 1.0)

        perfect = score(goal, "perfect reach")
        _require(perfect >= 1 - 1e-6, c, f"goal_competence of a perfect reach is {perfect:.6g}, expected 1")
        still = score(np.zeros(dim), "not moving")
        _require(
            still <= 0.05,
            c,
            f"goal_competence of not moving is {still:.3g}; the contract says 0 is 'no better than not moving'",
        )
        ladder = [score(t * goal, f"{t:.1f} of the way") for t in np.linspace(0, 1, 11)]
        _require(
            all(b >= a - 1e-9 for a, b in zip(ladder, ladder[1:])),
            c,
            f"goal_competence must not decrease as the reach nears the goal; along the way: "
            f"{[round(v, 3) for v in ladder]}",
        )
        for label, reached in (("overshoot", 5 * goal), ("wrong way", -3 * goal), ("random", rng.normal(0, 1, dim))):
            score(reached, label)

    _check_data_competence(c, measure, n, seed, noise_tol, control_min)


def _check_data_competence(c, measure, n, seed, noise_tol, control_min) -> None:
    data_rng = np.random.default_rng(seed + 1)
    features = data_rng.uniform(-0.5, 0.5, (n, 2))
    none = np.zeros((n, 0))
    x = data_rng.uniform(-0.5, 0.5, (n + 1, 1))
    a = np.array([[0.8, -0.3], [0.2, 0.7]])
    cases = {
        "a constant outcome": (np.zeros((n, 1)), none),
        "independent noise": (data_rng.uniform(-0.5, 0.5, (n, 1)), none),
        "white noise seen through its own last value": (x[1:] - x[:-1], x[:-1]),
        "a linear function of the features": (features @ a.T + 0.01 * data_rng.standard_normal((n, 2)), none),
    }
    clone = _roundtrip(c, "the competence measure", measure)
    for label, what, value in _data_scores(c, "data_competence", measure, clone, features, cases, seed):
        if label == "a linear function of the features":
            _require(value >= control_min, c, f"{what} is {value:.3g}; a controllable outcome must score >= {control_min:g}")
        else:
            _require(
                value <= noise_tol,
                c,
                f"{what} is {value:.3g}; an uncontrollable outcome must score <= {noise_tol:g} (compare with the "
                "context-only baseline: skill(features + context) - max(0, skill(context)))",
            )
    # data_skill subtracts no baseline, so the contexts' own share of the prediction counts
    predicted = ("a linear function of the features", "white noise seen through its own last value")
    for label, what, value in _data_scores(c, "data_skill", measure, clone, features, cases, seed):
        if label in predicted:
            _require(value >= control_min, c, f"{what} is {value:.3g}; an outcome the features and contexts predict "
                     f"must score >= {control_min:g} (data_skill subtracts no context-only baseline)")
        else:
            _require(value <= noise_tol, c, f"{what} is {value:.3g}; an outcome nothing predicts must score <= {noise_tol:g}")


def _data_scores(c, name, measure, clone, features, cases, seed):
    """(label, call description, value in [-1, 1]) of method ``name`` on each case; once the caller has
    judged the value, the same call is checked to repeat, also on a pickled copy."""
    for label, (outcomes, contexts) in cases.items():
        what = f"{name}(outcomes {outcomes.shape}, features {features.shape}, contexts {contexts.shape}) [{label}]"

        def run(m: CompetenceMeasure) -> float:
            value = _call(c, what, getattr(m, name), _readonly(outcomes), _readonly(features), _readonly(contexts),
                          np.random.default_rng(seed))
            return _check_scalar(c, what, value, -1.0, 1.0)

        value = run(measure)
        yield label, what, value
        _require(run(measure) == value, c, f"{what} differs between two equally seeded calls; use only the rng passed in")
        _require(run(clone) == value, c, f"{what} differs for a pickled copy of the measure")


# --------------------------------------------------------------------------- registry components


def _check_params_model(component: Component) -> None:
    c = "check_component"
    model = component.params
    label = f"params model {model.__name__}"
    try:
        model.model_validate({})
    except Exception as exc:
        _fail(c, f"{label}: cannot be built from {{}}: every field needs a default (a spec may omit them all): {exc}")
    _require(
        model.model_config.get("extra") == "forbid",
        c,
        f"{label}: set model_config = ConfigDict(extra='forbid') so a misspelt parameter is an error",
    )
    missing = [name for name, f in model.model_fields.items() if not f.description]
    _require(not missing, c, f"{label}: fields without Field(description=...): {missing} (descriptions feed the docs)")
    _call(c, f"{label}.model_json_schema()", model.model_json_schema)


def check_component(component: Component, **options: Any) -> None:
    """Run the check of ``component.kind`` on a registry component built with default parameters.

    Also checks the parameters model (defaults for every field,
    ``extra='forbid'``, a description per field). ``options`` go to the
    kind's check (e.g. ``n_steps=``, ``restore_atol=`` for environments).
    Failures name the component and its provider.
    """
    build = functools.partial(component.build, None)
    checks: dict[str, Callable[[], None]] = {
        "environment": lambda: check_environment(build, **options),
        "inverse_model": lambda: check_inverse_model(build, **options),
        "interest": lambda: check_interest_model(build, **options),
        "planner": lambda: check_planner(_call("check_planner", "building with default params", build), **options),
        "competence": lambda: check_competence(
            _call("check_competence", "building with default params", build), **options
        ),
    }
    try:
        if component.kind not in checks:
            _fail("check_component", f"unknown kind {component.kind!r}; known: {', '.join(checks)}")
        _check_params_model(component)
        checks[component.kind]()
    except AssertionError as exc:
        raise AssertionError(f"{component.kind} {component.name!r} from {component.provider}: {exc}") from exc


def _normalise(name: str) -> str:
    return name.lower().replace("_", "-").replace(".", "-")


def parametrize_components(
    kind: str | None = None, *, distribution: str | None = None, registry: Registry | None = None
) -> list[Any]:
    """``pytest.param`` per installed component, for ``@pytest.mark.parametrize("component", ...)``.

    ``kind`` keeps one kind; ``distribution`` keeps the components of one
    installed distribution (yours) and fails loudly at collection if it did
    not load or provides nothing, rather than letting pytest skip an empty
    parameter set. ``registry`` defaults to :func:`~chime_core.registry.load_registry`.
    """
    import pytest

    from chime_core.registry import KINDS, load_registry

    if kind is not None and kind not in KINDS:
        raise ValueError(f"unknown kind {kind!r}; valid kinds: {', '.join(KINDS)}")
    registry = registry if registry is not None else load_registry()
    components = registry.components(kind)
    if distribution is not None:
        wanted = _normalise(distribution)
        broken = [e for e in registry.errors if e.distribution and _normalise(e.distribution) == wanted]
        if broken:
            raise PluginError("\n".join(f"{e}\n{e.detail}" for e in broken))
        components = [x for x in components if x.distribution and _normalise(x.distribution) == wanted]
        if not components:
            installed = sorted({x.distribution or "(in-process)" for x in registry.components()})
            raise PluginError(
                f"no {kind or 'component'} from distribution {distribution!r} is registered "
                f"(distributions providing components: {', '.join(installed) or 'none'}); "
                "is it installed (pip install -e .) with an entry point in group 'chime'?"
            )
    return [pytest.param(x, id=f"{x.kind}-{x.name}") for x in components]
