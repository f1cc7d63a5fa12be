"""Independent checks for seed 001 designs: numpy LMI rebuilds, closed loop, bump, random road.

Nothing here imports :mod:`synthesis.seed001_lmi`: every LMI is rebuilt from the *closed-loop*
matrices ``Abar = A + B K C`` (not from the change of variables) with plain numpy, complex
Hermitian matrices are kept complex (the solver side uses the real embedding), and the peak
gains come from :mod:`synthesis.certificate`.
"""
from __future__ import annotations

import numpy as np
import scipy.linalg as sla
import scipy.signal as sig

__all__ = ["closed_loop", "rebuild_thm3", "rebuild_cor1", "rebuild_ff", "rebuild_gkyp",
           "bump_road", "bump_response", "foh_response", "random_road_rms", "h2_rms",
           "ISO8608_GD"]

#: ISO 8608 displacement PSD G_d(n0) at n0 = 0.1 cycle/m, m^3, classes A..E (factor 4 per class)
ISO8608_GD = {"A": 16e-6, "B": 64e-6, "C": 256e-6, "D": 1024e-6, "E": 4096e-6}


def closed_loop(plant, K_norm: np.ndarray, sof: bool) -> dict:
    """Closed loop of the quarter car with the normalized gain.

    Parameters
    ----------
    plant : LTIPlant
    K_norm : ndarray
        Gain on ``y`` (SOF, shape (1, 3)) or on ``x`` (state feedback, shape (1, 4)) acting on the
        normalized input ``u / u_max``.
    sof : bool

    Returns
    -------
    dict
        ``Kx`` (gain on x), ``A``, ``C1``, ``C2`` of the closed loop (seed 001 eq. (3) / (5)).
    """
    Kx = K_norm @ plant.C if sof else K_norm
    return {"Kx": Kx, "A": plant.A + plant.B @ Kx, "C1": plant.C1 + plant.D1 @ Kx,
            "C2": plant.C2 + plant.D2 @ Kx}


def _sym(M):
    return M + M.conj().T


def rebuild_thm3(S, Acl_s, B1_s, C1cl_s, C2cl_s, X, gamma2, r) -> dict:
    """Seed 001 eqs. (29)-(30) in numpy, from closed-loop matrices (scaled coordinates).

    Returns
    -------
    dict
        ``{"(29)": M, "(30) row i": M_i}``; (29) must be < 0, (30) > 0.
    """
    p1, nw = C1cl_s.shape[0], B1_s.shape[1]
    out = {"(29)": np.block([[_sym(Acl_s @ X), X @ C1cl_s.T, B1_s],
                             [C1cl_s @ X, -np.eye(p1), np.zeros((p1, nw))],
                             [B1_s.T, np.zeros((nw, p1)), -gamma2 * np.eye(nw)]])}
    for i in range(C2cl_s.shape[0]):
        row = C2cl_s[i:i + 1] @ X
        out[f"(30) row {i + 1}"] = np.block([[X, row.T], [row, np.array([[1.0 / r]])]])
    return out


def _gkyp_theta(P, Q, w1, w2):
    """``f (x) P + psi (x) Q`` (seed 001 eq. (9)), complex."""
    wc = (w1 + w2) / 2.0
    return np.block([[-Q, P + 1j * wc * Q], [P - 1j * wc * Q, -w1 * w2 * Q]])


def rebuild_cor1(Acl_s, B1_s, C1cl_s, C2cl_s, v: dict, gamma2, band_rad, pars: dict) -> dict:
    """Seed 001 Corollary 1 (19)-(21) in numpy (complex Hermitian (20)), closed-loop form.

    ``A Xbar + B Kbar`` is formed as ``Abar Xbar`` and ``C1 Xbar + D1 Kbar`` as ``C1bar Xbar``.
    """
    Xb, Ps, P, Q = v["Xbar"], v["Ps_bar"], v["P_bar"], v["Q_bar"]
    n = Xb.shape[0]
    a1, b1, c1, a2, b2, eta, r = (pars[k] for k in ("a1", "b1", "c1", "a2", "b2", "eta", "r"))
    w1, w2 = band_rad
    Z = np.zeros((n, n))
    AX, CX = Acl_s @ Xb, C1cl_s @ Xb
    Xis = np.block([[Z, Ps, Z], [Ps, Z, Z], [Z, Z, B1_s @ B1_s.T / eta]])
    Om = np.block([[-a1 * Xb, a1 * AX, Z], [-b1 * Xb, b1 * AX, Z], [Z, c1 * Ps, -c1 * Xb]])
    p1, nw = CX.shape[0], B1_s.shape[1]
    Xi = sla.block_diag(_gkyp_theta(P, Q, w1, w2), np.eye(p1), -gamma2 * np.eye(nw))
    Ga = np.zeros((2 * n + p1 + nw, 2 * n + p1 + nw))
    Ga[n:2 * n, 0:n] = -a2 * Xb
    Ga[n:2 * n, n:2 * n] = a2 * AX
    Ga[n:2 * n, 2 * n + p1:] = a2 * B1_s
    Ga[2 * n:2 * n + p1, n:2 * n] = b2 * CX
    Ga[2 * n:2 * n + p1, 2 * n:2 * n + p1] = -b2 * np.eye(p1)
    out = {"(19)": Xis + Om + Om.T, "(20)": Xi + Ga + Ga.T}
    for i in range(C2cl_s.shape[0]):
        row = C2cl_s[i:i + 1] @ Xb
        out[f"(21) row {i + 1}"] = np.block([[Ps, row.T], [row, np.array([[1.0 / r]])]])
    return out


