"""seed000_refined: the sweep-metric refinement of the LMI design and its certificate.

Independent references: the bump response is simulated in this file with scipy's ZOH
discretization (``scipy.signal.cont2discrete``) of the closed loop and a road profile written
here from the Road block's documented triangle (seed 000 eqs. (1)-(2)); gradients are checked
against central differences; the energy bound of the fixed-gain analysis against the
closed-loop Gramian. The co-simulated figures are checked in tests/test_reproduce_seed000.py.
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import scipy.linalg as sla
from scipy.signal import cont2discrete

from synthesis import __main__ as cli
from synthesis import seed000 as s0
from synthesis import seed000_refine as R
from synthesis.certificate import hinf_norm
from synthesis.plant import half_car

ROOT = Path(__file__).resolve().parents[1]
DT, T = 1e-4, 1.0
# the targets of the design (issue 11 item 4; seed 000 sec. 4.4 claims 44.11 % / 28.50 %)
BODY_MIN, PITCH_MIN, U_MAX, TRAVEL_MAX = 0.40, 0.25, 1500.0, 0.1


@pytest.fixture(scope="module")
def plant():
    return half_car()


@pytest.fixture(scope="module")
def bump():
    return s0.bump_defaults()


def _gains(name):
    p = ROOT / "gains" / f"{name}.json"
    if not p.is_file():
        pytest.fail(f"gains/{name}.json missing: run `make gains` (make test does)")
    return json.loads(p.read_text())


def _road_velocity(speeds_kmh, b):
    """(n_speeds, 2, n_steps) mean road velocity per step, front and rear (triangle bump)."""
    v = np.asarray(speeds_kmh, float)[:, None] / 3.6
    t = np.arange(int(round(T / DT)) + 1)[None, :] * DT
    h, ln = b["bump_height"], b["bump_length"]

    def q(s):
        return np.clip(np.minimum(2 * h * s / ln, 2 * h * (ln - s) / ln), 0.0, None)

    qf = q((t - b["t_arrival"]) * v)
    qr = q((t - b["t_arrival"] - b["wheelbase"] / v) * v)
    return np.stack([np.diff(qf, axis=1), np.diff(qr, axis=1)], axis=1) / DT


def _scipy_sweep(plant, K, speeds_kmh, b):
    """Histories (6, n_speeds, n_steps): body, pitch, travel f/r, u f/r (scipy ZOH)."""
    Acl = plant.A + plant.B2 @ K
    C = np.vstack([plant.C1 + plant.D1 @ K, np.eye(8)[:2], K])
    Ad, Bd, *_ = cont2discrete((Acl, plant.B1[:, :2], C, np.zeros((6, 2))), DT, method="zoh")
    w = _road_velocity(speeds_kmh, b)
    x = np.zeros((8, w.shape[0]))
    out = np.empty((6, w.shape[0], w.shape[2]))
    for k in range(w.shape[2]):
        x = Ad @ x + Bd @ w[:, :, k].T
        out[:, :, k] = C @ x
    return out


def _figures(plant, K, speeds_kmh, b):
    a = np.abs(_scipy_sweep(plant, K, speeds_kmh, b)).max(axis=2)
    p = np.abs(_scipy_sweep(plant, np.zeros((2, 8)), speeds_kmh, b)).max(axis=2)
    return {"body": np.mean(1 - a[0] / p[0]), "pitch": np.mean(1 - a[1] / p[1]),
            "u": a[4:].max(), "travel": a[2:4].max(), "worst_ratio": np.max(a[:2] / p[:2])}


def test_closed_form_responses_match_scipy_zoh(plant, bump):
    K = np.array(_gains("seed000_hinf")["K"])
    v = [12.0, 36.0, 60.0]
    dq = s0.bump_inputs(v, bump=bump)
    got = R._responses(plant, K, R._input_steps(dq), 2, dq.shape[2], DT)
    ref = _scipy_sweep(plant, K, v, bump)
    scale = np.abs(ref).max(axis=2, keepdims=True)
    assert np.max(np.abs(got - ref) / scale) < 1e-8


def test_gradients_match_central_differences(plant, bump):
    K = np.array(_gains("seed000_hinf")["K"])
    dq = s0.bump_inputs([14.0, 44.0], bump=bump)
    steps = R._input_steps(dq)
    rng = np.random.default_rng(1)
    pts = (rng.integers(0, 2, 40), rng.integers(0, 6, 40), rng.integers(1000, 9000, 40))
    _, J = R._values_gradients(plant, K, steps, pts, 2, DT)
    fd = np.zeros_like(J)
    for i in range(2):
        for j in range(8):
            h = 1e-6 * max(abs(K[i, j]), 100.0)
            E = np.zeros_like(K)
            E[i, j] = h
            yp = R._values_gradients(plant, K + E, steps, pts, 2, DT, grad=False)[0]
            ym = R._values_gradients(plant, K - E, steps, pts, 2, DT, grad=False)[0]
            fd[:, i, j] = (yp - ym) / (2 * h)
    assert np.max(np.abs(J - fd)) <= 1e-5 * np.max(np.abs(fd))


def test_refined_gains_meet_targets_in_an_independent_simulation(plant, bump):
    """The delivered gain, simulated here: >= 40 % body, >= 25 % pitch over the sweep (mean
    per-speed improvement, e_r = 0), |u| <= 1500 N and travel <= 0.1 m at the sweep's speeds
    and every 0.25 km/h between them."""
    d = _gains("seed000_refined")
    K = np.array(d["K"])
    f = _figures(plant, K, s0.SPEEDS_KMH, bump)
    assert f["body"] >= BODY_MIN and f["pitch"] >= PITCH_MIN, f
    assert f["u"] <= U_MAX and f["travel"] <= TRAVEL_MAX, f
    assert f["worst_ratio"] < 1.0, f          # never worse than passive at any sweep speed
    # the figures the gains file reports are the ones simulated here
    assert d["extra"]["sweep"]["body_improvement"] == pytest.approx(f["body"], abs=1e-6)
    assert d["extra"]["sweep"]["pitch_improvement"] == pytest.approx(f["pitch"], abs=1e-6)
    assert d["extra"]["sweep"]["max_u"] == pytest.approx(f["u"], rel=1e-6)
    dense = np.arange(10.0, 60.0 + 1e-9, 0.25)
    a = np.abs(_scipy_sweep(plant, K, dense, bump)).max(axis=2)
    assert a[4:].max() <= U_MAX and a[2:4].max() <= TRAVEL_MAX, (a[4:].max(), a[2:4].max())


def test_refined_gain_is_certified_again(plant):
    """Re-running the fixed-gain analysis and the seed 000 certificate on the stored gain."""
    d = _gains("seed000_refined")
    assert d["certificate"]["passed"] and d["design"] == "seed000_refined"
    for name in ("sim_dense_speed_force", "sim_dense_speed_travel", "sim_sweep_targets",
                 "sim_sweep_every_speed",
                 "hinf_methods_agree", "lmi_published_form_definite"):
        assert d["certificate"]["checks"][name]["passed"], name
    K = np.array(d["K"])
    sol = R.analyse_fixed_gain(plant, K, d["design_parameters"]["w_max"],
                               d["design_parameters"]["w_u"])
    cert, met = s0.certify("seed000_refined", plant, sol, sol["gamma"])
    assert cert.passed
    assert sol["gamma"] == pytest.approx(d["gamma"], rel=1e-5)
    peak, _ = hinf_norm(plant.A + plant.B2 @ K, plant.B1, plant.C1 + plant.D1 @ K, None)
    assert peak <= sol["gamma"] and met["max_u"] <= U_MAX


def test_energy_bound_of_fixed_gain_is_the_gramian_limit(plant):
    """(25) with K fixed is feasible below F_max^2 / max_i K_i W K_i' (W: Gramian of the loop)
    and infeasible above it (phase-1 proof in the error)."""
    K = np.array(_gains("seed000_refined")["K"])
    Acl = plant.A + plant.B2 @ K
    W = sla.solve_continuous_lyapunov(Acl, -plant.B1 @ plant.B1.T)
    sup = 1500.0 ** 2 / np.max(np.diag(K @ W @ K.T))
    assert R.energy_to_peak_limits(plant, K)["w_u_sup"] == pytest.approx(sup, rel=1e-9)
    assert R.analyse_fixed_gain(plant, K, 1e-3, 0.9 * sup)["gamma"] > 0
    with pytest.raises(s0.DesignError, match=r"infeasible: .* t = -"):
        R.analyse_fixed_gain(plant, K, 1e-3, 1.1 * sup)


def test_refine_improves_the_objective_within_the_limits(plant, bump):
    """A small problem (two speeds, two iterations): the refined gain is better than the start
    and, in the independent simulation, within the limits with the margin asked for."""
    K0 = np.array(_gains("seed000_hinf")["K"])
    v = [18.0, 44.0]
    r = R.refine(plant, K0, U_MAX, TRAVEL_MAX, v, bump, constraint_speeds_kmh=v, max_iter=2)
    f0, f = _figures(plant, K0, v, bump), _figures(plant, r["K"], v, bump)
    assert f["body"] > f0["body"] + 0.01, (f0["body"], f["body"])
    assert f["pitch"] >= 0.252 - 1e-4
    assert f["u"] <= 0.99 * U_MAX * (1 + 1e-3) and f["travel"] <= 0.95 * TRAVEL_MAX
    assert f["worst_ratio"] <= 0.99 + 1e-3     # speed_floor = 0.01, within feas_tol
    assert r["metrics"]["body_improvement"] == pytest.approx(f["body"], abs=1e-8)


@pytest.mark.parametrize("objective, message", [
    ({"weights": {"roll": 1.0}}, "weights.roll: unknown index"),
    ({"weights": {"body": -1.0}}, r"weights.body: -1.0: expected a finite number >= 0"),
    ({"weights": {"body": 0.0}}, "expected a positive weight"),
    ({"weights": {"body": 1.0}, "min_improvement": {"pitch": 1.5}}, "pitch: 1.5: .* < 1"),
    ({"weights": {"body": 1.0}, "maximise": {}}, "'maximise': unknown key"),
    ("body", "expected a mapping"),
])
def test_bad_objective_is_a_clear_error(plant, bump, objective, message):
    with pytest.raises(s0.DesignError, match=message):
        R.refine(plant, np.zeros((2, 8)), U_MAX, TRAVEL_MAX, [20.0], bump, objective)


def test_unstable_start_is_a_clear_error(plant, bump):
    K = np.zeros((2, 8))
    K[0, 4] = 1e5          # positive velocity feedback on the front body point
    with pytest.raises(s0.DesignError, match="K0 does not stabilize"):
        R.refine(plant, K, U_MAX, TRAVEL_MAX, [20.0], bump)


def test_design_is_a_registered_spec():
    """synthesis/designs/seed000_refined.yaml names the method whose function this module has."""
    from synthesis.methods import METHODS, design_function
    from synthesis.spec import SPEC_DIR, load_spec
    spec = load_spec(SPEC_DIR / "seed000_refined.yaml")
    assert spec.name == "seed000_refined" and spec.method == "sf_hinf_refined"
    assert design_function(METHODS[spec.method]) is R.design_refined
    assert "seed000_refined" in cli.registry()
