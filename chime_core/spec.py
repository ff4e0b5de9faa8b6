"""The run spec: one file that names every component and every knob of a run.

The spec model cannot be written down in advance, because the components are
whatever the installed plugins register. :func:`build_spec_model` therefore
builds it *after* plugins load (DESIGN §7): each component section
(``environment``, ``inverse_model``, ``competence``, ``planner``,
``interest``) is a union discriminated on ``type`` over the registry's
components of that kind, each member being the plugin's own params model plus
``type: Literal[name]``. Validation errors are rewritten into one line per
problem that names the field, the bad value, what is valid and which plugin
the parameter belongs to.

Typical use::

    registry = load_registry()
    spec = load_spec("room.yaml", registry, overrides=["planner.type=rrt"])
    resolved_spec_dict(spec)  # JSON-ready, every default filled in
"""

from __future__ import annotations

import copy
import json
import re
import tomllib
import types
import typing
import weakref
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any, Literal, Union

import yaml
from pydantic import BaseModel, BeforeValidator, ConfigDict, Field, ValidationError, create_model
from pydantic_core import PydanticCustomError

from chime_core.engine.config import LearnerConfig
from chime_core.errors import SpecError, did_you_mean
from chime_core.registry import KINDS, Component, Registry

__all__ = [
    "COMPONENT_DEFAULTS",
    "EvaluationConfig",
    "RunSpec",
    "apply_overrides",
    "build_spec_model",
    "load_spec",
    "load_spec_file",
    "resolved_spec_dict",
    "spec_json_schema",
    "validate_spec",
]

#: The component a section falls back to when the spec omits it (if installed).
COMPONENT_DEFAULTS: dict[str, str] = {
    "inverse_model": "knn",
    "competence": "knn_gain",
    "planner": "straight_line",
    "interest": "sagg_riac",
}

SUFFIXES = (".yaml", ".yml", ".toml", ".json")


class EvaluationConfig(BaseModel):
    """When and how the learner is tested on goals it did not choose."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    every: int = Field(500, ge=0, description="Iterations between two evaluations (0 = never evaluate).")
    goals: int = Field(20, ge=1, description="Test goals per model at each evaluation.")
    seed: int = Field(12345, ge=0, description="Seed of the test bench, the same for every run to compare.")
    step_budget: int | None = Field(
        None, ge=1, description="Primitives allowed per test goal (default: learner.execution.step_budget)."
    )
    models: list[str] | None = Field(
        None,
        description="Outcome spaces tested (default: the environment's ground-truth outcomes if it declares "
        "them, else every model present). A space without a model yet scores 0.",
    )
    goal_radius: float = Field(
        0.2, gt=0.0, le=1.0,
        description="Size (normalised) of the requested changes when the environment proposes no test goals.",
    )
    start: Literal["reset", "current"] = Field(
        "reset",
        description="Where test cases start: 'reset' (fixed states from evaluation.seed, the same at every "
        "evaluation) or 'current' (a copy of the run's world as it is now, goals still seeded: shows a world "
        "change, e.g. an object taken away, in the scores).",
    )
    environment: dict[str, Any] = Field(
        default_factory=dict,
        description="Parameters of the environment changed for the testbench's own instance only, e.g. "
        "{reset_every: 0} so that a step_budget longer than the room's reset period is not cut short by the "
        "reset. Checked against the environment's parameters; needs start: reset.",
    )
    execution: dict[str, Any] = Field(
        default_factory=dict,
        description="Settings of learner.execution changed for the testbench only, e.g. {tolerance: 0.025, "
        "context_budget: 12}: how closely and patiently a test pursues its goal, a choice of the test protocol "
        "like step_budget (which has its own key). context_noise never applies to tests.",
    )


class RunSpec(BaseModel):
    """Base of every spec model that :func:`build_spec_model` builds."""

    model_config = ConfigDict(extra="forbid", frozen=True, title="CHIME run spec")

    if TYPE_CHECKING:  # the fields build_spec_model adds, for readers and type checkers
        name: str
        seed: int
        iterations: int
        output: str | None
        environment: BaseModel
        inverse_model: BaseModel
        competence: BaseModel
        planner: BaseModel
        interest: BaseModel
        learner: LearnerConfig
        evaluation: EvaluationConfig
        checkpoint_every: int
        keep_learner: bool

    def component(self, kind: str) -> BaseModel:
        """The section of component ``kind``: its params model instance, with ``type``."""
        if kind not in KINDS:
            raise KeyError(f"unknown component kind {kind!r}; valid kinds: {', '.join(KINDS)}")
        return getattr(self, kind)

    def test_environment(self) -> BaseModel:
        """The environment section the testbench builds its own instance from: ``environment``
        with ``evaluation.environment`` applied (:func:`validate_spec` has checked it)."""
        if not self.evaluation.environment:
            return self.environment
        merged = {**self.environment.model_dump(), **self.evaluation.environment}
        return type(self.environment).model_validate(merged)

    def test_execution(self) -> Any:
        """``learner.execution`` with ``evaluation.execution`` applied (:func:`validate_spec` has checked it)."""
        if not self.evaluation.execution:
            return self.learner.execution
        merged = {**self.learner.execution.model_dump(), **self.evaluation.execution}
        return type(self.learner.execution).model_validate(merged)

    def run_folder(self) -> Path:
        """``output`` if given, else ``runs/<name>-seed<seed>``."""
        return Path(self.output) if self.output else Path("runs") / f"{self.name}-seed{self.seed}"


# --------------------------------------------------------------------------- building


@dataclass(frozen=True)
class _Built:
    signature: tuple[tuple[str, str, type[BaseModel]], ...]
    model: type[RunSpec]
    variants: dict[str, dict[str, type[BaseModel]]]


_CACHE: weakref.WeakKeyDictionary[Registry, _Built] = weakref.WeakKeyDictionary()


def _variant_model(component: Component) -> type[BaseModel]:
    """The plugin's params model plus ``type: Literal[name]``, closed to unknown keys."""
    doc = " — ".join(part for part in (component.summary, f"from {component.provider}") if part)
    return create_model(
        f"{component.kind}__{component.name.replace('-', '_')}",
        __base__=component.params,
        __doc__=doc,
        __module__=__name__,
        __cls_kwargs__={"extra": "forbid", "frozen": True, "title": f"{component.kind} {component.name}"},
        type=(Literal[component.name], Field(description=f"Selects {component.kind} {component.name!r}.")),
    )


