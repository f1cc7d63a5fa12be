"""Sweep-metric refinement of a seed 000 state feedback, then certification of the fixed gain.

Method ``seed000_refined`` (docs/seed000.md, "Sweep-metric refinement"):

1. **Start** from the LMI design ``seed000_hinf`` (:func:`synthesis.seed000.solve_hinf`).
2. **Refine** (:func:`refine`): maximize the GB/T 4970 sweep metric itself -- the mean over the
   sweep speeds of the per-speed improvement of the peak body (and/or pitch) acceleration,
   seed 000 sec. 4.4 -- over all entries of K, subject to lower bounds on improvements and to
   ``max |u| <= (1 - force_margin) u_max`` and ``max |travel| <= (1 - travel_margin) z_max`` on
   a dense speed grid (the sweep's grid alone would let force peaks between its speeds exceed
   the limit), for the linear half car on the bump simulated exactly (ZOH, the co-simulation's
   step). The peaks are maxima over time and speed, so the problem is non-smooth; it is solved
   as a semi-infinite program (local reduction + exchange): each peak is replaced by an
   epigraph constraint at its local maximum, whose instant is tracked as K changes (the
   gradient of a peak is that of the response at its instant, Danskin's theorem); SLSQP
   (scipy) solves the resulting smooth problem inside a trust region; the full sweep is
   re-simulated, new local maxima join the candidates and the step is accepted only if the
   full simulation confirms a lower l1 merit. Responses and their exact gradients with
   respect to K come in closed form (modal step responses of the closed loop to the
   piecewise-constant road velocity; Daleckii-Krein for the derivative of the matrix
   function), equal to the ZOH simulation at the grid points.
3. **Certify** the fixed gain (:func:`analyse_fixed_gain`, then
   :func:`synthesis.seed000.certify`): with K fixed, ``Nb = K Qb`` and the seed 000 LMIs
   (23)-(25) (convex congruent form) are linear in ``(Qb, g^2)``; minimum ``g^2`` subject to
   them is an SDP (cvxpy). The solution is checked like every design (LMIs rebuilt in numpy in
   both forms, ``K = N Q^-1``, Hurwitz, H-infinity norm by two methods <= gamma, simulated
   sweep and energy-scaled bumps), plus force and travel on the dense speed grid and the
   improvement targets.

The LMI certificate guarantees for such a gain what it guarantees for the LMI design: the
H-infinity bound gamma, and the travel/tyre and force bounds for disturbances of energy
<= w_max / w_u. The sweep figures (improvements, force and travel on the real bump) are
simulated, not LMI guarantees -- as for ``seed000_hinf``, whose bump too lies far outside
its certified energy.
"""
from __future__ import annotations

import time

import cvxpy as cp
import numpy as np
import scipy.linalg as sla
from scipy.optimize import minimize

from synthesis import seed000 as s0
from synthesis.certificate import is_hurwitz
from synthesis.gains import controller_parameters
from synthesis.plant import half_car, plant_record
from synthesis.result import DesignResult

__all__ = ["OBJECTIVE", "refine", "analyse_fixed_gain",
           "energy_to_peak_limits", "dense_speeds", "design_refined"]

# responses used by the refinement, in this order (rows of _responses)
_ROWS = ("body", "pitch", "travel_front", "travel_rear", "u_front", "u_rear")
# maximize the body improvement with pitch >= 25 % plus 0.2 points of margin
OBJECTIVE = {"weights": {"body": 1.0}, "min_improvement": {"pitch": 0.252}}
DENSE_STEP_KMH = 0.5      # speed grid of the force/travel constraints during the refinement
CHECK_STEP_KMH = 0.1      # speed grid of the certificate's dense force/travel check


def dense_speeds(speeds_kmh, step):
    """The speed range of ``speeds_kmh`` on a grid of ``step`` km/h, with the speeds themselves.

    Parameters
    ----------
    speeds_kmh : array_like
    step : float

    Returns
    -------
    ndarray
        Sorted speeds (km/h).
    """
    v = np.asarray(speeds_kmh, dtype=float)
    grid = np.arange(v.min(), v.max() + 0.5 * step, step)
    return np.unique(np.round(np.concatenate([v, grid[grid <= v.max()]]), 9))


def _input_steps(dq):
    """Step changes of a piecewise-constant disturbance ``dq`` (n_speeds, n_w, n_steps).

    Returns
    -------
    (k, c, d) : ndarray, (n_speeds, M)
        Per speed, padded: step index where the change starts, channel, size (0 = padding).
    """
    d = np.diff(dq, axis=2, prepend=0.0)
    # the road velocity (q(t_k+1) - q(t_k)) / dt is constant up to rounding between corners
    d[np.abs(d) <= 1e-9 * max(np.abs(dq).max(), 1e-300)] = 0.0
    ns = dq.shape[0]
    idx = [np.nonzero(d[i]) for i in range(ns)]
    m = max(1, max(len(c) for c, _ in idx))
    kk = np.zeros((ns, m), dtype=int)
    cc = np.zeros((ns, m), dtype=int)
    dd = np.zeros((ns, m))
    for i, (c, k) in enumerate(idx):
        kk[i, :len(k)], cc[i, :len(k)], dd[i, :len(k)] = k, c, d[i][c, k]
    return kk, cc, dd


def _modes(plant, K, nw, Cout=None):
    """Modal form of the closed loop's responses (:data:`_ROWS` order, or ``Cout x``) to the
    disturbance.

    A real matrix has real eigenvalues or conjugate pairs: one of each pair is kept, weight 2,
    so that ``y = Re sum_n Wl[:, n] phi_n Wr[n]``.
    """
    lam, V = np.linalg.eig(plant.A + plant.B2 @ K)
    keep = lam.imag >= 0
    wt = np.where(lam.imag > 0, 2.0, 1.0)[keep]
    if Cout is None:
        Cout = np.vstack([plant.C1 + plant.D1 @ K, np.eye(plant.A.shape[0])[:2], K])
    Wl = (Cout @ V)[:, keep] * wt
    Wr = np.linalg.solve(V, plant.B1[:, :nw])[keep]
    return lam[keep], Wl, Wr


