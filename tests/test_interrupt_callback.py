"""An interrupt that arrives while C code is calling back into Python (the FMU logger).

ctypes prints and drops an exception raised inside a callback ("Exception ignored on calling
ctypes callback function", with a traceback on stderr), so the handler of
:mod:`orchestrator.interrupt` must not raise there: the interrupt has to come out of the FMI
call that made the callback, as :class:`~orchestrator.interrupt.Interrupted`. Seen in CI: a
Ctrl-C that landed in ``fmiapi._logger2`` printed a traceback and the command went on.

The C caller here is libc's ``qsort`` with a Python comparator: the same path (C -> ctypes
callback -> Python) as an FMU's logger.
"""
from __future__ import annotations

import ctypes
import ctypes.util
import os
import signal
import sys
import time

import pytest

from orchestrator import interrupt

_CMP = ctypes.CFUNCTYPE(ctypes.c_int, ctypes.POINTER(ctypes.c_int), ctypes.POINTER(ctypes.c_int))
_LIBC = ctypes.CDLL(ctypes.util.find_library("c") or None)


def _helper_that_is_interrupted():
    os.kill(os.getpid(), signal.SIGINT)   # the handler runs here, inside the callback
    return 0


@interrupt.callback
def _cmp_direct(a, b):
    os.kill(os.getpid(), signal.SIGINT)
    return a[0] - b[0]


@interrupt.callback
def _cmp_nested(a, b):
    _helper_that_is_interrupted()         # a frame below the callback: still inside it
    return a[0] - b[0]


def _sort_through_c(py_cmp):
    arr = (ctypes.c_int * 2)(2, 1)
    _LIBC.qsort(arr, 2, ctypes.sizeof(ctypes.c_int), _CMP(py_cmp))
    return list(arr)


@pytest.mark.parametrize("cmp", [_cmp_direct, _cmp_nested], ids=["in-callback", "below-callback"])
def test_interrupt_in_callback_is_raised_after_the_c_call(cmp, monkeypatch):
    dropped = []
    monkeypatch.setattr(sys, "unraisablehook", dropped.append)   # where ctypes reports it
    after_call = None
    with interrupt.handled():
        with pytest.raises(interrupt.Interrupted) as e:
            result = _sort_through_c(cmp)
            after_call = result          # the C call finished: the callback did not raise
            deadline = time.monotonic() + 2.0
            while time.monotonic() < deadline:
                time.sleep(0.001)        # the interrupt is sent again and raised here
    assert dropped == [], [str(d.exc_value) for d in dropped]
    assert after_call == [1, 2]
    assert e.value.signum == signal.SIGINT and e.value.exit_code == 130
    assert interrupt.received() is not None
    # handled() put the previous handler back
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler


def test_interrupt_outside_callbacks_is_raised_at_once():
    with interrupt.handled():
        with pytest.raises(interrupt.Interrupted):
            os.kill(os.getpid(), signal.SIGINT)
            raise AssertionError("not interrupted at once")      # pragma: no cover


def test_interrupt_in_the_last_callback_of_the_block_is_raised_when_it_ends(monkeypatch):
    # the signal lands in a callback of the command's last FMI call: the block ends before the
    # interrupt is sent again; it must still come out (exit 130), once, and not after the
    # handlers were restored (a KeyboardInterrupt later in the caller)
    monkeypatch.setattr(interrupt, "RESEND_S", 0.5)
    with pytest.raises(interrupt.Interrupted) as e:
        with interrupt.handled():
            assert _sort_through_c(_cmp_direct) == [1, 2]
    assert e.value.signum == signal.SIGINT
    time.sleep(0.8)          # the helper thread wakes up, finds the handlers restored, sends nothing
