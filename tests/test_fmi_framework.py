"""FMI 2.0 misuse, state machine, FMU-state and memory tests of the shared framework.

Run against every built FMU where the check is generic (parametrized over ``BUILDABLE``) and
against the Controller where a concrete variable is needed. Expected behaviour comes from the FMI
2.0 standard (sec. 2.1.3 status codes, 4.2.4 state machine), not from the framework's code: every
misuse must return fmi2Error, log a message (category logStatusError, naming the instance and the
function), and leave the host process alive.
"""
from __future__ import annotations

import math
import shutil
import subprocess
import sys
import textwrap

import pytest

import fmi_host as H
from fmi_host import expect_error
from conftest import BUILDABLE, ROOT

from models import declarations

VALGRIND = shutil.which("valgrind")
#: built blocks with at least one Real input (tests that need one)
WITH_INPUTS = [b for b in BUILDABLE
               if any(v.causality == "input" and v.type == "Real" for v in declarations.load(b).variables)]


def real_inputs(h):
    return h.names("input", "Real")


def fixed_parameter(h):
    return next(v.name for v in h.md.modelVariables if v.causality == "parameter"
                and v.variability == "fixed" and v.type == "Real")


# ------------------------------------------------------------------------------ instantiate

@pytest.mark.parametrize("block", BUILDABLE)
def test_bad_guid_returns_null_and_logs(hosts, block):
    h = hosts(block)
    assert h.instantiate(guid="{00000000-0000-0000-0000-000000000000}") is None
    assert any("GUID" in m and "{00000000-0000-0000-0000-000000000000}" in m for m in h.errors()), h.log
    h.log.clear()
    assert h.instantiate(fmu_type=H.MODEL_EXCHANGE) is None
    assert any("Co-Simulation" in m for m in h.errors()), h.log
    h.log.clear()
    assert h.instantiate(name="") is None
    assert h.errors()
    # NULL callbacks and NULL GUID: still NULL, no crash
    assert h.instantiate(guid="", callbacks=False) is None
    assert h.lib.fmi2Instantiate(b"x", 1, None, None, None, 0, 0) is None


@pytest.mark.parametrize("block", BUILDABLE)
def test_null_callbacks_tolerated(hosts, block):
    h = hosts(block)
    c = h.instantiate(callbacks=False)
    assert c
    assert h.fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0) == H.OK
    assert h.fmi2EnterInitializationMode(c) == H.OK
    assert h.fmi2ExitInitializationMode(c) == H.OK
    assert h.fmi2DoStep(c, 0.0, 1e-3, 1) == H.OK
    assert h.fmi2DoStep(c, 0.0, 1e-3, 1) == H.ERROR   # misuse with no logger: no crash
    h.fmi2FreeInstance(c)
    assert h.log == []


@pytest.mark.parametrize("block", BUILDABLE)
def test_version_and_platform(hosts, block):
    h = hosts(block)
    assert h.fmi2GetVersion() == b"2.0"
    assert h.fmi2GetTypesPlatform() == b"default"


def test_null_instance_calls_do_not_crash(fmu_path):
    """Every function given a NULL component returns fmi2Error (run in a subprocess)."""
    code = textwrap.dedent(f"""
        import sys; sys.path.insert(0, {str(ROOT / 'tests')!r})
        import ctypes, fmi_host as H
        h = H.RawFMU({str(fmu_path('Controller'))!r})
        vr = (ctypes.c_uint * 1)(1); val = (ctypes.c_double * 1)(0.0)
        assert h.fmi2DoStep(None, 0.0, 1.0, 0) == H.ERROR
        assert h.fmi2SetReal(None, vr, 1, val) == H.ERROR
        assert h.fmi2GetReal(None, vr, 1, val) == H.ERROR
        assert h.fmi2Reset(None) == H.ERROR
        assert h.fmi2Terminate(None) == H.ERROR
        assert h.fmi2CancelStep(None) == H.ERROR
        assert h.fmi2SetupExperiment(None, 0, 0.0, 0.0, 0, 0.0) == H.ERROR
        assert h.fmi2EnterInitializationMode(None) == H.ERROR
        assert h.fmi2SetFMUstate(None, None) == H.ERROR
        h.fmi2FreeInstance(None)
        c = h.ready()
        # NULL arrays with nvr > 0, NULL state pointers
        assert h.fmi2GetReal(c, None, 1, None) == H.ERROR
        h.fmi2Reset(c); h.fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0)
        assert h.fmi2GetFMUstate(c, None) == H.ERROR
        h.fmi2Reset(c)
        assert h.fmi2SetFMUstate(c, None) == H.ERROR
        h.fmi2Reset(c)
        assert h.fmi2FreeFMUstate(c, None) == H.ERROR
        h.fmi2FreeInstance(c)
        print("survived")
    """)
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0 and "survived" in r.stdout, r.stdout + r.stderr


# ------------------------------------------------------------------------------ state machine

@pytest.mark.parametrize("block", BUILDABLE)
def test_do_step_before_initialization(hosts, block):
    h = hosts(block)
    c = h.instantiate()
    expect_error(h, h.fmi2DoStep(c, 0.0, 1e-3, 0), "fmi2DoStep", "not allowed in state Instantiated")
    # after fmi2Error: the instance is in the error state, only getters/Reset/Free are allowed
    expect_error(h, h.fmi2EnterInitializationMode(c), "fmi2EnterInitializationMode", "state Error")
    st, _ = h.get_all(c)
    assert st == H.OK
    assert h.fmi2Reset(c) == H.OK
    assert h.fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0) == H.OK
    assert h.fmi2EnterInitializationMode(c) == H.OK
    assert h.fmi2ExitInitializationMode(c) == H.OK
    assert h.fmi2DoStep(c, 0.0, 1e-3, 0) == H.OK
    h.fmi2FreeInstance(c)


