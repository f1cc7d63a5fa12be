"""Seed 001 designs (Wang, Chen, Yu 2017): full- and finite-frequency H-infinity control of the
quarter car, state feedback and static output feedback (SOF) on ``y = [z_s - z_u, dz_s, dz_u]``.

``DESIGNS`` maps a design name to ``callable(solver="CLARABEL") -> DesignResult``:

* ``seed001_full_sf``   -- full-frequency state feedback: eqs. (29)-(30) with ``Kbar = K Xbar``.
* ``seed001_full_sof``  -- Theorem 3 (eqs. (29)-(30), change of variables (22)), L from eq. (27)
  applied to the ``seed001_full_sf`` solution.
* ``seed001_cor1_sf``   -- Corollary 1 (eqs. (19)-(21)) at the paper's parameters, with (20)
  reconstructed from the GKYP lemma (docs/seed001.md). Theorem 2 (the SOF version, steps
  (26)-(28)) is attempted and its outcome recorded in ``extra`` (it does not solve).
* ``seed001_ff_sof`` / ``seed001_ff_sf`` -- the project's finite-frequency designs that truly
  shape 4-8 Hz: the gain minimizes the 4-8 Hz peak gain under the bump constraints (direct
  search over the 3 SOF / 4 SF gains, from the full-frequency gain), and the band bound is then
  certified by the GKYP lemma (eq. (8)) solved as an LMI in ``(P, Q, gamma^2)``.
  See docs/seed001.md for why the paper's Theorem 2 cannot shape the band.

Gains are returned in physical units (N per unit of y, ``K_phys = u_max K_paper``); the
normalized gains and the comparison with the published ones are in ``DesignResult.extra``.
"""
from __future__ import annotations

import time

import numpy as np
import scipy.optimize as sopt

from synthesis.bumps import BUMP_SPEED, seed001_bump
from synthesis import certificate as cert
from synthesis import seed001_check as ck
from synthesis import seed001_solve as so
from synthesis.plant import PAPER_MEASUREMENTS, measured_indices, plant_record, quarter_car
from synthesis.result import DesignResult

#: error raised when an SDP does not return an optimal solution (caught by the CLI)
SynthesisError = so.SolverFailure

__all__ = ["DESIGNS", "SynthesisError", "PAPER", "K_F_PUBLISHED", "K_E_PUBLISHED", "certify", "band_peak",
           "lmi_check", "closed_loop_figures", "closed_loop_checks", "bump_figures", "bump_check",
           "LMI_FRACTION", "COV_TOL", "CONSISTENCY_RTOL", "GAIN_RTOL", "BUMP_LIMIT", "BAND_NPTS",
           "design_full_sf", "design_full_sof", "design_cor1_sf", "design_ff_sof", "design_ff_sf",
           "bump_defaults", "BUMP_SPEED"]

#: Seed 001 sec. 3 design parameters
PAPER = {"band_hz": (4.0, 8.0), "r": 0.3, "eta": 150.0, "a1": 1e-5, "b1": 1.8, "c1": 3.233,
         "a2": 1.0, "b2": 1.0, "r_full": 0.16, "gamma2_full_text": 79.0}
#: published normalized SOF gains (seed 001 sec. 3), on y = [z_s - z_u, dz_s, dz_u]
K_F_PUBLISHED = np.array([[6.6637, -1.5567, -0.3490]])
K_E_PUBLISHED = np.array([[10.1687, -0.3729, -0.4594]])

FULL_BAND_RAD = np.logspace(-2, 4, 20000)          # dense sweep, rad/s
BAND_NPTS = 2001                                   # design-band sweep points (band_peak)
LIMIT_MARGIN = 0.9                                 # ff search keeps bump peaks <= 0.9 * limit
HINF_CAP = 1.25                                    # ff search: full-band peak <= 1.25 x Theorem 3

