"""The FMUs' Windows binaries: built by MinGW-w64, checked as PE files and run under Wine.

* Every FMU of ``fmus/`` (FMI 2.0, ``binaries/win64``) and ``fmus/fmi3/`` (FMI 3.0,
  ``binaries/x86_64-windows``), the controller designs with written gains included, has a DLL
  beside its Linux binary that exports exactly the FMI functions (the lists are parsed from the
  FMI headers fmpy ships) and imports only ``KERNEL32.dll`` and ``msvcrt.dll`` (present on every
  Windows; the MinGW runtime is linked statically) -- read from the PE tables with objdump.
* A small FMI host of ours (``tests/wine_host.c``, cross-compiled, the orchestrator's own
  compiled loop inside) runs under Wine every FMU's default experiment and the wired cases --
  bump40 (road, two hub motors, half car, controller with the gains of
  ``gains/seed000_hinf.json``; and the baked ``Controller_seed000_hinf`` FMU), the quarter car
  with every seed 001 controller FMU -- and its records are compared with the orchestrator's on
  Linux (same plan, same call sequence).

Result (measured here, asserted below): bit for bit, except where a block evaluates sin, cos,
exp or log (the hub motors' force, the cosine and random roads): MinGW-w64's libm and glibc's
round some of those results differently, by one unit in the last place (measured directly by
``tests/libm_probe.c`` compiled with both). Those differences start at the first sample where
such a source output differs, and stay below 1e-14 of each signal's peak. The Windows FMI 2.0
and FMI 3.0 binaries give each other's results bit for bit.

Needs x86_64-w64-mingw32-gcc and wine (``.ci/run`` installs them); without them these tests
fail, they are not skipped. Cost: one Wine prefix in ``build/wine/prefix`` (first start a few
seconds), then one Wine process for all runs.
"""
from __future__ import annotations

import re
import shutil
import subprocess
import textwrap
import zipfile
from pathlib import Path

import fmpy
import numpy as np
import pytest

import wine_host as W
from conftest import BUILDABLE, FMU3_DIR, FMU_DIR, ROOT
from models import build
from orchestrator import master
from orchestrator.plan import model_info, validate

HEADERS = Path(fmpy.__file__).resolve().parent / "c-code"
SYSTEM_DLLS = {"kernel32.dll", "msvcrt.dll"}
#: signals of blocks that are functions of time through sin/cos/exp/log (libm): where a
#: Windows/Linux difference can start
SOURCES = ("motor_front.F_v", "motor_rear.F_v", "road.q_front", "road.dq_front", "road.q_rear",
           "road.dq_rear")
REL_TOL = 1e-14      # of each signal's peak; measured: 1.2e-15 at most (the printed table)


def fmi2_cs_functions() -> set:
    """FMI 2.0 common + Co-Simulation functions of fmi2Functions.h (not the Model Exchange ones)."""
    text = (HEADERS / "fmi2Functions.h").read_text()
    body = text[text.index("FMI2_Export fmi2GetTypesPlatformTYPE"):]
    me = body.index("Functions for FMI2 for Model Exchange")
    cs = body.index("Functions for FMI2 for Co-Simulation")
    body = body[:me] + body[cs:]
    return set(re.findall(r"FMI2_Export\s+\w+TYPE\s+(fmi2\w+);", body))


def fmi3_functions() -> set:
    return set(re.findall(r"^FMI3_Export\s+\w+TYPE\s+(fmi3\w+);", (HEADERS / "fmi3Functions.h").read_text(), re.M))


@pytest.fixture(scope="module")
def tools():
    missing = [t for t, ok in (("x86_64-w64-mingw32-gcc", shutil.which(W.MINGW)), ("wine", W.wine()),
                               ("objdump", W.objdump())) if not ok]
    assert not missing, (f"{', '.join(missing)} not installed (Debian: gcc-mingw-w64-x86-64, wine, "
                         "wine64; .ci/run installs them)")


@pytest.fixture(scope="module")
def all_fmus(tools, fmu_path, fmu3_path):
    """Every FMU of fmus/ and fmus/fmi3/ with its FMI version, the controller designs included."""
    for b in BUILDABLE:
        fmu_path(b)
        fmu3_path(b)
    out = [(p, 2) for p in sorted(FMU_DIR.glob("*.fmu"))] + [(p, 3) for p in sorted(FMU3_DIR.glob("*.fmu"))]
    designs = {v: sorted(p.stem for p, w in out if w == v and p.stem.startswith("Controller_")) for v in (2, 3)}
    gains = sorted("Controller_" + g.stem for g in (ROOT / "gains").glob("*.json"))
    assert gains and designs[2] == designs[3] == gains, \
        f"controller designs {designs} do not match gains/ {gains}: run `make fmus`"
    return out