def _phi(lam, tau):
    """``(exp(lam tau) - 1) / lam``: the step response of a mode (0 for tau <= 0)."""
    return (np.exp(tau[..., None] * lam) - 1.0) / lam


def _responses(plant, K, steps, nw, nt, dt, Cout=None):
    """Time histories (6, n_speeds, n_steps) of :data:`_ROWS` at ``t_1 .. t_n``, closed form.

    Sum of shifted step responses ``C (exp(Acl tau) - I) Acl^-1 B1`` of the loop, one per change
    of the piecewise-constant disturbance: equal to the exact ZOH simulation of
    :func:`synthesis.seed000.simulate_sweep` at the grid points (test: 1e-11 relative), and
    about 20 times faster.
    """
    lam, Wl, Wr = _modes(plant, K, nw, Cout)
    S = np.ascontiguousarray(np.einsum("on,tn,nc->cot", Wl, _phi(lam, np.arange(1, nt + 1) * dt),
                                       Wr).real)                  # (n_w, rows, n_steps)
    kk, cc, dd = steps
    y = np.zeros((Wl.shape[0], kk.shape[0], nt))
    for i, j in zip(*np.nonzero(dd)):
        k = kk[i, j]
        y[:, i, k:] += dd[i, j] * S[cc[i, j], :, :nt - k]
    return y


def _values_gradients(plant, K, steps, pts, nw, dt, grad=True):
    """Responses at the points ``pts = (speed, row, j)`` and their gradients with respect to K.

    Closed form as :func:`_responses`; the gradient of ``f(Acl) = Acl^-1 (exp(Acl tau) - I)``
    in the direction ``B2 dK`` by the Daleckii-Krein formula
    ``V (F o (V^-1 B2 dK V)) V^-1`` with ``F_ab = (f(l_a) - f(l_b)) / (l_a - l_b)``
    (``f'(l_a)`` when ``l_a = l_b``), plus the dependence of the output row on K
    (``D1 dK x`` for body and pitch, ``dK x`` for the forces).

    Returns
    -------
    (y, J) : ndarray (P,), ndarray (P, n_u, n_x)
        ``J`` is None when ``grad`` is false.
    """
    kk, cc, dd = steps
    sp, op, jp = pts
    lam, V = np.linalg.eig(plant.A + plant.B2 @ K)
    Vi = np.linalg.inv(V)
    n, m = plant.A.shape[0], plant.B2.shape[1]
    Cout = np.vstack([plant.C1 + plant.D1 @ K, np.eye(n)[:2], K])
    Dout = np.vstack([plant.D1, np.zeros((2, m)), np.eye(m)])       # d(row)/dK = Dout[o] dK
    U = (Cout @ V)[op]                                              # (P, n)
    tau = (jp[:, None] + 1 - kk[sp]) * dt                           # (P, M)
    act = tau > 0
    tau = np.where(act, tau, 0.0)
    dw = np.where(act, dd[sp], 0.0)
    Wc = (Vi @ plant.B1[:, :nw]).T[cc[sp]] * dw[:, :, None]          # (P, M, n)
    E = np.exp(tau[..., None] * lam)
    f = (E - 1.0) / lam
    h = np.einsum("pmn,pmn->pn", f, Wc)                             # modal state
    x = (h @ V.T).real                                              # state at the point
    y = np.einsum("pn,pn->p", U, h).real
    if not grad:
        return y, None
    # F o (.) summed over the changes: Q_ab = sum_m f_a(tau_m) W_mb, so that
    # sum_m F_ab(tau_m) W_mb = (Q_ab - Q_bb) / (l_a - l_b) for a != b, sum_m f'_a W_ma for a = b
    Q = np.swapaxes(f, 1, 2) @ Wc                                    # (P, n, n)
    dl = lam[:, None] - lam[None, :]
    idx = np.arange(n)
    close = np.abs(dl) <= 1e-9 * np.abs(lam).max()
    if np.any(close[~np.eye(n, dtype=bool)]):
        raise s0.DesignError("refine: repeated closed-loop eigenvalue (defective modal form); "
                             "perturb K0")
    dl[idx, idx] = 1.0
    G = (Q - Q[:, idx, idx][:, None, :]) / dl
    G[:, idx, idx] = np.einsum("pmn,pmn->pn", (tau[..., None] * E - f) / lam, Wc)   # f'(l)
    G *= U[:, :, None]
    J = ((Vi @ plant.B2).T @ G @ V.T).real
    J += Dout[op][:, :, None] * x[:, None, :]
    return y, J


def _local_maxima(h, thr):
    """``(speed, row, j)`` of the local maxima of ``|h|`` (rows, n_speeds, n_steps) at or above
    ``thr`` (rows, n_speeds)."""
    a = np.abs(h)
    m = a >= thr[:, :, None]
    m[:, :, 1:] &= a[:, :, 1:] >= a[:, :, :-1]
    m[:, :, :-1] &= a[:, :, :-1] >= a[:, :, 1:]
    r, sp, j = np.nonzero(m)
    return np.stack([sp, r, j], axis=1)


def _climb(a, jp):
    """Move each index ``jp[i]`` of row ``a[i]`` uphill to its local maximum."""
    r = np.arange(a.shape[0])
    n = a.shape[1]
    for _ in range(n):
        up = a[r, np.minimum(jp + 1, n - 1)] > a[r, jp]
        dn = a[r, np.maximum(jp - 1, 0)] > a[r, jp]
        d = np.where(up, 1, np.where(dn, -1, 0))
        if not d.any():
            return jp
        jp = jp + d
    return jp


