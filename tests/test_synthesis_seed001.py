"""Seed 001 designs: certificates, paper comparisons, band dependence, random-road scaling.

Expected values come from the paper (gamma^2 "close to 79", K_e, K_f), from closed-form
physics (the quarter car's invariant point), or from numpy/scipy code written here
independently of the synthesis modules (frequency sweeps, ``scipy.signal.lsim``).
"""
from __future__ import annotations

import warnings

import numpy as np
import pytest
import scipy.signal as ssig

from synthesis import certificate as cert
from synthesis import seed001 as s1
from synthesis import seed001_check as ck
from synthesis import seed001_solve as so
from synthesis.plant import quarter_car

warnings.filterwarnings("ignore", message="Solution may be inaccurate")

PAR = {k: s1.PAPER[k] for k in ("r", "eta", "a1", "b1", "c1", "a2", "b2")}


@pytest.fixture(scope="module")
def plant():
    return quarter_car()


@pytest.fixture(scope="module")
def designs():
    return {name: fn() for name, fn in s1.DESIGNS.items()}


def invariant_gain(p):
    """|T(j w0)| of dz_r -> body acc at the tyre-hop frequency w0 = sqrt(k_u/m_u).

    There m_u w0^2 z_u = k_u z_u, so the wheel equation leaves m_s acc_s = k_u z_r whatever the
    actuator force: |acc_s / (j w0 z_r)| = k_u / (m_s w0).
    """
    w0 = np.sqrt(p["k_u"] / p["m_u"])
    return p["k_u"] / (p["m_s"] * w0)


def sweep_peak(p, Kx, f1, f2, npts=4001):
    """Independent dense sweep of dz_r -> body acceleration (plain numpy)."""
    A = p.A + p.B @ Kx
    C = p.C1 + p.D1 @ Kx
    out = 0.0
    for f in np.linspace(f1, f2, npts):
        G = C @ np.linalg.solve(2j * np.pi * f * np.eye(4) - A, p.B1)
        out = max(out, abs(G[0, 0]))
    return out


def lsim_bump(p, Kx, t_end=5.0):
    """Bump response with scipy.signal.lsim (linear interpolation of the input)."""
    t = np.arange(0.0, t_end + 1.0, 1e-4)
    om = 2 * np.pi * 25.0 / 5.0
    w = np.where(t <= t_end, 0.025 * om * np.sin(om * t), 0.0)
    sysc = ssig.StateSpace(p.A + p.B @ Kx, p.B1, np.eye(4), np.zeros((4, 1)))
    _, _, x = ssig.lsim(sysc, w, t)
    G = (p.params["m_s"] + p.params["m_u"]) * p.params["g"]
    return (np.abs(x[:, 0]).max() / p.params["z_max"], np.abs(p.params["k_u"] * x[:, 2]).max() / G,
            np.abs(x @ Kx.T).max() * 1500.0)


# ---------------------------------------------------------------------------------------------
def test_every_design_certified(designs, plant):
    assert set(designs) == {"seed001_full_sf", "seed001_full_sof", "seed001_cor1_sf",
                            "seed001_ff_sof", "seed001_ff_sf"}
    for name, d in designs.items():
        assert d.certificate["passed"], name
        checks = d.certificate["checks"]
        for key in ("solver_status", "lmi_rebuild_definite", "closed_loop_hurwitz",
                    "gain_design_band", "bump_constraints"):
            assert checks[key]["passed"], (name, key)
        # physical units: K_phys = u_max K_paper, and the FMU parameters carry the same numbers
        Kn = np.array(d.extra["K_normalized"])
        np.testing.assert_allclose(d.K, 1500.0 * Kn, rtol=1e-12)
        for j in range(d.K.shape[1]):
            assert d.controller_parameters[f"K[1,{j + 1}]"] == pytest.approx(d.K[0, j])
        assert d.solver["name"] == "CLARABEL" and d.solver["status"] == "optimal"


def test_theorem3_gamma2_close_to_79_and_at_invariant_point(designs, plant):
    d = designs["seed001_full_sof"]
    g2_min = d.solver["gamma2_min"]
    inv2 = invariant_gain(plant.params) ** 2          # 78.125 for Table 1
    # paper: "gamma^2 always close to 79" -- we claim agreement within 2 %
    assert abs(g2_min - 79.0) / 79.0 < 0.02
    # and the infimum is the invariant-point bound, which no controller can beat
    assert g2_min >= inv2 * (1 - 1e-6)
    assert g2_min == pytest.approx(inv2, rel=1e-4)
    # the claimed (backed-off) gamma bounds the closed-loop H-inf norm (independent sweep)
    Kx = np.array(d.extra["K_normalized"]) @ plant.C
    assert sweep_peak(plant, Kx, 0.01, 100.0, 20001) <= d.gamma


