"""The build: generated modelDescription.xml, config.h and variables.c agree with model.yaml.

``model.yaml`` is read here with plain ``yaml`` and expanded independently of
``models.declarations``; the built files are parsed back (lxml, regular expressions) and every
name, value reference, causality, variability, start, bound, unit and dependency is compared.
The XML is also checked against the FMI 2.0 XSD shipped with fmpy and by fmpy's validator.
"""
from __future__ import annotations

import ctypes
import itertools
import json
import math
import re
import subprocess
import sys
import zipfile
from pathlib import Path

import fmpy
import pytest
import yaml
from fmpy.validation import validate_fmu
from lxml import etree

from conftest import BUILDABLE, ROOT
from models import build, declarations, generate

SCHEMA = Path(fmpy.__file__).resolve().parent / "schema"
UNITS = yaml.safe_load((ROOT / "models" / "units.yaml").read_text())


def expand_yaml(block):
    """Independent expansion of ``models/<block>/model.yaml`` into scalar variables."""
    raw = yaml.safe_load((ROOT / "models" / block / "model.yaml").read_text())
    out = []
    names_of = {}
    for v in raw["variables"]:
        shape = v.get("shape")
        if shape:
            idx = list(itertools.product(*[range(1, n + 1) for n in shape]))
            names = [f"{v['name']}[{','.join(map(str, i))}]" for i in idx]
        else:
            idx, names = [()], [v["name"]]
        names_of[v["name"]] = names
        for k, (n, i) in enumerate(zip(names, idx)):
            e = dict(v, name=n, base=v["name"], index=tuple(x - 1 for x in i), vr=v["vr"] + k)
            if isinstance(v.get("unit"), list):      # one unit per element (None: no unit)
                e.pop("unit")
                if v["unit"][k] is not None:
                    e["unit"] = v["unit"][k]
            out.append(e)
    for v in out:
        v["deps"] = [n for d in v.get("depends_on", []) for n in names_of[d]]
        default = "fixed" if v["causality"] == "parameter" else ("continuous" if v["type"] == "Real" else "discrete")
        v.setdefault("variability", default)
    return raw, out


def unpack(fmu):
    with zipfile.ZipFile(fmu) as z:
        return {n: z.read(n) for n in z.namelist()}


@pytest.fixture(scope="module")
def fmu_files(fmu_path):
    cache = {}

    def get(block):
        if block not in cache:
            cache[block] = unpack(fmu_path(block))
        return cache[block]
    return get


def fmt(x, typ):
    if typ == "Boolean":
        return "true" if x else "false"
    if typ == "Integer":
        return int(x)
    return float(x)


def parse_xml_value(s, typ):
    if typ == "Boolean":
        return s
    return int(s) if typ == "Integer" else float(s)


# ------------------------------------------------------------------------------ modelDescription

