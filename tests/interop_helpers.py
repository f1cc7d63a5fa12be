"""Helpers of the interoperability tests (tests/test_interop_*.py): a half-car scenario written
with absolute FMU paths and a gains file chosen here, libcosim runs, and the orchestrator's
master run with the data flow of a tool that does not resolve direct feedthrough."""
from __future__ import annotations

import dataclasses
import json
import textwrap
from pathlib import Path

import numpy as np

#: Gains of the "active" case, chosen here (not computed by the synthesis): sky-hook damping on
#: the body velocities above each axle and extra travel stiffness, u = K x with
#: x = [z_sf-z_uf, z_sr-z_ur, z_uf-q_f, z_ur-q_r, dz_sf, dz_sr, dz_uf, dz_ur]. The controller
#: input y is the body state x, so ctrl.u depends directly on body.x (direct feedthrough).
GAINS = {"K[1,1]": -3000.0, "K[1,5]": -2000.0, "K[2,2]": -3000.0, "K[2,6]": -2000.0,
         "K[1,7]": 150.0, "K[2,8]": 150.0}

RECORD = ["body.x", "body.z_s_ddot", "body.phi_ddot", "body.travel_front", "body.travel_rear",
          "body.tyre_load_front", "body.tyre_load_rear", "ctrl.u", "road.q_front",
          "motor_front.F_v"]


def halfcar_plant_record() -> dict:
    """The ``"plant"`` record of a gains file designed for the default HalfCar: every Real
    parameter's start value from ``models/HalfCar/model.yaml`` (the design check of
    ``orchestrator/designcheck.py`` compares it with the body the gains drive)."""
    from models.declarations import load
    decl = load("HalfCar")
    return {"model": "HalfCar", "parameters": {v.name: v.start for v in decl.variables
                                               if v.causality == "parameter" and v.type == "Real"}}


def halfcar_scenario(tmp: Path, fmu_path, stop=0.6, step=1.0e-4, name="interop") -> Path:
    """Write the seed 000 half car (road, two hub motors, body, controller) into ``tmp``.

    Two cases: ``passive`` (the controller's default gains K = 0) and ``active``
    (:data:`GAINS` through a gains file). The pulse road arrives at the front wheel at 0.1 s,
    at the rear wheel about 0.35 s later (40 km/h).

    Returns
    -------
    Path
        The scenario file.
    """
    tmp = Path(tmp)
    (tmp / "gains.json").write_text(json.dumps({"design": "interop test", "parameters": GAINS,
                                                "plant": halfcar_plant_record()}))
    f = {b: fmu_path(b) for b in ("Road", "HubMotor", "HalfCar", "Controller")}
    text = textwrap.dedent(f"""\
        name: {name}
        instances:
          road:        {{fmu: {f['Road']}}}
          motor_front: {{fmu: {f['HubMotor']}}}
          motor_rear:  {{fmu: {f['HubMotor']}}}
          body:        {{fmu: {f['HalfCar']}}}
          ctrl:        {{fmu: {f['Controller']}}}
        parameters:
          road:        {{profile: 1, speed: {{value: 40, unit: km/h}}}}
          motor_front: {{speed: {{value: 40, unit: km/h}}, e_r: 0.1}}
          motor_rear:  {{speed: {{value: 40, unit: km/h}}, e_r: 0.1}}
        connections:
          - road.q_front -> body.q_front
          - road.q_rear -> body.q_rear
          - road.dq_front -> body.dq_front
          - road.dq_rear -> body.dq_rear
          - motor_front.F_v -> body.F_motor_front
          - motor_rear.F_v -> body.F_motor_rear
          - body.x -> ctrl.y
          - ctrl.u[1] -> body.F_act_front
          - ctrl.u[2] -> body.F_act_rear
        experiment: {{start: 0.0, stop: {stop}, step: {step}}}
        record: {json.dumps(RECORD)}
        cases:
          passive: {{label: passive}}
          active:
            label: active
            parameters:
              ctrl: {{gains: gains.json}}
        """)
    p = tmp / f"{name}.yaml"
    p.write_text(text)
    return p


