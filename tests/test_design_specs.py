"""Design specs (synthesis/spec.py, python -m synthesis design): plants, bad specs, hostile files.

Independent references: the half-car and quarter-car matrices typed from the papers' printed
equations (``tests/test_synthesis_plant.py``: ``paper_half_car``, ``paper_quarter_car``),
evaluated here at other parameter values; unit factors written out (3.6 km/h per m/s, pi/180).
That the six project specs give the same gains as the Python calls with the paper's values is
tested beside those designs (``test_spec_file_gives_the_same_design`` in
``tests/test_synthesis_seed000.py`` and ``tests/test_synthesis_seed001.py``); the SUV example
end to end in ``tests/test_design_your_own.py``.
"""
from __future__ import annotations

import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from test_synthesis_plant import _close, paper_half_car, paper_quarter_car

from models.units import convert, load_units
from models.yamlsafe import YamlError, read_yaml
from synthesis import __main__ as cli
from synthesis.plant import half_car, quarter_car
from synthesis.spec import SPEC_DIR, SpecError, build_plant, load_spec, registry

ROOT = Path(__file__).resolve().parents[1]
SUV_SPEC = ROOT / "examples" / "suv" / "suv_hinf.yaml"
# the SUV of examples/suv/suv_hinf.yaml, typed again here (SI)
SUV = dict(m_s=1450.0, I_s=2300.0, m_uf=85.0, m_ur=85.0, c_sf=3200.0, c_sr=3100.0,
           k_sf=52000.0, k_sr=56000.0, k_tf=280000.0, k_tr=280000.0, L_f=1.35, L_r=1.55, g=9.81)


def _write(tmp_path, text, name="spec.yaml"):
    p = tmp_path / name
    p.write_text(text)
    return p


HALF = """name: t_half
plant:
  model: HalfCar
  parameters: {m_s: 900}
method: {name: sf_hinf_peak}
constraints: {actuator_force: 1500, travel_front: 0.1, travel_rear: 0.1}
"""


# ----------------------------------------------------------------------------- plants

def test_spec_plant_is_the_papers_half_car_at_the_specs_values():
    spec = load_spec(SUV_SPEC)
    p = build_plant(spec)
    ref = paper_half_car(SUV, z1=0.12, z2=0.12)
    for k in ("A", "B1", "B2", "C1", "D1", "C2", "D2", "C3", "D3"):
        _close(getattr(p, k), ref[k], k)
    assert p.limits["F_max"] == 3000.0
    # and it is not the default car: every changed parameter moved A
    assert np.abs(p.A - half_car().A).max() > 1.0


def test_spec_plant_is_the_papers_quarter_car_with_limits_and_measurements(tmp_path):
    f = _write(tmp_path, """name: t_q
plant:
  model: QuarterCar
  parameters: {m_s: 400, k_s: {value: 25000, unit: N/m}, z_max: 0.1}
  measurements: ["x[1]", "x[2]"]
method: {name: full_sof}
constraints: {actuator_force: {value: 2000, unit: N}, tyre_load: 0.8}
""")
    p = build_plant(load_spec(f))
    pars = dict(m_s=400.0, m_u=40.0, k_s=25000.0, k_u=200000.0, c_s=1000.0, z_max=0.1, g=9.81)
    ref = paper_quarter_car(pars, u_max=2000.0)
    ref["C2"][1] /= 0.8                     # tyre-load limit 0.8 of the static load
    ref["C"] = ref["C"][:2]                 # y = [z_s - z_u, dz_s]
    for k in ("A", "B", "B1", "C", "C1", "D1", "C2", "D2"):
        _close(getattr(p, k), ref[k], k)
    assert np.abs(p.A - quarter_car().A).max() > 1.0


def test_unit_conversion_follows_units_yaml():
    u = load_units()
    assert convert(90.0, "km/h", "m/s", u) == pytest.approx(25.0, rel=1e-15)
    assert convert(180.0, "deg", "rad", u) == pytest.approx(math.pi, rel=1e-15)
    assert convert(1.0, "kg", "m", u) is None
    assert convert(2.5, None, "m", u) == 2.5


