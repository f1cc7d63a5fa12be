"""The orchestrator runs FMI 3.0 FMUs (fmpy's FMU3Slave), alone or mixed with FMI 2.0 ones.

Reference: the same scenario wired with the FMI 2.0 FMUs. The FMI 3.0 FMUs are built from the
same declarations and equations, so every number must be identical: ``metrics.json`` of
``python -m orchestrator run`` (all FMI 3.0, or mixed), in the compiled and the Python loop;
validation errors (the same message with the FMI 3.0 function's name); simulation errors
(same instance, time and log); and ``export-ssp`` packs the FMI 3.0 files the case names.
"""
from __future__ import annotations

import io
import json
import zipfile
from pathlib import Path

import numpy as np
import pytest
from lxml import etree

from conftest import BUILDABLE, FMU3_DIR, FMU_DIR, ROOT
from orch_helpers import halfcar_yaml, write
from orchestrator import cli, master
from orchestrator.errors import SimulationError
from orchestrator.plan import validate
from orchestrator.ssp import validate_ssd

INSTANCES = {"road": "Road", "motor_front": "HubMotor", "motor_rear": "HubMotor", "body": "HalfCar",
             "ctrl": "Controller"}


@pytest.fixture(scope="module")
def built(fmu_path, fmu3_path):
    for b in BUILDABLE:
        fmu_path(b)
        fmu3_path(b)


def bump40(tmp: Path, fmi3: set) -> Path:
    """scenarios/bump40.yaml with the instances in ``fmi3`` taken from fmus/fmi3/."""
    lines = [f"extends: {ROOT}/scenarios/bump40.yaml", "instances:"]
    for inst, block in INSTANCES.items():
        d = FMU3_DIR if inst in fmi3 else FMU_DIR
        lines.append(f"  {inst}: {{fmu: {d}/{block}.fmu}}")
    p = tmp / f"bump40_{'_'.join(sorted(fmi3)) or 'fmi2'}.yaml"
    p.write_text("\n".join(lines) + "\n")
    return p


def metrics(scenario: Path, out: Path, *extra) -> dict:
    assert cli.main(["run", str(scenario), "--out", str(out), "--no-plots", "-q", "-j", "1", *extra]) == 0
    m = json.loads((out / "metrics.json").read_text())
    m.pop("file")            # the scenario's path
    return m


@pytest.fixture(scope="module")
def reference(built, tmp_path_factory):
    """metrics.json and CSVs of scenarios/bump40.yaml's wiring with the FMI 2.0 FMUs."""
    tmp = tmp_path_factory.mktemp("ref")
    return metrics(bump40(tmp, set()), tmp / "ref"), tmp / "ref"


@pytest.mark.parametrize("fmi3, loop", [
    (set(INSTANCES), ()),                                   # all FMI 3.0, compiled loop
    ({"road", "body"}, ()),                                 # mixed, compiled loop
    ({"motor_front", "ctrl"}, ("--python-loop",)),          # mixed, Python loop
])
def test_metrics_json_equal_to_the_fmi2_run(reference, tmp_path, fmi3, loop):
    ref, ref_dir = reference
    got = metrics(bump40(tmp_path, fmi3), tmp_path / "got", *loop)
    assert got == ref
    assert ref["cases"]["active"]["metrics"]["body.z_s_ddot"]["peak_abs"] > 0
    # the CSV time series too, value for value
    for case in ("passive", "active"):
        assert (tmp_path / "got" / f"{case}.csv").read_text() == (ref_dir / f"{case}.csv").read_text()


def test_plans_know_the_fmi_version_and_loops_agree(built, tmp_path):
    _, plans = validate(bump40(tmp_path, {"road", "ctrl"}))
    versions = {i.name: i.fmi_version for i in plans[0].instances}
    assert versions == {"road": 3, "motor_front": 2, "motor_rear": 2, "body": 2, "ctrl": 3}
    pr = master._program(plans[0])
    assert {fn for fn in pr.fn} == {"fmi2GetReal", "fmi2SetReal", "fmi2DoStep", "fmi3GetFloat64",
                                    "fmi3SetFloat64", "fmi3DoStep"}
    for p in plans:
        a, b = master.run(p, loop="c"), master.run(p, loop="python")
        assert np.array_equal(a.values, b.values)


