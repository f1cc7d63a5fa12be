"""The design-mismatch check (orchestrator/designcheck.py): gains know the car they were designed for.

Each scenario here extends a project scenario and changes what a user would change; the
expected values are the ones typed in the scenario (and seed 000 Table 1 for the design), so
the check is compared with numbers written in the test, not with its own output.
"""
from __future__ import annotations

import json
from pathlib import Path

import pytest

from orchestrator import cli

ROOT = Path(__file__).resolve().parents[1]
SC = ROOT / "scenarios"
GAINS = ROOT / "gains" / "seed000_hinf.json"


@pytest.fixture(scope="module", autouse=True)
def _gains_with_plant():
    if not GAINS.is_file() or "plant" not in json.loads(GAINS.read_text()):
        pytest.fail(f"{GAINS} missing or stale (no plant record): run `make gains`")


def _scenario(tmp_path, text, name="s.yaml"):
    p = tmp_path / name
    p.write_text(text)
    return p


def _validate(capsys, path):
    rc = cli.main(["validate", str(path)])
    cap = capsys.readouterr()
    return rc, cap.err, cap.out


@pytest.mark.parametrize("param,value,design", [
    ("m_s", "1400", "690 kg"),                          # changed mass (the trap)
    ("k_sf", "{value: 25000, unit: N/m}", "18000 N/m"),  # changed stiffness
    ("L_f", "1.2", "1.3 m"),                            # changed lever arm
])
def test_changed_body_parameter_is_reported_with_both_values_and_files(tmp_path, capsys, param,
                                                                        value, design):
    f = _scenario(tmp_path, f"extends: {SC / 'bump40.yaml'}\nparameters:\n  body: {{{param}: {value}}}\n")
    rc, err, _ = _validate(capsys, f)
    assert rc == 2, err
    # bump40 has two active cases: 'active' (seed000_refined) and 'hinf' (seed000_hinf)
    lines = [ln for ln in err.splitlines() if f"body.{param} = {design}" in ln]
    assert len(lines) == 2, err
    run = {"m_s": "1400 kg", "k_sf": "25000 N/m", "L_f": "1.2 m"}[param]
    for ln, (case, gains) in zip(lines, (("active", "gains/seed000_refined.json"),
                                         ("hinf", "gains/seed000_hinf.json"))):
        assert f"case '{case}'" in ln and gains in ln, ln
        assert f"with {run}" in ln
        assert "s.yaml: parameters.body." + param in ln
        assert "design_mismatch" in ln


def test_every_difference_is_one_problem(tmp_path, capsys):
    f = _scenario(tmp_path, f"extends: {SC / 'bump40.yaml'}\n"
                  "parameters:\n  body: {m_s: 1400, I_s: 2000, k_tr: 250000}\n")
    rc, err, _ = _validate(capsys, f)
    # three differences for each of bump40's two active cases
    assert rc == 2 and err.startswith("6 problems found")


def test_matching_body_and_unit_conversion_stay_quiet(tmp_path, capsys):
    # the same car written in other words: m_s = 690 kg as a value with unit, L_f in m
    f = _scenario(tmp_path, f"extends: {SC / 'bump40.yaml'}\n"
                  "parameters:\n  body: {m_s: {value: 690, unit: kg}, L_f: 1.3}\n")
    rc, err, out = _validate(capsys, f)
    assert rc == 0, err


def test_project_scenarios_are_valid_and_montecarlo_is_declared(capsys):
    for s in ("bump40.yaml", "gbt4970_sweep.yaml", "montecarlo_mass.yaml"):
        rc, err, _ = _validate(capsys, SC / s)
        assert rc == 0, err


def test_undeclared_sweep_over_the_body_is_reported(tmp_path, capsys):
    f = _scenario(tmp_path, f"extends: {SC / 'montecarlo_mass.yaml'}\ndesign_mismatch: null\n")
    rc, err, _ = _validate(capsys, f)
    assert rc == 2 and err.startswith("4 problems found"), err
    assert "body.m_s = 690 kg, but the sweep varies it (1000 values" in err


def test_declaration_allows_only_what_it_lists(tmp_path, capsys):
    f = _scenario(tmp_path, f"extends: {SC / 'bump40.yaml'}\n"
                  "design_mismatch: {reason: robustness to payload, allow: [body.m_s]}\n"
                  "parameters:\n  body: {m_s: 1400, k_sf: 20000}\n")
    rc, err, _ = _validate(capsys, f)
    # k_sf (not allowed) for each of bump40's two active cases; m_s (allowed) for neither
    assert rc == 2 and err.startswith("2 problems found") and "body.k_sf = 18000 N/m" in err
    assert "body.m_s" not in err


@pytest.mark.parametrize("text,words", [
    ("design_mismatch: {allow: [body.m_s]}\n", "design_mismatch.reason"),
    ("design_mismatch: {reason: x, alow: [body.m_s]}\n", "did you mean 'allow'"),
    ("design_mismatch: {reason: x, allow: body.m_s}\n", "design_mismatch.allow"),
])
def test_bad_declaration_is_a_problem(tmp_path, capsys, text, words):
    f = _scenario(tmp_path, f"extends: {SC / 'bump40.yaml'}\n" + text)
    rc, err, _ = _validate(capsys, f)
    assert rc == 2 and words in err, err


def test_design_for_another_plant_is_reported(tmp_path, capsys):
    f = _scenario(tmp_path, f"extends: {SC / 'bump40.yaml'}\ncases:\n  active:\n    parameters:\n"
                  f"      ctrl: {{gains: {ROOT / 'gains' / 'seed001_full_sof.json'}}}\n")
    rc, err, _ = _validate(capsys, f)
    assert rc == 2 and "designed for a QuarterCar, but 'ctrl' is wired to" in err
    assert "'body' (HalfCar)" in err


