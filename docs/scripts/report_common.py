"""Shared pieces of ``make reproduce`` and of its CI tests (``tests/test_reproduce_*.py``).

- :func:`run_scenario` runs a scenario (or a subset of its cases and sweep points) through the
  orchestrator's Python API and returns every run's metrics (and, if asked, its time series);
- :func:`reference_metrics` flattens the runs into the numbers kept in ``tests/reference/``,
  :func:`compare_references` compares two such sets with the documented tolerances;
- :func:`sine_gain` fits the steady-state amplitude of a sine response (seed 001 Fig. 2 check),
  :func:`frf` evaluates ``|G(j w)|`` of the linear quarter car (``synthesis.plant``);
- ``PAPER_000`` / ``PAPER_001``: the papers' published numbers, written once here.

This is the one place (with ``reproduce.py``) that uses both the orchestrator and the synthesis
package (the project's design rule: "the report is the one place that uses both").
"""
from __future__ import annotations

import json
import math
import re
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

SCENARIOS = ROOT / "scenarios"
GAINS = ROOT / "gains"
REFERENCE_DIR = ROOT / "tests" / "reference"

#: The scenarios behind the report (file stem -> what it reproduces).
REPORT_SCENARIOS = {
    "bump40": "seed 000 Fig. 4",
    "gbt4970_sweep": "seed 000 Fig. 5 and sec. 4.4",
    "seed001_bump": "seed 001 Figs. 3-4",
    "seed001_random": "seed 001 Tables 2-4",
    "seed001_sine": "seed 001 Fig. 2 (co-simulation check, output feedback)",
    "seed001_sine_sf": "seed 001 Fig. 2 (co-simulation check, state feedback)",
}

#: Metrics kept per recorded variable in the references (orchestrator.results.metrics keys).
REF_METRICS = ("peak_abs", "rms")

#: Tolerances of the reference comparison (docs/reproduce.md, "Tolerances").
REF_RTOL = 1e-6
REF_ATOL = 1e-12
GAINS_RTOL = 1e-6

#: Sine runs: the amplitude is fitted on [SINE_FIT_START, stop] (docs/reproduce.md).
SINE_FIT_START = 8.0


# ------------------------------------------------------------------------------------------
# running scenarios
# ------------------------------------------------------------------------------------------

@dataclass
class Run:
    """One co-simulation run: case, sweep value, metrics and (optionally) the series."""

    case: str
    label: str
    value: float | None
    metrics: dict
    time: np.ndarray | None = None
    names: tuple = ()
    values: np.ndarray | None = None

    def series(self, name):
        """The recorded series ``name`` (needs ``keep_series=True``)."""
        return self.values[:, self.names.index(name)]


def run_scenario(name, cases=None, values=None, keep_series=False, decimate=1, jobs=None):
    """Run a scenario of ``scenarios/`` through the orchestrator's Python API.

    Parameters
    ----------
    name : str
        File stem in ``scenarios/`` (``"bump40"``) or a path.
    cases : sequence of str, optional
        Only these cases (default: all).
    values : sequence of float, optional
        Only these sweep values (default: all; ignored without a sweep).
    keep_series : bool
        Keep the recorded time series (every ``decimate``-th sample).
    decimate : int
    jobs : int, optional
        Worker processes (default: all cores).

    Returns
    -------
    scenario : orchestrator.scenario.Scenario
    runs : list of Run
        In case order, then sweep order.

    Raises
    ------
    orchestrator.errors.ScenarioError, orchestrator.errors.SimulationError
    """
    from orchestrator.plan import sweep_plans, validate
    from orchestrator.sweep import run_many

    path = Path(name) if str(name).endswith(".yaml") else SCENARIOS / f"{name}.yaml"
    scen, plans = validate(path)
    if cases is not None:
        unknown = set(cases) - {p.case for p in plans}
        if unknown:
            raise ValueError(f"{path}: no case(s) {sorted(unknown)}; cases are "
                             f"{[p.case for p in plans]}")
        plans = [p for p in plans if p.case in cases]
    allp = []
    for p in plans:
        for q in sweep_plans(scen, p):
            if values is None or q.sweep_value is None or any(
                    math.isclose(q.sweep_value, v, rel_tol=1e-12) for v in values):
                allp.append(q)
    out = run_many(allp, jobs=jobs, progress=False, keep_series=keep_series, decimate=decimate,
                   limits=scen.limits)
    runs = []
    for q, (m, ser) in zip(allp, out):
        r = Run(q.case, q.label, q.sweep_value, m)
        if ser is not None:
            r.time, r.values, r.names = ser[0], ser[1], tuple(q.record_names)
        runs.append(r)
    return scen, runs


