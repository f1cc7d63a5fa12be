"""``python -m orchestrator export-ssp``: the SSP 1.0 archive of one case of a scenario.

Checked against things the exporter does not compute itself: the SSP schema shipped in fmpy
(through fmpy's own SSD reader, with validation), the gains file and unit conversion written
by the test, the scenario's connection list expanded by hand, the FMU files' bytes.
"""
from __future__ import annotations

import hashlib
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest
from lxml import etree

from interop_helpers import GAINS, halfcar_scenario

ROOT = Path(__file__).resolve().parents[1]
NS = {"ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
      "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
      "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
      "osp": "https://opensimulationplatform.com/SSP/OSPAnnotations"}


def cli(*args, cwd=ROOT):
    return subprocess.run([sys.executable, "-m", "orchestrator", *map(str, args)], cwd=cwd,
                          capture_output=True, text=True)


@pytest.fixture(scope="module")
def exported(tmp_path_factory, fmu_path):
    tmp = tmp_path_factory.mktemp("ssp")
    scen = halfcar_scenario(tmp, fmu_path)
    out = tmp / "out" / "interop_active.ssp"
    r = cli("export-ssp", scen, "--case", "active", "-o", out)
    assert r.returncode == 0, r.stderr
    assert f"ssp: {out}" in r.stdout
    return scen, out


def ssd_of(path):
    with zipfile.ZipFile(path) as z:
        return etree.fromstring(z.read("SystemStructure.ssd"))


def test_archive_layout_and_fmus_byte_identical(exported, fmu_path):
    _, out = exported
    with zipfile.ZipFile(out) as z:
        names = sorted(z.namelist())
        assert names == ["SystemStructure.ssd", "resources/Controller.fmu",
                         "resources/HalfCar.fmu", "resources/HubMotor.fmu", "resources/Road.fmu"]
        for b in ("Road", "HubMotor", "HalfCar", "Controller"):
            assert (hashlib.sha256(z.read(f"resources/{b}.fmu")).digest()
                    == hashlib.sha256(Path(fmu_path(b)).read_bytes()).digest())
    assert not list(out.parent.glob(".*.tmp")), "temporary file left behind"


def test_ssd_valid_against_the_ssp_schema_shipped_in_fmpy(exported):
    """fmpy's own SSD reader, with schema validation (fmpy/ssp/schema), accepts the file."""
    import fmpy
    from fmpy.ssp.ssd import read_ssd
    _, out = exported
    assert (Path(fmpy.__file__).parent / "ssp" / "schema" /
            "SystemStructureDescription.xsd").is_file()
    ssd = read_ssd(str(out), validate=True)
    comps = {c.name: c for c in ssd.system.elements}
    assert sorted(comps) == ["body", "ctrl", "motor_front", "motor_rear", "road"]
    assert comps["motor_front"].source == comps["motor_rear"].source == "resources/HubMotor.fmu"
    # and a schema-invalid variant is rejected by the same reader (the check can fail)
    bad = out.parent / "bad.ssp"
    with zipfile.ZipFile(out) as zin, zipfile.ZipFile(bad, "w") as zout:
        for n in zin.namelist():
            data = zin.read(n)
            if n == "SystemStructure.ssd":
                data = data.replace(b'kind="input"', b'kind="sideways"', 1)
            zout.writestr(n, data)
    with pytest.raises(Exception, match="sideways"):
        read_ssd(str(bad), validate=True)


def test_inline_parameter_sets_valid_against_the_ssv_schema(exported):
    """The SSD schema lets anything through inside ssd:ParameterValues (processContents="lax");
    each inline ssv:ParameterSet is checked here against fmpy's SystemStructureParameterValues.xsd."""
    import copy

    import fmpy
    _, out = exported
    xsd = Path(fmpy.__file__).parent / "ssp" / "schema" / "SystemStructureParameterValues.xsd"
    schema = etree.XMLSchema(etree.parse(str(xsd)))
    sets = list(ssd_of(out).iterfind(".//ssv:ParameterSet", NS))
    assert len(sets) == 4                       # road, two motors, controller (body: none)
    for ps in sets:
        assert schema.validate(etree.ElementTree(copy.deepcopy(ps))), schema.error_log
    bad = copy.deepcopy(sets[0])
    bad.find(".//ssv:Real", NS).tag = f"{{{NS['ssv']}}}Reel"
    assert not schema.validate(etree.ElementTree(bad))


