"""A spec's JSON Schema and its fully resolved form, as the installed plugins make them."""

from __future__ import annotations

from typing import Any

from chime_core.registry import KINDS, Registry
from chime_core.spec._model import RunSpec, build_spec_model

__all__ = ["resolved_spec_dict", "spec_json_schema"]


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
