"""Reading a spec file: YAML, TOML or JSON, with errors that give the file, line and column."""

from __future__ import annotations

import json
import re
import tomllib
from pathlib import Path
from typing import Any

import yaml

from chime_core.errors import SpecError

__all__ = ["MAX_DEPTH", "SUFFIXES", "kind_of", "load_spec_file", "nesting_depth"]

SUFFIXES = (".yaml", ".yml", ".toml", ".json")
#: Levels of nested mappings and lists a spec may have: far more than any section needs, far fewer than
#: what would exhaust the interpreter's stack while validating.
MAX_DEPTH = 32


def nesting_depth(data: Any) -> int:
    """How many levels of mappings and lists ``data`` nests (up to ``MAX_DEPTH + 1``: deeper is refused
    anyway), counted without recursion."""
    deepest, stack = 0, [(data, 1)]
    while stack:
        node, depth = stack.pop()
        if isinstance(node, dict | list | tuple):
            deepest = max(deepest, depth)
            if depth > MAX_DEPTH:
                return depth  # deep enough to refuse: no need to walk the rest
            values = node.values() if isinstance(node, dict) else node
            stack.extend((value, depth + 1) for value in values)
    return deepest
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


def kind_of(value: Any) -> str:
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

    try:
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
                data = yaml.load(text, Loader=_UniqueKeyLoader)
            except yaml.MarkedYAMLError as exc:
                mark = exc.problem_mark or exc.context_mark
                position = f":{mark.line + 1}:{mark.column + 1}" if mark else ""
                context = f" ({exc.context})" if exc.context and exc.problem else ""
                raise SpecError(f"{path}{position}: YAML syntax error: {exc.problem or exc.context}{context}") from None
            except yaml.YAMLError as exc:
                raise SpecError(f"{path}: YAML syntax error: {exc}") from None
    except RecursionError:
        raise SpecError(f"{path}: nested too deeply to be a spec (a spec is a few levels of mappings)") from None
    if nesting_depth(data) > MAX_DEPTH:
        raise SpecError(f"{path}: nested more than {MAX_DEPTH} levels deep (a spec is a few levels of mappings)")

    if not isinstance(data, dict):
        raise SpecError(f"{path}: the top level of a spec must be a mapping of field: value, got {kind_of(data)}")
    return data
