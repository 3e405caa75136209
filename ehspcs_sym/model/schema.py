"""The declarative schema of ``ehspcs-bondgraph/1``: every table, key and type of a model file.

The schema is a JSON Schema (draft 7) file shipped in the package,
``ehspcs_sym/data/ehspcs-bondgraph-1.schema.json``, that TOML editors can use
too (see the README).  :func:`schema_problems` validates a parsed TOML
document against it with ``jsonschema`` before anything else reads it, and
turns each violation into one line naming the key path, e.g.
``elements.E.input: expected a string, got a list``.  What a schema cannot
express (names, expressions, units, the graph's structure, finiteness of
floats) is left to the reader.
"""

from __future__ import annotations

import datetime
import json
import re
from collections.abc import Hashable, Iterable, Mapping, Sequence
from functools import lru_cache
from importlib import resources
from typing import Any

import jsonschema

from ehspcs_sym.units import range_problem

SCHEMA_FILE = "ehspcs-bondgraph-1.schema.json"

_TYPE_NAMES = {
    "string": "a string", "number": "a number", "integer": "an integer", "object": "a table",
    "array": "a list", "boolean": "a boolean",
}
_BARE_KEY = re.compile(r"[A-Za-z0-9_-]{1,40}\Z")


def schema_text() -> str:
    """The schema file's text (for ``ehspcs-gen schema`` and editors)."""
    return (resources.files("ehspcs_sym") / "data" / SCHEMA_FILE).read_text(encoding="utf-8")


@lru_cache(maxsize=1)
def _validator() -> jsonschema.Draft7Validator:
    """The validator of the shipped schema (which tests/test_schema.py checks against draft 7's own schema once,
    instead of every process checking it before its first model: about a third of this module's start-up)."""
    return jsonschema.Draft7Validator(json.loads(schema_text()))


_DOUBLE_MAX = 1.7976931348623157e308
_NAMED_TABLES = ("parameters", "inputs", "elements", "components", "outputs", "integrators", "stages")


def _shape(value: Any, key: str | None = None) -> Hashable:
    """Everything about a value that the schema looks at: types, key sets, kinds, number ranges.

    Two entries of one shape are valid or invalid together, so a large model
    is validated with one representative per shape (the schema has no
    constraint across entries: no counts, no uniqueness).
    """
    if isinstance(value, dict):
        return ("table", tuple(sorted((k, _shape(v, k)) for k, v in value.items())))
    if isinstance(value, list):
        return ("list", tuple(sorted(set(map(_shape, value)), key=repr)))
    if isinstance(value, str):
        return ("kind", value) if key == "kind" else "str"
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        return (type(value).__name__, not (value < -_DOUBLE_MAX or value > _DOUBLE_MAX))
    return type(value).__name__


def _reduced(document: Mapping[str, Any]) -> tuple[dict[str, Any], dict[tuple[str, str], Hashable]]:
    """``document`` with one entry per shape in each name-keyed table, and the shape of each kept entry."""
    reduced, kept = dict(document), {}
    for table in _NAMED_TABLES:
        entries = document.get(table)
        if not isinstance(entries, dict):
            continue
        seen: dict[Hashable, str] = {}
        for name, entry in entries.items():
            seen.setdefault(_shape(entry), name)
        reduced[table] = {name: entries[name] for name in seen.values()}
        kept.update({(table, name): shape for shape, name in seen.items()})
    for key in ("bonds", "state_order"):
        items = document.get(key)
        if isinstance(items, list):
            seen_items: dict[Hashable, Any] = {}
            for item in items:
                seen_items.setdefault(_shape(item), item)
            reduced[key] = list(seen_items.values())
    return reduced, kept


def _errors(document: Mapping[str, Any]) -> list[jsonschema.ValidationError]:
    """The schema's errors for ``document``, validating a large one by shapes (see :func:`_shape`)."""
    validator = _validator()
    reduced, kept = _reduced(document)
    errors = list(validator.iter_errors(reduced))
    if not errors:
        return []
    failing = {kept[(path[0], path[1])] for error in errors if len(path := tuple(error.absolute_path)) >= 2
               and (path[0], path[1]) in kept}
    focused = dict(document)  # the top level, the lists, and every entry of a failing shape
    for table in _NAMED_TABLES:
        entries = document.get(table)
        if isinstance(entries, dict):
            focused[table] = {name: entry for name, entry in entries.items() if _shape(entry) in failing}
    return list(validator.iter_errors(focused))


