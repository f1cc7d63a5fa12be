"""Seed 000: constrained state-feedback H-infinity control of the half car, LMIs (23)-(25).

Problem (seed 000 sec. 2.2 / 3.3), state feedback ``u = K x``, ``K = N Q^-1`` (eq. 26):

* (23)  ``[[A Q + Q A' + B2 N + N' B2', B1, Q C1' + N' D1'], [B1', -g^2 I, 0],
  [C1 Q + D1 N, 0, -I]] < 0``  (bounded-real lemma: ||T_{z1 w}||_inf < g);
* (24)  per row i of the constraint output z2 = C2 x (travel/z_max, k_t (z_u - q)/G):
  ``[[-z2max_i^2 Q, sqrt(rho) (C2 Q + D2 N)_i'], [sqrt(rho) (C2 Q + D2 N)_i, -1]] < 0``,
  ``rho = g^2 w_max``;
* (25)  per actuator i (C3 = 0, D3 = I, z3max_i^2 = F_max^2): as (24) with N_i.

Decisions (documented in docs/seed000.md):

* **Convex form.** With ``g`` a variable, (23)-(25) are bilinear (``rho = g^2 w_max``). The
  congruence ``Qb = g^2 Q, Nb = g^2 N`` maps them exactly onto
  ``[[A Qb + ... , B1, (C1 Qb + D1 Nb)'], [B1', -I, 0], [C1 Qb + D1 Nb, 0, -g^2 I]] < 0`` and
  ``[[-z^2 Qb, sqrt(w_max) (C2 Qb + D2 Nb)_i'], [.., -1]] < 0``, linear in ``(Qb, Nb, g^2)``;
  ``K = Nb Qb^-1`` is the same. The solver sees this form; the certificate rebuilds the
  *published* form (23)-(25) at ``Q = Qb/g^2, N = Nb/g^2`` in numpy (:func:`published_lmis`).
* **Row by row.** ``z2max^2`` and ``z3max^2`` are printed as vectors, so (24) and (25) are
  imposed one LMI per component (|z_i| <= z_i,max each), not on the stacked vector.
* **w_max.** ``w = [dq_f, dq_r, F_vf, F_vr]`` mixes m/s and N; w is not rescaled (the paper's
  B1). ``w_max`` bounds the energy ``int w'w dt`` of the disturbance for which (24)/(25) guarantee
  the limits (the invariant-ellipsoid argument behind (24)); with e_r = 0 it is the energy of the
  road velocities in (m/s)^2 s. The GB/T bump carries 4 h^2 u / l per wheel (0.1 to 1.2 in
  the 1 s window for h = 0.06 m, l = 0.4 m), far more than any w_max for which the tyre rows are feasible
  (about 0.02: even the passive car exceeds the tyre limit on this bump).
* **Strictness and scaling.** ``M << -eps I`` with ``eps = 1e-7`` (Clarabel; 1e-4 for SCS), in
  diagonally scaled state and input coordinates (x = S x~, u = F_max u~; a congruence, the LMIs
  are equivalent).

Designs (registry :data:`DESIGNS`):

* :func:`min_gamma` -- minimum ``g`` subject to (23)-(25): the plain reading of the paper.
  Kept as a reference (``python -m synthesis.seed000``); it is *not* a deliverable design: its
  minimizer is not unique, the ones found exceed the force limit on the bump, and one of them
  makes the bump response worse than passive.
* ``seed000_hinf`` -- :func:`design_hinf`: within (23)-(25), ``g <= kappa g_min`` and the
  energy-to-peak (generalized H2) bounds of body and pitch acceleration -- the same ellipsoid
  bound (24) uses, matched to the GB/T peak-value index -- are minimized, normalized by their
  passive values; (25) is imposed with its own energy bound ``w_u``.
"""
from __future__ import annotations

import time
import warnings
from importlib import metadata

import cvxpy as cp
import numpy as np
import scipy.linalg as sla

from synthesis.bumps import SPEEDS_KMH, T_SIM, BumpError, seed000_bump
from synthesis import phase1
from synthesis.certificate import (HURWITZ_MARGIN, Certificate, CertificateError,
                                   closed_loop_figures, min_eig_margin)
from synthesis.gains import controller_parameters
from synthesis.plant import half_car, plant_record
from synthesis.result import DesignResult

__all__ = ["DESIGNS", "DesignError", "bump_defaults", "bump_inputs", "simulate_sweep",
           "sweep_metrics", "published_lmis", "solver_form_lmis", "min_gamma", "solve_hinf",
           "design_hinf", "design_min_gamma", "certify", "lmi_checks", "closed_loop_checks",
           "bump_simulations", "bump_checks", "energy_checks", "passive_peak_bounds",
           "motor_forces", "direct_search", "SOLVERS", "MARGIN", "SOLVER_FORM_FRACTION",
           "PUBLISHED_REL_MARGIN", "K_RTOL", "GAIN_TOL", "AGREE_ABOVE", "AGREE_BELOW", "HINF_TOL",
           "SWEEP_RAD", "Z2_MAX"]

DT = 1e-4
EPS = 1e-7                                        # strictness margin M << -EPS I (scaled coords)
# seed 000 eq. (19): z2max_i = 1 for the normalized travel and tyre-load outputs (the LMIs (24)
# and the certificate's energy check sim_energy_w_max_constraints)
Z2_MAX = 1.0
# per-solver margin: SCS (first order) meets (23) only to ~1e-5, so its margin must exceed that
MARGIN = {"CLARABEL": EPS, "SCS": 1e-4}
# state scaling x = S x~: the semi-axes of the unit-energy ellipsoid x' Qb^-1 x <= 1 of the
# min-gamma solution (travel ~1.5 m, tyre deflection ~0.3 m, body/wheel velocities ~5/15 m/s
# per unit of road-velocity energy), so that the solver sees Qb~ ~ I (SCS needs this)
STATE_SCALE = np.array([1.5, 1.5, 0.3, 0.3, 5.0, 5.0, 15.0, 15.0])
# a second scaling (typical bump amplitudes) used only to show that the min-gamma K is not unique
OLD_SCALE = np.array([0.05, 0.05, 0.01, 0.01, 0.5, 0.5, 0.5, 0.5])
SOLVERS = {
    "CLARABEL": {"tol_gap_abs": 1e-9, "tol_gap_rel": 1e-9, "tol_feas": 1e-9,
                 "tol_infeas_abs": 1e-9, "tol_infeas_rel": 1e-9, "max_iter": 500},
    "SCS": {"eps_abs": 1e-7, "eps_rel": 1e-7, "max_iters": 100000},
}


class DesignError(RuntimeError):
    """The LMI problem is infeasible or the solver failed (message says which)."""


# ----------------------------------------------------------------------------- road and sims

def bump_defaults() -> dict:
    """The GB/T 4970 bump of the Road declaration, :func:`synthesis.bumps.seed000_bump`; a
    declaration that cannot be read is a :class:`DesignError` here."""
    try:
        return seed000_bump()
    except BumpError as e:
        raise DesignError(str(e)) from None