@pytest.mark.parametrize("block", BUILDABLE)
def test_illegal_sequences(hosts, block):
    h = hosts(block)
    cases = [
        ("fmi2ExitInitializationMode", lambda c: h.fmi2ExitInitializationMode(c), "state Instantiated", 0),
        ("fmi2Terminate", lambda c: h.fmi2Terminate(c), "state Instantiated", 0),
        ("fmi2GetReal", lambda c: h.get_real(c, [h.md.modelVariables[0].name])[0], "state Instantiated", 0),
        ("fmi2EnterInitializationMode", lambda c: h.fmi2EnterInitializationMode(c), "state StepComplete", 2),
        ("fmi2SetupExperiment", lambda c: h.fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0), "state StepComplete", 2),
        ("fmi2ExitInitializationMode", lambda c: h.fmi2ExitInitializationMode(c), "state StepComplete", 2),
        ("fmi2DoStep", lambda c: h.fmi2DoStep(c, 0.0, 1e-3, 0), "state Terminated", 3),
        ("fmi2CancelStep", lambda c: h.fmi2CancelStep(c), "never returns fmi2Pending", 2),
    ]
    for fn, call, where, stage in cases:
        c = h.instantiate()
        if stage >= 1:
            assert h.fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0) == H.OK
            assert h.fmi2EnterInitializationMode(c) == H.OK
        if stage >= 2:
            assert h.fmi2ExitInitializationMode(c) == H.OK
        if stage >= 3:
            assert h.fmi2Terminate(c) == H.OK
        expect_error(h, call(c), fn, where)
        h.fmi2FreeInstance(c)


@pytest.mark.parametrize("block", BUILDABLE)
def test_wrong_communication_point(hosts, block):
    h = hosts(block)
    c = h.ready()
    assert h.fmi2DoStep(c, 0.0, 0.01, 0) == H.OK
    # a point within 1e-9 relative of the current time is the same point
    assert h.fmi2DoStep(c, 0.01 + 1e-13, 0.01, 0) == H.OK
    assert h.real_status(c) == (H.OK, pytest.approx(0.02, abs=1e-12))
    expect_error(h, h.fmi2DoStep(c, 0.5, 0.01, 0), "fmi2DoStep", "currentCommunicationPoint = 0.5", "0.02")
    h.fmi2FreeInstance(c)
    c = h.ready()
    expect_error(h, h.fmi2DoStep(c, -0.01, 0.01, 0), "differs from the instance's time 0")
    h.fmi2FreeInstance(c)


@pytest.mark.parametrize("block", BUILDABLE)
@pytest.mark.parametrize("step", [0.0, -1e-3, math.nan, math.inf, -math.inf])
def test_bad_step_size(hosts, block, step):
    h = hosts(block)
    c = h.ready()
    expect_error(h, h.fmi2DoStep(c, 0.0, step, 0), "fmi2DoStep", "communicationStepSize")
    h.fmi2FreeInstance(c)


#: blocks whose outputs are functions of time alone (no state), with parameters that make them
#: change with the last bit of the time: their outputs must be those at exactly t0 + k*h + h
TIME_DRIVEN = {
    "Road": {"profile": ("int", 4), "sine_amplitude": ("real", 0.05), "sine_frequency": ("real", 1000.0)},
    "HubMotor": {"speed": ("real", 900.0), "e_r": ("real", 0.2)},
}


def _configured(h, block, name, start=0.0, stop=None):
    """An instance in StepComplete at ``start``, with the block's TIME_DRIVEN parameters."""
    c = h.instantiate(name)
    for par, (kind, value) in TIME_DRIVEN.get(block, {}).items():
        st = h.set_real(c, [par], [value]) if kind == "real" else h.set_int(c, [par], [value])
        assert st == H.OK, h.log
    assert h.fmi2SetupExperiment(c, 0, 0.0, start, stop is not None, stop or 0.0) == H.OK
    assert h.fmi2EnterInitializationMode(c) == H.OK
    assert h.fmi2ExitInitializationMode(c) == H.OK
    return c


def _outputs(h, c):
    st, vals = h.get_real(c, h.names("output", "Real"))
    assert st == H.OK
    return vals


@pytest.mark.parametrize("block", BUILDABLE)
@pytest.mark.parametrize("t0, step, n", [(0.0, 0.1, 10), (1.5, 0.1, 10)])
def test_time_is_communication_point_plus_step(hosts, block, t0, step, n):
    """After fmi2DoStep(tc, h) the FMU's time is exactly tc + h (FMI 2.0 sec. 4.2.2), never its
    own running sum. The host passes tc_k = t0 + k*h, for which the running sum of h differs
    from tc_k + h at several k (ten steps of 0.1: 0.9999999999999999 against 1.0), so an FMU that
    accumulated its time (time += h) fails here, on its reported time and, for blocks driven by
    time alone, on its outputs."""
    h = hosts(block)
    stop = t0 + n * step
    c = _configured(h, block, "inst", t0, stop)
    acc, differs = t0, 0
    for k in range(n):
        tc = t0 + k * step
        assert h.fmi2DoStep(c, tc, step, 0) == H.OK, h.log
        acc += step
        differs += acc != tc + step
        st, now = h.real_status(c)
        assert st == H.OK and now == tc + step, (k, now, tc + step, acc)   # bit for bit
    assert differs >= 4, "the sequence must separate t_k + h from the running sum"
    if block in TIME_DRIVEN:
        # outputs equal those of an instance stepped once to the same time, and differ from
        # those at the running sum: the comparison sees the last bit of the time
        one = _configured(h, block, "one", t0)
        assert h.fmi2DoStep(one, t0, (tc + step) - t0, 0) == H.OK and h.real_status(one)[1] == tc + step
        at_acc = _configured(h, block, "acc", t0)
        assert h.fmi2DoStep(at_acc, t0, acc - t0, 0) == H.OK and h.real_status(at_acc)[1] == acc
        assert _outputs(h, c) == _outputs(h, one)
        assert _outputs(h, at_acc) != _outputs(h, one)
        h.fmi2FreeInstance(one)
        h.fmi2FreeInstance(at_acc)
    # stopTime = t0 + n*h is reached: one more step would pass it
    expect_error(h, h.fmi2DoStep(c, t0 + n * step, step, 0), "would pass stopTime")
    h.fmi2FreeInstance(c)


