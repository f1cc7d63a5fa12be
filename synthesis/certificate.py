"""Independent certificate tools: H-infinity norm, frequency sweeps, definiteness, stability.

Nothing here reuses an LMI construction: designs hand in their numeric solution and their own
numpy rebuild of each LMI, and this module checks the *closed loop* directly (poles, peak gain by
two different algorithms, simulated constraint outputs).

* :func:`hinf_norm` -- peak gain over all frequencies by the Hamiltonian-matrix test
  (Boyd, Balakrishnan & Kabamba 1989; Bruinsma & Steinbuch 1990 midpoint refinement). Own
  implementation; a level ``g`` exceeds the peak iff the Hamiltonian ``H(g)`` has no eigenvalue
  on the imaginary axis.
* :func:`peak_gain_sweep` -- largest singular value on a given frequency grid (batched solve
  + SVD), an independent lower bound.
* :func:`is_hurwitz`, :func:`min_eig_margin` -- stability and LMI definiteness figures.
* :class:`Certificate` -- bookkeeping: every check is recorded with its figures and a boolean
  ``passed``; :meth:`Certificate.raise_if_failed` raises :class:`CertificateError`
  naming the failed checks.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.linalg as sla

__all__ = ["CertificateError", "Certificate", "VALIDITY", "validity", "hinf_norm", "peak_gain_sweep",
           "is_hurwitz", "min_eig_margin", "sigma_max_at", "freq_response", "closed_loop_figures",
           "HURWITZ_MARGIN"]

#: threshold of every ``closed_loop_hurwitz`` check: max real part of the poles < -HURWITZ_MARGIN
#: (strict Hurwitz; docs/certificate.md)
HURWITZ_MARGIN = 0.0


class CertificateError(RuntimeError):
    """A design failed a certificate check; the message names the check(s)."""

    def __init__(self, design: str, failed: list):
        self.design = design
        self.failed = list(failed)
        lines = [f"design '{design}' failed certificate check(s): " + ", ".join(n for n, _ in failed)]
        for name, info in failed:
            lines.append(f"  {name}: {info.get('detail', '')}".rstrip())
        super().__init__("\n".join(lines))


def _as2d(M, name):
    M = np.atleast_2d(np.asarray(M, dtype=float))
    if M.ndim != 2:
        raise ValueError(f"{name} must be a 2-D array, got shape {M.shape}")
    return M


def _check_abcd(A, B, C, D):
    A, B, C = _as2d(A, "A"), _as2d(B, "B"), _as2d(C, "C")
    n = A.shape[0]
    if A.shape != (n, n):
        raise ValueError(f"A must be square, got shape {A.shape}")
    if B.shape[0] != n or C.shape[1] != n:
        raise ValueError(f"incompatible shapes A {A.shape}, B {B.shape}, C {C.shape}")
    if D is None or np.size(D) == 0:
        D = np.zeros((C.shape[0], B.shape[1]))
    D = _as2d(D, "D")
    if D.shape != (C.shape[0], B.shape[1]):
        raise ValueError(f"D must have shape {(C.shape[0], B.shape[1])}, got {D.shape}")
    for nm, M in (("A", A), ("B", B), ("C", C), ("D", D)):
        if not np.all(np.isfinite(M)):
            raise ValueError(f"{nm} contains non-finite entries")
    return A, B, C, D


def is_hurwitz(A, margin: float = HURWITZ_MARGIN):
    """Whether every eigenvalue of ``A`` has real part ``< -margin``.

    Parameters
    ----------
    A : array_like, (n, n)
    margin : float, optional
        Required stability margin (default :data:`HURWITZ_MARGIN` = 0: strict Hurwitz).

    Returns
    -------
    (ok, max_real_part) : (bool, float)
    """
    A = _as2d(A, "A")
    mr = float(np.max(np.linalg.eigvals(A).real))
    return bool(mr < -margin), mr


def min_eig_margin(M) -> float:
    """Largest eigenvalue of the symmetric part of ``M``.

    For a rebuilt LMI ``M < 0`` (negative definite) the check is
    ``min_eig_margin(M) <= -eps``; for ``Q > 0`` call ``min_eig_margin(-Q)``.

    Parameters
    ----------
    M : array_like, (n, n)
        Nominally symmetric matrix; the symmetric part ``(M + M^T)/2`` is used.

    Returns
    -------
    float
        ``lambda_max((M + M^T) / 2)``.
    """
    M = _as2d(M, "M")
    if M.shape[0] != M.shape[1]:
        raise ValueError(f"M must be square, got shape {M.shape}")
    return float(np.linalg.eigvalsh(0.5 * (M + M.T))[-1])


def freq_response(A, B, C, D, omegas) -> np.ndarray:
    """Frequency response ``G(j w) = C (j w I - A)^-1 B + D`` on a grid.

    Parameters
    ----------
    A, B, C, D : array_like
    omegas : array_like, (m,)
        Angular frequencies in rad/s.

    Returns
    -------
    ndarray, (m, p, q), complex
    """
    A, B, C, D = _check_abcd(A, B, C, D)
    w = np.atleast_1d(np.asarray(omegas, dtype=float))
    n = A.shape[0]
    # Hessenberg form keeps the batched solves well conditioned and cheap to set up.
    H, Z = sla.hessenberg(A, calc_q=True)
    Bh, Ch = Z.T @ B, C @ Z
    M = 1j * w[:, None, None] * np.eye(n)[None] - H[None]
    X = np.linalg.solve(M, np.broadcast_to(Bh, (w.size,) + Bh.shape).astype(complex))
    return Ch[None] @ X + D[None]


def sigma_max_at(A, B, C, D, omega) -> float:
    """Largest singular value of ``G(j omega)``.

    Parameters
    ----------
    A, B, C, D : array_like
    omega : float

    Returns
    -------
    float
    """
    G = freq_response(A, B, C, D, [omega])[0]
    return float(np.linalg.svd(G, compute_uv=False)[0])


def peak_gain_sweep(A, B, C, D, omegas):
    """Peak of ``sigma_max(G(j w))`` over a frequency grid.

    Parameters
    ----------
    A, B, C, D : array_like
        State-space realization.
    omegas : array_like
        Angular frequencies (rad/s); e.g. ``np.logspace(-2, 4, 20000)`` or a design band.

    Returns
    -------
    (peak, omega) : (float, float)
        Largest singular value found and the grid frequency where it occurs.
    """
    w = np.atleast_1d(np.asarray(omegas, dtype=float))
    if w.size == 0 or not np.all(np.isfinite(w)):
        raise ValueError("omegas must be a non-empty array of finite frequencies")
    sig = np.empty(w.size)
    chunk = 4096
    for i in range(0, w.size, chunk):
        G = freq_response(A, B, C, D, w[i:i + chunk])
        sig[i:i + chunk] = np.linalg.svd(G, compute_uv=False)[:, 0]
    k = int(np.argmax(sig))
    return float(sig[k]), float(w[k])


def _hamiltonian(A, B, C, D, g):
    """Hamiltonian of the level-``g`` test for ``G = (A, B, C, D)`` (requires g > sigma_max(D))."""
    p, q = D.shape
    R = g * g * np.eye(q) - D.T @ D
    S = g * g * np.eye(p) - D @ D.T
    Ri = np.linalg.inv(R)
    Ah = A + B @ Ri @ D.T @ C
    return np.block([[Ah, B @ Ri @ B.T],
                     [-g * g * C.T @ np.linalg.inv(S) @ C, -Ah.T]])


def _imag_axis_freqs(H, rtol=1e-8):
    """Nonnegative frequencies ``w`` of the eigenvalues ``j w`` of ``H`` on the imaginary axis."""
    ev = np.linalg.eigvals(H)
    sel = ev[np.abs(ev.real) <= rtol * np.maximum(1.0, np.abs(ev))]
    w = np.sort(np.abs(sel.imag))
    if w.size > 1:  # merge the pair +-j w and numerically repeated values
        keep = np.concatenate([[True], np.diff(w) > 1e-10 * np.maximum(1.0, w[1:])])
        w = w[keep]
    return w


def _smax(A, B, C, D, w):
    return np.linalg.svd(freq_response(A, B, C, D, w), compute_uv=False)[:, 0]


def hinf_norm(A, B, C, D=None, tol: float = 1e-6, max_iter: int = 200):
    """H-infinity norm of a stable continuous-time system by Hamiltonian bisection.

    Level-set algorithm: at a level ``g`` strictly above the current lower bound the
    Hamiltonian ``H(g)`` is formed; its imaginary-axis eigenvalues ``j w_i`` are the frequencies
    where ``sigma_max(G(j w)) = g``. The lower bound is raised to the largest ``sigma_max`` at
    the crossings and at the midpoints of consecutive ``w_i`` (Bruinsma-Steinbuch); when
    ``H((1 + 2 tol) g_lb)`` has no imaginary-axis eigenvalue the peak lies in
    ``[g_lb, (1 + 2 tol) g_lb]``. If the midpoint refinement stalls (crossings detected that
    do not raise the bound) the bracket is closed by plain bisection on the level.

    Parameters
    ----------
    A, B, C, D : array_like
        Realization; ``A`` must be Hurwitz (otherwise the norm is infinite).
    tol : float
        Relative accuracy of the returned peak.
    max_iter : int
        Iteration limit of each phase.

    Returns
    -------
    (peak, omega) : (float, float)
        ``peak`` is ``sigma_max(G(j omega))`` actually evaluated (a lower bound of the norm
        within relative ``2 tol`` of it); ``omega`` in rad/s (``inf`` when the peak is the
        feedthrough ``sigma_max(D)``). ``(inf, nan)`` if ``A`` is not Hurwitz.
    """
    A, B, C, D = _check_abcd(A, B, C, D)
    ok, _ = is_hurwitz(A)
    if not ok:
        return float("inf"), float("nan")
    # balance the state coordinates (a similarity: the transfer function is unchanged)
    Ab, T = sla.matrix_balance(A, permute=False)
    d = np.diag(T)
    Bb, Cb = B / d[:, None], C * d[None, :]
    poles = np.linalg.eigvals(Ab)
    # initial lower bound: DC, the pole magnitudes and the damped resonances
    cand = np.unique(np.concatenate([[0.0], np.abs(poles.imag), np.abs(poles)]))
    s0 = _smax(Ab, Bb, Cb, D, cand)
    k = int(np.argmax(s0))
    g_lb, w_lb = float(s0[k]), float(cand[k])
    sd = float(np.linalg.svd(D, compute_uv=False)[0])
    if sd > g_lb:
        g_lb, w_lb = sd, float("inf")
    if g_lb == 0.0:
        return 0.0, 0.0
    for _ in range(max_iter):
        g = (1.0 + 2.0 * tol) * g_lb
        wi = _imag_axis_freqs(_hamiltonian(Ab, Bb, Cb, D, g))
        if wi.size == 0:
            return g_lb, w_lb
        mids = np.concatenate([wi, 0.5 * (wi[:-1] + wi[1:])])
        s = _smax(Ab, Bb, Cb, D, mids)
        j = int(np.argmax(s))
        if s[j] > g_lb * (1.0 + 1e-3 * tol):
            g_lb, w_lb = float(s[j]), float(mids[j])
            continue
        break
    # stalled: bracket [lo, hi] with crossings at lo and none at hi, then bisect the level
    lo, hi = (1.0 + 2.0 * tol) * g_lb, 2.0 * (1.0 + 2.0 * tol) * g_lb
    for _ in range(60):
        if _imag_axis_freqs(_hamiltonian(Ab, Bb, Cb, D, hi)).size == 0:
            break
        lo, hi = hi, 2.0 * hi
    for _ in range(max_iter):
        if hi - lo <= tol * g_lb:
            break
        mid = 0.5 * (lo + hi)
        wm = _imag_axis_freqs(_hamiltonian(Ab, Bb, Cb, D, mid))
        if wm.size:
            lo = mid
            sm = _smax(Ab, Bb, Cb, D, wm)
            if sm.max() > g_lb:
                g_lb, w_lb = float(sm.max()), float(wm[int(np.argmax(sm))])
        else:
            hi = mid
    return g_lb, w_lb


def closed_loop_figures(A, B, C, D, omegas, tol: float = 1e-6) -> dict:
    """The closed-loop figures every certificate judges: poles, Hamiltonian peak, swept peak.

    Computed here, compared with the thresholds by each design's certificate (so a test can
    hand the comparison any figures, e.g. a Hamiltonian peak below the sweep).

    Parameters
    ----------
    A, B, C, D : array_like
        Closed-loop realization (``D`` may be None).
    omegas : array_like
        Frequency grid of the sweep (rad/s).
    tol : float
        Relative accuracy of :func:`hinf_norm`.

    Returns
    -------
    dict
        ``max_real_part`` (of the poles; the Hurwitz test is the judge's), ``hinf``,
        ``omega_hinf`` (:func:`hinf_norm`; ``inf`` when not Hurwitz), ``sweep``, ``omega_sweep``
        (:func:`peak_gain_sweep`).
    """
    _, mr = is_hurwitz(A)
    pk_h, w_h = hinf_norm(A, B, C, D, tol=tol)
    pk_s, w_s = peak_gain_sweep(A, B, C, D, omegas)
    return {"max_real_part": mr, "hinf": pk_h, "omega_hinf": w_h, "sweep": pk_s,
            "omega_sweep": w_s}


# Scope of every certificate (docs/nonlinear.md, section 5): the checks verify the LINEAR plant
# only. Written into each gains/<design>.json as certificate["validity"] (synthesis.gains).
VALIDITY = {
    "000": ("Holds for the linear model only (seed 000 eq. (9) / seed 001 eq. (32): bilateral "
            "linear tyre, unbounded suspension travel, ideal actuator). On the GB/T 4970 bump "
            "(6 cm x 0.4 m) the relative dynamic tyre load exceeds 1 at every speed of 10-60 km/h: "
            "the wheels leave the ground and the linear model's tyre-load peaks are not physical. "
            "The nonlinear vehicle (unilateral tyres, bump stops) changes the sweep means of the "
            "ride indices by -15 % to +13 % (docs/nonlinear.md); run "
            "scenarios/gbt4970_sweep_nonlinear.yaml to check a design."),
    "001": ("Holds for the linear quarter-car model of seed 001 eqs. (31)-(32) only: tyre contact "
            "(the wheel leaving the ground) and bump stops are not modelled in the certificate "
            "(docs/nonlinear.md, section 5)."),
}


def validity(paper: str) -> str:
    """The statement of what a certificate of a design of ``paper`` covers.

    Parameters
    ----------
    paper : str
        ``"000"`` or ``"001"`` (``DesignResult.paper``).

    Returns
    -------
    str
        The text of docs/nonlinear.md section 5 (seed 000) or its short form (seed 001).
    """
    try:
        return VALIDITY[str(paper)]
    except KeyError:
        raise ValueError(f"no certificate validity statement for paper {paper!r} "
                         f"(known: {', '.join(sorted(VALIDITY))})") from None


@dataclass
class Certificate:
    """Record of certificate checks for one design.

    Attributes
    ----------
    design : str
    checks : dict
        ``{check_name: {"passed": bool, ...figures..., "detail": str}}``.
    observations : dict
        Figures recorded for the report that are deliberately not pass/fail gates (each
        documented where it is recorded).
    """

    design: str
    checks: dict = field(default_factory=dict)
    observations: dict = field(default_factory=dict)

    def add(self, name: str, passed: bool, detail: str = "", **figures):
        """Record one check.

        Parameters
        ----------
        name : str
            Check name (appears in the error message when it fails).
        passed : bool
        detail : str
            Human-readable statement of what was compared.
        **figures
            Numbers backing the check (converted to plain floats/lists for JSON).
        """
        rec = {"passed": bool(passed), "detail": detail}
        for k, v in figures.items():
            rec[k] = _plain(v)
        self.checks[name] = rec
        return bool(passed)

    @property
    def passed(self) -> bool:
        """True when every recorded check passed (and at least one was recorded)."""
        return bool(self.checks) and all(c["passed"] for c in self.checks.values())

    def failed(self) -> list:
        """``[(name, record), ...]`` of failed checks."""
        return [(k, v) for k, v in self.checks.items() if not v["passed"]]

    def raise_if_failed(self):
        """Raise :class:`CertificateError` naming every failed check."""
        if not self.checks:
            raise CertificateError(self.design, [("no_checks", {"detail": "no check was run"})])
        f = self.failed()
        if f:
            raise CertificateError(self.design, f)

    def as_dict(self) -> dict:
        """JSON-ready copy."""
        return {"passed": self.passed, "checks": self.checks,
                "observations": _plain(self.observations)}


def _plain(v):
    if isinstance(v, np.ndarray):
        return v.tolist()
    if isinstance(v, (np.floating, np.integer)):
        return v.item()
    if isinstance(v, (list, tuple)):
        return [_plain(x) for x in v]
    if isinstance(v, dict):
        return {k: _plain(x) for k, x in v.items()}
    return v
