"""FMI 3.0 Co-Simulation versions of the blocks (``python -m models.build --fmi-version 3``).

Checked against things the build did not write: the FMI 3.0 XSD shipped with fmpy and fmpy's
FMI 3 validation; ``model.yaml`` expanded independently (``test_build.expand_yaml``); the list of
functions declared in fmpy's ``fmi3Functions.h`` (the DLL/SO must export exactly those); the
FMI 2.0 FMU of the same block, simulated by fmpy on the default experiment (outputs bit for bit
equal); and the FMI 3.0 standard's rules for misuse (ctypes calls with wrong tokens, wrong
sizes, wrong states, functions outside Co-Simulation: fmi3Error with a logged message, no crash).
"""
from __future__ import annotations

import ctypes
import re
import subprocess
import zipfile
from ctypes import (CFUNCTYPE, POINTER, byref, c_bool, c_char_p, c_double, c_int, c_size_t, c_uint,
                    c_void_p)
from pathlib import Path

import fmpy
import numpy as np
import pytest
from fmpy.validation import validate_fmu
from lxml import etree

from conftest import BUILDABLE
from test_build import expand_yaml, fmt, parse_xml_value

SCHEMA = Path(fmpy.__file__).resolve().parent / "schema" / "fmi3"
HEADERS = Path(fmpy.__file__).resolve().parent / "c-code"
OK, WARNING, DISCARD, ERROR = 0, 1, 2, 3
TYPES = {"Real": "Float64", "Integer": "Int32", "Boolean": "Boolean"}


def fmi3_functions() -> set:
    """Every function fmpy's fmi3Functions.h declares (``FMI3_Export fmi3XTYPE fmi3X;``)."""
    text = (HEADERS / "fmi3Functions.h").read_text()
    return set(re.findall(r"^FMI3_Export\s+\w+TYPE\s+(fmi3\w+);", text, re.M))


@pytest.fixture(scope="module")
def files3(fmu3_path):
    cache = {}

    def get(block):
        if block not in cache:
            with zipfile.ZipFile(fmu3_path(block)) as z:
                cache[block] = {n: z.read(n) for n in z.namelist()}
        return cache[block]
    return get


# ------------------------------------------------------------------------------ model description

@pytest.mark.parametrize("block", BUILDABLE)
def test_valid_against_fmi3_xsd_and_fmpy_validation(block, fmu3_path, files3):
    schema = etree.XMLSchema(etree.parse(str(SCHEMA / "fmi3ModelDescription.xsd")))
    doc = etree.fromstring(files3(block)["modelDescription.xml"])
    assert schema.validate(doc), schema.error_log
    bschema = etree.XMLSchema(etree.parse(str(SCHEMA / "fmi3BuildDescription.xsd")))
    assert bschema.validate(etree.fromstring(files3(block)["sources/buildDescription.xml"]))
    # fmpy: XSD, variable names (structured), model structure, start values, units, exactly
    # one independent variable, unique value references
    assert validate_fmu(str(fmu3_path(block))) == []


