"""Units of the FMUs' variables and of every connection the shipped scenarios make.

Expected values come from the blocks' declarations (``models/<Block>/model.yaml``) and the SI
base exponents of ``models/units.yaml``, not from the orchestrator's unit code: every
connection of every scenario (arrays element by element, every case's FMU) joins the same
physical quantity, or ends in a port declared ``generic_unit`` (no unit on purpose: the
Controller's ``y`` takes any measurement). The orchestrator's own check of a connection's units
(``ModelInfo.unit_mismatch``) is tested on a scenario that wires metres into newtons.
"""
from __future__ import annotations

import functools
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest
import yaml

from conftest import ROOT

from models import declarations
from orchestrator import scenario as S

SCENARIOS = sorted((ROOT / "scenarios").glob("*.yaml"))
UNITS = yaml.safe_load((ROOT / "models" / "units.yaml").read_text())


@functools.lru_cache(maxsize=None)
def _decl(block):
    return declarations.load(block)


def _block_of(fmu: Path) -> str:
    """Block of an FMU file: ``Controller_seed000_hinf.fmu`` is a Controller variant."""
    return next(b for b in declarations.BLOCKS if fmu.stem == b or fmu.stem.startswith(b + "_"))


def _quantity(unit):
    """SI base exponents of a unit of units.yaml (factor/offset included), None for no unit."""
    if unit is None:
        return None
    spec = dict(UNITS[unit] or {})
    spec.pop("display", None)
    return tuple(sorted(spec.items()))


def _elements(decl, name):
    """Scalar variables of ``name`` (an array base name expands to its elements)."""
    by = decl.by_name()
    if name in by:
        return [by[name]]
    return [v for v in decl.variables if v.base == name]


def test_state_outputs_carry_the_units_of_the_papers_state_vectors():
    """seed 000 sec. 1.5: x = [z_sf-z_uf, z_sr-z_ur, z_uf-q_f, z_ur-q_r, dz_sf, dz_sr, dz_uf, dz_ur];
    seed 001 eq. (32): x = [z_s-z_u, dz_s, z_u-z_r, dz_u]."""
    hc = _decl("HalfCar").by_name()
    assert [hc[f"x[{i}]"].unit for i in range(1, 9)] == ["m"] * 4 + ["m/s"] * 4
    qc = _decl("QuarterCar").by_name()
    assert [qc[f"x[{i}]"].unit for i in range(1, 5)] == ["m", "m/s", "m", "m/s"]
    ctl = _decl("Controller").by_name()
    # generic ports: no unit (a "1" would claim dimensionless and misfit every wiring)
    for n in ("y[1]", "y[8]", "K[1,1]", "K[2,8]"):
        assert ctl[n].unit is None and ctl[n].generic_unit, n
    assert ctl["u[1]"].unit == "N" and ctl["u_max"].unit == "N"


def test_every_real_variable_has_a_unit_or_is_a_documented_generic_port():
    for block in declarations.BLOCKS:
        for v in _decl(block).variables:
            if v.type == "Real":
                assert (v.unit is None) == bool(v.generic_unit), (block, v.name)
                if v.unit is not None:
                    assert v.unit in UNITS, (block, v.name, v.unit)
            else:
                assert v.unit is None and not v.generic_unit, (block, v.name)


@pytest.mark.parametrize("path", SCENARIOS, ids=[p.stem for p in SCENARIOS])
def test_every_scenario_connection_joins_compatible_units(path):
    scen = S.load(path)
    checked = 0
    for case in scen.cases:
        decls = {inst: _decl(_block_of(Path(fmu))) for inst, fmu in case.instances.items()}
        for c in scen.connections:
            src = _elements(decls[c.src.instance], c.src.variable)
            dst = _elements(decls[c.dst.instance], c.dst.variable)
            assert src and len(src) == len(dst), (path.name, str(c.src), str(c.dst))
            for a, b in zip(src, dst):
                where = f"{path.name} ({case.name}): {c.src.instance}.{a.name} -> {c.dst.instance}.{b.name}"
                if a.generic_unit or b.generic_unit:
                    assert (a.unit is None) or (b.unit is None), where
                else:
                    assert a.unit is not None and b.unit is not None, where
                    assert _quantity(a.unit) == _quantity(b.unit), f"{where}: {a.unit} vs {b.unit}"
                checked += 1
    assert checked >= len(scen.connections)


def test_orchestrator_refuses_a_unit_mismatch(tmp_path):
    """Metres into newtons (road.q_front -> body.F_act_front) is a validation error naming both
    units; metres into the Controller's generic y is accepted (the shipped scenarios do it)."""
    fmus = ROOT / "fmus"
    (tmp_path / "s.yaml").write_text(textwrap.dedent(f"""\
        name: mismatch
        instances:
          road: {{fmu: {fmus / 'Road.fmu'}}}
          body: {{fmu: {fmus / 'HalfCar.fmu'}}}
          ctrl: {{fmu: {fmus / 'Controller.fmu'}}}
        connections:
          - road.q_front -> body.F_act_front
          - road.dq_front -> body.dq_front
          - road.q_rear -> ctrl.y[1]
        experiment: {{stop: 0.01, step: 0.001}}
        record: [body.z_s]
        """))
    r = subprocess.run([sys.executable, "-m", "orchestrator", "validate", str(tmp_path / "s.yaml")],
                       cwd=ROOT, capture_output=True, text=True)
    assert r.returncode == 2 and "Traceback" not in r.stderr, r.stderr
    assert "'road.q_front -> body.F_act_front': unit mismatch, source is m, destination is N " \
           "(different physical quantities)" in r.stderr, r.stderr
    assert r.stderr.count("unit mismatch") == 1, r.stderr