@pytest.mark.parametrize("block", BUILDABLE)
def test_do_step_rejects_a_wrong_communication_point_after_many_steps(hosts, block):
    """At t = 1 (after ten steps of 0.1): the previous point (a repeated step without
    fmi2SetFMUstate) and a point 3e-9 away are refused naming both times; the running sum
    0.9999999999999999 is the same point within the 1e-9 * max(1, |t|) tolerance."""
    h = hosts(block)
    for tc, ok in [(0.9, False), (1.0 + 3e-9, False), (1.0 - 3e-9, False), (0.9999999999999999, True),
                   (1.0 + 5e-10, True)]:
        c = h.ready()
        for k in range(10):
            assert h.fmi2DoStep(c, k * 0.1, 0.1, 0) == H.OK
        st = h.fmi2DoStep(c, tc, 0.1, 0)
        if ok:
            assert st == H.OK and h.real_status(c)[1] == tc + 0.1
        else:
            expect_error(h, st, "fmi2DoStep", f"currentCommunicationPoint = {tc:.17g}", "time 1")
        h.fmi2FreeInstance(c)


@pytest.mark.parametrize("block", BUILDABLE)
def test_step_to_a_non_finite_time_is_refused(hosts, block):
    """DBL_MAX twice would end at t = inf (then sin(inf), wrap(inf) = NaN outputs): the second
    step is refused (found by the fuzz harness, tests/fuzz/corpus/*/nonfinite-step-end*)."""
    import sys as _sys
    h = hosts(block)
    c = h.ready()
    big = _sys.float_info.max
    st = h.fmi2DoStep(c, 0.0, big, 0)
    if block in ("HalfCar", "QuarterCar"):      # exp(A h) overflows: the step itself fails
        expect_error(h, st, "fmi2DoStep")
    else:                                       # no dynamics over time: it reaches DBL_MAX
        assert st == H.OK and h.real_status(c) == (H.OK, big)
        expect_error(h, h.fmi2DoStep(c, big, big, 0), "fmi2DoStep", "ends at a time that is not finite")
    h.fmi2FreeInstance(c)


def test_output_overflow_is_an_error_not_inf(hosts):
    """K = 2 times y = DBL_MAX overflows: fmi2GetReal answers fmi2Error naming the output,
    never inf (found by the fuzz harness, tests/fuzz/corpus/Controller/overflow-gain-times-input)."""
    import sys as _sys
    h = hosts("Controller")
    c = h.instantiate()
    assert h.set_real(c, ["K[1,1]"], [2.0]) == H.OK
    assert h.fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0) == H.OK
    assert h.fmi2EnterInitializationMode(c) == H.OK
    assert h.fmi2ExitInitializationMode(c) == H.OK
    assert h.set_real(c, ["y[1]"], [_sys.float_info.max]) == H.OK
    expect_error(h, h.get_real(c, ["u[1]"])[0], "fmi2GetReal", "u[1] = inf: not finite",
                 "inputs or parameters too large")
    h.fmi2FreeInstance(c)


@pytest.mark.parametrize("block", BUILDABLE)
def test_setup_experiment_rejects_bad_times(hosts, block):
    h = hosts(block)
    c = h.instantiate()
    expect_error(h, h.fmi2SetupExperiment(c, 0, 0.0, 1.0, 1, 0.5), "stopTime = 0.5 is before startTime = 1")
    h.fmi2FreeInstance(c)
    c = h.instantiate()
    expect_error(h, h.fmi2SetupExperiment(c, 0, 0.0, math.nan, 0, 0.0), "startTime")
    h.fmi2FreeInstance(c)


# ------------------------------------------------------------------------------ get / set

@pytest.mark.parametrize("block", BUILDABLE)
def test_unknown_value_reference(hosts, block):
    h = hosts(block)
    bad = 987654
    assert bad not in h.vr.values()
    for fn, call in [("fmi2GetReal", lambda c: h.get_real(c, [bad])[0]),
                     ("fmi2SetReal", lambda c: h.set_real(c, [bad], [1.0])),
                     ("fmi2GetInteger", lambda c: h.get_int(c, [bad])[0]),
                     ("fmi2SetInteger", lambda c: h.set_int(c, [bad], [1])),
                     ("fmi2GetBoolean", lambda c: h.get_int(c, [bad], boolean=True)[0]),
                     ("fmi2SetBoolean", lambda c: h.set_int(c, [bad], [1], boolean=True))]:
        c = h.ready()
        expect_error(h, call(c), fn, f"unknown value reference {bad}")
        h.fmi2FreeInstance(c)


@pytest.mark.parametrize("block", BUILDABLE)
def test_wrong_type_for_value_reference(hosts, block):
    h = hosts(block)
    name = h.names(type_="Real")[0]
    vr = h.vr[name]
    for fn, call in [("fmi2GetInteger", lambda c: h.get_int(c, [vr])[0]),
                     ("fmi2GetBoolean", lambda c: h.get_int(c, [vr], boolean=True)[0]),
                     ("fmi2SetInteger", lambda c: h.set_int(c, [vr], [0])),
                     ("fmi2SetBoolean", lambda c: h.set_int(c, [vr], [0], boolean=True))]:
        c = h.instantiate()
        assert h.fmi2EnterInitializationMode(c) == H.OK
        expect_error(h, call(c), fn, f"({name}) is a Real variable")
        h.fmi2FreeInstance(c)