@pytest.mark.parametrize("block", BUILDABLE)
def test_model_description_matches_yaml(block, fmu_files):
    raw, exp = expand_yaml(block)
    root = etree.fromstring(fmu_files(block)["modelDescription.xml"])
    assert root.get("fmiVersion") == "2.0"
    assert root.get("modelName") == raw["model_identifier"]
    assert root.get("variableNamingConvention") == "structured"
    assert root.get("numberOfEventIndicators") == "0"
    cs = root.find("CoSimulation")
    assert cs.get("modelIdentifier") == raw["model_identifier"]
    for a in ("canHandleVariableCommunicationStepSize", "canGetAndSetFMUstate", "canSerializeFMUstate"):
        assert cs.get(a) == "true"
    assert cs.get("providesDirectionalDerivative") == "false"
    assert [c.get("name") for c in root.find("LogCategories")] == [
        "logEvents", "logStatusWarning", "logStatusError", "logCalls"]
    de = root.find("DefaultExperiment")
    for key, attr in (("start", "startTime"), ("stop", "stopTime"), ("step", "stepSize")):
        assert float(de.get(attr)) == float(raw["default_experiment"][key])
    svs = root.find("ModelVariables").findall("ScalarVariable")
    assert [s.get("name") for s in svs] == [v["name"] for v in exp]
    index = {s.get("name"): i for i, s in enumerate(svs, start=1)}
    for s, v in zip(svs, exp):
        where = f"{block}.{v['name']}"
        assert int(s.get("valueReference")) == v["vr"], where
        assert s.get("causality") == v["causality"], where
        assert s.get("variability") == v["variability"], where
        assert s.get("description") == " ".join(str(v.get("description", "")).split()) or \
            s.get("description") == str(v.get("description", "")).strip(), where
        t = s[0]
        assert t.tag == v["type"], where
        assert t.get("unit") == (str(v["unit"]) if "unit" in v else None), where
        if v["causality"] in ("parameter", "input"):
            assert parse_xml_value(t.get("start"), v["type"]) == fmt(v["start"], v["type"]), where
            assert s.get("initial") in (("exact",) if v["causality"] == "parameter" else (None,)), where
        else:  # calculated outputs carry no start value (FMI 2.0 sec. 2.2.7)
            assert t.get("start") is None and s.get("initial") == "calculated", where
        for b in ("min", "max"):
            if b in v:
                assert parse_xml_value(t.get(b), v["type"]) == fmt(v[b], v["type"]), where
            else:
                assert t.get(b) is None, where
    outs = root.find("ModelStructure/Outputs")
    exp_outs = [v for v in exp if v["causality"] == "output"]
    assert [int(u.get("index")) for u in outs] == [index[v["name"]] for v in exp_outs]
    for u, v in zip(outs, exp_outs):
        assert u.get("dependencies") is not None, v["name"]     # present even when empty
        deps = [int(k) for k in u.get("dependencies").split()]
        assert deps == [index[n] for n in v["deps"]], v["name"]
        assert all(svs[k - 1].get("causality") == "input" for k in deps)
        assert u.get("dependenciesKind").split() == ["dependent"] * len(deps)
    init = root.find("ModelStructure/InitialUnknowns")
    assert [int(u.get("index")) for u in init] == [index[v["name"]] for v in exp_outs]


@pytest.mark.parametrize("block", BUILDABLE)
def test_units_match_units_yaml(block, fmu_files):
    _, exp = expand_yaml(block)
    root = etree.fromstring(fmu_files(block)["modelDescription.xml"])
    defined = {u.get("name"): u for u in (root.find("UnitDefinitions") if root.find("UnitDefinitions") is not None else [])}
    used = {str(v["unit"]) for v in exp if "unit" in v}
    assert set(defined) == used
    for name in used:
        spec = dict(UNITS[name] or {})
        display = spec.pop("display", [])
        base = defined[name].find("BaseUnit")
        for e in ("kg", "m", "s", "A", "K", "mol", "cd", "rad"):
            assert int(base.get(e, "0")) == spec.get(e, 0), (name, e)
        disp = {d.get("name"): float(d.get("factor")) for d in defined[name].findall("DisplayUnit")}
        assert disp == {d["name"]: d["factor"] for d in display}
    if "m/s" in used:
        assert {d.get("name"): float(d.get("factor")) for d in defined["m/s"].findall("DisplayUnit")} == {"km/h": 3.6}
    if "rad" in used:
        d = defined["rad"].find("DisplayUnit")
        assert d.get("name") == "deg" and float(d.get("factor")) == pytest.approx(180 / math.pi, rel=1e-15)


def test_units_yaml_physics():
    """Spot-check the SI exponents and display factors in units.yaml against textbook definitions."""
    def base(u):
        return {k: v for k, v in UNITS[u].items() if k != "display"}

    def display(u):
        return {d["name"]: d["factor"] for d in UNITS[u].get("display", [])}
    assert base("N") == {"kg": 1, "m": 1, "s": -2}
    assert base("N/m") == {"kg": 1, "s": -2}
    assert base("N.s/m") == {"kg": 1, "s": -1}
    assert base("kg.m2") == {"kg": 1, "m": 2}
    assert base("m/s2") == {"m": 1, "s": -2}
    # display = factor * SI value: 1 N = 0.001 kN, 1 m = 1000 mm = 100 cm, 1 N/m = 0.001 N/mm
    assert display("N") == {"kN": 1e-3}
    assert display("m") == {"mm": 1e3, "cm": 1e2}
    assert display("N/m") == {"N/mm": 1e-3, "kN/m": 1e-3}
    assert display("m/s") == {"km/h": 3.6}


@pytest.mark.parametrize("block", BUILDABLE)
def test_xml_valid_against_fmi2_xsd(block, fmu_files):
    schema = etree.XMLSchema(etree.parse(str(SCHEMA / "fmi2" / "fmi2ModelDescription.xsd")))
    doc = etree.fromstring(fmu_files(block)["modelDescription.xml"])
    assert schema.validate(doc), schema.error_log