def by_case(runs):
    """``{case: [runs in sweep order]}``."""
    out: dict = {}
    for r in runs:
        out.setdefault(r.case, []).append(r)
    return out


def run_key(r):
    """Reference key of a run: ``case`` or ``case@value``."""
    return r.case if r.value is None else f"{r.case}@{r.value:g}"


# ------------------------------------------------------------------------------------------
# sine runs (seed 001 Fig. 2 check)
# ------------------------------------------------------------------------------------------

def sine_fit(t, y, f):
    """Least-squares fit ``y = c + a sin(2 pi f t) + b cos(2 pi f t)``; returns the amplitude.

    Parameters
    ----------
    t, y : ndarray
    f : float
        Frequency (Hz).

    Returns
    -------
    amplitude : float
        ``hypot(a, b)``.
    residual : float
        RMS of the fit residual over the amplitude (a transient or a distortion left in the
        window shows here).
    """
    w = 2.0 * math.pi * f
    M = np.column_stack([np.ones_like(t), np.sin(w * t), np.cos(w * t)])
    coef, *_ = np.linalg.lstsq(M, y, rcond=None)
    amp = float(math.hypot(coef[1], coef[2]))
    res = y - M @ coef
    return amp, float(np.sqrt(np.mean(res ** 2)) / amp) if amp > 0 else float("inf")


SINE_OUTPUTS = ("body.body_acc", "body.travel", "body.tyre_load_ratio")


def sine_gain(run, fit_start=SINE_FIT_START):
    """Steady-state gains of a sine run from w = dz_r to each output of ``SINE_OUTPUTS``.

    Parameters
    ----------
    run : Run
        With series (``road.dq_front`` and the outputs recorded); ``run.value`` is the frequency.
    fit_start : float
        Start of the fit window (s).

    Returns
    -------
    dict
        ``{output: (gain, fit residual)}``; gain = output amplitude / dz_r amplitude.
    """
    sel = run.time >= fit_start - 1e-12
    t = run.time[sel]
    a_in, _ = sine_fit(t, run.series("road.dq_front")[sel], run.value)
    out = {}
    for n in SINE_OUTPUTS:
        a, res = sine_fit(t, run.series(n)[sel], run.value)
        out[n] = (a / a_in, res)
    return out


# ------------------------------------------------------------------------------------------
# linear quarter car (synthesis.plant)
# ------------------------------------------------------------------------------------------

def load_gains(design):
    """The gains file ``gains/<design>.json`` (``FileNotFoundError`` names ``make gains``)."""
    path = GAINS / f"{design}.json"
    if not path.is_file():
        raise FileNotFoundError(f"{path}: missing; run `make gains` (or `make fmus`) first")
    return json.loads(path.read_text())


def quarter_gain_x(plant, K_phys):
    """Normalized gain on the state x of the quarter car from a physical gain (N per unit).

    ``K_phys`` has 3 columns (output feedback on y = C x) or 4 (state feedback).
    """
    K = np.atleast_2d(np.asarray(K_phys, dtype=float)) / plant.u_scale
    if K.shape[1] == 3:
        return K @ plant.C
    if K.shape[1] == 4:
        return K
    raise ValueError(f"quarter-car gain must have 3 or 4 columns, got shape {K.shape}")


def quarter_outputs(plant):
    """Rows (C, D) of the Fig. 2 outputs: body acceleration, travel (m), tyre load ratio."""
    C = np.vstack([plant.C1[0], plant.C2[0] * plant.limits["z_max"], plant.C2[1]])
    D = np.vstack([plant.D1[0], plant.D2[0] * plant.limits["z_max"], plant.D2[1]])
    return C, D


def frf(plant, Kx, f_hz):
    """``|G(j 2 pi f)|`` from w = dz_r to body acceleration, travel and tyre load ratio.

    Parameters
    ----------
    plant : synthesis.plant.LTIPlant
        ``quarter_car()``.
    Kx : ndarray, shape (1, 4)
        Normalized gain on x (zero = passive).
    f_hz : array_like

    Returns
    -------
    ndarray, shape (len(f_hz), 3)
    """
    A = plant.A + plant.B2 @ Kx
    C, D = quarter_outputs(plant)
    Ccl = C + D @ Kx
    out = []
    for f in np.atleast_1d(f_hz):
        x = np.linalg.solve(2j * math.pi * f * np.eye(A.shape[0]) - A, plant.B1)
        out.append(np.abs(Ccl @ x)[:, 0])
    return np.array(out)