def quartercar_scenario(tmp: Path, fmu_path, stop=0.5, step=1.0e-4) -> Path:
    """Write the seed 001 quarter car (road, body, static output feedback) into ``tmp``.

    Cases ``passive`` (K = 0) and ``active`` (``u = K y``, ``y = [z_s - z_u, dz_s, dz_u]``,
    gains chosen here). Two cosine bumps (5 cm, 5 m) at 25 m/s.
    """
    tmp = Path(tmp)
    f = fmu_path
    p = tmp / "qc.yaml"
    p.write_text(textwrap.dedent(f"""\
        name: qc
        instances:
          road: {{fmu: {f('Road')}}}
          body: {{fmu: {f('QuarterCar')}}}
          ctrl: {{fmu: {f('Controller')}}}
        parameters:
          road: {{speed: 25.0, profile: 2, cosine_height: 0.05, cosine_length: 5.0, cosine_count: 2}}
        connections:
          - road.q_front -> body.z_r
          - road.dq_front -> body.dz_r
          - body.x[1] -> ctrl.y[1]
          - body.x[2] -> ctrl.y[2]
          - body.x[4] -> ctrl.y[3]
          - ctrl.u[1] -> body.u
        experiment: {{start: 0.0, stop: {stop}, step: {step}}}
        record: [body.x, body.body_acc, body.travel, body.tyre_load_ratio, "ctrl.u[1]"]
        cases:
          passive: {{}}
          active:
            parameters:
              ctrl: {{"K[1,1]": -2000.0, "K[1,2]": -1500.0, "K[1,3]": 300.0}}
        """))
    return p


def plan_of(scenario, case, algorithm=None, single_level=False):
    """The orchestrator's plan of one case (optionally another algorithm / data flow).

    ``single_level=True`` merges every propagation level into one: all connected outputs are
    read first, then all inputs are set. A feedthrough output (``ctrl.u``) is then read before
    its own inputs (``ctrl.y``) are refreshed, i.e. one communication step late -- the data flow
    of a master that transfers every output once per step without ordering by feedthrough
    (libcosim's fixed-step algorithm, a parallel FMU container).
    """
    from orchestrator.plan import Level, validate
    _, plans = validate(scenario)
    plan = next(p for p in plans if p.case == case)
    if algorithm is not None:
        plan = dataclasses.replace(plan, algorithm=algorithm)
    if single_level:
        merged = Level(tuple(g for lv in plan.levels for g in lv.gets),
                       tuple(s for lv in plan.levels for s in lv.sets))
        plan = dataclasses.replace(plan, levels=(merged,))
    return plan


def libcosim_run(source, names, n_steps, step):
    """Run an SSP archive (or a single FMU) in libcosim and record ``names``.

    Parameters
    ----------
    source : Path
        An ``.ssp`` archive (loaded by libcosim's SSP loader, with the algorithm of its
        ``DefaultExperiment`` annotation), or an ``.fmu`` (added as the only slave).
    names : list of str
        ``instance.variable`` (SSP) or ``variable`` (FMU; instance name ``fmu``).
    n_steps : int
    step : float
        Communication step in seconds (libcosim counts time in integer nanoseconds).

    Returns
    -------
    time : ndarray, shape (n_steps + 1,)
        Seconds, from libcosim's nanosecond time points.
    values : ndarray, shape (n_steps + 1, len(names))
    """
    from libcosimpy.CosimEnums import CosimVariableType
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver
    from libcosimpy.CosimSlave import CosimLocalSlave

    log_output_level(CosimLogLevel.WARNING)
    step_ns = int(round(step * 1e9))
    assert abs(step_ns - step * 1e9) < 1e-6 * step * 1e9, "step is not a whole number of ns"
    source = Path(source)
    if source.suffix == ".ssp":
        ex = CosimExecution.from_ssp_file(str(source))
        slaves = None
    else:
        ex = CosimExecution.from_step_size(step_ns)
        slaves = [CosimLocalSlave(str(source), "fmu")]   # kept alive with the execution
        ex.add_local_slave(slaves[0])
        names = [f"fmu.{n}" for n in names]
    obs = CosimObserver.create_time_series(n_steps + 16)
    assert ex.add_observer(obs)
    index = {s.name.decode(): s.index for s in ex.slave_infos()}
    refs = []
    for n in names:
        inst, var = n.split(".", 1)
        vrs = {v.name.decode(): v.reference for v in ex.slave_variables(index[inst])}
        refs.append((index[inst], vrs[var]))
        assert obs.start_time_series(index[inst], vrs[var], CosimVariableType.REAL)
    assert ex.step(n_steps), "libcosim: step failed"
    t = np.empty(n_steps + 1)
    out = np.empty((n_steps + 1, len(names)))
    for j, (si, vr) in enumerate(refs):
        # libcosimpy trims the returned samples by counting step numbers equal to 0, which
        # drops one sample when step 0 is included: read steps 0..n-1, then step n alone.
        tp, st, v = obs.time_series_real_samples(si, vr, 0, n_steps + 1)
        tp2, st2, v2 = obs.time_series_real_samples(si, vr, n_steps, 1)
        assert list(st) + list(st2) == list(range(n_steps + 1))
        out[:, j] = list(v) + list(v2)
        t[:] = np.array(list(tp) + list(tp2)) * 1e-9
    del slaves
    return t, out