def schema_problems(document: Mapping[str, Any]) -> list[str]:
    """Every schema violation of a parsed model document, one line each, sorted by key path."""
    found: dict[tuple, dict[str, set[str]]] = {}
    for error in _errors(document):
        by_kind = found.setdefault(tuple(error.absolute_path), {})
        by_kind.setdefault("type" if error.validator == "type" else "other", set()).update(_messages(error, document))
    lines = []
    for path in sorted(found, key=lambda path: [(0, part, "") if isinstance(part, int) else (1, 0, part) for part in path]):
        by_kind = found[path]  # a value of the wrong type gets only that message
        lines += sorted(by_kind.get("type") or by_kind.get("other", set()))
    return lines


def key_path(path: Iterable[Any]) -> str:
    """``elements.E.input``; keys that are not bare TOML keys are quoted, list items indexed."""
    text = ""
    for part in path:
        if isinstance(part, int):
            text += f"[{part}]"
        else:
            key = part if _BARE_KEY.match(part) else json.dumps(part[:40])
            text += f".{key}" if text else key
    return text


def _key(key: str) -> str:
    """A key for a message: quoted as in Python when bare, as a TOML basic string otherwise."""
    return repr(key) if _BARE_KEY.match(key) else json.dumps(key[:40])


def _kind(value: Any) -> str:
    """What a TOML value is, in the words of the messages."""
    if isinstance(value, bool):
        return "a boolean"
    if isinstance(value, int):
        return "an integer"
    if isinstance(value, float):
        return "a number"
    if isinstance(value, str):
        return "a string"
    if isinstance(value, list):
        return "a list"
    if isinstance(value, dict):
        return "a table"
    if isinstance(value, (datetime.date, datetime.time)):
        return "a date/time"
    return type(value).__name__


def _shown(value: Any) -> str:
    """A short, safe rendering of a scalar for a message (nothing for tables and lists)."""
    if isinstance(value, (bool, int, float, str)) and not isinstance(value, (list, dict)):
        text = repr(value)
        return f" ({text[:40]}{'...' if len(text) > 40 else ''})"
    return ""


def _expected(types: str | Sequence[str]) -> str:
    names = [types] if isinstance(types, str) else list(types)
    return " or ".join(_TYPE_NAMES.get(name, name) for name in names)


def _lookup(document: Any, path: Iterable[Any]) -> Any:
    for part in path:
        document = document[part]
    return document


def _messages(error: jsonschema.ValidationError, document: Mapping[str, Any]) -> list[str]:
    """The lines for one error (an ``anyOf`` may give the lines of the branch that fits)."""
    where = key_path(error.absolute_path)
    prefix = f"{where}: " if where else ""
    validator, value, instance = error.validator, error.validator_value, error.instance
    if validator == "anyOf":
        fitting = [sub for sub in error.context if sub.validator != "type" or sub.relative_path]
        if fitting:
            return [line for sub in fitting for line in _messages(sub, document)]
        types = [t for sub in error.context for t in ([sub.validator_value] if isinstance(sub.validator_value, str) else sub.validator_value)]
        return [f"{prefix}expected {_expected(types)}, got {_kind(instance)}{_shown(instance)}"]
    if validator == "type":
        return [f"{prefix}expected {_expected(value)}, got {_kind(instance)}{_shown(instance)}"]
    if validator == "required":
        missing = [key for key in value if key not in instance]
        return [f"{prefix}missing {key!r}" for key in missing]
    if validator == "additionalProperties":
        valid = ", ".join(sorted(error.schema.get("properties", {})))
        unknown = sorted(set(instance) - set(error.schema.get("properties", {})))
        return [f"{prefix}unknown key {_key(key)} (valid: {valid})" for key in unknown]
    if validator == "enum" and "propertyNames" in error.schema_path:
        kind = _lookup(document, error.absolute_path).get("kind")
        return [f"{prefix}unknown key {_key(instance)} for kind {kind!r} (valid: {', '.join(value)})"]
    if validator == "enum":
        name = error.absolute_path[-1] if error.absolute_path else "value"
        return [f"{prefix}unknown {name} {instance!r:.40} (valid: {', '.join(value)})"]
    if validator == "const":
        return [f"{prefix}{instance!r:.60} is not supported; expected {value!r}"]
    if validator in ("maximum", "minimum") and hasattr(instance, "text"):  # as written: 1e400, not inf
        return [f"{prefix}value {instance.text:.40} {range_problem(instance.text)}"]
    if validator in ("maximum", "minimum"):
        return [f"{prefix}value {instance!r:.40} is not finite in double precision"]
    return [f"{prefix}{error.message[:160]}"]
