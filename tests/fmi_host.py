"""A minimal ctypes FMI 2.0 host for misuse tests.

Unlike fmpy's ``FMU2Slave`` (which raises on any non-OK status), :class:`RawFMU` returns the raw
``fmi2Status`` of every call, lets the test pass wrong GUIDs, NULL callbacks or NULL pointers,
and records every message the FMU sends to the logger callback.
"""
from __future__ import annotations

import ctypes
import struct
from ctypes import (CFUNCTYPE, POINTER, Structure, byref, c_char_p, c_double, c_int, c_size_t,
                    c_uint, c_void_p)
from pathlib import Path

import fmpy

OK, WARNING, DISCARD, ERROR, FATAL, PENDING = range(6)
MODEL_EXCHANGE, CO_SIMULATION = 0, 1
DO_STEP_STATUS, PENDING_STATUS, LAST_SUCCESSFUL_TIME, TERMINATED = range(4)

LOGGER = CFUNCTYPE(None, c_void_p, c_char_p, c_int, c_char_p, c_char_p)
_libc = ctypes.CDLL(None)
_libc.calloc.restype = c_void_p
_libc.calloc.argtypes = [c_size_t, c_size_t]
_libc.free.argtypes = [c_void_p]


class Callbacks(Structure):
    """``fmi2CallbackFunctions``."""

    _fields_ = [("logger", LOGGER), ("allocateMemory", c_void_p), ("freeMemory", c_void_p),
                ("stepFinished", c_void_p), ("componentEnvironment", c_void_p)]


_SIGNATURES = {
    "fmi2GetTypesPlatform": (c_char_p, []),
    "fmi2GetVersion": (c_char_p, []),
    "fmi2SetDebugLogging": (c_int, [c_void_p, c_int, c_size_t, POINTER(c_char_p)]),
    "fmi2Instantiate": (c_void_p, [c_char_p, c_int, c_char_p, c_char_p, c_void_p, c_int, c_int]),
    "fmi2FreeInstance": (None, [c_void_p]),
    "fmi2SetupExperiment": (c_int, [c_void_p, c_int, c_double, c_double, c_int, c_double]),
    "fmi2EnterInitializationMode": (c_int, [c_void_p]),
    "fmi2ExitInitializationMode": (c_int, [c_void_p]),
    "fmi2Terminate": (c_int, [c_void_p]),
    "fmi2Reset": (c_int, [c_void_p]),
    "fmi2GetReal": (c_int, [c_void_p, POINTER(c_uint), c_size_t, POINTER(c_double)]),
    "fmi2GetInteger": (c_int, [c_void_p, POINTER(c_uint), c_size_t, POINTER(c_int)]),
    "fmi2GetBoolean": (c_int, [c_void_p, POINTER(c_uint), c_size_t, POINTER(c_int)]),
    "fmi2GetString": (c_int, [c_void_p, POINTER(c_uint), c_size_t, POINTER(c_char_p)]),
    "fmi2SetReal": (c_int, [c_void_p, POINTER(c_uint), c_size_t, POINTER(c_double)]),
    "fmi2SetInteger": (c_int, [c_void_p, POINTER(c_uint), c_size_t, POINTER(c_int)]),
    "fmi2SetBoolean": (c_int, [c_void_p, POINTER(c_uint), c_size_t, POINTER(c_int)]),
    "fmi2SetString": (c_int, [c_void_p, POINTER(c_uint), c_size_t, POINTER(c_char_p)]),
    "fmi2GetFMUstate": (c_int, [c_void_p, POINTER(c_void_p)]),
    "fmi2SetFMUstate": (c_int, [c_void_p, c_void_p]),
    "fmi2FreeFMUstate": (c_int, [c_void_p, POINTER(c_void_p)]),
    "fmi2SerializedFMUstateSize": (c_int, [c_void_p, c_void_p, POINTER(c_size_t)]),
    "fmi2SerializeFMUstate": (c_int, [c_void_p, c_void_p, c_char_p, c_size_t]),
    "fmi2DeSerializeFMUstate": (c_int, [c_void_p, c_char_p, c_size_t, POINTER(c_void_p)]),
    "fmi2GetDirectionalDerivative": (c_int, [c_void_p, POINTER(c_uint), c_size_t, POINTER(c_uint),
                                             c_size_t, POINTER(c_double), POINTER(c_double)]),
    "fmi2SetRealInputDerivatives": (c_int, [c_void_p, POINTER(c_uint), c_size_t, POINTER(c_int),
                                            POINTER(c_double)]),
    "fmi2GetRealOutputDerivatives": (c_int, [c_void_p, POINTER(c_uint), c_size_t, POINTER(c_int),
                                             POINTER(c_double)]),
    "fmi2DoStep": (c_int, [c_void_p, c_double, c_double, c_int]),
    "fmi2CancelStep": (c_int, [c_void_p]),
    "fmi2GetStatus": (c_int, [c_void_p, c_int, POINTER(c_int)]),
    "fmi2GetRealStatus": (c_int, [c_void_p, c_int, POINTER(c_double)]),
    "fmi2GetIntegerStatus": (c_int, [c_void_p, c_int, POINTER(c_int)]),
    "fmi2GetBooleanStatus": (c_int, [c_void_p, c_int, POINTER(c_int)]),
    "fmi2GetStringStatus": (c_int, [c_void_p, c_int, POINTER(c_char_p)]),
}