# ------------------------------------------------------------------------------ PE tables

def test_every_fmu_has_a_windows_dll_beside_the_linux_binary(all_fmus):
    for fmu, v in all_fmus:
        names = set(W.fmu_binaries(fmu))
        linux, win = ("linux64", "win64") if v == 2 else ("x86_64-linux", "x86_64-windows")
        assert names == {f"binaries/{linux}/{fmu.stem}.so", f"binaries/{win}/{fmu.stem}.dll"}, fmu


def test_dlls_export_exactly_the_fmi_functions_and_import_only_system_dlls(all_fmus, tmp_path):
    expected = {2: fmi2_cs_functions(), 3: fmi3_functions()}
    assert len(expected[2]) == 34 and len(expected[3]) == 75
    imported = set()
    for fmu, v in all_fmus:
        dll = next(b for n, b in W.fmu_binaries(fmu).items() if n.endswith(".dll"))
        exports, imports = W.pe_tables(dll, tmp_path)
        assert exports == expected[v], (fmu, exports ^ expected[v])
        assert {i.lower() for i in imports} <= SYSTEM_DLLS, (fmu, imports)
        imported |= {i.lower() for i in imports}
    assert imported == SYSTEM_DLLS


def test_without_the_cross_compiler_linux_only_and_a_note(monkeypatch, tmp_path, capsys):
    monkeypatch.setenv("WIN64_CC", "")
    assert build.main(["Road", "--out", str(tmp_path)]) == 0
    assert "not found: building linux64 binaries only, no win64" in capsys.readouterr().err
    with zipfile.ZipFile(tmp_path / "Road.fmu") as z:
        assert [n for n in z.namelist() if n.startswith("binaries/")] == ["binaries/linux64/Road.so"]


@pytest.mark.parametrize("fmi_version", [2, 3])
def test_two_builds_give_the_same_bytes(tools, tmp_path, fmi_version):
    """An FMU is a function of its sources: two builds in different (temporary) folders give
    the same bytes, the win64 DLL included (MinGW's ld picks a DLL's image base from a hash of
    its output path unless told not to)."""
    for out in ("a", "b"):
        assert build.main(["Controller", "--out", str(tmp_path / out), "--force",
                           "--fmi-version", str(fmi_version)]) == 0
    with zipfile.ZipFile(tmp_path / "a" / "Controller.fmu") as a, \
            zipfile.ZipFile(tmp_path / "b" / "Controller.fmu") as b:
        assert a.namelist() == b.namelist()
        assert any(n.endswith(".dll") for n in a.namelist())
        assert [n for n in a.namelist() if a.read(n) != b.read(n)] == []


# ------------------------------------------------------------------------------ libm

def test_libm_of_mingw_and_glibc_differ_in_the_last_bit(tools, tmp_path):
    """The reason for the non-bit-for-bit signals: sin/cos/exp/log of the two runtimes.

    exp and log differ by one unit in the last place; sin and cos by at most 2**-52 (one unit
    in the last place of a result of order 1: near the zeros of sin/cos of large arguments
    MinGW-w64's argument reduction leaves an absolute error of that order, many ulps of the
    tiny result).
    """
    src = Path(__file__).with_name("libm_probe.c")
    exe_l, exe_w = tmp_path / "probe", tmp_path / "probe.exe"
    for cc, exe in (("gcc", exe_l), (W.MINGW, exe_w)):
        r = subprocess.run([cc, "-std=c99", "-O2", "-o", str(exe), str(src), "-lm"], capture_output=True, text=True)
        assert r.returncode == 0, r.stderr
    rng = np.random.default_rng(0)
    x = np.concatenate([np.linspace(-30.0, 200.0, 100_000), rng.uniform(0.0, 2 * np.pi, 100_000)])
    (tmp_path / "x.bin").write_bytes(x.astype("<f8").tobytes())
    subprocess.run([str(exe_l), str(tmp_path / "x.bin"), str(tmp_path / "l.bin")], check=True)
    subprocess.run([W.wine(), str(exe_w), W.winpath(tmp_path / "x.bin"), W.winpath(tmp_path / "w.bin")],
                   env=W.wine_env(), check=True, capture_output=True, timeout=120)
    lin = np.fromfile(tmp_path / "l.bin", "<f8").reshape(-1, 4)
    win = np.fromfile(tmp_path / "w.bin", "<f8").reshape(-1, 4)
    ulps = np.abs(lin.view(np.int64) - win.view(np.int64))
    counts = {f: int((ulps[:, k] > 0).sum()) for k, f in enumerate(("sin", "cos", "exp", "log"))}
    print(f"\nlibm differences in {len(x)} arguments (MinGW-w64 vs glibc): {counts}")
    assert counts["sin"] > 0 and counts["cos"] > 0     # the two runtimes do differ ...
    assert np.abs(lin[:, :2] - win[:, :2]).max() <= 2.0 ** -52   # ... in the last bit
    assert ulps[:, 2:].max() <= 1