def _none_installed(kind: str):
    def fail(value: Any) -> Any:
        raise PydanticCustomError("chime_no_component", "no {kind} is installed", {"kind": kind})

    return Annotated[Any, BeforeValidator(fail)]


def _section_field(kind: str, variants: dict[str, type[BaseModel]]) -> tuple[Any, Any]:
    names = ", ".join(variants) or "none installed"
    description = f"The {kind}: `type` is one of {names}; the other keys are its parameters."
    if not variants:
        return _none_installed(kind), Field(..., description=description)
    annotation = Annotated[Union[tuple(variants.values())], Field(discriminator="type")]  # noqa: UP007
    default_name = COMPONENT_DEFAULTS.get(kind)
    if default_name in variants:
        try:
            default = variants[default_name](type=default_name)
        except ValidationError:  # a params model without defaults: the section stays required
            return annotation, Field(..., description=description)
        return annotation, Field(default, description=f"{description} Default: {default_name}.")
    return annotation, Field(..., description=description)


def build_spec_model(registry: Registry) -> type[RunSpec]:
    """The pydantic model of a spec for the components in ``registry``.

    Cached per registry (rebuilt if its components changed).
    """
    return _built(registry).model


def _built(registry: Registry) -> _Built:
    signature = tuple((c.kind, c.name, c.params) for c in registry.components())
    cached = _CACHE.get(registry)
    if cached is not None and cached.signature == signature:
        return cached
    variants = {kind: {c.name: _variant_model(c) for c in registry.components(kind)} for kind in KINDS}
    fields: dict[str, Any] = {
        "name": (
            str,
            Field(
                "chime",
                pattern=r"^[A-Za-z0-9][A-Za-z0-9_.-]*$",
                description="Name of the run; the default run folder is runs/<name>-seed<seed>.",
            ),
        ),
        "seed": (int, Field(0, ge=0, description="Root seed: every generator of the run derives from it.")),
        "iterations": (int, Field(..., ge=1, description="Exploration budget: primitives to execute.")),
        "output": (
            str | None,
            Field(None, description="Run folder (default runs/<name>-seed<seed>); `chime run -o` overrides it."),
        ),
    }
    for kind in KINDS:
        fields[kind] = _section_field(kind, variants[kind])
    fields["learner"] = (
        LearnerConfig,
        Field(LearnerConfig(), description="The exploration loop, hierarchy update and execution."),
    )
    fields["evaluation"] = (
        EvaluationConfig,
        Field(EvaluationConfig(), description="When and how the learner is tested."),
    )
    fields["checkpoint_every"] = (
        int,
        Field(
            1000,
            ge=0,
            description="Iterations between two checkpoints of the whole learner in the run folder "
            "(0 = none); `chime resume RUN_DIR` continues a killed run from the last one.",
        ),
    )
    fields["keep_learner"] = (
        bool,
        Field(
            True,
            description="Keep the finished run's learner in learner.pkl (about 14 MB for 5,000 iterations of the "
            "paper room), so that `chime retest RUN_DIR` can score it on another testbench without learning again.",
        ),
    )
    model = create_model("RunSpec", __base__=RunSpec, __module__=__name__, **fields)
    model.__doc__ = "A CHIME run: the components by registered name with their parameters, and the budget."
    built = _Built(signature, model, variants)
    _CACHE[registry] = built
    return built


