"""The master: instantiate, initialize and step the FMUs of a Plan.

Semantics (documented in ``docs/scenario-format.md``, section "Master algorithm"):

* communication points ``t_k = t0 + k*h`` (computed, never accumulated);
* initialization per FMI 2.0: instantiate, ``fmi2SetupExperiment``, set parameters,
  ``fmi2EnterInitializationMode``, propagate outputs level by level, record row 0,
  ``fmi2ExitInitializationMode``; an FMI 3.0 instance makes the same calls in FMI 3.0 form
  (parameters in Instantiated, ``fmi3EnterInitializationMode`` with the start and stop time;
  :mod:`orchestrator.fmiapi`), so FMI 2.0 and 3.0 FMUs mix in one plan;
* Jacobi: every FMU ``fmi2DoStep(t_k, h)`` with the inputs consistent at ``t_k``, then
  propagation at ``t_{k+1}`` and record;
* Gauss-Seidel: FMUs stepped in ``plan.gs_order``; before each steps, its inputs from FMUs
  already stepped in this macro step are refreshed with their outputs at ``t_{k+1}``; then the
  same propagation at ``t_{k+1}`` and record.

Two implementations of the macro-step loop execute the same call sequence:

* ``loop="c"`` (default): the loop of ``orchestrator/cmaster.c``, compiled on first use with
  ``gcc`` into ``build/`` (or a per-user temporary folder) and called once per run through
  ctypes with the function pointers fmpy loaded and a flat program built from the Plan (see
  :func:`_program`). Same FMI calls, same arguments, same order, so the recorded doubles are
  identical to the Python loop's (``tests/test_cmaster.py``).
* ``loop="python"``: fmpy's ctypes bindings of ``fmi2GetReal``/``fmi2SetReal``/``fmi2DoStep``
  (FMI 3.0: ``fmi3GetFloat64``/``fmi3SetFloat64``/``fmi3DoStep``) called from Python with
  buffers allocated once (the exchange buffer, one buffer per set, one record buffer, the
  preallocated record array).

Both record into one array preallocated for the kept communication points
(``n_steps // record_every + 1`` rows): memory does not grow with the steps that are skipped.
"""
from __future__ import annotations

import atexit
import ctypes
import hashlib
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path
from ctypes import POINTER, c_double, c_int, c_uint

import numpy as np
from fmpy import extract

from . import fmiapi
from .errors import SimulationError
from .plan import Plan

_STATUS_ERROR = 2          # fmi2Discard and worse stop the run
_LOGS = fmiapi.LOGS        # instance name -> its last log lines (per process)


# --------------------------------------------------------------------------- extraction
_EXTRACTED: dict = {}


def _cleanup():
    for d in _EXTRACTED.values():
        shutil.rmtree(d, ignore_errors=True)
    _EXTRACTED.clear()


atexit.register(_cleanup)


def _unzip(fmu: str) -> str:
    """Extract ``fmu`` once per process (again only if the file changed on disk).

    The folder is registered for removal at exit before anything is extracted into it, so an
    interrupt (or a bad zip) in the middle of the extraction leaves nothing behind either.
    """
    st = os.stat(fmu)
    key = (fmu, st.st_mtime_ns, st.st_size)
    if key not in _EXTRACTED:
        d = tempfile.mkdtemp(prefix="orch_fmu_")
        pending = ("pending", d)
        _EXTRACTED[pending] = d
        try:
            _EXTRACTED[key] = extract(fmu, unzipdir=d)
        except BaseException:
            shutil.rmtree(d, ignore_errors=True)
            raise
        finally:
            _EXTRACTED.pop(pending, None)
    return _EXTRACTED[key]


# --------------------------------------------------------------------------- compiled loop
_CSRC = Path(__file__).with_name("cmaster.c")
_CFLAGS = ("-O2", "-std=c99", "-shared", "-fPIC", "-Wall", "-Wextra", "-Werror",
           "-ffp-contract=off")   # no fused multiply-add: t_k = t0 + k*h exactly as in Python
