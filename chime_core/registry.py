"""The plugin manager and the registry of named components.

Loading follows tox 4: block the names listed in ``CHIME_BLOCK_PLUGINS``,
load the ``chime`` entry points (unless ``CHIME_DISABLE_PLUGIN_AUTOLOAD`` is
set), register extra in-process plugins, ``check_pending()`` so a misspelt
hook fails loudly, then call every plugin's ``chime_register``.

A plugin that fails to import or to register is recorded in
:attr:`Registry.errors` by name with its error — never swallowed, never fatal
to the others — and none of its components stays registered. Two plugins
registering the same (kind, name) is fatal and the message names both
providers.

Registering is light: a plugin may name its factory as ``"module:attribute"``
(a :class:`LazyFactory`), imported when the component is first built, and
list the modules its implementation needs (``requires``), which are looked
for without importing them. Commands that only read specs (``chime
validate``, ``schema``, ``plugins``) then import no plugin's implementation
and none of its heavy dependencies, and a missing dependency is still
reported when the plugins load.
"""

from __future__ import annotations

import importlib
import importlib.util
import os
import traceback
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from importlib import metadata
from typing import TYPE_CHECKING, Any, Literal, overload

import pluggy
from pydantic import BaseModel, ConfigDict, ValidationError

from chime_core import hookspecs
from chime_core.errors import PluginError, UnknownComponentError, did_you_mean
from chime_core.log import logger_for

if TYPE_CHECKING:
    from chime_core.interfaces import CompetenceMeasure, Environment, InterestModel, InverseModel, Planner

__all__ = [
    "AUTOLOAD_ENV",
    "BLOCK_ENV",
    "KINDS",
    "Component",
    "LazyFactory",
    "NoParams",
    "PluginLoadError",
    "Registrar",
    "Registry",
    "load_registry",
]

KINDS: tuple[str, ...] = ("environment", "inverse_model", "competence", "planner", "interest")
AUTOLOAD_ENV = "CHIME_DISABLE_PLUGIN_AUTOLOAD"
BLOCK_ENV = "CHIME_BLOCK_PLUGINS"


_Params = BaseModel | Mapping[str, Any] | None
_log = logger_for(__name__)


class NoParams(BaseModel):
    """Parameters of a component that takes none."""

    model_config = ConfigDict(extra="forbid")


class LazyFactory:
    """A factory named by ``"module:attribute"``, imported the first time it is called.

    It carries the target's ``__module__`` and ``__name__``, so that a failure is traced to the plugin's
    package (:mod:`chime_core.experiment.blame`) without importing it first.
    """

    def __init__(self, target: str):
        module, _, attribute = target.partition(":")
        if not module or not attribute or not all(part.isidentifier() for part in (*module.split("."), attribute)):
            raise ValueError(f"factory {target!r} must be 'package.module:attribute'")
        self.target = target
        self.__module__ = module
        self.__name__ = self.__qualname__ = attribute
        self._resolved: Callable[..., Any] | None = None

    def resolve(self) -> Callable[..., Any]:
        """The factory itself, imported now if it was not yet."""
        if self._resolved is None:
            found = getattr(importlib.import_module(self.__module__), self.__name__, None)
            if not callable(found):
                raise PluginError(f"factory {self.target!r}: module {self.__module__!r} has no callable "
                                  f"{self.__name__!r}")
            self._resolved = found
        return self._resolved

    def __call__(self, *args: Any, **kwargs: Any) -> Any:
        return self.resolve()(*args, **kwargs)

    def __repr__(self) -> str:
        return f"LazyFactory({self.target!r})"

    def __eq__(self, other: object) -> bool:
        return isinstance(other, LazyFactory) and other.target == self.target

    def __hash__(self) -> int:
        return hash(self.target)


def _check_importable(module: str) -> None:
    """Raise :class:`ModuleNotFoundError`, as importing would, if ``module`` cannot be found; imports at most
    its parent packages."""
    if importlib.util.find_spec(module) is None:
        raise ModuleNotFoundError(f"No module named {module!r}", name=module)


