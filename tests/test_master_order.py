"""Master order: the exact refresh sets and the exact one-step delay, bit for bit.

Two references written here, independent of the orchestrator's Plan and loops and of the
interoperability tools:

* a pure-Python recurrence: Road -> Controller with a first-order actuator lag. The lag is
  integrated exactly by the Controller (``u(t+h) = c + (u(t) - c) exp(-w_a h)``, ``c = K y`` held
  over the step), so the recorded force is known in closed form from the road samples: Jacobi
  holds ``y(t_k)`` over ``[t_k, t_k+1]``, Gauss-Seidel (road stepped first) ``y(t_k+1)``: the same
  recurrence with the input advanced by exactly one step;
* a hand-written fmpy loop (``FMU2Slave``, named variables) of Road -> QuarterCar <-> Controller
  (lag): Jacobi steps every FMU then exchanges; Gauss-Seidel steps road, controller, quarter car
  and refreshes the quarter car's inputs from the already-stepped road and controller.

Both master loops (``loop="python"`` and the compiled ``loop="c"``) must reproduce them to the
last bit for both algorithms, and the plan must hold exactly the refresh sets stated here.
"""
from __future__ import annotations

import math

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

from orch_helpers import write
from orchestrator.errors import ScenarioError
from orchestrator.master import run
from orchestrator.plan import model_info, validate

T0, H, N = 0.25, 1e-3, 60          # t_k = T0 + k H, 60 steps
W_A = 80.0                          # actuator bandwidth, rad/s
K_SOF = (15253.05, -559.35, -689.1)  # seed 001 paper K_e (N per unit of y), a stable loop
ROAD = {"profile": 4, "sine_amplitude": 0.01, "sine_frequency": 3.0}
K_CHAIN = (2.0e4, -350.0)           # u_cmd = K11 q_front + K12 dq_front


@pytest.fixture(scope="module")
def fmus(fmu_path):
    return {b: fmu_path(b) for b in ("Road", "QuarterCar", "Controller")}


def _experiment(alg):
    return f"{{start: {T0}, stop: {T0 + N * H!r}, step: {H}, algorithm: {alg}}}"


def chain_yaml(fmus, alg):
    # ctrl2 takes road.q_rear, whose slot lies between q_front's and dq_front's: the refresh of
    # ctrl reads two separate runs of the exchange buffer
    return f"""\
        name: chain
        instances:
          road: {{fmu: {fmus['Road']}}}
          ctrl: {{fmu: {fmus['Controller']}}}
          ctrl2: {{fmu: {fmus['Controller']}}}
        parameters:
          road: {ROAD}
          ctrl: {{"K[1,1]": {K_CHAIN[0]}, "K[1,2]": {K_CHAIN[1]}, actuator_bandwidth: {W_A}}}
        connections:
          - road.q_front -> ctrl.y[1]
          - road.dq_front -> ctrl.y[2]
          - road.q_rear -> ctrl2.y[1]
        experiment: {_experiment(alg)}
        record: [road.q_front, road.dq_front, "ctrl.u[1]", "ctrl.u_cmd[1]"]
        """


def loop_yaml(fmus, alg):
    return f"""\
        name: loop
        instances:
          road: {{fmu: {fmus['Road']}}}
          ctrl: {{fmu: {fmus['Controller']}}}
          car: {{fmu: {fmus['QuarterCar']}}}
        parameters:
          road: {ROAD}
          ctrl: {{"K[1,1]": {K_SOF[0]}, "K[1,2]": {K_SOF[1]}, "K[1,3]": {K_SOF[2]}, actuator_bandwidth: {W_A}}}
        connections:
          - road.q_front -> car.z_r
          - road.dq_front -> car.dz_r
          - car.x[1] -> ctrl.y[1]
          - car.x[2] -> ctrl.y[2]
          - car.x[4] -> ctrl.y[3]
          - ctrl.u[1] -> car.u
        experiment: {_experiment(alg)}
        record: [car.x, car.body_acc, "ctrl.u[1]", "ctrl.u_cmd[1]", road.q_front]
        """


def _plan(tmp_path, text):
    _, plans = validate(write(tmp_path, "s.yaml", text))
    (plan,) = plans
    return plan


# ----------------------------------------------------------------------------- plan structure

def _names_by_vr(plan):
    out = []
    for inst in plan.instances:
        mi = model_info(inst.fmu)
        out.append({v.vr: n for n, v in mi.vars.items()})
    return out