def test_spec_speeds_in_kmh_and_ms_agree(tmp_path):
    a = load_spec(_write(tmp_path, HALF + "certificate: {speeds: {start: 10, stop: 20, step: 5, unit: km/h}}\n",
                         "a.yaml"))
    b = load_spec(_write(tmp_path, HALF + "certificate: {speeds: [{value: 10, unit: km/h}, "
                         f"{15 / 3.6!r}, {{value: 20, unit: km/h}}]}}\n", "b.yaml"))
    assert a.certificate["speeds_kmh"] == [10.0, 15.0, 20.0]
    assert b.certificate["speeds_kmh"] == pytest.approx([10.0, 15.0, 20.0], rel=1e-15)
    # the rear wheel's delay uses the plant's own wheelbase
    assert a.certificate["bump"]["wheelbase"] == pytest.approx(1.3 + 1.5)


def test_project_specs_are_the_registry():
    names = sorted(registry())
    assert names == sorted(p.stem for p in SPEC_DIR.glob("*.yaml"))
    assert {"seed000_hinf", "seed001_full_sf", "seed001_full_sof", "seed001_cor1_sf",
            "seed001_ff_sof", "seed001_ff_sf"} <= set(names)


# ----------------------------------------------------------------------------- bad specs
# (file, key, value in the message; exit 2; nothing written)

BAD = [
    ("unknown top-level key", HALF + "solvr: SCS\n", "solvr", "did you mean 'solver'"),
    ("unknown method key", HALF.replace("{name: sf_hinf_peak}", "{name: sf_hinf_peak, kapa: 3}"),
     "method.kapa", "did you mean 'kappa'"),
    ("unknown method", HALF.replace("sf_hinf_peak", "sf_hinf_peek"), "method.name",
     "did you mean 'sf_hinf_peak'"),
    ("method for the other plant", HALF.replace("sf_hinf_peak", "ff_sof"), "method.name",
     "designs for a QuarterCar"),
    ("unknown parameter", HALF.replace("{m_s: 900}", "{m_sx: 900}"), "plant.parameters.m_sx",
     "did you mean 'm_s'"),
    ("nonlinear-only parameter", HALF.replace("{m_s: 900}", "{tyre_contact: 1}"),
     "plant.parameters.tyre_contact", "not the linear design model"),
    ("wrong unit", HALF.replace("{m_s: 900}", "{m_s: {value: 900, unit: N}}"),
     "plant.parameters.m_s", "unit 'N' is not a unit of this value"),
    ("non-physical value", HALF.replace("{m_s: 900}", "{m_s: -900}"), "plant.parameters.m_s",
     "-900 kg: must be > 0"),
    ("no spring", HALF.replace("{m_s: 900}", "{k_sf: 0}"), "plant.parameters.k_sf",
     "0.0: must be > 0 for a design"),
    ("huge integer", HALF.replace("{m_s: 900}", "{m_s: " + "9" * 400 + "}"),
     "plant.parameters.m_s", "expected a finite number"),
    ("infinite", HALF.replace("{m_s: 900}", "{m_s: .inf}"), "plant.parameters.m_s",
     "expected a finite number"),
    ("non-physical constraint", HALF.replace("actuator_force: 1500", "actuator_force: 0"),
     "constraints.actuator_force", "0 N: must be > 0"),
    ("missing constraint", HALF.replace(", travel_rear: 0.1", ""), "constraints.travel_rear",
     "missing"),
    ("bad band", HALF.replace("HalfCar", "QuarterCar").replace("{m_s: 900}", "{}")
     .replace("{name: sf_hinf_peak}", "{name: ff_sof, band: [8, 4]}")
     .replace("{actuator_force: 1500, travel_front: 0.1, travel_rear: 0.1}", "{actuator_force: 1500}"),
     "method.band", "0 <= f1 < f2"),
    ("quarter-car travel", HALF.replace("HalfCar", "QuarterCar").replace("{m_s: 900}", "{}")
     .replace("sf_hinf_peak", "full_sf")
     .replace("travel_front: 0.1, travel_rear: 0.1", "travel: 0.1"),
     "constraints.travel", "z_max"),
    ("certificate road parameter", HALF + "certificate: {road: {speed: 10}}\n",
     "certificate.road.speed", "not used by the certificate"),
    ("bad name", HALF.replace("name: t_half", "name: ../evil"), "name", "identifier"),
    ("unknown solver", HALF + "solver: MOSEK\n", "solver", "CLARABEL, SCS"),
]