# --------------------------------------------------------------------------- reading


_TOML_POSITION = re.compile(r"\s*\(at line (\d+), column (\d+)\)\s*$")


class _UniqueKeyLoader(yaml.SafeLoader):
    """``yaml.SafeLoader`` that rejects a key given twice (safe_load keeps the last one silently)."""

    def construct_mapping(self, node: yaml.MappingNode, deep: bool = False) -> dict[Any, Any]:
        seen: set[Any] = set()
        for key_node, _ in node.value:
            key = self.construct_object(key_node, deep=deep)
            try:
                duplicate = key in seen
                seen.add(key)
            except TypeError:  # unhashable key: the base class reports it
                continue
            if duplicate:
                raise yaml.constructor.ConstructorError(
                    "while reading a mapping", node.start_mark, f"duplicate key {key!r}", key_node.start_mark
                )
        return super().construct_mapping(node, deep=deep)


def _kind_of(value: Any) -> str:
    if value is None:
        return "nothing (the file is empty)"
    names = {list: "a list", tuple: "a list", str: "a string", bool: "a boolean", int: "a number", float: "a number"}
    return names.get(type(value), f"a {type(value).__name__}")


def load_spec_file(path: str | Path) -> dict[str, Any]:
    """Read a spec file (``.yaml``/``.yml``, ``.toml`` or ``.json``) into a dict.

    Raises :class:`SpecError` for an unknown suffix, a missing or unreadable
    file, a syntax error (with ``file:line:column``) or a top level that is
    not a mapping.
    """
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in SUFFIXES:
        raise SpecError(
            f"{path}: unsupported spec format {suffix or '(no suffix)'!r}; "
            f"use one of {', '.join(SUFFIXES)}"
        )
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise SpecError(f"{path}: spec file not found") from None
    except IsADirectoryError:
        raise SpecError(f"{path}: is a directory, not a spec file") from None
    except UnicodeDecodeError as exc:
        raise SpecError(f"{path}: not UTF-8 text ({exc.reason} at byte {exc.start})") from None
    except OSError as exc:
        raise SpecError(f"{path}: cannot read spec file: {exc.strerror or exc}") from None

    if suffix == ".toml":
        try:
            data: Any = tomllib.loads(text)
        except tomllib.TOMLDecodeError as exc:
            message = str(exc)
            where = _TOML_POSITION.search(message)
            position = f":{where[1]}:{where[2]}" if where else ""
            raise SpecError(f"{path}{position}: TOML syntax error: {_TOML_POSITION.sub('', message)}") from None
    elif suffix == ".json":
        try:
            data = json.loads(text)
        except json.JSONDecodeError as exc:
            raise SpecError(f"{path}:{exc.lineno}:{exc.colno}: JSON syntax error: {exc.msg}") from None
    else:
        try:
            data = yaml.load(text, Loader=_UniqueKeyLoader)  # noqa: S506 - a SafeLoader subclass
        except yaml.MarkedYAMLError as exc:
            mark = exc.problem_mark or exc.context_mark
            position = f":{mark.line + 1}:{mark.column + 1}" if mark else ""
            context = f" ({exc.context})" if exc.context and exc.problem else ""
            raise SpecError(f"{path}{position}: YAML syntax error: {exc.problem or exc.context}{context}") from None
        except yaml.YAMLError as exc:
            raise SpecError(f"{path}: YAML syntax error: {exc}") from None

    if not isinstance(data, dict):
        raise SpecError(f"{path}: the top level of a spec must be a mapping of field: value, got {_kind_of(data)}")
    return data


