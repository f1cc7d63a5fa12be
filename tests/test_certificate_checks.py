"""Every certificate check fails just past its threshold, and nothing is written then.

For each check of ``seed000.certify`` and ``seed001.certify`` (docs/certificate.md):

* a *just past* input: a real design (``seed000.solve_hinf``, the seed 001 Theorem 3 state
  feedback) perturbed until the figure of that check sits just beyond the threshold (an LMI
  margin at 0.9 x its bound, a peak a fraction of the tolerance above gamma, a travel 1 % above
  the limit...), asserting the check fails and names itself, and which other checks fail with it
  (none where the check can fail alone; its logical consequences where it cannot, e.g. an
  unstable loop has an infinite H-infinity norm);
* a *just inside* input (the same construction on the other side of the threshold) that passes,
  so a threshold moved the other way is caught too;
* the ``python -m synthesis NAME`` path (``synthesis.__main__.main``) fed the failing design:
  exit code 1 (the documented code of a failed certificate), the check named on stderr, no
  traceback, no gains file and no FMU written.

Every threshold is read from the constant (or the design parameter) the certificate uses; the
test ``test_documented_thresholds_match_the_code`` ties those constants to docs/certificate.md.
Where a check guards a computation rather than a design (the two H-infinity algorithms agreeing)
the fault planted is a wrong figure of that computation (a Hamiltonian peak below the sweep).
"""
from __future__ import annotations

import contextlib
import dataclasses
import io
import re
from pathlib import Path

import numpy as np
import pytest
import yaml

from synthesis import __main__ as cli
from synthesis import certificate as C
from synthesis import seed000 as s0
from synthesis import seed001 as s1
from synthesis import seed001_solve as so
from synthesis.plant import half_car, quarter_car
from synthesis.spec import registry as spec_registry

ROOT = Path(__file__).resolve().parents[1]
PAST, INSIDE = 0.9, 1.1      # a negative margin bound b: figure at PAST*b fails, INSIDE*b passes
OVER = 0.01                  # a plain bound (travel, force, energy, identity): 1 % past / inside
Q = 0.25                     # a tolerance-based bound g (1 + tol): figure at g (1 + tol)(1 +- Q tol)


def _past(tol):
    return (1 + tol) * (1 + Q * tol)


def _inside(tol):
    return (1 + tol) * (1 - Q * tol)


def _bisect(f, lo, hi, target, n=200):
    """``x`` in [lo, hi] with ``f(x) = target`` for an increasing ``f`` (f(lo) < target < f(hi))."""
    flo, fhi = f(lo), f(hi)
    assert flo < target < fhi, (flo, target, fhi)
    for _ in range(n):
        mid = 0.5 * (lo + hi)
        if mid in (lo, hi):
            break
        if f(mid) < target:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def _spec_folder(tmp_path, name, edit):
    """A folder holding only ``synthesis/designs/<name>.yaml`` with ``edit(spec)`` applied."""
    doc = yaml.safe_load((ROOT / "synthesis" / "designs" / f"{name}.yaml").read_text(encoding="utf-8"))
    edit(doc)
    folder = tmp_path / "designs"
    folder.mkdir()
    (folder / f"{name}.yaml").write_text(yaml.safe_dump(doc), encoding="utf-8")
    return folder


def _cli_fails(monkeypatch, tmp_path, design, patches, names, edit=None):
    """Run ``python -m synthesis DESIGN`` in-process with ``patches``; assert exit 1, nothing written.

    ``edit(spec)`` changes the design's spec (``synthesis/designs/DESIGN.yaml``: its
    constraints, plant parameters or certificate inputs) in a copy the registry reads instead.
    Returns the set of failed checks named on stderr (asserted to contain ``names``).
    """
    for obj, attr, value in patches:
        monkeypatch.setattr(obj, attr, value)
    if edit is not None:
        folder = _spec_folder(tmp_path, design, edit)
        monkeypatch.setattr(cli, "registry", lambda: spec_registry(folder))
    gains, fmus = tmp_path / "gains", tmp_path / "fmus"
    err = io.StringIO()
    with contextlib.redirect_stderr(err):
        rc = cli.main([design, "--gains-dir", str(gains), "--fmu-dir", str(fmus)])
    msg = err.getvalue()
    assert rc == 1, msg
    assert "Traceback" not in msg
    m = re.search(r"failed certificate check\(s\): (.*)", msg)
    assert m, msg
    failed = {s.strip() for s in m.group(1).split(",")}
    assert set(names) <= failed, (names, failed)
    for d in (gains, fmus):
        assert not d.exists() or list(d.iterdir()) == [], f"{d} was written: {list(d.iterdir())}"
    return failed


# ============================================================================= seed 000

@pytest.fixture(scope="module")
def p0():
    return half_car()


@pytest.fixture(scope="module")
def sol0(p0):
    return s0.solve_hinf(plant=p0)