def _check_objective(objective):
    """``(weights, min_improvement)`` of a refinement objective; DesignError if malformed."""
    obj = OBJECTIVE if objective is None else objective
    if not isinstance(obj, dict):
        raise s0.DesignError(f"objective: {obj!r}: expected a mapping with 'weights' and "
                             "optionally 'min_improvement'")
    unknown = sorted(set(obj) - {"weights", "min_improvement"})
    if unknown:
        raise s0.DesignError(f"objective: {unknown[0]!r}: unknown key (expected 'weights', "
                             "'min_improvement')")
    out = []
    for part in ("weights", "min_improvement"):
        dct = obj.get(part) or {}
        if not isinstance(dct, dict):
            raise s0.DesignError(f"objective: {part}: {dct!r}: expected a mapping "
                                 "{'body'|'pitch': number}")
        for k, v in dct.items():
            if k not in ("body", "pitch"):
                raise s0.DesignError(f"objective: {part}.{k}: unknown index (expected 'body' "
                                     "or 'pitch')")
            if (isinstance(v, bool) or not isinstance(v, (int, float)) or not np.isfinite(v)
                    or (part == "weights" and v < 0) or (part == "min_improvement" and v >= 1)):
                raise s0.DesignError(f"objective: {part}.{k}: {v!r}: expected a finite number "
                                     + (">= 0" if part == "weights" else "< 1"))
        out.append({k: float(v) for k, v in dct.items()})
    if not any(v > 0 for v in out[0].values()):
        raise s0.DesignError(f"objective: weights: {out[0]}: expected a positive weight on "
                             "'body' or 'pitch'")
    return out[0], out[1]