def test_connections_expanded_element_by_element(exported):
    _, out = exported
    doc = ssd_of(out)
    got = [(c.get("startElement"), c.get("startConnector"), c.get("endElement"),
            c.get("endConnector")) for c in doc.iterfind(".//ssd:Connection", NS)]
    want = [("road", "q_front", "body", "q_front"), ("road", "q_rear", "body", "q_rear"),
            ("road", "dq_front", "body", "dq_front"), ("road", "dq_rear", "body", "dq_rear"),
            ("motor_front", "F_v", "body", "F_motor_front"),
            ("motor_rear", "F_v", "body", "F_motor_rear")]
    want += [("body", f"x[{i}]", "ctrl", f"y[{i}]") for i in range(1, 9)]
    want += [("ctrl", "u[1]", "body", "F_act_front"), ("ctrl", "u[2]", "body", "F_act_rear")]
    assert got == want
    # every connection end is a declared connector of the right kind, typed Real
    kinds = {}
    for comp in doc.iterfind(".//ssd:Component", NS):
        for c in comp.iterfind("ssd:Connectors/ssd:Connector", NS):
            assert c.find("ssc:Real", NS) is not None
            kinds[(comp.get("name"), c.get("name"))] = c.get("kind")
    for si, sv, di, dv in want:
        assert kinds[(si, sv)] == "output" and kinds[(di, dv)] == "input"
    assert kinds[("body", "z_s_ddot")] == "output"     # recorded, unconnected output


def test_parameter_bindings_carry_case_values_and_gains(exported):
    _, out = exported
    doc = ssd_of(out)

    def params(inst):
        comp = doc.find(f".//ssd:Component[@name='{inst}']", NS)
        res = {}
        for p in comp.iterfind(".//ssd:ParameterValues/ssv:ParameterSet/ssv:Parameters/"
                               "ssv:Parameter", NS):
            (v,) = list(p)
            res[p.get("name")] = (etree.QName(v).localname, v.get("value"))
        return res
    ctrl = params("ctrl")
    assert {k: float(v) for k, (t, v) in ctrl.items()} == GAINS      # exact round trip
    assert all(t == "Real" for t, _ in ctrl.values())
    road = params("road")
    assert road["profile"] == ("Integer", "1")
    assert float(road["speed"][1]) == 40 / 3.6                      # km/h -> m/s, SI
    assert float(params("motor_rear")["e_r"][1]) == 0.1
    assert params("body") == {}
    de = doc.find("ssd:DefaultExperiment", NS)
    assert float(de.get("startTime")) == 0.0 and float(de.get("stopTime")) == 0.6
    fs = de.find(".//osp:FixedStepAlgorithm", NS)
    assert float(fs.get("baseStepSize")) == 1e-4


def test_passive_case_binds_no_gains(exported, tmp_path):
    scen, _ = exported
    out = tmp_path / "p.ssp"
    r = cli("export-ssp", scen, "--case", "passive", "-o", out)
    assert r.returncode == 0, r.stderr
    doc = ssd_of(out)
    assert doc.find(".//ssd:Component[@name='ctrl']/ssd:ParameterBindings", NS) is None


def test_bad_scenario_same_errors_as_validate_exit_2_nothing_written(exported, tmp_path):
    scen, _ = exported
    bad = tmp_path / "bad.yaml"
    bad.write_text(scen.read_text().replace("road.q_front -> body.q_front",
                                            "road.q_frnt -> body.q_front")
                   .replace("e_r: 0.1}", "e_r: 7.0}", 1))
    (tmp_path / "gains.json").write_text((scen.parent / "gains.json").read_text())
    v = cli("validate", bad)
    out = tmp_path / "bad.ssp"
    e = cli("export-ssp", bad, "--case", "active", "-o", out)
    assert v.returncode == 2 and e.returncode == 2
    assert e.stderr == v.stderr and "q_frnt" in e.stderr and "e_r" in e.stderr
    assert "Traceback" not in e.stderr
    assert not out.exists() and not list(tmp_path.glob(".*.tmp"))


def test_case_required_unknown_case_and_existing_file_kept(exported, tmp_path):
    scen, _ = exported
    out = tmp_path / "x.ssp"
    out.write_bytes(b"previous")
    r = cli("export-ssp", scen, "-o", out)
    assert r.returncode == 2 and "choose one with --case" in r.stderr and "passive, active" in r.stderr
    r = cli("export-ssp", scen, "--case", "activ", "-o", out)
    assert r.returncode == 2 and "did you mean 'active'" in r.stderr
    r = cli("export-ssp", scen, "--case", "active", "-o", tmp_path / "x.zip")
    assert r.returncode == 2 and "extension .ssp" in r.stderr
    assert out.read_bytes() == b"previous"
    assert "Traceback" not in r.stderr