@pytest.mark.parametrize("block", BUILDABLE)
def test_strings_do_not_exist(hosts, block):
    h = hosts(block)
    import ctypes
    name = h.md.modelVariables[0].name
    vrs = (ctypes.c_uint * 1)(h.vr[name])
    vals = (ctypes.c_char_p * 1)(b"x")
    c = h.ready()
    expect_error(h, h.fmi2GetString(c, vrs, 1, vals), "fmi2GetString", name, "not a String")
    h.fmi2FreeInstance(c)
    c = h.instantiate()
    expect_error(h, h.fmi2SetString(c, vrs, 1, vals), "fmi2SetString", "no String variables")
    h.fmi2FreeInstance(c)
    c = h.ready()
    assert h.fmi2GetString(c, vrs, 0, vals) == H.OK  # nvr = 0 is fine
    h.fmi2FreeInstance(c)


@pytest.mark.parametrize("block", BUILDABLE)
def test_fixed_parameter_after_initialization(hosts, block):
    h = hosts(block)
    p = fixed_parameter(h)
    start = float(h.var[p].start)
    c = h.instantiate()
    assert h.set_real(c, [p], [start]) == H.OK                 # Instantiated: allowed
    assert h.fmi2EnterInitializationMode(c) == H.OK
    assert h.set_real(c, [p], [start]) == H.OK                 # InitializationMode: allowed
    assert h.fmi2ExitInitializationMode(c) == H.OK
    expect_error(h, h.set_real(c, [p], [start]), "fmi2SetReal", f"cannot set {p} in state StepComplete")
    h.fmi2FreeInstance(c)


@pytest.mark.parametrize("block", BUILDABLE)
def test_outputs_are_never_settable(hosts, block):
    h = hosts(block)
    out = h.names("output", "Real")[0]
    for stage in ("instantiated", "stepping"):
        c = h.instantiate() if stage == "instantiated" else h.ready()
        expect_error(h, h.set_real(c, [out], [0.0]), "fmi2SetReal", out, "output")
        h.fmi2FreeInstance(c)


@pytest.mark.parametrize("block", WITH_INPUTS)
@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_non_finite_inputs_rejected(hosts, block, bad):
    h = hosts(block)
    inp = real_inputs(h)[0]
    c = h.ready()
    expect_error(h, h.set_real(c, [inp], [bad]), "fmi2SetReal", inp, "not finite", repr(bad).replace("nan", "nan"))
    st, vals = h.get_real(c, [inp])
    assert st == H.OK and math.isfinite(vals[0])  # the bad value was not stored
    h.fmi2FreeInstance(c)


@pytest.mark.parametrize("block", BUILDABLE)
def test_parameters_out_of_range(hosts, block):
    """Every bounded parameter: just outside each declared bound (on it, if exclusive) -> error."""
    h = hosts(block)
    from models import declarations
    decl = declarations.load(block)
    cases = []
    for v in decl.variables:
        if v.causality != "parameter" or v.type == "Boolean":
            continue
        eps = 1 if v.type == "Integer" else max(1e-6, abs(v.min or 0.0) * 1e-6, abs(v.max or 0.0) * 1e-6)
        if v.min is not None:
            cases.append((v, v.min if v.min_exclusive else v.min - eps, ">" if v.min_exclusive else ">="))
        if v.max is not None:
            cases.append((v, v.max if v.max_exclusive else v.max + eps, "<" if v.max_exclusive else "<="))
    assert cases or block == "Controller"
    for v, value, op in cases:
        c = h.instantiate()
        st = h.set_real(c, [v.name], [value]) if v.type == "Real" else h.set_int(c, [v.name], [int(value)])
        expect_error(h, st, f"fmi2Set{v.type}", v.name, "rejected", f"must be {op}")
        h.fmi2FreeInstance(c)


def test_controller_u_max_must_be_positive(hosts):
    h = hosts("Controller")
    for bad in (0.0, -5.0):
        c = h.instantiate()
        expect_error(h, h.set_real(c, ["u_max"], [bad]), "fmi2SetReal", "u_max", f"{bad:g}", "must be > 0")
        h.fmi2FreeInstance(c)
    c = h.instantiate()
    assert h.set_real(c, ["u_max"], [1e-9]) == H.OK
    expect_error(h, h.set_real(c, ["saturation"], [1.0]), "fmi2SetReal", "(saturation) is a Boolean")
    h.fmi2FreeInstance(c)
    c = h.instantiate()
    expect_error(h, h.set_int(c, ["saturation"], [7], boolean=True), "saturation = 7", "fmi2True")
    h.fmi2FreeInstance(c)


@pytest.mark.parametrize("block", BUILDABLE)
def test_not_provided_functions(hosts, block):
    h = hosts(block)
    import ctypes
    one = (ctypes.c_uint * 1)(h.vr[h.names("output")[0]])
    inp = (ctypes.c_uint * 1)(h.vr[(h.names("input") or h.names("parameter"))[0]])
    d = (ctypes.c_double * 1)(1.0)
    o = (ctypes.c_int * 1)(1)
    for fn, call, frag in [
        ("fmi2GetDirectionalDerivative", lambda c: h.fmi2GetDirectionalDerivative(c, one, 1, inp, 1, d, d),
         "not provided"),
        ("fmi2SetRealInputDerivatives", lambda c: h.fmi2SetRealInputDerivatives(c, inp, 1, o, d), "not supported"),
        ("fmi2GetRealOutputDerivatives", lambda c: h.fmi2GetRealOutputDerivatives(c, one, 1, o, d), "not supported"),
        ("fmi2GetIntegerStatus", lambda c: h.fmi2GetIntegerStatus(c, 0, o), "no Integer status"),
        ("fmi2GetStringStatus", lambda c: h.fmi2GetStringStatus(c, H.PENDING_STATUS, (ctypes.c_char_p * 1)()),
         "never returns fmi2Pending"),
    ]:
        c = h.ready()
        expect_error(h, call(c), fn, frag)
        h.fmi2FreeInstance(c)