@pytest.fixture(scope="module")
def dq0():
    return s0.bump_inputs()


@pytest.fixture(scope="module")
def base0(p0, sol0, dq0):
    """The certified design's own figures: ``(certificate, sweep metrics)``."""
    return s0.certify("base", p0, sol0, sol0["gamma"], dq=dq0)


def _lmi0(p0, sol):
    """Failed checks of :func:`seed000.lmi_checks` at the solution's own gamma."""
    c = C.Certificate("probe")
    s0.lmi_checks(c, p0, sol, sol["gamma"])
    return {n for n, _ in c.failed()}


def _cert0(p0, sol, gamma, dq, plant=None):
    """Failed checks of ``seed000.certify`` (empty set: passed)."""
    try:
        s0.certify("probe", plant or p0, sol, gamma, dq=dq)
    except C.CertificateError as e:
        return {n for n, _ in e.failed}
    return set()


def _cli0(monkeypatch, tmp_path, names, sol, extra=(), edit=None):
    """``python -m synthesis seed000_hinf`` with the LMI solution ``sol`` (and a spec ``edit``)."""
    patches = [(s0, "solve_hinf", lambda *a, **k: sol)] + list(extra)
    return _cli_fails(monkeypatch, tmp_path, "seed000_hinf", patches, names, edit)


def _worst_solver_form(p0, sol):
    return max(C.min_eig_margin(M) for M in s0.solver_form_lmis(
        p0, sol["Qb_scaled"], sol["Nb_scaled"], sol["gamma"] ** 2, sol["w_max"], sol["w_u"]).values())


def _solver_form_at(p0, sol0, factor):
    """``sol0`` with ``Nb_scaled`` scaled so the worst solver-form margin is ``factor x -eps/2``."""
    target = factor * -s0.SOLVER_FORM_FRACTION * sol0["eps"]
    f = lambda t: _worst_solver_form(p0, dict(sol0, Nb_scaled=sol0["Nb_scaled"] * (1 + t)))  # noqa: E731
    t = _bisect(f, 0.0, 1e-6, target)
    return dict(sol0, Nb_scaled=sol0["Nb_scaled"] * (1 + t))


def _published_rel(p0, sol, c):
    g2 = sol["gamma"] ** 2
    pub = s0.published_lmis(p0, c * sol["Qb"] / g2, c * sol["Nb"] / g2, sol["gamma"], sol["w_max"],
                            sol["w_u"])
    return max(C.min_eig_margin(M) / np.linalg.norm(M, 2) for M in pub.values())


def _published_at(p0, sol0, factor):
    """``sol0`` with the published-form variables ``Qb, Nb`` scaled by one ``c`` (K = N Q^-1 kept)
    so that the largest relative lambda_max is ``factor x -PUBLISHED_REL_MARGIN``."""
    target = factor * -s0.PUBLISHED_REL_MARGIN
    c = 1 + _bisect(lambda t: _published_rel(p0, sol0, 1 + t), 0.0, 1e-6, target)
    return dict(sol0, Qb=c * sol0["Qb"], Nb=c * sol0["Nb"])


def _k_nudged(sol0, factor):
    """``K`` with its largest entry moved by ``factor`` x the tolerance of K_equals_NQinv."""
    K = sol0["K"].copy()
    i = np.unravel_index(np.argmax(np.abs(K)), K.shape)
    # |d| <= K_RTOL (max|K'| + |K'_i|) with K'_i = K_i (1 + d/K_i) the largest entry
    r = 2 * s0.K_RTOL / (1 - 2 * s0.K_RTOL)
    K[i] *= 1 + factor * r
    return dict(sol0, K=K)


def _destabilized(p0, sol0, max_real):
    """``K`` with a travel-stiffness term added until the rightmost closed-loop pole is ``max_real``."""
    def mr(t):
        K = sol0["K"].copy()
        K[0, 0] += t
        return np.linalg.eigvals(p0.A + p0.B2 @ K).real.max()
    t = _bisect(mr, 0.0, 1e6, max_real)
    K = sol0["K"].copy()
    K[0, 0] += t
    return K


def _figs0(p0, K, omegas=None):
    Acl = p0.A + p0.B2 @ K
    return C.closed_loop_figures(Acl, p0.B1, p0.C1 + p0.D1 @ K, None,
                                 s0.SWEEP_RAD if omegas is None else omegas, s0.HINF_TOL)


def _judge0(figs, gamma):
    c = C.Certificate("probe")
    s0.closed_loop_checks(c, figs, gamma)
    return {n for n, _ in c.failed()}