# ------------------------------------------------------------------------------------------
# references (tests/reference/<scenario>.json)
# ------------------------------------------------------------------------------------------

def gains_used(scen):
    """``{gains file name: parameters}`` of every gains file the scenario reads."""
    text = scen.path.read_text() if hasattr(scen, "path") else ""
    names = set(re.findall(r"gains/([A-Za-z0-9_]+)\.json", text))
    for f in _extends_chain(Path(scen.path)):
        names |= set(re.findall(r"gains/([A-Za-z0-9_]+)\.json", f.read_text()))
    return {n: load_gains(n)["parameters"] for n in sorted(names)}


def _extends_chain(path):
    import yaml
    out = []
    todo = [path]
    while todo:
        p = todo.pop()
        out.append(p)
        ext = (yaml.safe_load(p.read_text()) or {}).get("extends")
        for e in ([ext] if isinstance(ext, str) else (ext or [])):
            todo.append((p.parent / e).resolve())
    return out


def reference_metrics(name, runs):
    """The numbers of a scenario's runs kept in ``tests/reference/<name>.json``.

    Parameters
    ----------
    name : str
    runs : list of Run
        For the sine scenarios the runs must carry series (the fitted gains are kept too).

    Returns
    -------
    dict
        ``{run key: {"variable.metric": value}}``.
    """
    out = {}
    for r in runs:
        d = {}
        for var, m in r.metrics.items():
            for k in REF_METRICS:
                d[f"{var}.{k}"] = m[k]
        if name.startswith("seed001_sine"):
            for var, (g, _) in sine_gain(r).items():
                d[f"{var}.gain"] = g
        out[run_key(r)] = d
    return out


def reference_document(name, scen, runs):
    """A whole reference file: metrics, the gains they were computed with, provenance."""
    return {"scenario": name, "what": REPORT_SCENARIOS.get(name, ""),
            "written_by": "make update-references (docs/scripts/reproduce.py --update-references)",
            "tolerance": {"rtol": REF_RTOL, "atol": REF_ATOL, "gains_rtol": GAINS_RTOL},
            "gains": gains_used(scen), "runs": reference_metrics(name, runs)}


def compare_gains(ref_gains, current):
    """Problems (list of str) where the current gains differ from the reference's."""
    probs = []
    for design, par in ref_gains.items():
        cur = current.get(design)
        if cur is None:
            probs.append(f"gains file {design}.json is not used any more")
            continue
        for k, v in par.items():
            c = cur.get(k)
            if c is None or not math.isclose(c, v, rel_tol=GAINS_RTOL, abs_tol=1e-9):
                probs.append(f"gains/{design}.json {k}: reference {v!r}, now {c!r}")
    return probs


def compare_references(ref_runs, new_runs, rtol=REF_RTOL, atol=REF_ATOL):
    """Every number of ``new_runs`` present in ``ref_runs`` within ``rtol``/``atol``.

    Parameters
    ----------
    ref_runs, new_runs : dict
        As :func:`reference_metrics` returns (``new_runs`` may cover a subset of the runs).

    Returns
    -------
    list of str
        One line per differing number (empty = agreement); a run or metric missing from the
        reference is a problem too.
    """
    probs = []
    for key, d in new_runs.items():
        ref = ref_runs.get(key)
        if ref is None:
            probs.append(f"run {key}: not in the reference")
            continue
        for k, v in d.items():
            if k not in ref:
                probs.append(f"run {key}: {k} not in the reference")
            elif not math.isclose(v, ref[k], rel_tol=rtol, abs_tol=atol):
                rel = abs(v - ref[k]) / max(abs(ref[k]), 1e-300)
                probs.append(f"run {key}: {k} = {v!r}, reference {ref[k]!r} (relative {rel:.2e})")
    return probs


# ------------------------------------------------------------------------------------------
# the papers' numbers
# ------------------------------------------------------------------------------------------