@pytest.mark.parametrize("what,text,key,words", BAD, ids=[b[0] for b in BAD])
def test_bad_spec_is_exit_2_naming_file_key_and_value(tmp_path, capsys, what, text, key, words):
    f = _write(tmp_path, text)
    out = tmp_path / "out"
    rc = cli.main(["design", str(f), "--gains-dir", str(out), "--fmu-dir", str(out)])
    err = capsys.readouterr().err
    assert rc == 2, err
    line = next((ln for ln in err.splitlines() if f": {key}: " in ln), None)
    assert line is not None, err
    assert "spec.yaml" in line and words in line, line
    assert not out.exists()


def test_every_problem_of_a_spec_is_reported_at_once(tmp_path):
    f = _write(tmp_path, HALF.replace("{m_s: 900}", "{m_s: -1, k_sff: 3}") + "solvr: SCS\n")
    with pytest.raises(SpecError) as e:
        load_spec(f)
    keys = [k for k, _ in e.value.problems]
    assert {"plant.parameters.m_s", "plant.parameters.k_sff", "solvr"} <= set(keys)


HOSTILE = [
    ("not UTF-8", b"name: \xff\xfe\n", "not UTF-8"),
    ("alias bomb", b"a: &a [x, x, x, x, x, x, x, x]\nb: &b [*a, *a, *a, *a, *a, *a, *a, *a]\n"
     b"c: [*b, *b, *b, *b, *b, *b, *b, *b]\n", "aliases are not accepted"),
    ("huge", b"#" * (2 << 20), "larger than"),
    ("deep", b"[" * 5000 + b"]" * 5000, "nesting deeper"),
    ("duplicate key", b"name: a\nname: b\n", "written twice"),
    ("YAML syntax", b"name: [a\n", "YAML syntax error at line"),
    ("not a mapping", b"- a\n- b\n", "top level must be a mapping"),
]


@pytest.mark.parametrize("what,data,words", HOSTILE, ids=[h[0] for h in HOSTILE])
def test_hostile_spec_file_is_a_clear_error(tmp_path, capsys, what, data, words):
    f = tmp_path / "spec.yaml"
    f.write_bytes(data)
    rc = cli.main(["design", str(f), "--gains-dir", str(tmp_path / "out")])
    err = capsys.readouterr().err
    assert rc == 2 and "spec.yaml" in err and words in err, err
    assert not (tmp_path / "out").exists()


def test_safe_reader_keeps_yaml12_floats_and_refuses_aliases(tmp_path):
    f = tmp_path / "a.yaml"
    f.write_text("a: 1e-4\nb: [1.0e9, .5]\n")
    assert read_yaml(f) == {"a": 1e-4, "b": [1e9, 0.5]}
    f.write_text("a: &x 1\nb: *x\n")
    with pytest.raises(YamlError, match="alias"):
        read_yaml(f)
    assert read_yaml(f, aliases=True) == {"a": 1, "b": 1}


def test_spec_hash_is_of_the_bytes_that_were_parsed(tmp_path):
    import hashlib
    from synthesis.spec import load_spec
    src = (ROOT / "synthesis" / "designs" / "seed001_ff_sof.yaml").read_bytes() + b"# \xc3\xa9\n"
    f = tmp_path / "seed001_ff_sof.yaml"
    f.write_bytes(src)
    doc, raw = read_yaml(f, with_bytes=True)
    assert raw == src and doc["name"] == "seed001_ff_sof"
    assert load_spec(f).sha256 == hashlib.sha256(src).hexdigest()