def refresh_sets(plan):
    """``{instance: (outputs got, {(input, "src.output"), ...} or None)}`` of the Gauss-Seidel
    refreshes (None: the plan sets nothing before that instance steps)."""
    names = [i.name for i in plan.instances]
    by_vr = _names_by_vr(plan)
    out = {}
    for r in plan.gs_refresh:
        got = set()
        for g in r.gets:
            got |= {plan.value_names[g.offset + k] for k in range(len(g.vrs))}
            # a get reads the source's own variables into their slots
            assert {f"{names[g.instance]}.{by_vr[g.instance][int(v)]}" for v in g.vrs} == \
                {plan.value_names[g.offset + k] for k in range(len(g.vrs))}
        pairs = None                     # no fmi2SetReal at all when nothing is refreshed
        if r.set is not None:
            assert r.set.instance == r.instance
            pairs = {(by_vr[r.instance][int(v)], plan.value_names[int(s)])
                     for v, s in zip(r.set.vrs, r.set.src)}
        out[names[r.instance]] = (got, pairs)
    return out


def level_sets(plan):
    """Per propagation level: the outputs got and the ``(instance.input, src)`` pairs set."""
    names = [i.name for i in plan.instances]
    by_vr = _names_by_vr(plan)
    out = []
    for lv in plan.levels:
        got = {plan.value_names[g.offset + k] for g in lv.gets for k in range(len(g.vrs))}
        sets = {(f"{names[s.instance]}.{by_vr[s.instance][int(v)]}", plan.value_names[int(i)])
                for s in lv.sets for v, i in zip(s.vrs, s.src)}
        out.append((got, sets))
    return out


def test_loop_refresh_sets_are_exactly_the_already_stepped_sources(tmp_path, fmus):
    plan = _plan(tmp_path, loop_yaml(fmus, "gauss-seidel"))
    names = [i.name for i in plan.instances]
    # car.x has no feedthrough: the cycle car <-> ctrl is cut there, the controller steps first
    assert [names[i] for i in plan.gs_order] == ["road", "ctrl", "car"]
    assert refresh_sets(plan) == {
        "road": (set(), None),
        # ctrl's only source (car) steps after it: ctrl keeps y(t_k), no refresh
        "ctrl": (set(), None),
        # car: refreshed from the road and the controller, both already at t_k+1
        "car": ({"road.q_front", "road.dq_front", "ctrl.u[1]"},
                {("z_r", "road.q_front"), ("dz_r", "road.dq_front"), ("u", "ctrl.u[1]")}),
    }
    assert level_sets(plan) == [
        ({"road.q_front", "road.dq_front", "car.x[1]", "car.x[2]", "car.x[4]"},
         {("car.z_r", "road.q_front"), ("car.dz_r", "road.dq_front"), ("ctrl.y[1]", "car.x[1]"),
          ("ctrl.y[2]", "car.x[2]"), ("ctrl.y[3]", "car.x[4]")}),
        ({"ctrl.u[1]"}, {("car.u", "ctrl.u[1]")}),
    ]


def test_plan_records_instance_by_instance_with_units(tmp_path, fmus):
    plan = _plan(tmp_path, loop_yaml(fmus, "jacobi"))
    assert (plan.scenario, plan.case, plan.label, plan.sweep_value) == ("loop", "default", "default", None)
    assert plan.record_names == ("road.q_front", "ctrl.u[1]", "ctrl.u_cmd[1]", "car.x[1]",
                                 "car.x[2]", "car.x[3]", "car.x[4]", "car.body_acc")
    # QuarterCar.x declares its units per element (models/QuarterCar/model.yaml)
    assert plan.record_units == ("m", "N", "N", "m", "m/s", "m", "m/s", "m/s2")
    # one get per instance into consecutive slots of the record row
    names = [i.name for i in plan.instances]
    assert [(names[g.instance], g.offset, len(g.vrs)) for g in plan.record] == [
        ("road", 0, 1), ("ctrl", 1, 2), ("car", 3, 5)]


def test_gauss_seidel_order_follows_the_data_not_the_declaration(tmp_path, fmus):
    # the controller declared before the road it reads: the road still steps first
    text = chain_yaml(fmus, "gauss-seidel").replace(
        "  road: {fmu: %s}\n          ctrl: {fmu: %s}\n" % (fmus["Road"], fmus["Controller"]),
        "  ctrl: {fmu: %s}\n          road: {fmu: %s}\n" % (fmus["Controller"], fmus["Road"]))
    plan = _plan(tmp_path, text)
    names = [i.name for i in plan.instances]
    assert names[:2] == ["ctrl", "road"] and [names[i] for i in plan.gs_order] == ["road", "ctrl", "ctrl2"]
    res = run(plan, loop="python")
    u = res.values[:, list(res.plan.record_names).index("ctrl.u[1]")]
    assert np.array_equal(u, chain_reference(road_samples(fmus, tmp_path), "gauss-seidel")[:, 2])