@pytest.mark.parametrize("block", BUILDABLE)
def test_fmpy_validation_reports_no_problem(block, fmu_path):
    assert validate_fmu(str(fmu_path(block))) == []


@pytest.mark.parametrize("block", BUILDABLE)
def test_build_description_valid(block, fmu_files):
    files = fmu_files(block)
    schema = etree.XMLSchema(etree.parse(str(SCHEMA / "fmi3" / "fmi3BuildDescription.xsd")))
    doc = etree.fromstring(files["sources/buildDescription.xml"])
    assert schema.validate(doc), schema.error_log
    root = etree.fromstring(files["modelDescription.xml"])
    listed = [f.get("name") for f in root.find("CoSimulation/SourceFiles")]
    assert listed == [s.get("name") for s in doc.iter("SourceFile")]
    for f in listed:
        assert f"sources/{f}" in files
    for h in ("framework.h", "config.h", "fmi2Functions.h", "fmi2FunctionTypes.h", "fmi2TypesPlatform.h"):
        assert f"sources/{h}" in files
    ident = root.find("CoSimulation").get("modelIdentifier")
    assert f"binaries/linux64/{ident}.so" in files


# ------------------------------------------------------------------------------ generated C

@pytest.mark.parametrize("block", BUILDABLE)
def test_config_h_matches_yaml(block, fmu_files):
    raw, exp = expand_yaml(block)
    files = fmu_files(block)
    text = files["sources/config.h"].decode()
    guid = etree.fromstring(files["modelDescription.xml"]).get("guid")
    assert re.search(r'#define MODEL_IDENTIFIER "(\w+)"', text).group(1) == raw["model_identifier"]
    assert re.search(r'#define INSTANTIATION_TOKEN "([^"]+)"', text).group(1) == guid
    assert re.fullmatch(r"\{[0-9a-f]{8}-[0-9a-f]{4}-[0-9a-f]{4}-[0-9a-f]{4}-[0-9a-f]{12}\}", guid)
    enum = {m.group(1): int(m.group(2)) for m in re.finditer(r"\bvr_(\w+) = (\d+),", text)}
    c_name = {v["name"]: re.sub(r"[\[,]", "_", v["name"]).replace("]", "") for v in exp}
    assert enum == {c_name[v["name"]]: v["vr"] for v in exp}
    body = re.search(r"typedef struct ModelData \{(.*?)\} ModelData;", text, re.S).group(1)
    fields = re.findall(r"^\s+(\w+) (\w+)((?:\[\d+\])*);", body, re.M)
    ctype = {"Real": "double", "Integer": "int", "Boolean": "fmi2Boolean"}
    want = [(ctype[v["type"]], v["name"], "".join(f"[{n}]" for n in v.get("shape", [])))
            for v in raw["variables"]]
    want += [tuple(re.match(r"(\w+)\s+(\w+)((?:\[\d+\])*)", f).groups()) for f in raw.get("internal", [])]
    assert fields == want


@pytest.mark.parametrize("block", BUILDABLE)
def test_variables_c_matches_yaml(block, fmu_files):
    _, exp = expand_yaml(block)
    text = fmu_files(block)["sources/variables.c"].decode()
    defaults = dict(re.findall(r"^\s+(d->\w+(?:\[\d+\])*) = ([^;]+);", 
                               re.search(r"void cfg_set_defaults\(ModelData \*d\)\s*\{(.*?)\n\}", text, re.S).group(1),
                               re.M))
    for v in exp:
        ref = "d->" + v["base"] + "".join(f"[{i}]" for i in v["index"])
        lit = defaults[ref]
        if v["type"] == "Boolean":
            assert lit == ("fmi2True" if v["start"] else "fmi2False"), v["name"]
        else:
            assert float(lit) == float(v["start"]), v["name"]
    c_name = lambda n: re.sub(r"[\[,]", "_", n).replace("]", "")
    for v in exp:
        getter = {"Real": "cfg_get_real", "Integer": "cfg_get_integer", "Boolean": "cfg_get_boolean"}[v["type"]]
        setter = getter.replace("get", "set")
        gbody = re.search(getter + r"\(.*?\n\}", text, re.S).group(0)
        sbody = re.search(setter + r"\(.*?\n\}", text, re.S).group(0)
        assert f"case vr_{c_name(v['name'])}: *value = " in gbody, v["name"]
        case = re.search(rf"case vr_{re.escape(c_name(v['name']))}:(.*?)(?=case vr_|default:)", sbody, re.S).group(1)
        if v["causality"] in ("output", "local"):
            assert "not_settable" in case and "= value" not in case, v["name"]
            continue
        assert "= value;" in case
        if v["type"] == "Real":
            assert "isfinite(value)" in case, v["name"]
        mask = re.search(r"m->state & \(([^)]*)\)", case).group(1)
        states = set(re.findall(r"STATE_\w+", mask))
        if v["causality"] == "parameter" and v["variability"] == "fixed":
            assert states == {"STATE_INSTANTIATED", "STATE_INITIALIZATION_MODE"}, v["name"]
        else:
            assert states == {"STATE_INSTANTIATED", "STATE_INITIALIZATION_MODE", "STATE_STEP_COMPLETE"}
        for b, ops in (("min", (">", ">=")), ("max", ("<", "<="))):
            if b in v:
                op = ops[0] if v.get(f"{b}_exclusive") else ops[1]
                m = re.search(rf"if \(!\(value {re.escape(op)} ([^)]+)\)\)", case)
                assert m and float(m.group(1)) == float(v[b]), (v["name"], b)