def _tri(s, h, l):
    """Triangular bump of seed 000 eq. (1) as a function of distance travelled past t0."""
    return np.where((s > 0) & (s <= l / 2), 2 * h * s / l,
                    np.where((s > l / 2) & (s <= l), 2 * h * (l - s) / l, 0.0))


def bump_inputs(speeds_kmh=SPEEDS_KMH, bump=None, T=T_SIM, dt=DT):
    """Road velocities under both wheels for the GB/T 4970 sweep (seed 000 eqs. (1)-(2)).

    The velocity applied over step ``[t_k, t_k + dt]`` is ``(q(t_{k+1}) - q(t_k)) / dt`` so that
    the road displacement is exact at the grid points.

    Parameters
    ----------
    speeds_kmh : array_like
        Speeds (km/h).
    bump : dict, optional
        Bump parameters (default :func:`bump_defaults`).
    T, dt : float
        Duration and step (s).

    Returns
    -------
    dq : ndarray, (n_speeds, 2, n_steps)
        ``[dq_f, dq_r]`` per speed and step (m/s).
    """
    b = bump or bump_defaults()
    v = np.asarray(speeds_kmh, dtype=float) / 3.6
    n = int(round(T / dt))
    t = np.arange(n + 1) * dt
    sf = (t[None, :] - b["t_arrival"]) * v[:, None]
    sr = (t[None, :] - b["t_arrival"] - b["wheelbase"] / v[:, None]) * v[:, None]   # eq. (2)
    qf = _tri(sf, b["bump_height"], b["bump_length"])
    qr = _tri(sr, b["bump_height"], b["bump_length"])
    return np.stack([np.diff(qf, axis=1), np.diff(qr, axis=1)], axis=1) / dt


def simulate_sweep(plant, K, dq, dt=DT):
    """Peak absolute responses of the linear half car with ``u = K x`` for each speed.

    Exact ZOH discretization of the closed loop (``scipy.linalg.expm`` of the augmented
    matrix), all speeds stepped together.

    Parameters
    ----------
    plant : LTIPlant
        Half car from :func:`synthesis.plant.half_car`.
    K : ndarray, (2, 8)
        State-feedback gain in N per unit of state (zeros: passive).
    dq : ndarray, (n_speeds, 2 or 4, n_steps)
        Disturbance per step: road velocities from :func:`bump_inputs` (motor forces zero:
        e_r = 0), or the full ``w = [dq_f, dq_r, F_vf, F_vr]`` (see :func:`motor_forces`).
    dt : float

    Returns
    -------
    dict of ndarray (n_speeds,)
        ``body_acc`` (m/s2), ``pitch_acc`` (rad/s2), ``travel_front``, ``travel_rear`` (m),
        ``tyre_load_front``, ``tyre_load_rear`` (1), ``u_front``, ``u_rear`` (N).
    """
    K = np.asarray(K, dtype=float)
    n = plant.A.shape[0]
    nw = dq.shape[1]
    Acl = plant.A + plant.B2 @ K
    M = np.zeros((n + nw, n + nw))
    M[:n, :n] = Acl * dt
    M[:n, n:] = plant.B1[:, :nw] * dt
    E = sla.expm(M)
    Phi, Gam = E[:n, :n], E[:n, n:]
    Cout = np.vstack([plant.C1 + plant.D1 @ K, np.eye(n)[:2], plant.C2[2:4], K])
    ns, _, nt = dq.shape
    X = np.zeros((n, ns))
    pk = np.zeros((Cout.shape[0], ns))
    for k in range(nt):
        X = Phi @ X + Gam @ dq[:, :, k].T
        np.maximum(pk, np.abs(Cout @ X), out=pk)
    keys = ("body_acc", "pitch_acc", "travel_front", "travel_rear", "tyre_load_front",
            "tyre_load_rear", "u_front", "u_rear")
    return dict(zip(keys, pk))


def motor_forces(speeds_kmh=SPEEDS_KMH, e_r=0.1, fmu=None, T=T_SIM, dt=DT):
    """Hub-motor vertical force F_v(t) per speed, simulated with ``fmus/HubMotor.fmu`` (fmpy).

    Parameters
    ----------
    speeds_kmh : array_like
    e_r : float
        Eccentricity ratio (seed 000 sec. 4.2: 0.1).
    fmu : path, optional
        Default ``<repo>/fmus/HubMotor.fmu`` (built by ``python -m models.build HubMotor``).
    T, dt : float

    Returns
    -------
    ndarray, (n_speeds, n_steps)
        F_v held over each step ``[t_k, t_k + dt]`` (the FMU output at t_k), in N.
    """
    from pathlib import Path
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave
    path = Path(fmu) if fmu else Path(__file__).resolve().parent.parent / "fmus" / "HubMotor.fmu"
    if not path.is_file():
        raise DesignError(f"{path}: HubMotor FMU not found (run: python -m models.build HubMotor)")
    md = read_model_description(str(path))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    unz = extract(str(path))
    n = int(round(T / dt))
    out = np.zeros((len(speeds_kmh), n))
    for i, v in enumerate(np.asarray(speeds_kmh, dtype=float) / 3.6):
        s = FMU2Slave(guid=md.guid, unzipDirectory=unz, modelIdentifier=md.coSimulation.modelIdentifier,
                      instanceName=f"motor{i}")
        s.instantiate()
        s.setupExperiment(startTime=0.0)
        s.enterInitializationMode()
        s.setReal([vr["speed"], vr["e_r"]], [float(v), float(e_r)])
        s.exitInitializationMode()
        t = 0.0
        ref = [vr["F_v"]]
        for k in range(n):
            out[i, k] = s.getReal(ref)[0]
            s.doStep(currentCommunicationPoint=t, communicationStepSize=dt)
            t += dt
        s.terminate()
        s.freeInstance()
    return out


_PASSIVE_CACHE: dict = {}


def _passive_cached(plant, dq):
    """Passive sweep, cached on the plant matrices and the bump inputs."""
    key = (plant.A.tobytes(), plant.B1.tobytes(), plant.C1.tobytes(), plant.C2.tobytes(),
           dq.shape, hash(dq.tobytes()))
    if key not in _PASSIVE_CACHE:
        _PASSIVE_CACHE.clear()
        _PASSIVE_CACHE[key] = simulate_sweep(plant, np.zeros((plant.B2.shape[1], plant.A.shape[0])), dq)
    return _PASSIVE_CACHE[key]