# Thresholds of the certificate checks, each stated once (docs/certificate.md: what each check
# guarantees and the test in tests/test_certificate_checks.py that makes it fail).
#: lmi_rebuild_definite: margin of every rebuilt LMI >= LMI_FRACTION x the imposed margin so.EPS
LMI_FRACTION = 0.5
#: change_of_variables: max |Kbar - K C Xbar| <= COV_TOL
COV_TOL = 1e-6
#: hinf_consistency: dense-sweep peak <= Hamiltonian peak (1 + CONSISTENCY_RTOL)
CONSISTENCY_RTOL = 1e-5
#: gain_full_band, gain_design_band: peak <= gamma (1 + GAIN_RTOL)
GAIN_RTOL = 1e-6
#: bump_constraints: |travel|/z_max <= BUMP_LIMIT, tyre load ratio < BUMP_LIMIT, |u| <= BUMP_LIMIT u_max
BUMP_LIMIT = 1.0

#: eq. (35) bump of the certificate from the Road declaration (h, L, count; V = BUMP_SPEED)
bump_defaults = seed001_bump


def band_peak(plant, Kx, band_hz=(4.0, 8.0), npts: int = BAND_NPTS) -> float:
    """Peak gain ``dz_r -> body acceleration`` of the closed loop over a band (dense sweep).

    Parameters
    ----------
    plant : LTIPlant
    Kx : ndarray
        Normalized gain on the state.
    band_hz : (float, float)
    npts : int

    Returns
    -------
    float
    """
    w = 2 * np.pi * np.linspace(band_hz[0], band_hz[1], npts)
    peak, _ = cert.peak_gain_sweep(plant.A + plant.B @ Kx, plant.B1, plant.C1 + plant.D1 @ Kx,
                                   np.zeros((1, 1)), w)
    return peak


def _scaled_cl(sp, plant, Kx):
    Si = np.linalg.inv(sp.S)
    return (Si @ (plant.A + plant.B @ Kx) @ sp.S, (plant.C1 + plant.D1 @ Kx) @ sp.S,
            (plant.C2 + plant.D2 @ Kx) @ sp.S)


def lmi_check(c, lmis: dict):
    """Record ``lmi_rebuild_definite``: every numpy rebuild definite with margin.

    Parameters
    ----------
    c : Certificate
    lmis : dict
        ``{label: (matrix, sense)}``, sense ``"<0"`` or ``">0"``; an empty dict fails (no LMI
        was checked).
    """
    worst = {}
    for label, (M, sense) in lmis.items():
        Mh = 0.5 * (M + M.conj().T)
        ev = np.linalg.eigvalsh(Mh)
        worst[label] = float(ev[-1]) if sense == "<0" else float(-ev[0])
    tol = -LMI_FRACTION * so.EPS
    c.add("lmi_rebuild_definite", bool(worst) and all(v <= tol for v in worst.values()),
          f"numpy rebuilds definite with margin: max over LMIs of lambda_max(M) (M<0) or "
          f"-lambda_min(M) (M>0) <= {tol:g} (half the imposed margin {so.EPS:g})",
          worst_by_lmi=worst)


def closed_loop_figures(plant, Kx, band_hz=(4.0, 8.0)) -> dict:
    """Poles, Hamiltonian and swept full-band peaks, and the design-band peak of the closed loop.

    Parameters
    ----------
    plant : LTIPlant
    Kx : ndarray
        Normalized gain on the state.
    band_hz : (float, float)

    Returns
    -------
    dict
        :func:`synthesis.certificate.closed_loop_figures` (sweep on :data:`FULL_BAND_RAD`)
        plus ``poles`` and ``band_peak`` (:func:`band_peak`, :data:`BAND_NPTS` points).
    """
    A, C1 = plant.A + plant.B @ Kx, plant.C1 + plant.D1 @ Kx
    figs = cert.closed_loop_figures(A, plant.B1, C1, np.zeros((1, 1)), FULL_BAND_RAD)
    figs["poles"] = np.linalg.eigvals(A)
    figs["band_peak"] = band_peak(plant, Kx, band_hz, BAND_NPTS)
    return figs