#: seed 000 sec. 4.4: change of the mean index, active vs passive, over 10..60 km/h; signed
#: (negative = lower than passive): (percent, absolute in the index's unit; travel in mm).
PAPER_000 = {
    "e0": {"body.z_s_ddot": (-44.11, -1.1329), "body.phi_ddot": (-28.50, -0.622),
           "body.travel_front": (+0.09, +3.06), "body.travel_rear": (+0.07, +1.99),
           "body.tyre_load_front": (+7.77, +0.1333), "body.tyre_load_rear": (+5.09, +0.0810)},
    "e10": {"body.z_s_ddot": (-42.82, -0.9696), "body.phi_ddot": (-22.41, -0.4499),
            "body.travel_front": (+14.72, +4.5965), "body.travel_rear": (+17.22, +4.4025),
            "body.tyre_load_front": (+14.72, +0.1199), "body.tyre_load_rear": (+14.72, +0.1184)},
}

#: seed 001 Tables 2-4: RMS per road class, (passive, full-frequency SOF, finite-frequency SOF).
PAPER_001 = {
    "body.body_acc": {"B": (0.1088, 0.0381, 0.0291), "C": (0.2175, 0.0761, 0.0583),
                      "D": (0.4350, 0.1522, 0.1166), "E": (0.8700, 0.3044, 0.2332)},
    "body.travel_ratio": {"B": (0.02093, 0.0201, 0.0207), "C": (0.04187, 0.0393, 0.0414),
                          "D": (0.08373, 0.0787, 0.0828), "E": (0.1675, 0.1574, 0.1647)},
    "body.tyre_load_ratio": {"B": (0.01090, 0.00755, 0.0077), "C": (0.02179, 0.01511, 0.0154),
                             "D": (0.04359, 0.03022, 0.0308), "E": (0.08717, 0.06043, 0.0616)},
}
ISO_CLASS = {2: "B", 3: "C", 4: "D", 5: "E"}

#: seed 001 sec. 3 published normalized gains on y = [z_s - z_u, dz_s, dz_u].
PAPER_K = {"K_f": (6.6637, -1.5567, -0.3490), "K_e": (10.1687, -0.3729, -0.4594)}


def implied_passive(pct, absolute):
    """Passive mean implied by a paper's percentage and absolute change: ``abs / (pct/100)``."""
    return absolute / (pct / 100.0)


def doubling_deviations(table):
    """For a {class: value} column: relative deviation of each class-to-class ratio from 2."""
    cls = list(table)
    return {f"{a}->{b}": table[b] / table[a] / 2.0 - 1.0 for a, b in zip(cls, cls[1:])}


# ------------------------------------------------------------------------------------------
# links into docs/
# ------------------------------------------------------------------------------------------

def github_anchor(heading):
    """GitHub's anchor of a Markdown heading: lower case, punctuation dropped, spaces -> '-'."""
    s = heading.strip().lower()
    s = re.sub(r"[^\w\- ]", "", s)
    return s.replace(" ", "-")


def doc_link(doc, heading_start, base="../docs"):
    """Relative link to the heading of ``docs/<doc>`` that starts with ``heading_start``.

    Raises
    ------
    KeyError
        No such heading (so a renamed heading breaks the report build, not the link).
    """
    text = (ROOT / "docs" / doc).read_text()
    for line in text.splitlines():
        m = re.match(r"#+\s+(.*)", line)
        if m and m.group(1).startswith(heading_start):
            return f"{base}/{doc}#{github_anchor(m.group(1))}"
    raise KeyError(f"docs/{doc}: no heading starting with {heading_start!r}")


def frf_sampled(plant, Kx, f_hz, h):
    """``|G(j 2 pi f)|`` with the controller acting one communication step behind, to first order.

    In the Gauss-Seidel co-simulation the controller output computed from ``x(t_k)`` is held
    over ``[t_k, t_k + h]`` (zero-order hold): to first order a delay ``h / 2``, i.e. the gain
    ``Kx exp(-j w h / 2)`` in the loop. The recorded body acceleration is read after the
    controller has been updated at ``t_k`` (``orchestrator`` propagation), so its feedthrough
    term uses the undelayed gain. Same outputs as :func:`frf`.
    """
    C, D = quarter_outputs(plant)
    out = []
    for f in np.atleast_1d(f_hz):
        w = 2.0 * math.pi * f
        z = np.exp(-0.5j * w * h)
        A = plant.A + plant.B2 @ Kx * z
        x = np.linalg.solve(1j * w * np.eye(A.shape[0]) - A, plant.B1)
        out.append(np.abs((C + D @ Kx) @ x)[:, 0])
    return np.array(out)
