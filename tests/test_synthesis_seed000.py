"""Seed 000 synthesis: LMIs (23)-(25), solver cross-check, designs, sweep simulation, outputs.

Independent references: SCS against Clarabel; the published (bilinear) form of (23)-(25)
solved at fixed gamma, written here separately from ``synthesis.seed000``; scipy
``solve_ivp`` with the analytic bump velocity against the ZOH sweep; the bump's analytic energy
and shape; the Controller FMU's own response (fmpy) to the written start values.
"""
from __future__ import annotations

import json
import subprocess
import sys

import cvxpy as cp
import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave
from scipy.integrate import solve_ivp

from synthesis import __main__ as cli
from synthesis import seed000
from synthesis.certificate import CertificateError, hinf_norm
from synthesis.gains import GainsError, build_controller_fmu, controller_parameters, write_gains
from synthesis.plant import half_car

ROOT = __import__("pathlib").Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def plant():
    return half_car()


@pytest.fixture(scope="module")
def mg(plant):
    return seed000.min_gamma("CLARABEL", w_max=1e-3, plant=plant)


@pytest.fixture(scope="module")
def design():
    return seed000.design_hinf()


# ----------------------------------------------------------------------------- LMI problem

def test_clarabel_and_scs_agree_on_min_gamma(plant, mg):
    scs = seed000.min_gamma("SCS", w_max=1e-3, plant=plant, eps=seed000.EPS)
    # stated tolerance: 1e-4 relative (SCS is a first-order method; observed ~1e-9)
    assert scs["gamma"] == pytest.approx(mg["gamma"], rel=1e-4)
    assert scs["solver"]["name"] == "SCS" and mg["solver"]["name"] == "CLARABEL"


def _published_margin(plant, gamma, w_max):
    """Largest t with (23)-(25) as printed <= -t I and Q >= t I, at fixed gamma (linear in Q, N).

    Written independently of seed000._build, in scaled coordinates (x = S x~, u = F u~: a
    congruence) with rho = gamma^2 w_max and z3max^2 = 1 for the scaled force. Feasible at
    gamma iff the optimal t is positive.
    """
    Sv = np.array([1.5, 1.5, 0.3, 0.3, 5.0, 5.0, 15.0, 15.0]) / gamma   # Q ~ Qb / gamma^2
    F = plant.limits["F_max"]
    A = plant.A * Sv[None, :] / Sv[:, None]
    B1 = plant.B1 / Sv[:, None]
    B2 = plant.B2 * F / Sv[:, None]
    C1, D1, C2 = plant.C1 * Sv[None, :], plant.D1 * F, plant.C2 * Sv[None, :]
    Q = cp.Variable((8, 8), symmetric=True)
    N = cp.Variable((2, 8))
    t = cp.Variable()
    M23 = cp.bmat([[Q @ A.T + N.T @ B2.T + A @ Q + B2 @ N, B1, Q @ C1.T + N.T @ D1.T],
                   [B1.T, -gamma ** 2 * np.eye(4), np.zeros((4, 2))],
                   [C1 @ Q + D1 @ N, np.zeros((2, 4)), -np.eye(2)]])
    cons = [Q >> t * np.eye(8), M23 << -t * np.eye(14), t <= 1.0]
    sr = np.sqrt(gamma ** 2 * w_max)
    rows = [C2[i:i + 1] @ Q for i in range(4)] + [N[i:i + 1] for i in range(2)]
    for r in rows:
        cons.append(cp.bmat([[-Q, sr * r.T], [sr * r, -np.eye(1)]]) << -t * np.eye(9))
    prob = cp.Problem(cp.Maximize(t), cons)
    prob.solve(solver="CLARABEL")
    assert prob.status == "optimal", prob.status
    return float(t.value)


def test_convex_form_is_equivalent_to_published_form(plant, mg):
    g = mg["gamma"]
    assert _published_margin(plant, 1.01 * g, 1e-3) > 1e-6
    assert _published_margin(plant, 0.99 * g, 1e-3) < -1e-6


