"""Solve the seed 001 LMI problems (Theorem 3, Corollary 1 / Theorem 2, project ff variant).

Returns raw solutions (values of every decision variable, in the scaled coordinates of
:func:`synthesis.seed001_lmi.scaled`) for :mod:`synthesis.seed001` to certify and package.
"""
from __future__ import annotations

import time
import warnings
from dataclasses import dataclass, field

import cvxpy as cp
import numpy as np
import scipy.linalg as sla

from synthesis import phase1
from synthesis import seed001_lmi as lm

__all__ = ["SolverFailure", "RawSolution", "solver_options", "solve_full", "solve_finite",
           "analyze_full", "solve_gkyp_bound", "BACKOFF", "GKYP_BACKOFF",
           "l_from_state_feedback", "EPS"]

EPS = 1e-7          # strictness margin: M < 0 is imposed as M <= -EPS I
BACKOFF = 1e-3       # relative back-off of gamma^2 above the synthesis infimum
GKYP_BACKOFF = 1e-3  # relative back-off of gamma^2 above the GKYP infimum (analysis problems)
#: the fixed-gain certificate LMIs are always solved by Clarabel: SCS (first order) returns
#: 'optimal_inaccurate' at the 1e-7 strictness margin; SCS cross-checks the synthesis step
ANALYSIS_SOLVER = "CLARABEL"


class SolverFailure(RuntimeError):
    """The SDP solver did not return an optimal solution (message names the problem)."""


@dataclass
class RawSolution:
    """Values of an LMI solution (scaled coordinates) and solver data."""

    problem: str
    status: str
    gamma2: float
    K: np.ndarray                  # normalized gain: on y (SOF) or on the *physical* state (SF)
    values: dict                   # certificate (fixed-K analysis) values; "synthesis": LMI values
    sp: lm.ScaledPlant
    sof: bool
    R: np.ndarray | None
    N: np.ndarray | None
    L: np.ndarray | None
    solver: dict = field(default_factory=dict)


def solver_options(solver: str) -> dict:
    """Explicit tolerances for the supported SDP solvers.

    Parameters
    ----------
    solver : str
        ``"CLARABEL"`` (default of the project) or ``"SCS"`` (cross-check).

    Returns
    -------
    dict
        Keyword arguments for ``cvxpy.Problem.solve``.
    """
    s = str(solver).upper()
    if s == "CLARABEL":
        return {"tol_gap_abs": 1e-8, "tol_gap_rel": 1e-8, "tol_feas": 1e-8, "max_iter": 400}
    if s == "SCS":
        return {"eps_abs": 1e-8, "eps_rel": 1e-8, "max_iters": 200000}
    raise ValueError(f"solver = {solver!r}: supported solvers are 'CLARABEL' and 'SCS'")


def _solve(name: str, objective, constraints: list, solver: str,
           allow_inaccurate: bool = False, diagnose=None) -> tuple:
    """Solve with explicit tolerances; a failure is a :class:`SolverFailure` naming ``name``,
    with ``diagnose()`` (the phase-1 text, :func:`_phase1`) appended when given."""
    prob = cp.Problem(cp.Minimize(objective), constraints)
    opts = solver_options(solver)
    t0 = time.perf_counter()
    try:
        with warnings.catch_warnings():
            # an inaccurate status is handled below (rejected unless allow_inaccurate)
            warnings.filterwarnings("ignore", message="Solution may be inaccurate")
            prob.solve(solver=str(solver).upper(), **opts)
    except cp.error.SolverError as e:
        # cvxpy's own advice ("Try another solver, or solve with verbose=True ...") is for
        # its API users; ours is the diagnosis
        raise SolverFailure(f"{name}: solver {solver} failed ({str(e).split('.')[0]})"
                            + (diagnose() if diagnose else "")) from None
    dt = time.perf_counter() - t0
    ok = (cp.OPTIMAL, cp.OPTIMAL_INACCURATE) if allow_inaccurate else (cp.OPTIMAL,)
    if prob.status not in ok:
        raise SolverFailure(f"{name}: solver {solver} returned status '{prob.status}'"
                            + (diagnose() if diagnose else ""))
    import importlib.metadata as md
    pkg = {"CLARABEL": "clarabel", "SCS": "scs"}[str(solver).upper()]
    info = {"name": str(solver).upper(), "version": md.version(pkg), "status": prob.status,
            "tolerances": opts, "strictness_margin": EPS, "solve_time_s": dt,
            "cvxpy": cp.__version__}
    return prob, info


