"""The fused C loop of ``make bench`` (bench/fused.py, row (f)) computes the co-simulation.

The blocks' own model.c compiled into one program without the FMI boundary, stepped in the
Gauss-Seidel order of docs/scenario-format.md: its recorded values must equal the
orchestrator's run of the FMUs bit for bit (same equations, same compiler flags, same order),
so that the bench's ratio compares the same computation. Also: the wiring check refuses a
system the loop does not implement, and the per-block timing makes exactly the FMI calls of
the orchestrator's macro step.
"""
from __future__ import annotations

import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "bench"))

import fused  # noqa: E402

from orchestrator import master  # noqa: E402
from orchestrator.plan import sweep_plans, validate  # noqa: E402


@pytest.fixture(scope="module")
def bump40(fmu_path):
    for b in ("Road", "HubMotor", "HalfCar", "Controller"):
        fmu_path(b)
    return validate(ROOT / "scenarios" / "bump40.yaml")


def test_fused_loop_equals_the_cosimulation_bit_for_bit(bump40):
    scen, plans = bump40
    fused.check_wiring(scen)
    for p in plans:
        p = replace(p, n_steps=4000)                 # both bumps crossed by t = 0.4 s
        got = fused.run(p)
        want = master.run(p).values
        assert got.shape == want.shape
        assert np.array_equal(got, want), p.case
        assert np.abs(want).max() > 0


def test_fused_loop_on_sweep_points_with_other_eccentricity(fmu_path):
    for b in ("Road", "HubMotor", "HalfCar", "Controller"):
        fmu_path(b)
    scen, plans = validate(ROOT / "scenarios" / "gbt4970_sweep.yaml")
    p = next(c for c in plans if c.case == "active_e10")
    for q in sweep_plans(scen, p)[::12]:              # 10, 34, 58 km/h
        q = replace(q, n_steps=3000)
        assert np.array_equal(fused.run(q), master.run(q).values), q.run_id


def test_wiring_and_algorithm_refused(bump40, tmp_path):
    scen, plans = bump40
    with pytest.raises(ValueError, match="Gauss-Seidel"):
        fused.System(replace(plans[0], algorithm="jacobi"))
    bad = replace(scen, connections=scen.connections[:-1])
    with pytest.raises(ValueError, match="connections differ"):
        fused.check_wiring(bad)


def test_block_costs_make_the_macro_steps_calls(bump40):
    _, plans = bump40
    c = fused.block_costs(replace(plans[1], n_steps=500), repeat=1)
    prog = master._program(plans[1])
    names = [i.name for i in plans[1].instances]
    assert set(c) == set(names)
    for k, n in enumerate(names):
        assert c[n]["calls"] == sum(1 for r in prog.rows if r[1] == k)
        assert all(c[n][key] > 0 for key in ("doStep", "doStep+get", "all calls",
                                            "hooks step+outputs"))
    assert sum(v["calls"] for v in c.values()) == len(prog.rows) == 20