def sweep_metrics(active: dict, passive: dict) -> dict:
    """Mean improvements of the peak values over the sweep (seed 000 sec. 4.4 definition).

    Parameters
    ----------
    active, passive : dict
        Outputs of :func:`simulate_sweep`.

    Returns
    -------
    dict
        ``body_improvement`` and ``pitch_improvement`` = mean over speeds of
        ``1 - peak_active / peak_passive``; maxima of travel, tyre load and |u|.
    """
    return {
        "body_improvement": float(np.mean(1 - active["body_acc"] / passive["body_acc"])),
        "pitch_improvement": float(np.mean(1 - active["pitch_acc"] / passive["pitch_acc"])),
        "body_mean_peak_active": float(np.mean(active["body_acc"])),
        "body_mean_peak_passive": float(np.mean(passive["body_acc"])),
        "pitch_mean_peak_active": float(np.mean(active["pitch_acc"])),
        "pitch_mean_peak_passive": float(np.mean(passive["pitch_acc"])),
        "max_travel": float(max(active["travel_front"].max(), active["travel_rear"].max())),
        "max_travel_passive": float(max(passive["travel_front"].max(), passive["travel_rear"].max())),
        "max_tyre_load": float(max(active["tyre_load_front"].max(), active["tyre_load_rear"].max())),
        "max_tyre_load_passive": float(max(passive["tyre_load_front"].max(),
                                           passive["tyre_load_rear"].max())),
        "max_u": float(max(active["u_front"].max(), active["u_rear"].max())),
        # alternative reading of "mean improvement": 1 - mean(active peaks)/mean(passive peaks)
        "body_improvement_of_means": float(1 - np.mean(active["body_acc"]) / np.mean(passive["body_acc"])),
        "pitch_improvement_of_means": float(1 - np.mean(active["pitch_acc"]) / np.mean(passive["pitch_acc"])),
    }


# ----------------------------------------------------------------------------- LMIs

def _scaled(plant, state_scale=None):
    sv = STATE_SCALE if state_scale is None else np.asarray(state_scale, dtype=float)
    S = np.diag(sv)
    Si = np.diag(1.0 / sv)
    F = plant.limits["F_max"]
    return {"S": S, "Si": Si, "F": F, "sv": sv,
            "A": Si @ plant.A @ S, "B1": Si @ plant.B1, "B2": Si @ plant.B2 * F,
            "C1": plant.C1 @ S, "D1": plant.D1 * F, "C2": plant.C2 @ S, "D2": plant.D2 * F,
            "C3": plant.C3 @ S, "D3": plant.D3 * F / F, "z3max": 1.0}


def _build(plant, w_max, w_u, gamma2_max=None, eps=EPS, state_scale=None):
    """cvxpy variables and constraints of (23)-(25) in the convex (Qb, Nb, g^2) form."""
    s = _scaled(plant, state_scale)
    n, m, nw, nz = plant.A.shape[0], plant.B2.shape[1], plant.B1.shape[1], plant.C1.shape[0]
    Qb = cp.Variable((n, n), symmetric=True, name="Qb")
    Nb = cp.Variable((m, n), name="Nb")
    g2 = cp.Variable(name="gamma2")
    AQ = s["A"] @ Qb + s["B2"] @ Nb
    Z1 = s["C1"] @ Qb + s["D1"] @ Nb
    # (23), convex form: congruence of the published LMI with Qb = g^2 Q, Nb = g^2 N
    lmi23 = cp.bmat([[AQ + AQ.T, s["B1"], Z1.T],
                     [s["B1"].T, -np.eye(nw), np.zeros((nw, nz))],
                     [Z1, np.zeros((nz, nw)), -g2 * np.eye(nz)]])
    cons = [Qb >> eps * np.eye(n), lmi23 << -eps * np.eye(n + nw + nz)]
    zmax2 = Z2_MAX ** 2 * np.ones(plant.C2.shape[0])   # seed 000 eq. (19): z2max^2 = [1 1 1 1]
    for i in range(plant.C2.shape[0]):          # (24), one LMI per constraint output
        r = s["C2"][i:i + 1] @ Qb + s["D2"][i:i + 1] @ Nb
        cons.append(cp.bmat([[-zmax2[i] * Qb, np.sqrt(w_max) * r.T],
                             [np.sqrt(w_max) * r, -np.eye(1)]]) << -eps * np.eye(n + 1))
    for i in range(m):                          # (25), one LMI per actuator (scaled: z3max = 1)
        r = s["C3"][i:i + 1] @ Qb + s["D3"][i:i + 1] @ Nb
        cons.append(cp.bmat([[-s["z3max"] ** 2 * Qb, np.sqrt(w_u) * r.T],
                             [np.sqrt(w_u) * r, -np.eye(1)]]) << -eps * np.eye(n + 1))
    if gamma2_max is not None:
        cons.append(g2 <= gamma2_max)
    return s, Qb, Nb, g2, Z1, cons


def _phase1_margin(plant, w_max, w_u, gamma2_max, state_scale, solver):
    """Largest t with every LMI of (23)-(25) <= -t I (t <= 1): t < 0 proves infeasibility."""
    def build(t):
        _, _, _, g2, _, cons = _build(plant, w_max, w_u, gamma2_max=gamma2_max, eps=t,
                                      state_scale=state_scale)
        return cons + [g2 <= (1e8 if gamma2_max is None else gamma2_max)]
    t, status = phase1.max_margin(build, solver, SOLVERS[solver])
    return t if status == cp.OPTIMAL else None


def _solve(prob, solver, diagnose=None):
    """Solve with explicit tolerances; a failure is a :class:`DesignError` with a diagnosis."""
    solver = str(solver).upper()
    if solver not in SOLVERS:
        raise DesignError(f"unknown solver '{solver}' (choose from {', '.join(SOLVERS)})")
    status = None
    try:
        with warnings.catch_warnings():   # an inaccurate status is reported below instead
            warnings.simplefilter("ignore", UserWarning)
            prob.solve(solver=solver, **SOLVERS[solver])
        status = prob.status
    except cp.error.SolverError as e:
        status = f"solver failure ({str(e).split('.')[0]})"
    if status != cp.OPTIMAL:
        msg = f"LMI problem not solved by {solver}: {status}"
        t = diagnose(solver) if diagnose is not None else None
        if t is not None and t < 0:
            msg += (f"; infeasible: the phase-1 problem max t s.t. every LMI of (23)-(25) <= -t I "
                    f"gives t = {t:.3g} < 0")
        elif t is not None:
            msg += f"; phase-1 strictness margin t = {t:.3g}"
        raise DesignError(msg)
    mod = {"CLARABEL": "clarabel", "SCS": "scs"}[solver]
    return {"name": solver, "version": metadata.version(mod), "status": prob.status,
            "tolerances": dict(SOLVERS[solver]), "cvxpy": metadata.version("cvxpy"),
            "solve_time_s": prob.solver_stats.solve_time}


def _unscale(s, Qb_s, Nb_s):
    """Scaled-coordinate solution -> original coordinates (Qb, Nb) and K = Nb Qb^-1."""
    Qb = s["S"] @ Qb_s @ s["S"].T
    Nb = s["F"] * Nb_s @ s["S"].T
    K = s["F"] * Nb_s @ np.linalg.solve(Qb_s, s["Si"])
    return Qb, Nb, K