def closed_loop_checks(c, figs: dict, gamma: float, kind: str, band_hz=(4.0, 8.0)):
    """Judge the closed-loop figures: Hurwitz, the two algorithms agree, the gain bound(s).

    Parameters
    ----------
    c : Certificate
    figs : dict
        :func:`closed_loop_figures`.
    gamma : float
    kind : {"full", "band"}
        ``"full"`` also gates the full-frequency H-inf norm on ``gamma``.
    band_hz : (float, float)
    """
    ev = figs["poles"]
    c.add("closed_loop_hurwitz", figs["max_real_part"] < -cert.HURWITZ_MARGIN,
          "max real part of closed-loop poles < 0", max_real_part=figs["max_real_part"],
          poles_real=ev.real, poles_imag=ev.imag)
    hinf, sweep, bpk = figs["hinf"], figs["sweep"], figs["band_peak"]
    c.add("hinf_consistency", sweep <= hinf * (1 + CONSISTENCY_RTOL),
          "dense sweep peak <= Hamiltonian-bisection peak (two algorithms agree)",
          hinf=hinf, omega_hinf=figs["omega_hinf"], sweep=sweep, omega_sweep=figs["omega_sweep"])
    if kind == "full":
        c.add("gain_full_band", hinf <= gamma * (1 + GAIN_RTOL), "H-inf norm (Hamiltonian) <= gamma",
              hinf=hinf, gamma=gamma)
    c.add("gain_design_band", bpk <= gamma * (1 + GAIN_RTOL),
          f"peak over {band_hz[0]:g}-{band_hz[1]:g} Hz (sweep, {BAND_NPTS} points) <= gamma",
          band_peak=bpk, gamma=gamma)


def bump_figures(plant, Kx, bump: dict) -> dict:
    """Peaks of the eq. (35) bump responses: the train and the single bump (exact FOH).

    Parameters
    ----------
    plant : LTIPlant
    Kx : ndarray
    bump : dict
        ``h``, ``L`` (m), ``V`` (m/s), ``count`` (:func:`bump_defaults`).

    Returns
    -------
    dict
        ``{"train_5s": {...}, "single_bump": {...}}`` with ``travel_ratio``,
        ``tyre_load_ratio``, ``u_peak_N``, ``body_acc_peak``.
    """
    sims = {}
    t_one = bump["L"] / bump["V"]
    for label, t_end in (("train_5s", bump["count"] * t_one), ("single_bump", t_one)):
        b = ck.bump_response(plant, Kx, t_end=t_end, h=bump["h"], L=bump["L"], V=bump["V"])
        sims[label] = {k: b[k] for k in ("travel_ratio", "tyre_load_ratio", "u_peak_N",
                                         "body_acc_peak")}
    return sims


def bump_check(c, sims: dict, u_max: float, bump: dict):
    """Record ``bump_constraints``: travel ratio <= 1, tyre load ratio < 1, |u| <= u_max.

    Parameters
    ----------
    c : Certificate
    sims : dict
        :func:`bump_figures`.
    u_max : float
        Actuator limit (N), ``plant.u_scale``.
    bump : dict
        The bump simulated (for the record).
    """
    okb = all(s["travel_ratio"] <= BUMP_LIMIT and s["tyre_load_ratio"] < BUMP_LIMIT
              and s["u_peak_N"] <= BUMP_LIMIT * u_max for s in sims.values())
    c.add("bump_constraints", okb,
          f"eq. (35) bump (h={bump['h']:g} m, L={bump['L']:g} m, V={bump['V']:g} m/s; train of "
          f"{bump['count']:d} and single bump), exact FOH at 1e-4 s: |travel|/z_max <= 1, tyre "
          "load ratio < 1, |u| <= u_max", **sims)


def certify(name: str, plant, K_norm, sof: bool, gamma: float, kind: str, lmis: dict,
            band_hz=(4.0, 8.0), status: str = "optimal", identities: dict | None = None,
            bump: dict | None = None) -> dict:
    """Independent certificate of a seed 001 design; raises ``CertificateError`` on failure.

    Checks and their thresholds: docs/certificate.md.

    Parameters
    ----------
    name : str
    plant : LTIPlant
    K_norm : ndarray
        Normalized gain (on y for SOF, on x for state feedback).
    sof : bool
    gamma : float
        Claimed bound: on the full-frequency H-inf norm (``kind="full"``) or on the band peak
        (``kind="band"``).
    kind : {"full", "band"}
    lmis : dict
        ``{label: (matrix, sense)}`` numpy rebuilds, sense ``"<0"`` or ``">0"``.
    band_hz : (float, float)
    status : str
        Solver status of the synthesis/analysis problem.
    identities : dict, optional
        ``{label: residual}`` of algebraic identities of the change of variables (must be tiny).
    bump : dict, optional
        Eq. (35) bump of the simulated checks, ``h``, ``L`` (m), ``V`` (m/s), ``count``
        (default :func:`bump_defaults`).

    Returns
    -------
    dict
        ``Certificate.as_dict()``.
    """
    c = cert.Certificate(name)
    c.add("solver_status", status == "optimal", f"solver status '{status}'", status=status)
    lmi_check(c, lmis)
    if identities:
        c.add("change_of_variables", all(v <= COV_TOL for v in identities.values()),
              f"max |Kbar - K C Xbar| (eq. (22)) <= {COV_TOL:g}", **identities)
    Kx = ck.closed_loop(plant, K_norm, sof)["Kx"]
    closed_loop_checks(c, closed_loop_figures(plant, Kx, band_hz), gamma, kind, band_hz)
    bp = bump_defaults() if bump is None else bump
    bump_check(c, bump_figures(plant, Kx, bp), plant.u_scale, bp)
    c.raise_if_failed()
    return c.as_dict()