def test_sweep_scenario_needs_a_sweep_value(tmp_path, fmu_path):
    scen = halfcar_scenario(tmp_path, fmu_path)
    text = scen.read_text() + ("sweep: {name: speed, unit: km/h, values: [30, 40],\n"
                               "        targets: [road.speed, motor_front.speed, motor_rear.speed]}\n")
    scen.write_text(text)
    out = tmp_path / "s.ssp"
    r = cli("export-ssp", scen, "--case", "passive", "-o", out)
    assert r.returncode == 2 and "--sweep-value" in r.stderr and "30, 40" in r.stderr
    r = cli("export-ssp", scen, "--case", "passive", "--sweep-value", 35, "-o", out)
    assert r.returncode == 2 and "35 is not a value" in r.stderr
    r = cli("export-ssp", scen, "--case", "passive", "--sweep-value", 30, "-o", out)
    assert r.returncode == 0, r.stderr
    doc = ssd_of(out)
    sp = doc.find(".//ssd:Component[@name='motor_rear']//ssv:Parameter[@name='speed']/ssv:Real", NS)
    assert float(sp.get("value")) == 30 / 3.6


def test_case_fmu_swap_and_same_file_name_different_bytes(tmp_path, fmu_path):
    """A case that swaps the controller FMU references the swapped file; two different files
    that share a name (here: Road.fmu re-zipped, other bytes) get distinct archive entries."""
    scen = halfcar_scenario(tmp_path, fmu_path)
    variant = tmp_path / "variant" / "Controller_test.fmu"
    variant.parent.mkdir()
    variant.write_bytes(Path(fmu_path("Controller")).read_bytes())
    other = tmp_path / "other" / "Road.fmu"
    other.parent.mkdir()
    with zipfile.ZipFile(fmu_path("Road")) as zin, zipfile.ZipFile(other, "w",
                                                                   zipfile.ZIP_STORED) as zout:
        for n in zin.namelist():
            zout.writestr(n, zin.read(n))
    text = scen.read_text().replace("  body:        {fmu:",
                                    f"  road2:       {{fmu: {other}}}\n  body:        {{fmu:")
    text = text.replace("    label: active\n",
                        f"    label: active\n    instances:\n      ctrl: {{fmu: {variant}}}\n")
    scen.write_text(text)
    out = tmp_path / "v.ssp"
    r = cli("export-ssp", scen, "--case", "active", "-o", out)
    assert r.returncode == 0, r.stderr
    doc = ssd_of(out)
    src = {c.get("name"): c.get("source") for c in doc.iterfind(".//ssd:Component", NS)}
    assert src["ctrl"] == "resources/Controller_test.fmu"
    assert src["road"] == "resources/Road.fmu" and src["road2"] == "resources/Road_2.fmu"
    with zipfile.ZipFile(out) as z:
        assert z.read("resources/Road_2.fmu") == other.read_bytes()
        assert z.read("resources/Road.fmu") == Path(fmu_path("Road")).read_bytes()
        assert len(z.namelist()) == len(set(z.namelist()))


def test_unwritable_output_exit_2_no_traceback(exported, tmp_path):
    scen, _ = exported
    f = tmp_path / "afile"
    f.write_text("x")
    r = cli("export-ssp", scen, "--case", "active", "-o", f / "sub" / "x.ssp")
    assert r.returncode == 2 and "is a file, not a folder" in r.stderr and str(f) in r.stderr
    assert "Traceback" not in r.stderr


def test_design_mismatch_refused_like_validate(tmp_path):
    """bump40 on a 1400 kg body runs 690 kg designs: `export-ssp` refuses it as `validate` does
    (exit 2, the same report), and writes nothing."""
    scen = tmp_path / "heavy.yaml"
    scen.write_text(f"extends: {ROOT / 'scenarios' / 'bump40.yaml'}\n"
                    "parameters:\n  body: {m_s: 1400}\n")
    v = cli("validate", scen)
    out = tmp_path / "heavy.ssp"
    e = cli("export-ssp", scen, "--case", "active", "-o", out)
    assert v.returncode == 2 and e.returncode == 2, e.stderr
    assert e.stderr == v.stderr
    assert "was designed for body.m_s = 690 kg" in e.stderr and "with 1400 kg" in e.stderr
    assert "Traceback" not in e.stderr
    assert not out.exists() and not list(tmp_path.glob(".*.tmp"))
