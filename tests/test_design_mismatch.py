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
    # display units of the blocks (models/units.yaml): seed 000 Table 1 k_sf = 18000 N/m,
    # k_sr = 22000 N/m, L_f = 1.3 m
    f = _scenario(tmp_path, f"extends: {SC / 'bump40.yaml'}\nparameters:\n  body: "
                  "{k_sf: {value: 18, unit: N/mm}, k_sr: {value: 22, unit: kN/m}, "
                  "L_f: {value: 130, unit: cm}}\n", "du.yaml")
    rc, err, out = _validate(capsys, f)
    assert rc == 0, err
    f = _scenario(tmp_path, f"extends: {SC / 'bump40.yaml'}\nparameters:\n  body: "
                  "{k_sf: {value: 25, unit: N/mm}, L_f: {value: 1200, unit: mm}}\n", "du2.yaml")
    rc, err, out = _validate(capsys, f)
    assert rc == 2 and "with 25000 N/m" in err and "with 1.2 m" in err, err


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


def _swap_scenario(tmp_path, fmu, m_s=1400, name="s.yaml"):
    body = f"parameters:\n  body: {{m_s: {m_s}}}\n" if m_s is not None else ""
    return _scenario(tmp_path, f"extends: {SC / 'bump40.yaml'}\n{body}"
                     "cases:\n  active:\n    parameters: {ctrl: {gains: null}}\n"
                     f"    instances: {{ctrl: {{fmu: {fmu}}}}}\n", name)


@pytest.mark.parametrize("built_by", ["synthesis", "designs-fmi2", "designs-fmi3"])
def test_swapped_controller_fmu_carries_its_design(tmp_path, capsys, built_by):
    """A controller FMU swapped in without a gains file: Controller_seed000_hinf.fmu built by
    the synthesis, or a variant of ``models.build Controller --designs DIR`` (how `make fmus`
    builds fmus/fmi3/Controller_*), FMI 2.0 or 3.0, records its design's plant."""
    if built_by == "synthesis":
        fmu = ROOT / "fmus" / "Controller_seed000_hinf.fmu"
    else:
        from models import build
        gdir = tmp_path / "g"
        gdir.mkdir()
        (gdir / "seed000_hinf.json").write_text(GAINS.read_text())
        out = tmp_path / built_by
        assert build.main(["Controller", "--designs", str(gdir), "--out", str(out),
                           "--fmi-version", built_by[-1]]) == 0
        fmu = out / "Controller_seed000_hinf.fmu"
        capsys.readouterr()
    rc, err, _ = _validate(capsys, _swap_scenario(tmp_path, fmu))
    # the swapped FMU in 'active', and bump40's 'hinf' case (gains/seed000_hinf.json)
    assert rc == 2 and err.startswith("2 problems found"), err
    assert "s.yaml: cases.active.instances.ctrl.fmu" in err
    assert "Controller_seed000_hinf.fmu) was designed for body.m_s = 690 kg" in err
    assert "with 1400 kg" in err
    # the same car as the design's: quiet
    rc, err, _ = _validate(capsys, _swap_scenario(tmp_path, fmu, None, "ok.yaml"))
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


# ----------------------------------------------------------------------------- measurements
# A design also assumes what the controller measures: seed 001's output feedback designs
# y = [x[1], x[2], x[4]] of the quarter car (their "plant.measurements"), the state feedback
# designs y[i] = x[i]. The expected wiring here is typed from the papers, not taken from the check.

QC_WIRING = ("connections:\n"
             "  - road.q_front -> body.z_r\n  - road.dq_front -> body.dz_r\n"
             "  - {y1} -> ctrl.y[1]\n  - {y2} -> ctrl.y[2]\n  - {y3} -> ctrl.y[3]\n"
             "  - ctrl.u[1] -> body.u\n")


def _qc(tmp_path, y1="body.x[1]", y2="body.x[2]", y3="body.x[4]", extra="", name="w.yaml"):
    base = (SC / "base" / "quartercar.yaml").read_text()
    assert "body.x[4] -> ctrl.y[3]" in base and "road.q_front -> body.z_r" in base
    return _scenario(tmp_path, f"extends: {SC / 'seed001_bump.yaml'}\n"
                     + QC_WIRING.format(y1=y1, y2=y2, y3=y3) + extra, name)


def test_output_feedback_wired_as_designed_is_quiet(tmp_path, capsys):
    rc, err, _ = _validate(capsys, _qc(tmp_path))
    assert rc == 0, err


