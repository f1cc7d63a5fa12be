"""The JSON Schema of a scenario file (``scenarios/scenario.schema.json``), checked by jsonschema.

The schema is the one list of the scenario's keys, types, enumerations and the numeric ranges
that need no FMU: editors check a file against it while it is typed
(``# yaml-language-server: $schema=...``, ``docs/scenario-format.md``), and the loader checks
every file (the scenario and each base it extends) against it before merging, so that the
loader never accepts what the schema rejects. The key lists the loader's messages show
(``valid keys: ...``) come from here too.

A schema error is turned into a :class:`~orchestrator.errors.Problem` in the loader's words:
the file, the key path, the bad value and what was expected. Where the loader reports a
problem at the same key path (or around it) with its own, more specific message, the schema's
is dropped (:func:`uncovered`).
"""
from __future__ import annotations

import json
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

from .errors import Problem
from .errors import closest as _closest


@dataclass(frozen=True)
class SchemaProblem(Problem):
    """A Problem found by the schema; ``kind`` is the jsonschema keyword that failed."""

    kind: str = ""

#: The schema file (in the repository's ``scenarios/`` folder, next to the scenarios).
PATH = Path(__file__).resolve().parent.parent / "scenarios" / "scenario.schema.json"

_KINDS = {"object": "a mapping", "array": "a list", "string": "a text", "number": "a number",
          "integer": "an integer", "boolean": "true or false"}


@lru_cache(maxsize=1)
def schema() -> dict:
    """The schema, parsed."""
    return json.loads(PATH.read_text())


@lru_cache(maxsize=1)
def _validator():
    import jsonschema
    return jsonschema.Draft7Validator(schema())


def _resolve(node: dict) -> dict:
    while "$ref" in node:
        node = schema()["definitions"][node["$ref"].rsplit("/", 1)[-1]]
    return node


def _object(n: dict) -> dict:
    """``n`` resolved; of an ``anyOf``, its mapping alternative."""
    n = _resolve(n)
    for a in n.get("anyOf", ()):
        a = _resolve(a)
        t = a.get("type")
        if "object" in (t if isinstance(t, list) else [t]):
            return a
    return n


def node(*path: str) -> dict:
    """The schema of the key at ``path`` (e.g. ``node("sweep", "vary", "*")``).

    ``"*"`` steps into ``additionalProperties`` (a user-chosen name: instance, case...).
    """
    n = _object(schema())
    for key in path:
        n = _object(n["additionalProperties"] if key == "*" else n["properties"][key])
    return n


def keys(*path: str) -> tuple:
    """The keys allowed at ``path``, in the schema's order."""
    return tuple(node(*path)["properties"])


def enum(*path: str) -> tuple:
    """The allowed values at ``path`` (``null``, which deletes a key, left out)."""
    return tuple(v for v in node(*path)["enum"] if v is not None)


def _jsonable(v):
    """The YAML data as JSON sees it: mapping keys are text (YAML ``1:`` or ``on:`` too)."""
    if isinstance(v, dict):
        return {str(k): _jsonable(x) for k, x in v.items()}
    if isinstance(v, list):
        return [_jsonable(x) for x in v]
    return v


def _path(parts) -> str:
    out = ""
    for p in parts:
        out += f"[{p}]" if isinstance(p, int) else (f".{p}" if out else str(p))
    return out


def _either(words: list) -> str:
    """``["a", "b", "c"]`` -> ``"a, b or c"``."""
    return " or ".join([", ".join(words[:-1]), words[-1]] if len(words) > 2 else words)


def _expected(sch: dict) -> str:
    """What a schema node expects, in words (its ``title`` when it has one)."""
    if sch.get("title"):
        return sch["title"]
    if "anyOf" in sch:
        return _either([_expected(_resolve(a)) for a in sch["anyOf"]
                        if _resolve(a).get("type") != "null"])
    if "properties" in sch:
        return f"a mapping with keys {', '.join(sch['properties'])}"
    t = sch.get("type")
    types = [x for x in (t if isinstance(t, list) else [t]) if x and x != "null"]
    return _either([_KINDS.get(x, x) for x in types]) or "another value"