@pytest.mark.parametrize("block", BUILDABLE)
def test_status_queries(hosts, block):
    import ctypes
    h = hosts(block)
    c = h.ready(start=1.5)
    assert h.fmi2DoStep(c, 1.5, 0.25, 0) == H.OK
    assert h.real_status(c) == (H.OK, 1.75)
    v = ctypes.c_int(-1)
    assert h.fmi2GetStatus(c, H.DO_STEP_STATUS, ctypes.byref(v)) == H.OK and v.value == H.OK
    assert h.fmi2GetBooleanStatus(c, H.TERMINATED, ctypes.byref(v)) == H.OK and v.value == 0
    h.fmi2FreeInstance(c)


# ------------------------------------------------------------------------------ logging

@pytest.mark.parametrize("block", BUILDABLE)
def test_logging_categories(hosts, block):
    import ctypes
    h = hosts(block)
    c = h.ready(name="logged")
    assert h.log == []                                   # loggingOn = false: only errors are logged
    cats = (ctypes.c_char_p * 2)(b"logCalls", b"noSuchCategory")
    assert h.fmi2SetDebugLogging(c, 1, 2, cats) == H.WARNING  # worst status of the two wins
    assert h.fmi2DoStep(c, 0.0, 1e-3, 0) == H.OK
    calls = [(n, cat, m) for (n, s, cat, m) in h.log if cat == "logCalls"]
    assert ("logged", "logCalls", "[logged] fmi2DoStep") in calls
    h.log.clear()
    assert h.fmi2SetDebugLogging(c, 0, 0, None) == H.OK  # all off (this call itself was still logged)
    h.log.clear()
    assert h.fmi2DoStep(c, 1e-3, 1e-3, 0) == H.OK
    assert h.log == []
    all_ = (ctypes.c_char_p * 1)(b"logAll")
    assert h.fmi2SetDebugLogging(c, 1, 1, all_) == H.OK
    assert h.fmi2Reset(c) == H.OK
    assert any(cat == "logEvents" and "fmi2Reset" in m for (_, _, cat, m) in h.log), h.log
    h.fmi2FreeInstance(c)


# ------------------------------------------------------------------------------ FMU state

def _drive(h, c, t0, n, level, h_step=0.0055):
    """Set every Real input to ``level`` and step ``n`` times; returns the time reached."""
    ins = real_inputs(h)
    if ins:
        assert h.set_real(c, ins, [level * (1 + 0.1 * k) for k in range(len(ins))]) == H.OK
    t = t0
    for _ in range(n):
        assert h.fmi2DoStep(c, t, h_step, 0) == H.OK, h.log
        t += h_step
    return t


@pytest.mark.parametrize("block", BUILDABLE)
def test_get_set_fmu_state_round_trip(hosts, block):
    h = hosts(block)
    c = h.ready()
    t = _drive(h, c, 0.0, 20, 0.01)
    st, saved_vals = h.get_all(c)
    assert st == H.OK
    st, s = h.get_state(c)
    assert st == H.OK and s
    t2 = _drive(h, c, t, 30, -0.02)
    st, later = h.get_all(c)
    assert later != saved_vals                         # the run moved on
    assert h.fmi2SetFMUstate(c, s) == H.OK
    st, restored = h.get_all(c)
    assert st == H.OK and restored == saved_vals       # bit-identical
    assert h.real_status(c)[1] == t
    # stepping from the restored point reproduces the same trajectory
    assert _drive(h, c, t, 30, -0.02) == t2
    assert h.get_all(c)[1] == later
    # overwrite an existing state in place, then free it
    st, s2 = h.get_state(c, s)
    assert st == H.OK and s2 == s
    assert h.free_state(c, s) == (H.OK, None)
    assert h.free_state(c, None) == (H.OK, None)
    h.fmi2FreeInstance(c)


@pytest.mark.parametrize("block", BUILDABLE)
def test_serialize_deserialize(hosts, block):
    h = hosts(block)
    a = h.ready("a")
    t = _drive(h, a, 0.0, 15, 0.03)
    _, ref = h.get_all(a)
    _, s = h.get_state(a)
    st, blob = h.serialize(a, s)
    assert st == H.OK and len(blob) > 0
    h.free_state(a, s)
    h.fmi2FreeInstance(a)
    b = h.ready("b")                                     # another instance restores it
    st, s2 = h.deserialize(b, blob)
    assert st == H.OK and s2
    assert h.fmi2SetFMUstate(b, s2) == H.OK
    assert h.get_all(b)[1] == ref
    assert h.real_status(b)[1] == t
    h.free_state(b, s2)
    # truncated and corrupted byte vectors are rejected
    expect_error(h, h.deserialize(b, blob[:-1])[0], "fmi2DeSerializeFMUstate", "size", name="b")
    h.fmi2FreeInstance(b)
    b = h.ready("b")
    bad = bytes([blob[0] ^ 0xFF]) + blob[1:]
    expect_error(h, h.deserialize(b, bad)[0], "fmi2DeSerializeFMUstate", "not a serialized state", name="b")
    h.fmi2FreeInstance(b)