_CLIB = None
#: Read by the compiled loop before every macro step; non-zero stops the run (see
#: :func:`request_abort`). One flag per process: forked workers inherit it cleared.
_ABORT = np.zeros(1, dtype=np.intc)
_OP_GET, _OP_SET, _OP_DOSTEP, _OP_RGET = 0, 1, 2, 3
_OP_WIDTH = 7
_CMASTER_ABORTED = -1
_LOOPS = ("c", "python")


class CompileError(RuntimeError):
    """``orchestrator/cmaster.c`` could not be compiled or loaded."""


def _build_dirs():
    yield Path(__file__).resolve().parent.parent / "build"
    yield Path(tempfile.gettempdir()) / f"orchestrator-cmaster-{os.getuid()}"


def cmaster_library():
    """The compiled master loop (compiled on first use, cached by source hash).

    The shared library ``cmaster-<hash>.so`` is written to ``build/`` next to the package (or,
    if that is not writable, to a per-user temporary folder); the hash covers the source, the
    compiler and the flags, so an edited source is recompiled. The compiler is ``$CC`` or
    ``gcc``. Concurrent first uses are safe (compile to a temporary name, then rename).

    Returns
    -------
    ctypes.CDLL

    Raises
    ------
    CompileError
        No compiler, a compilation error or a library that cannot be loaded.
    """
    global _CLIB
    if _CLIB is not None:
        return _CLIB
    cc = os.environ.get("CC", "gcc")
    src = _CSRC.read_bytes()
    tag = hashlib.sha1(src + cc.encode() + " ".join(_CFLAGS).encode()).hexdigest()[:12]
    errors = []
    for d in _build_dirs():
        so = d / f"cmaster-{tag}.so"
        try:
            if not so.is_file():
                d.mkdir(parents=True, exist_ok=True)
                fd, tmp = tempfile.mkstemp(prefix=".cmaster-", suffix=".so", dir=d)
                os.close(fd)
                try:
                    r = subprocess.run([cc, *_CFLAGS, "-o", tmp, str(_CSRC)],
                                       capture_output=True, text=True)
                    if r.returncode != 0:
                        raise CompileError(f"{cc} failed on {_CSRC}:\n{r.stderr.strip()}")
                    os.replace(tmp, so)
                finally:
                    if os.path.exists(tmp):
                        os.unlink(tmp)
            lib = ctypes.CDLL(str(so))
        except CompileError:
            raise
        except (OSError, FileNotFoundError) as e:
            errors.append(f"{d}: {e}")
            continue
        P = ctypes.c_void_p
        lib.cmaster_run.restype = c_int
        lib.cmaster_run.argtypes = [c_int, P, P, P, P, P, P, P, P, P, c_double, c_double,
                                    ctypes.c_longlong, ctypes.c_longlong, c_int, P, P, P]
        lib.cmaster_abi_version.restype = c_int
        if lib.cmaster_abi_version() != 3:
            raise CompileError(f"{so}: unexpected ABI version {lib.cmaster_abi_version()}")
        _CLIB = lib
        return lib
    raise CompileError(f"cannot build the compiled master loop ({cc}): " + "; ".join(errors))


def request_abort(flag: bool = True) -> None:
    """Make every compiled-loop run of this process stop before its next macro step.

    Safe to call from any thread (one store into the flag the loop reads). A run stopped this
    way raises :class:`KeyboardInterrupt` after freeing its FMUs. ``request_abort(False)``
    clears the flag.
    """
    _ABORT[0] = 1 if flag else 0


def default_loop() -> str:
    """The default master loop of this process.

    Returns
    -------
    str
        ``"c"`` when the compiled loop can be built and loaded here, else ``"python"`` (after
        printing the compiler's message as a warning on stderr).
    """
    try:
        cmaster_library()
        return "c"
    except CompileError as e:
        print(f"warning: {e}\nwarning: using the Python master loop", file=sys.stderr)
        return "python"