def _grid_missing_peak(p0, K, figs, factor):
    """A two-point sweep grid [0, w] with sigma(w) = (1 - factor AGREE_BELOW) x the Hamiltonian peak."""
    Acl, Ccl = p0.A + p0.B2 @ K, p0.C1 + p0.D1 @ K
    target = (1 - factor * s0.AGREE_BELOW) * figs["hinf"]
    w_pk = figs["omega_hinf"]
    # above the peak sigma decreases: find w > w_pk where it equals the target
    w = _bisect(lambda x: -C.sigma_max_at(Acl, p0.B1, Ccl, None, x), w_pk, 2 * w_pk, -target)
    assert C.sigma_max_at(Acl, p0.B1, Ccl, None, 0.0) < target
    return np.array([0.0, w])


def test_seed000_design_passes_with_its_figures(base0, sol0):
    cert, met = base0
    assert cert.passed
    assert "band" not in cert.checks and cert.observations["band"] is None   # not a gate


# --- solver_status

def test_seed000_solver_status(p0, sol0, dq0, monkeypatch, tmp_path):
    bad = dict(sol0, solver=dict(sol0["solver"], status="optimal_inaccurate"))
    assert _lmi0(p0, dict(sol0, solver=dict(sol0["solver"], status="optimal"))) == set()
    assert _cli0(monkeypatch, tmp_path, ["solver_status"], bad) == {"solver_status"}


# --- lmi_solver_form_margin

def test_seed000_solver_form_margin(p0, sol0, dq0, monkeypatch, tmp_path):
    past = _solver_form_at(p0, sol0, PAST)
    assert _lmi0(p0, past) == {"lmi_solver_form_margin"}
    assert _lmi0(p0, _solver_form_at(p0, sol0, INSIDE)) == set()
    assert _cli0(monkeypatch, tmp_path, ["lmi_solver_form_margin"], past) == {"lmi_solver_form_margin"}


def test_seed000_solver_form_margin_uses_the_solution_eps(p0, sol0, dq0):
    # the bound is -SOLVER_FORM_FRACTION x the design's own eps: the same solution claimed with a
    # margin 2.5x larger than it was solved for misses it
    assert _lmi0(p0, dict(sol0, eps=sol0["eps"] * 2.5)) == {"lmi_solver_form_margin"}


# --- lmi_published_form_definite

def test_seed000_published_form(p0, sol0, dq0, monkeypatch, tmp_path):
    past = _published_at(p0, sol0, PAST)
    assert _lmi0(p0, past) == {"lmi_published_form_definite"}
    assert _lmi0(p0, _published_at(p0, sol0, INSIDE)) == set()
    assert _cli0(monkeypatch, tmp_path, ["lmi_published_form_definite"], past) == \
        {"lmi_published_form_definite"}


# --- K_equals_NQinv

def test_seed000_k_equals_nqinv(p0, sol0, dq0, monkeypatch, tmp_path):
    past = _k_nudged(sol0, 1 + 10 * OVER)
    assert _lmi0(p0, past) == {"K_equals_NQinv"}
    assert _lmi0(p0, _k_nudged(sol0, 1 - 10 * OVER)) == set()
    assert _cli0(monkeypatch, tmp_path, ["K_equals_NQinv"], past) == {"K_equals_NQinv"}


# --- closed_loop_hurwitz

def test_seed000_closed_loop_hurwitz(p0, sol0, monkeypatch, tmp_path):
    eps = 1e-3 * np.abs(np.linalg.eigvals(p0.A)).min()     # 0.1 % of the slowest pole
    K = _destabilized(p0, sol0, eps)
    failed = _judge0(_figs0(p0, K), sol0["gamma"])
    # an unstable loop has an infinite H-infinity norm: the Hamiltonian check and the agreement
    # fail with it (the sweep of a finite grid may or may not exceed gamma)
    assert {"closed_loop_hurwitz", "hinf_hamiltonian_le_gamma", "hinf_methods_agree"} <= failed
    assert failed <= {"closed_loop_hurwitz", "hinf_hamiltonian_le_gamma", "hinf_methods_agree",
                      "hinf_sweep_le_gamma"}
    inside = _destabilized(p0, sol0, -eps)
    assert "closed_loop_hurwitz" not in _judge0(_figs0(p0, inside), sol0["gamma"])
    # the design's Q, N describe the old gain: K = N Q^-1 fails too; the simulations are not run
    failed = _cli0(monkeypatch, tmp_path, ["closed_loop_hurwitz", "K_equals_NQinv"], dict(sol0, K=K))
    assert {"sim_bump_travel", "sim_bump_force"} <= failed


# --- hinf_hamiltonian_le_gamma, hinf_sweep_le_gamma

def test_seed000_hinf_hamiltonian(p0, sol0, monkeypatch, tmp_path):
    figs = _figs0(p0, sol0["K"])
    tol = s0.GAIN_TOL
    # the sweep peak lies below the Hamiltonian one: a gamma between the two fails this check only
    assert figs["sweep"] < figs["hinf"] * (1 - 1e-8)
    g = figs["sweep"] / (1 + tol) * (1 + 1e-12)
    assert figs["hinf"] > g * (1 + tol) * (1 + 1e-8)
    assert _judge0(figs, g) == {"hinf_hamiltonian_le_gamma"}
    assert _judge0(figs, figs["hinf"] / _inside(tol)) == set()
    # the design claiming that gamma: (23) then fails as well (bounded-real lemma)
    g = figs["hinf"] / _past(tol)
    _cli0(monkeypatch, tmp_path, ["hinf_hamiltonian_le_gamma", "lmi_solver_form_margin"],
          dict(sol0, gamma=g))


