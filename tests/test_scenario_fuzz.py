"""Property-based fuzzing of the scenario loader (Hypothesis): exit 0 or 2, never a traceback.

Each example starts from a valid half-car scenario (sweep, limits and options included) and
applies one to four random edits to the document (set any key path to a hostile value: huge
or non-finite numbers, 2^31 and 2^63, odd text such as '..' or '/etc/passwd', nested lists and
mappings; delete a key; add a known or random key), optionally moves it behind an ``extends``,
and optionally damages the text itself (random bytes, a duplicated line, a byte-order mark,
deep nesting, an alias). Then ``python -m orchestrator validate`` runs in this process (the
whole validation, including the FMU parameter pre-check):

- the exit code is 0 or 2 and nothing escapes as an exception (a traceback);
- every problem names a file;
- when the document was not damaged as text, the loader rejects whatever the JSON Schema
  rejects (``scenarios/scenario.schema.json``).

The bounded run of the test suite draws ``SCENARIO_FUZZ_EXAMPLES`` examples (default 150,
about 20 s); ``make fuzz-scenarios`` runs a long one (docs/scenario-fuzzing.md has the
executions and the findings). Crashes found became the explicit examples below.
"""
from __future__ import annotations

import contextlib
import copy
import io
import json
import os
import tempfile
from pathlib import Path

import jsonschema
import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.database import DirectoryBasedExampleDatabase

from orch_helpers import halfcar_yaml
from orchestrator.cli import main

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = int(os.environ.get("SCENARIO_FUZZ_EXAMPLES", "150"))
_SCHEMA = json.loads((ROOT / "scenarios" / "scenario.schema.json").read_text())
_VALIDATOR = jsonschema.Draft7Validator(_SCHEMA)


def _schema_keys(node, out):
    if isinstance(node, dict):
        out.update(node.get("properties", {}))
        for v in node.values():
            _schema_keys(v, out)
    elif isinstance(node, list):
        for v in node:
            _schema_keys(v, out)
    return out


KEYS = sorted(_schema_keys(_SCHEMA, set()) | {
    "road", "body", "ctrl", "motor", "speed", "m_s", "K", "profile", "seed", "bump_height",
    "body.travel_front", "ctrl.u[1]", "body.x", "road.speed", "a", "default", "linear", "<<"})
ODD_TEXT = ["..", ".", "/etc/passwd", "/dev/zero", "a.b", "road.speed", "x -> y", "body.x[1]",
            "body.x[0]", "km/h", "mph", "gauss-seidel", "jacobi", "rms", "base.yaml", "", " ",
            "on", "null", "~", "results", "fmus", "1e-4", "0x10", "nan", "\u00e9", "\x00",
            "x" * 300, "2024-01-01", "!!int", "&a", "*a", "\\", "C:\\fmus\\Road.fmu"]
ODD_NUMBERS = [0, 1, -1, 2**31, -2**31 - 1, 2**31 - 1, 2**63 - 1, -2**63, 1e308, -1e308,
               5e-324, 1e-300, 1e12, 1e20, -0.0, float("inf"), float("nan"), 0.5, 100000]

scalars = (st.none() | st.booleans() | st.sampled_from(ODD_NUMBERS)
           | st.integers(min_value=-2**63 + 1, max_value=2**63 - 1)
           | st.floats(allow_nan=True, allow_infinity=True)
           | st.sampled_from(ODD_TEXT) | st.text(max_size=20))
keys = st.sampled_from(KEYS) | st.text(min_size=1, max_size=12)
values = st.recursive(scalars, lambda kids: st.lists(kids, max_size=4)
                      | st.dictionaries(keys, kids, max_size=4), max_leaves=10)


def _paths(doc, prefix=()):
    """Every key path of ``doc`` (mapping keys and list indices)."""
    out = [prefix] if prefix else []
    if isinstance(doc, dict):
        for k, v in doc.items():
            out += _paths(v, prefix + (k,))
    elif isinstance(doc, list):
        for i, v in enumerate(doc):
            out += _paths(v, prefix + (i,))
    return out


def _get(doc, path):
    for k in path:
        doc = doc[k]
    return doc