def passive_peak_bounds(plant) -> np.ndarray:
    """Energy-to-peak gains of the passive car, ``C1_i W C1_i'`` (W: controllability Gramian).

    Parameters
    ----------
    plant : LTIPlant

    Returns
    -------
    ndarray, (2,)
        Squared energy-to-peak gains from w to body and pitch acceleration.
    """
    W = sla.solve_continuous_lyapunov(plant.A, -plant.B1 @ plant.B1.T)
    return np.diag(plant.C1 @ W @ plant.C1.T).copy()


def min_gamma(solver="CLARABEL", w_max=1e-3, w_u=None, plant=None, eps=None, state_scale=None):
    """Minimum-gamma solution of (23)-(25) (the paper's problem read literally).

    Parameters
    ----------
    solver : str
        ``"CLARABEL"`` or ``"SCS"``.
    w_max : float
        Disturbance energy bound of (24) (and of (25) unless ``w_u`` is given).
    w_u : float, optional
        Energy bound of (25).
    plant : LTIPlant, optional
    eps : float, optional
        Strictness margin (default :data:`MARGIN` of the solver).
    state_scale : array_like, optional
        Diagonal state scaling (default :data:`STATE_SCALE`). The optimal gamma does not depend
        on it; the gain K returned does (the minimizer is not unique).

    Returns
    -------
    dict
        ``gamma``, ``K`` (2x8, N per state unit), ``Qb``, ``Nb`` (original coordinates, convex
        form), ``scaled`` solution, ``solver`` info, ``w_max``, ``w_u``.
    """
    plant = plant or half_car()
    w_u = w_max if w_u is None else w_u
    eps = MARGIN.get(str(solver).upper(), EPS) if eps is None else eps
    s, Qb, Nb, g2, _, cons = _build(plant, w_max, w_u, eps=eps, state_scale=state_scale)
    prob = cp.Problem(cp.Minimize(g2), cons)
    info = _solve(prob, solver, lambda sv: _phase1_margin(plant, w_max, w_u, None, state_scale, sv))
    Qo, No, K = _unscale(s, Qb.value, Nb.value)
    return {"gamma": float(np.sqrt(g2.value)), "K": K, "Qb": Qo, "Nb": No,
            "Qb_scaled": Qb.value, "Nb_scaled": Nb.value, "solver": info,
            "w_max": w_max, "w_u": w_u, "eps": eps, "plant": plant, "scaled": s,
            "state_scale": s["sv"]}


# ----------------------------------------------------------------------------- numpy rebuilds
# Written independently of _build: original coordinates, published form of (23)-(25).

def published_lmis(plant, Q, N, gamma, w_max, w_u):
    """Seed 000 LMIs (23)-(25) exactly as printed, evaluated in numpy.

    Parameters
    ----------
    plant : LTIPlant
    Q, N : ndarray
        Published-form variables (``Q = P^-1``, ``N = K Q``) in original coordinates.
    gamma : float
    w_max, w_u : float
        Energy bounds: ``rho = gamma^2 w_max`` in (24), ``gamma^2 w_u`` in (25).

    Returns
    -------
    dict
        ``{"(23)": M, "(24)[i]": M_i, "(25)[i]": M_i, "Q>0": -Q}``: every matrix must be
        negative definite.
    """
    A, B1, B2, C1, D1 = plant.A, plant.B1, plant.B2, plant.C1, plant.D1
    nw, nz = B1.shape[1], C1.shape[0]
    X = A @ Q + B2 @ N
    out = {"(23)": np.block([
        [X + X.T, B1, Q @ C1.T + N.T @ D1.T],
        [B1.T, -gamma ** 2 * np.eye(nw), np.zeros((nw, nz))],
        [C1 @ Q + D1 @ N, np.zeros((nz, nw)), -np.eye(nz)]])}
    rho = gamma ** 2 * w_max
    for i in range(plant.C2.shape[0]):
        r = (plant.C2[i] @ Q + plant.D2[i] @ N)[None, :]
        out[f"(24)[{i + 1}]"] = np.block([[-1.0 * Q, np.sqrt(rho) * r.T], [np.sqrt(rho) * r, -np.eye(1)]])
    rho_u = gamma ** 2 * w_u
    F2 = plant.limits["F_max"] ** 2
    for i in range(plant.D3.shape[0]):
        r = (plant.C3[i] @ Q + plant.D3[i] @ N)[None, :]
        out[f"(25)[{i + 1}]"] = np.block([[-F2 * Q, np.sqrt(rho_u) * r.T], [np.sqrt(rho_u) * r, -np.eye(1)]])
    out["Q>0"] = -Q
    return out


def solver_form_lmis(plant, Qb_s, Nb_s, gamma2, w_max, w_u, state_scale=None):
    """The convex-form LMIs in the solver's scaled coordinates, rebuilt in numpy.

    Parameters
    ----------
    plant : LTIPlant
    Qb_s, Nb_s : ndarray
        Solver variables (scaled coordinates).
    gamma2 : float
    w_max, w_u : float
    state_scale : array_like, optional
        Diagonal state scaling of the solver coordinates (default :data:`STATE_SCALE`).

    Returns
    -------
    dict of ndarray
        Each must satisfy ``lambda_max <= -EPS`` (up to the solver tolerance).
    """
    Sv = STATE_SCALE if state_scale is None else np.asarray(state_scale, dtype=float)
    F = plant.limits["F_max"]
    A = plant.A * Sv[None, :] / Sv[:, None]
    B1 = plant.B1 / Sv[:, None]
    B2 = plant.B2 * F / Sv[:, None]
    C1, D1 = plant.C1 * Sv[None, :], plant.D1 * F
    C2, D2 = plant.C2 * Sv[None, :], plant.D2 * F
    nw, nz = B1.shape[1], C1.shape[0]
    Z1 = C1 @ Qb_s + D1 @ Nb_s
    Y = A @ Qb_s + B2 @ Nb_s
    out = {"(23)": np.block([[Y + Y.T, B1, Z1.T], [B1.T, -np.eye(nw), np.zeros((nw, nz))],
                             [Z1, np.zeros((nz, nw)), -gamma2 * np.eye(nz)]])}
    for i in range(C2.shape[0]):
        r = np.sqrt(w_max) * (C2[i] @ Qb_s + D2[i] @ Nb_s)[None, :]
        out[f"(24)[{i + 1}]"] = np.block([[-Qb_s, r.T], [r, -np.eye(1)]])
    for i in range(Nb_s.shape[0]):
        r = np.sqrt(w_u) * Nb_s[i][None, :]
        out[f"(25)[{i + 1}]"] = np.block([[-Qb_s, r.T], [r, -np.eye(1)]])
    out["Q>0"] = -Qb_s
    return out


