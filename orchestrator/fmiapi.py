"""The FMI-version dispatch: one FMI 2.0 or FMI 3.0 Co-Simulation instance behind one interface.

:mod:`orchestrator.master` (both macro-step loops) and :mod:`orchestrator.precheck` call an FMU
only through a :class:`Binding`, made from a plan's :class:`~orchestrator.plan.Instance`
(``fmi_version`` 2 or 3, from its model description). The binding loads the library once per
process and thread with fmpy (``FMU2Slave`` / ``FMU3Slave``), instantiates it with a logger that
keeps the instance's last lines in :data:`LOGS`, and gives the master

* the calls of the initialization, by role (``setup``, ``set``, ``enter_initialization``, ...),
  each returning the raw FMI status (FMI 2.0 and 3.0 number OK..Fatal alike, 0..4), with the
  FMI function's name for error reports (:attr:`Binding.names`);
* for the loops, Python callables with the FMI 2.0 signatures ``get(c, vr, n, values)``,
  ``set(c, vr, n, values)``, ``do_step(c, t, h, no_set_prior)`` and the raw function pointers
  with the op-kind offset of the compiled loop (``orchestrator/cmaster.c``: FMI 3.0 ops take the
  extra ``nValues`` argument and ``fmi3DoStep``'s output flags).

FMI 3.0 call sequence (Co-Simulation without event mode, FMI 3.0 sec. 4.2):
``fmi3InstantiateCoSimulation(eventModeUsed = false, earlyReturnAllowed = false)``, parameters
with ``fmi3SetFloat64``/``fmi3SetInt32``/``fmi3SetBoolean`` in Instantiated,
``fmi3EnterInitializationMode(start, stop)`` (FMI 3.0 has no ``SetupExperiment``),
``fmi3ExitInitializationMode`` (-> Step Mode), ``fmi3DoStep``, ``fmi3Terminate``,
``fmi3FreeInstance``. A step whose ``terminateSimulation`` flag is set stops the run like a
failed call (status :data:`TERMINATE_REQUESTED`, reported as "requested termination").
"""
from __future__ import annotations

import collections
import ctypes
import functools
import os
import threading
from ctypes import byref, c_bool, c_double, c_int

from fmpy import calloc, free
from fmpy.fmi2 import (FMU2Slave, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                       fmi2CallbackFunctions, fmi2CallbackLoggerTYPE)
from fmpy.fmi3 import FMU3Slave

from .interrupt import callback

#: "status" of a step that returned OK but set FMI 3.0's terminateSimulation flag
TERMINATE_REQUESTED = 16
#: added to the op kinds of ``cmaster.c`` for an FMI 3.0 instance (cmaster.c ``OP_FMI3``)
OP_FMI3 = 4
_LOG_LINES = 50            # per instance, the last lines kept for error reports
_LABELS = ["OK", "Warning", "Discard", "Error", "Fatal", "Pending"]

#: instance name -> deque of its last log lines (per process)
LOGS: dict = {}

#: FMI function names by role and version (error reports, ``Binding.names``)
NAMES = {
    2: {"instantiate": "fmi2Instantiate", "setup": "fmi2SetupExperiment",
        "real": "fmi2SetReal", "int": "fmi2SetInteger", "bool": "fmi2SetBoolean",
        "enter": "fmi2EnterInitializationMode", "exit": "fmi2ExitInitializationMode",
        "get": "fmi2GetReal", "set": "fmi2SetReal", "step": "fmi2DoStep",
        "logging": "fmi2SetDebugLogging", "terminate": "fmi2Terminate",
        "free": "fmi2FreeInstance"},
    3: {"instantiate": "fmi3InstantiateCoSimulation", "setup": "fmi3EnterInitializationMode",
        "real": "fmi3SetFloat64", "int": "fmi3SetInt32", "bool": "fmi3SetBoolean",
        "enter": "fmi3EnterInitializationMode", "exit": "fmi3ExitInitializationMode",
        "get": "fmi3GetFloat64", "set": "fmi3SetFloat64", "step": "fmi3DoStep",
        "logging": "fmi3SetDebugLogging", "terminate": "fmi3Terminate",
        "free": "fmi3FreeInstance"},
}