def rebuild_gkyp(Acl, B1, C1cl, P, Q, gamma2, band_rad) -> np.ndarray:
    """GKYP lemma, seed 001 eq. (8): ``Phi^H Xi Phi`` (complex Hermitian, must be < 0).

    ``Phi = [[Abar, B1], [I, 0], [C1bar, 0], [0, I]]``, ``Xi = diag(f(x)P + psi(x)Q, I, -g I)``.
    """
    n, nw, p1 = Acl.shape[0], B1.shape[1], C1cl.shape[0]
    Phi = np.block([[Acl, B1], [np.eye(n), np.zeros((n, nw))], [C1cl, np.zeros((p1, nw))],
                    [np.zeros((nw, n)), np.eye(nw)]])
    Xi = sla.block_diag(_gkyp_theta(P, Q, *band_rad), np.eye(p1), -gamma2 * np.eye(nw))
    return Phi.conj().T @ Xi @ Phi


def rebuild_ff(Acl, B1, C1cl, P, Q, gamma2, band_rad) -> dict:
    """LMIs of a GKYP-certified finite-frequency design: eq. (8) and ``Q > 0``."""
    return {"(8) GKYP": rebuild_gkyp(Acl, B1, C1cl, P, Q, gamma2, band_rad), "Q > 0": -Q}


def bump_road(t: np.ndarray, h: float = 0.05, L: float = 5.0, V: float = 25.0,
              t_end: float = 5.0) -> tuple:
    """Seed 001 eq. (35): ``z_r = h/2 (1 - cos(2 pi V t / L))`` for ``0 <= t <= t_end``.

    Parameters
    ----------
    t : ndarray
        Time grid (s).
    h, L, V : float
        Bump height (m), length (m), speed (m/s).
    t_end : float
        End of the excitation: 5 s as printed (a train of 25 bumps) or ``L / V`` (one bump).

    Returns
    -------
    (z_r, dz_r) : tuple of ndarray
    """
    on = (t >= 0) & (t <= t_end)
    om = 2 * np.pi * V / L
    return (np.where(on, h / 2 * (1 - np.cos(om * t)), 0.0),
            np.where(on, h / 2 * om * np.sin(om * t), 0.0))


def _markov(Ad, Bd, Cd, N):
    """Markov parameters ``Cd Ad^i Bd``, ``i = 0..N-1`` (shape ``(N, p)``, single input).

    The powers ``Ad^i Bd`` are built by doubling (``[M, Ad^k M]``, then ``Ad^k -> Ad^2k``):
    about ``log2 N`` batched products instead of a Python loop over the time steps.
    """
    M = Bd[None, :, :]
    P = Ad
    while M.shape[0] < N:
        M = np.concatenate([M, P @ M], axis=0)
        P = P @ P
    return (Cd @ M[:N])[:, :, 0]


def foh_response(A, B, C, dt: float, w: np.ndarray) -> np.ndarray:
    """Response from rest of ``dx/dt = A x + B w``, ``y = C x`` to a sampled scalar input.

    Exact first-order-hold discretization (``scipy.signal.cont2discrete(method="foh")``, the
    input linear between samples), evaluated as the convolution
    ``y_k = Dd w_k + sum_{j<k} Cd Ad^(k-1-j) Bd w_j`` of the input with the Markov parameters:
    the ``scipy.signal.dlsim`` recurrence summed in another order, so the same numbers to
    round-off (test ``test_foh_response_matches_dlsim``) without a Python loop over the steps.
    Direct convolution up to 4096 samples, FFT convolution above.

    Parameters
    ----------
    A, B, C : ndarray
        Continuous-time system (``B`` with one column), no feedthrough.
    dt : float
        Sample time (s).
    w : ndarray
        Input samples ``w(k dt)``, ``k = 0..N-1``.

    Returns
    -------
    ndarray
        Output samples, shape ``(N, C.shape[0])``.
    """
    w = np.asarray(w, dtype=float).ravel()
    N = w.size
    d = sig.cont2discrete((A, B, C, np.zeros((C.shape[0], 1))), dt, method="foh")
    y = w[:, None] * d[3][:, 0][None, :]
    if N < 2:
        return y
    h = _markov(d[0], d[1], d[2], N - 1)
    conv = np.convolve if N <= 4096 else sig.fftconvolve
    for r in range(y.shape[1]):
        y[1:, r] += conv(h[:, r], w)[:N - 1]
    return y


