"""synthesis.certificate: H-infinity norm vs analytic cases and a dense sweep.

(Designs the certificate must reject: tests/test_certificate_checks.py.)

Analytic references: first-order lowpass k/(tau s + 1) peaks at DC with k; a second-order
system wn^2/(s^2 + 2 zeta wn s + wn^2) peaks at 1/(2 zeta sqrt(1 - zeta^2)) at
wn sqrt(1 - 2 zeta^2); an all-pass has gain 1 everywhere; a high-pass peaks at infinity (D).
"""
from __future__ import annotations

import numpy as np
import pytest

from synthesis.certificate import (Certificate, CertificateError, hinf_norm, is_hurwitz,
                                   min_eig_margin, peak_gain_sweep)
from synthesis.plant import half_car


@pytest.mark.parametrize("k, tau", [(3.0, 0.5), (0.2, 10.0), (50.0, 1e-3)])
def test_first_order_lowpass_is_dc_gain(k, tau):
    pk, w = hinf_norm([[-1 / tau]], [[1 / tau]], [[k]], [[0.0]])
    assert pk == pytest.approx(k, rel=1e-9)
    assert w == 0.0


@pytest.mark.parametrize("zeta", [0.005, 0.02, 0.1, 0.3, 0.6])
@pytest.mark.parametrize("wn", [0.5, 60.0])
def test_second_order_resonance_peak(zeta, wn):
    A = [[0, 1], [-wn ** 2, -2 * zeta * wn]]
    pk, w = hinf_norm(A, [[0], [wn ** 2]], [[1, 0]], None, tol=1e-8)
    assert pk == pytest.approx(1 / (2 * zeta * np.sqrt(1 - zeta ** 2)), rel=1e-7)
    assert w == pytest.approx(wn * np.sqrt(1 - 2 * zeta ** 2), rel=1e-3)


def test_second_order_without_resonance_peaks_at_dc():
    zeta, wn = 0.9, 3.0     # zeta > 1/sqrt(2): monotone magnitude, peak 1 at DC
    pk, w = hinf_norm([[0, 1], [-wn ** 2, -2 * zeta * wn]], [[0], [wn ** 2]], [[1, 0]], None)
    assert pk == pytest.approx(1.0, rel=1e-9) and w == pytest.approx(0.0, abs=1e-6)


def test_allpass_and_highpass_feedthrough():
    # (s - 1)/(s + 1) = 1 - 2/(s + 1): |G| = 1 at every frequency
    pk, _ = hinf_norm([[-1.0]], [[1.0]], [[-2.0]], [[1.0]])
    assert pk == pytest.approx(1.0, rel=1e-9)
    # s/(s + 2) = 1 - 2/(s + 2): sup is the feedthrough 1, approached as w -> inf
    pk, w = hinf_norm([[-2.0]], [[1.0]], [[-2.0]], [[1.0]])
    assert pk == pytest.approx(1.0, rel=1e-9) and np.isinf(w)


def test_mimo_block_diagonal_is_max_of_channels():
    z1, z2 = 0.05, 0.2
    A = np.zeros((4, 4))
    A[0:2, 0:2] = [[0, 1], [-4.0, -2 * z1 * 2.0]]
    A[2:4, 2:4] = [[0, 1], [-100.0, -2 * z2 * 10.0]]
    B = np.array([[0, 0], [4.0, 0], [0, 0], [0, 100.0]])
    C = np.array([[1.0, 0, 0, 0], [0, 0, 1.0, 0]])
    pk, _ = hinf_norm(A, B, C, None)
    assert pk == pytest.approx(max(1 / (2 * z * np.sqrt(1 - z * z)) for z in (z1, z2)), rel=1e-7)


def test_unstable_system_has_infinite_norm():
    pk, w = hinf_norm([[0.1]], [[1.0]], [[1.0]], None)
    assert np.isinf(pk) and np.isnan(w)


@pytest.mark.parametrize("seed", range(6))
def test_hamiltonian_agrees_with_dense_sweep_on_random_systems(seed):
    rng = np.random.default_rng(seed)
    n, m, p = 6, 2, 3
    A = rng.normal(size=(n, n))
    A -= (np.max(np.linalg.eigvals(A).real) + 0.05 + rng.uniform(0, 0.5)) * np.eye(n)
    B, C, D = rng.normal(size=(n, m)), rng.normal(size=(p, n)), 0.1 * rng.normal(size=(p, m))
    pk, w = hinf_norm(A, B, C, D, tol=1e-8)
    grid = np.concatenate([[0.0], np.logspace(-3, 3, 20000)])
    ps, ws = peak_gain_sweep(A, B, C, D, grid)
    assert ps <= pk * (1 + 1e-7)            # the norm bounds every frequency
    fine = np.linspace(max(ws * 0.9, 0.0), ws * 1.1 + 1e-3, 20001)
    pf, _ = peak_gain_sweep(A, B, C, D, fine)
    assert pf == pytest.approx(pk, rel=1e-5)   # and the sweep near its peak reaches it