@dataclass(frozen=True)
class Component:
    """A named component: what the spec's ``type`` field refers to."""

    kind: str
    name: str
    factory: Callable[..., Any]
    params: type[BaseModel]
    plugin: str
    distribution: str | None = None
    version: str | None = None
    summary: str = ""

    @property
    def provider(self) -> str:
        """``plugin 'x' (dist 1.2)`` — for messages."""
        dist = f" ({self.distribution} {self.version})" if self.distribution else ""
        return f"plugin {self.plugin!r}{dist}"

    def build(self, params: BaseModel | Mapping[str, Any] | None = None, **runtime: Any) -> Any:
        """Validate ``params`` against this component's model and call the factory."""
        if params is None:
            params = {}
        if isinstance(params, BaseModel):
            params = params.model_dump(exclude={"type"})
        else:
            params = {k: v for k, v in params.items() if k != "type"}
        try:
            model = self.params.model_validate(params)
        except ValidationError as exc:
            raise PluginError(f"{self.kind} {self.name!r} from {self.provider}: invalid parameters:\n{exc}") from None
        return self.load()(model, **runtime)

    def load(self) -> Callable[..., Any]:
        """The factory, its module imported now if it was registered by name (:class:`LazyFactory`)."""
        factory = self.factory
        if isinstance(factory, LazyFactory):
            try:
                factory = factory.resolve()
            except PluginError as exc:
                raise PluginError(f"{self.kind} {self.name!r} from {self.provider}: {exc}") from None
        return factory


@dataclass(frozen=True)
class PluginLoadError:
    """A plugin that could not be imported or failed in ``chime_register``."""

    plugin: str
    distribution: str | None
    error: str
    detail: str = field(default="", compare=False)

    def __str__(self) -> str:
        dist = f" (from {self.distribution})" if self.distribution else ""
        return f"plugin {self.plugin!r}{dist} failed to load: {self.error}"


class Registrar:
    """What ``chime_register`` receives: adds components on behalf of one plugin."""

    def __init__(self, registry: Registry, plugin: str, distribution: str | None, version: str | None):
        self._registry = registry
        self._plugin = plugin
        self._distribution = distribution
        self._version = version

    def add(
        self,
        kind: str,
        name: str,
        factory: Callable[..., Any] | str,
        params: type[BaseModel] | None = None,
        summary: str | None = None,
        requires: Iterable[str] = (),
    ) -> None:
        """Register ``factory`` as component ``name`` of ``kind``.

        ``factory`` is a callable, or ``"module:attribute"`` naming one, imported when the component is first
        built: registering then imports nothing heavy, and ``params`` (a light module's class) is all that
        reading a spec needs. ``summary`` defaults to the first line of a callable factory's docstring (a named
        one is not imported for it: pass it). ``requires`` names the top-level modules the implementation
        imports; each is looked for now, without importing it, so that a missing one fails the plugin's
        loading as an eager import would (``ModuleNotFoundError: No module named ...``).
        """
        if kind not in KINDS:
            raise PluginError(
                f"plugin {self._plugin!r} registers {name!r} with unknown kind {kind!r}{did_you_mean(kind, KINDS)}; "
                f"valid kinds: {', '.join(KINDS)}"
            )
        if not name or not name.replace("_", "").replace("-", "").isalnum():
            raise PluginError(f"plugin {self._plugin!r}: component name {name!r} must be letters, digits, '_' or '-'")
        params = params or NoParams
        if not (isinstance(params, type) and issubclass(params, BaseModel)):
            raise PluginError(f"plugin {self._plugin!r}: params of {kind} {name!r} must be a pydantic BaseModel class")
        for module in requires:
            _check_importable(module)
        if isinstance(factory, str):
            try:
                factory = LazyFactory(factory)
            except ValueError as exc:
                raise PluginError(f"plugin {self._plugin!r}: {kind} {name!r}: {exc}") from None
            _check_importable(factory.__module__)
            summary = summary or ""
        elif not callable(factory):
            raise PluginError(f"plugin {self._plugin!r}: factory of {kind} {name!r} must be callable or "
                              f"'module:attribute', not {type(factory).__name__}")
        if summary is None:
            doc = getattr(factory, "__doc__", None) or ""
            summary = doc.strip().splitlines()[0] if doc.strip() else ""
        self._registry._add(
            Component(kind, name, factory, params, self._plugin, self._distribution, self._version, summary)
        )