def test_min_gamma_bound_is_tight_and_certified_lmis_hold(plant, mg):
    K = mg["K"]
    pk, _ = hinf_norm(plant.A + plant.B2 @ K, plant.B1, plant.C1 + plant.D1 @ K, None)
    assert pk <= mg["gamma"] * (1 + 1e-6)
    assert pk >= 0.999 * mg["gamma"]      # state feedback: the LMI bound is attained
    # published-form LMIs at Q = Qb/g^2 hold (negative definite)
    s = mg["scaled"]
    g2 = mg["gamma"] ** 2
    Q = s["S"] @ mg["Qb_scaled"] @ s["S"].T / g2
    N = s["F"] * mg["Nb_scaled"] @ s["S"].T / g2
    for name, M in seed000.published_lmis(plant, Q, N, mg["gamma"], 1e-3, 1e-3).items():
        assert np.linalg.eigvalsh(0.5 * (M + M.T))[-1] < 0, name


def test_min_gamma_gain_is_not_unique(plant, mg):
    other = seed000.min_gamma("CLARABEL", w_max=1e-3, plant=plant, state_scale=seed000.OLD_SCALE)
    assert other["gamma"] == pytest.approx(mg["gamma"], rel=1e-6)
    rel = np.abs(other["K"] - mg["K"]).max() / np.abs(mg["K"]).max()
    assert rel > 0.5, "two minimizers should give very different gains"
    dq = seed000.bump_inputs()
    passive = seed000.simulate_sweep(plant, np.zeros((2, 8)), dq)
    m1 = seed000.sweep_metrics(seed000.simulate_sweep(plant, mg["K"], dq), passive)
    m2 = seed000.sweep_metrics(seed000.simulate_sweep(plant, other["K"], dq), passive)
    # the pitfall: at least one minimum-gamma gain makes the bump response worse than passive,
    # and every one of them exceeds the force limit on the bump
    assert min(m1["pitch_improvement"], m2["pitch_improvement"]) < 0
    assert min(m1["max_u"], m2["max_u"]) > 1500.0


def test_infeasible_problem_is_a_design_error(plant):
    with pytest.raises(seed000.DesignError, match="infeasible"):
        seed000.min_gamma("CLARABEL", w_max=0.1, plant=plant)   # tyre rows cannot hold


def test_unknown_solver_is_a_design_error(plant):
    with pytest.raises(seed000.DesignError, match="MOSEKX"):
        seed000.min_gamma("MOSEKX", plant=plant)


# ----------------------------------------------------------------------------- delivered design

def test_delivered_design_is_certified_and_meets_its_documented_figures(design):
    assert design.name == "seed000_hinf" and design.paper == "000"
    assert design.certificate["passed"]
    for k in ("lmi_published_form_definite", "closed_loop_hurwitz", "hinf_hamiltonian_le_gamma",
              "hinf_sweep_le_gamma", "sim_bump_travel", "sim_bump_force",
              "sim_energy_w_max_constraints", "sim_energy_w_u_force"):
        assert design.certificate["checks"][k]["passed"], k
    m = design.extra["sweep"]
    # docs/seed000.md figures (paper: 44.11 % / 28.50 %)
    assert m["pitch_improvement"] >= 0.25
    assert m["body_improvement"] >= 0.34
    assert m["max_travel"] <= 0.1 and m["max_u"] <= 1500.0
    dp = design.design_parameters
    assert design.gamma <= dp["kappa"] * dp["gamma_min"] * (1 + 1e-6)
    assert design.K.shape == (2, 8)
    assert design.extra["timing_s"]["total"] < 10.0