@pytest.mark.parametrize("block", BUILDABLE)
def test_hostile_serialized_states_rejected(hosts, block):
    """fmi2DeSerializeFMUstate refuses, with a message naming the reason, every byte vector that
    is not a state this FMU wrote: corrupted anywhere (checksum), another format version, another
    FMU's token, and forged vectors with a *valid* checksum whose content no instance can be in
    (an instance state that does not exist, a non-finite time, a flag byte other than 0/1, a
    declared variable outside its bounds). A valid state is restored bit for bit."""
    import struct
    h = hosts(block)
    par = next(v.name for v in h.md.modelVariables if v.causality == "parameter" and v.type == "Real"
               and v.variability == "fixed" and float(v.start) != 0.0)
    vmin = h.var[par].min
    a = h.instantiate("a")
    # distinctive values, to find their bytes in the data whatever the struct layout
    start, stop, pval = 0.123456789012345, 987.654321098765, float(h.var[par].start) * (1 + 2 ** -40)
    assert h.set_real(a, [par], [pval]) == H.OK
    assert h.fmi2SetupExperiment(a, 0, 0.0, start, 1, stop) == H.OK
    _, s = h.get_state(a)
    st, blob = h.serialize(a, s)
    assert st == H.OK
    h.free_state(a, s)
    h.fmi2FreeInstance(a)
    data = blob[H.STATE_HEADER.size:-8]
    off = {name: data.index(struct.pack("<d", x)) for name, x in
           (("startTime", start), ("stopTime", stop), ("par", pval))}
    assert H.forge_state(blob) == blob                    # the checksum is FNV-1a as documented
    b = h.instantiate("b")
    cases = [
        (blob[:100] + bytes([blob[100] ^ 1]) + blob[101:], "checksum mismatch"),
        (blob[:-1] + bytes([blob[-1] ^ 0x80]), "checksum mismatch"),
        (blob[:-1], "truncated"),
        (blob + b"\0", "too long"),
        (b"\0" * len(blob), "magic number"),
        (H.forge_state(blob, header={"version": 1}), "format version 1, this FMU reads version 2"),
        (H.forge_state(blob, header={"token": b"{00000000-0000-4000-8000-000000000000}"}),
         "a state of another FMU or build"),
        (H.forge_state(blob, data_patch=(0, struct.pack("<I", H.INSTANCE_STATE["Fatal"]))),
         "instance state 64 is not one of the FMI states"),
        (H.forge_state(blob, data_patch=(0, struct.pack("<I", 3))), "instance state 3"),
        (H.forge_state(blob, data_patch=(off["startTime"], struct.pack("<d", math.nan))), "not all finite"),
        (H.forge_state(blob, data_patch=(off["stopTime"], struct.pack("<d", -1.0))),
         "stopTime = -1 is before startTime"),
        (H.forge_state(blob, data_patch=(off["stopTime"] + 8, b"\x02")), "neither 0 nor 1"),
        (H.forge_state(blob, data_patch=(off["par"], struct.pack("<d", math.inf))), f"{par} = inf: not finite"),
    ]
    if vmin is not None:
        below = float(vmin) - 1.0
        cases.append((H.forge_state(blob, data_patch=(off["par"], struct.pack("<d", below))),
                      f"{par} = {below:.17g}: must be >"))
    for bad, why in cases:
        expect_error(h, h.deserialize(b, bad)[0], "fmi2DeSerializeFMUstate", why, name="b")
        assert h.fmi2Reset(b) == H.OK
    st, s2 = h.deserialize(b, blob)
    assert st == H.OK
    assert h.fmi2SetFMUstate(b, s2) == H.OK
    st, blob2 = h.serialize(b, s2)
    assert st == H.OK and blob2 == blob
    h.free_state(b, s2)
    h.fmi2FreeInstance(b)


def test_state_of_another_fmu_rejected(hosts):
    others = [b for b in BUILDABLE if b != "Controller"]
    if not others:
        pytest.fail("needs a second built FMU")
    hc, ho = hosts("Controller"), hosts(others[0])
    c = hc.ready()
    _, s = hc.get_state(c)
    _, blob = hc.serialize(c, s)
    o = ho.ready()
    expect_error(ho, ho.deserialize(o, blob)[0], "fmi2DeSerializeFMUstate")
    hc.free_state(c, s)
    hc.fmi2FreeInstance(c)
    ho.fmi2FreeInstance(o)


@pytest.mark.parametrize("block", BUILDABLE)
def test_reset_restores_declared_defaults(hosts, block):
    h = hosts(block)
    fresh = h.ready("fresh")
    _, fresh_vals = h.get_all(fresh)
    c = h.instantiate()
    p = fixed_parameter(h)
    assert h.set_real(c, [p], [float(h.var[p].start) * 1.5 + 1.0]) == H.OK
    assert h.fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0) == H.OK
    assert h.fmi2EnterInitializationMode(c) == H.OK
    assert h.fmi2ExitInitializationMode(c) == H.OK
    _drive(h, c, 0.0, 10, 0.05)
    assert h.get_all(c)[1] != fresh_vals
    assert h.fmi2Reset(c) == H.OK
    expect_error(h, h.get_real(c, [p])[0], "fmi2GetReal", "state Instantiated")  # reset -> Instantiated
    assert h.fmi2Reset(c) == H.OK
    assert h.fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0) == H.OK
    assert h.fmi2EnterInitializationMode(c) == H.OK
    assert h.fmi2ExitInitializationMode(c) == H.OK
    _, vals = h.get_all(c)
    assert vals == fresh_vals
    for v in h.md.modelVariables:                       # parameters and inputs = declared starts
        if v.causality in ("parameter", "input"):
            start = {"true": 1, "false": 0}.get(str(v.start).lower(), v.start)
            assert vals[v.name] == float(start), v.name
    h.fmi2FreeInstance(c)
    h.fmi2FreeInstance(fresh)