class _Program:
    """One macro step as the flat op table of ``cmaster.c`` (plus what error reports need).

    ``versions`` is the FMI version of each instance: an FMI 3.0 instance's ops get the kind
    offset ``OP_FMI3`` (its functions take FMI 3.0 arguments).
    """

    def __init__(self, versions=()):
        self.rows = []       # kind, inst, n, when, off_vr, off_buf, off_src
        self.vrs = []
        self.src = []
        self.ntmp = 0
        self.fn = []         # FMI function name per op (error reports)
        self.versions = tuple(versions)

    def _op(self, kind, inst, role):
        v = self.versions[inst] if inst < len(self.versions) else 2
        self.fn.append(fmiapi.NAMES[v][role])
        return kind + (fmiapi.OP_FMI3 if v == 3 else 0)

    def _vr(self, vrs):
        off = len(self.vrs)
        self.vrs += [int(v) for v in vrs]
        return off

    def get(self, g, when, kind=_OP_GET):
        self.rows.append((self._op(kind, g.instance, "get"), g.instance, len(g.vrs), when,
                          self._vr(g.vrs), g.offset, 0))

    def set(self, st, when):
        off_src = len(self.src)
        self.src += [int(i) for i in st.src]
        self.rows.append((self._op(_OP_SET, st.instance, "set"), st.instance, len(st.vrs), when,
                          self._vr(st.vrs), self.ntmp, off_src))
        self.ntmp += len(st.vrs)

    def dostep(self, k):
        self.rows.append((self._op(_OP_DOSTEP, k, "step"), k, 0, 0, 0, 0, 0))

    def arrays(self):
        ops = np.array(self.rows, dtype=np.intc).reshape(-1, _OP_WIDTH)
        vrs = np.array(self.vrs or [0], dtype=np.uintc)
        src = np.array(self.src or [0], dtype=np.longlong)
        return ops, vrs, src, np.zeros(max(self.ntmp, 1))


def _program(plan: Plan) -> _Program:
    """The macro-step call sequence of ``plan`` (identical to the Python loop of :func:`run`)."""
    pr = _Program(getattr(i, "fmi_version", 2) for i in plan.instances)
    if plan.algorithm == "jacobi":
        for k in range(len(plan.instances)):
            pr.dostep(k)
    else:
        for r in plan.gs_refresh:
            for g in r.gets:
                pr.get(g, 1)
            if r.set is not None:
                pr.set(r.set, 0)
            pr.dostep(r.instance)
    return _propagate_and_record(pr, plan)


def _propagate_and_record(pr: _Program, plan: Plan) -> _Program:
    """Append the propagation at ``t_{k+1}`` level by level, then the recorded gets."""
    for lv in plan.levels:
        for g in lv.gets:
            pr.get(g, 1)
        for st in lv.sets:
            pr.set(st, 1)
    for g in plan.record:
        pr.get(g, 1, _OP_RGET)
    return pr


# --------------------------------------------------------------------------- runtime
class _Inst:
    __slots__ = ("name", "b", "c", "failed", "fatal", "instantiated", "initialized")

    def __init__(self, name):
        self.name = name
        self.b = None        # fmiapi.Binding
        self.c = None
        self.failed = False
        self.fatal = False
        self.instantiated = False
        self.initialized = False


def _ptr(arr: np.ndarray, offset: int = 0):
    return ctypes.cast(arr.ctypes.data + offset * arr.itemsize, POINTER(c_double))


def _vr(vrs: np.ndarray):
    return (c_uint * len(vrs))(*[int(v) for v in vrs])


class Result:
    """Recorded time series of one run.

    Attributes
    ----------
    plan : Plan
    time : ndarray, shape (n_steps + 1,)
        ``t0 + k*h``.
    values : ndarray, shape (n_steps + 1, n_record)
    names, units : tuple of str
    """

    def __init__(self, plan, time, values):
        self.plan = plan
        self.time = time
        self.values = values
        self.names = plan.record_names
        self.units = plan.record_units

    def __getitem__(self, name):
        return self.values[:, self.names.index(name)]