def test_seed000_hinf_sweep(p0, sol0, monkeypatch, tmp_path):
    figs = _figs0(p0, sol0["K"])
    tol = s0.GAIN_TOL
    g = figs["sweep"] / _past(tol)
    # the sweep is a lower bound of the Hamiltonian peak: past it, both fail
    assert _judge0(figs, g) == {"hinf_sweep_le_gamma", "hinf_hamiltonian_le_gamma"}
    assert "hinf_sweep_le_gamma" not in _judge0(figs, figs["sweep"] / _inside(tol))
    _cli0(monkeypatch, tmp_path, ["hinf_sweep_le_gamma"], dict(sol0, gamma=g))


# --- hinf_methods_agree

def test_seed000_hinf_agree_sweep_below(p0, sol0, dq0, monkeypatch, tmp_path):
    figs = _figs0(p0, sol0["K"])
    past = _grid_missing_peak(p0, sol0["K"], figs, 1 / PAST)
    inside = _grid_missing_peak(p0, sol0["K"], figs, 1 / INSIDE)
    assert _judge0(_figs0(p0, sol0["K"], past), sol0["gamma"]) == {"hinf_methods_agree"}
    assert _judge0(_figs0(p0, sol0["K"], inside), sol0["gamma"]) == set()
    # a sweep grid that misses the peak, through the CLI
    assert _cli0(monkeypatch, tmp_path, ["hinf_methods_agree"], sol0,
                 extra=[(s0, "SWEEP_RAD", past)]) == {"hinf_methods_agree"}


def test_seed000_hinf_agree_hamiltonian_below(p0, sol0, monkeypatch, tmp_path):
    # fault: a Hamiltonian computation reporting less than the sweep finds
    figs = _figs0(p0, sol0["K"])
    low = dict(figs, hinf=figs["sweep"] / _past(s0.AGREE_ABOVE))
    ok = dict(figs, hinf=figs["sweep"] / _inside(s0.AGREE_ABOVE))
    assert _judge0(low, sol0["gamma"]) == {"hinf_methods_agree"}
    assert _judge0(ok, sol0["gamma"]) == set()
    real = C.hinf_norm
    bad = lambda *a, **k: (lambda r: (r[0] * (1 - 1e-4), r[1]))(real(*a, **k))  # noqa: E731
    assert _cli0(monkeypatch, tmp_path, ["hinf_methods_agree"], sol0,
                 extra=[(C, "hinf_norm", bad)]) == {"hinf_methods_agree"}


# --- sim_bump_travel, sim_bump_force

def _travel_limited(met_act, factor):
    """Half car whose travel limit on the axle with the larger travel is ``max travel / factor``."""
    front = met_act["travel_front"].max() >= met_act["travel_rear"].max()
    z = max(met_act["travel_front"].max(), met_act["travel_rear"].max()) / factor
    return half_car(z1_max=z if front else 10 * z, z2_max=10 * z if front else z)


def _bump0(plant, met):
    c = C.Certificate("probe")
    s0.bump_checks(c, plant, met)
    return {n for n, _ in c.failed()}


def test_seed000_sim_bump_travel(p0, sol0, dq0, base0, monkeypatch, tmp_path):
    act = s0.simulate_sweep(p0, sol0["K"], dq0)
    past = _travel_limited(act, 1 + OVER)
    assert _bump0(past, base0[1]) == {"sim_bump_travel"}
    assert _bump0(_travel_limited(act, 1 - OVER), base0[1]) == set()
    # the design's spec with those travel limits: its LMIs (24) see them too and still hold
    def edit(spec):
        spec["constraints"]["travel_front"] = past.limits["z1_max"]
        spec["constraints"]["travel_rear"] = past.limits["z2_max"]
    assert _cli0(monkeypatch, tmp_path, ["sim_bump_travel"], sol0, edit=edit) == {"sim_bump_travel"}


def test_seed000_sim_bump_force(p0, sol0, dq0, base0, monkeypatch, tmp_path):
    _, met = base0
    b = s0.bump_defaults()
    def higher(factor):   # the responses are linear in the bump height
        return dict(b, bump_height=b["bump_height"] * factor * p0.limits["F_max"] / met["max_u"])
    past = higher(1 + OVER)
    assert _cert0(p0, sol0, sol0["gamma"], s0.bump_inputs(bump=past)) == {"sim_bump_force"}
    assert _cert0(p0, sol0, sol0["gamma"], s0.bump_inputs(bump=higher(1 - OVER))) == set()
    # the design's spec with that bump: nothing written
    def edit(spec):
        spec.setdefault("certificate", {})["road"] = {"bump_height": past["bump_height"]}
    assert _cli0(monkeypatch, tmp_path, ["sim_bump_force"], sol0, edit=edit) == {"sim_bump_force"}


