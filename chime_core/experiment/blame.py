"""Which component a failure came from: an exception raised inside a plugin's code is reported by name.

A traceback from deep inside a world or a model tells a user neither which
component failed nor whose code to look at. The run's components are known
(the spec names them, the registry knows their plugins and distributions),
and the innermost frame of the traceback that runs code of one of their
packages says which one raised; :func:`blaming` turns that into one
line: ``environment 'x' (plugin 'p', distribution d 1.0) failed at iteration
N: ValueError: ...``.
"""

from __future__ import annotations

import traceback
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import Any

from chime_core.errors import ChimeError
from chime_core.registry import KINDS, Component, Registry

__all__ = ["ComponentFailure", "blamed", "blaming"]


class ComponentFailure(Exception):
    """A run's component raised: not a user error, and not a bug of CHIME's engine."""


def _package(module: str) -> str:
    return module.split(".")[0]


def _components(spec: Any, registry: Registry) -> list[Component]:
    found = []
    for kind in KINDS:
        try:
            found.append(registry.get(kind, spec.component_type(kind)))
        except (ChimeError, KeyError):  # not installed in this registry: nothing of it to blame
            continue
    return found


def blamed(exc: BaseException, spec: Any, registry: Registry) -> Component | None:
    """The run's component whose package the innermost frame of ``exc``'s traceback belongs to, if any."""
    components = _components(spec, registry)
    by_package: dict[str, list[Component]] = {}
    for component in components:
        module = getattr(component.factory, "__module__", None)
        if module and not module.startswith("chime_core"):
            by_package.setdefault(_package(module), []).append(component)
    for frame, _ in reversed(list(traceback.walk_tb(exc.__traceback__))):
        candidates = by_package.get(_package(str(frame.f_globals.get("__name__", ""))), [])
        if len(candidates) == 1:
            return candidates[0]
        if candidates:  # one package, several components (two models of one plugin): the frame's class decides
            owner = type(frame.f_locals.get("self")).__name__ if "self" in frame.f_locals else None
            named = [c for c in candidates if getattr(c.factory, "__name__", None) == owner]
            return named[0] if named else candidates[0]
    return None


@contextmanager
def blaming(spec: Any, registry: Registry, when: Callable[[], str], then: str = "") -> Iterator[None]:
    """Turn an exception from a plugin's code inside the block into a :class:`ComponentFailure`:
    ``kind 'name' (plugin, distribution) failed WHEN: Error: message`` followed by ``then``. ``when``
    is asked only then (the iteration a run had reached, say). CHIME's own errors, and exceptions from
    no plugin, pass through unchanged."""
    try:
        yield
    except ChimeError:
        raise
    except Exception as exc:
        component = blamed(exc, spec, registry)
        if component is None:
            raise
        raise ComponentFailure(f"{component.kind} {component.name!r} ({component.provider}) failed {when()}: "
                               f"{type(exc).__name__}: {exc}{then}") from exc