def test_missing_spec_file_without_traceback(tmp_path):
    r = subprocess.run([sys.executable, "-m", "synthesis", "design", str(tmp_path / "no.yaml")],
                       cwd=ROOT, capture_output=True, text=True)
    assert r.returncode == 2 and "no.yaml" in r.stderr and "cannot read" in r.stderr
    assert "Traceback" not in r.stderr


# ----------------------------------------------------------------------------- design failures
# (exit 1, nothing written; issue 16 item 2 for the certificate)

def test_infeasible_spec_is_exit_1_with_the_phase1_proof(tmp_path, capsys):
    # (24) must hold for a disturbance energy 100x the delivered design's: the tyre rows make
    # the LMIs infeasible (the passive car already exceeds the tyre limit on the bump)
    f = _write(tmp_path, HALF.replace("{name: sf_hinf_peak}", "{name: sf_hinf_peak, w_max: 0.1}"))
    out = tmp_path / "out"
    rc = cli.main(["design", str(f), "--gains-dir", str(out), "--fmu-dir", str(out)])
    err = capsys.readouterr().err
    assert rc == 1, err
    assert "spec.yaml" in err and "infeasible" in err and "phase-1" in err and "t = -" in err
    assert "hint: (24)-(25) ask" in err and "w_max = 0.1 " in err and "smaller energies" in err
    assert not out.exists()
    # the hint holds: the same spec with the delivered energy 1e-3 is feasible (and certified)
    f = _write(tmp_path, HALF.replace("{name: sf_hinf_peak}", "{name: sf_hinf_peak, w_max: 0.001}"))
    assert cli.main(["design", str(f), "--gains-dir", str(out), "--fmu-dir", str(out)]) == 0


def test_infeasible_quarter_car_spec_has_the_phase1_proof_and_a_hint(tmp_path, capsys):
    # a 400 kg quarter car measuring travel and wheel velocity with a 300 N actuator: no SOF
    # gain meets (29)-(30) (seed 001 Theorem 3); the solver only said "failed" before
    qc = ("name: t_qc\nplant:\n  model: QuarterCar\n  parameters: {m_s: 400, m_u: 45, "
          "k_s: 22000}\n  measurements: [\"x[1]\", \"x[4]\"]\nmethod: {name: full_sof%s}\n"
          "constraints: {actuator_force: 300, tyre_load: 1.0}\n")
    out = tmp_path / "out"
    f = _write(tmp_path, qc % "")
    rc = cli.main(["design", str(f), "--gains-dir", str(out), "--fmu-dir", str(out)])
    err = capsys.readouterr().err
    assert rc == 1 and "spec.yaml" in err and "nothing written" in err, err
    assert "infeasible: the phase-1 problem" in err and "(29)-(30)" in err and "t = -" in err
    assert "verbose=True" not in err                    # cvxpy's advice is not for this user
    assert "hint: (30) bounds" in err and "r = 0.16" in err, err
    assert not out.exists()
    # the hint holds: a smaller r relaxes (30) -- feasible (the bump check may still fail)
    f = _write(tmp_path, qc % ", r: 0.01")
    rc = cli.main(["design", str(f), "--gains-dir", str(out), "--fmu-dir", str(out)])
    err = capsys.readouterr().err
    assert rc in (0, 1) and "phase-1" not in err and "solver CLARABEL" not in err, err


def test_failed_corollary1_spec_is_diagnosed(tmp_path, capsys):
    # Corollary 1 on the same car with a 100 N actuator: the phase-1 problem is solved only
    # inaccurately by Clarabel here, so its t is reported as a suggestion, not as a proof
    f = _write(tmp_path, "name: t_c1\nplant:\n  model: QuarterCar\n  parameters: {m_s: 400, "
               "m_u: 45, k_s: 22000}\nmethod: {name: cor1_sf}\nconstraints: {actuator_force: "
               "100, tyre_load: 1.0}\n")
    out = tmp_path / "out"
    rc = cli.main(["design", str(f), "--gains-dir", str(out), "--fmu-dir", str(out)])
    err = capsys.readouterr().err
    assert rc == 1 and "Corollary 1 (19)-(21)" in err and "nothing written" in err, err
    assert ("infeasible: the phase-1 problem" in err or
            "solved only inaccurately, gives t = -" in err), err
    assert "hint: (21) bounds" in err and "r = 0.3" in err, err
    assert not out.exists()