def refine(plant, K0, u_max, travel_max, speeds_kmh, bump, objective=None,
           constraint_speeds_kmh=None, force_margin=0.01, travel_margin=0.05, speed_floor=0.01,
           alpha=0.5,
           T=s0.T_SIM, dt=s0.DT, max_iter=30, radius=0.2, inner_iter=15, peak_frac=0.95,
           limit_frac=0.9, max_shift=200, memory=3, penalty=10.0, tol=1e-4, feas_tol=1e-3,
           verbose=False):
    """Maximize the GB/T 4970 sweep metric over a static state feedback, starting from ``K0``.

    Trust-region SQP (SLSQP subproblems) on the epigraph form of the peak responses, with
    local reduction (each peak tracked at its instant) and exchange of the candidate peaks
    after each full simulation of the sweep; see the module docstring.

    Parameters
    ----------
    plant : LTIPlant
        Half car (:func:`synthesis.plant.half_car`).
    K0 : ndarray, (2, 8)
        Starting gain (N per state unit), e.g. the LMI design; must be stabilizing.
    u_max : float
        Actuator force limit (N); the sweep must keep ``max |u| <= (1 - force_margin) u_max``.
    travel_max : float or (float, float)
        Suspension travel limit (m), or front and rear limits;
        ``max |travel| <= (1 - travel_margin) travel_max``.
    speeds_kmh : array_like
        Speeds of the sweep over which the improvements are averaged (km/h).
    bump : dict
        Bump parameters (``bump_height``, ``bump_length``, ``t_arrival``, ``wheelbase``; see
        :func:`synthesis.seed000.bump_defaults`).
    objective : dict, optional
        ``{"weights": {"body": wb, "pitch": wp}, "min_improvement": {"pitch": p, ...}}``:
        maximize ``sum w_i I_i`` subject to ``I_i >= p_i``, ``I_i`` the mean over
        ``speeds_kmh`` of ``1 - peak_active / peak_passive`` (seed 000 sec. 4.4). Default
        :data:`OBJECTIVE`.
    constraint_speeds_kmh : array_like, optional
        Speeds at which the force and travel limits are imposed (default: the range of
        ``speeds_kmh`` every :data:`DENSE_STEP_KMH` km/h, plus ``speeds_kmh``).
    force_margin, travel_margin : float
        Relative margins on the limits.
    speed_floor : float
        Minimum improvement of every objective index (body, pitch) at every sweep speed
        (default 0.01: at every speed the peak is at least 1 % below the passive one).
    alpha : float
        Required stability margin: max Re eig(A + B2 K) <= -alpha (1/s).
    T, dt : float
        Duration of each run and simulation step (s).
    max_iter : int
        Iteration limit (one simulation of the full sweep per iteration).
    radius : float
        Initial trust region on each scaled gain ``K_ij x_j,peak / u_max`` (``x_j,peak``: the
        passive peak of state j over the sweep).
    inner_iter : int
        SLSQP iterations per subproblem.
    peak_frac, limit_frac : float
        Candidate peaks: local maxima above ``peak_frac`` times the per-speed peak of an
        objective response, or above ``limit_frac`` times the limit of a constrained one.
    max_shift : int
        Steps a tracked peak instant may move per evaluation (0: candidates stay at the
        instants where they were found).
    memory : int
        Candidates are kept from this many most recent simulated gains.
    penalty : float
        Weight of the violation in the l1 merit ``-sum w_i I_i + penalty * violation``
        (violation: relative excess over a limit or over ``1 - speed_floor`` times a passive
        peak, 10 times the shortfall of an improvement bound, or of the stability margin).
    tol : float
        Stop when a subproblem predicts less merit decrease than this.
    feas_tol : float
        Violation accepted as feasible (and not penalized).
    verbose : bool
        Print one line per iteration.

    Returns
    -------
    dict
        ``K`` (2, 8); ``metrics`` and ``metrics_start``
        (:func:`synthesis.seed000.sweep_metrics` on ``speeds_kmh``, exact ZOH simulation
        :func:`synthesis.seed000.simulate_sweep`) of the refined and the starting gain;
        ``constraint_speeds_kmh``; ``iterations`` (one record per iteration); ``converged``;
        ``time_s``; ``settings``.

    Raises
    ------
    DesignError
        Bad objective, unstable ``K0``, or no gain within the limits found.
    """
    t0 = time.perf_counter()
    w, lo = _check_objective(objective)
    K0 = np.asarray(K0, dtype=float)
    shape, nk = K0.shape, K0.size
    if not is_hurwitz(plant.A + plant.B2 @ K0)[0]:
        raise s0.DesignError("refine: K0 does not stabilize the plant (eig(A + B2 K0) not in the "
                             "open left half-plane)")
    v_obj = np.asarray(speeds_kmh, dtype=float)
    v_con = (dense_speeds(v_obj, DENSE_STEP_KMH) if constraint_speeds_kmh is None
             else np.asarray(constraint_speeds_kmh, dtype=float))
    v_all = np.unique(np.round(np.concatenate([v_obj, v_con]), 9))
    iobj = np.searchsorted(v_all, np.round(v_obj, 9))
    dq = s0.bump_inputs(v_all, bump=bump, T=T, dt=dt)
    ns, nw, nt = dq.shape
    no = v_obj.size
    steps = _input_steps(dq)
    h0 = _responses(plant, np.zeros_like(K0), steps, nw, nt, dt)
    P0 = {o: np.abs(h0[_ROWS.index(o), iobj]).max(axis=1) for o in ("body", "pitch")}
    cap = np.full(len(_ROWS), np.inf)
    cap[2:4] = (1 - travel_margin) * np.broadcast_to(np.asarray(travel_max, dtype=float), (2,))
    cap[4:6] = (1 - force_margin) * u_max
    objs = [o for o in ("body", "pitch") if o in w or o in lo]
    eslot = np.full(ns, -1)                # speed index -> position among the objective speeds
    eslot[iobj] = np.arange(no)
    # gains scaled by u_max / (passive peak of each state over the sweep): a unit change of a
    # scaled gain changes the force by about u_max at that state's peak
    xpk = np.abs(_responses(plant, np.zeros_like(K0), steps, nw, nt, dt,
                            np.eye(plant.A.shape[0]))).max(axis=(1, 2))
    scale = np.broadcast_to(u_max / np.maximum(xpk, 1e-12 * xpk.max()), shape).copy()
    sv = scale.ravel()
    ne = len(objs) * no
    nx = nk + ne + 1                       # variables (dk, e, v) of the subproblem

    def improvements(pk_rows):
        return {o: float(np.mean(1 - pk_rows[o] / P0[o])) for o in pk_rows}

    def violation(excess, imp, sa, ratio):
        """excess: largest relative excess over a limit; ratio: largest active / passive peak
        of an objective index at a sweep speed."""
        return max([excess, ratio - (1.0 - speed_floor)]
                   + [10.0 * (v - imp[o]) for o, v in lo.items()]
                   + [(sa + alpha) / max(alpha, 1.0)])

    def merit(imp, viol):
        return -sum(wv * imp[o] for o, wv in w.items()) + penalty * max(viol - feas_tol, 0.0)

    def evaluate(k):
        """Full sweep at scaled gain k."""
        K = k.reshape(shape) * scale
        h = _responses(plant, K, steps, nw, nt, dt)
        pk = np.abs(h).max(axis=2)
        imp = improvements({o: pk[_ROWS.index(o), iobj] for o in ("body", "pitch")})
        sa = float(np.max(np.linalg.eigvals(plant.A + plant.B2 @ K).real))
        ratio = max(float(np.max(pk[_ROWS.index(o), iobj] / P0[o])) for o in objs)
        viol = violation(float(np.max(pk[2:] / cap[2:, None])) - 1.0, imp, sa, ratio)
        return {"k": k, "h": h, "pk": pk, "imp": imp, "sa": sa, "viol": viol,
                "merit": merit(imp, viol)}

    def candidates(st):
        thr = np.full(st["h"].shape[:2], np.inf)
        for o in objs:
            thr[_ROWS.index(o), iobj] = peak_frac * st["pk"][_ROWS.index(o), iobj]
        thr[2:] = limit_frac * cap[2:, None]
        return _local_maxima(st["h"], thr)

    def sqp_step(st, pts, rad):
        """SLSQP on the epigraph model at the candidate peaks within |dk| <= rad.

        Variables: scaled gain step dk, one epigraph variable per objective index and speed,
        one elastic variable v (the subproblem is always feasible). Returns the step and the
        merit of the model there (exact at the candidates)."""
        sp, op, jp = pts.T
        sign = np.sign(st["h"][op, sp, jp])
        sign[sign == 0] = 1.0
        # every candidate to its local maximum at the current gain; duplicates dropped
        jp = _climb(st["h"][op, sp] * sign[:, None], jp)
        _, keep = np.unique(np.stack([sp, op, jp, sign], axis=1), axis=0, return_index=True)
        sp, op, jp, sign = sp[keep], op[keep], jp[keep], sign[keep]
        is_obj = op < 2
        ecol = np.zeros(op.size, dtype=int)
        for o in objs:
            sel = op == _ROWS.index(o)
            ecol[sel] = nk + objs.index(o) * no + eslot[sp[sel]]
        capp = cap[op]
        n_pts[0] = op.size
        jtrack = [jp]
        memo = {}

        def track(K):
            """Hill climb of every peak instant from where it was at the last evaluation."""
            j = jtrack[0].copy()
            if max_shift == 0:              # fixed instants (for the study of this choice)
                return j
            nb = np.clip(np.concatenate([j - 1, j, j + 1]), 0, nt - 1)
            y3 = _values_gradients(plant, K, steps, (np.tile(sp, 3), np.tile(op, 3), nb), nw, dt,
                                   grad=False)[0].reshape(3, -1) * sign
            d = np.where((y3[2] > y3[1]) & (y3[2] >= y3[0]), 1, np.where(y3[0] > y3[1], -1, 0))
            yc = y3.max(axis=0)
            j = np.clip(j + d, 0, nt - 1)
            act = np.flatnonzero(d)
            for _ in range(max_shift):
                if act.size == 0:
                    break
                jn = np.clip(j[act] + d[act], 0, nt - 1)
                yn = _values_gradients(plant, K, steps, (sp[act], op[act], jn), nw, dt,
                                       grad=False)[0] * sign[act]
                up = yn > yc[act]
                j[act[up]], yc[act[up]] = jn[up], yn[up]
                act = act[up]
            jtrack[0] = j
            return j

        def ev(dk):
            key = dk.tobytes()
            if key not in memo:
                K = (st["k"] + dk).reshape(shape) * scale
                y, J = _values_gradients(plant, K, steps, (sp, op, track(K)), nw, dt)
                lam, V = np.linalg.eig(plant.A + plant.B2 @ K)
                i = int(np.argmax(lam.real))
                # d lambda_i / dK = (V^-1 B2)_i (x) V[:, i]  (first-order eigenvalue perturbation)
                gs = np.outer(np.linalg.solve(V, plant.B2)[i], V[:, i]).real.ravel() * sv
                memo.clear()
                memo[key] = (y * sign, J.reshape(op.size, nk) * (sign[:, None] * sv),
                             float(lam[i].real), gs)
            return memo[key]

        c = np.zeros(nx)                    # objective: sum w mean(e / P0) + penalty v
        for o, wv in w.items():
            i = objs.index(o)
            c[nk + i * no: nk + (i + 1) * no] = wv / (no * P0[o])
        c[-1] = penalty
        # linear rows: 10 (I_o - lo_o) + v >= 0 (I_o = 1 - mean(e/P0)) and, per objective index
        # and sweep speed, 1 - floor - e/P0 + v >= 0 (never worse than passive by default)
        A_lo = np.zeros((len(lo) + ne, nx))
        b_lo = np.zeros(len(lo) + ne)
        for r, (o, v) in enumerate(lo.items()):
            i = objs.index(o)
            A_lo[r, nk + i * no: nk + (i + 1) * no] = -10.0 / (no * P0[o])
            b_lo[r] = 10.0 * (1.0 - v)
        for i, o in enumerate(objs):
            rr = len(lo) + i * no + np.arange(no)
            A_lo[rr, nk + i * no + np.arange(no)] = -1.0 / P0[o]
            b_lo[rr] = 1.0 - speed_floor
        A_lo[:, -1] = 1.0

        def fcon(x):
            y, _, sa, _ = ev(x[:nk])
            pts_c = np.where(is_obj, x[ecol] - y, 1.0 - y / capp + x[-1])
            stab = -(sa + alpha) / max(alpha, 1.0) + x[-1]
            return np.concatenate([pts_c, A_lo @ x + b_lo, [stab]])

        def gcon(x):
            _, J, _, gs = ev(x[:nk])
            G = np.zeros((op.size + len(A_lo) + 1, nx))
            G[:op.size, :nk] = np.where(is_obj[:, None], -J, -J / capp[:, None])
            rows = np.flatnonzero(is_obj)
            G[rows, ecol[rows]] = 1.0
            G[np.flatnonzero(~is_obj), -1] = 1.0
            G[op.size:op.size + len(A_lo)] = A_lo
            G[-1, :nk] = -gs / max(alpha, 1.0)
            G[-1, -1] = 1.0
            return G

        x0 = np.concatenate([np.zeros(nk), np.concatenate([st["pk"][_ROWS.index(o), iobj]
                                                           for o in objs]),
                             [max(st["viol"], 0.0)]])
        bounds = [(-rad, rad)] * nk + [(0.0, None)] * (ne + 1)
        r = minimize(lambda x: c @ x, x0, jac=lambda x: c, method="SLSQP", bounds=bounds,
                     constraints=[{"type": "ineq", "fun": fcon, "jac": gcon}],
                     options={"maxiter": inner_iter, "ftol": 1e-12})
        dk = np.clip(r.x[:nk], -rad, rad)
        y, _, sa, _ = ev(dk)                # the model at dk: peaks at the candidates
        pk = {o: np.zeros(no) for o in objs}
        for o in objs:
            sel = op == _ROWS.index(o)
            np.maximum.at(pk[o], eslot[sp[sel]], y[sel])
        imp = improvements(pk)
        excess = float(np.max(y[~is_obj] / capp[~is_obj], initial=0.0)) - 1.0
        ratio = max(float(np.max(pk[o] / P0[o])) for o in objs)
        return dk, merit(dict(st["imp"], **imp), violation(excess, dict(st["imp"], **imp), sa,
                                                           ratio))

    cur = evaluate((K0 / scale).ravel())
    start_merit = cur["merit"]
    recent = [candidates(cur)]
    log = []
    rad = radius
    converged = False
    n_pts = [0]
    for it in range(max_iter):
        pts = np.unique(np.concatenate(recent), axis=0)
        try:
            dk, m_model = sqp_step(cur, pts, rad)
        except (s0.DesignError, np.linalg.LinAlgError):   # defective modal form at a trial gain
            rad *= 0.5
            continue
        pred = cur["merit"] - m_model
        if pred < tol:
            converged = True
            break
        cand = evaluate(cur["k"] + dk)
        recent = (recent + [candidates(cand)])[-memory:]
        ratio = (cur["merit"] - cand["merit"]) / pred
        ok = ratio > 0.01
        step = float(np.max(np.abs(dk)))
        rec = {"iteration": it, "accepted": bool(ok), "radius": rad, "step": step,
               "ratio": float(ratio), "merit": cand["merit"], "violation": cand["viol"],
               "candidates": n_pts[0], "body": cand["imp"]["body"],
               "pitch": cand["imp"]["pitch"], "max_u": float(cand["pk"][4:].max()),
               "max_travel": float(cand["pk"][2:4].max()), "time_s": time.perf_counter() - t0}
        log.append(rec)
        if verbose:
            print(f"  refine {it:2d}: {'accept' if ok else 'reject'} radius {rad:.3g} ratio "
                  f"{ratio:+.2f}: body {100 * rec['body']:.3f} % pitch {100 * rec['pitch']:.3f} % "
                  f"max |u| {rec['max_u']:.1f} N travel {1e3 * rec['max_travel']:.1f} mm "
                  f"{rec['candidates']} peaks ({rec['time_s']:.1f} s)", flush=True)
        if ok:
            cur = cand
        if ratio > 0.75 and step >= 0.99 * rad:
            rad = min(2.0 * rad, 4.0)
        elif ratio < 0.25:
            rad = 0.5 * step
        if rad < 1e-4:
            converged = True
            break
    if cur["viol"] > feas_tol:
        raise s0.DesignError(f"refine: no gain within the limits found from K0 (relative violation "
                             f"{cur['viol']:.3g} > {feas_tol:g} after {len(log)} iterations)")
    K = cur["k"].reshape(shape) * scale
    dq_obj = dq[iobj]
    passive = s0.simulate_sweep(plant, np.zeros_like(K0), dq_obj, dt=dt)
    return {"K": K,
            "metrics": s0.sweep_metrics(s0.simulate_sweep(plant, K, dq_obj, dt=dt), passive),
            "metrics_start": s0.sweep_metrics(s0.simulate_sweep(plant, K0, dq_obj, dt=dt), passive),
            "constraint_speeds_kmh": v_con.tolist(), "iterations": log, "converged": converged,
            "merit_start": start_merit, "merit": cur["merit"], "time_s": time.perf_counter() - t0,
            "settings": {"u_max": u_max, "travel_max": np.asarray(travel_max, float).tolist(),
                         "force_margin": force_margin, "travel_margin": travel_margin,
                         "speed_floor": speed_floor, "alpha": alpha,
                         "objective": {"weights": w, "min_improvement": lo},
                         "speeds_kmh": v_obj.tolist(), "bump": bump, "T": T, "dt": dt,
                         "max_iter": max_iter, "radius": radius, "inner_iter": inner_iter,
                         "peak_frac": peak_frac, "limit_frac": limit_frac, "max_shift": max_shift,
                         "memory": memory, "penalty": penalty, "tol": tol, "feas_tol": feas_tol}}


