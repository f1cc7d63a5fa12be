"""CI for the seed 000 results of ``make reproduce`` (docs/reproduce.md, "Tolerances").

Runs ``scenarios/bump40.yaml`` (Fig. 4) and ``scenarios/gbt4970_sweep.yaml`` (Fig. 5, sec. 4.4;
156 runs, about 2-3 s with the compiled master loop) and checks

1. their metrics against the committed ``tests/reference/<scenario>.json`` (written only by
   ``make update-references``), after checking that the gains they were computed with are the
   current ones;
2. invariants that need no reference: both active designs (``active_*``: seed000_refined,
   ``hinf_*``: seed000_hinf) lower the measure they were designed for (the peak body and pitch
   acceleration over the sweep, docs/seed000.md) and keep travel <= 0.1 m and |u| <= 1500 N
   over the sweep as their certificates claim; the refined design meets the targets of
   issue 11 (>= 40 % body, >= 25 % pitch, e_r = 0) in the co-simulation itself; e_r = 0 gives
   no motor force in the report's Fig. 3.
"""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "docs" / "scripts"))

import report_common as rc  # noqa: E402
from reference_check import check_reference  # noqa: E402


def _need_gains(*designs):
    for d in designs:
        if not (rc.GAINS / f"{d}.json").is_file():
            pytest.fail(f"gains/{d}.json missing: run `make gains` (make test does)")


@pytest.fixture(scope="module")
def fmus(fmu_path):
    _need_gains("seed000_hinf", "seed000_refined")
    return {b: fmu_path(b) for b in ("Road", "HubMotor", "HalfCar", "Controller")}


@pytest.fixture(scope="module")
def bump40(fmus):
    return rc.run_scenario("bump40")


@pytest.fixture(scope="module")
def sweep(fmus):
    return rc.run_scenario("gbt4970_sweep")


def test_bump40_matches_reference(bump40):
    check_reference("bump40", *bump40)


def test_sweep_matches_reference(sweep):
    scen, runs = sweep
    assert len(runs) == 6 * 26
    check_reference("gbt4970_sweep", scen, runs)


def _series(runs, case, var):
    return np.array([r.metrics[var]["gbt4970_pulse"] for r in rc.by_case(runs)[case]])


@pytest.mark.parametrize("design", ["active", "hinf"])
@pytest.mark.parametrize("ecc", ["e0", "e10"])
def test_active_lowers_mean_peak_body_and_pitch(sweep, design, ecc):
    """seed000_hinf minimizes the energy-to-peak gain of body and pitch acceleration,
    seed000_refined their peaks over the sweep (docs/seed000.md): over the GB/T 4970 sweep the
    mean peak must be lower than passive."""
    _, runs = sweep
    for var in ("body.z_s_ddot", "body.phi_ddot"):
        p, a = _series(runs, f"passive_{ecc}", var), _series(runs, f"{design}_{ecc}", var)
        assert a.mean() < p.mean(), (var, a.mean(), p.mean())
        # and at every speed, not only on average (a much weaker design could pass the mean)
        assert np.all(a < p), (var, np.flatnonzero(a >= p))


@pytest.mark.parametrize("case", ["active_e0", "hinf_e0"])
def test_sweep_travel_and_force_within_limits(sweep, case):
    """The certificates of seed000_refined and seed000_hinf (sim_bump_travel, sim_bump_force,
    e_r = 0) claim travel <= 0.1 m and |u| <= 1500 N on the bump at every speed of the sweep."""
    _, runs = sweep
    for r in rc.by_case(runs)[case]:
        m = r.metrics
        assert max(m["body.travel_front"]["peak_abs"], m["body.travel_rear"]["peak_abs"]) <= 0.1, r.value
        assert max(m["ctrl.u_unsat[1]"]["peak_abs"], m["ctrl.u_unsat[2]"]["peak_abs"]) <= 1500.0, r.value


def test_refined_design_meets_the_targets_in_the_cosimulation(sweep):
    """Issue 11 item 4 (seed 000 sec. 4.4 claims 44.11 % / 28.50 %): mean per-speed improvement
    of the peak body acceleration >= 40 % and of the pitch acceleration >= 25 %, e_r = 0,
    measured on the FMU co-simulation (not the synthesis step's linear simulation)."""
    _, runs = sweep
    for var, target in (("body.z_s_ddot", 0.40), ("body.phi_ddot", 0.25)):
        p, a = _series(runs, "passive_e0", var), _series(runs, "active_e0", var)
        assert np.mean(1 - a / p) >= target, (var, np.mean(1 - a / p))


def test_fig3_zero_eccentricity_no_force(fmus, tmp_path):
    """The report's Fig. 3 (HubMotor FMU): e_r = 0 gives exactly zero vertical force (seed 000
    sec. 4.2, equal air gaps), 10 % and 20 % a force that grows with the eccentricity."""
    import reproduce
    f3 = reproduce.seed000_fig3(tmp_path, duration=0.06, step=2e-5)
    peaks = {r["e_r"]: r["peak"] for r in f3["rows"]}
    assert peaks[0.0] == 0.0
    assert 0.0 < peaks[0.1] < peaks[0.2]
    assert (tmp_path / "seed000_fig3_motor_force.png").stat().st_size > 10_000