#: phase-1 diagnosis of a failed synthesis: gamma is searched up to this bound
PHASE1_GAMMA_MAX = 1e3


def _phase1(what: str, build, solver: str) -> str:
    """Why a synthesis failed: ``max t`` s.t. every strict LMI holds with margin ``t``.

    ``build(t, g)`` returns the constraints with ``t`` in place of the strictness margin and
    ``g = gamma^2``. ``t < 0`` proves that no gain with ``gamma <= PHASE1_GAMMA_MAX`` meets
    them (the LMIs are infeasible); ``t > 0`` means they are feasible and the failure was the
    solver's. Returns the text to append to the failure message ("" if phase 1 fails too).
    """
    g = cp.Variable(name="gamma2")
    tv, status = phase1.max_margin(lambda t: build(t, g) + [g <= PHASE1_GAMMA_MAX ** 2],
                                   solver, solver_options(solver))
    if status not in (cp.OPTIMAL, cp.OPTIMAL_INACCURATE) or tv is None:
        return ""
    if status == cp.OPTIMAL_INACCURATE:                   # an inaccurate t proves nothing
        return (f"; a phase-1 problem (max t s.t. every LMI of {what} <= -t I), solved only "
                f"inaccurately, gives t = {tv:.3g}: this suggests that the LMIs are "
                f"{'infeasible' if tv < 0 else 'feasible'}, without proving it")
    if tv < 0:
        return (f"; infeasible: the phase-1 problem max t s.t. every LMI of {what} <= -t I "
                f"(gamma <= {PHASE1_GAMMA_MAX:g}) gives t = {tv:.3g} < 0")
    other = "SCS" if str(solver).upper() == "CLARABEL" else "CLARABEL"
    return (f"; the LMIs are feasible (phase-1 margin t = {tv:.3g}): the solver failed "
            f"numerically at the minimum of gamma (--solver {other} may succeed)")


def _fixed_gain_structure(sp: lm.ScaledPlant, Kx_s: np.ndarray) -> lm.Structure:
    """``Xbar`` free symmetric and ``Kbar = K Xbar`` for a *fixed* gain (analysis LMIs)."""
    n = sp.n
    Xb = cp.Variable((n, n), symmetric=True, name="Xbar")
    return lm.Structure(Xb, Kx_s @ Xb, {"Xbar": Xb}, [Xb >> EPS * np.eye(n)], False)


def _gain(st: lm.Structure, sp: lm.ScaledPlant) -> np.ndarray:
    if st.sof:
        return st.variables["Y_R"].value @ np.linalg.inv(st.variables["X_R"].value)  # K = Y_R X_R^-1
    Ks = st.Kb.value @ np.linalg.inv(st.Xb.value)     # K = Kbar Xbar^-1 on the scaled state
    return Ks @ np.linalg.inv(sp.S)                   # on the physical state


def _values(st: lm.Structure, extra: dict) -> dict:
    v = {"Xbar": np.asarray(st.Xb.value), "Kbar": np.asarray(st.Kb.value)}
    for k, var in st.variables.items():
        v[k] = np.asarray(var.value)
    for k, var in extra.items():
        v[k] = np.asarray(var.value)
    return v