def _phys(K_norm, u_max):
    return u_max * np.asarray(K_norm)


def _ctrl_params(K_phys):
    return {f"K[1,{j + 1}]": float(K_phys[0, j]) for j in range(K_phys.shape[1])}


def _sf_params(K_phys):
    """State feedback: ``K[1,1..4]`` on the Controller's ``y[1..4]`` wired to QuarterCar ``x``."""
    return _ctrl_params(K_phys)


def _result(name, plant, K_norm, sof, gamma, method, params, certificate, solver, extra):
    u_max = plant.u_scale
    Kp = _phys(K_norm, u_max)
    extra = dict(extra)
    extra["K_normalized"] = np.asarray(K_norm).tolist()
    extra["u_max_N"] = u_max
    states = ("z_s - z_u", "dz_s", "z_u - z_r", "dz_u")
    extra["measurement"] = (
        f"y = [{', '.join(states[i] for i in measured_indices(plant.measurement_names))}] "
        "(QuarterCar "
        f"{', '.join(plant.measurement_names)})" if sof
        else "y = x = [z_s - z_u, dz_s, z_u - z_r, dz_u] (QuarterCar x[1..4])")
    return DesignResult(name=name, paper="001", K=Kp, gamma=float(gamma), method=method,
                        design_parameters=params, certificate=certificate, solver=solver,
                        controller_parameters=_ctrl_params(Kp) if sof else _sf_params(Kp),
                        extra=extra, plant=plant_record(plant))


def _compare(K_norm, K_pub, plant):
    """Our normalized gain beside the paper's published one, or None when they are not
    comparable: another choice of measurements than the paper's y = [x[1], x[2], x[4]] (a
    gain of another shape or meaning: a user's spec), or another car."""
    K = np.asarray(K_norm)
    paper = quarter_car()
    same_car = all(np.isclose(plant.params[k], v, rtol=1e-12, atol=0.0)
                   for k, v in paper.params.items() if k in plant.params)
    if K.shape != K_pub.shape or tuple(plant.measurement_names) != PAPER_MEASUREMENTS or not same_car:
        return None
    d = (K - K_pub) / np.abs(K_pub)
    return {"published": K_pub.tolist(), "ours": K.tolist(), "relative_difference": d.tolist()}


# ---------------------------------------------------------------------------------------------
def _full_sf_raw(plant, solver, r=PAPER["r_full"]):
    return so.solve_full(plant, sof=False, r=r, solver=solver)


def _thm3_lmis(plant, raw, K_norm, sof, r=PAPER["r_full"]):
    sp = raw.sp
    Acl_s, C1s, C2s = _scaled_cl(sp, plant, ck.closed_loop(plant, K_norm, sof)["Kx"])
    M = ck.rebuild_thm3(sp.S, Acl_s, sp.B1, C1s, C2s, raw.values["Xbar"], raw.gamma2, r)
    out = {k: (v, "<0" if k == "(29)" else ">0") for k, v in M.items()}
    out["Xbar > 0"] = (raw.values["Xbar"], ">0")
    return out


def _cov_residual(plant, raw, K_norm, sof):
    """``max |Kbar - K C Xbar|``: the change of variables (22) reproduces the gain."""
    Kx_s = ck.closed_loop(plant, K_norm, sof)["Kx"] @ raw.sp.S
    syn = raw.values["synthesis"]
    return {"Kbar_minus_KCXbar": float(np.abs(syn["Kbar"] - Kx_s @ syn["Xbar"]).max())}