@pytest.mark.parametrize("block", BUILDABLE)
def test_two_instances_are_independent(hosts, block):
    h = hosts(block)
    a, b = h.ready("a"), h.ready("b")
    _, b0 = h.get_all(b)
    _drive(h, a, 0.0, 25, 0.04)
    expect_error(h, h.fmi2DoStep(a, 99.0, 1e-3, 0), name="a")  # a -> error state
    _, b1 = h.get_all(b)
    assert b1 == b0                                      # b did not see a's inputs, steps or error
    assert h.real_status(b) == (H.OK, 0.0)
    assert h.fmi2DoStep(b, 0.0, 1e-3, 0) == H.OK         # b is still usable
    h.fmi2FreeInstance(a)
    assert h.fmi2DoStep(b, 1e-3, 1e-3, 0) == H.OK        # and survives a's release
    h.fmi2FreeInstance(b)


def test_controller_outputs_are_lazy_but_consistent(hosts):
    """Outputs follow inputs set after the last step without a new fmi2DoStep (direct feedthrough)."""
    h = hosts("Controller")
    c = h.instantiate()
    assert h.set_real(c, ["K[1,1]", "K[2,3]"], [2.0, -3.0]) == H.OK
    assert h.fmi2EnterInitializationMode(c) == H.OK
    assert h.set_real(c, ["y[1]", "y[3]"], [5.0, 7.0]) == H.OK
    assert h.get_real(c, ["u[1]", "u[2]"]) == (H.OK, [10.0, -21.0])
    assert h.fmi2ExitInitializationMode(c) == H.OK
    assert h.set_real(c, ["y[1]"], [-1.0]) == H.OK
    assert h.get_real(c, ["u[1]"]) == (H.OK, [-2.0])
    h.fmi2FreeInstance(c)


# ------------------------------------------------------------------------------ memory

HOST_C = r"""
#include <dlfcn.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "fmi2Functions.h"

static size_t n_chars; /* read every message so that valgrind checks its bytes are defined */
static void logger(fmi2ComponentEnvironment e, fmi2String n, fmi2Status s, fmi2String c, fmi2String m, ...)
{ (void)e; (void)s; n_chars += strlen(n) + strlen(c) + strlen(m); }

#define LOAD(f) f##TYPE *f = (f##TYPE *)dlsym(lib, #f); if (!f) { fprintf(stderr, "no %s\n", #f); return 2; }

int main(int argc, char **argv)
{
    void *lib;
    int i;
    if (argc < 4) return 2;
    lib = dlopen(argv[1], RTLD_NOW);
    if (!lib) { fprintf(stderr, "%s\n", dlerror()); return 2; }
    {
    LOAD(fmi2Instantiate) LOAD(fmi2FreeInstance) LOAD(fmi2SetupExperiment)
    LOAD(fmi2EnterInitializationMode) LOAD(fmi2ExitInitializationMode) LOAD(fmi2DoStep)
    LOAD(fmi2SetReal) LOAD(fmi2GetReal) LOAD(fmi2GetFMUstate) LOAD(fmi2SetFMUstate)
    LOAD(fmi2FreeFMUstate) LOAD(fmi2SerializedFMUstateSize) LOAD(fmi2SerializeFMUstate)
    LOAD(fmi2DeSerializeFMUstate) LOAD(fmi2Reset) LOAD(fmi2Terminate)
    fmi2CallbackFunctions cb = {logger, calloc, free, NULL, NULL};
    const char buf0[3] = {1, 2, 3};
    fmi2ValueReference vr = (fmi2ValueReference)atoi(argv[3]); /* "-": no input to set */
    for (i = 0; i < 1000; i++) {
        const fmi2CallbackFunctions *f = (i % 2) ? &cb : NULL;
        fmi2Component c = fmi2Instantiate("leak", fmi2CoSimulation, argv[2], "", f, fmi2False, fmi2False);
        fmi2FMUstate s = NULL, s2 = NULL;
        fmi2Real x = 0.01, y;
        size_t n = 0;
        char *buf;
        if (!c) { fprintf(stderr, "instantiate failed\n"); return 3; }
        if (fmi2Instantiate("bad", fmi2CoSimulation, "{wrong}", "", &cb, fmi2False, fmi2False)) return 4;
        fmi2SetupExperiment(c, fmi2False, 0.0, 0.0, fmi2False, 0.0);
        fmi2EnterInitializationMode(c);
        fmi2ExitInitializationMode(c);
        if (argv[3][0] != '-') fmi2SetReal(c, &vr, 1, &x);
        if (fmi2DoStep(c, 0.0, 1e-3, fmi2True) != fmi2OK) return 5;
        if (argv[3][0] != '-') fmi2GetReal(c, &vr, 1, &y);
        fmi2GetFMUstate(c, &s);
        fmi2SerializedFMUstateSize(c, s, &n);
        buf = (char *)malloc(n);
        fmi2SerializeFMUstate(c, s, buf, n);
        fmi2DeSerializeFMUstate(c, buf, n, &s2);
        fmi2SetFMUstate(c, s2);
        free(buf);
        fmi2FreeFMUstate(c, &s);
        fmi2FreeFMUstate(c, &s2);
        if (i % 3 == 0) {  /* error paths: each logs a message, then the instance is reset */
            fmi2ValueReference bad = 987654;
            fmi2Real nan = 0.0 / 0.0;
            if (fmi2DeSerializeFMUstate(c, buf0, 3, &s2) != fmi2Error) return 6;
            fmi2Reset(c);
            if (fmi2GetReal(c, &bad, 1, &y) != fmi2Error) return 7;
            fmi2Reset(c);
            if (argv[3][0] != '-' && fmi2SetReal(c, &vr, 1, &nan) != fmi2Error) return 8;
            fmi2Reset(c);
            fmi2SetupExperiment(c, fmi2False, 0.0, 0.0, fmi2False, 0.0);
            fmi2EnterInitializationMode(c);
            fmi2ExitInitializationMode(c);
            fmi2DoStep(c, 5.0, 1e-3, fmi2True);
            fmi2Reset(c);
        }
        else fmi2Terminate(c);
        fmi2FreeInstance(c);
    }
    }
    dlclose(lib);
    if (n_chars == 0) return 9; /* the error paths must have logged */
    printf("ok\n");
    return 0;
}
"""