def test_output_feedback_measuring_another_state_is_reported(tmp_path, capsys):
    # x[3] (tyre deflection) into y[3] where the SOF designs measure x[4] (dz_u)
    rc, err, _ = _validate(capsys, _qc(tmp_path, y3="body.x[3]"))
    assert rc == 2, err
    lines = [ln for ln in err.splitlines() if "measures 'body.x[4]' as y[3]" in ln]
    # the base's two designed cases: full_sof and ff_sof (gains/seed001_*_sof.json)
    cases = sorted(ln.split("case '")[1].split("'")[0] for ln in lines)
    assert cases == ["ff_sof", "full_sof"], err
    for ln in lines:
        assert "'ctrl.y[3]' is driven by 'body.x[3]'" in ln and "w.yaml: connections[4]" in ln
        assert "design_mismatch" in ln


def test_unconnected_measurement_is_reported(tmp_path, capsys):
    f = _scenario(tmp_path, f"extends: {SC / 'seed001_bump.yaml'}\nconnections:\n"
                  "  - road.q_front -> body.z_r\n  - road.dq_front -> body.dz_r\n"
                  "  - body.x[1] -> ctrl.y[1]\n  - body.x[2] -> ctrl.y[2]\n"
                  "  - ctrl.u[1] -> body.u\n")
    rc, err, _ = _validate(capsys, f)
    assert rc == 2, err
    assert err.count("measures 'body.x[4]' as y[3] (the design's measurements), but "
                     "'ctrl.y[3]' is not connected") == 2, err


def test_state_feedback_needs_the_state_in_order(tmp_path, capsys):
    # bump40's half-car designs are state feedback on x[1..8]: swap two of them
    f = _scenario(tmp_path, f"extends: {SC / 'bump40.yaml'}\nconnections:\n"
                  "  - road.q_front -> body.q_front\n  - road.q_rear -> body.q_rear\n"
                  "  - road.dq_front -> body.dq_front\n  - road.dq_rear -> body.dq_rear\n"
                  "  - motor_front.F_v -> body.F_motor_front\n"
                  "  - motor_rear.F_v -> body.F_motor_rear\n"
                  + "".join(f"  - body.x[{j}] -> ctrl.y[{i}]\n"
                            for i, j in zip(range(1, 9), (2, 1, 3, 4, 5, 6, 7, 8)))
                  + "  - ctrl.u[1] -> body.F_act_front\n  - ctrl.u[2] -> body.F_act_rear\n")
    rc, err, _ = _validate(capsys, f)
    assert rc == 2, err
    for y, want, got in (("y[1]", "x[1]", "x[2]"), ("y[2]", "x[2]", "x[1]")):
        assert err.count(f"measures 'body.{want}' as {y} (the design's measurements), but "
                         f"'ctrl.{y}' is driven by 'body.{got}'") == 2, err   # active, hinf
    assert "as y[3]" not in err


def test_declared_sensor_study_allows_only_the_listed_input(tmp_path, capsys):
    extra = "design_mismatch:\n  reason: sensor fault study\n  allow: [\"ctrl.y[3]\"]\n"
    rc, err, _ = _validate(capsys, _qc(tmp_path, y3="body.x[3]", extra=extra))
    assert rc == 0, err
    rc, err, _ = _validate(capsys, _qc(tmp_path, y2="body.x[3]", y3="body.x[3]", extra=extra,
                                       name="w2.yaml"))
    assert rc == 2 and "as y[2]" in err and "as y[3]" not in err, err


def test_metrics_record_the_allowed_wiring_difference(tmp_path):
    extra = ("experiment: {stop: 0.01}\n"
             "design_mismatch:\n  reason: sensor fault study\n  allow: [\"ctrl.y[3]\"]\n")
    m = _metrics(tmp_path, _qc(tmp_path, y3="body.x[3]", extra=extra))
    d = m["cases"]["full_sof"]["design"]
    assert d["design"] == "seed001_full_sof"
    (diff,) = d["differences"]
    assert diff["where"].endswith("w.yaml: connections[4]"), diff
    assert {k: v for k, v in diff.items() if k != "where"} == {
        "parameter": "ctrl.y[3]", "design": "body.x[4]", "run": "body.x[3]", "unit": None,
        "wiring": True}
    assert d["allowed"] == {"reason": "sensor fault study", "allow": ["ctrl.y[3]"]}