def apply_overrides(data: Mapping[str, Any], overrides: Iterable[str]) -> dict[str, Any]:
    """A copy of ``data`` with each ``"dotted.key=value"`` applied, in order.

    ``value`` is read as YAML, so ``3``, ``0.5``, ``true``, ``[1, 2]`` and
    ``{type: rrt}`` have their natural types. Missing intermediate mappings
    are created. Setting a component's ``type`` to a different component
    (``planner.type=rrt``) starts that section afresh, because the old
    component's parameters mean nothing to the new one.
    """
    result = copy.deepcopy(dict(data))
    for item in overrides:
        key, sep, raw = item.partition("=")
        if not sep:
            raise SpecError(f"--set {item!r}: expected KEY=VALUE, e.g. --set planner.type=straight_line")
        parts = [part.strip() for part in key.split(".")]
        if not all(parts):
            raise SpecError(f"--set {item!r}: empty key in {key.strip()!r}; write dotted keys like learner.p_random")
        try:
            value = yaml.safe_load(raw)
        except yaml.YAMLError as exc:
            problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
            raise SpecError(f"--set {item!r}: value {raw!r} is not valid YAML: {problem}") from None

        if len(parts) == 2 and parts[0] in KINDS and parts[1] == "type":
            section = result.get(parts[0])
            if isinstance(section, dict) and section.get("type") != value:
                result[parts[0]] = {}
        node = result
        for depth, part in enumerate(parts[:-1]):
            child = node.get(part)
            if child is None:
                child = node[part] = {}
            elif not isinstance(child, dict):
                where = ".".join(parts[: depth + 1])
                raise SpecError(
                    f"--set {item!r}: cannot set {key.strip()!r}: {where!r} is {_kind_of(child)} "
                    f"({child!r}), not a mapping"
                )
            node = child
        node[parts[-1]] = value
    return result


# --------------------------------------------------------------------------- validating


def _path(loc: Sequence[str | int]) -> str:
    out = ""
    for part in loc:
        out += f"[{part}]" if isinstance(part, int) else (f".{part}" if out else str(part))
    return out or "(top level)"


def _short(value: Any, limit: int = 60) -> str:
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


def _keys(model: type[BaseModel]) -> list[str]:
    keys = [field.alias or name for name, field in model.model_fields.items()]
    return sorted(keys, key=lambda k: k != "type")  # `type` first, the rest in declaration order


def _describe(error: Mapping[str, Any], built: _Built, registry: Registry) -> tuple[str, bool]:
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
        return f"{kind}: no {kind} is installed, so {_short(wanted)} cannot be used", True
    if kind and len(loc) == 1 and kind_error == "missing":
        if not registry.names(kind):
            return f"{kind}: required, but no {kind} is installed", True
        return f"{kind}: required; choose a type from: {_installed(registry, kind)}", True
    if kind and len(loc) == 1 and kind_error == "model_attributes_type":
        hint = f"; write  {kind}: {{type: {value}}}" if isinstance(value, str) else ""
        return f"{kind}: expected a mapping with a 'type' key, got {_short(value)}{hint}", False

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
        valid = _keys(model) if model is not None else []
        listing = f"; valid keys: {', '.join(valid)}" if valid else ""
        return f"{path}: unknown key{did_you_mean(key, valid)}{listing}{where}", False
    if kind_error == "missing":
        return f"{path}: required field missing{where}", False
    return f"{path}: {error['msg']} (got {_short(value)}){where}", False


def _test_execution_problems(spec: RunSpec) -> list[str]:
    """What is wrong with ``evaluation.execution``, one line per problem (none: it is valid)."""
    overrides, where = spec.evaluation.execution, "evaluation.execution"
    own = {"step_budget": "evaluation.step_budget has it", "context_noise": "the testbench never explores"}
    lines = [f"{where}.{key}: not a test setting ({why})" for key, why in own.items() if key in overrides]
    rest = {k: v for k, v in overrides.items() if k not in own}
    try:
        type(spec.learner.execution).model_validate({**spec.learner.execution.model_dump(), **rest})
    except ValidationError as exc:
        valid = [k for k in type(spec.learner.execution).model_fields if k not in own]
        for error in exc.errors():
            key = ".".join(str(part) for part in error["loc"])
            if error["type"] == "extra_forbidden":
                lines.append(f"{where}.{key}: unknown key{did_you_mean(key, valid)}; valid keys: {', '.join(valid)}")
            else:
                lines.append(f"{where}.{key}: {error['msg']} (got {_short(error.get('input'))})")
    return lines


