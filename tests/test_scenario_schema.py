"""The JSON Schema of the scenario format (scenarios/scenario.schema.json) and the loader agree.

Every scenario of the repository is valid against the schema (checked with the jsonschema
library directly, not through the loader) and names it in its editor modeline with a correct
relative path. On a corpus of bad structure, one fault per document, the schema rejects each
document and so does the loader, at the same key path (the loader may say more: it also
checks what needs the FMUs or the merged scenario, but it never accepts what the schema
rejects).
"""
from __future__ import annotations

import copy
import re
import subprocess
from pathlib import Path

import jsonschema
import pytest
import yaml

from orch_helpers import halfcar_yaml
from orchestrator import yamlfile
from orchestrator.errors import ScenarioError
from orchestrator.plan import validate

ROOT = Path(__file__).resolve().parents[1]
SCHEMA = ROOT / "scenarios" / "scenario.schema.json"
_MODELINE = re.compile(r"^# yaml-language-server: \$schema=(\S+)$")


@pytest.fixture(scope="module")
def validator():
    import json
    schema = json.loads(SCHEMA.read_text())
    jsonschema.Draft7Validator.check_schema(schema)       # the schema itself is well formed
    return jsonschema.Draft7Validator(schema)


def _scenario_files():
    """Every scenario in the repository: the YAML files of scenarios/ and examples/ that are
    not design specs (those have a top-level ``plant``, synthesis/spec.py)."""
    out = subprocess.run(["git", "ls-files", "scenarios", "examples"], cwd=ROOT,
                         capture_output=True, text=True, check=True).stdout.split()
    files = [ROOT / f for f in out if f.endswith((".yaml", ".yml"))]
    return [f for f in files if "plant" not in (yaml.safe_load(f.read_text()) or {})]


def test_every_scenario_is_valid_and_names_the_schema(validator):
    files = _scenario_files()
    assert len(files) >= 13
    for f in files:
        text = f.read_text()
        m = _MODELINE.match(text.splitlines()[0])
        assert m, f"{f}: first line must be the yaml-language-server modeline"
        assert (f.parent / m.group(1)).resolve() == SCHEMA.resolve(), f
        doc = yaml.load(text, Loader=yamlfile.Loader)  # noqa: S506 - the YAML 1.2 floats
        errors = [f"{list(e.absolute_path)}: {e.message}" for e in validator.iter_errors(doc)]
        assert not errors, (f, errors)


@pytest.fixture(scope="module")
def base_doc(fmu_path):
    fmus = {b: fmu_path(b) for b in ("Road", "HalfCar", "Controller")}
    doc = yaml.safe_load(halfcar_yaml(fmus))
    doc["limits"] = {"body.travel_front": {"abs_max": 0.1}}
    doc["options"] = {"contact": {"linear": {"body": {"tyre_contact": 0}}}}
    doc["cases"] = {"a": {"options": {"contact": "linear"}}}
    return doc


def _set(doc, path, value):
    d = doc
    for k in path[:-1]:
        d = d.setdefault(k, {})
    d[path[-1]] = value
    return doc


