"""Every cell of the FMI 2.0 call table a host can reach, for every FMU.

The expected answer of each (state, function) cell is the table of FMI 2.0.4 sec. 4.2.4 ("State
Machine of Calling Sequence from Master to Slave"), transcribed below column by column: never
the framework's own masks. For each cell a fresh instance is brought into the state and the
function is called with valid arguments, so that the state is the only reason to refuse:

* allowed cell: the call does not answer "not allowed in state" (it returns fmi2OK, or fmi2Error
  with its own reason for the functions this FMU does not provide: directional and input/output
  derivatives, the Integer/String status kinds);
* refused cell: fmi2Error, a logStatusError message "<function>: not allowed in state <state>",
  and the instance is in Error afterwards.

Columns a host can reach: Instantiated, InitializationMode, StepComplete, Terminated, Error (a bad
call), and StepFailed, which no block's fmi2DoStep ever returns but a host reaches by restoring a
serialized state that says StepFailed (a forged byte vector with a valid checksum). Not
reachable: stepInProgress and stepCanceled (steps are synchronous: fmi2DoStep never returns
fmi2Pending), fatal (no call returns fmi2Fatal), start/end (no instance: NULL-instance calls are
``test_fmi_framework.py::test_null_instance_calls_do_not_crash``).

Footnoted cells ("1", "2", "3", "6": only some variables; "7", "8": values for debugging only)
are allowed cells, called with a variable that meets the footnote; which variables a setter
accepts in which state is ``test_fmi_framework.py`` (fixed parameters, outputs, inputs).
"""
from __future__ import annotations

import ctypes
import struct

import pytest

import fmi_host as H
from conftest import BUILDABLE
from fmi_host import expect_error

COLUMNS = ("Instantiated", "InitializationMode", "StepComplete", "StepFailed", "Terminated", "Error")

# FMI 2.0.4 sec. 4.2.4, co-simulation columns instantiated, Initialization Mode, stepComplete,
# stepFailed, terminated, error ("x": allowed, digit: allowed under that footnote, ".": not allowed).
TABLE = """
fmi2GetTypesPlatform          x x x x x x
fmi2GetVersion                x x x x x x
fmi2SetDebugLogging           x x x x x x
fmi2FreeInstance              x x x x x x
fmi2SetupExperiment           x . . . . .
fmi2EnterInitializationMode   x . . . . .
fmi2ExitInitializationMode    . x . . . .
fmi2Terminate                 . . x x . .
fmi2Reset                     x x x x x x
fmi2GetReal                   . 2 x 8 x 7
fmi2GetInteger                . 2 x 8 x 7
fmi2GetBoolean                . 2 x 8 x 7
fmi2GetString                 . 2 x 8 x 7
fmi2SetReal                   1 3 6 . . .
fmi2SetInteger                1 3 6 . . .
fmi2SetBoolean                1 3 6 . . .
fmi2SetString                 1 3 6 . . .
fmi2GetFMUstate               x x x 8 x 7
fmi2SetFMUstate               x x x x x x
fmi2FreeFMUstate              x x x x x x
fmi2SerializedFMUstateSize    x x x x x x
fmi2SerializeFMUstate         x x x x x x
fmi2DeSerializeFMUstate       x x x x x x
fmi2GetDirectionalDerivative  . x x 8 x 7
fmi2SetRealInputDerivatives   x x x . . .
fmi2GetRealOutputDerivatives  . . x 8 x 7
fmi2DoStep                    . . x . . .
fmi2CancelStep                . . . . . .
fmi2GetStatus                 . . x x x .
fmi2GetRealStatus             . . x x x .
fmi2GetIntegerStatus          . . x x x .
fmi2GetBooleanStatus          . . x x x .
fmi2GetStringStatus           . . x x x .
"""
ALLOWED = {}
for _line in TABLE.strip().splitlines():
    _fn, *_cells = _line.split()
    assert len(_cells) == len(COLUMNS), _line
    ALLOWED[_fn] = {col: cell != "." for col, cell in zip(COLUMNS, _cells)}

#: functions this FMU does not provide: where the table allows them they fail for that reason
NOT_PROVIDED = {
    "fmi2GetDirectionalDerivative": "not provided (providesDirectionalDerivative = false)",
    "fmi2SetRealInputDerivatives": "not supported (canInterpolateInputs = false)",
    "fmi2GetRealOutputDerivatives": "not supported (maxOutputDerivativeOrder = 0)",
    "fmi2GetIntegerStatus": "FMI 2.0 defines no Integer status",
    "fmi2GetStringStatus": "this FMU never returns fmi2Pending",
}