def solve_full(plant, sof: bool, r: float, L=None, solver: str = "CLARABEL",
               analyze: bool = True) -> RawSolution:
    """Seed 001 Theorem 3 (SOF, eqs. (29)-(30)) or its state-feedback counterpart; min gamma^2.

    Parameters
    ----------
    plant : LTIPlant
        ``synthesis.plant.quarter_car()``.
    sof : bool
        Static output feedback with eq. (22) when True; state feedback ``Kbar = K X`` otherwise.
    r : float
        Constraint parameter of eq. (30) (the paper: 0.16).
    L : ndarray, optional
        Free matrix of eq. (22) (SOF only); None means ``L = 0``.
    solver : str
    analyze : bool
        When False, skip the fixed-gain certificate LMIs (``analyze_full``): ``status`` is then
        the synthesis status, ``values`` holds only ``"synthesis"`` and ``gamma2`` is still
        ``(1 + BACKOFF) x`` the infimum. For callers that only need the gain and gamma (the
        start of the ff search), never for a certified design.

    Returns
    -------
    RawSolution
    """
    sp = lm.scaled(plant)
    name = "Theorem 3 (29)-(30)" + (" SOF" if sof else " state feedback")

    def build(st, g, m=EPS):  # noqa: D401 -- (29)-(30) on a structure, strictness margin m
        M29 = lm.lmi29(sp, st.Xb, st.Kb, g)
        cons = list(st.constraints) + [M29 << -m * np.eye(M29.shape[0])]
        return cons + [M >> m * np.eye(M.shape[0]) for M in lm.lmi30_rows(sp, st.Xb, st.Kb, r)]

    st = lm.structure(sp, sof, L, EPS)
    g = cp.Variable(name="gamma2")
    prob, info = _solve(name + " (synthesis, min gamma^2)", g, build(st, g), solver,
                        diagnose=lambda: _phase1(
                            "(29)-(30)", lambda t, g1: build(lm.structure(sp, sof, L, t), g1, t),
                            solver))
    K = _gain(st, sp)
    syn = _values(st, {})
    g_min = float(g.value)
    # certificate LMIs at the fixed gain, gamma^2 backed off by BACKOFF
    g_claim = g_min * (1.0 + BACKOFF)
    if not analyze:
        info.update({"gamma2_min": g_min, "backoff": BACKOFF, "analysis_status": "skipped"})
        return RawSolution(name, info["status"], g_claim, K, {"synthesis": syn}, sp, sof, st.R,
                           st.N, st.L, info)
    Xa, info2 = analyze_full(plant, K, sof, r, g_claim, ANALYSIS_SOLVER)
    info.update({"gamma2_min": g_min, "backoff": BACKOFF, "analysis_status": info2["status"],
                 "analysis_solver": ANALYSIS_SOLVER,
                 "solve_time_s": info["solve_time_s"] + info2["solve_time_s"]})
    Kx = K @ plant.C if sof else K
    vals = {"Xbar": Xa, "Kbar": Kx @ sp.S @ Xa, "synthesis": syn}
    return RawSolution(name, info2["status"], g_claim, K, vals, sp, sof, st.R, st.N, st.L, info)


def analyze_full(plant, K, sof: bool, r: float, gamma2: float, solver: str = "CLARABEL") -> tuple:
    """Eqs. (29)-(30) for a *fixed* gain: find ``X > 0`` at the given ``gamma^2`` (feasibility).

    Parameters
    ----------
    plant : LTIPlant
    K : ndarray
        Normalized gain (on y if ``sof`` else on x).
    sof : bool
    r : float
    gamma2 : float
    solver : str

    Returns
    -------
    (X, info) : (ndarray, dict)
        ``X`` in the scaled coordinates of ``seed001_lmi.scaled(plant)``.

    Raises
    ------
    SolverFailure
        When the LMIs are infeasible at this level (or the solver fails).
    """
    sp = lm.scaled(plant)
    Kx = np.asarray(K) @ plant.C if sof else np.asarray(K)
    sta = _fixed_gain_structure(sp, Kx @ sp.S)
    M29 = lm.lmi29(sp, sta.Xb, sta.Kb, gamma2)
    cons = list(sta.constraints) + [M29 << -EPS * np.eye(M29.shape[0])]
    cons += [M >> EPS * np.eye(M.shape[0]) for M in lm.lmi30_rows(sp, sta.Xb, sta.Kb, r)]
    _, info = _solve("Theorem 3 (29)-(30) analysis at fixed K", 0 * cp.trace(sta.Xb), cons, solver)
    return np.asarray(sta.Xb.value), info