def test_algebraic_loop_is_named(tmp_path, fmus):
    # two controllers feeding each other: u depends directly on y, no order exists
    text = f"""\
        name: cycle
        instances:
          a: {{fmu: {fmus['Controller']}}}
          b: {{fmu: {fmus['Controller']}}}
        connections:
          - a.u[1] -> b.y[1]
          - b.u[1] -> a.y[1]
        experiment: {_experiment("jacobi")}
        record: ["a.u[1]"]
        """
    with pytest.raises(ScenarioError) as ei:
        _plan(tmp_path, text)
    assert str(ei.value).endswith(
        "s.yaml: connections[0]: algebraic loop: a cycle of direct-feedthrough dependencies cannot be "
        "ordered: a.u[1] -> b.y[1], b.u[1] -> a.y[1] (each output depends directly on the input "
        "that precedes it in the loop)")
    # a cycle reached from outside it (a depends on b, which is in the loop b <-> c): only the
    # loop is named
    text = f"""\
        name: cycle2
        instances:
          a: {{fmu: {fmus['Controller']}}}
          b: {{fmu: {fmus['Controller']}}}
          c: {{fmu: {fmus['Controller']}}}
          d: {{fmu: {fmus['Controller']}}}
        connections:
          - a.u[1] -> d.y[1]
          - b.u[1] -> a.y[1]
          - c.u[1] -> b.y[1]
          - b.u[2] -> c.y[1]
        experiment: {_experiment("jacobi")}
        record: ["a.u[1]"]
        """
    with pytest.raises(ScenarioError) as ei:
        _plan(tmp_path, text)
    assert str(ei.value).endswith(
        "s.yaml: connections[2]: algebraic loop: a cycle of direct-feedthrough dependencies cannot be "
        "ordered: c.u[1] -> b.y[1], b.u[2] -> c.y[1] (each output depends directly on the input "
        "that precedes it in the loop)")


def test_half_car_refresh_sets(tmp_path, fmu_path):
    from orch_helpers import halfcar_yaml
    fm = {b: fmu_path(b) for b in ("Road", "HalfCar", "Controller")}
    plan = _plan(tmp_path, halfcar_yaml(fm))
    road = {"road.q_front", "road.q_rear", "road.dq_front", "road.dq_rear"}
    assert refresh_sets(plan) == {
        "road": (set(), None),
        "ctrl": (set(), None),
        "body": (road | {"ctrl.u[1]", "ctrl.u[2]"},
                 {("q_front", "road.q_front"), ("q_rear", "road.q_rear"),
                  ("dq_front", "road.dq_front"), ("dq_rear", "road.dq_rear"),
                  ("F_act_front", "ctrl.u[1]"), ("F_act_rear", "ctrl.u[2]")}),
    }


def test_chain_refreshes_the_controller_from_the_road(tmp_path, fmus):
    plan = _plan(tmp_path, chain_yaml(fmus, "gauss-seidel"))
    assert refresh_sets(plan) == {
        "road": (set(), None),
        "ctrl": ({"road.q_front", "road.dq_front"}, {("y[1]", "road.q_front"), ("y[2]", "road.dq_front")}),
        "ctrl2": ({"road.q_rear"}, {("y[1]", "road.q_rear")}),
    }
    # road's outputs take consecutive slots in value-reference order (q_front, q_rear, dq_front):
    # ctrl's refresh needs two gets, one per run of slots
    ctrl = plan.gs_refresh[[i.name for i in plan.instances].index("ctrl")]
    assert [plan.value_names[g.offset] for g in ctrl.gets] == ["road.q_front", "road.dq_front"]
    assert [len(g.vrs) for g in ctrl.gets] == [1, 1]