def design_full_sf(solver: str = "CLARABEL", plant=None, r: float = PAPER["r_full"],
                   name: str = "seed001_full_sf", bump: dict | None = None) -> DesignResult:
    """Full-frequency state feedback, eqs. (29)-(30) with ``Kbar = K Xbar``, r = 0.16.

    Parameters
    ----------
    solver : str
    r : float
        Constraint parameter of eq. (30).
    plant : LTIPlant, optional
        Quarter car (default ``quarter_car()``: seed 001 Table 1, u_max = 1500 N).
    name : str
        Design name (gains file and controller FMU).
    bump : dict, optional
        Eq. (35) bump of the certificate (default :func:`bump_defaults`).

    Returns
    -------
    DesignResult
    """
    plant = plant or quarter_car()
    raw = _full_sf_raw(plant, solver, r)
    gamma = float(np.sqrt(raw.gamma2))
    c = certify(name, plant, raw.K, False, gamma, "full", _thm3_lmis(plant, raw, raw.K, False, r),
                status=raw.status, identities=_cov_residual(plant, raw, raw.K, False), bump=bump)
    return _result(name, plant, raw.K, False, gamma,
                   "min gamma^2 s.t. seed 001 (29)-(30) with Kbar = K X (state feedback)",
                   {"r": r, "margin": so.EPS, "bump": bump or bump_defaults()}, c, raw.solver,
                   {"gamma2": raw.gamma2, "state": "x = [z_s-z_u, dz_s, z_u-z_r, dz_u]"})


def design_full_sof(solver: str = "CLARABEL", plant=None, r: float = PAPER["r_full"],
                    name: str = "seed001_full_sof", bump: dict | None = None) -> DesignResult:
    """Theorem 3 (eqs. (29)-(30) with (22)), L from eq. (27) on the full-frequency SF solution.

    The output feedback acts on ``y = plant.C x`` (``quarter_car(measured=...)``); parameters
    and return value as :func:`design_full_sf`.
    """
    plant = plant or quarter_car()
    sf = _full_sf_raw(plant, solver, r)
    L = so.l_from_state_feedback(sf.sp, sf.values["synthesis"]["Xbar"])
    raw = so.solve_full(plant, sof=True, r=r, L=L, solver=solver)
    gamma = float(np.sqrt(raw.gamma2))
    c = certify(name, plant, raw.K, True, gamma, "full", _thm3_lmis(plant, raw, raw.K, True, r),
                status=raw.status, identities=_cov_residual(plant, raw, raw.K, True), bump=bump)
    attempt_L0 = {}
    try:
        r0 = so.solve_full(plant, sof=True, r=r, L=None, solver=solver)
        attempt_L0 = {"status": r0.status, "gamma2": r0.gamma2, "K": r0.K.tolist()}
    except so.SolverFailure as e:
        attempt_L0 = {"status": "failed", "message": str(e)}
    inv = float(plant.params["k_u"] / plant.params["m_s"]
                / np.sqrt(plant.params["k_u"] / plant.params["m_u"]))
    return _result(name, plant, raw.K, True, gamma,
                   "Theorem 3: min gamma^2 s.t. (29)-(30), X = N X_N N^T + R X_R R^T, "
                   "Kbar = Y_R R^T, R = C^+ + N L, L from (27) on the SF solution",
                   {"r": r, "L": L.tolist(), "L_source": "eq. (27), full SF",
                    "margin": so.EPS, "bump": bump or bump_defaults()}, c, raw.solver,
                   {"gamma2": raw.gamma2, "gamma2_paper_text": PAPER["gamma2_full_text"],
                    "gamma2_invariant_point_bound": inv ** 2,
                    "K_e_comparison": _compare(raw.K, K_E_PUBLISHED, plant),
                    "L_zero_attempt": attempt_L0,
                    "band_peak_4_8Hz": band_peak(plant, raw.K @ plant.C)})