# --- sim_energy_w_max_constraints, sim_energy_w_u_force

def _energy_failed(p0, sol0, dq0, w_max, w_u):
    _, sim = s0.bump_simulations(p0, sol0["K"], dq0, w_max, w_u)
    c = C.Certificate("probe")
    s0.energy_checks(c, p0, sim, w_max, w_u)
    return {n for n, _ in c.failed()}


def test_seed000_sim_energy_w_max(p0, sol0, dq0, base0, monkeypatch, tmp_path):
    z2 = base0[0].checks["sim_energy_w_max_constraints"]["max_z2"]
    w = lambda f: sol0["w_max"] * (f * s0.Z2_MAX / z2) ** 2     # noqa: E731 -- peaks ~ sqrt(energy)
    assert _energy_failed(p0, sol0, dq0, w(1 + OVER), sol0["w_u"]) == {"sim_energy_w_max_constraints"}
    assert _energy_failed(p0, sol0, dq0, w(1 - OVER), sol0["w_u"]) == set()
    # claimed by the design: its (24) LMIs then fail too (they guarantee exactly this)
    _cli0(monkeypatch, tmp_path, ["sim_energy_w_max_constraints"], dict(sol0, w_max=w(1 + OVER)))


def test_seed000_sim_energy_w_u(p0, sol0, dq0, base0, monkeypatch, tmp_path):
    uu = base0[0].checks["sim_energy_w_u_force"]["max_u"]
    w = lambda f: sol0["w_u"] * (f * p0.limits["F_max"] / uu) ** 2   # noqa: E731
    assert _energy_failed(p0, sol0, dq0, sol0["w_max"], w(1 + OVER)) == {"sim_energy_w_u_force"}
    assert _energy_failed(p0, sol0, dq0, sol0["w_max"], w(1 - OVER)) == set()
    _cli0(monkeypatch, tmp_path, ["sim_energy_w_u_force", "lmi_solver_form_margin"],
          dict(sol0, w_u=w(1 + OVER)))


def test_seed000_cli_writes_a_just_inside_design(p0, sol0, monkeypatch, tmp_path):
    # the harness of the tests above does see files when the certificate passes
    inside = _solver_form_at(p0, sol0, INSIDE)
    monkeypatch.setattr(s0, "solve_hinf", lambda *a, **k: inside)
    rc = cli.main(["seed000_hinf", "--gains-dir", str(tmp_path / "gains"), "--no-fmu"])
    assert rc == 0 and [f.name for f in (tmp_path / "gains").iterdir()] == ["seed000_hinf.json"]


# ============================================================================= seed 001

@pytest.fixture(scope="module")
def p1():
    return quarter_car()


@pytest.fixture(scope="module")
def raw1(p1):
    """Theorem 3 state feedback (``seed001_full_sf``) before its certificate."""
    return s1._full_sf_raw(p1, "CLARABEL")


def _gamma(raw):
    return float(np.sqrt(raw.gamma2))


def _cert1(p1, raw, gamma=None, kind="full", K=None, lmis=None, identities=None, plant=None,
           bump=None, status=None):
    """Failed checks of ``seed001.certify`` on the full SF design (defaults: its own inputs)."""
    K = raw.K if K is None else K
    try:
        s1.certify("probe", plant or p1, K, False, _gamma(raw) if gamma is None else gamma, kind,
                   s1._thm3_lmis(p1, raw, raw.K, False) if lmis is None else lmis,
                   status=raw.status if status is None else status,
                   identities=s1._cov_residual(p1, raw, raw.K, False) if identities is None
                   else identities, bump=bump)
    except C.CertificateError as e:
        return {n for n, _ in e.failed}
    return set()


def _cli1(monkeypatch, tmp_path, names, raw, extra=(), edit=None):
    """``python -m synthesis seed001_full_sf`` with the raw LMI solution ``raw``."""
    patches = [(s1, "_full_sf_raw", lambda *a, **k: raw)] + list(extra)
    return _cli_fails(monkeypatch, tmp_path, "seed001_full_sf", patches, names, edit)


@pytest.fixture(scope="module")
def figs1(p1, raw1):
    return s1.closed_loop_figures(p1, raw1.K)


@pytest.fixture(scope="module")
def bumps1(p1, raw1):
    return s1.bump_figures(p1, raw1.K, s1.bump_defaults())


def _judge1(figs, gamma, kind="full"):
    c = C.Certificate("probe")
    s1.closed_loop_checks(c, figs, gamma, kind)
    return {n for n, _ in c.failed()}


def test_seed001_design_passes(p1, raw1):
    assert _cert1(p1, raw1) == set()