def test_failed_certificate_is_exit_1_naming_the_check_and_writes_nothing(tmp_path, capsys):
    # the SUV with the seed 000 force bound w_u = 0.042: its gain needs 3152 N on the GB/T
    # bump (docs/design-your-own.md), above the 3000 N actuator
    text = SUV_SPEC.read_text().replace("w_u: 0.05 ", "w_u: 0.042")
    assert "w_u: 0.042" in text
    f = _write(tmp_path, text)
    out = tmp_path / "out"
    rc = cli.main(["design", str(f), "--gains-dir", str(out), "--fmu-dir", str(out)])
    err = capsys.readouterr().err
    assert rc == 1, err
    assert "spec.yaml" in err and "sim_bump_force" in err and "nothing written" in err
    max_u = float(err.split("max_u = ")[1].split()[0])
    assert max_u > 3000.0
    assert "hint: the LMI (25) bounds the force" in err and "w_u = 0.042" in err, err
    assert not out.exists()


@pytest.mark.parametrize("meas", [["x[1]", "x[2]"], ["x[4]", "x[2]", "x[1]"]])
def test_output_feedback_on_other_measurements_is_designed(tmp_path, capsys, meas):
    """A user's SOF on other measurements than seed 001's y = [x[1], x[2], x[4]]: designed and
    certified; no comparison with the paper's published gain (another gain: it had crashed
    comparing a 1x2 gain with the paper's 1x3)."""
    import json
    text = ("name: t_sof\nplant:\n  model: QuarterCar\n  parameters: {m_s: 400}\n"
            "  measurements: [" + ", ".join(f'"{m}"' for m in meas) + "]\n"
            "method: {name: full_sof}\nconstraints: {actuator_force: 2000, tyre_load: 1.0}\n")
    out = tmp_path / "out"
    rc = cli.main(["design", str(_write(tmp_path, text)), "--gains-dir", str(out),
                   "--fmu-dir", str(out)])
    err = capsys.readouterr().err
    assert rc == 0, err
    g = json.loads((out / "t_sof.json").read_text())
    assert np.asarray(g["K"]).shape == (1, len(meas))
    assert g["plant"]["measurements"] == meas and g["plant"]["parameters"]["m_s"] == 400.0
    assert g["extra"]["K_e_comparison"] is None
    assert sorted(k for k in g["parameters"] if k.startswith("K[")) == \
        [f"K[1,{j}]" for j in range(1, len(meas) + 1)]


def test_missing_method_is_reported_once(tmp_path, capsys):
    f = tmp_path / "nomethod.yaml"
    f.write_text("name: nomethod\nplant: {model: QuarterCar}\nconstraints: {actuator_force: 1500}\n")
    rc = cli.main(["design", str(f), "--gains-dir", str(tmp_path / "out")])
    err = capsys.readouterr().err
    lines = [ln for ln in err.splitlines() if ": method" in ln]
    assert rc == 2 and len(lines) == 1 and "missing (required)" in lines[0], err
    assert not (tmp_path / "out").exists()


def test_output_folders_given_on_the_command_line_are_taken_from_the_current_folder(tmp_path):
    # a user in their own project folder: `--gains-dir g` means ./g, not <repository>/g
    spec = tmp_path / "spec.yaml"
    spec.write_text((ROOT / "synthesis" / "designs" / "seed001_full_sf.yaml").read_text()
                    .replace("name: seed001_full_sf", "name: cwd_check"))
    r = subprocess.run([sys.executable, "-m", "synthesis", "design", "spec.yaml",
                        "--gains-dir", "g", "--fmu-dir", "f"], cwd=tmp_path,
                       capture_output=True, text=True,
                       env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "g" / "cwd_check.json").is_file()
    assert (tmp_path / "f" / "Controller_cwd_check.fmu").is_file()
    assert not (ROOT / "g").exists() and not (ROOT / "f").exists()
    assert "gains: g/cwd_check.json" in r.stdout   # shown from the current folder