def test_half_car_passive_norm_matches_sweep():
    hc = half_car()
    pk, w = hinf_norm(hc.A, hc.B1, hc.C1, None)
    ps, _ = peak_gain_sweep(hc.A, hc.B1, hc.C1, None, np.linspace(0.5 * w, 1.5 * w, 50001))
    assert ps == pytest.approx(pk, rel=1e-6)
    # body bounce: around 1.3 Hz
    assert 0.8 < w / (2 * np.pi) < 1.8


def test_is_hurwitz_and_min_eig_margin():
    ok, mr = is_hurwitz(np.diag([-1.0, -3.0]))
    assert ok and mr == pytest.approx(-1.0)
    ok, mr = is_hurwitz([[0.0, 1.0], [-1.0, 0.0]])    # undamped oscillator: not Hurwitz
    assert not ok and mr == pytest.approx(0.0, abs=1e-12)
    assert min_eig_margin(np.diag([-2.0, -0.5])) == pytest.approx(-0.5)
    assert min_eig_margin([[0.0, 2.0], [0.0, 0.0]]) == pytest.approx(1.0)   # symmetric part
    with pytest.raises(ValueError, match="M must be square"):
        min_eig_margin(np.zeros((2, 3)))
    # the largest eigenvalue, not the second (3x3: they differ)
    assert min_eig_margin(np.diag([-3.0, -2.0, -1.0])) == pytest.approx(-1.0)
    # a required margin: every real part below -margin
    assert is_hurwitz(np.diag([-1.0, -0.3]), margin=0.2)[0]
    assert not is_hurwitz(np.diag([-1.0, -0.3]), margin=0.5)[0]
    with pytest.raises(ValueError, match="A must be a 2-D array"):
        is_hurwitz(np.zeros((2, 2, 2)))
    with pytest.raises(ValueError, match="M must be a 2-D array"):
        min_eig_margin(np.zeros((2, 2, 2)))


def test_triangular_system_norm():
    # A upper triangular (scipy's balancing could permute it; the scaling must stay a similarity):
    # G = 1 / ((s + 1)(s + 2)) peaks at DC with 1/2
    pk, w = hinf_norm([[-1.0, 1.0], [0.0, -2.0]], [[0.0], [1.0]], [[1.0, 0.0]], None)
    assert pk == pytest.approx(0.5, rel=1e-9) and w == 0.0
    pk, _ = hinf_norm([[-1.0, 0.0], [1.0, -2.0]], [[1.0], [0.0]], [[0.0, 1.0]], None)
    assert pk == pytest.approx(0.5, rel=1e-9)


def test_peak_gain_sweep_grid_edges():
    lp = ([[-1.0]], [[1.0]], [[3.0]], [[0.0]])          # 3 / (s + 1): peak 3 at DC
    assert peak_gain_sweep(*lp, [0.0, 1.0, 10.0]) == (pytest.approx(3.0, rel=1e-15), 0.0)
    assert peak_gain_sweep(*lp, [1.0]) == (pytest.approx(3.0 / np.sqrt(2.0), rel=1e-15), 1.0)
    # the peak on the first point of the second chunk of 4096 frequencies
    grid = np.concatenate([np.linspace(1.0, 2.0, 4096), [0.0], np.linspace(3.0, 4.0, 10)])
    assert peak_gain_sweep(*lp, grid) == (pytest.approx(3.0, rel=1e-15), 0.0)
    for bad in ([], [1.0, np.nan], [np.inf]):
        with pytest.raises(ValueError, match=r"^omegas must be a non-empty array of finite frequencies$"):
            peak_gain_sweep(*lp, bad)


def test_certificate_record_and_error_names_checks():
    c = Certificate("demo")
    assert c.add("a", True, "fine", x=np.float64(1.0)) is True
    assert c.add("b", False, "broken", y=np.array([1, 2])) is False
    assert c.add("c", 0) is False
    # the record: passed, detail (default ""), the figures as plain Python numbers and lists
    assert c.checks["a"] == {"passed": True, "detail": "fine", "x": 1.0}
    assert type(c.checks["a"]["x"]) is float and c.checks["b"]["y"] == [1, 2]
    assert c.checks["c"] == {"passed": False, "detail": ""}
    assert not c.passed and [n for n, _ in c.failed()] == ["b", "c"]
    with pytest.raises(CertificateError) as ei:
        c.raise_if_failed()
    assert str(ei.value) == ("design 'demo' failed certificate check(s): b, c\n"
                             "  b: broken\n"
                             "  c:")
    assert ei.value.design == "demo" and [n for n, _ in ei.value.failed] == ["b", "c"]
    with pytest.raises(CertificateError) as ei:
        Certificate("empty").raise_if_failed()
    assert str(ei.value) == ("design 'empty' failed certificate check(s): no_checks\n"
                             "  no_checks: no check was run")
    assert ei.value.design == "empty"
    assert CertificateError("x", [("k", {})]).args[0] == "design 'x' failed certificate check(s): k\n  k:"