@pytest.mark.parametrize("block", BUILDABLE)
def test_no_leaks_over_1000_instances(hosts, block, tmp_path):
    assert VALGRIND, "valgrind is required for the leak test"
    h = hosts(block)
    src = tmp_path / "host.c"
    src.write_text(HOST_C)
    exe = tmp_path / "host"
    r = subprocess.run(["gcc", "-std=c99", "-D_POSIX_C_SOURCE=200809L", "-O1", "-g", "-Wall", "-Wextra",
                        "-Werror", f"-I{h.dir / 'sources'}", "-o", str(exe), str(src), "-ldl"],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    so = h.dir / "binaries" / "linux64" / f"{h.md.coSimulation.modelIdentifier}.so"
    inp = real_inputs(h)
    r = subprocess.run([VALGRIND, "--leak-check=full", "--show-leak-kinds=definite,indirect,possible",
                        "--errors-for-leak-kinds=definite,indirect,possible", "--error-exitcode=1", "-q",
                        str(exe), str(so), h.md.guid, str(h.vr[inp[0]]) if inp else "-"],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0 and r.stdout.strip() == "ok", r.stdout + r.stderr


@pytest.mark.parametrize("block", BUILDABLE)
def test_error_state_recovery_by_set_fmu_state(hosts, block):
    """FMI 2.0 sec. 2.1.3: after fmi2Error the simulation may restart from a state saved before."""
    h = hosts(block)
    c = h.ready()
    t = _drive(h, c, 0.0, 5, 0.01)
    _, ref = h.get_all(c)
    _, s = h.get_state(c)
    expect_error(h, h.fmi2DoStep(c, t + 1.0, 1e-3, 0), "fmi2DoStep")
    expect_error(h, h.fmi2DoStep(c, t, 1e-3, 0), "not allowed in state Error")
    # the call table allows saving (and serializing) a state in Error, "for debugging only":
    # restoring it restores the Error state
    st, e = h.get_state(c)
    assert st == H.OK and e
    st, blob = h.serialize(c, e)
    assert st == H.OK and blob
    assert h.fmi2SetFMUstate(c, e) == H.OK
    expect_error(h, h.fmi2DoStep(c, t, 1e-3, 0), "not allowed in state Error")
    assert h.free_state(c, e)[0] == H.OK
    assert h.fmi2SetFMUstate(c, s) == H.OK
    assert h.get_all(c)[1] == ref
    assert h.fmi2DoStep(c, t, 1e-3, 0) == H.OK
    assert h.free_state(c, s)[0] == H.OK
    h.fmi2FreeInstance(c)


def test_host_allocator_is_used(hosts):
    """With allocateMemory/freeMemory given, every FMU allocation goes through them (and back)."""
    import ctypes
    h = hosts("Controller")
    live = {}
    ALLOC = ctypes.CFUNCTYPE(ctypes.c_void_p, ctypes.c_size_t, ctypes.c_size_t)
    FREE = ctypes.CFUNCTYPE(None, ctypes.c_void_p)

    def alloc(n, size):
        p = H._libc.calloc(n, size)
        live[p] = n * size
        return p

    def free(p):
        assert p in live, "freeMemory got a pointer allocateMemory never returned"
        del live[p]
        H._libc.free(p)

    a, f = ALLOC(alloc), FREE(free)
    h.callbacks.allocateMemory = ctypes.cast(a, ctypes.c_void_p)
    h.callbacks.freeMemory = ctypes.cast(f, ctypes.c_void_p)
    c = h.ready("alloc")
    assert len(live) == 2                       # the instance and its name
    _, s = h.get_state(c)
    assert len(live) == 3
    h.free_state(c, s)
    h.fmi2FreeInstance(c)
    assert live == {}
    h.callbacks.allocateMemory = ctypes.cast(H._libc.calloc, ctypes.c_void_p)
    h.callbacks.freeMemory = ctypes.cast(H._libc.free, ctypes.c_void_p)


@pytest.mark.parametrize("block", BUILDABLE)
def test_fmpy_standard_sequence(fmu_path, block):
    """fmpy's own master (instantiate, setup, init, steps, terminate, free) runs without a message."""
    import fmpy
    messages = []
    r = fmpy.simulate_fmu(str(fmu_path(block)), stop_time=0.02, step_size=1e-3, output_interval=1e-3,
                          logger=lambda *a: messages.append(a))
    assert len(r) == 21 and r["time"][-1] == pytest.approx(0.02)
    assert messages == []


@pytest.mark.parametrize("block", BUILDABLE)
def test_sanitizers_clean(hosts, block, tmp_path):
    """The same 1000-instance host, with the FMU's own sources/ rebuilt under ASan + UBSan."""
    h = hosts(block)
    src = h.dir / "sources"
    so, exe = tmp_path / "fmu.so", tmp_path / "host"
    (tmp_path / "host.c").write_text(HOST_C)
    san = ["-fsanitize=address,undefined", "-fno-sanitize-recover=undefined", "-g", "-O1"]
    r = subprocess.run(["gcc", "-std=c99", *san, "-fPIC", "-shared", f"-I{src}", "-o", str(so),
                        *map(str, sorted(src.glob("*.c"))), "-lm"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    r = subprocess.run(["gcc", "-std=c99", "-D_POSIX_C_SOURCE=200809L", *san, f"-I{src}", "-o", str(exe),
                        str(tmp_path / "host.c"), "-ldl"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    inp = real_inputs(h)
    r = subprocess.run([str(exe), str(so), h.md.guid, str(h.vr[inp[0]]) if inp else "-"],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0 and r.stdout.strip() == "ok", r.stdout + r.stderr