def energy_to_peak_limits(plant, K):
    """Largest disturbance energies for which a fixed K could be certified by (24) and (25).

    With ``g -> inf``, (23) only requires ``Qb > W`` (W: controllability Gramian of the closed
    loop), so (24)/(25) are feasible exactly for ``w < z_i,max^2 / (c_i W c_i')`` (the inverse
    squared energy-to-peak gains of the constraint rows ``c_i``).

    Parameters
    ----------
    plant : LTIPlant
    K : ndarray, (2, 8)

    Returns
    -------
    dict
        ``w_max_sup`` (travel and tyre rows of (24), limit 1 each) and ``w_u_sup`` (force rows
        of (25), limit F_max), in (m/s)^2 s.
    """
    Acl = plant.A + plant.B2 @ K
    W = sla.solve_continuous_lyapunov(Acl, -plant.B1 @ plant.B1.T)
    C2 = plant.C2 + plant.D2 @ K
    return {"w_max_sup": float(1.0 / np.max(np.diag(C2 @ W @ C2.T))),
            "w_u_sup": float(plant.limits["F_max"] ** 2 / np.max(np.diag(K @ W @ K.T)))}


def analyse_fixed_gain(plant, K, w_max, w_u, solver="CLARABEL"):
    """Certified gamma of a fixed K: minimum ``g^2`` s.t. seed 000 (23)-(25) with ``Nb = K Qb``.

    The LMIs of :func:`synthesis.seed000.solve_hinf` (same construction, scaling and
    strictness margin) with the gain fixed are linear in ``(Qb, g^2)``.

    Parameters
    ----------
    plant : LTIPlant
    K : ndarray, (2, 8)
    w_max, w_u : float
        Energy bounds of (24) and (25), (m/s)^2 s (see :func:`energy_to_peak_limits`).
    solver : str
        ``"CLARABEL"`` or ``"SCS"``.

    Returns
    -------
    dict
        The solution in the form :func:`synthesis.seed000.certify` takes: ``K``, ``gamma``,
        ``Qb_scaled``, ``Nb_scaled`` (``= K_s Qb_scaled`` exactly), ``solver``, ``w_max``,
        ``w_u``, ``eps``.

    Raises
    ------
    DesignError
        Infeasible (with the phase-1 margin) or solver failure.
    """
    K = np.asarray(K, dtype=float)
    eps = s0.MARGIN.get(str(solver).upper(), s0.EPS)
    s, Qb, Nb, g2, _, cons = s0._build(plant, w_max, w_u, eps=eps)
    Ks = K @ s["S"] / s["F"]                  # the gain in the solver's scaled coordinates
    prob = cp.Problem(cp.Minimize(g2), cons + [Nb == Ks @ Qb])
    info = s0._solve(prob, solver, lambda sv: _phase1_fixed(plant, Ks, w_max, w_u, sv))
    Qs = 0.5 * (Qb.value + Qb.value.T)
    return {"K": K, "gamma": float(np.sqrt(g2.value)), "Qb_scaled": Qs, "Nb_scaled": Ks @ Qs,
            "solver": info, "w_max": w_max, "w_u": w_u, "eps": eps}


