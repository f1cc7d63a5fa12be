"""The defaults of a design method are written in three places: the registry
(``synthesis/methods.py: METHODS``, which the spec path uses), the design function's keyword
defaults (direct Python callers) and the methods table of docs/design-specs.md. They must agree.
"""
from __future__ import annotations

import inspect
import re
from pathlib import Path

import pytest

from synthesis.methods import METHODS, design_function

ROOT = Path(__file__).resolve().parents[1]


def _same(a, b) -> bool:
    if isinstance(a, (tuple, list)) or isinstance(b, (tuple, list)):
        return (isinstance(a, (tuple, list)) and isinstance(b, (tuple, list)) and len(a) == len(b)
                and all(float(x) == float(y) for x, y in zip(a, b)))
    return float(a) == float(b)


@pytest.mark.parametrize("name", sorted(METHODS))
def test_registry_defaults_are_the_design_functions_defaults(name):
    m = METHODS[name]
    sig = inspect.signature(design_function(m)).parameters
    for key, p in m.params.items():
        arg = p.arg or key
        assert arg in sig, f"{name}: {m.function} has no keyword '{arg}' for the spec's '{key}'"
        d = sig[arg].default
        assert d is not inspect.Parameter.empty, f"{name}.{key}: no default in {m.function}"
        if d is None:
            # "derived from the others" in the function (sf_hinf: w_u = w_max): the registry's
            # default must be what that derivation gives with the registry's own defaults
            assert (name, key) == ("sf_hinf", "w_u"), f"{name}.{key}: None default not expected"
            assert _same(p.default, m.params["w_max"].default)
            continue
        assert _same(p.default, d), f"{name}.{key}: METHODS {p.default!r}, {m.function} {d!r}"


def _doc_rows() -> dict:
    text = (ROOT / "docs" / "design-specs.md").read_text()
    rows = {}
    for line in text.splitlines():
        m = re.match(r"\| `(\w+)` \| (HalfCar|QuarterCar) \|.*\| (.*) \|$", line)
        if m:
            rows[m.group(1)] = (m.group(2), m.group(3))
    return rows


def _doc_value(text: str):
    text = re.sub(r"\s*(Hz|km/h)$", "", text.strip())
    if text.startswith("["):
        return tuple(float(x) for x in text.strip("[]").split(","))
    return float(text)


def test_docs_methods_table_lists_every_method_with_its_defaults():
    rows = _doc_rows()
    assert set(rows) == set(METHODS)
    for name, m in METHODS.items():
        plant, params = rows[name]
        assert plant == m.plant, name
        alias = re.fullmatch(r"as `(\w+)`", params)
        if alias:
            other = METHODS[alias.group(1)]
            assert {k: p.default for k, p in other.params.items()} == \
                   {k: p.default for k, p in m.params.items()}, name
            continue
        doc = {k: _doc_value(v) for k, v in re.findall(r"`(\w+)` \(([^)]*)\)", params)}
        assert set(doc) == set(m.params), f"{name}: docs {sorted(doc)}, METHODS {sorted(m.params)}"
        for k, v in doc.items():
            assert _same(v, m.params[k].default), f"{name}.{k}: docs {v}, METHODS " \
                                                  f"{m.params[k].default}"