def bump_response(plant, Kx: np.ndarray, t_end: float = 5.0, t_stop: float | None = None,
                  dt: float = 1e-4, h: float = 0.05, L: float = 5.0, V: float = 25.0) -> dict:
    """Closed-loop response to the bump of eq. (35), exact first-order-hold discretization.

    Simulated with :func:`foh_response` (the ``dlsim`` recurrence evaluated as a convolution).

    Parameters
    ----------
    plant : LTIPlant
    Kx : ndarray
        Normalized gain on the state (``u / u_max = Kx x``).
    t_end : float
        Excitation end (see :func:`bump_road`).
    t_stop : float, optional
        Simulation end (default ``t_end + 1``).
    dt : float
    h, L, V : float
        Bump height (m), length (m) and speed (m/s) of :func:`bump_road`.

    Returns
    -------
    dict
        Peaks of ``|travel| / z_max``, ``|k_u (z_u - z_r)| / ((m_s + m_u) g)``, ``|u|`` (N) and
        ``|body acc|`` (m/s^2), and the time series.
    """
    t_stop = t_end + 1.0 if t_stop is None else t_stop
    t = np.arange(0.0, t_stop + dt / 2, dt)
    _, w = bump_road(t, h=h, L=L, V=V, t_end=t_end)
    Acl = plant.A + plant.B @ Kx
    Cout = np.vstack([plant.C2[:2], Kx, plant.C1 + plant.D1 @ Kx])
    yout = foh_response(Acl, plant.B1, Cout, dt, w)
    u_max = plant.u_scale
    return {"travel_ratio": float(np.max(np.abs(yout[:, 0]))),
            "tyre_load_ratio": float(np.max(np.abs(yout[:, 1]))),
            "u_peak_N": float(np.max(np.abs(yout[:, 2])) * u_max),
            "body_acc_peak": float(np.max(np.abs(yout[:, 3]))),
            "t": t, "y": yout}


def h2_rms(plant, Kx: np.ndarray, road_class: str, V: float = 25.0, n0: float = 0.1) -> float:
    """Stationary RMS body acceleration on an ISO 8608 road from the H2 norm (Lyapunov).

    White road velocity ``dz_r`` with two-sided intensity ``(2 pi n0)^2 G_d(n0) V``.
    """
    Acl = plant.A + plant.B @ Kx
    Ccl = plant.C1 + plant.D1 @ Kx
    W = sla.solve_continuous_lyapunov(Acl, -plant.B1 @ plant.B1.T)
    return float(2 * np.pi * n0 * np.sqrt(ISO8608_GD[road_class] * V)
                 * np.sqrt((Ccl @ W @ Ccl.T)[0, 0]))


def random_road_rms(plant, Kx: np.ndarray, road_class: str, V: float = 25.0, T: float = 10.0,
                    dt: float = 1e-3, seed: int = 1, n0: float = 0.1) -> float:
    """RMS body acceleration over ``T`` seconds of a simulated ISO 8608 white-velocity road.

    Parameters
    ----------
    plant : LTIPlant
    Kx : ndarray
    road_class : {"A", "B", "C", "D", "E"}
    V, T, dt : float
        Speed (m/s; seed 001: 25), duration (s; seed 001: 10) and step.
    seed : int
        Random seed (the same seed gives the same normalized road for every class).
    n0 : float
        Reference spatial frequency (cycle/m).

    Returns
    -------
    float
    """
    if road_class not in ISO8608_GD:
        raise ValueError(f"road_class = {road_class!r}: expected one of {sorted(ISO8608_GD)}")
    rng = np.random.default_rng(seed)
    t = np.arange(0.0, T, dt)
    w = 2 * np.pi * n0 * np.sqrt(ISO8608_GD[road_class] * V) * rng.standard_normal(t.size) / np.sqrt(dt)
    Acl = plant.A + plant.B @ Kx
    Ccl = plant.C1 + plant.D1 @ Kx
    sysd = sig.cont2discrete((Acl, plant.B1, Ccl, np.zeros((1, 1))), dt, method="zoh")
    _, y, _ = sig.dlsim((sysd[0], sysd[1], sysd[2], sysd[3], dt), w[:, None], t)
    return float(np.sqrt(np.mean(y[:, 0] ** 2)))
