"""docs/design-your-own.md end to end: the SUV spec to certified gains to a GB/T 4970 sweep and a
random-road run against its passive car (shortened: 2 speeds, a 2 s random road).

Independent reference: the linear half car typed from seed 000's printed equations
(``paper_half_car`` of tests/test_synthesis_plant.py) at the SUV's values, with the gain read
from the written gains file, simulated here by an exact ZOH recursion; the co-simulation of the
FMUs must give the same peaks.
"""
from __future__ import annotations

import json
import zipfile
from pathlib import Path

import numpy as np
import pytest
import scipy.linalg as sla
from test_design_specs import SUV, SUV_SPEC
from test_synthesis_plant import paper_half_car

from orchestrator import cli as ocli
from synthesis import __main__ as scli

ROOT = Path(__file__).resolve().parents[1]
EX = ROOT / "examples" / "suv"
SPEEDS = (20.0, 40.0)


@pytest.fixture(scope="module")
def designed(tmp_path_factory):
    d = tmp_path_factory.mktemp("suv")
    rc = scli.main(["design", str(SUV_SPEC), "--gains-dir", str(d), "--fmu-dir", str(d)])
    assert rc == 0
    return d


def _bump_peaks(K, speed_kmh, T=1.0, dt=1e-4, h=0.06, length=0.4, t0=0.1):
    """Peaks of body acc., pitch acc. and |u| of the paper's linear half car on the GB/T bump."""
    p = paper_half_car(SUV, z1=0.12, z2=0.12)
    A = p["A"] + p["B2"] @ K
    n = 8
    M = np.zeros((n + 2, n + 2))
    M[:n, :n], M[:n, n:] = A * dt, p["B1"][:, :2] * dt
    E = sla.expm(M)
    v = speed_kmh / 3.6
    t = np.arange(int(round(T / dt)) + 1) * dt

    def q(s):
        return np.where((s > 0) & (s <= length / 2), 2 * h * s / length,
                        np.where((s > length / 2) & (s <= length), 2 * h * (length - s) / length, 0.0))
    wb = SUV["L_f"] + SUV["L_r"]
    dq = np.stack([np.diff(q((t - t0) * v)), np.diff(q((t - t0 - wb / v) * v))]) / dt
    x = np.zeros(n)
    pk = np.zeros(3)
    C = np.vstack([p["C1"] + p["D1"] @ K, K])
    for k in range(dq.shape[1]):
        x = E[:n, :n] @ x + E[:n, n:] @ dq[:, k]
        pk = np.maximum(pk, np.abs(np.r_[C[:2] @ x, np.abs(C[2:] @ x).max()]))
    return pk


def test_suv_design_is_certified_and_written(designed):
    g = json.loads((designed / "suv_hinf.json").read_text())
    assert g["certificate"]["passed"] and (designed / "Controller_suv_hinf.fmu").is_file()
    assert g["plant"]["parameters"] == pytest.approx(SUV, rel=1e-15)
    assert g["parameters"]["u_max"] == 3000.0
    assert g["certificate"]["checks"]["sim_bump_force"]["max_u"] <= 3000.0
    with zipfile.ZipFile(designed / "Controller_suv_hinf.fmu") as z:   # the FMU knows it too
        rec = json.loads(z.read("resources/design.json"))
    assert rec["design"] == "suv_hinf" and rec["plant"]["parameters"] == g["plant"]["parameters"]


def test_suv_gbt4970_sweep_matches_the_linear_model_and_beats_passive(designed, tmp_path):
    s = tmp_path / "sweep.yaml"
    s.write_text(f"extends: {EX / 'suv_gbt4970_sweep.yaml'}\n"
                 f"sweep: {{values: {list(SPEEDS)}}}\n"
                 f"cases:\n  active:\n    parameters:\n      ctrl: {{gains: {designed / 'suv_hinf.json'}}}\n")
    out = tmp_path / "res"
    assert ocli.main(["run", str(s), "--out", str(out), "-q", "--no-plots", "--jobs", "1"]) == 0
    m = json.loads((out / "metrics.json").read_text())
    assert m["cases"]["active"]["design"]["design"] == "suv_hinf"
    assert m["cases"]["active"]["design"]["differences"] == []
    K = np.array(json.loads((designed / "suv_hinf.json").read_text())["K"])
    for i, v in enumerate(SPEEDS):
        act = m["cases"]["active"]["points"][i]["metrics"]
        pas = m["cases"]["passive"]["points"][i]["metrics"]
        ref_a, ref_p = _bump_peaks(K, v), _bump_peaks(np.zeros((2, 8)), v)
        for j, var in enumerate(("body.z_s_ddot", "body.phi_ddot")):
            assert act[var]["peak_abs"] == pytest.approx(ref_a[j], rel=2e-2), (v, var)
            assert pas[var]["peak_abs"] == pytest.approx(ref_p[j], rel=2e-2), (v, var)
            assert act[var]["peak_abs"] < pas[var]["peak_abs"]
        u = max(act["ctrl.u[1]"]["peak_abs"], act["ctrl.u[2]"]["peak_abs"])
        assert u == pytest.approx(ref_a[2], rel=2e-2) and u <= 3000.0


def test_suv_random_road_lowers_rms_body_acceleration(designed, tmp_path):
    s = tmp_path / "random.yaml"
    s.write_text(f"extends: {EX / 'suv_random.yaml'}\nexperiment: {{stop: 2.0}}\n"
                 f"cases:\n  active:\n    parameters:\n      ctrl: {{gains: {designed / 'suv_hinf.json'}}}\n")
    out = tmp_path / "res"
    assert ocli.main(["run", str(s), "--out", str(out), "-q", "--no-plots", "--jobs", "1"]) == 0
    m = json.loads((out / "metrics.json").read_text())["cases"]
    for var in ("body.z_s_ddot", "body.phi_ddot"):
        assert m["active"]["metrics"][var]["rms"] < m["passive"]["metrics"][var]["rms"]
    assert max(m["active"]["metrics"]["ctrl.u[1]"]["peak_abs"],
               m["active"]["metrics"]["ctrl.u[2]"]["peak_abs"]) <= 3000.0


def test_a_typo_in_the_suv_scenario_is_caught_before_it_runs(designed, tmp_path, capsys):
    s = tmp_path / "typo.yaml"
    s.write_text(f"extends: {EX / 'suv_gbt4970_sweep.yaml'}\nparameters:\n  body: {{k_sr: 65000}}\n"
                 f"cases:\n  active:\n    parameters:\n      ctrl: {{gains: {designed / 'suv_hinf.json'}}}\n")
    assert ocli.main(["validate", str(s)]) == 2
    assert "body.k_sr = 56000 N/m, but 'ctrl' drives 'body' with 65000 N/m" in capsys.readouterr().err