def solve_finite(plant, sof: bool, variant: str, band_hz: tuple, r: float, eta: float,
                 a1: float, b1: float, c1: float, a2: float = 1.0, b2: float = 1.0,
                 mu: float = 0.0, lam: float = 1.0, L=None, solver: str = "CLARABEL") -> RawSolution:
    """Seed 001 Corollary 1 / Theorem 2 (variant "paper") or the project's ff variant ("ff").

    Parameters
    ----------
    plant : LTIPlant
    sof : bool
        Theorem 2 (SOF, eq. (22)) when True, Corollary 1 (state feedback) otherwise.
    variant : {"paper", "ff"}
        "paper": LMIs (19)-(21) with (20) as reconstructed from the GKYP lemma.
        "ff": (19), (21) and :func:`synthesis.seed001_lmi.lmi20_ff` in place of (20).
    band_hz : (float, float)
        ``(w1, w2)`` in Hz.
    r, eta, a1, b1, c1, a2, b2 : float
        Seed 001 design parameters (sec. 3: 0.3, 150, 1e-5, 1.8, 3.233, 1, 1).
    mu, lam : float
        Slack scalars of the ff variant (unused by "paper").
    L : ndarray, optional
        Free matrix of eq. (22); None means 0.
    solver : str

    Returns
    -------
    RawSolution
        ``gamma2`` is the certified level ``(1 + BACKOFF)`` times the synthesis infimum;
        ``values`` are those of the analysis LMIs at the fixed gain, ``values["synthesis"]`` the
        synthesis variables.
    """
    if variant not in ("paper", "ff"):
        raise ValueError(f"variant = {variant!r}: expected 'paper' or 'ff'")
    f1, f2 = float(band_hz[0]), float(band_hz[1])
    if not (0.0 <= f1 < f2):
        raise ValueError(f"band_hz = {band_hz!r}: need 0 <= w1 < w2")
    w1, w2 = 2 * np.pi * f1, 2 * np.pi * f2
    sp = lm.scaled(plant)
    n = sp.n
    name = (("Theorem 2 (23)-(25)" if sof else "Corollary 1 (19)-(21)") if variant == "paper"
            else ("ff SOF" if sof else "ff state feedback") + " (19), (21), ff-(20)")
    name += f" band {f1:g}-{f2:g} Hz"

    def build(st, g, m=EPS):        # strictness margin m
        Ps = cp.Variable((n, n), symmetric=True, name="Ps_bar")
        P = cp.Variable((n, n), symmetric=True, name="P_bar")
        Q = cp.Variable((n, n), symmetric=True, name="Q_bar")
        cons = list(st.constraints) + [Ps >> m * np.eye(n), Q >> m * np.eye(n)]
        M19 = lm.lmi19(sp, st.Xb, st.Kb, Ps, eta, a1, b1, c1)
        cons.append(M19 << -m * np.eye(M19.shape[0]))
        cons += [M >> m * np.eye(M.shape[0]) for M in lm.lmi21_rows(sp, st.Xb, st.Kb, Ps, r)]
        if variant == "paper":
            M20 = lm.lmi20_paper(sp, st.Xb, st.Kb, P, Q, g, w1, w2, a2, b2)
        else:
            M20 = lm.lmi20_ff(sp, st.Xb, st.Kb, P, Q, g, w1, w2, mu, lam)
        cons.append(M20 << -m * np.eye(M20.shape[0]))
        return cons, {"Ps_bar": Ps, "P_bar": P, "Q_bar": Q}

    st = lm.structure(sp, sof, L, EPS)
    g = cp.Variable(name="gamma2")
    cons, extra = build(st, g)
    prob, info = _solve(name + " (synthesis, min gamma^2)", g, cons, solver,
                        diagnose=lambda: _phase1(
                            "(19)-(21)",
                            lambda t, g1: build(lm.structure(sp, sof, L, t), g1, t)[0], solver))
    K = _gain(st, sp)
    syn = _values(st, extra)
    g_min = float(g.value)
    Kx = K @ plant.C if sof else K
    sta = _fixed_gain_structure(sp, Kx @ sp.S)
    g_claim = g_min * (1.0 + BACKOFF)
    cons2, extra2 = build(sta, g_claim)
    prob2, info2 = _solve(name + " (analysis at fixed K)", 0 * cp.trace(sta.Xb), cons2,
                          ANALYSIS_SOLVER)
    info.update({"gamma2_min": g_min, "backoff": BACKOFF, "analysis_status": prob2.status,
                 "analysis_solver": ANALYSIS_SOLVER,
                 "solve_time_s": info["solve_time_s"] + info2["solve_time_s"]})
    vals = _values(sta, extra2)
    vals["synthesis"] = syn
    return RawSolution(name, prob2.status, g_claim, K, vals, sp, sof, st.R, st.N, st.L, info)