# ----------------------------------------------------------------------------- certificate
# Thresholds of the checks, each stated once (docs/certificate.md: what each check guarantees and
# the test in tests/test_certificate_checks.py that makes it fail just past its threshold). The
# limits of the simulated checks are the design's own: ``plant.limits`` and ``sol["eps"]``.

#: lmi_solver_form_margin: lambda_max of every rebuilt convex-form LMI <= -SOLVER_FORM_FRACTION eps
SOLVER_FORM_FRACTION = 0.5
#: lmi_published_form_definite: lambda_max(M) / ||M|| < -PUBLISHED_REL_MARGIN for every printed LMI
PUBLISHED_REL_MARGIN = 100 * np.finfo(float).eps
#: K_equals_NQinv: |N Q^-1 - K| <= K_RTOL (max|K| + |K|), element by element
K_RTOL = 1e-6
#: hinf_*_le_gamma: peak <= gamma (1 + GAIN_TOL) (default of certify's ``gain_tol``: solver
#: tolerance 1e-9 on gamma^2, strictness margin eps)
GAIN_TOL = 1e-5
#: hinf_methods_agree: sweep peak / Hamiltonian peak within [1 - AGREE_BELOW, 1 + AGREE_ABOVE]
AGREE_ABOVE = 1e-6
AGREE_BELOW = 1e-3
#: relative accuracy of the Hamiltonian bisection (:func:`synthesis.certificate.hinf_norm`)
HINF_TOL = 1e-7
#: the dense sweep: 0 and 1e-2..1e4 rad/s, 20000 log points (independent of the Hamiltonian's
#: peak frequency)
SWEEP_RAD = np.concatenate([[0.0], np.logspace(-2, 4, 20000)])
def _published_variables(plant, sol):
    """Convex-form variables in original coordinates ``(Qb, Nb)`` (``sol["Qb"]``, ``sol["Nb"]``).

    These are what the design's gain was computed from (:func:`_unscale`); a solution that does
    not carry them is unscaled here the same way.
    """
    if "Qb" in sol and "Nb" in sol:
        return np.asarray(sol["Qb"], dtype=float), np.asarray(sol["Nb"], dtype=float)
    Qb, Nb, _ = _unscale(_scaled(plant, sol.get("state_scale")), sol["Qb_scaled"], sol["Nb_scaled"])
    return Qb, Nb


def lmi_checks(cert, plant, sol, gamma):
    """Record the solver and LMI checks of a seed 000 solution.

    ``solver_status``; ``lmi_solver_form_margin`` (the convex-form LMIs rebuilt in numpy in the
    solver's scaled coordinates, margin :data:`SOLVER_FORM_FRACTION` eps);
    ``lmi_published_form_definite`` ((23)-(25) as printed at ``Q = Qb/g^2, N = Nb/g^2`` in
    original coordinates, :data:`PUBLISHED_REL_MARGIN`); ``K_equals_NQinv`` (eq. (26),
    :data:`K_RTOL`).

    Parameters
    ----------
    cert : Certificate
    plant : LTIPlant
    sol : dict
        ``K``, ``Qb_scaled``, ``Nb_scaled``, ``solver``, ``w_max``, ``w_u`` and optionally
        ``eps``, ``state_scale``, ``Qb``, ``Nb`` (original coordinates).
    gamma : float
        Claimed H-infinity bound.
    """
    K = sol["K"]
    cert.add("solver_status", sol["solver"]["status"] == "optimal",
             f"solver {sol['solver']['name']} status", status=sol["solver"]["status"])
    Qb_s, Nb_s = sol["Qb_scaled"], sol["Nb_scaled"]
    g2 = gamma ** 2
    margins = {k: min_eig_margin(M) for k, M in
               solver_form_lmis(plant, Qb_s, Nb_s, g2, sol["w_max"], sol["w_u"],
                                sol.get("state_scale")).items()}
    worst = max(margins.values())
    eps = sol.get("eps", EPS)
    bound = -SOLVER_FORM_FRACTION * eps
    cert.add("lmi_solver_form_margin", worst <= bound,
             f"lambda_max of every rebuilt convex-form LMI <= -eps/2 = {bound:g}",
             lambda_max=margins, eps=eps)
    Qb, Nb = _published_variables(plant, sol)
    Qo, No = Qb / g2, Nb / g2
    pub = published_lmis(plant, Qo, No, gamma, sol["w_max"], sol["w_u"])
    rel = {k: min_eig_margin(M) / np.linalg.norm(M, 2) for k, M in pub.items()}
    cert.add("lmi_published_form_definite", max(rel.values()) < -PUBLISHED_REL_MARGIN,
             "lambda_max/||M|| < -100 machine eps for (23), (24)[1..4], (25)[1..2], Q>0 "
             "at Q = Qb/g^2, N = Nb/g^2 (original coordinates)",
             relative_lambda_max=rel)
    Kq = No @ np.linalg.inv(Qo)
    cert.add("K_equals_NQinv", np.allclose(Kq, K, rtol=K_RTOL, atol=K_RTOL * np.abs(K).max()),
             "K = N Q^-1 (eq. 26) recomputed from the published-form variables",
             max_abs_diff=float(np.abs(Kq - K).max()))


def closed_loop_checks(cert, figs, gamma, gain_tol=GAIN_TOL) -> bool:
    """Judge the closed-loop figures: Hurwitz, both peak gains <= gamma, the two methods agree.

    Parameters
    ----------
    cert : Certificate
    figs : dict
        :func:`synthesis.certificate.closed_loop_figures` of ``(A + B2 K, B1, C1 + D1 K)``.
    gamma : float
    gain_tol : float

    Returns
    -------
    bool
        Whether the closed loop is Hurwitz.
    """
    ok = figs["max_real_part"] < -HURWITZ_MARGIN
    cert.add("closed_loop_hurwitz", ok, "max real part of eig(A + B2 K) < 0",
             max_real_part=figs["max_real_part"])
    pk_h, pk_s = figs["hinf"], figs["sweep"]
    cert.add("hinf_hamiltonian_le_gamma", pk_h <= gamma * (1 + gain_tol),
             f"||T_z1w||_inf by Hamiltonian bisection <= gamma (1 + {gain_tol:g})",
             peak=pk_h, omega=figs["omega_hinf"], gamma=gamma)
    cert.add("hinf_sweep_le_gamma", pk_s <= gamma * (1 + gain_tol),
             f"dense sweep 0 and 1e-2..1e4 rad/s (20000 log pts) <= gamma (1 + {gain_tol:g})",
             peak=pk_s, omega=figs["omega_sweep"], gamma=gamma)
    cert.add("hinf_methods_agree",
             pk_s <= pk_h * (1 + AGREE_ABOVE) and pk_s >= pk_h * (1 - AGREE_BELOW),
             f"sweep peak within [1 - {AGREE_BELOW:g}, 1 + {AGREE_ABOVE:g}] of the Hamiltonian peak",
             ratio=pk_s / pk_h)
    return ok