# ------------------------------------------------------------------------------ runs under Wine

def _default_plans(all_fmus, tmp):
    """One plan per FMU: its DefaultExperiment, inputs at their start values, every Real output."""
    plans = []
    for fmu, v in all_fmus:
        info = model_info(fmu)
        de = info.md.defaultExperiment
        outs = [n for n, x in info.vars.items() if x.causality == "output" and x.type == "Real"]
        y = tmp / f"default_{fmu.stem}_fmi{v}.yaml"
        y.write_text(textwrap.dedent(f"""\
            name: default_{fmu.stem}
            instances: {{x: {{fmu: {fmu}}}}}
            experiment: {{start: {de.startTime}, stop: {de.stopTime}, step: {de.stepSize}}}
            record: [{", ".join(f'"x.{o}"' for o in outs)}]
            """))
        plans += validate(y)[1]
    return plans


def _wired_plans(tmp):
    """bump40 (gains file and baked design) and the quarter car with each seed 001 design."""
    d2, d3 = FMU_DIR, FMU3_DIR
    rec40 = ("[body.z_s_ddot, body.phi_ddot, body.travel_front, body.travel_rear, body.tyre_load_front, "
             "body.tyre_load_rear, ctrl.u, ctrl.u_unsat, motor_front.F_v, motor_rear.F_v, road.q_front, "
             "road.dq_front, road.q_rear, road.dq_rear]")
    recqc = ("[body.body_acc, body.travel, body.travel_ratio, body.tyre_load_ratio, ctrl.u, road.q_front, "
             "road.dq_front]")
    designs = sorted(g.stem for g in (ROOT / "gains").glob("seed001_*.json"))
    plans = []
    for v, d in ((2, d2), (3, d3)):
        inst = "" if v == 2 else textwrap.dedent(f"""\
            instances:
              road: {{fmu: {d}/Road.fmu}}
              motor_front: {{fmu: {d}/HubMotor.fmu}}
              motor_rear: {{fmu: {d}/HubMotor.fmu}}
              body: {{fmu: {d}/HalfCar.fmu}}
              ctrl: {{fmu: {d}/Controller.fmu}}
            """)
        y = tmp / f"bump40_fmi{v}.yaml"
        y.write_text(f"extends: {ROOT}/scenarios/bump40.yaml\nname: bump40_fmi{v}\n{inst}record: {rec40}\n"
                     f"cases:\n  baked:\n    label: baked\n    instances: {{ctrl: {{fmu: {d}/Controller_seed000_hinf.fmu}}}}\n")
        plans += validate(y)[1]
        qinst = "" if v == 2 else (f"instances:\n  road: {{fmu: {d}/Road.fmu}}\n  body: {{fmu: {d}/QuarterCar.fmu}}\n"
                                   f"  ctrl: {{fmu: {d}/Controller.fmu}}\n")
        cases = "".join(f"  {g}:\n    label: {g}\n    instances: {{ctrl: {{fmu: {d}/Controller_{g}.fmu}}}}\n"
                        for g in designs)
        y = tmp / f"quartercar_fmi{v}.yaml"
        y.write_text(f"extends: {ROOT}/scenarios/base/quartercar.yaml\nname: quartercar_fmi{v}\n{qinst}"
                     "parameters:\n  road: {profile: 2, cosine_height: 0.05, cosine_length: 5.0, cosine_count: 5}\n"
                     f"experiment: {{stop: 1.0}}\nrecord: {recqc}\ncases:\n{cases}")
        plans += validate(y)[1]
    return plans