def l_from_state_feedback(sp: lm.ScaledPlant, Xbar: np.ndarray) -> np.ndarray:
    """Seed 001 eq. (27): ``L = N^+ Xbar C^T (C Xbar C^T)^-1`` from a state-feedback solution.

    Parameters
    ----------
    sp : ScaledPlant
        Coordinates in which ``Xbar`` was computed.
    Xbar : ndarray
        The (scaled) LMI variable of the state-feedback problem.

    Returns
    -------
    ndarray, shape (n - q, q)
    """
    N = sla.null_space(sp.C)
    C = sp.C
    return np.linalg.pinv(N) @ Xbar @ C.T @ np.linalg.inv(C @ Xbar @ C.T)


def solve_gkyp_bound(sp: lm.ScaledPlant, Acl_s: np.ndarray, C1cl_s: np.ndarray, band_hz: tuple,
                     solver: str = "CLARABEL", gamma2_hint: float | None = None) -> tuple:
    """Smallest band-limited gain bound certified by the GKYP lemma for a fixed closed loop.

    Parameters
    ----------
    sp : ScaledPlant
    Acl_s, C1cl_s : ndarray
        Closed-loop matrices in the scaled coordinates of ``sp``.
    band_hz : (float, float)
    solver : str
    gamma2_hint : float, optional
        Starting level when the infimum problem fails numerically (e.g. a sweep estimate).

    Returns
    -------
    (gamma2, values, info) : (float, dict, dict)
        ``values`` holds ``P``, ``Q`` (scaled coordinates).
    """
    n = sp.n
    w1, w2 = 2 * np.pi * band_hz[0], 2 * np.pi * band_hz[1]
    P = cp.Variable((n, n), symmetric=True, name="P")
    Q = cp.Variable((n, n), symmetric=True, name="Q")
    g = cp.Variable(name="gamma2")
    M = lm.gkyp_analysis(Acl_s, sp.B1, C1cl_s, P, Q, g, w1, w2)
    cons = [Q >> EPS * np.eye(n), M << -EPS * np.eye(M.shape[0])]
    name = f"GKYP analysis {band_hz[0]:g}-{band_hz[1]:g} Hz"
    # stage 1: the infimum (the LMI is singular there, so 'optimal_inaccurate' is accepted; if
    # the solver fails outright, start from ``gamma2_hint``); stage 2: feasibility at
    # gamma^2 = (1 + backoff) * start, which must return 'optimal' (backoff grows x10 if not).
    try:
        _solve(name + " (infimum)", g, cons, solver, allow_inaccurate=True)
        g_start, start = float(g.value), "infimum"
    except SolverFailure:
        if gamma2_hint is None:
            raise
        g_start, start = float(gamma2_hint), "hint"
    last = None
    for backoff in (GKYP_BACKOFF, 10 * GKYP_BACKOFF, 100 * GKYP_BACKOFF):
        g_claim = g_start * (1.0 + backoff)
        try:
            prob, info = _solve(name + " (feasibility)", cp.trace(Q) * 0.0,
                                [Q >> EPS * np.eye(n), g == g_claim,
                                 M << -EPS * np.eye(M.shape[0])], solver)
            break
        except SolverFailure as e:
            last = e
    else:
        raise last
    info["gamma2_start"] = g_start
    info["gamma2_start_from"] = start
    info["backoff"] = backoff
    return g_claim, {"P": np.asarray(P.value), "Q": np.asarray(Q.value)}, info