def bump_simulations(plant, K, dq, w_max=None, w_u=None):
    """The GB/T sweep with gain ``K`` and, if energies are given, the bump scaled to them.

    Parameters
    ----------
    plant : LTIPlant
    K : ndarray, (2, 8)
    dq : ndarray
        :func:`bump_inputs`.
    w_max, w_u : float, optional
        Certified disturbance energies of (24) and (25): the bump of each speed is scaled to each
        of them (simulated together with the nominal bump, one loop over time for all three).

    Returns
    -------
    (act, sim)
        ``act``: :func:`simulate_sweep` of the nominal bump; ``sim``: ``{"w_max": ..., "w_u": ...}``
        of the scaled bumps, or None when no energies are given.
    """
    if w_max is None:
        return simulate_sweep(plant, K, dq), None
    ns = dq.shape[0]
    energy = np.sum(dq ** 2, axis=(1, 2)) * DT
    sc = [np.sqrt(wm / energy)[:, None, None] for wm in (w_max, w_u)]
    allr = simulate_sweep(plant, K, np.concatenate([dq, dq * sc[0], dq * sc[1]], axis=0))
    act = {k: v[:ns] for k, v in allr.items()}
    sim = {"w_max": {k: v[ns:2 * ns] for k, v in allr.items()},
           "w_u": {k: v[2 * ns:] for k, v in allr.items()}}
    return act, sim


def bump_checks(cert, plant, met):
    """Record ``sim_bump_travel`` (<= min(z1_max, z2_max)) and ``sim_bump_force`` (<= F_max).

    Parameters
    ----------
    cert : Certificate
    plant : LTIPlant
        Its ``limits`` are the thresholds.
    met : dict
        :func:`sweep_metrics` of the GB/T sweep.
    """
    zmax = min(plant.limits["z1_max"], plant.limits["z2_max"])
    cert.add("sim_bump_travel", met["max_travel"] <= zmax,
             f"GB/T sweep: max |suspension travel| <= {zmax} m", max_travel=met["max_travel"])
    cert.add("sim_bump_force", met["max_u"] <= plant.limits["F_max"],
             f"GB/T sweep: max |u| <= F_max = {plant.limits['F_max']} N", max_u=met["max_u"])


def energy_checks(cert, plant, sim, w_max, w_u):
    """Record the guarantees of (24) and (25) on the bump scaled to the certified energies.

    Parameters
    ----------
    cert : Certificate
    plant : LTIPlant
    sim : dict
        Second output of :func:`bump_simulations`.
    w_max, w_u : float
    """
    z2 = max(sim["w_max"]["travel_front"].max() / plant.limits["z1_max"],
             sim["w_max"]["travel_rear"].max() / plant.limits["z2_max"],
             sim["w_max"]["tyre_load_front"].max(), sim["w_max"]["tyre_load_rear"].max())
    cert.add("sim_energy_w_max_constraints", z2 <= Z2_MAX,
             "bump scaled to energy w_max: max |z2_i| <= 1 (guarantee of (24))",
             max_z2=z2, w_max=w_max)
    uu = max(sim["w_u"]["u_front"].max(), sim["w_u"]["u_rear"].max())
    cert.add("sim_energy_w_u_force", uu <= plant.limits["F_max"],
             "bump scaled to energy w_u: max |u| <= F_max (guarantee of (25))",
             max_u=uu, w_u=w_u)


def certify(name, plant, sol, gamma, claimed_guarantees=True, dq=None, passive=None,
            gain_tol=GAIN_TOL):
    """Independent certificate of a seed 000 design; raises :class:`CertificateError`.

    Checks (docs/certificate.md): solver status; every LMI rebuilt in numpy (published form
    (23)-(25) in original coordinates: negative definite; convex form in solver coordinates:
    margin >= EPS/2); K = N Q^-1; closed loop Hurwitz; closed-loop peak gain w -> z1 by
    Hamiltonian bisection and by a dense sweep <= gamma (1 + gain_tol), the two agreeing; bump
    simulations: the bump scaled to the certified energies keeps every constraint output within
    its limit, and the GB/T sweep keeps travel <= z_max and |u| <= F_max.

    Parameters
    ----------
    name : str
    plant : LTIPlant
    sol : dict
        ``K``, ``Qb_scaled``, ``Nb_scaled``, ``solver``, ``w_max``, ``w_u`` (and optionally
        ``eps``, ``state_scale``, ``Qb``, ``Nb``: see :func:`lmi_checks`).
    gamma : float
        Claimed H-infinity bound.
    claimed_guarantees : bool
        Also simulate the bump scaled to the energies ``w_max``, ``w_u`` (the guarantees of
        (24)/(25)).
    dq, passive : optional
        Precomputed bump inputs and passive sweep (for speed).
    gain_tol : float
        Relative tolerance of the peak-gain checks (:data:`GAIN_TOL`).

    Returns
    -------
    (Certificate, dict)
        The passed certificate and the sweep metrics.
    """
    cert = Certificate(name)
    K = sol["K"]
    lmi_checks(cert, plant, sol, gamma)
    Acl = plant.A + plant.B2 @ K
    figs = closed_loop_figures(Acl, plant.B1, plant.C1 + plant.D1 @ K, None, SWEEP_RAD, HINF_TOL)
    ok = closed_loop_checks(cert, figs, gamma, gain_tol)
    if not ok:   # simulating an unstable loop proves nothing more; the design already failed
        for nm in ("sim_bump_travel", "sim_bump_force"):
            cert.add(nm, False, "not run: closed loop not Hurwitz")
        cert.raise_if_failed()
    if dq is None:
        dq = bump_inputs()
    if passive is None:
        passive = _passive_cached(plant, dq)
    if claimed_guarantees:
        act, sim = bump_simulations(plant, K, dq, sol["w_max"], sol["w_u"])
    else:
        act, sim = bump_simulations(plant, K, dq)
    met = sweep_metrics(act, passive)
    bump_checks(cert, plant, met)
    if claimed_guarantees:
        energy_checks(cert, plant, sim, sol["w_max"], sol["w_u"])
    # not gates: seed 000 has no design band (full-frequency H-infinity), and the passive car
    # already exceeds the tyre-load limit on this bump
    cert.observations = {
        "band": None,
        "max_tyre_load_active": met["max_tyre_load"],
        "max_tyre_load_passive": met["max_tyre_load_passive"]}
    cert.raise_if_failed()
    return cert, met


# ----------------------------------------------------------------------------- designs

