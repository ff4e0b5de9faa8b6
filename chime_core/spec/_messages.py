"""Pydantic's validation errors rewritten into one line per problem.

Each line names the dotted field, the bad value, what is valid (with a
"did you mean" for a misspelt key or component) and, for a component's
parameter, the plugin and distribution that provide it.
"""

from __future__ import annotations

import types
import typing
from collections.abc import Mapping, Sequence
from typing import Annotated, Any, Union

from pydantic import BaseModel

from chime_core.errors import did_you_mean
from chime_core.registry import KINDS, Component, Registry
from chime_core.spec._model import _Built

__all__ = ["describe_error", "short", "valid_keys"]


def _path(loc: Sequence[str | int]) -> str:
    out = ""
    for part in loc:
        out += f"[{part}]" if isinstance(part, int) else (f".{part}" if out else str(part))
    return out or "(top level)"


def short(value: Any, limit: int = 60) -> str:
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _installed(registry: Registry, kind: str) -> str:
    entries = []
    for c in registry.components(kind):
        dist = f", {c.distribution} {c.version}" if c.distribution else ""
        entries.append(f"{c.name} (plugin {c.plugin!r}{dist})")
    return ", ".join(entries) or "none"


def _unwrap_model(annotation: Any) -> type[BaseModel] | None:
    """The model class inside ``Model``, ``Model | None`` or ``Annotated[Model, ...]``."""
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return annotation
    origin = typing.get_origin(annotation)
    if origin is Annotated:
        return _unwrap_model(typing.get_args(annotation)[0])
    if origin is Union or origin is types.UnionType:
        models = [m for m in map(_unwrap_model, typing.get_args(annotation)) if m is not None]
        return models[0] if len(models) == 1 else None
    return None


def _model_at(model: type[BaseModel] | None, loc: Sequence[str | int]) -> type[BaseModel] | None:
    for part in loc:
        if model is None or not isinstance(part, str) or part not in model.model_fields:
            return None
        model = _unwrap_model(model.model_fields[part].annotation)
    return model


def valid_keys(model: type[BaseModel]) -> list[str]:
    keys = [field.alias or name for name, field in model.model_fields.items()]
    return sorted(keys, key=lambda k: k != "type")  # `type` first, the rest in declaration order


def describe_error(error: Mapping[str, Any], built: _Built, registry: Registry) -> tuple[str, bool]:
    """One line for one pydantic error; the flag says whether a component name was at fault."""
    loc = list(error["loc"])
    kind_error, value = error["type"], error.get("input")
    kind = loc[0] if loc and loc[0] in KINDS else None

    if kind and kind_error in ("union_tag_invalid", "union_tag_not_found", "chime_no_component"):
        names = registry.names(kind)
        if kind_error == "union_tag_invalid":
            tag = error["ctx"]["tag"]
            return (f"{kind}.type: unknown {kind} {tag!r}{did_you_mean(tag, names)}; "
                    f"installed: {_installed(registry, kind)}", True)
        if kind_error == "union_tag_not_found":
            return f"{kind}.type: missing; choose one of: {_installed(registry, kind)}", True
        wanted = value.get("type", value) if isinstance(value, dict) else value
        return f"{kind}: no {kind} is installed, so {short(wanted)} cannot be used", True
    if kind and len(loc) == 1 and kind_error == "missing":
        if not registry.names(kind):
            return f"{kind}: required, but no {kind} is installed", True
        return f"{kind}: required; choose a type from: {_installed(registry, kind)}", True
    if kind and len(loc) == 1 and kind_error == "model_attributes_type":
        hint = f"; write  {kind}: {{type: {value}}}" if isinstance(value, str) else ""
        return f"{kind}: expected a mapping with a 'type' key, got {short(value)}{hint}", False

    component: Component | None = None
    if kind and len(loc) >= 2:  # pydantic puts the union tag after the section name: drop it
        tag, loc = str(loc[1]), [kind, *loc[2:]]
        component = next((c for c in registry.components(kind) if c.name == tag), None)
        model = _model_at(built.variants[kind].get(tag), loc[1:-1])
    else:
        model = _model_at(built.model, loc[:-1])
    where = f" (parameter of {kind} {component.name!r} from {component.provider})" if component else ""
    path = _path(loc)

    if kind_error == "extra_forbidden":
        key = str(loc[-1])
        valid = valid_keys(model) if model is not None else []
        listing = f"; valid keys: {', '.join(valid)}" if valid else ""
        return f"{path}: unknown key{did_you_mean(key, valid)}{listing}{where}", False
    if kind_error == "missing":
        return f"{path}: required field missing{where}", False
    return f"{path}: {error['msg']} (got {short(value)}){where}", False
