"""The kit on registry components: ``check_component`` and ``parametrize_components``.

``check_component`` checks a component's parameters model, builds the
component with default parameters (and the runtime arguments of its kind)
and runs the check of its kind, prefixing failures with the component and
its provider. ``parametrize_components`` turns the installed components
into pytest parameters, so a plugin's test suite checks whatever it
registers.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

from chime_core.errors import PluginError

from ._common import call, fail, require
from .competence import check_competence
from .environment import check_environment
from .interest import check_interest_model
from .inverse_model import check_inverse_model
from .planner import check_planner

if TYPE_CHECKING:
    from pytest import ParameterSet

    from chime_core.registry import Component, Registry

CHECK = "check_component"  # the prefix of this check's own messages (the params model, the kind)


def _check_params_model(component: Component) -> None:
    """Defaults for every field, ``extra='forbid'``, a description per field, a JSON schema."""
    model = component.params
    label = f"params model {model.__name__}"
    try:
        model.model_validate({})
    except Exception as exc:
        fail(
            CHECK, f"{label}: cannot be built from {{}}: every field needs a default (a spec may omit them all): {exc}"
        )
    require(
        model.model_config.get("extra") == "forbid",
        CHECK,
        f"{label}: set model_config = ConfigDict(extra='forbid') so a misspelt parameter is an error",
    )
    missing = [name for name, f in model.model_fields.items() if not f.description]
    require(
        not missing, CHECK, f"{label}: fields without Field(description=...): {missing} (descriptions feed the docs)"
    )
    call(CHECK, f"{label}.model_json_schema()", model.model_json_schema)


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
        "planner": lambda: check_planner(call("check_planner", "building with default params", build), **options),
        "competence": lambda: check_competence(
            call("check_competence", "building with default params", build), **options
        ),
    }
    try:
        if component.kind not in checks:
            fail(CHECK, f"unknown kind {component.kind!r}; known: {', '.join(checks)}")
        _check_params_model(component)
        checks[component.kind]()
    except AssertionError as exc:
        raise AssertionError(f"{component.kind} {component.name!r} from {component.provider}: {exc}") from exc


def _normalise(name: str) -> str:
    """A distribution name as pip compares them: case, ``_`` and ``.`` do not matter."""
    return name.lower().replace("_", "-").replace(".", "-")


def _of_distribution(registry: Registry, components: list[Component], distribution: str) -> list[Component]:
    """The components of one distribution; a PluginError if it failed to load or provides none of them."""
    wanted = _normalise(distribution)
    broken = [e for e in registry.errors if e.distribution and _normalise(e.distribution) == wanted]
    if broken:
        raise PluginError("\n".join(f"{e}\n{e.detail}" for e in broken))
    return [x for x in components if x.distribution and _normalise(x.distribution) == wanted]


def parametrize_components(
    kind: str | None = None, *, distribution: str | None = None, registry: Registry | None = None
) -> list[ParameterSet]:
    """``pytest.param`` per installed component, for ``@pytest.mark.parametrize("component", ...)``.

    ``kind`` keeps one kind; ``distribution`` keeps the components of one
    installed distribution (yours) and fails loudly at collection if it did
    not load or provides nothing, rather than letting pytest skip an empty
    parameter set. ``registry`` defaults to :func:`~chime_core.registry.load_registry`.
    """
    import pytest  # only when called: the rest of the kit, and chime_core, run without pytest

    from chime_core.registry import KINDS, load_registry

    if kind is not None and kind not in KINDS:
        raise ValueError(f"unknown kind {kind!r}; valid kinds: {', '.join(KINDS)}")
    registry = registry if registry is not None else load_registry()
    components = registry.components(kind)
    if distribution is not None:
        components = _of_distribution(registry, components, distribution)
        if not components:
            installed = sorted({x.distribution or "(in-process)" for x in registry.components()})
            raise PluginError(
                f"no {kind or 'component'} from distribution {distribution!r} is registered "
                f"(distributions providing components: {', '.join(installed) or 'none'}); "
                "is it installed (pip install -e .) with an entry point in group 'chime'?"
            )
    return [pytest.param(x, id=f"{x.kind}-{x.name}") for x in components]