def test_table_lists_every_fmi2_function_of_a_slave():
    """The transcription covers the 33 instance functions of sec. 2.1 and 4.2 (not fmi2Instantiate)."""
    assert set(ALLOWED) == set(H._SIGNATURES) - {"fmi2Instantiate"}


class Cell:
    """Everything a valid call needs, prepared before the instance is brought into its state."""

    def __init__(self, h, column):
        self.h = h
        self.out = next(v.name for v in h.md.modelVariables if v.causality == "output" and v.type == "Real")
        self.par = next(v.name for v in h.md.modelVariables if v.causality == "parameter"
                        and v.type == "Real")
        self.inp = next((v.name for v in h.md.modelVariables if v.causality == "input"
                         and v.type == "Real"), None)
        # a state of this FMU (from another instance) and its serialized bytes
        self.aux = h.ready("aux")
        st, self.state = h.get_state(self.aux)
        assert st == H.OK
        st, self.blob = h.serialize(self.aux, self.state)
        assert st == H.OK
        self.column = column
        self.c = self.enter(column)
        self.freed = False

    def enter(self, column):
        h = self.h
        c = h.instantiate()
        assert c
        if column == "Instantiated":
            return c
        assert h.fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0) == H.OK
        assert h.fmi2EnterInitializationMode(c) == H.OK
        if column == "InitializationMode":
            return c
        assert h.fmi2ExitInitializationMode(c) == H.OK
        if column == "Terminated":
            assert h.fmi2Terminate(c) == H.OK
        elif column == "Error":
            assert h.fmi2DoStep(c, 5.0, 1e-3, 0) == H.ERROR   # wrong communication point
        elif column == "StepFailed":
            forged = H.forge_state(self.blob, data_patch=(0, struct.pack("<I", H.INSTANCE_STATE["StepFailed"])))
            st, s = h.deserialize(self.aux, forged)
            assert st == H.OK, h.log
            assert h.fmi2SetFMUstate(c, s) == H.OK
            assert h.free_state(self.aux, s)[0] == H.OK
        h.log.clear()
        return c

    def close(self):
        h = self.h
        if not self.freed:
            h.fmi2FreeInstance(self.c)
        h.free_state(self.aux, self.state)
        h.fmi2FreeInstance(self.aux)
        h.log.clear()


def _set_vr(cell, fn):
    """Value reference for a setter: a parameter where footnotes 1 and 3 allow parameters (and in
    the columns that refuse setters), the input where footnote 6 allows inputs (none: nvr = 0)."""
    if fn != "fmi2SetReal":
        return []
    if cell.column == "StepComplete":
        return [cell.h.vr[cell.inp]] if cell.inp else []
    return [cell.h.vr[cell.par]]