def solve_hinf(solver="CLARABEL", kappa=2.0, w_max=1e-3, w_u=0.042, body_weight=1.75,
               plant=None):
    """Solve the ``seed000_hinf`` LMI problem (no certificate); see :func:`design_hinf`.

    Parameters
    ----------
    solver, kappa, w_max, w_u, body_weight, plant
        As in :func:`design_hinf`.

    Returns
    -------
    dict
        ``K``, ``gamma``, ``gamma_min``, ``Qb``, ``Nb`` (original coordinates, convex form),
        ``Qb_scaled``, ``Nb_scaled``, ``solver``, ``w_max``, ``w_u``, ``eps``, ``t`` (peak
        bounds), ``t_passive``.
    """
    plant = plant or half_car()
    eps = MARGIN.get(str(solver).upper(), EPS)
    ref = min_gamma(solver, w_max=w_max, w_u=w_u, plant=plant, eps=eps)
    g_min = ref["gamma"]
    s, Qb, Nb, g2, Z1, cons = _build(plant, w_max, w_u, gamma2_max=(kappa * g_min) ** 2, eps=eps)
    tp = passive_peak_bounds(plant)
    t = cp.Variable(2, name="t")
    for i in range(2):
        # generalized-H2 bound: |z1_i(t)|^2 <= t_i * int w'w dt  (same ellipsoid as (24))
        cons.append(cp.bmat([[cp.reshape(t[i], (1, 1), order="C"), Z1[i:i + 1]],
                             [Z1[i:i + 1].T, Qb]]) >> 0)
    prob = cp.Problem(cp.Minimize(body_weight * t[0] / tp[0] + t[1] / tp[1]), cons)
    info = _solve(prob, solver, lambda sv: _phase1_margin(plant, w_max, w_u,
                                                          (kappa * g_min) ** 2, None, sv))
    Qo, No, K = _unscale(s, Qb.value, Nb.value)
    return {"K": K, "gamma": float(np.sqrt(g2.value)), "gamma_min": g_min, "Qb": Qo, "Nb": No,
            "Qb_scaled": Qb.value, "Nb_scaled": Nb.value, "solver": info, "w_max": w_max,
            "w_u": w_u, "eps": eps, "t": [float(v) for v in t.value], "t_passive": tp.tolist()}


def design_hinf(solver="CLARABEL", kappa=2.0, w_max=1e-3, w_u=0.042, body_weight=1.75,
                plant=None, bump=None, name="seed000_hinf", speeds_kmh=None, t_sim=T_SIM):
    """Delivered seed 000 design ``seed000_hinf``: (23)-(25) plus a peak-acceleration objective.

    Solves min g^2 first (``g_min``), then, subject to (23) with ``g <= kappa g_min``, (24)
    with ``w_max`` and (25) with ``w_u``, minimizes ``b t_1 / t_1p + t_2 / t_2p`` where
    ``[[t_i, (C1 Qb + D1 Nb)_i], [*, Qb]] >= 0`` bounds the squared peak of body (i = 1) and
    pitch (i = 2) acceleration per unit disturbance energy (generalized H2 / energy-to-peak,
    the ellipsoid bound of (24)) and ``t_ip`` are the passive values. Certified by
    :func:`certify` (raises :class:`CertificateError` naming the failed checks).

    Parameters
    ----------
    solver : str
        ``"CLARABEL"`` (default) or ``"SCS"``.
    kappa : float
        Allowed factor on the minimum H-infinity level.
    w_max : float
        Energy bound of the travel/tyre constraints (24), (m/s)^2 s.
    w_u : float
        Energy bound of the force constraint (25), (m/s)^2 s.
    body_weight : float
        Weight ``b`` of the body-acceleration bound relative to pitch.
    plant : LTIPlant, optional
    bump : dict, optional
        Bump parameters for the certificate simulations (default :func:`bump_defaults`).
    name : str
        Design name (gains file and controller FMU).
    speeds_kmh : array_like, optional
        Speeds of the certificate's GB/T sweep (default :data:`SPEEDS_KMH`).
    t_sim : float
        Duration of each certificate simulation (s).

    Returns
    -------
    DesignResult
    """
    t0 = time.perf_counter()
    plant = plant or half_car()
    sol = solve_hinf(solver, kappa, w_max, w_u, body_weight, plant)
    return _certified(
        name, plant, sol, bump, speeds_kmh, t_sim, t0,
        "seed 000 LMIs (23)-(25) (row by row, convex congruent form), gamma <= kappa*gamma_min, "
        "minimize weighted energy-to-peak bounds of body and pitch acceleration",
        {"kappa": kappa, "gamma_min": sol["gamma_min"], "w_max": w_max, "w_u": w_u,
         "body_weight": body_weight, "passive_peak_bounds_sq": sol["t_passive"],
         "peak_bounds_sq": sol["t"]})


def _certified(name, plant, sol, bump, speeds_kmh, t_sim, t0, method, params) -> DesignResult:
    """Certify a seed 000 solution on the GB/T sweep and package it (raises CertificateError)."""
    t_solve = time.perf_counter() - t0
    bump = bump or bump_defaults()
    speeds = SPEEDS_KMH if speeds_kmh is None else np.asarray(speeds_kmh, dtype=float)
    cert, met = certify(name, plant, sol, sol["gamma"], dq=bump_inputs(speeds, bump=bump, T=t_sim))
    K = sol["K"]
    return DesignResult(
        name=name, paper="000", K=K, gamma=sol["gamma"], method=method,
        design_parameters=dict(params, **_common_parameters(plant, sol, bump, speeds, t_sim)),
        certificate=cert.as_dict(), solver=sol["solver"],
        controller_parameters=controller_parameters(K), plant=plant_record(plant),
        extra={"sweep": met, "timing_s": {"solve": t_solve, "total": time.perf_counter() - t0}})


def _common_parameters(plant, sol, bump, speeds, t_sim) -> dict:
    """Design parameters every seed 000 design records (limits, scaling, certificate inputs)."""
    return {"eps": sol["eps"], "state_scale": STATE_SCALE.tolist(),
            "z1_max": plant.limits["z1_max"], "z2_max": plant.limits["z2_max"],
            "F_max": plant.limits["F_max"], "tyre_load_max": plant.limits["tyre_load_max"],
            "G_f": plant.limits["G_f"], "G_r": plant.limits["G_r"],
            "plant_params": plant.params, "bump": bump,
            "speeds_kmh": np.asarray(speeds, dtype=float).tolist(), "t_sim": t_sim, "dt": DT}


def design_min_gamma(solver="CLARABEL", w_max=1e-3, w_u=None, plant=None, bump=None,
                     name="seed000_min_gamma", speeds_kmh=None, t_sim=T_SIM):
    """Seed 000 (23)-(25) read literally -- minimum gamma -- packaged and certified as a design.

    Not one of the delivered designs: on the paper's car its gain exceeds the force limit on
    the GB/T bump, so :func:`certify` rejects it (``sim_bump_force``); offered so that a spec
    can ask for the paper's plain problem on another car.

    Parameters
    ----------
    solver, w_max, w_u, plant, bump, name, speeds_kmh, t_sim
        As in :func:`min_gamma` and :func:`design_hinf`.

    Returns
    -------
    DesignResult
    """
    t0 = time.perf_counter()
    plant = plant or half_car()
    sol = min_gamma(solver, w_max=w_max, w_u=w_u, plant=plant)
    return _certified(name, plant, sol, bump, speeds_kmh, t_sim, t0,
                      "seed 000 LMIs (23)-(25) (row by row, convex congruent form), minimize gamma",
                      {"w_max": sol["w_max"], "w_u": sol["w_u"]})