def test_design_writes_fmi3_controllers_with_the_same_gains(tmp_path):
    import json
    import zipfile
    from fmpy import read_model_description
    spec = tmp_path / "spec.yaml"
    spec.write_text((ROOT / "synthesis" / "designs" / "seed001_full_sf.yaml").read_text()
                    .replace("name: seed001_full_sf", "name: v3_check"))
    out = tmp_path / "out"
    assert cli.main(["design", str(spec), "--gains-dir", str(out), "--fmu-dir", str(out),
                     "--fmi-version", "all"]) == 0
    f2, f3 = out / "Controller_v3_check.fmu", out / "fmi3" / "Controller_v3_check.fmu"
    md2, md3 = read_model_description(str(f2)), read_model_description(str(f3))
    assert (md2.fmiVersion, md3.fmiVersion) == ("2.0", "3.0")
    gains = json.loads((out / "v3_check.json").read_text())["parameters"]
    for md in (md2, md3):
        starts = {v.name: v.start for v in md.modelVariables if v.name in gains}
        assert set(starts) == set(gains)
        assert all(float(starts[k]) == float(v) for k, v in gains.items()), starts
    with zipfile.ZipFile(f2) as a, zipfile.ZipFile(f3) as b:
        assert a.read("resources/design.json") == b.read("resources/design.json")
    # FMI 3.0 alone goes into the FMU folder given
    only = tmp_path / "only3"
    assert cli.main(["design", str(spec), "--gains-dir", str(only), "--fmu-dir", str(only),
                     "--fmi-version", "3"]) == 0
    assert read_model_description(str(only / "Controller_v3_check.fmu")).fmiVersion == "3.0"


def test_project_design_unchanged_since_its_gains_is_not_computed_again(tmp_path, capsys):
    """`python -m synthesis NAME` (and `all`, so `make fmus`) skips a design whose gains file
    records the same inputs: the file and the FMU are left as they are; --force, another
    recorded hash or another solver compute it again."""
    import json
    from synthesis.__main__ import _inputs_sha256
    args = ["seed001_full_sf", "--gains-dir", str(tmp_path), "--fmu-dir", str(tmp_path)]
    assert cli.main(args) == 0
    first = capsys.readouterr().out
    assert "gamma = " in first and "unchanged since" not in first
    g = tmp_path / "seed001_full_sf.json"
    fmu = tmp_path / "Controller_seed001_full_sf.fmu"
    data, fmu_bytes, mtime = g.read_bytes(), fmu.read_bytes(), g.stat().st_mtime_ns
    spec = ROOT / "synthesis" / "designs" / "seed001_full_sf.yaml"
    assert json.loads(data)["inputs_sha256"] == _inputs_sha256(spec, "CLARABEL")
    assert cli.main(args) == 0
    assert "unchanged since its gains were computed" in capsys.readouterr().out
    assert g.read_bytes() == data and g.stat().st_mtime_ns == mtime
    assert fmu.read_bytes() == fmu_bytes
    # the FMU is rebuilt from the gains file when it is missing: the same bytes
    fmu.unlink()
    assert cli.main(args) == 0 and "unchanged since" in capsys.readouterr().out
    assert fmu.read_bytes() == fmu_bytes
    # --force; a gains file recording other inputs; another solver: computed again
    assert cli.main(args + ["--force"]) == 0 and "gamma = " in capsys.readouterr().out
    doc = json.loads(g.read_text())
    doc["inputs_sha256"] = "0" * 64
    g.write_text(json.dumps(doc))
    assert cli.main(args) == 0 and "gamma = " in capsys.readouterr().out
    assert _inputs_sha256(spec, "SCS") != _inputs_sha256(spec, "CLARABEL")
    # the hash covers the spec's bytes (a comment is enough: the spec is recorded as written)
    other = tmp_path / "spec.yaml"
    other.write_bytes(spec.read_bytes() + b"# changed\n")
    assert _inputs_sha256(other, "CLARABEL") != _inputs_sha256(spec, "CLARABEL")