def _phase1_fixed(plant, Ks, w_max, w_u, solver):
    """Largest t with every LMI of (23)-(25) at ``Nb = Ks Qb`` <= -t I: t < 0 proves infeasible."""
    t = cp.Variable(name="t")
    _, Qb, Nb, g2, _, cons = s0._build(plant, w_max, w_u, eps=t)
    prob = cp.Problem(cp.Maximize(t), cons + [Nb == Ks @ Qb, t <= 1.0, g2 <= 1e8])
    try:
        prob.solve(solver=solver, **s0.SOLVERS[solver])
    except cp.error.SolverError:
        return None
    return float(t.value) if prob.status == cp.OPTIMAL else None


def design_refined(solver="CLARABEL", plant=None, name="seed000_refined", bump=None,
                   speeds_kmh=None, t_sim=s0.T_SIM, kappa=2.0, w_max=1e-3, w_u=0.042,
                   body_weight=1.75, weight_body=1.0, weight_pitch=0.0,
                   min_pitch_improvement=0.252, force_margin=0.01, travel_margin=0.05,
                   speed_floor=0.01, constraint_step=DENSE_STEP_KMH, target_body=0.40,
                   target_pitch=0.25, w_u_fraction=0.8, objective=None, targets=None,
                   verbose=False, **refine_options):
    """Design ``seed000_refined``: the LMI design refined on the sweep metric, then certified.

    The method ``sf_hinf_refined`` of ``synthesis/methods.py`` (spec
    ``synthesis/designs/seed000_refined.yaml``).

    Parameters
    ----------
    solver : str
        SDP solver of the LMI design and of the fixed-gain analysis.
    plant : LTIPlant, optional
        Default :func:`synthesis.plant.half_car`; ``plant.limits`` gives u_max and the travel
        limits of the refinement and the certificate.
    name : str
        Design name (gains file and controller FMU).
    bump : dict, optional
        Default :func:`synthesis.seed000.bump_defaults`.
    speeds_kmh : array_like, optional
        Sweep speeds (default :data:`synthesis.seed000.SPEEDS_KMH`, 10..60 km/h step 2).
    t_sim : float
        Duration of each run (s).
    kappa, w_max, w_u, body_weight : float
        The starting LMI design (:func:`synthesis.seed000.solve_hinf`); ``w_max`` is also the
        energy bound of (24) in the fixed-gain analysis.
    weight_body, weight_pitch, min_pitch_improvement : float
        The objective of :func:`refine` (ignored when ``objective`` is given).
    force_margin, travel_margin, speed_floor : float
        See :func:`refine`.
    constraint_step : float
        Speed step (km/h) of the grid on which force and travel are limited.
    target_body, target_pitch : float
        Minimum mean improvements the certificate checks (ignored when ``targets`` is given).
    w_u_fraction : float
        Energy bound of (25) in the analysis: this fraction of ``w_u_sup``
        (:func:`energy_to_peak_limits`), rounded down to two significant digits.
    objective, targets : dict, optional
        As :func:`refine`'s ``objective`` and ``{"body": .., "pitch": ..}``.
    verbose : bool
    **refine_options
        Passed to :func:`refine`.

    Returns
    -------
    DesignResult
    """
    t0 = time.perf_counter()
    plant = plant or half_car()
    bump = bump or s0.bump_defaults()
    speeds = np.asarray(s0.SPEEDS_KMH if speeds_kmh is None else speeds_kmh, dtype=float)
    if objective is None:
        objective = {"weights": {k: v for k, v in (("body", weight_body), ("pitch", weight_pitch))
                                 if v}, "min_improvement": {"pitch": min_pitch_improvement}}
    targets = {"body": target_body, "pitch": target_pitch} if targets is None else dict(targets)
    u_max = plant.limits["F_max"]
    z_max = (plant.limits["z1_max"], plant.limits["z2_max"])
    start = s0.solve_hinf(solver, kappa, w_max, w_u, body_weight, plant)
    t_lmi = time.perf_counter() - t0
    ref = refine(plant, start["K"], u_max, z_max, speeds, bump, objective,
                 constraint_speeds_kmh=dense_speeds(speeds, constraint_step),
                 force_margin=force_margin, travel_margin=travel_margin, speed_floor=speed_floor,
                 T=t_sim, verbose=verbose, **refine_options)
    K = ref["K"]
    t_ref = time.perf_counter() - t0 - t_lmi
    lim = energy_to_peak_limits(plant, K)
    x = w_u_fraction * lim["w_u_sup"]
    e = int(np.floor(np.log10(x))) - 1
    w_u_cert = float(f"{int(np.floor(x / 10.0 ** e))}e{e}")    # two digits, rounded down
    sol = analyse_fixed_gain(plant, K, w_max, w_u_cert, solver)
    dq = s0.bump_inputs(speeds, bump=bump, T=t_sim)
    cert, met = s0.certify(name, plant, sol, sol["gamma"], dq=dq)
    # checks of this method, added to the same certificate: the limits between the sweep's
    # speeds (the refinement pushes the grid speeds to the limit), every speed against passive,
    # the improvement targets
    vd = dense_speeds(speeds, CHECK_STEP_KMH)
    dense = s0.simulate_sweep(plant, K, s0.bump_inputs(vd, bump=bump, T=t_sim))
    u_d = np.maximum(dense["u_front"], dense["u_rear"])
    z_d = np.maximum(dense["travel_front"] / z_max[0], dense["travel_rear"] / z_max[1])
    z_m = np.maximum(dense["travel_front"], dense["travel_rear"])
    cert.add("sim_dense_speed_force", u_d.max() <= u_max,
             f"GB/T bump every {CHECK_STEP_KMH} km/h over {speeds.min():g}..{speeds.max():g} km/h: "
             f"max |u| <= F_max = {u_max} N", max_u=float(u_d.max()),
             speed_kmh=float(vd[np.argmax(u_d)]), n_speeds=int(vd.size))
    cert.add("sim_dense_speed_travel", z_d.max() <= 1.0,
             f"GB/T bump every {CHECK_STEP_KMH} km/h: max |travel| <= z_max {z_max} m",
             max_travel=float(z_m.max()), max_travel_over_limit=float(z_d.max()),
             speed_kmh=float(vd[np.argmax(z_d)]))
    act, pas = s0.simulate_sweep(plant, K, dq), s0._passive_cached(plant, dq)   # certify's passive
    worst = {k: float(np.max(act[k] / pas[k])) for k in ("body_acc", "pitch_acc")}
    cert.add("sim_sweep_every_speed", all(v <= 1.0 - speed_floor for v in worst.values()),
             f"GB/T sweep: at every speed, body and pitch peak <= (1 - {speed_floor:g}) x passive",
             max_ratio_to_passive=worst)
    imp = {"body": met["body_improvement"], "pitch": met["pitch_improvement"]}
    cert.add("sim_sweep_targets", all(imp[k] >= v for k, v in targets.items()),
             "GB/T sweep: mean per-speed improvement of the peak >= target for "
             + ", ".join(f"{k} ({100 * v:g} %)" for k, v in targets.items()),
             improvements=imp, targets=targets)
    cert.observations.update({"energy_to_peak_limits": lim})
    cert.raise_if_failed()
    return DesignResult(
        name=name, paper="000", K=K, gamma=sol["gamma"],
        method=("seed000_hinf (LMIs (23)-(25)) refined on the GB/T 4970 sweep metric (trust-region "
                "SQP over K, exact ZOH simulation, force/travel limits on a dense speed grid), "
                "then certified: minimum gamma s.t. (23)-(25) with N = K Q (K fixed)"),
        design_parameters=dict(
            {"start": {"method": "sf_hinf_peak", "kappa": kappa, "w_max": w_max, "w_u": w_u,
                       "body_weight": body_weight, "gamma": start["gamma"]},
             "w_max": w_max, "w_u": w_u_cert, "w_u_fraction": w_u_fraction,
             "energy_to_peak_limits": lim, "targets": targets, "refinement": ref["settings"],
             "check_step_kmh": CHECK_STEP_KMH},
            **s0._common_parameters(plant, sol, bump, speeds, t_sim)),
        certificate=cert.as_dict(), solver=sol["solver"],
        controller_parameters=controller_parameters(K), plant=plant_record(plant),
        extra={"sweep": met, "sweep_start": ref["metrics_start"],
               "refinement": {"iterations": ref["iterations"], "converged": ref["converged"],
                              "merit_start": ref["merit_start"], "merit": ref["merit"]},
               "timing_s": {"lmi_design": t_lmi, "refinement": t_ref,
                            "total": time.perf_counter() - t0}})