def test_theorem3_gain_vs_published_K_e(designs):
    """K_e agreement: entries 1 and 3 within 2 %; entry 2 is not determined (flat optimum)."""
    K = np.array(designs["seed001_full_sof"].extra["K_normalized"])[0]
    Ke = s1.K_E_PUBLISHED[0]
    assert abs(K[0] - Ke[0]) / abs(Ke[0]) < 0.02
    assert abs(K[2] - Ke[2]) / abs(Ke[2]) < 0.02


def test_published_gains_stabilize_and_sit_at_invariant_point(plant):
    inv = invariant_gain(plant.params)
    for K in (s1.K_E_PUBLISHED, s1.K_F_PUBLISHED):
        Kx = K @ plant.C
        assert np.max(np.linalg.eigvals(plant.A + plant.B @ Kx).real) < 0
        hinf, _ = cert.hinf_norm(plant.A + plant.B @ Kx, plant.B1, plant.C1 + plant.D1 @ Kx)
        assert hinf == pytest.approx(inv, rel=1e-4)


def test_published_K_e_feasible_for_theorem3(plant):
    """The published K_e passes our (29)-(30) at r = 0.16, gamma^2 = 78.2 (0.1 % above 78.125)."""
    X, info = so.analyze_full(plant, s1.K_E_PUBLISHED, True, 0.16, 78.125 * 1.001)
    assert info["status"] == "optimal"
    assert np.min(np.linalg.eigvalsh(X)) > 0


def test_published_band_gains_K_f_worse_than_K_e(plant):
    """Independent 4-8 Hz peaks of the published gains: K_f (ff) is *above* K_e (full)."""
    pf = sweep_peak(plant, s1.K_F_PUBLISHED @ plant.C, 4, 8)
    pe = sweep_peak(plant, s1.K_E_PUBLISHED @ plant.C, 4, 8)
    passive = sweep_peak(plant, np.zeros((1, 4)), 4, 8)
    assert pe < pf < passive
    assert pf / pe > 1.4


@pytest.mark.filterwarnings("ignore:Solution may be inaccurate")
def test_gkyp_reconstruction_matches_sweep(plant):
    """GKYP lemma as reconstructed (eqs. (8)-(9)) certifies the swept band peak of K_e."""
    sp = so.lm.scaled(plant)
    cl = ck.closed_loop(plant, s1.K_E_PUBLISHED, True)
    Si = np.linalg.inv(sp.S)
    g2, vals, _ = so.solve_gkyp_bound(sp, Si @ cl["A"] @ sp.S, cl["C1"] @ sp.S, (4, 8))
    peak = sweep_peak(plant, cl["Kx"], 4, 8)
    assert peak <= np.sqrt(g2) <= peak * 1.003
    # the band matters in the lemma: at 1.05 x the 4-8 Hz peak, 4-8 Hz is feasible and
    # 10-20 Hz (whose swept peak is more than twice as high) is infeasible
    import cvxpy as cp
    level = (1.05 * peak) ** 2
    status = {}
    for band in ((4, 8), (10, 20)):
        P = cp.Variable((4, 4), symmetric=True)
        Q = cp.Variable((4, 4), symmetric=True)
        M = so.lm.gkyp_analysis(Si @ cl["A"] @ sp.S, sp.B1, cl["C1"] @ sp.S, P, Q, level,
                                2 * np.pi * band[0], 2 * np.pi * band[1])
        prob = cp.Problem(cp.Minimize(0), [Q >> 1e-7 * np.eye(4), M << -1e-7 * np.eye(10)])
        prob.solve(solver="SCS")       # Clarabel stops with a numerical error on the 10-20 Hz case
        status[band] = prob.status
    assert sweep_peak(plant, cl["Kx"], 10, 20) > 2 * peak
    assert status[(4, 8)] in ("optimal", "optimal_inaccurate")
    assert status[(10, 20)] in ("infeasible", "infeasible_inaccurate")


def test_corollary1_band_does_not_matter(plant, designs):
    """LMI (20) with the paper's slack gives the same gamma and K for 4-8 Hz and 10-20 Hz."""
    a = so.solve_finite(plant, False, "paper", (4, 8), **PAR)
    b = so.solve_finite(plant, False, "paper", (10, 20), **PAR)
    assert a.solver["gamma2_min"] == pytest.approx(b.solver["gamma2_min"], rel=1e-3)
    np.testing.assert_allclose(a.K, b.K, rtol=1e-2)
    # ... and its "band" gamma is in fact a full-frequency bound (above the invariant point)
    d = designs["seed001_cor1_sf"]
    assert d.gamma >= invariant_gain(plant.params)
    assert d.certificate["checks"]["hinf_consistency"]["hinf"] <= d.gamma


