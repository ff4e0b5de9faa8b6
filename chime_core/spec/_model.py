"""The spec's pydantic model, built after the plugins load.

The model cannot be written down in advance, because the components are
whatever the installed plugins register: each component section
(``environment``, ``inverse_model``, ``competence``, ``planner``,
``interest``) is a union discriminated on ``type`` over the registry's
components of that kind, each member the plugin's own params model plus
``type: Literal[name]``.
"""

from __future__ import annotations

import weakref
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any, Literal, Union

from pydantic import BaseModel, BeforeValidator, ConfigDict, Field, ValidationError, create_model
from pydantic_core import PydanticCustomError

from chime_core.engine.config import EvaluationConfig, LearnerConfig, TestingExecution
from chime_core.registry import KINDS, Component, Registry

__all__ = ["COMPONENT_DEFAULTS", "RunSpec", "build_spec_model"]

#: The component a section falls back to when the spec omits it (if installed).
COMPONENT_DEFAULTS: dict[str, str] = {
    "inverse_model": "knn",
    "competence": "knn_gain",
    "planner": "straight_line",
    "interest": "sagg_riac",
}


class RunSpec(BaseModel):
    """Base of every spec model that :func:`build_spec_model` builds."""

    # strict: a boolean where a number is asked is a mistake, not 1 (and a number is not a boolean)
    model_config = ConfigDict(extra="forbid", frozen=True, strict=True, title="CHIME run spec")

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
        section: BaseModel = getattr(self, kind)
        return section

    def component_type(self, kind: str) -> str:
        """The registered name of the component of ``kind`` (its section's ``type``)."""
        return str(getattr(self.component(kind), "type"))  # noqa: B009 - a field only the built model declares

    def test_environment(self) -> BaseModel:
        """The environment section the testbench builds its own instance from: ``environment``
        with ``evaluation.environment`` applied (:func:`validate_spec` has checked it)."""
        if not self.evaluation.environment:
            return self.environment
        merged = {**self.environment.model_dump(), **self.evaluation.environment}
        return type(self.environment).model_validate(merged)

    def test_execution(self) -> TestingExecution:
        """How the testbench pursues its goals: ``learner.execution.testing``."""
        return self.learner.execution.testing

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
    tag: Any = Literal.__getitem__(component.name)  # a Literal of a name known only at run time
    return create_model(
        f"{component.kind}__{component.name.replace('-', '_')}",
        __base__=component.params,
        __doc__=doc,
        __module__=__name__,
        __cls_kwargs__={"extra": "forbid", "frozen": True, "title": f"{component.kind} {component.name}"},
        type=(tag, Field(description=f"Selects {component.kind} {component.name!r}.")),
    )


def _none_installed(kind: str) -> Any:
    def fail(value: Any) -> Any:
        raise PydanticCustomError("chime_no_component", "no {kind} is installed", {"kind": kind})

    return Annotated[Any, BeforeValidator(fail)]


def _section_field(kind: str, variants: dict[str, type[BaseModel]]) -> tuple[Any, Any]:
    names = ", ".join(variants) or "none installed"
    description = f"The {kind}: `type` is one of {names}; the other keys are its parameters."
    if not variants:
        return _none_installed(kind), Field(..., description=description)
    annotation: Any = Annotated[Union[tuple(variants.values())], Field(discriminator="type")]  # noqa: UP007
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