def run(plan: Plan, record_every: int = 1, loop: str | None = None) -> Result:
    """Run one plan to its stop time.

    Parameters
    ----------
    plan : Plan
    record_every : int, optional
        Keep every n-th communication point (1 = all). The metrics of a run are always
        computed by the caller from what is recorded, so sweeps keep 1.
    loop : {"c", "python"}, optional
        Macro-step loop: compiled (``cmaster.c``, the default when it can be compiled) or
        Python. Both give identical results.

    Returns
    -------
    Result

    Raises
    ------
    SimulationError
        An FMU call failed; the message names the instance, the function, the time and the
        FMU's own log lines. Every instance is terminated (unless in error) and freed.
    """
    if loop is None:
        loop = default_loop()
    if loop not in _LOOPS:
        raise ValueError(f"loop must be one of {_LOOPS}, got {loop!r}")
    if int(record_every) < 1:
        raise ValueError(f"record_every must be an integer >= 1, got {record_every!r}")
    record_every = int(record_every)
    clib = cmaster_library() if loop == "c" else None
    insts = [_Inst(i.name) for i in plan.instances]
    for i in insts:
        _LOGS.pop(i.name, None)
    t_now = plan.start
    case_id = plan.run_id

    def fail(k, fn, status, t):
        if status == fmiapi.TERMINATE_REQUESTED:     # FMI 3.0 terminateSimulation, status OK
            fn, status = f"{fn} (requested termination: terminateSimulation = true)", 0
        insts[k].failed = status >= 3
        insts[k].fatal = status >= 4
        raise SimulationError(insts[k].name, fn, t, status,
                              list(_LOGS.get(insts[k].name, ())), case_id)

    try:
        # ---- instantiate
        for k, spec in enumerate(plan.instances):
            try:
                insts[k].b = fmiapi.Binding(spec, _unzip(spec.fmu), logging_on=True)
            except fmiapi.InstantiationError as e:
                fail(k, str(e), 3, t_now)
            insts[k].instantiated = True
            insts[k].c = insts[k].b.c
            cats = [c for c in spec.log_categories if c != "logCalls"]
            if cats:
                insts[k].b.set_debug_logging(cats)
        stop = plan.start + plan.n_steps * plan.step
        for k, i in enumerate(insts):
            s = i.b.setup(plan.start, stop)
            if s >= _STATUS_ERROR:
                fail(k, i.b.names["setup"], s, t_now)
            for (vrs, vals), kind in ((plan.real_params[k], "real"), (plan.int_params[k], "int"),
                                      (plan.bool_params[k], "bool")):
                if len(vrs):
                    s = i.b.set_values(kind, vrs, vals.tolist())
                    if s >= _STATUS_ERROR:
                        fail(k, i.b.names[kind], s, t_now)
        for k, i in enumerate(insts):
            s = i.b.enter_initialization()
            if s >= _STATUS_ERROR:
                fail(k, i.b.names["enter"], s, t_now)
            i.initialized = True

        # ---- buffers (allocated once)
        vals = np.zeros(max(plan.n_values, 1))
        comps = [i.c for i in insts]
        getr = [i.b.get for i in insts]
        setr = [i.b.set for i in insts]
        dostep = [i.b.do_step for i in insts]
        fname = [i.b.names for i in insts]

        def mk_get(g):
            return (g.instance, getr[g.instance], comps[g.instance], _vr(g.vrs), len(g.vrs),
                    _ptr(vals, g.offset))

        def mk_set(st):
            buf = np.zeros(len(st.vrs))
            return (st.instance, setr[st.instance], comps[st.instance], _vr(st.vrs),
                    len(st.vrs), _ptr(buf), st.src, buf)

        levels = [([mk_get(g) for g in lv.gets], [mk_set(st) for st in lv.sets])
                  for lv in plan.levels]
        refresh = [(r.instance, [mk_get(g) for g in r.gets],
                    mk_set(r.set) if r.set is not None else None) for r in plan.gs_refresh]
        n_rec = len(plan.record_names)
        recbuf = np.zeros(n_rec)
        rgets = [(g.instance, getr[g.instance], comps[g.instance], _vr(g.vrs), len(g.vrs),
                  _ptr(recbuf, g.offset)) for g in plan.record]
        n_keep = plan.n_steps // record_every + 1
        out = np.empty((n_keep, n_rec))
        take = np.take

        def propagate(t):
            for gets, sets in levels:
                for k, fget, c, vr, n, p in gets:
                    s = fget(c, vr, n, p)
                    if s >= _STATUS_ERROR:
                        fail(k, fname[k]["get"], s, t)
                for k, fset, c, vr, n, p, src, buf in sets:
                    take(vals, src, out=buf)
                    s = fset(c, vr, n, p)
                    if s >= _STATUS_ERROR:
                        fail(k, fname[k]["set"], s, t)

        def record(t, row):
            for k, fget, c, vr, n, p in rgets:
                s = fget(c, vr, n, p)
                if s >= _STATUS_ERROR:
                    fail(k, fname[k]["get"], s, t)
            out[row] = recbuf

        # ---- initialization: propagate initial outputs in dependency order
        propagate(plan.start)
        record(plan.start, 0)
        for k, i in enumerate(insts):
            s = i.b.exit_initialization()
            if s >= _STATUS_ERROR:
                fail(k, i.b.names["exit"], s, plan.start)

        # ---- macro steps
        t0, h, n_steps = plan.start, plan.step, plan.n_steps
        order = [(k, dostep[k], comps[k]) for k in range(len(insts))]
        if clib is not None:
            pr = _program(plan)
            ops, vrpool, srcpool, tmp = pr.arrays()
            P = ctypes.c_void_p
            comp_a = (P * len(insts))(*[c if isinstance(c, int) else c.value for c in comps])
            get_a = (P * len(insts))(*[i.b.pointers[0] for i in insts])
            set_a = (P * len(insts))(*[i.b.pointers[1] for i in insts])
            do_a = (P * len(insts))(*[i.b.pointers[2] for i in insts])
            err = np.zeros(3, dtype=np.longlong)
            s = clib.cmaster_run(len(ops), ops.ctypes.data, vrpool.ctypes.data,
                                 srcpool.ctypes.data, vals.ctypes.data, tmp.ctypes.data,
                                 comp_a, get_a, set_a, do_a, t0, h, n_steps, record_every,
                                 n_rec, out.ctypes.data, err.ctypes.data,
                                 _ABORT.ctypes.data)
            if s == _CMASTER_ABORTED:
                raise KeyboardInterrupt(f"run {case_id} stopped at macro step {int(err[0])}")
            if s != 0:
                step, i_op = int(err[0]), int(err[1])
                row = pr.rows[i_op]
                t_fail = t0 + (step + row[3]) * h
                fail(row[1], pr.fn[i_op], int(err[2]), t_fail)
        elif plan.algorithm == "jacobi":
            for step in range(n_steps):
                t = t0 + step * h
                for k, fdo, c in order:
                    s = fdo(c, t, h, 1)
                    if s >= _STATUS_ERROR:
                        fail(k, fname[k]["step"], s, t)
                t1 = t0 + (step + 1) * h
                propagate(t1)
                if (step + 1) % record_every == 0:
                    record(t1, (step + 1) // record_every)
        else:
            gs = []
            for j, gets, st in refresh:
                gs.append((j, dostep[j], comps[j], gets, st))
            for step in range(n_steps):
                t = t0 + step * h
                t1 = t0 + (step + 1) * h
                for j, fdo, c, gets, st in gs:
                    for k, fget, cc, vr, n, p in gets:
                        s = fget(cc, vr, n, p)
                        if s >= _STATUS_ERROR:
                            fail(k, fname[k]["get"], s, t1)
                    if st is not None:
                        k, fset, cc, vr, n, p, src, buf = st
                        take(vals, src, out=buf)
                        s = fset(cc, vr, n, p)
                        if s >= _STATUS_ERROR:
                            fail(k, fname[k]["set"], s, t)
                    s = fdo(c, t, h, 1)
                    if s >= _STATUS_ERROR:
                        fail(j, fname[j]["step"], s, t)
                propagate(t1)
                if (step + 1) % record_every == 0:
                    record(t1, (step + 1) // record_every)
        time = np.arange(n_keep, dtype=np.float64)     # t_k = t0 + k h, exactly, in place
        time *= record_every
        time *= h
        time += t0
        return Result(plan, time, out)
    finally:
        _teardown(insts)


def _teardown(insts):
    """Terminate (unless failed) and free every instantiated FMU, whatever happened."""
    for i in insts:
        if not i.instantiated:
            continue
        try:
            if not i.failed and i.initialized:
                i.b.terminate()
        except Exception:  # noqa: BLE001 - terminate errors must not prevent freeing
            pass
        try:
            i.b.free_instance()
        except Exception:  # noqa: BLE001
            pass
        if i.fatal:
            try:
                i.b.drop_library()
            except Exception:  # noqa: BLE001
                pass
        _LOGS.pop(i.name, None)