def test_ff_sof_beats_full_sof_in_band_and_meets_constraints(designs, plant):
    ff, full = designs["seed001_ff_sof"], designs["seed001_full_sof"]
    Kff = np.array(ff.extra["K_normalized"]) @ plant.C
    Kfull = np.array(full.extra["K_normalized"]) @ plant.C
    p_ff, p_full = sweep_peak(plant, Kff, 4, 8), sweep_peak(plant, Kfull, 4, 8)
    assert p_ff < p_full
    assert 20 * np.log10(p_full / p_ff) > 1.0            # at least 1 dB lower
    assert p_ff <= ff.gamma                              # GKYP bound holds
    trav, tyre, u = lsim_bump(plant, Kff)
    assert trav <= 1.0 and tyre < 1.0 and u <= 1500.0
    # the state-feedback ff design is at least as good in band as the SOF one (SF contains SOF)
    Ksf = np.array(designs["seed001_ff_sf"].extra["K_normalized"])
    assert sweep_peak(plant, Ksf, 4, 8) <= p_ff * 1.001


def test_full_sf_is_an_hinf_design(designs, plant):
    d = designs["seed001_full_sf"]
    Kx = np.array(d.extra["K_normalized"])
    assert sweep_peak(plant, Kx, 0.01, 100.0, 20001) <= d.gamma
    trav, tyre, u = lsim_bump(plant, Kx)
    assert trav <= 1.0 and tyre < 1.0 and u <= 1500.0


def test_random_road_rms_scales_by_two_per_class(plant):
    Kx = s1.K_E_PUBLISHED @ plant.C
    rms = [ck.random_road_rms(plant, Kx, c) for c in "BCDE"]
    for lo, hi in zip(rms, rms[1:]):
        assert hi / lo == pytest.approx(2.0, rel=1e-9)
    # a 10 s record agrees with the stationary (Lyapunov) value to sampling accuracy
    assert rms[0] == pytest.approx(ck.h2_rms(plant, Kx, "B"), rel=0.15)


def test_certificate_rejects_a_false_claim(plant):
    d_gamma = invariant_gain(plant.params) * 0.9        # below what any controller can reach
    with pytest.raises(cert.CertificateError, match="gain_full_band"):
        s1.certify("false_claim", plant, s1.K_E_PUBLISHED, True, d_gamma, "full", {})


def test_scs_cross_check_theorem3(plant):
    a = so.solve_full(plant, False, 0.16, solver="CLARABEL")
    b = so.solve_full(plant, False, 0.16, solver="SCS")
    assert b.solver["gamma2_min"] == pytest.approx(a.solver["gamma2_min"], rel=1e-3)


def test_unknown_solver_is_a_clear_error(plant):
    with pytest.raises(ValueError, match="solver = 'MOSEK'"):
        so.solve_full(plant, False, 0.16, solver="MOSEK")


@pytest.mark.parametrize("K_pub, t_end, dt, t_stop", [
    (s1.K_E_PUBLISHED, 5.0, 1e-4, 6.0),     # the certificate's 5 s train
    (s1.K_F_PUBLISHED, 0.2, 1e-4, 1.2),     # the certificate's single bump
    (s1.K_E_PUBLISHED, 5.0, 2e-3, 1.6),     # the ff search's constraint run
])
def test_foh_response_matches_dlsim(plant, K_pub, t_end, dt, t_stop):
    """The convolution form of the FOH simulation equals scipy's dlsim recurrence to round-off."""
    Kx = K_pub @ plant.C
    t = np.arange(0.0, t_stop + dt / 2, dt)
    om = 2 * np.pi * 25.0 / 5.0                          # eq. (35), V = 25 m/s, L = 5 m
    w = np.where(t <= t_end, 0.05 / 2 * om * np.sin(om * t), 0.0)
    Acl = plant.A + plant.B @ Kx
    C = np.vstack([plant.C2[:2], Kx, plant.C1 + plant.D1 @ Kx])
    d = ssig.cont2discrete((Acl, plant.B1, C, np.zeros((4, 1))), dt, method="foh")
    _, ref, _ = ssig.dlsim((d[0], d[1], d[2], d[3], dt), w[:, None])   # on the samples given
    y = ck.foh_response(Acl, plant.B1, C, dt, w)
    assert y.shape == ref.shape
    scale = np.abs(ref).max(axis=0)
    assert np.all(np.abs(y - ref).max(axis=0) <= 1e-10 * scale)


@pytest.mark.parametrize("name", sorted(s1.DESIGNS))
def test_spec_file_gives_the_same_design(designs, name):
    """synthesis/designs/<name>.yaml (the path of `make gains`) against the Python call with
    the paper's values (s1.DESIGNS[name](), the code path before design specs existed): same
    gain to 1e-9 of its largest entry (solver tolerances 1e-8), same gamma."""
    from synthesis.spec import SPEC_DIR, load_spec, run_spec
    r = run_spec(load_spec(SPEC_DIR / f"{name}.yaml"))
    K0 = np.asarray(designs[name].K)
    assert np.abs(np.asarray(r.K) - K0).max() <= 1e-9 * np.abs(K0).max()
    assert r.gamma == pytest.approx(designs[name].gamma, rel=1e-9)
    assert r.plant["model"] == "QuarterCar" and r.plant["parameters"]["m_s"] == 320.0