def container_description(desc, sequential: bool, name="halfcar.fmu") -> dict:
    """fmu-manipulation-toolbox ``fmucontainer`` JSON description of a system.

    Each instance is embedded from its own copy ``<instance>.fmu`` (the caller copies the files
    into the ``-fmu-directory``), in the orchestrator's Gauss-Seidel order; every scenario
    connection is a ``link``; the parameter bindings are ``start`` values; every recorded
    variable is exposed as the container output ``rec.<instance>.<variable>`` (linked outputs are
    already exposed by the container as locals named ``<instance>.<variable>``).

    Parameters
    ----------
    desc : orchestrator.ssp.SystemDescription
    sequential : bool
        ``True``: the container steps the FMUs one after the other, each with the outputs just
        computed by the previous ones (Gauss-Seidel in list order); ``False``: all FMUs step
        with the outputs of the previous step (Jacobi, no feedthrough ordering).
    """
    def fmt(p):
        if p.type == "Real":
            return repr(float(p.value))
        return str(int(p.value)) if p.type == "Integer" else ("true" if p.value else "false")
    return {
        "name": name, "step_size": desc.step, "sequential": sequential, "mt": False,
        "auto_link": False, "auto_input": False, "auto_output": False, "auto_parameter": False,
        "fmu": [f"{n}.fmu" for n in desc.gs_order],
        "link": [[f"{a}.fmu", b, f"{c}.fmu", d] for a, b, c, d in desc.connections],
        "output": [[f"{i}.fmu", v, f"rec.{i}.{v}"] for i, v in desc.record],
        "start": [[f"{i}.fmu", p.name, fmt(p)] for i, ps in desc.parameters.items() for p in ps],
    }


def build_container(desc, folder: Path, sequential: bool) -> Path:
    """Copy the FMUs, write the JSON description and run the ``fmucontainer`` command.

    Returns
    -------
    Path
        The container FMU (``folder/halfcar.fmu``).
    """
    import shutil
    import subprocess
    import sys
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    for inst, fmu in desc.instances:
        shutil.copyfile(fmu, folder / f"{inst}.fmu")
    (folder / "halfcar.json").write_text(json.dumps(container_description(desc, sequential),
                                                    indent=1))
    exe = Path(sys.executable).parent / "fmucontainer"
    exe = str(exe) if exe.is_file() else (shutil.which("fmucontainer") or "fmucontainer")
    r = subprocess.run([exe, "-container", "halfcar.json", "-fmu-directory", "."], cwd=folder,
                       capture_output=True, text=True)
    out = folder / "halfcar.fmu"
    assert r.returncode == 0 and out.is_file(), r.stdout + r.stderr
    return out


def _drop_log(env, instance, status, category, message):   # noqa: ARG001 - FMI logger signature
    return None


_FMPY_LOG = {}


def revive_fmpy_logger():
    """Point fmpy's native logger proxy at a callback that lives as long as the process.

    fmpy formats FMU log messages in ``fmpy/logging/<platform>/logging.so``, which keeps ONE
    global target (``s_logger``), replaced by every ``addLoggerProxy`` call. fmpy's default
    callbacks (used by ``simulate_fmu`` without a ``logger``) already point at the proxy, so they
    forward to whatever was registered last. When that was a ctypes callback since freed (e.g.
    a test's local logger), the next FMU that logs through the default callbacks jumps to freed
    memory. The container FMU logs at instantiation ("Solver configure....") and crashed the
    whole test process that way (SIGSEGV in fmpy's ``logMessage``, seen with gdb). Registering a
    module-level callback here makes the target valid again, for this and every later run.
    """
    from ctypes import byref
    from fmpy.fmi2 import fmi2CallbackFunctions, fmi2CallbackLoggerTYPE
    from fmpy.logging import addLoggerProxy
    if not _FMPY_LOG:
        _FMPY_LOG["thunk"] = fmi2CallbackLoggerTYPE(_drop_log)
        _FMPY_LOG["callbacks"] = fmi2CallbackFunctions()
    cb = _FMPY_LOG["callbacks"]
    cb.logger = _FMPY_LOG["thunk"]
    addLoggerProxy(byref(cb))