class Registry:
    """All components by (kind, name), plus the plugins that failed to load."""

    def __init__(self) -> None:
        self._components: dict[tuple[str, str], Component] = {}
        self.errors: list[PluginLoadError] = []
        self.plugins: dict[str, tuple[str | None, str | None]] = {}

    def _add(self, component: Component) -> None:
        key = (component.kind, component.name)
        if key in self._components:
            first = self._components[key]
            raise PluginError(
                f"{component.kind} {component.name!r} is registered twice: by {first.provider} and by "
                f"{component.provider}; uninstall one or block it with {BLOCK_ENV}={component.plugin}"
            )
        self._components[key] = component

    def _drop_plugin(self, plugin: str) -> None:
        """Forget what ``plugin`` registered: it failed, and is reported in :attr:`errors` instead."""
        self._components = {key: c for key, c in self._components.items() if c.plugin != plugin}
        self.plugins.pop(plugin, None)

    def names(self, kind: str) -> list[str]:
        return sorted(name for k, name in self._components if k == kind)

    def components(self, kind: str | None = None) -> list[Component]:
        return [c for (k, _), c in sorted(self._components.items()) if kind is None or k == kind]

    def get(self, kind: str, name: str) -> Component:
        try:
            return self._components[(kind, name)]
        except KeyError:
            names = self.names(kind)
            hint = did_you_mean(name, names)
            choices = ", ".join(names) if names else "none installed"
            failed = "".join(f"\n  note: {e}" for e in self.errors)
            raise UnknownComponentError(
                f"unknown {kind} {name!r}{hint}; installed: {choices}{failed}"
            ) from None

    @overload
    def build(self, kind: Literal["environment"], name: str, params: _Params = None, **runtime: Any) -> Environment: ...
    @overload
    def build(self, kind: Literal["inverse_model"], name: str, params: _Params = None,
              **runtime: Any) -> InverseModel: ...
    @overload
    def build(self, kind: Literal["competence"], name: str, params: _Params = None,
              **runtime: Any) -> CompetenceMeasure: ...
    @overload
    def build(self, kind: Literal["planner"], name: str, params: _Params = None, **runtime: Any) -> Planner: ...
    @overload
    def build(self, kind: Literal["interest"], name: str, params: _Params = None, **runtime: Any) -> InterestModel: ...
    @overload
    def build(self, kind: str, name: str, params: _Params = None, **runtime: Any) -> Any: ...

    def build(self, kind: str, name: str, params: _Params = None, **runtime: Any) -> Any:
        """Component ``name`` of ``kind`` built from ``params`` (validated against its model) and the
        keyword arguments its kind's interface documents; typed by ``kind`` for a type checker."""
        return self.get(kind, name).build(params, **runtime)


def _distribution_of(ep: metadata.EntryPoint) -> tuple[str | None, str | None]:
    dist = getattr(ep, "dist", None)
    if dist is None:
        return None, None
    return dist.metadata["Name"], dist.version


def _blocked_from_env() -> list[str]:
    return [n.strip() for n in os.environ.get(BLOCK_ENV, "").split(",") if n.strip()]


def _autoload_from_env() -> bool:
    return os.environ.get(AUTOLOAD_ENV, "").strip().lower() in ("", "0", "false", "no")


def load_registry(
    *,
    autoload: bool | None = None,
    blocked: Iterable[str] = (),
    plugins: Mapping[str, object] | None = None,
) -> Registry:
    """Discover plugins and build the registry.

    ``autoload`` defaults to true unless ``CHIME_DISABLE_PLUGIN_AUTOLOAD`` is
    set; ``blocked`` adds to ``CHIME_BLOCK_PLUGINS``; ``plugins`` registers
    in-process plugin objects by name (used by tests and notebooks).
    """
    pm = pluggy.PluginManager(hookspecs.PROJECT)
    pm.add_hookspecs(hookspecs)
    registry = Registry()
    for name in [*_blocked_from_env(), *blocked]:
        pm.set_blocked(name)
    origin: dict[str, tuple[str | None, str | None]] = {}

    if _autoload_from_env() if autoload is None else autoload:
        for ep in sorted(metadata.entry_points(group=hookspecs.ENTRY_POINT_GROUP), key=lambda e: e.name):
            if pm.is_blocked(ep.name) or pm.has_plugin(ep.name):
                continue
            dist = _distribution_of(ep)
            try:
                plugin = ep.load()
            except Exception as exc:  # a broken plugin must not take the others down
                registry.errors.append(
                    PluginLoadError(ep.name, dist[0], f"{type(exc).__name__}: {exc}", traceback.format_exc())
                )
                continue
            pm.register(plugin, name=ep.name)
            origin[ep.name] = dist

    for name, plugin in (plugins or {}).items():
        if not pm.is_blocked(name):
            pm.register(plugin, name=name)
            origin[name] = (None, None)

    try:
        pm.check_pending()
    except pluggy.PluginValidationError as exc:
        name = pm.get_name(exc.plugin) or repr(exc.plugin)
        raise PluginError(f"plugin {name!r} implements a hook CHIME does not define: {exc}") from None

    for impl in pm.hook.chime_register.get_hookimpls():
        distribution, version = origin.get(impl.plugin_name, (None, None))
        registry.plugins[impl.plugin_name] = (distribution, version)
        try:
            impl.function(registry=Registrar(registry, impl.plugin_name, distribution, version))
        except PluginError:
            raise
        except Exception as exc:
            registry._drop_plugin(impl.plugin_name)
            registry.errors.append(PluginLoadError(
                impl.plugin_name, distribution, f"{type(exc).__name__}: {exc}", traceback.format_exc()
            ))
    for failure in registry.errors:
        _log.debug("%s\n%s", failure, failure.detail.rstrip())
    _log.info("plugins: %d loaded, %d failed; %d components", len(registry.plugins), len(registry.errors),
              len(registry._components))
    return registry