# ------------------------------------------------------------------------------ rebuild from sources

def test_sources_rebuild_standalone(fmu_path, tmp_path):
    """The FMU's sources/ folder (with its Makefile) rebuilds an equivalent binary on its own."""
    with zipfile.ZipFile(fmu_path("Controller")) as z:
        z.extractall(tmp_path)
    r = subprocess.run(["make", "-C", str(tmp_path / "sources")], capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr
    so = tmp_path / "sources" / "Controller.so"
    syms = subprocess.run(["nm", "-D", "--defined-only", str(so)], capture_output=True, text=True).stdout
    exported = set(re.findall(r" T (\w+)$", syms, re.M))
    assert {"fmi2Instantiate", "fmi2DoStep", "fmi2GetReal", "fmi2SerializeFMUstate"} <= exported
    assert not exported & {"model_step", "model_outputs", "cfg_set_real", "fmu_log", "fmu_c2d"}
    lib = ctypes.CDLL(str(so))
    lib.fmi2GetVersion.restype = ctypes.c_char_p
    assert lib.fmi2GetVersion() == b"2.0"
    lib.fmi2Instantiate.restype = ctypes.c_void_p
    lib.fmi2Instantiate.argtypes = [ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_char_p,
                                    ctypes.c_void_p, ctypes.c_int, ctypes.c_int]
    lib.fmi2FreeInstance.argtypes = [ctypes.c_void_p]
    guid = etree.parse(str(tmp_path / "modelDescription.xml")).getroot().get("guid")
    c = lib.fmi2Instantiate(b"x", 1, guid.encode(), None, None, 0, 0)
    assert c
    lib.fmi2FreeInstance(c)


def test_shipped_binary_exports_only_the_fmi_api(fmu_files):
    import tempfile
    with tempfile.NamedTemporaryFile(suffix=".so") as f:
        f.write(fmu_files("Controller")["binaries/linux64/Controller.so"])
        f.flush()
        syms = subprocess.run(["nm", "-D", "--defined-only", f.name], capture_output=True, text=True).stdout
    exported = set(re.findall(r" T (\w+)$", syms, re.M))
    assert exported and all(s.startswith("fmi2") for s in exported), exported
    common = """GetTypesPlatform GetVersion SetDebugLogging Instantiate FreeInstance SetupExperiment
        EnterInitializationMode ExitInitializationMode Terminate Reset GetReal GetInteger GetBoolean
        GetString SetReal SetInteger SetBoolean SetString GetFMUstate SetFMUstate FreeFMUstate
        SerializedFMUstateSize SerializeFMUstate DeSerializeFMUstate GetDirectionalDerivative"""
    cosim = """SetRealInputDerivatives GetRealOutputDerivatives DoStep CancelStep GetStatus GetRealStatus
        GetIntegerStatus GetBooleanStatus GetStringStatus"""
    # FMI 2.0 sec. 2.1 (common) + 4.2 (Co-Simulation): 25 + 9 functions; no Model Exchange ones
    assert exported == {"fmi2" + n for n in (common + " " + cosim).split()}


# ------------------------------------------------------------------------------ token, overrides

def test_token_is_a_hash_of_the_declaration():
    d = declarations.load("Controller")
    t1 = generate.instantiation_token(d, "Controller")
    assert t1 == generate.instantiation_token(declarations.load("Controller"), "Controller")
    d2 = build.apply_overrides(d, {"K[2,8]": 1.0})
    assert generate.instantiation_token(d2, "Controller") != t1
    assert generate.instantiation_token(d, "Controller_X") != t1


def test_overrides_by_element_and_by_array():
    d = declarations.load("Controller")
    K = [[float(10 * i + j) for j in range(8)] for i in range(2)]
    a = build.apply_overrides(d, {"K": K})
    b = build.apply_overrides(d, {f"K[{i + 1},{j + 1}]": K[i][j] for i in range(2) for j in range(8)})
    assert a.parameter_defaults() == b.parameter_defaults()
    assert a.parameter_defaults()["K[2,3]"] == 12.0
    import numpy as np
    c = build.apply_overrides(d, {"K": np.array(K), "saturation": np.bool_(True), "u_max": np.float32(2.5)})
    assert c.parameter_defaults() == {**a.parameter_defaults(), "saturation": True, "u_max": 2.5}
    with pytest.raises(build.BuildError, match=r"K has shape \[2\], Controller declares \[2, 8\]"):
        build.apply_overrides(d, {"K": [1.0, 2.0]})


@pytest.mark.parametrize("args, message", [
    (["NoSuchBlock"], "unknown block 'NoSuchBlock'"),
    (["Controller", "--set", "K[3,1]=1"], "'K[3,1]' is not a variable of Controller"),
    (["Controller", "--set", "u_max=0"], "u_max = '0' is out of range: must be > 0.0"),
    (["Controller", "--set", "u_max=abc"], "u_max = 'abc' is not a number"),
    (["Controller", "--set", "u_max=nan"], "is not finite"),
    (["Controller", "--set", "u[1]=3"], "u[1] is an output, only parameter start values"),
    (["Controller", "--set", "u_max"], "expected NAME=VALUE"),
    (["Controller", "--identifier", "1bad"], "is not a C identifier"),
    (["Controller", "HalfCar", "--identifier", "X"], "need exactly one BLOCK"),
])
def test_cli_user_errors_exit_2_without_traceback(args, message, tmp_path):
    r = subprocess.run([sys.executable, "-m", "models.build", *args, "--out", str(tmp_path)],
                       cwd=ROOT, capture_output=True, text=True)
    assert r.returncode == 2, r.stdout + r.stderr
    assert "Traceback" not in r.stderr
    assert message in r.stderr, r.stderr
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("content, message", [
    (b"{not json", "invalid JSON"),
    (b'{"K[1,1]": 1.0}', 'must contain a "parameters" object'),
    (b'{"parameters": {"u_max": -3}}', "u_max = -3 is out of range"),
    (b'{"parameters": {"saturation": 2}}', "saturation = 2 is not a Boolean"),
    (b'{"parameters": {"K[1,1]": 1.0}, "note": "caf\xe9"}', "not UTF-8 text: byte 0xe9 at line 1"),
    (b"[" * 100000, "cannot read gains file as JSON (RecursionError)"),
], ids=["json", "no-parameters", "range", "boolean", "latin-1", "deep"])
def test_cli_bad_gains_file(content, message, tmp_path):
    g = tmp_path / "gains.json"
    g.write_bytes(content)
    r = subprocess.run([sys.executable, "-m", "models.build", "Controller", "--gains", str(g),
                        "--out", str(tmp_path / "out")], cwd=ROOT, capture_output=True, text=True)
    assert r.returncode == 2 and "Traceback" not in r.stderr, r.stderr
    assert message in r.stderr and str(g) in r.stderr, r.stderr
    assert not (tmp_path / "out").exists()
    r = subprocess.run([sys.executable, "-m", "models.build", "Controller", "--gains", str(tmp_path / "missing.json")],
                       cwd=ROOT, capture_output=True, text=True)
    assert r.returncode == 2 and "cannot read gains file" in r.stderr


def test_bad_declarations_are_named(tmp_path):
    good = yaml.safe_load((ROOT / "models" / "Controller" / "model.yaml").read_text())
    cases = [
        (lambda d: d["variables"][1].update(unit="furlong"), "unit 'furlong' is not defined"),
        (lambda d: d["variables"][4].pop("depends_on"), "outputs must declare depends_on"),
        (lambda d: d["variables"][4].update(depends_on=["nope"]), "depends_on names unknown variable 'nope'"),
        (lambda d: d["variables"][1].update(start=-1.0), "start -1.0 is out of range"),
        (lambda d: d["variables"][1].update(vr=5), "value reference 5 already used by K[1,5]"),
        (lambda d: d["variables"][2].update(variability="continuous"), "variability 'continuous' not allowed"),
        (lambda d: d["variables"][0].update(type="Float"), "type 'Float' is not one of"),
        (lambda d: d.update(internal=["double *p"]), "internal field 'double *p'"),
        (lambda d: d["variables"][1].pop("unit"), "variable u_max: a Real variable needs a unit"),
        (lambda d: d["variables"][4].update(unit=["N"]), "1 units for 2 elements"),
        (lambda d: d["variables"][1].update(unit=["N"]), "a list of units needs an array"),
        (lambda d: d["variables"][3].update(unit="m"), "a variable with generic_unit declares no unit"),
        (lambda d: d["variables"][2].update(generic_unit="any"), "only Real variables have units"),
    ]
    for mutate, message in cases:
        d = json.loads(json.dumps(good))
        mutate(d)
        p = tmp_path / "model.yaml"
        p.write_text(yaml.safe_dump(d))
        with pytest.raises(declarations.DeclarationError) as e:
            generate.check_declaration(declarations.load(p), generate.load_units())
        assert message in str(e.value) and str(p) in str(e.value), str(e.value)


# ------------------------------------------------------------------------------ build mechanics

def test_rebuild_skipped_when_unchanged_and_written_atomically(tmp_path):
    f1 = build.build_fmu("Controller", out_dir=tmp_path)
    m1 = f1.stat().st_mtime_ns
    f2 = build.build_fmu("Controller", out_dir=tmp_path)
    assert f2 == f1 and f2.stat().st_mtime_ns == m1             # up to date: not rewritten
    f3 = build.build_fmu("Controller", out_dir=tmp_path, start_overrides={"u_max": 99.0})
    assert f3.stat().st_mtime_ns != m1                          # content changed: rebuilt
    assert sorted(p.name for p in tmp_path.iterdir()) == ["Controller.fmu"]   # no temporary left
    with zipfile.ZipFile(f3) as z:
        assert z.testzip() is None
        md = z.read("modelDescription.xml").decode()
    assert 'name="u_max"' in md and 'start="99.0"' in md
    assert not list((ROOT / "build").glob(".Controller.*"))


def test_make_fmus_target():
    r = subprocess.run(["make", "-s", "fmus"], cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stdout + r.stderr
    for block in BUILDABLE:
        assert (ROOT / "fmus" / f"{block}.fmu").is_file()


def test_compile_failure_is_reported(monkeypatch, tmp_path, capsys):
    """gcc's diagnostics reach the user (exit 1), and nothing is written."""
    monkeypatch.setattr(build, "CFLAGS", build.CFLAGS + ("-DINSTANTIATION_TOKEN=broken(",))
    with pytest.raises(build.CompileError, match=r"Controller: gcc failed .*\n\$ gcc"):
        build.build_fmu("Controller", out_dir=tmp_path)
    assert build.main(["Controller", "--out", str(tmp_path)]) == 1
    assert "error: Controller: gcc failed" in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []


def test_fmpy_rebuilds_binary_from_build_description(fmu_path, tmp_path):
    """Another tool (fmpy + CMake, driven by sources/buildDescription.xml) rebuilds a working binary."""
    from fmpy.build import build_platform_binary
    u = tmp_path / "u"
    with zipfile.ZipFile(fmu_path("Controller")) as z:
        z.extractall(u)
    so = u / "binaries" / "linux64" / "Controller.so"
    so.unlink()
    (tmp_path / "b").mkdir()
    build_platform_binary(str(u), build_dir=str(tmp_path / "b"))
    assert so.is_file()
    r = fmpy.simulate_fmu(str(u), stop_time=0.01, start_values={"K[1,1]": 2.0, "K[2,8]": -1.5,
                                                                "y[1]": 3.0, "y[8]": 4.0},
                          output=["u[1]", "u[2]"])
    assert r["u[1]"][-1] == 6.0 and r["u[2]"][-1] == -6.0