def test_bump_inputs_shape_energy_and_delay():
    b = seed000.bump_defaults()
    v_kmh = np.array([10.0, 36.0, 60.0])
    dq = seed000.bump_inputs(v_kmh, bump=b)
    v = v_kmh / 3.6
    h, l = b["bump_height"], b["bump_length"]
    qf = np.cumsum(dq[:, 0], axis=1) * seed000.DT
    assert np.allclose(qf.max(axis=1), h, rtol=1e-3)
    t_peak = (np.argmax(qf, axis=1) + 1) * seed000.DT
    assert np.allclose(t_peak, b["t_arrival"] + l / (2 * v), atol=2e-4)
    energy_f = np.sum(dq[:, 0] ** 2, axis=1) * seed000.DT
    assert np.allclose(energy_f, 4 * h ** 2 * v / l, rtol=2e-3)      # (2hv/l)^2 * l/v
    # rear: delayed by wheelbase / v (absent within 1 s at 10 km/h)
    qr = np.cumsum(dq[:, 1], axis=1) * seed000.DT
    assert qr[0].max() == 0.0
    t_rear = (np.argmax(qr[1:], axis=1) + 1) * seed000.DT
    assert np.allclose(t_rear - t_peak[1:], b["wheelbase"] / v[1:], atol=2e-4)


def test_sweep_simulation_matches_solve_ivp(plant, design):
    K = design.K
    b = seed000.bump_defaults()
    v = 40 / 3.6
    h, l, t0, L = b["bump_height"], b["bump_length"], b["t_arrival"], b["wheelbase"]
    def dq_exact(t, t_start):
        s = (t - t_start) * v
        return 2 * h * v / l if 0 < s <= l / 2 else (-2 * h * v / l if l / 2 < s <= l else 0.0)
    Acl = plant.A + plant.B2 @ K
    def f(t, x):
        return Acl @ x + plant.B1[:, :2] @ np.array([dq_exact(t, t0), dq_exact(t, t0 + L / v)])
    breaks = sorted({0.0, t0, t0 + l / (2 * v), t0 + l / v, t0 + L / v, t0 + L / v + l / (2 * v),
                     t0 + L / v + l / v, 1.0})
    ts, xs = [], []
    for a, c in zip(breaks[:-1], breaks[1:]):
        x0 = xs[-1][:, -1] if xs else np.zeros(8)
        te = np.arange(np.ceil(a / 1e-4), np.floor(c / 1e-4) + 1) * 1e-4
        te = te[(te >= a) & (te <= c)]
        r = solve_ivp(f, (a, c), x0, method="DOP853", rtol=1e-11, atol=1e-13,
                      t_eval=np.unique(np.concatenate([te, [c]])))
        ts.append(r.t)
        xs.append(r.y)
    X = np.hstack(xs)
    ref_body = np.abs((plant.C1[0] + plant.D1[0] @ K) @ X).max()
    ref_pitch = np.abs((plant.C1[1] + plant.D1[1] @ K) @ X).max()
    ref_u = np.abs(K @ X).max()
    got = seed000.simulate_sweep(plant, K, seed000.bump_inputs([40.0], bump=b))
    assert got["body_acc"][0] == pytest.approx(ref_body, rel=2e-3)
    assert got["pitch_acc"][0] == pytest.approx(ref_pitch, rel=2e-3)
    assert max(got["u_front"][0], got["u_rear"][0]) == pytest.approx(ref_u, rel=2e-3)


# ----------------------------------------------------------------------------- outputs

def test_controller_parameter_names_follow_the_declaration():
    K = np.arange(16, dtype=float).reshape(2, 8)
    p = controller_parameters(K)
    assert len(p) == 16 and p["K[1,1]"] == 0.0 and p["K[2,8]"] == 15.0 and p["K[1,3]"] == 2.0
    sof = controller_parameters(np.array([[1.5, -2.0, 3.0]]))    # seed 001 1x3 SOF
    assert (sof["K[1,1]"], sof["K[1,2]"], sof["K[1,3]"]) == (1.5, -2.0, 3.0)
    assert all(v == 0.0 for k, v in sof.items() if k not in ("K[1,1]", "K[1,2]", "K[1,3]"))
    with pytest.raises(GainsError):
        controller_parameters(np.zeros((3, 8)))