@pytest.mark.parametrize("alg", ["jacobi", "gauss-seidel"])
def test_compiled_program_is_the_python_loop(tmp_path, fmus, alg):
    """The op table of the compiled loop: the Python loop's calls, in its order, with the time
    each failure is reported at (0: the step's start t_k, 1: its end t_k+1, as the Python loop's
    ``fail`` calls), every set's scratch region inside the scratch buffer."""
    from orchestrator import master as M
    plan = _plan(tmp_path, loop_yaml(fmus, alg))
    pr = M._program(plan)
    ops, vrpool, srcpool, tmp = pr.arrays()
    names = [i.name for i in plan.instances]
    kind = {M._OP_GET: "get", M._OP_SET: "set", M._OP_DOSTEP: "step", M._OP_RGET: "record"}
    seq = [(kind[int(o[0])], names[int(o[1])], int(o[3])) for o in ops]
    steps = ([("step", "road", 0), ("step", "ctrl", 0), ("step", "car", 0)] if alg == "jacobi" else
             [("step", "road", 0), ("step", "ctrl", 0),
              ("get", "road", 1), ("get", "ctrl", 1), ("set", "car", 0), ("step", "car", 0)])
    assert seq == steps + [
        ("get", "road", 1), ("get", "car", 1), ("set", "ctrl", 1), ("set", "car", 1),   # level 0
        ("get", "ctrl", 1), ("set", "car", 1),                                          # level 1
        ("record", "road", 1), ("record", "ctrl", 1), ("record", "car", 1)]
    fn = {"get": "fmi2GetReal", "record": "fmi2GetReal", "set": "fmi2SetReal", "step": "fmi2DoStep"}
    assert pr.fn == [fn[k] for k, _, _ in seq]
    regions = []
    for o in ops:
        n = int(o[2])
        if o[0] == M._OP_SET:
            assert 0 <= o[5] and o[5] + n <= tmp.size
            regions.append(range(int(o[5]), int(o[5]) + n))
        if o[0] in (M._OP_GET, M._OP_SET, M._OP_RGET):
            assert o[4] + n <= vrpool.size
        if o[0] == M._OP_SET:
            assert o[6] + n <= srcpool.size
    assert sum(len(r) for r in regions) == len({i for r in regions for i in r})    # disjoint


# ----------------------------------------------------------------------------- references

class _Slave:
    """One FMU driven by name through fmpy's FMU2Slave (raises on any non-OK status)."""

    def __init__(self, fmu, name, params, tmp):
        md = read_model_description(str(fmu))
        self.vr = {v.name: v.valueReference for v in md.modelVariables}
        self.type = {v.name: v.type for v in md.modelVariables}
        self.s = FMU2Slave(guid=md.guid, unzipDirectory=extract(str(fmu), unzipdir=str(tmp / name)),
                           modelIdentifier=md.coSimulation.modelIdentifier, instanceName=name)
        self.s.instantiate()
        self.s.setupExperiment(startTime=T0, stopTime=T0 + N * H)
        for k, v in params.items():
            if self.type[k] == "Integer":
                self.s.setInteger([self.vr[k]], [int(v)])
            else:
                self.s.setReal([self.vr[k]], [float(v)])
        self.s.enterInitializationMode()

    def get(self, n):
        return self.s.getReal([self.vr[n]])[0]

    def set(self, n, x):
        self.s.setReal([self.vr[n]], [x])

    def step(self, t):
        self.s.doStep(currentCommunicationPoint=t, communicationStepSize=H)

    def close(self):
        self.s.terminate()
        self.s.freeInstance()


def road_samples(fmus, tmp):
    """``q_front(t_k), dq_front(t_k)``, k = 0..N, from a Road instance stepped alone."""
    r = _Slave(fmus["Road"], "road_alone", ROAD, tmp)
    q = [(r.get("q_front"), r.get("dq_front"))]
    r.s.exitInitializationMode()
    for k in range(N):
        r.step(T0 + k * H)
        q.append((r.get("q_front"), r.get("dq_front")))
    r.close()
    return q


def chain_reference(q, alg):
    """Recorded ``[q, dq, u, u_cmd]`` of Road -> Controller(lag) by the closed-form recurrence."""
    d = math.exp(-W_A * H)
    cmd = [(0.0 + K_CHAIN[0] * a) + K_CHAIN[1] * b for a, b in q]    # c = K y (8 terms, 6 zero)
    u = 0.0                                                          # the lag starts at rest
    rows = [(q[0][0], q[0][1], u, cmd[0])]
    for k in range(N):
        c = cmd[k] if alg == "jacobi" else cmd[k + 1]   # y held over the step: y(t_k) or y(t_k+1)
        u = c + (u - c) * d
        rows.append((q[k + 1][0], q[k + 1][1], u, cmd[k + 1]))
    return np.array(rows)