# --------------------------------------------------------------------------- logging
# called from C: an interrupt arriving inside is re-sent (orchestrator/interrupt.py)
@callback
def _keep(name: str, status: int, category: bytes, message: bytes) -> None:
    cat = category.decode("utf-8", "replace") if category else ""
    msg = message.decode("utf-8", "replace") if message else ""
    label = _LABELS[status] if 0 <= status < len(_LABELS) else str(status)
    LOGS.setdefault(name, collections.deque(maxlen=_LOG_LINES)).append(f"[{label}] {cat}: {msg}")


@callback
def _logger2(env, instance_name, status, category, message):
    name = instance_name.decode("utf-8", "replace") if instance_name else "?"
    _keep(name, status, category, message)


@callback
def _logger3(name, env, status, category, message):
    """FMI 3.0 ``logMessage`` (no instance name argument: bound per instance)."""
    _keep(name, status, category, message)


_LOGGER_CB = fmi2CallbackLoggerTYPE(_logger2)
_ALLOC_CB = fmi2CallbackAllocateMemoryTYPE(calloc)
_FREE_CB = fmi2CallbackFreeMemoryTYPE(free)


def fmi2_callbacks():
    """``fmi2CallbackFunctions`` logging into :data:`LOGS` (keep it alive with the instance)."""
    cb = fmi2CallbackFunctions()
    cb.logger = _LOGGER_CB
    cb.allocateMemory = _ALLOC_CB
    cb.freeMemory = _FREE_CB
    # stepFinished stays NULL (no asynchronous doStep)
    cb.componentEnvironment = None
    try:
        from fmpy.logging import addLoggerProxy
        addLoggerProxy(byref(cb))   # formats the variadic message in C before calling _logger2
    except Exception:  # noqa: BLE001 - without the proxy the raw message is still logged
        pass
    return cb


# --------------------------------------------------------------------------- libraries
# Loaded FMU libraries, one fmpy slave per (extracted FMU, instance name, thread): fmpy's
# constructor (dlopen + building the ctypes prototypes with inspect) costs ~2.5 ms, more than
# the 10 000 macro steps of a run in the compiled loop, so a sweep worker loads each library
# once and instantiates/frees per run. An instance that returned Fatal drops its entry
# (a fatal error may corrupt every instance of the library).
SLAVES: dict = {}


def slave(spec, unzip_dir):
    """The cached fmpy ``FMU2Slave``/``FMU3Slave`` of ``spec`` (a plan Instance) in this thread."""
    key = (unzip_dir, spec.guid, spec.model_identifier, spec.name, threading.get_ident())
    fmu = SLAVES.get(key)
    if fmu is None:
        cls = FMU3Slave if getattr(spec, "fmi_version", 2) == 3 else FMU2Slave
        cwd = os.getcwd()
        try:
            fmu = cls(guid=spec.guid, unzipDirectory=unzip_dir,
                      modelIdentifier=spec.model_identifier, instanceName=spec.name)
        finally:
            # fmpy changes into binaries/<platform>/ to load the library and does not change
            # back when the load fails (a junk binary): the host's working directory would
            # silently move into the FMU's temporary folder
            if os.getcwd() != cwd:
                os.chdir(cwd)
        SLAVES[key] = fmu
        fmu._orch_key = key
    return fmu


class InstantiationError(Exception):
    """The FMU's instantiate function returned NULL (the reason is in :data:`LOGS`)."""