@st.composite
def scenarios(draw, base):
    """(files {name: text}, the scenario's document or None when damaged as text)."""
    doc = copy.deepcopy(base)
    for _ in range(draw(st.integers(1, 4))):
        paths = _paths(doc)
        op = draw(st.sampled_from(["set", "set", "del", "add"]))
        if op == "add" or not paths:
            holders = [()] + [p for p in paths if isinstance(_get(doc, p), dict)]
            _get(doc, draw(st.sampled_from(holders)))[draw(keys)] = draw(values)
            continue
        path = draw(st.sampled_from(paths))
        parent = _get(doc, path[:-1])
        if op == "set":
            parent[path[-1]] = draw(values)
        elif isinstance(parent, dict):
            del parent[path[-1]]
        else:
            parent.pop(path[-1])
    files = {}
    name = "s.yaml"
    if draw(st.booleans()):                   # behind an extends, with a child edit
        files["base.yaml"] = doc
        doc = {"extends": "base.yaml"}
        if draw(st.booleans()):
            doc[draw(keys)] = draw(values)
    files[name] = doc
    texts = {k: yaml.safe_dump(v, sort_keys=False, allow_unicode=True).encode()
             for k, v in files.items()}
    damaged = draw(st.sampled_from([None] * 6 + ["bytes", "dupline", "bom", "deep", "alias"]))
    if damaged:
        target = draw(st.sampled_from(sorted(texts)))
        t = texts[target]
        lines = t.split(b"\n")
        if damaged == "bytes":
            pos = draw(st.integers(0, len(t)))
            t = t[:pos] + draw(st.binary(min_size=1, max_size=6)) + t[pos:]
        elif damaged == "dupline":
            i = draw(st.integers(0, max(0, len(lines) - 2)))
            t = b"\n".join(lines[:i + 1] + [lines[i]] + lines[i + 1:])
        elif damaged == "bom":
            t = b"\xef\xbb\xbf" + t
        elif damaged == "deep":
            n = draw(st.integers(10, 400))
            t += b"description: " + b"[" * n + b"]" * n + b"\n"
        else:
            t += b"x1: &a [1, 2]\nx2: [*a, *a, *a]\nx3: *nope\n"
    return texts, (None if damaged else files)


@pytest.fixture(scope="module")
def base(fmu_path):
    fmus = {b: fmu_path(b) for b in ("Road", "HalfCar", "Controller")}
    doc = yaml.safe_load(halfcar_yaml(fmus, experiment="{start: 0.0, stop: 0.01, step: 1.0e-3}"))
    doc["limits"] = {"body.travel_front": {"abs_max": 0.1, "meaning": "travel"}}
    doc["options"] = {"contact": {"linear": {"body": {"tyre_contact": 0}},
                                  "unilateral": {"body": {"tyre_contact": 1}}}}
    doc["cases"] = {"a": {"label": "A"}, "b": {"options": {"contact": "unilateral"},
                                              "parameters": {"ctrl": {"K[1,1]": -100.0}}}}
    doc["sweep"] = {"name": "height", "values": {"start": 0.01, "stop": 0.03, "step": 0.01},
                    "targets": ["road.bump_height"]}
    doc["output"] = {"decimate": 5}
    return doc


def check(texts, files, folder: Path):
    for name, t in texts.items():
        (folder / name).write_bytes(t)
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        # (a lower run limit keeps each example fast; the limit's own code is exercised too)
        code = main(["validate", str(folder / "s.yaml"), "--size-limit", "runs=2000"])
    assert code in (0, 2), (code, err.getvalue())
    if code == 2:
        lines = err.getvalue().splitlines()
        assert lines and "problem" in lines[0], err.getvalue()
        assert all(".yaml" in ln or "--out" in ln for ln in lines[1:] if ln.startswith("  ")), \
            err.getvalue()
    if files is not None and "base.yaml" not in files:
        # json sees mapping keys as text; the schema's verdict on this one document
        if list(_VALIDATOR.iter_errors(json.loads(json.dumps(files["s.yaml"], default=str)))):
            assert code == 2, ("the schema rejects it but the loader accepts it", files)


#: Crashes the fuzzer found (each was a traceback before its fix), kept as regression examples:
#: (what, the edit applied to the base document as a path and a value)
REGRESSIONS = [
    ("a NUL character in a file name (ValueError: embedded null byte)",
     ("parameters", "ctrl", "gains"), "\x00"),
    ("a file name longer than the system allows (OSError: File name too long)",
     ("instances", "road", "fmu"), "a" * 5000),
    ("an option named by a YAML number (TypeError in the closest-name hint)",
     ("options",), {1: {"linear": {"body": {"tyre_contact": 0}}}}),
    ("an output folder name longer than the system allows", ("output", "dir"), "o" * 5000),
]


@pytest.mark.parametrize("what, path, value", REGRESSIONS, ids=[r[0][:40] for r in REGRESSIONS])
def test_fuzzer_findings(base, tmp_path, what, path, value):
    doc = copy.deepcopy(base)
    d = doc
    for k in path[:-1]:
        d = d.setdefault(k, {})
    d[path[-1]] = value
    text = yaml.safe_dump(doc, sort_keys=False, allow_unicode=True).encode()
    check({"s.yaml": text}, {"s.yaml": doc}, tmp_path)


@settings(max_examples=EXAMPLES, deadline=None, print_blob=True,
          database=DirectoryBasedExampleDatabase(str(ROOT / "build" / "hypothesis")),
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large,
                                 HealthCheck.large_base_example,
                                 HealthCheck.function_scoped_fixture])
@given(data=st.data())
def test_fuzz_scenario_loader(base, data):
    texts, files = data.draw(scenarios(base), label="scenario")
    with tempfile.TemporaryDirectory() as d:
        check(texts, files, Path(d))