def test_seed001_solver_status(p1, raw1, monkeypatch, tmp_path):
    bad = dataclasses.replace(raw1, status="optimal_inaccurate")
    assert _cli1(monkeypatch, tmp_path, ["solver_status"], bad) == {"solver_status"}


def _lmi1(lmis):
    c = C.Certificate("probe")
    s1.lmi_check(c, lmis)
    return {n for n, _ in c.failed()}


def _worst29(p1, raw, g2):
    M = s1._thm3_lmis(p1, dataclasses.replace(raw, gamma2=g2), raw.K, False)["(29)"][0]
    return float(np.linalg.eigvalsh(0.5 * (M + M.T))[-1])


def _lmi_at(p1, raw1, factor):
    """The design claiming the gamma^2 at which rebuilt (29) has margin ``factor x -EPS/2``."""
    target = factor * -s1.LMI_FRACTION * so.EPS
    # lambda_max(29) decreases with gamma^2: bisect on -gamma^2
    g2 = -_bisect(lambda x: _worst29(p1, raw1, -x), -raw1.gamma2, -0.99 * raw1.gamma2, target)
    return dataclasses.replace(raw1, gamma2=g2)


def test_seed001_lmi_rebuild_negative_definite(p1, raw1, monkeypatch, tmp_path):
    past = _lmi_at(p1, raw1, PAST)
    assert _lmi1(s1._thm3_lmis(p1, past, past.K, False)) == {"lmi_rebuild_definite"}
    assert _lmi1(s1._thm3_lmis(p1, _lmi_at(p1, raw1, INSIDE), raw1.K, False)) == set()
    assert _cli1(monkeypatch, tmp_path, ["lmi_rebuild_definite"], past) == {"lmi_rebuild_definite"}


def test_seed001_lmi_rebuild_positive_definite(p1, raw1):
    # the '>0' sense: Xbar > 0 shifted so its smallest eigenvalue is PAST x EPS/2
    lmis = s1._thm3_lmis(p1, raw1, raw1.K, False)
    X = lmis["Xbar > 0"][0]
    for factor, failed in ((PAST, {"lmi_rebuild_definite"}), (INSIDE, set())):
        shift = np.linalg.eigvalsh(X)[0] - factor * s1.LMI_FRACTION * so.EPS
        moved = dict(lmis, **{"Xbar > 0": (X - shift * np.eye(X.shape[0]), ">0")})
        assert _lmi1(moved) == failed


def test_seed001_no_lmi_is_a_failed_lmi_check(p1, raw1):
    assert _lmi1({}) == {"lmi_rebuild_definite"}


def _kbar_moved(raw, d):
    syn = dict(raw.values["synthesis"])
    syn["Kbar"] = syn["Kbar"].copy()
    syn["Kbar"][0, 0] += d
    return dataclasses.replace(raw, values=dict(raw.values, synthesis=syn))


def test_seed001_change_of_variables(p1, raw1, monkeypatch, tmp_path):
    base = s1._cov_residual(p1, raw1, raw1.K, False)["Kbar_minus_KCXbar"]
    assert base < 1e-3 * s1.COV_TOL
    past = _kbar_moved(raw1, (1 + OVER) * s1.COV_TOL)
    assert _cert1(p1, raw1, identities=s1._cov_residual(p1, past, raw1.K, False)) == \
        {"change_of_variables"}
    inside = _kbar_moved(raw1, (1 - OVER) * s1.COV_TOL)
    assert _cert1(p1, raw1, identities=s1._cov_residual(p1, inside, raw1.K, False)) == set()
    assert _cli1(monkeypatch, tmp_path, ["change_of_variables"], past) == {"change_of_variables"}


def _destabilized1(p1, raw1, max_real):
    """Gain with a negative body damping added until the rightmost pole is at ``max_real``."""
    def K(t):
        k = raw1.K.copy()
        k[0, 1] += t
        return k
    t = _bisect(lambda t: np.linalg.eigvals(p1.A + p1.B @ K(t)).real.max(), 0.0, 10.0, max_real)
    return K(t)


def test_seed001_closed_loop_hurwitz(p1, raw1, monkeypatch, tmp_path):
    eps = 1e-3 * np.abs(np.linalg.eigvals(p1.A)).min()
    K = _destabilized1(p1, raw1, eps)
    failed = _judge1(s1.closed_loop_figures(p1, K), _gamma(raw1))
    # unstable: the H-infinity norm is infinite, so the full-band bound fails with it
    assert {"closed_loop_hurwitz", "gain_full_band"} <= failed
    assert failed <= {"closed_loop_hurwitz", "gain_full_band", "gain_design_band"}
    inside = _destabilized1(p1, raw1, -eps)
    assert "closed_loop_hurwitz" not in _judge1(s1.closed_loop_figures(p1, inside), _gamma(raw1))
    _cli1(monkeypatch, tmp_path, ["closed_loop_hurwitz"], dataclasses.replace(raw1, K=K))