def design_cor1_sf(solver: str = "CLARABEL", plant=None, band_hz=PAPER["band_hz"],
                   r: float = PAPER["r"], eta: float = PAPER["eta"], a1: float = PAPER["a1"],
                   b1: float = PAPER["b1"], c1: float = PAPER["c1"], a2: float = PAPER["a2"],
                   b2: float = PAPER["b2"], name: str = "seed001_cor1_sf",
                   bump: dict | None = None) -> DesignResult:
    """Corollary 1 at the paper's parameters (seed 001 sec. 3 defaults).

    Theorem 2 (the SOF version, steps (26)-(28)) does not solve (docs/seed001.md,
    ``docs/scripts/seed001_paper_checks.py``).

    Parameters
    ----------
    solver : str
    band_hz : (float, float)
        Design band ``(w1, w2)`` in Hz.
    r, eta, a1, b1, c1, a2, b2 : float
        Seed 001 design parameters of (19)-(21).
    plant, name, bump
        As in :func:`design_full_sf`.

    Returns
    -------
    DesignResult
    """
    plant = plant or quarter_car()
    band_hz = (float(band_hz[0]), float(band_hz[1]))
    pars = {"r": r, "eta": eta, "a1": a1, "b1": b1, "c1": c1, "a2": a2, "b2": b2}
    raw = so.solve_finite(plant, sof=False, variant="paper", band_hz=band_hz,
                          solver=solver, **pars)
    gamma = float(np.sqrt(raw.gamma2))
    sp = raw.sp
    Acl_s, C1s, C2s = _scaled_cl(sp, plant, raw.K)
    w = tuple(2 * np.pi * f for f in band_hz)
    M = ck.rebuild_cor1(Acl_s, sp.B1, C1s, C2s, raw.values, raw.gamma2, w, pars)
    lmis = {k: (v, ">0" if k.startswith("(21)") else "<0") for k, v in M.items()}
    lmis.update({"Xbar > 0": (raw.values["Xbar"], ">0"), "Ps_bar > 0": (raw.values["Ps_bar"], ">0"),
                 "Q_bar > 0": (raw.values["Q_bar"], ">0")})
    c = certify(name, plant, raw.K, False, gamma, "band", lmis, band_hz, status=raw.status,
                identities=_cov_residual(plant, raw, raw.K, False), bump=bump)
    return _result(name, plant, raw.K, False, gamma,
                   "Corollary 1: min gamma s.t. (19)-(21) (GKYP (20) reconstructed, real embedding)",
                   dict(pars, band_hz=list(band_hz), margin=so.EPS, bump=bump or bump_defaults()),
                   c, raw.solver,
                   {"gamma2": raw.gamma2,
                    "theorem2_and_band_dependence": "python docs/scripts/seed001_paper_checks.py",
                    "hinf": c["checks"]["hinf_consistency"]["hinf"],
                    "band_peak_4_8Hz": c["checks"]["gain_design_band"]["band_peak"]})


# ---------------------------------------------------------------------------------------------
def _fast_constraints(plant, Kx, dt=2e-3, t_stop=1.6, bump=None):
    """Peaks of the constraint ratios over the first 1.6 s of the bump train (FOH at dt).

    Simulated with :func:`synthesis.seed001_check.foh_response` (exact FOH discretization,
    evaluated as a convolution with the Markov parameters instead of ``dlsim``'s Python loop:
    same values to round-off, relative 2e-15 over 200 random stable gains, about 8x faster).
    """
    bp = bump_defaults() if bump is None else bump
    t = np.arange(0.0, t_stop, dt)
    _, w = ck.bump_road(t, h=bp["h"], L=bp["L"], V=bp["V"], t_end=bp["count"] * bp["L"] / bp["V"])
    Acl = plant.A + plant.B @ Kx
    Cout = np.vstack([plant.C2[:2], Kx])
    y = ck.foh_response(Acl, plant.B1, Cout, dt, w)
    # the train is a sinusoid (5 Hz in seed 001): add its steady-state amplitude (covers t > t_stop)
    om = 2 * np.pi * bp["V"] / bp["L"]
    G = Cout @ np.linalg.solve(1j * om * np.eye(4) - Acl, plant.B1)
    ss = np.abs(G[:, 0]) * bp["h"] / 2 * om
    return np.maximum(np.max(np.abs(y), axis=0), ss)