def loop_reference(fmus, alg, tmp):
    """Road -> QuarterCar <-> Controller(lag) by a hand-written loop of named FMI calls."""
    road = _Slave(fmus["Road"], f"road_{alg}", ROAD, tmp)
    ctrl = _Slave(fmus["Controller"], f"ctrl_{alg}",
                  {"K[1,1]": K_SOF[0], "K[1,2]": K_SOF[1], "K[1,3]": K_SOF[2],
                   "actuator_bandwidth": W_A}, tmp)
    car = _Slave(fmus["QuarterCar"], f"car_{alg}", {}, tmp)

    def car_inputs_from_road():
        car.set("z_r", road.get("q_front"))
        car.set("dz_r", road.get("dq_front"))

    def exchange():
        # outputs without feedthrough first (road, car.x), then ctrl.u (depends on y)
        car_inputs_from_road()
        for j, i in ((1, 1), (2, 2), (3, 4)):
            ctrl.set(f"y[{j}]", car.get(f"x[{i}]"))
        car.set("u", ctrl.get("u[1]"))

    def row():
        # the master records instance by instance (declaration order), then in record order
        return [road.get("q_front"), ctrl.get("u[1]"), ctrl.get("u_cmd[1]")] + [
            car.get(f"x[{i}]") for i in range(1, 5)] + [car.get("body_acc")]

    exchange()
    rows = [row()]
    for s in (road, ctrl, car):
        s.s.exitInitializationMode()
    for k in range(N):
        t = T0 + k * H
        if alg == "jacobi":
            for s in (road, car, ctrl):
                s.step(t)
        else:
            road.step(t)
            ctrl.step(t)                       # its input y stays car.x(t_k)
            car_inputs_from_road()             # refreshed from the stepped road ...
            car.set("u", ctrl.get("u[1]"))     # ... and the stepped controller
            car.step(t)
        exchange()
        rows.append(row())
    for s in (road, ctrl, car):
        s.close()
    return np.array(rows)


# ----------------------------------------------------------------------------- bit for bit

@pytest.mark.parametrize("loop", ["python", "c"])
@pytest.mark.parametrize("alg", ["jacobi", "gauss-seidel"])
def test_chain_equals_closed_form_recurrence(tmp_path, fmus, alg, loop):
    res = run(_plan(tmp_path, chain_yaml(fmus, alg)), loop=loop)
    ref = chain_reference(road_samples(fmus, tmp_path), alg)
    assert list(res.plan.record_names) == ["road.q_front", "road.dq_front", "ctrl.u[1]", "ctrl.u_cmd[1]"]
    assert np.array_equal(res.time, T0 + np.arange(N + 1) * H)
    assert np.array_equal(res.values, ref), np.max(np.abs(res.values - ref))


def test_gauss_seidel_is_jacobi_with_the_input_one_step_ahead(fmus, tmp_path):
    q = road_samples(fmus, tmp_path)
    jac, gs = chain_reference(q, "jacobi"), chain_reference(q, "gauss-seidel")
    assert not np.array_equal(jac[:, 2], gs[:, 2])
    # the Jacobi force driven by the road samples one step later is the Gauss-Seidel force
    shifted = chain_reference(q[1:] + [q[-1]], "jacobi")
    assert np.array_equal(shifted[:, 2], gs[:, 2])


@pytest.mark.parametrize("loop", ["python", "c"])
@pytest.mark.parametrize("alg", ["jacobi", "gauss-seidel"])
def test_loop_equals_hand_written_loop(tmp_path, fmus, alg, loop):
    res = run(_plan(tmp_path, loop_yaml(fmus, alg)), loop=loop)
    ref = loop_reference(fmus, alg, tmp_path)
    assert list(res.plan.record_names) == ["road.q_front", "ctrl.u[1]", "ctrl.u_cmd[1]",
                                           "car.x[1]", "car.x[2]", "car.x[3]", "car.x[4]",
                                           "car.body_acc"]
    assert np.array_equal(res.values, ref), np.max(np.abs(res.values - ref), axis=0)


def test_the_two_algorithms_differ_in_the_loop(tmp_path, fmus):
    jac = loop_reference(fmus, "jacobi", tmp_path / "j")
    gs = loop_reference(fmus, "gauss-seidel", tmp_path / "g")
    assert np.array_equal(jac[0], gs[0])          # same initial exchange
    assert not np.array_equal(jac[2:, 3], gs[2:, 3]) and not np.array_equal(jac[1:, 1], gs[1:, 1])