def test_seed001_hinf_consistency(p1, raw1, figs1, monkeypatch, tmp_path):
    # fault: a Hamiltonian computation reporting less than the sweep finds
    r = s1.CONSISTENCY_RTOL
    low = dict(figs1, hinf=figs1["sweep"] / _past(r))
    assert _judge1(low, _gamma(raw1)) == {"hinf_consistency"}
    assert _judge1(dict(figs1, hinf=figs1["sweep"] / _inside(r)), _gamma(raw1)) == set()
    real = C.hinf_norm
    bad = lambda *a, **k: (lambda v: (v[0] * (1 - 1e-4), v[1]))(real(*a, **k))  # noqa: E731
    assert _cli1(monkeypatch, tmp_path, ["hinf_consistency"], raw1,
                 extra=[(C, "hinf_norm", bad)]) == {"hinf_consistency"}


def test_seed001_gain_full_band(p1, raw1, figs1, monkeypatch, tmp_path):
    r = s1.GAIN_RTOL
    g = figs1["hinf"] / _past(r)
    # the LMIs handed in certify the design's own gamma^2: only the claim is below the norm
    assert _cert1(p1, raw1, gamma=g) == {"gain_full_band"}
    assert _cert1(p1, raw1, gamma=figs1["hinf"] / _inside(r)) == set()
    # the design claiming it: its (29) rebuilt at that gamma^2 fails as well (bounded-real lemma)
    _cli1(monkeypatch, tmp_path, ["gain_full_band", "lmi_rebuild_definite"],
          dataclasses.replace(raw1, gamma2=g * g))


def test_seed001_gain_design_band(p1, raw1, figs1, monkeypatch, tmp_path):
    r = s1.GAIN_RTOL
    bpk = figs1["band_peak"]
    assert _cert1(p1, raw1, gamma=bpk / _past(r), kind="band") == {"gain_design_band"}
    assert _cert1(p1, raw1, gamma=bpk / _inside(r), kind="band") == set()
    # Corollary 1 (a band design) claiming just below its own band peak: its (20) fails too
    real = so.solve_finite

    def low(plant, *a, **k):
        raw = real(plant, *a, **k)
        g = s1.band_peak(plant, raw.K) / _past(r)
        return dataclasses.replace(raw, gamma2=g * g)
    _cli_fails(monkeypatch, tmp_path, "seed001_cor1_sf", [(so, "solve_finite", low)],
               ["gain_design_band"])


def _peak(bumps, key):
    return max(s[key] for s in bumps.values())


def test_seed001_bump_travel(p1, raw1, bumps1, monkeypatch, tmp_path):
    z = p1.params["z_max"] * _peak(bumps1, "travel_ratio")
    past = quarter_car({"z_max": z / (1 + OVER)})
    assert _cert1(p1, raw1, plant=past) == {"bump_constraints"}
    assert _cert1(p1, raw1, plant=quarter_car({"z_max": z / (1 - OVER)})) == set()
    # the design's spec on that car (its solution kept): (30) is rebuilt with the new z_max too
    def edit(spec):
        spec["plant"]["parameters"] = {"z_max": past.params["z_max"]}
    _cli1(monkeypatch, tmp_path, ["bump_constraints"], raw1, edit=edit)


def test_seed001_bump_tyre_load(p1, raw1, bumps1):
    # the tyre-load ratio is k_u |z_u - z_r| / ((m_s + m_u) g): a smaller g scales it up
    g = p1.params["g"] * _peak(bumps1, "tyre_load_ratio")
    assert _cert1(p1, raw1, plant=quarter_car({"g": g / (1 + OVER)})) == {"bump_constraints"}
    assert _cert1(p1, raw1, plant=quarter_car({"g": g / (1 - OVER)})) == set()


def test_seed001_bump_force(p1, raw1, bumps1, monkeypatch, tmp_path):
    u = _peak(bumps1, "u_peak_N") / p1.u_scale
    assert _peak(bumps1, "travel_ratio") / u < 1 and _peak(bumps1, "tyre_load_ratio") / u < 1
    b = s1.bump_defaults()
    h = lambda f: dict(b, h=b["h"] * f / u)       # noqa: E731 -- responses linear in the height
    assert _cert1(p1, raw1, bump=h(1 + OVER)) == {"bump_constraints"}
    assert _cert1(p1, raw1, bump=h(1 - OVER)) == set()

    def edit(spec):
        spec.setdefault("certificate", {})["road"] = {"cosine_height": h(1 + OVER)["h"]}
    assert _cli1(monkeypatch, tmp_path, ["bump_constraints"], raw1, edit=edit) == {"bump_constraints"}


# ============================================================================= the documentation