def test_validation_asks_the_fmi3_fmu(built, tmp_path, capsys):
    """An exclusive bound only the FMU knows (u_max > 0): the FMI 3.0 FMU's own message."""
    fmus = {b: FMU3_DIR / f"{b}.fmu" for b in BUILDABLE}
    y = write(tmp_path, "bad.yaml", halfcar_yaml(fmus, extra="""\
        cases:
          c: {parameters: {ctrl: {u_max: 0.0}}}
        """))
    assert cli.main(["validate", str(y)]) == 2
    err = capsys.readouterr()
    text = err.out + err.err
    assert "'ctrl.u_max' = 0.0 (case c) rejected by Controller: [ctrl] fmi3SetFloat64: u_max = 0 " \
           "rejected: must be > 0.0 (min, exclusive)" in text


def test_simulation_error_names_the_fmi3_call(built, tmp_path):
    fmus = {b: FMU3_DIR / f"{b}.fmu" for b in BUILDABLE}
    K = np.zeros((2, 8))
    K[0, 0] = K[1, 1] = K[0, 4] = K[1, 5] = 1e12          # destabilizing: the state overflows
    gains = {f"K[{i + 1},{j + 1}]": float(K[i, j]) for i in range(2) for j in range(8)}
    y = write(tmp_path, "unstable.yaml", halfcar_yaml(
        fmus, experiment="{start: 0.0, stop: 1.0, step: 1.0e-3}",
        extra=f"cases:\n  c: {{parameters: {{ctrl: {json.dumps(gains)}}}}}\n"))
    _, (plan,) = validate(y)
    errs = []
    for loop in ("c", "python"):
        with pytest.raises(SimulationError) as e:
            master.run(plan, loop=loop)
        errs.append(e.value)
    c, py = errs
    assert (c.instance, c.function, c.time, c.status, c.log) == (py.instance, py.function, py.time,
                                                                  py.status, py.log)
    assert c.function.startswith("fmi3") and c.status == 3 and c.log
    assert np.isfinite(master.run(validate(write(tmp_path, "ok.yaml", halfcar_yaml(fmus)))[1][0]).values).all()


def test_export_ssp_packs_the_fmi3_fmus(built, tmp_path):
    scen = bump40(tmp_path, {"road", "body", "ctrl"})
    out = tmp_path / "bump40.ssp"
    assert cli.main(["export-ssp", str(scen), "--case", "active", "-o", str(out)]) == 0
    with zipfile.ZipFile(out) as z:
        ssd = z.read("SystemStructure.ssd")
        packed = {n: z.read(n) for n in z.namelist() if n.startswith("resources/")}
    assert set(packed) == {"resources/Road.fmu", "resources/HubMotor.fmu", "resources/HalfCar.fmu",
                           "resources/Controller.fmu"}
    for name, data in packed.items():
        src = (FMU3_DIR if name != "resources/HubMotor.fmu" else FMU_DIR) / Path(name).name
        assert data == src.read_bytes(), name
    with zipfile.ZipFile(io.BytesIO(packed["resources/HalfCar.fmu"])) as f:
        assert b'fmiVersion="3.0"' in f.read("modelDescription.xml")
    assert validate_ssd(ssd) == []
    # the connectors and parameter bindings name the same scalar variables as with FMI 2.0
    conns = {(c.get("startElement"), c.get("startConnector"), c.get("endElement"), c.get("endConnector"))
             for c in etree.fromstring(ssd).iter("{*}Connection")}
    assert ("body", "x[3]", "ctrl", "y[3]") in conns and ("ctrl", "u[1]", "body", "F_act_front") in conns
