"""``python -m orchestrator diagram``: the drawn SVG against the scenario read independently.

The scenario files are read here with yaml (following ``extends``) and the FMUs' model
descriptions with fmpy; the SVG that Graphviz writes is parsed: one block per instance, one
arrow per connection (array connections once, with their width), the parameters and gains
file the case sets, the evaluation order, the direct-feedthrough chain; bad input as for
``validate`` (exit 2, nothing written); a missing ``dot`` is a clear error (exit 1).
"""
from __future__ import annotations

import re
import subprocess
import sys
import xml.etree.ElementTree as ET
from collections import Counter
from pathlib import Path

import pytest
import yaml
from fmpy import read_model_description

from orchestrator.cli import main

ROOT = Path(__file__).resolve().parents[1]
SVG = "{http://www.w3.org/2000/svg}"


def _scenario(path):
    """The scenario's instances, connections and the case's parameters, by hand."""
    path = Path(path)
    d = yaml.safe_load(path.read_text())
    chain = [(path, d)]
    while "extends" in d:
        path = (path.parent / d["extends"]).resolve()
        d = yaml.safe_load(path.read_text())
        chain.append((path, d))
    merged = {}
    for p, doc in reversed(chain):
        for k, v in doc.items():
            if k == "instances":
                merged.setdefault("instances", {}).update(
                    {n: (p.parent / i["fmu"]).resolve() for n, i in v.items()})
            elif k == "parameters":
                for inst, vals in v.items():
                    merged.setdefault("parameters", {}).setdefault(inst, {}).update(vals)
            else:
                merged[k] = v
    return merged


def _groups(connections):
    """``{(src, src base, dst, dst base): count}`` of the scalar connections as written."""
    out = Counter()
    for c in connections:
        a, b = (s.strip() for s in c.split("->"))
        (si, sv), (di, dv) = a.split(".", 1), b.split(".", 1)
        out[(si, sv.split("[")[0], di, dv.split("[")[0])] += 1
    return out


def _svg(path):
    root = ET.parse(path).getroot()
    nodes, edges = {}, {}
    for g in root.iter(f"{SVG}g"):
        gid, cls = g.get("id", ""), g.get("class")
        texts = [t.text or "" for t in g.iter(f"{SVG}text")]
        if cls == "node":
            nodes[gid.removeprefix("block:")] = texts
        elif cls == "edge":
            strokes = {p.get("stroke") for p in g.iter(f"{SVG}path")}
            edges[gid] = (texts, strokes)
    return nodes, edges, root


@pytest.fixture(scope="module")
def bump40_svg(tmp_path_factory, fmu_path):
    for b in ("Road", "HubMotor", "HalfCar", "Controller"):
        fmu_path(b)
    out = tmp_path_factory.mktemp("diagram") / "bump40.svg"
    assert main(["diagram", str(ROOT / "scenarios" / "bump40.yaml"), "--case", "active",
                 "-o", str(out)]) == 0
    return out


def test_every_instance_and_connection(bump40_svg):
    scen = _scenario(ROOT / "scenarios" / "bump40.yaml")
    nodes, edges, _ = _svg(bump40_svg)
    assert set(nodes) == set(scen["instances"])
    want = _groups(scen["connections"])
    got = {}
    for eid, (texts, _) in edges.items():
        m = re.fullmatch(r"(\w+)\.(\w+)->(\w+)\.(\w+)", eid)
        assert m, eid
        width = next((int(t[1:]) for t in texts if t.startswith("\u00d7")), 1)
        got[m.groups()] = width
    assert got == dict(want)                 # body.x[1..8] -> ctrl.y[1..8]: one arrow, x8
    assert got[("body", "x", "ctrl", "y")] == 8
    for name, texts in nodes.items():        # FMU file in the block
        assert Path(scen["instances"][name]).name in texts, name


def test_ports_by_name(bump40_svg):
    scen = _scenario(ROOT / "scenarios" / "bump40.yaml")
    nodes, _, _ = _svg(bump40_svg)
    for name, fmu in scen["instances"].items():
        md = read_model_description(str(fmu))
        ports = {v.name.split("[")[0] for v in md.modelVariables
                 if v.causality in ("input", "output")}
        shown = {t.split("[")[0] for t in nodes[name]}
        assert ports <= shown, (name, ports - shown)
    assert "x[1..8]" in nodes["body"] and "y[1..8]" in nodes["ctrl"]


def test_parameters_and_gains_of_the_case(bump40_svg):
    scen = _scenario(ROOT / "scenarios" / "bump40.yaml")
    nodes, _, _ = _svg(bump40_svg)
    case = scen["cases"]["active"]["parameters"]
    gains = Path(case["ctrl"]["gains"]).name
    assert any(t.startswith(f"gains: {gains}") for t in nodes["ctrl"])
    assert not any(t.startswith("K[") for t in nodes["ctrl"])    # summarised as the file
    for inst, vals in scen["parameters"].items():
        for var, v in vals.items():
            text = (f"{var} = {v['value']:g} {v['unit']}" if isinstance(v, dict)
                    else f"{var} = {v:g}")
            assert text in nodes[inst], (inst, text, nodes[inst])