def _doc_rows():
    """``(seed, check, guarantee, threshold, tests)`` of the tables of docs/certificate.md."""
    text = (ROOT / "docs" / "certificate.md").read_text(encoding="utf-8")
    rows = []
    for line in text.splitlines():
        cells = [c.strip() for c in re.split(r"(?<!\\)\|", line)[1:-1]]
        if len(cells) == 5 and re.fullmatch(r"seed00[01]", cells[0]):
            rows.append((cells[0], cells[1].strip("`"), *cells[2:]))
    return rows


def test_documentation_lists_every_check_with_a_test():
    rows = _doc_rows()
    documented = {(seed, name) for seed, name, *_ in rows}
    # every check either certificate records (from the passing runs above and the docstrings)
    expected = {("seed000", n) for n in (
        "solver_status", "lmi_solver_form_margin", "lmi_published_form_definite", "K_equals_NQinv",
        "closed_loop_hurwitz", "hinf_hamiltonian_le_gamma", "hinf_sweep_le_gamma",
        "hinf_methods_agree", "sim_bump_travel", "sim_bump_force", "sim_energy_w_max_constraints",
        "sim_energy_w_u_force")}
    expected |= {("seed001", n) for n in (
        "solver_status", "lmi_rebuild_definite", "change_of_variables", "closed_loop_hurwitz",
        "hinf_consistency", "gain_full_band", "gain_design_band", "bump_constraints")}
    assert documented == expected
    tests = set(re.findall(r"^def (test_\w+)", Path(__file__).read_text(), re.M))
    for seed, name, _, _, test_col in rows:
        named = set(re.findall(r"test_\w+", test_col))
        assert named and named <= tests, (seed, name, test_col)


def test_documented_thresholds_match_the_code():
    # each row's threshold column names the constant(s) as `module.NAME = value`
    mods = {"seed000": s0, "seed001": s1, "certificate": C, "seed001_solve": so}
    seen = 0
    for *_, thr, _ in _doc_rows():
        for mod, name, value in re.findall(r"`(\w+)\.([A-Z_0-9]+) = ([^`]+)`", thr):
            code = getattr(mods[mod], name)
            assert float(code) == pytest.approx(float(eval(value, {"eps": np.finfo(float).eps})),
                                                rel=1e-12), (mod, name, value)
            seen += 1
    assert seen >= 12


def test_records_match_the_documented_check_names(base0, p1, raw1):
    cert, _ = base0
    rows = _doc_rows()
    assert {n for s, n, *_ in rows if s == "seed000"} == set(cert.checks)
    d = s1.certify("x", p1, raw1.K, False, _gamma(raw1), "full", s1._thm3_lmis(p1, raw1, raw1.K, False),
                   status=raw1.status, identities=s1._cov_residual(p1, raw1, raw1.K, False))
    assert {n for s, n, *_ in rows if s == "seed001"} == set(d["checks"])


# ============================================================================= far past the thresholds
# The first rejection tests (moved from test_certificate.py): the plain min-gamma design, an
# understated gamma at 0.9x, a gain tampered with by 1e5.

@pytest.fixture(scope="module")
def mingamma():
    return s0.min_gamma("CLARABEL", w_max=1e-3)


@pytest.fixture(scope="module")
def bump():
    plant = half_car()
    dq = s0.bump_inputs()
    return plant, dq, s0.simulate_sweep(plant, np.zeros((2, 8)), dq)


def test_min_gamma_design_is_rejected_by_force_check(mingamma, bump):
    plant, dq, passive = bump
    with pytest.raises(C.CertificateError) as ei:
        s0.certify("mingamma", plant, mingamma, mingamma["gamma"], dq=dq, passive=passive)
    names = [n for n, _ in ei.value.failed]
    assert "sim_bump_force" in names
    # its LMI and gain checks pass: the failure is the simulated force, nothing else
    assert not any(n.startswith(("lmi_", "hinf_", "closed_loop")) for n in names)


def test_understated_gamma_is_rejected(mingamma, bump):
    plant, dq, passive = bump
    with pytest.raises(C.CertificateError) as ei:
        s0.certify("liar", plant, mingamma, 0.9 * mingamma["gamma"], dq=dq, passive=passive,
                   claimed_guarantees=False)
    names = [n for n, _ in ei.value.failed]
    assert "hinf_hamiltonian_le_gamma" in names and "hinf_sweep_le_gamma" in names
    assert "lmi_solver_form_margin" in names


def test_tampered_gain_is_rejected(mingamma, bump):
    plant, dq, passive = bump
    K = mingamma["K"].copy()
    K[0, 0] += 1e5          # front: -100 kN/m added travel stiffness, net negative: unstable
    bad = dict(mingamma, K=K)
    with pytest.raises(C.CertificateError) as ei:
        s0.certify("flipped", plant, bad, mingamma["gamma"], dq=dq, passive=passive,
                   claimed_guarantees=False)
    names = [n for n, _ in ei.value.failed]
    assert "K_equals_NQinv" in names and "closed_loop_hurwitz" in names
    assert "hinf_hamiltonian_le_gamma" in names
