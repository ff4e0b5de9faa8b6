"""``check_environment``: an :class:`~chime_core.interfaces.Environment` against its contract.

The check reads the spaces, then runs one script of commands (every
primitive at its bounds, then uniform commands) several times: validated,
after ``reset`` on the same and on a new instance, around a snapshot, and
on a pickled copy. Any difference between runs that should agree is
reported with the first observation and space where they part.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from chime_core.interfaces import Environment
from chime_core.spaces import Space

from ._common import call, fail, fmt, require
from ._environment_runs import Command, EnvProbe, ObservationLayout, env_commands, first_difference, run_env
from ._environment_state import check_env_pickle, check_env_state

CHECK = "check_environment"  # the prefix of this check's messages


def _check_spaces(check: str, spaces: object, kind: str, attr: str) -> list[Space]:
    if not (isinstance(spaces, Sequence) and not isinstance(spaces, str)):
        fail(check, f"{attr} returned {type(spaces).__name__}, expected a list or tuple of Space")
    require(len(spaces) > 0, check, f"{attr} is empty: an environment needs at least one {kind} space")
    for s in spaces:
        if not isinstance(s, Space):
            fail(check, f"{attr} holds {type(s).__name__}, expected chime_core.spaces.Space")
        require(s.kind == kind, check, f"space {s.name!r} in {attr} has kind {s.kind!r}, expected {kind!r}")
        require(
            np.all(np.isfinite(s.lows)) and np.all(np.isfinite(s.highs)),
            check,
            f"space {s.name!r} has non-finite bounds {fmt(s.lows)}..{fmt(s.highs)}: spaces are bounded boxes",
        )
    return list(spaces)


def _env_spaces(check: str, env: Environment) -> tuple[list[Space], list[Space]]:
    """The primitive and the observable spaces, checked, and fixed between two reads."""
    prims = _check_spaces(check, call(check, "primitive_spaces", lambda: env.primitive_spaces), "primitive",
                          "primitive_spaces")
    obs = _check_spaces(check, call(check, "observable_spaces", lambda: env.observable_spaces), "observable",
                        "observable_spaces")
    for s in prims:
        require(not s.is_constant, check, f"primitive space {s.name!r} has zero range: nothing to command")
    names = [s.name for s in prims + obs]
    dupes = sorted({n for n in names if names.count(n) > 1})
    require(not dupes, check, f"space names must be unique across primitive and observable spaces; repeated: {dupes}")
    require(
        list(env.primitive_spaces) == prims and list(env.observable_spaces) == obs,
        check,
        "primitive_spaces / observable_spaces changed between two reads: spaces are fixed for an environment's life",
    )
    return prims, obs


def _build(env_factory: Callable[[], Environment]) -> Environment:
    env = call(CHECK, "env_factory()", env_factory)
    require(
        isinstance(env, Environment),
        CHECK,
        f"env_factory() returned {type(env).__name__}, expected a subclass of chime_core.interfaces.Environment",
    )
    return env


def _check_reset_determinism(
    probe: EnvProbe,
    env: Environment,
    env_factory: Callable[[], Environment],
    spaces: tuple[list[Space], list[Space]],
    commands: Sequence[Command],
    seed: int,
) -> None:
    """Shapes, bounds, step() at the bounds; then the same run after reset, on this and on a new instance."""
    c, layout = probe.check, probe.layout
    prims, obs_spaces = spaces
    run = run_env(probe, env, commands, seed)
    diff = first_difference(run, run_env(probe, env, commands, seed), layout, 0.0)
    require(
        diff is None,
        c,
        f"reset({seed}) twice on the same instance, then the same commands, gave different observations {diff}; "
        "reset() must restore the whole initial state and reseed the generator, and all randomness must come "
        "from that generator (no global RNG, no clock)",
    )
    other = call(c, "env_factory()", env_factory)
    require(
        [s for s in other.primitive_spaces] == prims and [s for s in other.observable_spaces] == obs_spaces,
        c,
        "two environments from the same factory declare different spaces",
    )
    diff = first_difference(run, run_env(probe, other, commands, seed), layout, 0.0)
    require(
        diff is None,
        c,
        f"two instances after reset({seed}) and the same commands gave different observations {diff}; all "
        "randomness must come from a generator seeded in reset() (no global RNG, no clock)",
    )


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
    (a physics engine copied mid-contact); restoring one snapshot twice must
    still agree bit for bit.
    """
    if isinstance(env_factory, Environment) or not callable(env_factory):
        raise TypeError(
            "check_environment takes a factory (e.g. lambda: MyEnv()), not an instance, so it can build fresh copies"
        )
    env = _build(env_factory)
    prims, obs_spaces = _env_spaces(CHECK, env)
    probe = EnvProbe(CHECK, ObservationLayout.of(obs_spaces), bounds_tol)
    commands = env_commands(prims, n_steps, seed)
    _check_reset_determinism(probe, env, env_factory, (prims, obs_spaces), commands, seed)
    check_env_state(probe, env, env_factory, commands, seed, restore_atol)
    check_env_pickle(probe, env, commands, seed, restore_atol)