def _ff_search(plant, k0, sof, band_hz, hinf_cap, limit_margin=LIMIT_MARGIN, bump=None):
    """Minimize the band peak over the gain under the bump constraints (Nelder-Mead).

    Penalties: closed-loop poles with real part > -0.5, bump peaks above ``limit_margin`` of
    their limits (:func:`_fast_constraints`), full-band peak (0.1-100 Hz) above ``hinf_cap``.
    """
    w = 2 * np.pi * np.linspace(band_hz[0], band_hz[1], 161)
    wf = 2 * np.pi * np.logspace(-1, 2, 400)

    def peak(Kx, ws):
        G = (plant.C1 + plant.D1 @ Kx) @ np.linalg.solve(
            1j * ws[:, None, None] * np.eye(4) - (plant.A + plant.B @ Kx), plant.B1)
        return float(np.abs(G).max())

    def obj(k):
        K = k[None, :]
        Kx = K @ plant.C if sof else K
        mr = np.linalg.eigvals(plant.A + plant.B @ Kx).real.max()
        if mr > -0.5:
            return 1e3 + mr
        y = _fast_constraints(plant, Kx, bump=bump)
        pen = float(np.sum(np.maximum(0.0, y - limit_margin) ** 2))
        pen += max(0.0, peak(Kx, wf) / hinf_cap - 1.0) ** 2
        return peak(Kx, w) + 1e3 * pen

    res = sopt.minimize(obj, np.asarray(k0, float).ravel(), method="Nelder-Mead",
                        options={"xatol": 1e-3, "fatol": 1e-4, "maxiter": 600})
    return res.x[None, :], {"nfev": int(res.nfev), "objective": float(res.fun),
                            "message": str(res.message)}


def _ff_design(name, sof, solver, plant=None, band_hz=PAPER["band_hz"],
               limit_margin=LIMIT_MARGIN, hinf_cap=HINF_CAP, r_full=PAPER["r_full"], bump=None):
    plant = plant or quarter_car()
    band = (float(band_hz[0]), float(band_hz[1]))
    bump = bump or bump_defaults()   # read once: the search evaluates it thousands of times
    t0 = time.perf_counter()
    # the full-frequency solutions are only the start of the search and the reference of the
    # band comparison: synthesis only (their fixed-gain analysis LMIs are not needed), and the
    # state-feedback one is solved once (it gives L for Theorem 3 and the full SF gain)
    sf_raw = so.solve_full(plant, sof=False, r=r_full, solver=solver, analyze=False)
    thm3 = design_full_sof_raw(plant, solver, sf=sf_raw, analyze=False, r=r_full)
    cap = hinf_cap * float(np.sqrt(thm3.gamma2))
    K, info = _ff_search(plant, thm3.K, True, band, cap, limit_margin, bump)
    if not sof:   # state feedback contains SOF: continue from the SOF optimum (0 on z_u - z_r)
        K, info2 = _ff_search(plant, K @ plant.C, False, band, cap, limit_margin, bump)
        info["nfev"] += info2["nfev"]
        info["objective"] = info2["objective"]
    t_search = time.perf_counter() - t0
    sp = so.lm.scaled(plant)
    Kx = ck.closed_loop(plant, K, sof)["Kx"]
    Acl_s, C1s, _ = _scaled_cl(sp, plant, Kx)
    hint = band_peak(plant, Kx, band) ** 2
    g2, vals, sinfo = so.solve_gkyp_bound(sp, Acl_s, C1s, band, so.ANALYSIS_SOLVER,
                                          gamma2_hint=hint)
    gamma = float(np.sqrt(g2))
    w = tuple(2 * np.pi * f for f in band)
    M = ck.rebuild_ff(Acl_s, sp.B1, C1s, vals["P"], vals["Q"], g2, w)
    lmis = {k: (v, "<0") for k, v in M.items()}
    c = certify(name, plant, K, sof, gamma, "band", lmis, band, status=sinfo["status"], bump=bump)
    full = thm3 if sof else sf_raw
    full_band = band_peak(plant, ck.closed_loop(plant, full.K, sof)["Kx"], band)
    ours = c["checks"]["gain_design_band"]["band_peak"]
    extra = {"search": dict(info, start="Theorem 3 SOF gain (then the ff SOF gain for SF)", time_s=t_search,
                            limit_margin=limit_margin, full_band_cap=cap),
             "gkyp_gamma2": g2, "band_peak_4_8Hz": ours, "full_frequency_band_peak_4_8Hz": full_band,
             "reduction_dB": float(20 * np.log10(full_band / ours)),
             "reduction_percent": float(100 * (1 - ours / full_band)),
             "hinf": c["checks"]["hinf_consistency"]["hinf"]}
    if sof:
        extra["K_f_comparison"] = _compare(K, K_F_PUBLISHED, plant)
    method = ("direct search of the %s gain minimizing the %g-%g Hz peak under the eq. (35) bump "
              "constraints (<= %.1f of each limit) and a full-band cap (%.2f x Theorem 3 gamma), "
              "band bound certified by the GKYP lemma (eq. (8), LMI in P, Q, gamma^2)"
              % ("SOF" if sof else "SF", band[0], band[1], limit_margin, hinf_cap))
    return _result(name, plant, K, sof, gamma, method,
                   {"band_hz": list(band), "limit_margin": limit_margin, "hinf_cap": hinf_cap,
                    "r_full": r_full, "margin": so.EPS, "gkyp_backoff": so.GKYP_BACKOFF,
                    "bump": bump}, c, sinfo, extra)