# --------------------------------------------------------------------------- binding
class Binding:
    """One instantiated FMU of a plan, FMI 2.0 or 3.0.

    Parameters
    ----------
    spec : orchestrator.plan.Instance
    unzip_dir : str
        The extracted FMU.
    logging_on : bool
        ``loggingOn`` of the instantiate call.

    Raises
    ------
    InstantiationError
        The instantiate function returned NULL.
    """

    def __init__(self, spec, unzip_dir, logging_on=True):
        self.version = 3 if getattr(spec, "fmi_version", 2) == 3 else 2
        self.names = NAMES[self.version]
        self.fmu = slave(spec, unzip_dir)
        self.c = None
        self._stop = None
        try:
            if self.version == 3:
                self.fmu.instantiate(loggingOn=logging_on,
                                     logMessage=functools.partial(_logger3, spec.name))
            else:
                self._callbacks = fmi2_callbacks()
                self.fmu.instantiate(callbacks=self._callbacks, loggingOn=logging_on)
        except Exception:  # noqa: BLE001 - fmpy raises a bare Exception on NULL
            raise InstantiationError(self.names["instantiate"]) from None
        self.c = self.fmu.component
        fns = getattr(self.fmu, "_functions", None) or {}
        self.f = {role: fns.get(n) or getattr(self.fmu, n) for role, n in self.names.items()
                  if role not in ("instantiate", "terminate", "free")}
        if self.version == 3:
            g, s_, d = self.f["get"], self.f["set"], self.f["step"]
            self.get = lambda c, vr, n, p: g(c, vr, n, p, n)
            self.set = lambda c, vr, n, p: s_(c, vr, n, p, n)
            flags = (c_bool(), c_bool(), c_bool(), c_double())
            refs = tuple(byref(x) for x in flags)
            term = flags[1]

            def do_step(c, t, h, no_set_prior):
                s = d(c, t, h, no_set_prior, *refs)
                return TERMINATE_REQUESTED if s < 2 and term.value else s
            self.do_step = do_step
        else:
            self.get, self.set, self.do_step = self.f["get"], self.f["set"], self.f["step"]
        #: raw function pointers (get, set, do_step) and op-kind offset for cmaster.c
        self.pointers = tuple(ctypes.cast(self.f[r], ctypes.c_void_p).value
                              for r in ("get", "set", "step"))
        self.op_offset = OP_FMI3 if self.version == 3 else 0

    def set_debug_logging(self, categories) -> int:
        arr = (ctypes.c_char_p * len(categories))(*[c.encode() for c in categories])
        return self.f["logging"](self.c, True, len(categories), arr)

    def setup(self, start: float, stop: float) -> int:
        """FMI 2.0 ``fmi2SetupExperiment``; FMI 3.0 keeps the times for ``enter_initialization``."""
        if self.version == 3:
            self._stop = (start, stop)
            return 0
        return self.f["setup"](self.c, 0, 0.0, start, 1, stop)

    def set_values(self, kind: str, vrs, values) -> int:
        """Set parameters: ``kind`` ``"real"``, ``"int"`` or ``"bool"`` (0/1 values)."""
        ctype = c_double if kind == "real" else (c_bool if kind == "bool" and self.version == 3
                                                 else c_int)
        n = len(vrs)
        vr = (ctypes.c_uint * n)(*[int(v) for v in vrs])
        buf = (ctype * n)(*[ctype(v).value for v in values])
        args = (self.c, vr, n, buf) + ((n,) if self.version == 3 else ())
        return self.f[kind](*args)

    def enter_initialization(self) -> int:
        if self.version == 3:
            start, stop = self._stop
            return self.f["enter"](self.c, False, 0.0, start, True, stop)
        return self.f["enter"](self.c)

    def exit_initialization(self) -> int:
        return self.f["exit"](self.c)

    def terminate(self):
        """Through the slave's method (fmpy raises on an error status)."""
        return getattr(self.fmu, self.names["terminate"])(self.c)

    def free_instance(self):
        getattr(self.fmu, self.names["free"])(self.c)
        self.c = None

    def drop_library(self):
        """Forget and unload the library (after Fatal)."""
        SLAVES.pop(getattr(self.fmu, "_orch_key", None), None)
        self.fmu.freeLibrary()