def _arr(ctype, values):
    values = list(values)
    return (ctype * max(1, len(values)))(*values)


class RawFMU:
    """Load an extracted FMU's shared library and call its FMI 2.0 functions directly.

    Parameters
    ----------
    fmu : str or Path
        The ``.fmu`` file.
    unzipdir : str or Path, optional
        Where to extract it (reused if already extracted there); default: a new temporary folder.

    Attributes
    ----------
    md : fmpy.model_description.ModelDescription
    vr : dict
        FMI name -> value reference.
    log : list of tuple
        ``(instanceName, status, category, message)`` for every logger call.
    """

    def __init__(self, fmu, unzipdir=None):
        self.fmu = Path(fmu)
        self.md = fmpy.read_model_description(str(self.fmu))
        if unzipdir is not None and not (Path(unzipdir) / "modelDescription.xml").exists():
            fmpy.extract(str(self.fmu), unzipdir=str(unzipdir))
        self.dir = Path(unzipdir) if unzipdir else Path(fmpy.extract(str(self.fmu)))
        ident = self.md.coSimulation.modelIdentifier
        self.lib = ctypes.CDLL(str(self.dir / "binaries" / "linux64" / f"{ident}.so"))
        for name, (res, args) in _SIGNATURES.items():
            f = getattr(self.lib, name)
            f.restype, f.argtypes = res, args
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.var = {v.name: v for v in self.md.modelVariables}
        self.log = []
        self._logger = LOGGER(self._on_log)
        self.callbacks = Callbacks(self._logger, ctypes.cast(_libc.calloc, c_void_p),
                                   ctypes.cast(_libc.free, c_void_p), None, None)

    def _on_log(self, env, name, status, category, message):
        self.log.append((name.decode() if name else None, status,
                         category.decode() if category else None, message.decode() if message else None))

    # -- convenience ------------------------------------------------------------------------
    def __getattr__(self, name):
        if name.startswith("fmi2"):
            return getattr(self.lib, name)
        raise AttributeError(name)

    def errors(self):
        """Messages logged with status fmi2Error."""
        return [m for (_, s, _, m) in self.log if s == ERROR]

    def names(self, causality=None, type_=None):
        """Variable names filtered by causality and type."""
        return [v.name for v in self.md.modelVariables
                if (causality is None or v.causality == causality) and (type_ is None or v.type == type_)]

    def instantiate(self, name="inst", guid=None, fmu_type=CO_SIMULATION, logging_on=False,
                    callbacks=True):
        """``fmi2Instantiate``; ``callbacks=False`` passes a NULL callback pointer."""
        guid = self.md.guid if guid is None else guid
        cb = byref(self.callbacks) if callbacks else None
        return self.lib.fmi2Instantiate(name.encode(), fmu_type, guid.encode() if guid else None,
                                        self.dir.as_uri().encode(), ctypes.cast(cb, c_void_p) if cb else None,
                                        0, 1 if logging_on else 0)

    def ready(self, name="inst", start=0.0, stop=None, **kw):
        """Instantiate, set up, and leave initialization mode; returns the component."""
        c = self.instantiate(name, **kw)
        assert c, self.log
        assert self.fmi2SetupExperiment(c, 0, 0.0, start, stop is not None, stop or 0.0) == OK, self.log
        assert self.fmi2EnterInitializationMode(c) == OK, self.log
        assert self.fmi2ExitInitializationMode(c) == OK, self.log
        return c

    def set_real(self, c, names, values):
        vrs = [self.vr[n] if isinstance(n, str) else n for n in names]
        return self.fmi2SetReal(c, _arr(c_uint, vrs), len(vrs), _arr(c_double, values))

    def get_real(self, c, names):
        vrs = [self.vr[n] if isinstance(n, str) else n for n in names]
        out = (c_double * max(1, len(vrs)))()
        st = self.fmi2GetReal(c, _arr(c_uint, vrs), len(vrs), out)
        return st, list(out)[:len(vrs)]

    def set_int(self, c, names, values, boolean=False):
        vrs = [self.vr[n] if isinstance(n, str) else n for n in names]
        f = self.fmi2SetBoolean if boolean else self.fmi2SetInteger
        return f(c, _arr(c_uint, vrs), len(vrs), _arr(c_int, values))

    def get_int(self, c, names, boolean=False):
        vrs = [self.vr[n] if isinstance(n, str) else n for n in names]
        out = (c_int * max(1, len(vrs)))()
        f = self.fmi2GetBoolean if boolean else self.fmi2GetInteger
        st = f(c, _arr(c_uint, vrs), len(vrs), out)
        return st, list(out)[:len(vrs)]

    def get_all(self, c):
        """Status and ``{name: value}`` of every variable (Reals, Integers, Booleans)."""
        values, worst = {}, OK
        for t in ("Real", "Integer", "Boolean"):
            names = self.names(type_=t)
            if not names:
                continue
            st, vals = self.get_real(c, names) if t == "Real" else self.get_int(c, names, t == "Boolean")
            worst = max(worst, st)
            values.update(zip(names, vals))
        return worst, values

    def real_status(self, c, kind=LAST_SUCCESSFUL_TIME):
        out = c_double()
        return self.fmi2GetRealStatus(c, kind, byref(out)), out.value

    def get_state(self, c, state=None):
        s = c_void_p(state)
        st = self.fmi2GetFMUstate(c, byref(s))
        return st, s.value

    def free_state(self, c, state):
        s = c_void_p(state)
        return self.fmi2FreeFMUstate(c, byref(s)), s.value

    def serialize(self, c, state):
        n = c_size_t()
        st = self.fmi2SerializedFMUstateSize(c, state, byref(n))
        if st != OK:
            return st, None
        buf = ctypes.create_string_buffer(n.value)
        st = self.fmi2SerializeFMUstate(c, state, buf, n.value)
        return st, buf.raw

    def deserialize(self, c, data: bytes):
        s = c_void_p()
        st = self.fmi2DeSerializeFMUstate(c, data, len(data), byref(s))
        return st, s.value