def design_full_sof_raw(plant, solver, sf=None, analyze: bool = True, r: float = PAPER["r_full"]):
    """Raw Theorem 3 solution (no certificate), used as the start of the ff search.

    Parameters
    ----------
    plant : LTIPlant
    solver : str
    sf : RawSolution, optional
        Full-frequency state-feedback solution giving L (eq. (27)); solved here when None.
    analyze : bool
        Passed to :func:`synthesis.seed001_solve.solve_full` (False: synthesis LMIs only).
    r : float
        Constraint parameter of eq. (30).

    Returns
    -------
    RawSolution
    """
    sf = _full_sf_raw(plant, solver, r) if sf is None else sf
    L = so.l_from_state_feedback(sf.sp, sf.values["synthesis"]["Xbar"])
    return so.solve_full(plant, sof=True, r=r, L=L, solver=solver, analyze=analyze)


_FF_DOC = """Finite-frequency (default 4-8 Hz) {what}, GKYP-certified (see module docstring).

    Parameters
    ----------
    solver : str
    plant : LTIPlant, optional
        Quarter car (default ``quarter_car()``: seed 001 Table 1, u_max = 1500 N).
    band_hz : (float, float)
        Design band in Hz.
    limit_margin : float
        The search keeps the bump peaks below this fraction of each limit.
    hinf_cap : float
        The search keeps the full-band peak below this factor of the Theorem 3 gamma.
    r_full : float
        Eq. (30) parameter of the full-frequency designs the search starts from.
    name : str
        Design name (gains file and controller FMU).
    bump : dict, optional
        Eq. (35) bump of the search and the certificate (default :func:`bump_defaults`).

    Returns
    -------
    DesignResult
    """


def design_ff_sof(solver: str = "CLARABEL", plant=None, band_hz=PAPER["band_hz"],
                  limit_margin: float = LIMIT_MARGIN, hinf_cap: float = HINF_CAP,
                  r_full: float = PAPER["r_full"], name: str = "seed001_ff_sof",
                  bump: dict | None = None) -> DesignResult:
    return _ff_design(name, True, solver, plant, band_hz, limit_margin, hinf_cap, r_full, bump)


def design_ff_sf(solver: str = "CLARABEL", plant=None, band_hz=PAPER["band_hz"],
                 limit_margin: float = LIMIT_MARGIN, hinf_cap: float = HINF_CAP,
                 r_full: float = PAPER["r_full"], name: str = "seed001_ff_sf",
                 bump: dict | None = None) -> DesignResult:
    return _ff_design(name, False, solver, plant, band_hz, limit_margin, hinf_cap, r_full, bump)


design_ff_sof.__doc__ = _FF_DOC.format(what="static output feedback")
design_ff_sf.__doc__ = _FF_DOC.format(what="state feedback")


DESIGNS = {
    "seed001_full_sf": design_full_sf,
    "seed001_full_sof": design_full_sof,
    "seed001_cor1_sf": design_cor1_sf,
    "seed001_ff_sof": design_ff_sof,
    "seed001_ff_sf": design_ff_sf,
}