def _report():
    """The refined design's figures beside its start (``python -m synthesis.seed000_refine``)."""
    r = design_refined(verbose=True)
    np.set_printoptions(precision=1, suppress=True, linewidth=150)
    c, dp = r.certificate["checks"], r.design_parameters
    print(f"\nseed000_refined: gamma = {r.gamma:.4f} (w_max {dp['w_max']:g}, w_u {dp['w_u']:g}; "
          f"sup {dp['energy_to_peak_limits']})")
    print("K =\n", r.K)
    print("start (seed000_hinf): " + s0._fmt(r.extra["sweep_start"]))
    print("refined:              " + s0._fmt(r.extra["sweep"]))
    f, z = c["sim_dense_speed_force"], c["sim_dense_speed_travel"]
    print(f"dense speed grid ({f['n_speeds']} speeds): max |u| {f['max_u']:.1f} N at "
          f"{f['speed_kmh']:.1f} km/h, max travel {1e3 * z['max_travel']:.1f} mm")
    print(f"||T_z1w||_inf = {c['hinf_hamiltonian_le_gamma']['peak']:.4f}; time "
          + ", ".join(f"{k} {v:.1f} s" for k, v in r.extra["timing_s"].items()))


def _study():
    """Why a search over K can fall short of the optimum (docs/seed000.md): the same method with
    one ingredient changed at a time (``python -m synthesis.seed000_refine --study``); every
    variant keeps the others' settings, including the per-speed floor of 1 %."""
    plant = half_car()
    bump = s0.bump_defaults()
    K0 = s0.solve_hinf(plant=plant)["K"]
    v = s0.SPEEDS_KMH
    vd = dense_speeds(v, CHECK_STEP_KMH)
    dq, dqd = s0.bump_inputs(v, bump=bump), s0.bump_inputs(vd, bump=bump)
    pas = s0.simulate_sweep(plant, np.zeros((2, 8)), dq)

    def show(label, K):
        a = s0.simulate_sweep(plant, K, dq)
        m = s0.sweep_metrics(a, pas)
        d = s0.simulate_sweep(plant, K, dqd)
        r = {k: a[k] / pas[k] for k in ("body_acc", "pitch_acc")}
        worst = ", ".join(f"{k.split('_')[0]} {r[k].max():.3f} at {v[np.argmax(r[k])]:g} km/h"
                          for k in r)
        print(f"{label}:\n    {s0._fmt(m)}\n    every {CHECK_STEP_KMH} km/h: max |u| "
              f"{max(d['u_front'].max(), d['u_rear'].max()):.1f} N, max travel "
              f"{1e3 * max(d['travel_front'].max(), d['travel_rear'].max()):.1f} mm; worst speed, "
              f"peak / passive: {worst}", flush=True)

    show("start: seed000_hinf", K0)
    r = refine(plant, K0, 1500.0, 0.1, v, bump)
    show(f"seed000_refined's refinement ({len(r['iterations'])} iterations, "
         f"{r['time_s']:.1f} s)", r["K"])
    r = refine(plant, K0, 1500.0, 0.1, v, bump, speed_floor=-10.0)
    show("no per-speed floor (a speed may be worse than passive)", r["K"])
    r = refine(plant, K0, 1500.0, 0.1, v, bump, constraint_speeds_kmh=v)
    show("limits on the sweep's 2 km/h grid only", r["K"])
    r = refine(plant, K0, 1500.0, 0.1, v, bump, {"weights": {"body": 1.0},
                                                  "min_improvement": {"pitch": 0.25}},
               constraint_speeds_kmh=v, force_margin=1 - 1480 / 1500, dt=2e-4)
    show("the previous direct search's problem (|u| <= 1480 N, pitch >= 25 %, 2 km/h grid, "
         "dt = 2e-4 s), solved by this method", r["K"])
    r = refine(plant, K0, 1500.0, 0.1, v, bump, max_shift=0)
    show(f"peak instants not tracked (fixed where found; {len(r['iterations'])} iterations, "
         f"{r['time_s']:.1f} s)", r["K"])


if __name__ == "__main__":
    import sys
    try:
        _study() if "--study" in sys.argv else _report()
    except (s0.DesignError, s0.CertificateError) as e:
        print(f"error: {e}", file=sys.stderr)
        sys.exit(1)