def test_gains_file_without_plant_record_is_reported(tmp_path, capsys):
    d = json.loads(GAINS.read_text())
    del d["plant"]
    g = tmp_path / "old.json"
    g.write_text(json.dumps(d))
    f = _scenario(tmp_path, f"extends: {SC / 'bump40.yaml'}\ncases:\n  active:\n    parameters:\n"
                  f"      ctrl: {{gains: {g}}}\n")
    rc, err, _ = _validate(capsys, f)
    assert rc == 2 and "does not record the plant it was designed for" in err


def test_swapped_controller_fmu_carries_its_design(tmp_path, capsys):
    """Controller_seed000_hinf.fmu (built by the synthesis) swapped in without a gains file."""
    fmu = ROOT / "fmus" / "Controller_seed000_hinf.fmu"
    f = _scenario(tmp_path, f"extends: {SC / 'bump40.yaml'}\nparameters:\n  body: {{m_s: 1400}}\n"
                  "cases:\n  active:\n    parameters: {ctrl: {gains: null}}\n"
                  f"    instances: {{ctrl: {{fmu: {fmu}}}}}\n")
    rc, err, _ = _validate(capsys, f)
    # the swapped FMU in 'active', and bump40's 'hinf' case (gains/seed000_hinf.json)
    assert rc == 2 and err.startswith("2 problems found"), err
    assert "s.yaml: cases.active.instances.ctrl.fmu" in err
    assert "(fmus/Controller_seed000_hinf.fmu) was designed for body.m_s = 690 kg" in err
    assert "with 1400 kg" in err


@pytest.mark.parametrize("fmi_version", [2, 3])
def test_controller_built_with_designs_carries_its_design(tmp_path, capsys, fmi_version):
    """``models.build Controller --designs DIR`` (how `make fmus` builds fmus/fmi3/Controller_*)
    records the gains file's plant in the FMU, so a swapped-in FMI 2.0 or 3.0 variant is
    checked against the body like the synthesis's own FMU."""
    from models import build
    gdir = tmp_path / "g"
    gdir.mkdir()
    (gdir / "seed000_hinf.json").write_text(GAINS.read_text())
    out = tmp_path / f"fmi{fmi_version}"
    assert build.main(["Controller", "--designs", str(gdir), "--out", str(out),
                       "--fmi-version", str(fmi_version)]) == 0
    fmu = out / "Controller_seed000_hinf.fmu"
    capsys.readouterr()
    f = _scenario(tmp_path, f"extends: {SC / 'bump40.yaml'}\nparameters:\n  body: {{m_s: 1400}}\n"
                  "cases:\n  active:\n    parameters: {ctrl: {gains: null}}\n"
                  f"    instances: {{ctrl: {{fmu: {fmu}}}}}\n")
    rc, err, _ = _validate(capsys, f)
    assert rc == 2 and err.startswith("2 problems found"), err
    assert "s.yaml: cases.active.instances.ctrl.fmu" in err
    assert "was designed for body.m_s = 690 kg" in err and "with 1400 kg" in err
    # the same car as the design's: quiet
    f = _scenario(tmp_path, f"extends: {SC / 'bump40.yaml'}\n"
                  "cases:\n  active:\n    parameters: {ctrl: {gains: null}}\n"
                  f"    instances: {{ctrl: {{fmu: {fmu}}}}}\n", name="ok.yaml")
    rc, err, _ = _validate(capsys, f)
    assert rc == 0, err


def _metrics(tmp_path, scen):
    out = tmp_path / "res"
    rc = cli.main(["run", str(scen), "--out", str(out), "-q", "--no-plots", "--jobs", "1"])
    assert rc == 0
    return json.loads((out / "metrics.json").read_text())


def test_metrics_record_the_design_and_the_allowed_mismatch(tmp_path):
    f = _scenario(tmp_path, f"extends: {SC / 'bump40.yaml'}\nexperiment: {{stop: 0.01}}\n"
                  "design_mismatch: {reason: payload study}\nparameters:\n  body: {m_s: 1400}\n")
    m = _metrics(tmp_path, f)
    assert m["cases"]["passive"]["design"] is None
    for case, design in (("active", "seed000_refined"), ("hinf", "seed000_hinf")):
        d = m["cases"][case]["design"]
        assert d["design"] == design and d["plant"] == "HalfCar" and d["body"] == "body"
        assert d["spec"] == f"synthesis/designs/{design}.yaml"
        assert [(x["parameter"], x["design"], x["run"]) for x in d["differences"]] == [
            ("body.m_s", 690.0, 1400.0)]
        assert d["allowed"] == {"reason": "payload study", "allow": None}


def test_sweep_metrics_record_the_declared_study(tmp_path):
    f = _scenario(tmp_path, f"extends: {SC / 'montecarlo_mass.yaml'}\nexperiment: {{stop: 0.01}}\n"
                  "sweep: {samples: 2}\n")
    m = _metrics(tmp_path, f)
    d = m["cases"]["active"]["design"]
    assert sorted(x["parameter"] for x in d["differences"]) == [
        "body.I_s", "body.k_sf", "body.k_sr", "body.m_s"]
    assert all("swept" in x for x in d["differences"])
    assert d["allowed"]["allow"] == ["body.m_s", "body.I_s", "body.k_sf", "body.k_sr"]
    assert "Monte-Carlo" in d["allowed"]["reason"]