#: layout of a serialized FMU state (models/framework/fmi2_framework.c): header (magic, format
#: version, data size, instantiation token), the instance's FMU-state tail, 64-bit FNV-1a checksum
STATE_HEADER = struct.Struct("<IIQ64s")
STATE_VERSION = 2
#: InstanceState codes (models/framework/framework.h), the first field of the data
INSTANCE_STATE = {"Instantiated": 1, "InitializationMode": 2, "StepComplete": 4, "StepFailed": 8,
                  "Terminated": 16, "Error": 32, "Fatal": 64}


def fnv1a64(data: bytes) -> int:
    """64-bit FNV-1a hash (the serialized state's checksum), written independently of the C."""
    h = 0xcbf29ce484222325
    for b in data:
        h = ((h ^ b) * 0x100000001b3) & 0xFFFFFFFFFFFFFFFF
    return h


def forge_state(blob: bytes, *, data_patch=None, header=None) -> bytes:
    """A serialized state with parts replaced and a *valid* checksum (what a host that knows the
    format could hand over): ``data_patch = (offset, bytes)`` into the data,
    ``header = dict(magic=, version=, size=, token=)`` fields of the header."""
    hdr = dict(zip(("magic", "version", "size", "token"), STATE_HEADER.unpack_from(blob)))
    hdr.update(header or {})
    data = bytearray(blob[STATE_HEADER.size:-8])
    if data_patch:
        off, new = data_patch
        data[off:off + len(new)] = new
    body = STATE_HEADER.pack(hdr["magic"], hdr["version"], hdr["size"], hdr["token"]) + bytes(data)
    return body + struct.pack("<Q", fnv1a64(body))