def test_gains_file_and_controller_fmu(design, tmp_path):
    path = write_gains(design, tmp_path / "gains")
    d = json.loads(path.read_text())
    assert d["design"] == "seed000_hinf" and d["solver"]["name"] == "CLARABEL"
    assert d["solver"]["version"] and d["certificate"]["passed"]
    assert np.allclose(d["K"], design.K) and d["gamma"] == design.gamma
    assert d["parameters"]["K[2,8]"] == pytest.approx(design.K[1, 7])
    assert not list((tmp_path / "gains").glob(".*tmp"))          # atomic write left nothing
    fmu = build_controller_fmu(design, tmp_path / "fmus")
    assert fmu.name == "Controller_seed000_hinf.fmu"
    md = read_model_description(str(fmu))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    s = FMU2Slave(guid=md.guid, unzipDirectory=extract(str(fmu)),
                  modelIdentifier=md.coSimulation.modelIdentifier, instanceName="c")
    s.instantiate()
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    s.exitInitializationMode()
    y = np.array([0.01, -0.02, 0.003, 0.001, 0.1, -0.2, 0.5, -0.4])
    s.setReal([vr[f"y[{j}]"] for j in range(1, 9)], list(y))
    s.doStep(currentCommunicationPoint=0.0, communicationStepSize=1e-3)
    u = np.array(s.getReal([vr["u_unsat[1]"], vr["u_unsat[2]"]]))
    s.terminate()
    s.freeInstance()
    assert np.allclose(u, design.K @ y, rtol=1e-12, atol=1e-9)


def test_failed_certificate_writes_nothing(design, tmp_path):
    import dataclasses
    bad = dataclasses.replace(design, certificate={"passed": False, "checks": {}})
    with pytest.raises(GainsError, match="no passed certificate"):
        write_gains(bad, tmp_path)
    assert list(tmp_path.iterdir()) == []


def test_cli_unknown_design_exit_2_without_traceback():
    r = subprocess.run([sys.executable, "-m", "synthesis", "no_such_design"], cwd=ROOT,
                       capture_output=True, text=True)
    assert r.returncode == 2
    assert "unknown design 'no_such_design'" in r.stderr and "Traceback" not in r.stderr
    r = subprocess.run([sys.executable, "-m", "synthesis", "seed000_hinf", "--solver", "FOO"],
                       cwd=ROOT, capture_output=True, text=True)
    assert r.returncode == 2 and "FOO" in r.stderr and "Traceback" not in r.stderr


def test_cli_help_lists_designs():
    r = subprocess.run([sys.executable, "-m", "synthesis", "--help"], cwd=ROOT,
                       capture_output=True, text=True)
    assert r.returncode == 0 and "seed000_hinf" in r.stdout


def test_cli_failed_certificate_and_infeasible_exit_1(monkeypatch, tmp_path, capsys):
    def broken(solver="CLARABEL"):
        raise CertificateError("broken", [("sim_bump_force", {"detail": "max |u| 3128 N > 1500 N"})])

    def infeasible(solver="CLARABEL"):
        return seed000.min_gamma(solver, w_max=0.1)

    monkeypatch.setattr(cli, "registry", lambda: {"broken": broken, "infeasible": infeasible})
    rc = cli.main(["all", "--gains-dir", str(tmp_path), "--no-fmu"])
    err = capsys.readouterr().err
    assert rc == 1
    assert "sim_bump_force" in err and "infeasible" in err and "Traceback" not in err
    assert list(tmp_path.iterdir()) == []


def test_spec_file_gives_the_same_design(design):
    """synthesis/designs/seed000_hinf.yaml (the path of `make gains`) against the Python call
    with the paper's values (seed000.design_hinf(), the code path before design specs existed):
    same gain to 1e-9 of its largest entry (the solver tolerances are 1e-9), same gamma."""
    from synthesis.spec import SPEC_DIR, load_spec, run_spec
    r = run_spec(load_spec(SPEC_DIR / "seed000_hinf.yaml"))
    K0 = np.asarray(design.K)
    assert np.abs(np.asarray(r.K) - K0).max() <= 1e-9 * np.abs(K0).max()
    assert r.gamma == pytest.approx(design.gamma, rel=1e-9)
    assert r.plant["model"] == "HalfCar" and r.plant["parameters"]["m_s"] == 690.0