DESIGNS = {"seed000_hinf": design_hinf}


def _fmt(m):
    return (f"body {100 * m['body_improvement']:6.2f} %  pitch {100 * m['pitch_improvement']:6.2f} %  "
            f"max travel {1000 * m['max_travel']:5.1f} mm  max |u| {m['max_u']:7.1f} N  "
            f"max tyre load {m['max_tyre_load']:.3f} (passive {m['max_tyre_load_passive']:.3f})")


def direct_search(K0, maxfev=4000, restarts=2, dt=2e-4, u_cap=1480.0, pitch_min=0.25):
    """Local search over all 16 gains of the sweep metric itself (not an LMI design).

    Used only to estimate what any static state feedback can reach on the bump (what bounds
    the seed 000 targets): maximize the mean body improvement subject to pitch improvement
    >= ``pitch_min``, max |u| <= ``u_cap`` and travel <= z_max (penalties), closed loop stable,
    by Nelder-Mead (adaptive) from ``K0`` with ``restarts`` restarts, sweep at step ``dt``.

    Parameters
    ----------
    K0 : ndarray, (2, 8)
    maxfev, restarts : int
    dt, u_cap, pitch_min : float

    Returns
    -------
    (K, metrics) : (ndarray, dict)
        Best gain and its sweep metrics at the design step DT = 1e-4 s.
    """
    from scipy.optimize import minimize
    plant = half_car()
    dq = bump_inputs(dt=dt)
    p0 = simulate_sweep(plant, np.zeros((2, 8)), dq, dt=dt)
    scale = np.abs(K0) + 100.0

    def f(k):
        K = k.reshape(2, 8) * scale
        if np.max(np.linalg.eigvals(plant.A + plant.B2 @ K).real) >= -0.05:
            return 10.0
        m = sweep_metrics(simulate_sweep(plant, K, dq, dt=dt), p0)
        return (-m["body_improvement"] + 10 * max(0.0, pitch_min - m["pitch_improvement"])
                + 10 * max(0.0, m["max_u"] - u_cap) / 1000 + 10 * max(0.0, m["max_travel"] - 0.1))
    k = (np.asarray(K0) / scale).ravel()
    for _ in range(restarts):
        k = minimize(f, k, method="Nelder-Mead",
                     options={"maxfev": maxfev, "xatol": 1e-5, "fatol": 1e-7, "adaptive": True}).x
    K = k.reshape(2, 8) * scale
    dq1 = bump_inputs()
    return K, sweep_metrics(simulate_sweep(plant, K, dq1), _passive_cached(plant, dq1))


def _report(solver="CLARABEL", frontier=False, eccentricity=False, search=False):
    """Print the minimum-gamma pitfall, the delivered design and (optionally) the trade-off."""
    plant = half_car()
    b = bump_defaults()
    dq = bump_inputs(bump=b)
    passive = simulate_sweep(plant, np.zeros((2, 8)), dq)
    np.set_printoptions(precision=1, suppress=True, linewidth=150)
    print(f"bump: {b}")
    print(f"passive: mean peak body acc {passive['body_acc'].mean():.4f} m/s2, pitch acc "
          f"{passive['pitch_acc'].mean():.4f} rad/s2, max travel "
          f"{1000 * max(passive['travel_front'].max(), passive['travel_rear'].max()):.1f} mm, "
          f"max tyre load {max(passive['tyre_load_front'].max(), passive['tyre_load_rear'].max()):.3f}")
    for wu, sc in ((1e-3, None), (1e-3, OLD_SCALE), (0.042, None)):
        ref = min_gamma(solver, w_max=1e-3, w_u=wu, plant=plant, state_scale=sc)
        m0 = sweep_metrics(simulate_sweep(plant, ref["K"], dq), passive)
        print(f"\nmin-gamma (w_max = 1e-3, w_u = {wu:g}, state scale {ref['state_scale'].tolist()}): "
              f"gamma = {ref['gamma']:.6f}")
        print("K =\n", ref["K"])
        print(_fmt(m0))
    r = design_hinf(solver)
    print(f"\nseed000_hinf: gamma = {r.gamma:.4f} (gamma_min {r.design_parameters['gamma_min']:.4f}, "
          f"kappa {r.design_parameters['kappa']}, w_max {r.design_parameters['w_max']}, "
          f"w_u {r.design_parameters['w_u']}, body_weight {r.design_parameters['body_weight']})")
    print("K =\n", r.K)
    print(_fmt(r.extra["sweep"]))
    if search:
        Kd, md = direct_search(r.K)
        print("\ndirect search over K (Nelder-Mead, 2 x 4000 evaluations, pitch >= 25 %, "
              "|u| <= 1480 N), from seed000_hinf:")
        print("K =\n", Kd)
        print(_fmt(md))
    if eccentricity:
        Fv = motor_forces(e_r=0.1)
        w = np.concatenate([dq, Fv[:, None, :], Fv[:, None, :]], axis=1)   # same motor front/rear
        pe = simulate_sweep(plant, np.zeros((2, 8)), w)
        me = sweep_metrics(simulate_sweep(plant, r.K, w), pe)
        print(f"\nwith 10 % eccentricity (fmus/HubMotor.fmu, same F_v front and rear; "
              f"max |F_v| {np.abs(Fv).max():.1f} N): passive mean peak body "
              f"{pe['body_acc'].mean():.4f} m/s2, pitch {pe['pitch_acc'].mean():.4f} rad/s2")
        print("seed000_hinf: " + _fmt(me))
    if frontier:
        print("\ntrade-off (kappa = 2, w_max = 1e-3): body_weight, w_u -> sweep figures")
        for hh in (b["bump_height"], 0.04):
            bb = dict(b, bump_height=hh)
            dqh = bump_inputs(bump=bb)
            ph = simulate_sweep(plant, np.zeros((2, 8)), dqh)
            print(f"bump_height = {hh} m")
            for bw in (1.0, 1.75, 3.0, 10.0):
                for wu in (0.01, 0.02, 0.042, 0.08):
                    sol = solve_hinf(solver, 2.0, 1e-3, wu, bw, plant)
                    m = sweep_metrics(simulate_sweep(plant, sol["K"], dqh), ph)
                    print(f"  body_weight {bw:5.2f}  w_u {wu:5.3f}:  {_fmt(m)}")


if __name__ == "__main__":
    import sys
    args = [a for a in sys.argv[1:] if not a.startswith("--")]
    try:
        _report(args[0] if args else "CLARABEL", frontier="--frontier" in sys.argv,
                eccentricity="--eccentricity" in sys.argv, search="--direct-search" in sys.argv)
    except (DesignError, CertificateError) as e:
        print(f"error: {e}", file=sys.stderr)
        sys.exit(1)