def expect_error(host, status, *fragments, name="inst"):
    """``status`` is fmi2Error and a logStatusError message names the instance and the fragments."""
    assert status == ERROR, (status, host.log)
    msgs = [m for (n, s, cat, m) in host.log if s == ERROR and cat == "logStatusError"]
    assert msgs, f"fmi2Error without a logged message; log = {host.log}"
    last = msgs[-1]
    assert last.startswith(f"[{name}] "), last
    for f in fragments:
        assert f in last, f"{f!r} not in {last!r}"
    host.log.clear()


def capturing_callbacks(messages):
    """fmpy ``fmi2CallbackFunctions`` whose logger appends (status, category, message) to ``messages``.

    The thunk lives on the returned structure; keep it referenced while the instance lives
    (``tests/conftest.py`` re-points fmpy's global logger proxy at a live callback after each test).
    """
    from fmpy import calloc, free
    from fmpy.fmi2 import (fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                           fmi2CallbackFunctions, fmi2CallbackLoggerTYPE)
    from fmpy.logging import addLoggerProxy

    def logger(env, instance, status, category, message):
        messages.append((status, category.decode(), message.decode()))

    cb = fmi2CallbackFunctions()
    cb.logger = fmi2CallbackLoggerTYPE(logger)
    cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
    cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
    addLoggerProxy(ctypes.byref(cb))
    return cb


def assert_parameter_rejected(md, unzip_dir, vr, name, value):
    """Setting parameter ``name`` (value reference ``vr``) to ``value`` fails with a message.

    Through fmpy's ``FMU2Slave``: the setter must raise (fmi2Error) and the FMU's logged error
    must name the variable and the bad value.
    """
    import pytest
    from fmpy.fmi1 import FMICallException
    from fmpy.fmi2 import FMU2Slave
    messages = []
    slave = FMU2Slave(guid=md.guid, unzipDirectory=unzip_dir,
                      modelIdentifier=md.coSimulation.modelIdentifier, instanceName="bad")
    cb = capturing_callbacks(messages)
    slave.instantiate(callbacks=cb, loggingOn=True)
    slave.setupExperiment(startTime=0.0)
    with pytest.raises(FMICallException):
        slave.setReal([vr], [value])
    errors = [msg for status, _, msg in messages if status >= ERROR]
    assert any(name in msg and f"{value:g}" in msg.lower() for msg in errors), messages
    slave.freeInstance()