def _messages(e) -> list:
    """``[(keyword, path, message)]`` for one jsonschema error."""
    path = _path(e.absolute_path)
    v, sch, kind = e.instance, e.schema, e.validator
    if kind == "additionalProperties":
        props = list(sch.get("properties", {}))
        out = []
        for k in v:
            if k not in props:
                kp = f"{path}.{k}" if path else str(k)
                out.append((kind, kp, f"unknown key '{k}'{_closest(k, props)}; valid keys: "
                            f"{', '.join(props)}"))
        return out
    if kind == "propertyNames":
        sub = e.context[0].schema if e.context else e.schema.get("propertyNames", {})
        kp = f"{path}.{v}" if path else str(v)
        return [(kind, kp, f"name '{v}': expected {_expected(_resolve(sub))}")]
    if kind == "type":
        return [(kind, path, f"expected {_expected(sch)}, got {v!r}")]
    if kind == "enum":
        allowed = [x for x in e.validator_value if x is not None]
        return [(kind, path, f"unknown value {v!r}{_closest(v, allowed)}; expected one of "
                 f"{', '.join(map(str, allowed))}")]
    if kind == "pattern":
        return [(kind, path, f"expected {_expected(sch)}, got {v!r}")]
    if kind in ("minimum", "exclusiveMinimum", "maximum", "exclusiveMaximum"):
        op = {"minimum": ">=", "exclusiveMinimum": ">", "maximum": "<=",
              "exclusiveMaximum": "<"}[kind]
        return [(kind, path, f"expected a number {op} {e.validator_value}, got {v!r}")]
    if kind in ("minItems", "maxItems"):
        word = "at least" if kind == "minItems" else "at most"
        return [(kind, path, f"expected {_expected(sch)} with {word} {e.validator_value} item(s), "
                 f"got {v!r}")]
    if kind in ("anyOf", "oneOf") and e.context:
        # a value of none of the allowed kinds: say which kinds; else the closest alternative
        if all(c.validator == "type" and list(c.absolute_path) == list(e.absolute_path)
               for c in e.context):
            return [(kind, path, f"expected {_expected(sch)}, got {v!r}")]
        import jsonschema
        return _messages(jsonschema.exceptions.best_match(
            c for c in e.context if not (c.validator == "type" and list(c.absolute_path)
                                         == list(e.absolute_path))))
    return [(kind, path, f"{v!r}: {e.message}")]


def problems(doc, shown: str) -> list:
    """Every schema error of one file's document, as Problems of that file.

    Parameters
    ----------
    doc : dict
        The file's top-level mapping, as read (before merging).
    shown : str
        The file name as messages show it.

    Returns
    -------
    list of Problem
    """
    out, seen = [], set()
    for e in _validator().iter_errors(_jsonable(doc)):
        for kind, path, msg in _messages(e):
            if (path, msg) not in seen:
                seen.add((path, msg))
                out.append(SchemaProblem(shown, path, msg, kind=kind))
    return out


def _related(a: str, b: str) -> bool:
    """``a`` and ``b`` are the same key path or one lies inside the other."""
    if a == b:
        return True
    short, long_ = (a, b) if len(a) < len(b) else (b, a)
    return short == "" or long_.startswith(short + ".") or long_.startswith(short + "[")


def uncovered(schema_problems: list, loader_problems: list) -> list:
    """The schema's problems where the loader found nothing (it says more there).

    An unknown key is the schema's alone (the loader does not look for them); any other
    schema problem is dropped when the loader reported one at the same key path, inside it or
    around it.

    Parameters
    ----------
    schema_problems : list of SchemaProblem
    loader_problems : list of Problem

    Returns
    -------
    list of Problem
    """
    return [s for s in schema_problems
            if s.kind == "additionalProperties"
            or not any(p.path and _related(s.path, p.path) for p in loader_problems)]
