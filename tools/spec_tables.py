"""Print the settings tables of docs/spec-reference.md from the settings models themselves.

    python tools/spec_tables.py            # the markdown, to paste between the markers
    python tools/spec_tables.py --write    # rewrite docs/spec-reference.md between the markers

The tables sit between ``<!-- settings:begin -->`` and ``<!-- settings:end -->``;
``tests/test_spec.py`` checks that they are what this script prints, so a
setting's documentation cannot drift from its code.
"""

from __future__ import annotations

import argparse
import sys
import types
import typing
from pathlib import Path
from typing import Any, Literal, Union

from pydantic import BaseModel
from pydantic_core import PydanticUndefined

from chime_core.engine.config import EvaluationConfig, LearnerConfig

BEGIN, END = "<!-- settings:begin -->", "<!-- settings:end -->"
REFERENCE = Path(__file__).resolve().parent.parent / "docs" / "spec-reference.md"


def _model_of(annotation: Any) -> type[BaseModel] | None:
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return annotation
    return None


def _type_name(annotation: Any) -> str:
    origin = typing.get_origin(annotation)
    if origin is Literal:
        return " or ".join(f'`"{v}"`' for v in typing.get_args(annotation))
    if origin in (Union, types.UnionType):
        parts = [_type_name(a) for a in typing.get_args(annotation)]
        return " or ".join(parts)
    if origin is list:
        return f"list of {_type_name(typing.get_args(annotation)[0])}s"
    if origin is dict:
        return "mapping"
    names = {int: "integer", float: "number", bool: "boolean", str: "string", type(None): "null"}
    return names.get(annotation, getattr(annotation, "__name__", str(annotation)))


def _default(field: Any) -> str:
    if field.default is PydanticUndefined:
        value = field.default_factory() if field.default_factory else None
    else:
        value = field.default
    if isinstance(value, BaseModel):
        return ""
    if value is None:
        return "`null`"
    if isinstance(value, bool):
        return f"`{str(value).lower()}`"
    if isinstance(value, str):
        return f'`"{value}"`'
    return f"`{value}`"


def _bounds(field: Any) -> str:
    words = {"ge": "≥", "gt": ">", "le": "≤", "lt": "<"}
    found = []
    for meta in field.metadata:
        for key, sign in words.items():
            value = getattr(meta, key, None)
            if value is not None:
                found.append(f"{sign} {value}")
    return ", ".join(found)


def _tables(model: type[BaseModel], path: str, level: int) -> list[str]:
    lines = [f"{'#' * level} `{path}`", "", (model.__doc__ or "").strip().splitlines()[0], "",
             "| key | type | default | allowed | meaning |", "|---|---|---|---|---|"]
    nested: list[tuple[str, type[BaseModel]]] = []
    for name, field in model.model_fields.items():
        sub = _model_of(field.annotation)
        if sub is not None:
            nested.append((name, sub))
            lines.append(f"| `{name}` | mapping | | | see [`{path}.{name}`](#{(path + '.' + name).replace('.', '')}) |")
            continue
        description = (field.description or "").replace("|", "\\|")
        lines.append(f"| `{name}` | {_type_name(field.annotation)} | {_default(field)} | {_bounds(field)} | "
                     f"{description} |")
    lines.append("")
    for name, sub in nested:
        lines += _tables(sub, f"{path}.{name}", min(level + 1, 4))
    return lines


def settings_markdown() -> str:
    """The tables of every learner and evaluation setting, one per section."""
    lines = [*_tables(LearnerConfig, "learner", 2), *_tables(EvaluationConfig, "evaluation", 2)]
    return "\n".join(lines).rstrip() + "\n"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--write", action="store_true", help=f"rewrite {REFERENCE.name} between the markers")
    args = parser.parse_args()
    tables = settings_markdown()
    if not args.write:
        sys.stdout.write(tables)
        return 0
    text = REFERENCE.read_text(encoding="utf-8")
    head, _, rest = text.partition(BEGIN)
    _, _, tail = rest.partition(END)
    REFERENCE.write_text(f"{head}{BEGIN}\n{tables}{END}{tail}", encoding="utf-8")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