@pytest.mark.parametrize("block", BUILDABLE)
def test_model_description_matches_yaml(block, files3, fmu_path):
    raw, exp = expand_yaml(block)
    root = etree.fromstring(files3(block)["modelDescription.xml"])
    assert root.get("fmiVersion") == "3.0"
    assert root.get("modelName") == raw["model_identifier"]
    # the same token as the FMI 2.0 FMU: both are the hash of the one declaration
    with zipfile.ZipFile(fmu_path(block)) as z:
        fmi2 = etree.fromstring(z.read("modelDescription.xml"))
    assert root.get("instantiationToken") == fmi2.get("guid")
    cs = root.find("CoSimulation")
    assert cs.get("modelIdentifier") == raw["model_identifier"]
    for a in ("canHandleVariableCommunicationStepSize", "canGetAndSetFMUState", "canSerializeFMUState"):
        assert cs.get(a) == "true"
    for a in ("hasEventMode", "providesIntermediateUpdate", "mightReturnEarlyFromDoStep",
              "providesDirectionalDerivatives", "providesAdjointDerivatives"):
        assert cs.get(a) == "false", a
    # same units, log categories and default experiment as the FMI 2.0 description
    for tag in ("LogCategories", "DefaultExperiment"):
        assert etree.tostring(root.find(tag)) == etree.tostring(fmi2.find(tag))
    units2 = {u.get("name") for u in fmi2.find("UnitDefinitions")}
    assert {u.get("name") for u in root.find("UnitDefinitions")} == units2 | {"s"}
    mv = list(root.find("ModelVariables"))
    time, mv = mv[0], mv[1:]
    assert (time.tag, time.get("name"), time.get("valueReference"), time.get("causality"),
            time.get("unit")) == ("Float64", "time", "0", "independent", "s")
    assert [v.get("name") for v in mv] == [v["name"] for v in exp]
    for e, v in zip(mv, exp):
        where = f"{block}.{v['name']}"
        assert e.tag == TYPES[v["type"]], where
        assert int(e.get("valueReference")) == v["vr"], where
        assert (e.get("causality"), e.get("variability")) == (v["causality"], v["variability"]), where
        assert e.get("unit") == (str(v["unit"]) if "unit" in v else None), where
        if v["causality"] in ("parameter", "input"):
            assert parse_xml_value(e.get("start"), v["type"]) == fmt(v["start"], v["type"]), where
        else:
            assert e.get("start") is None and e.get("initial") == "calculated", where
        for b in ("min", "max"):
            assert (parse_xml_value(e.get(b), v["type"]) if e.get(b) is not None else None) == \
                (fmt(v[b], v["type"]) if b in v else None), where
    vr_of = {v["name"]: v["vr"] for v in exp}
    exp_outs = [v for v in exp if v["causality"] == "output"]
    outs = root.findall("ModelStructure/Output")
    assert [int(u.get("valueReference")) for u in outs] == [v["vr"] for v in exp_outs]
    for u, v in zip(outs, exp_outs):   # FMI 3.0 names value references, not indices
        assert [int(k) for k in u.get("dependencies").split()] == [vr_of[n] for n in v["deps"]]
    assert [int(u.get("valueReference")) for u in root.findall("ModelStructure/InitialUnknown")] == \
        [v["vr"] for v in exp_outs]


@pytest.mark.parametrize("block", BUILDABLE)
def test_layout_and_sources(block, files3):
    files = files3(block)
    ident = block
    assert f"binaries/x86_64-linux/{ident}.so" in files
    assert not any(n.startswith(("binaries/linux64", "binaries/win64")) for n in files)
    for f in ("fmi3_framework.c", "framework.c", "fmi3Functions.h", "fmi3FunctionTypes.h",
              "fmi3PlatformTypes.h", "fmi2FunctionTypes.h", "fmi2TypesPlatform.h", "model.c"):
        assert f"sources/{f}" in files
    assert "sources/fmi2_framework.c" not in files and "sources/fmi2Functions.h" not in files
    assert b"#define FMI_VERSION 3" in files["sources/config.h"]
    # the equations are the block's own model.c, byte for byte (one source for both versions)
    assert files["sources/model.c"] == (Path(__file__).parents[1] / "models" / block / "model.c").read_bytes()


def test_linux_binary_exports_exactly_the_fmi3_api(files3, tmp_path):
    so = tmp_path / "Controller.so"
    so.write_bytes(files3("Controller")["binaries/x86_64-linux/Controller.so"])
    syms = subprocess.run(["nm", "-D", "--defined-only", str(so)], capture_output=True, text=True).stdout
    exported = set(re.findall(r" T (\w+)$", syms, re.M))
    expected = fmi3_functions()
    assert len(expected) == 75          # FMI 3.0: every function of the API, all interface types
    assert exported == expected


@pytest.mark.parametrize("block", BUILDABLE)
def test_fmpy_simulates_alone_equal_to_fmi2(block, fmu_path, fmu3_path):
    """fmpy's FMI 3 Co-Simulation driver on the default experiment = the FMI 2.0 FMU, bit for bit."""
    # the default inputs are 0 (a body at rest, u = 0): hold every Real input at 0.01 and give
    # the controller gains and its actuator lag
    _, exp = expand_yaml(block)
    start = {v["name"]: 0.01 for v in exp if v["causality"] == "input" and v["type"] == "Real"}
    if block == "Controller":
        start.update({"K[1,1]": 2.0, "K[2,8]": -1.5, "actuator_bandwidth": 50.0})
    r2 = fmpy.simulate_fmu(str(fmu_path(block)), output_interval=None, start_values=start)
    r3 = fmpy.simulate_fmu(str(fmu3_path(block)), output_interval=None, start_values=start)
    assert r2.dtype.names == r3.dtype.names and len(r2) == len(r3) > 10
    for n in r2.dtype.names:
        assert np.array_equal(r2[n], r3[n]), n
    assert any(np.abs(r3[n]).max() > 0 for n in r3.dtype.names if n != "time")