def _inputs_outputs(fmu):
    md = read_model_description(str(fmu))
    ins = {v.name for v in md.modelVariables if v.causality == "input"}
    dep = {u.variable.name: {d.name for d in (u.dependencies or [])} for u in md.outputs}
    return ins, dep


def test_order_and_feedthrough_chain(bump40_svg):
    scen = _scenario(ROOT / "scenarios" / "bump40.yaml")
    nodes, edges, root = _svg(bump40_svg)
    order = {}
    for name, texts in nodes.items():
        (k,) = [int(t.rsplit(" ", 1)[1]) for t in texts if t.startswith("Gauss-Seidel step")]
        order[name] = k
    assert sorted(order.values()) == list(range(1, len(nodes) + 1))
    io = {n: _inputs_outputs(f) for n, f in scen["instances"].items()}
    # blocks without inputs step first; the controller, whose u depends on y (direct
    # feedthrough in its ModelStructure), steps before the body, whose x depends on no input
    first = {n for n, (ins, _) in io.items() if not ins}
    assert {n for n, k in order.items() if k <= len(first)} == first
    assert any(io["ctrl"][1].get(f"u[{i}]") for i in (1, 2))
    assert not any(io["body"][1].get(f"x[{i}]") for i in range(1, 9))
    assert order["ctrl"] < order["body"]
    text = " ".join(t.text or "" for t in root.iter(f"{SVG}text"))
    assert "Gauss-Seidel stepping order" in text and "4 ctrl" in text and "5 body" in text
    # the chain body.x -> ctrl.y => ctrl.u -> body.F_act: orange, every other arrow black
    chain = {e for e in edges if e.startswith("body.x->") or e.startswith("ctrl.u->")}
    assert len(chain) == 3
    for eid, (_, strokes) in edges.items():
        assert strokes == ({"#d95f02"} if eid in chain else {"black"}), eid


def test_jacobi_levels_and_png_pdf(tmp_path, fmu_path):
    fmu_path("HalfCar")
    src = (ROOT / "scenarios" / "bump40.yaml").read_text()
    p = tmp_path / "j.yaml"
    base = (ROOT / "scenarios" / "base" / "halfcar.yaml").resolve()
    src = src.replace("../gains/", str((ROOT / "gains").resolve()) + "/")
    p.write_text(src.replace("extends: base/halfcar.yaml", f"extends: {base}") +
                 "experiment: {start: 0.0, stop: 0.1, step: 1.0e-4, algorithm: jacobi}\n")
    out = tmp_path / "j.svg"
    assert main(["diagram", str(p), "--case", "passive", "-o", str(out)]) == 0
    nodes, _, root = _svg(out)
    assert all(any(t.startswith("Jacobi") for t in texts) for texts in nodes.values())
    assert any(t == "Jacobi, outputs level 1" for t in nodes["ctrl"])
    text = " ".join(t.text or "" for t in root.iter(f"{SVG}text"))
    assert "level 0:" in text and "level 1: ctrl.u" in text
    for suffix, magic in ((".png", b"\x89PNG"), (".pdf", b"%PDF")):
        f = tmp_path / f"j{suffix}"
        assert main(["diagram", str(p), "--case", "passive", "-o", str(f)]) == 0
        assert f.read_bytes()[:4] == magic


def _cli(args, env=None):
    return subprocess.run([sys.executable, "-m", "orchestrator", *args], cwd=ROOT,
                          capture_output=True, text=True, env=env, timeout=120)


def test_bad_input_as_for_validate(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: x\ninstances:\n  a: {fmu: nowhere.fmu}\nconectons: []\n")
    v = _cli(["validate", str(bad)])
    d = _cli(["diagram", str(bad), "-o", str(tmp_path / "o.svg")])
    assert v.returncode == d.returncode == 2
    assert d.stderr == v.stderr and "Traceback" not in d.stderr
    b40 = str(ROOT / "scenarios" / "bump40.yaml")
    for args, what in ((["--case", "activ"], "did you mean 'active'"),
                       ([], "choose one with --case NAME")):
        r = _cli(["diagram", b40, *args, "-o", str(tmp_path / "o.svg")])
        assert r.returncode == 2 and what in r.stderr and "Traceback" not in r.stderr
    r = _cli(["diagram", b40, "--case", "active", "-o", str(tmp_path / "o.gif")])
    assert r.returncode == 2 and "expected a file ending in .svg, .png or .pdf" in r.stderr
    assert not list(tmp_path.glob("o.*"))


def test_missing_dot_is_a_clear_error(tmp_path):
    import os
    env = dict(os.environ, PATH=str(tmp_path))          # no dot on PATH
    out = tmp_path / "o.svg"
    r = _cli(["diagram", str(ROOT / "scenarios" / "bump40.yaml"), "--case", "active",
              "-o", str(out)], env=env)
    assert r.returncode == 1, r.stderr
    assert "'dot' program was not found" in r.stderr and "Traceback" not in r.stderr
    assert not out.exists()