def _test_environment_problems(spec: RunSpec, registry: Registry) -> list[str]:
    """What is wrong with ``evaluation.environment``, one line per problem (none: it is valid)."""
    overrides = spec.evaluation.environment
    if not overrides:
        return []
    where = "evaluation.environment"
    kind = spec.environment.type
    if "type" in overrides:
        return [f"{where}.type: the testbench tests in the run's own environment ({kind!r}); "
                "give only parameters to change"]
    if spec.evaluation.start == "current":
        return [f"{where}: needs evaluation.start: reset (a 'current' case starts from a snapshot of the "
                "run's world, made with the run's parameters)"]
    try:
        spec.test_environment()
    except ValidationError as exc:
        component = next((c for c in registry.components("environment") if c.name == kind), None)
        provider = f" (parameters of environment {kind!r} from {component.provider})" if component else ""
        lines = []
        for error in exc.errors():
            key = ".".join(str(part) for part in error["loc"])
            if error["type"] == "extra_forbidden":
                valid = [k for k in _keys(type(spec.environment)) if k != "type"]
                lines.append(f"{where}.{key}: unknown key{did_you_mean(key, valid)}; valid keys: "
                             f"{', '.join(valid)}{provider}")
            else:
                lines.append(f"{where}.{key}: {error['msg']} (got {_short(error.get('input'))}){provider}")
        return lines
    return []


def validate_spec(data: Mapping[str, Any], registry: Registry, source: str = "<spec>") -> RunSpec:
    """Validate ``data`` against the spec model of ``registry``.

    Raises :class:`SpecError` with one line per problem, each naming the
    dotted field, the bad value, what is valid and — for a component's
    parameter — the plugin (and distribution) that provides it.
    """
    if not isinstance(data, Mapping):
        raise SpecError(f"{source}: the top level of a spec must be a mapping, got {_kind_of(data)}")
    built = _built(registry)
    try:
        spec = built.model.model_validate(dict(data))
    except ValidationError as exc:
        described = [_describe(error, built, registry) for error in exc.errors()]
    else:
        problems = _test_environment_problems(spec, registry) + _test_execution_problems(spec)
        if not problems:
            return spec
        described = [(line, False) for line in problems]
    lines = list(dict.fromkeys(line for line, _ in described))  # one line per problem, no repeats
    if any(names_at_fault for _, names_at_fault in described):
        lines += [f"note: {failure}" for failure in registry.errors]
    if len(lines) == 1:
        raise SpecError(f"{source}: {lines[0]}")
    count = sum(not line.startswith("note: ") for line in lines)
    body = "\n".join(f"  {line}" for line in lines)
    raise SpecError(f"{source}: invalid spec, {count} problem{'s' if count > 1 else ''}:\n{body}")


def load_spec(path: str | Path, registry: Registry, overrides: Iterable[str] = ()) -> RunSpec:
    """:func:`load_spec_file`, then :func:`apply_overrides`, then :func:`validate_spec`."""
    overrides = list(overrides)
    data = apply_overrides(load_spec_file(path), overrides)
    source = f"{path} (with --set {' '.join(overrides)})" if overrides else str(path)
    return validate_spec(data, registry, source=source)


# --------------------------------------------------------------------------- exporting


def spec_json_schema(registry: Registry) -> dict[str, Any]:
    """The JSON Schema (draft 2020-12) of a spec with the installed components."""
    schema = build_spec_model(registry).model_json_schema()
    schema["title"] = "CHIME run spec"
    schema["description"] = (
        "A CHIME run: components by registered name (`type`) with their parameters, seed, budget, "
        "learner settings and evaluation schedule. Generated from the installed plugins."
    )
    return {"$schema": "https://json-schema.org/draft/2020-12/schema", **schema}


def resolved_spec_dict(spec: RunSpec) -> dict[str, Any]:
    """The spec with every default filled in, JSON-ready, each section's ``type`` first.

    What a run folder records: :func:`validate_spec` of it gives back an equal spec.
    """
    data = spec.model_dump(mode="json", by_alias=True)
    for kind in KINDS:
        section = data.get(kind)
        if isinstance(section, dict) and "type" in section:
            data[kind] = {"type": section.pop("type"), **section}
    return data