_VARY = {"uniform": [0.9, 1.1], "relative": True}
#: (key path, value) -> a document with exactly one structural fault, and the key path where
#: the schema must find it
BAD = [
    (("colour",), "red", "colour"),
    (("name",), "a b", "name"),
    (("name",), "..", "name"),
    (("description",), [1, 2], "description"),
    (("extends",), 5, "extends"),
    (("extends",), "base.txt", "extends"),
    (("instances",), {"1road": {"fmu": "x.fmu"}}, "instances.1road"),
    (("instances", "road", "port"), 1, "instances.road.port"),
    (("parameters", "road"), 5, "parameters.road"),
    (("parameters", "road", "speed"), "fast", "parameters.road.speed"),
    (("parameters", "road", "speed"), {"value": 1, "units": "km/h"}, "parameters.road.speed.units"),
    (("parameters", "ctrl", "gains"), 3, "parameters.ctrl.gains"),
    (("connections",), "road.q_front -> body.q_front", "connections"),
    (("connections",), ["road.q_front"], "connections[0]"),
    (("experiment",), 5, "experiment"),
    (("experiment", "step"), -1.0e-4, "experiment.step"),
    (("experiment", "step"), "small", "experiment.step"),
    (("experiment", "algorithm"), "euler", "experiment.algorithm"),
    (("experiment", "stepp"), 1, "experiment.stepp"),
    (("record",), ["body"], "record[0]"),
    (("record",), [1], "record[0]"),
    (("cases",), {"a b": {}}, "cases.a b"),
    (("cases", "a", "lable"), "x", "cases.a.lable"),
    (("cases", "a", "options"), {"contact": 1}, "cases.a.options.contact"),
    (("sweep",), {"values": [], "targets": ["road.bump_height"]}, "sweep.values"),
    (("sweep",), {"values": {"start": 1, "stop": 2, "step": 0}, "targets": ["road.bump_height"]},
     "sweep.values.step"),
    (("sweep",), {"values": [1, "x"], "targets": ["road.bump_height"]}, "sweep.values"),
    (("sweep",), {"values": [0.01], "targets": "road.bump_height"}, "sweep.targets"),
    (("sweep",), {"samples": 0, "vary": {"body.m_s": _VARY}}, "sweep.samples"),
    (("sweep",), {"samples": 2, "seed": -1, "vary": {"body.m_s": _VARY}}, "sweep.seed"),
    (("sweep",), {"samples": 2, "vary": {"body.m_s": {"uniform": [1]}}}, "sweep.vary.body.m_s"),
    (("sweep",), {"samples": 2, "vary": {"body.m_s": {"normal": [1, -1]}}}, "sweep.vary.body.m_s"),
    (("sweep",), {"samples": 2, "vary": {"road.seed": {"integers": [1.5, 2]}}},
     "sweep.vary.road.seed"),
    (("sweep",), {"samples": 2, "vary": {"bodym_s": [1, 2]}}, "sweep.vary.bodym_s"),
    (("sweep",), {"samples": 2, "vary": {"body.m_s": {"gauss": [1, 2]}}}, "sweep.vary.body.m_s"),
    (("output",), 7, "output"),
    (("output",), {"decimate": 0}, "output.decimate"),
    (("output",), {"dir": 5}, "output.dir"),
    (("output",), {"sweep_timeseries": "yes"}, "output.sweep_timeseries"),
    (("plots",), {"sweep_metric": "max"}, "plots.sweep_metric"),
    (("plots",), {"time_histories": "body.z_s_ddot"}, "plots.time_histories"),
    (("limits", "body.travel_front"), {"abs_max": -1}, "limits.body.travel_front.abs_max"),
    (("limits", "body.travel_front"), {"max": "x"}, "limits.body.travel_front.max"),
    (("limits", "travel"), {"max": 1}, "limits.travel"),
    (("options", "contact"), 5, "options.contact"),
    (("options", "contact", "linear", "body", "m_s"), "heavy", "options.contact.linear.body.m_s"),
]


def _related(a: str, b: str) -> bool:
    return a == b or a.startswith(b + ".") or b.startswith(a + ".") or \
        a.startswith(b + "[") or b.startswith(a + "[")


def _schema_paths(validator, doc):
    out = set()
    for e in validator.iter_errors(doc):
        parts = list(e.absolute_path)
        if e.validator == "additionalProperties":
            extra = [k for k in e.instance if k not in e.schema.get("properties", {})]
            parts = [parts + [k] for k in extra]
        elif e.validator == "propertyNames":
            parts = [parts + [e.instance]]
        else:
            parts = [parts]
        for p in parts:
            out.add("".join(f"[{x}]" if isinstance(x, int) else f".{x}" for x in p).lstrip("."))
    return out


@pytest.mark.parametrize("path, value, where", BAD, ids=[w for _, _, w in BAD])
def test_loader_rejects_what_the_schema_rejects(tmp_path, validator, base_doc, path, value,
                                                where):
    doc = _set(copy.deepcopy(base_doc), path, value)
    spaths = _schema_paths(validator, doc)
    assert any(_related(where, s) for s in spaths), (where, spaths)   # the corpus is bad
    f = tmp_path / "s.yaml"
    f.write_text(yaml.safe_dump(doc, sort_keys=False))
    with pytest.raises(ScenarioError) as e:
        validate(f)
    lpaths = {p.path for p in e.value.problems}
    assert any(_related(where, p) for p in lpaths), (where, [str(p) for p in e.value.problems])
    assert all("s.yaml" in str(p) for p in e.value.problems)
    # the message shows the bad value (or the bad key) and what was expected
    msg = next((str(p) for p in e.value.problems if p.path == where), None) or \
        next(str(p) for p in e.value.problems if _related(where, p.path))
    shown = repr(value) if not isinstance(value, dict) else None
    assert "expected" in msg or "unknown" in msg or "must" in msg or "not" in msg, msg
    if "unknown key" in msg:
        assert f"unknown key '{where.split('.')[-1]}'" in msg and "valid keys:" in msg, msg
    elif shown is not None and len(shown) < 40 and path[-1] == where.split(".")[-1]:
        assert shown in msg or str(value) in msg, msg


def test_base_document_is_valid(validator, base_doc, tmp_path):
    """The corpus's starting point is valid for both (so each fault above is the only one)."""
    assert not list(validator.iter_errors(base_doc))
    f = tmp_path / "ok.yaml"
    f.write_text(yaml.safe_dump(base_doc, sort_keys=False))
    validate(f)