@pytest.fixture(scope="module")
def wine_runs(all_fmus, tmp_path_factory):
    """``[(plan, Windows record, Linux record)]`` for every default experiment and wired case."""
    tmp = tmp_path_factory.mktemp("wine")
    plans = _default_plans(all_fmus, tmp) + _wired_plans(tmp)
    wins = W.run_plans(plans, tmp / "work")
    runs = [(p, w, master.run(p, loop="c").values) for p, w in zip(plans, wins)]
    lines = ["", f"{'run':44s} {'FMI':>3s} {'samples':>8s}  result"]
    for p, w, lin in runs:
        d = np.abs(w - lin)
        rel = [d[:, j].max() / max(np.abs(lin[:, j]).max(), 1e-300) for j in range(d.shape[1])]
        res = "bit for bit" if not d.any() else \
            f"{int((d > 0).sum())} values differ, max {max(rel):.1e} of the peak"
        lines.append(f"{p.scenario + '/' + p.case:44s} {p.instances[0].fmi_version:3d} {d.size:8d}  {res}")
    print("\n".join(lines))
    return runs


def _id(plan):
    return (plan.scenario.replace("_fmi3", "").replace("_fmi2", ""), plan.case,
            tuple(Path(i.fmu).name for i in plan.instances))


def test_windows_equals_linux_bit_for_bit_or_by_a_libm_ulp(wine_runs):
    for plan, win, lin in wine_runs:
        where = f"{plan.scenario}/{plan.case}"
        assert win.shape == lin.shape and np.isfinite(win).all(), where
        diff = win != lin
        if not diff.any():
            continue
        names = plan.record_names
        src = [j for j, n in enumerate(names)
               if n in SOURCES or (plan.scenario.startswith("default_HubMotor") and n == "x.F_v")
               or (plan.scenario.startswith("default_Road") and n.startswith("x."))]
        assert src, f"{where}: differs, but records no libm source output: {names}"
        first_src = min((int(np.argmax(diff[:, j])) for j in src if diff[:, j].any()), default=None)
        assert first_src is not None, f"{where}: differs without a difference in its sources"
        for j, n in enumerate(names):
            if diff[:, j].any():
                assert int(np.argmax(diff[:, j])) >= first_src, f"{where}: {n} differs before its sources"
                peak = np.abs(lin[:, j]).max()
                assert np.abs(win[:, j] - lin[:, j]).max() <= REL_TOL * peak, (where, n)


def test_blocks_without_libm_calls_are_bit_for_bit(wine_runs):
    """Body, controller and pulse road evaluate only + - * / sqrt (exact in IEEE 754)."""
    for plan, win, lin in wine_runs:
        if plan.scenario.startswith("default_") and not plan.scenario.startswith("default_HubMotor"):
            assert np.array_equal(win, lin), plan.scenario
        if plan.scenario.startswith("bump40") and plan.case == "passive":
            # no feedback: the body sees the motors' force; before the first motor difference
            # every signal is bit for bit (asserted above); the road (triangular bump) always is
            for n in ("road.q_front", "road.dq_front", "road.q_rear", "road.dq_rear"):
                j = plan.record_names.index(n)
                assert np.array_equal(win[:, j], lin[:, j]), n


def test_fmi2_and_fmi3_dlls_give_the_same_results(wine_runs):
    by = {}
    for plan, win, _ in wine_runs:
        by.setdefault(_id(plan), {})[plan.instances[0].fmi_version] = win
    pairs = [r for r in by.values() if len(r) == 2]
    assert len(pairs) >= len(BUILDABLE) + 3 + 5
    for r in pairs:
        assert np.array_equal(r[2], r[3])


def test_baked_gains_equal_gains_set_as_parameters(wine_runs):
    """Controller_<design>.fmu (gains written into the FMU) = Controller.fmu + gains file."""
    runs = {(p.scenario, p.case): w for p, w, _ in wine_runs}
    for v in (2, 3):
        for scen, baked, given in ((f"bump40_fmi{v}", "baked", "hinf"),
                                   (f"quartercar_fmi{v}", "seed001_full_sof", "full_sof"),
                                   (f"quartercar_fmi{v}", "seed001_ff_sof", "ff_sof")):
            assert np.array_equal(runs[(scen, baked)], runs[(scen, given)]), (scen, baked)
            assert not np.array_equal(runs[(scen, given)], runs[(scen, "passive")])