def test_rebuild_from_sources(fmu3_path, tmp_path):
    with zipfile.ZipFile(fmu3_path("Controller")) as z:
        z.extractall(tmp_path)
    r = subprocess.run(["make", "-C", str(tmp_path / "sources")], capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr
    lib = ctypes.CDLL(str(tmp_path / "sources" / "Controller.so"))
    lib.fmi3GetVersion.restype = c_char_p
    assert lib.fmi3GetVersion() == b"3.0"


# ------------------------------------------------------------------------------ misuse (ctypes)

LOG = CFUNCTYPE(None, c_void_p, c_int, c_char_p, c_char_p)


class Raw3:
    """The FMI 3.0 library called directly: raw statuses, every logged message kept."""

    def __init__(self, fmu, tmp):
        with zipfile.ZipFile(fmu) as z:
            z.extractall(tmp)
        self.token = etree.parse(str(tmp / "modelDescription.xml")).getroot().get("instantiationToken").encode()
        self.ident = Path(fmu).stem
        self.lib = ctypes.CDLL(str(tmp / "binaries" / "x86_64-linux" / f"{self.ident}.so"))
        self.log = []
        self.cb = LOG(lambda env, status, cat, msg: self.log.append((status, cat.decode(), msg.decode())))
        L = self.lib
        L.fmi3InstantiateCoSimulation.restype = c_void_p
        L.fmi3InstantiateCoSimulation.argtypes = [c_char_p, c_char_p, c_char_p, c_bool, c_bool, c_bool, c_bool,
                                                  POINTER(c_uint), c_size_t, c_void_p, LOG, c_void_p]
        L.fmi3InstantiateModelExchange.restype = c_void_p
        L.fmi3InstantiateModelExchange.argtypes = [c_char_p, c_char_p, c_char_p, c_bool, c_bool, c_void_p, LOG]
        L.fmi3FreeInstance.argtypes = [c_void_p]
        L.fmi3EnterInitializationMode.argtypes = [c_void_p, c_bool, c_double, c_double, c_bool, c_double]
        for f in ("fmi3ExitInitializationMode", "fmi3Terminate", "fmi3Reset", "fmi3EnterEventMode",
                  "fmi3EnterStepMode", "fmi3EnterContinuousTimeMode"):
            getattr(L, f).argtypes = [c_void_p]
        for f, t in (("fmi3GetFloat64", c_double), ("fmi3SetFloat64", c_double),
                     ("fmi3GetInt32", c_int), ("fmi3GetBoolean", c_bool), ("fmi3GetUInt8", ctypes.c_uint8)):
            getattr(L, f).argtypes = [c_void_p, POINTER(c_uint), c_size_t, POINTER(t), c_size_t]
        L.fmi3DoStep.argtypes = [c_void_p, c_double, c_double, c_bool, POINTER(c_bool), POINTER(c_bool),
                                 POINTER(c_bool), POINTER(c_double)]
        L.fmi3GetFMUState.argtypes = [c_void_p, POINTER(c_void_p)]
        L.fmi3SetFMUState.argtypes = [c_void_p, c_void_p]
        L.fmi3FreeFMUState.argtypes = [c_void_p, POINTER(c_void_p)]
        L.fmi3SerializedFMUStateSize.argtypes = [c_void_p, c_void_p, POINTER(c_size_t)]
        L.fmi3SerializeFMUState.argtypes = [c_void_p, c_void_p, c_char_p, c_size_t]
        L.fmi3DeserializeFMUState.argtypes = [c_void_p, c_char_p, c_size_t, POINTER(c_void_p)]

    def instantiate(self, token=None, event_mode=False, name=b"inst"):
        return self.lib.fmi3InstantiateCoSimulation(name, token or self.token, None, False, True, event_mode,
                                                    False, None, 0, None, self.cb, None)

    def errors(self):
        return [m for s, cat, m in self.log if s == ERROR and cat == "logStatusError"]

    def get(self, c, vrs, n=None, fn="fmi3GetFloat64", t=c_double):
        vr = (c_uint * len(vrs))(*vrs)
        out = (t * max(len(vrs), 1))()
        s = getattr(self.lib, fn)(c, vr, len(vrs), out, len(vrs) if n is None else n)
        return s, list(out)[:len(vrs)]

    def step(self, c, t, h):
        flags = [c_bool(True), c_bool(True), c_bool(True), c_double(-1.0)]
        s = self.lib.fmi3DoStep(c, t, h, True, *[byref(f) for f in flags])
        return s, [f.value for f in flags]


@pytest.fixture
def raw(fmu3_path, tmp_path):
    return Raw3(fmu3_path("Controller"), tmp_path)


def _vr(raw, name):
    root = etree.parse(str(Path(raw.lib._name).parents[2] / "modelDescription.xml")).getroot()
    return next(int(v.get("valueReference")) for v in root.find("ModelVariables") if v.get("name") == name)


def test_instantiation_refusals_are_logged(raw):
    assert not raw.instantiate(token=b"{not-the-token}")
    assert "does not match" in raw.errors()[-1]
    assert not raw.instantiate(event_mode=True)
    assert "hasEventMode = false" in raw.errors()[-1]
    assert not raw.lib.fmi3InstantiateModelExchange(b"me", raw.token, None, False, True, None, raw.cb)
    assert "Co-Simulation only" in raw.errors()[-1]
    assert not raw.instantiate(name=b"")


def test_standard_sequence_time_and_flags(raw):
    c = raw.instantiate()
    assert c
    L = raw.lib
    assert L.fmi3EnterInitializationMode(c, False, 0.0, 0.25, True, 1.0) == OK
    assert L.fmi3ExitInitializationMode(c) == OK
    assert raw.get(c, [0]) == (OK, [0.25])                      # time, the independent variable
    s, (event, term, early, last) = raw.step(c, 0.25, 0.125)
    assert (s, event, term, early, last) == (OK, False, False, False, 0.375)
    assert raw.get(c, [0]) == (OK, [0.375])
    assert L.fmi3Terminate(c) == OK
    L.fmi3FreeInstance(c)
    assert raw.errors() == []


def test_misuse_returns_error_with_a_message(raw):
    L = raw.lib
    c = raw.instantiate()
    s, _ = raw.step(c, 0.0, 0.1)                                # before initialization
    assert s == ERROR and "fmi3DoStep: not allowed in state Instantiated" in raw.errors()[-1]
    assert L.fmi3Reset(c) == OK
    u_max = _vr(raw, "u_max")
    vr, val = (c_uint * 1)(u_max), (c_double * 1)(0.0)
    assert L.fmi3SetFloat64(c, vr, 1, val, 1) == ERROR
    assert "fmi3SetFloat64: u_max = 0 rejected: must be > 0.0 (min, exclusive)" in raw.errors()[-1]
    assert L.fmi3Reset(c) == OK
    assert L.fmi3SetFloat64(c, (c_uint * 1)(0), 1, (c_double * 1)(1.0), 1) == ERROR
    assert "time (value reference 0) is the independent variable" in raw.errors()[-1]
    assert L.fmi3Reset(c) == OK
    assert L.fmi3EnterInitializationMode(c, False, 0.0, 0.0, True, 1.0) == OK
    s, _ = raw.get(c, [u_max], n=2)                              # scalars: nValues = nvr
    assert s == ERROR and "nValues = 2, expected 1" in raw.errors()[-1]
    assert L.fmi3Reset(c) == OK
    assert L.fmi3EnterInitializationMode(c, False, 0.0, 0.0, True, 1.0) == OK
    s, _ = raw.get(c, [u_max], fn="fmi3GetInt32", t=c_int)
    assert s == ERROR and "u_max) is a Float64 variable, not a Int32" in raw.errors()[-1]
    assert L.fmi3Reset(c) == OK
    assert L.fmi3EnterInitializationMode(c, False, 0.0, 0.0, True, 1.0) == OK
    s, _ = raw.get(c, [u_max], fn="fmi3GetUInt8", t=ctypes.c_uint8)
    assert s == ERROR and "not a UInt8 (this FMU has no UInt8 variables)" in raw.errors()[-1]
    assert L.fmi3Reset(c) == OK
    assert L.fmi3EnterInitializationMode(c, False, 0.0, 0.0, True, 1.0) == OK
    assert L.fmi3ExitInitializationMode(c) == OK
    s, _ = raw.step(c, 0.5, 0.1)
    assert s == ERROR and "differs from the instance's time" in raw.errors()[-1]
    for f, why in (("fmi3EnterEventMode", "hasEventMode = false"), ("fmi3EnterStepMode", "no event mode"),
                   ("fmi3EnterContinuousTimeMode", "Model Exchange")):
        assert L.fmi3Reset(c) == OK
        assert getattr(L, f)(c) == ERROR and why in raw.errors()[-1], f
    for f in ("fmi3EnterEventMode", "fmi3ExitInitializationMode"):
        assert getattr(L, f)(None) == ERROR                     # NULL instance: no crash
    L.fmi3FreeInstance(c)
    assert all(m.startswith("[inst] fmi3") for m in raw.errors())


def test_fmu_state_round_trip_and_serialization(raw):
    L = raw.lib
    c = raw.instantiate()
    y1, u1 = _vr(raw, "y[1]"), _vr(raw, "u[1]")
    k11 = _vr(raw, "K[1,1]")
    L.fmi3SetFloat64(c, (c_uint * 1)(k11), 1, (c_double * 1)(2.0), 1)
    L.fmi3EnterInitializationMode(c, False, 0.0, 0.0, False, 0.0)
    L.fmi3ExitInitializationMode(c)
    L.fmi3SetFloat64(c, (c_uint * 1)(y1), 1, (c_double * 1)(3.0), 1)
    assert raw.step(c, 0.0, 0.1)[0] == OK
    st = c_void_p()
    assert L.fmi3GetFMUState(c, byref(st)) == OK
    size = c_size_t()
    assert L.fmi3SerializedFMUStateSize(c, st, byref(size)) == OK
    buf = ctypes.create_string_buffer(size.value)
    assert L.fmi3SerializeFMUState(c, st, buf, size.value) == OK
    L.fmi3SetFloat64(c, (c_uint * 1)(y1), 1, (c_double * 1)(-5.0), 1)
    assert raw.step(c, 0.1, 0.1)[0] == OK
    assert raw.get(c, [u1, 0]) == (OK, [-10.0, pytest.approx(0.2)])
    st2 = c_void_p()
    assert L.fmi3DeserializeFMUState(c, buf, size.value, byref(st2)) == OK
    assert L.fmi3SetFMUState(c, st2) == OK
    assert raw.get(c, [u1, 0]) == (OK, [6.0, pytest.approx(0.1)])   # u = K y = 2 * 3 at t = 0.1
    assert L.fmi3DeserializeFMUState(c, buf, size.value - 1, byref(st2)) == ERROR
    assert "not a serialized state" in raw.errors()[-1]
    for s in (st, st2):
        L.fmi3FreeFMUState(c, byref(s))
    L.fmi3FreeInstance(c)


def test_designs_build_one_variant_per_gains_file(tmp_path, capsys, monkeypatch):
    """``--designs DIR`` (make fmus: the FMI 3.0 controller of every design) bakes each file's gains."""
    from models import build
    monkeypatch.setenv("WIN64_CC", "")      # Linux binaries are enough here (test time)
    (tmp_path / "g").mkdir()
    (tmp_path / "g" / "mine.json").write_text('{"parameters": {"K[1,1]": 123.5, "u_max": 900.0}}')
    assert build.main(["Controller", "--fmi-version", "3", "--designs", str(tmp_path / "g"),
                       "--out", str(tmp_path / "o")]) == 0
    with zipfile.ZipFile(tmp_path / "o" / "Controller_mine.fmu") as z:
        root = etree.fromstring(z.read("modelDescription.xml"))
        assert "binaries/x86_64-linux/Controller_mine.so" in z.namelist()
    starts = {v.get("name"): v.get("start") for v in root.find("ModelVariables")}
    assert root.get("fmiVersion") == "3.0" and root.find("CoSimulation").get("modelIdentifier") == "Controller_mine"
    assert (float(starts["K[1,1]"]), float(starts["u_max"]), float(starts["K[2,8]"])) == (123.5, 900.0, 0.0)
    (tmp_path / "g" / "bad.json").write_text('{"parameters": {"u_max": -1}}')
    assert build.main(["Controller", "--fmi-version", "3", "--designs", str(tmp_path / "g"),
                       "--out", str(tmp_path / "o")]) == 2
    assert "bad.json: u_max = -1 is out of range: must be > 0.0 (min, exclusive)" in capsys.readouterr().err