def call(cell, fn):
    """Call ``fn`` on the cell's instance with valid arguments; returns its status (None: void)."""
    h, c = cell.h, cell.c
    u = ctypes.c_uint
    if fn == "fmi2GetTypesPlatform":
        assert h.fmi2GetTypesPlatform() == b"default"
        return H.OK
    if fn == "fmi2GetVersion":
        assert h.fmi2GetVersion() == b"2.0"
        return H.OK
    if fn == "fmi2SetDebugLogging":
        return h.fmi2SetDebugLogging(c, 0, 0, None)
    if fn == "fmi2FreeInstance":
        h.fmi2FreeInstance(c)
        cell.freed = True
        return None
    if fn == "fmi2SetupExperiment":
        return h.fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0)
    if fn in ("fmi2EnterInitializationMode", "fmi2ExitInitializationMode", "fmi2Terminate", "fmi2Reset",
              "fmi2CancelStep"):
        return getattr(h, fn)(c)
    if fn == "fmi2GetReal":
        return h.get_real(c, [cell.out])[0]
    if fn in ("fmi2GetInteger", "fmi2GetBoolean"):
        return getattr(h, fn)(c, (u * 1)(), 0, (ctypes.c_int * 1)())
    if fn == "fmi2GetString":
        return h.fmi2GetString(c, (u * 1)(), 0, (ctypes.c_char_p * 1)())
    if fn == "fmi2SetReal":
        vrs = _set_vr(cell, fn)
        return h.set_real(c, vrs, [_valid_value(cell, vrs)] if vrs else [])
    if fn in ("fmi2SetInteger", "fmi2SetBoolean"):
        return getattr(h, fn)(c, (u * 1)(), 0, (ctypes.c_int * 1)())
    if fn == "fmi2SetString":
        return h.fmi2SetString(c, (u * 1)(), 0, (ctypes.c_char_p * 1)())
    if fn == "fmi2GetFMUstate":
        st, s = h.get_state(c)
        if s:
            assert h.free_state(cell.aux, s)[0] == H.OK
        return st
    if fn == "fmi2SetFMUstate":
        return h.fmi2SetFMUstate(c, cell.state)
    if fn == "fmi2FreeFMUstate":
        _, s = h.get_state(cell.aux)
        st, left = h.free_state(c, s)
        if left:
            h.free_state(cell.aux, left)
        return st
    if fn == "fmi2SerializedFMUstateSize":
        n = ctypes.c_size_t()
        st = h.fmi2SerializedFMUstateSize(c, cell.state, ctypes.byref(n))
        assert st != H.OK or n.value == len(cell.blob)
        return st
    if fn == "fmi2SerializeFMUstate":
        buf = ctypes.create_string_buffer(len(cell.blob))
        st = h.fmi2SerializeFMUstate(c, cell.state, buf, len(cell.blob))
        assert st != H.OK or buf.raw == cell.blob
        return st
    if fn == "fmi2DeSerializeFMUstate":
        st, s = h.deserialize(c, cell.blob)
        if s:
            assert h.free_state(cell.aux, s)[0] == H.OK
        return st
    one_out = (u * 1)(h.vr[cell.out])
    one_in = (u * 1)(h.vr[cell.inp or cell.par])
    d, o = (ctypes.c_double * 1)(1.0), (ctypes.c_int * 1)(1)
    if fn == "fmi2GetDirectionalDerivative":
        return h.fmi2GetDirectionalDerivative(c, one_out, 1, one_in, 1, d, d)
    if fn == "fmi2SetRealInputDerivatives":
        return h.fmi2SetRealInputDerivatives(c, one_in, 1, o, d)
    if fn == "fmi2GetRealOutputDerivatives":
        return h.fmi2GetRealOutputDerivatives(c, one_out, 1, o, d)
    if fn == "fmi2DoStep":
        return h.fmi2DoStep(c, 0.0, 1e-3, 0)
    if fn == "fmi2GetStatus":
        return h.fmi2GetStatus(c, H.DO_STEP_STATUS, ctypes.byref(ctypes.c_int()))
    if fn == "fmi2GetRealStatus":
        return h.real_status(c)[0]
    if fn == "fmi2GetIntegerStatus":
        return h.fmi2GetIntegerStatus(c, H.DO_STEP_STATUS, ctypes.byref(ctypes.c_int()))
    if fn == "fmi2GetBooleanStatus":
        return h.fmi2GetBooleanStatus(c, H.TERMINATED, ctypes.byref(ctypes.c_int()))
    if fn == "fmi2GetStringStatus":
        return h.fmi2GetStringStatus(c, H.PENDING_STATUS, ctypes.byref(ctypes.c_char_p()))
    raise AssertionError(f"no call for {fn}")


def _valid_value(cell, vrs):
    """The variable's start value (always inside its bounds)."""
    if not vrs:
        return 0.0
    name = next(n for n, vr in cell.h.vr.items() if vr == vrs[0])
    return float(cell.h.var[name].start)


@pytest.mark.parametrize("column", COLUMNS)
@pytest.mark.parametrize("block", BUILDABLE)
def test_call_table(hosts, block, column):
    h = hosts(block)
    wrong = []                       # every cell that disagrees with the table, not just the first
    for fn, allowed in ALLOWED.items():
        cell = Cell(h, column)
        try:
            st = call(cell, fn)
            refusals = [m for (_, s, _, m) in h.log if "not allowed in state" in (m or "")]
            if allowed[column]:
                assert not refusals, refusals
                if fn in NOT_PROVIDED:
                    expect_error(h, st, fn, NOT_PROVIDED[fn])
                else:
                    assert st in (None, H.OK), (st, h.log)
            else:
                expect_error(h, st, f"{fn}: not allowed in state {column}")
                # the refusal is an fmi2Error: the instance is in Error now
                expect_error(h, h.fmi2EnterInitializationMode(cell.c),
                             "fmi2EnterInitializationMode: not allowed in state Error")
        except AssertionError as e:
            wrong.append(f"{fn} in {column} ({'allowed' if allowed[column] else 'refused'} by the "
                         f"table): {str(e).splitlines()[0]}")
        finally:
            cell.close()
    assert not wrong, f"{block}: " + "\n".join(wrong)
