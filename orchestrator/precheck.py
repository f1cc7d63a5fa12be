"""Ask the FMUs themselves whether a case's parameters are acceptable, before anything is stepped.

The model description cannot say everything an FMU checks: an exclusive bound (a mass must be
> 0, the XML can only say ``min="0"``) or a relation between parameters (a motor's rotor radius
must exceed its stator radius) is checked by the FMU when the value is set or when it leaves
initialization mode. So validation instantiates every instance of every case once, sets the
case's parameters one by one, enters and exits initialization mode, then terminates and frees
it: an FMU that rejects something turns into a :class:`~orchestrator.errors.Problem` (exit
code 2, like every other bad input) naming the file, the key path, the value and the FMU's own
message, instead of a simulation failure halfway through a sweep.

An FMU that is not what it claims (no binary for this platform, a binary that does not load,
an instantiation that fails) is reported the same way, at the instance's ``fmu`` key, instead
of a traceback.

Nothing is stepped and nothing is written. Cost: one instantiation per instance and case
(fractions of a millisecond each with the FMU libraries loaded once per process).
"""
from __future__ import annotations

import os
from pathlib import Path

from . import fmiapi
from .errors import Problem
from .plan import Plan, model_info
from .scenario import fmu_key

_STATUS_ERROR = 2


_LOGS = fmiapi.LOGS


def _fmu_message(name: str, since: int) -> str:
    """The FMU's error lines logged for instance ``name`` after position ``since``."""
    lines = list(_LOGS.get(name, ()))[since:]
    errors = [ln for ln in lines if ln.startswith(("[Error]", "[Fatal]", "[Discard]"))]
    # "[Error] logStatusError: [body] fmi2SetReal: ..." -> "[body] fmi2SetReal: ..."
    # (FMI 3.0: "fmi3SetFloat64: ...")
    return "; ".join(ln.split(": ", 1)[-1] for ln in (errors or lines[-1:])) or "no message logged"


class _Probe:
    """One throw-away instance of a plan's instance ``k`` (FMI 2.0 or 3.0)."""

    def __init__(self, plan: Plan, k: int):
        from .master import _unzip
        self.spec = plan.instances[k]
        self.c = None
        self.ok = False
        self.initialized = False
        _LOGS.pop(self.spec.name, None)
        self.b = fmiapi.Binding(self.spec, _unzip(self.spec.fmu), logging_on=False)
        self.c = self.b.c
        self.ok = self.b.setup(plan.start, plan.stop) < _STATUS_ERROR

    def set(self, kind: str, vr: int, value) -> bool:
        self.ok = self.b.set_values(kind, [vr], [value]) < _STATUS_ERROR
        return self.ok

    def initialize(self) -> bool:
        if self.b.enter_initialization() >= _STATUS_ERROR:
            self.ok = False
            return False
        self.initialized = True
        self.ok = self.b.exit_initialization() < _STATUS_ERROR
        return self.ok

    def close(self):
        if self.c is None:
            return
        try:
            if self.ok and self.initialized:
                self.b.terminate()
        finally:
            self.b.free_instance()
            self.c = None
            _LOGS.pop(self.spec.name, None)


_PLATFORMS: dict = {}


def _binary_problem(spec) -> str | None:
    """Why the FMU's shared library for this platform cannot be used, else None."""
    import fmpy
    try:
        st = os.stat(spec.fmu)
        key = (spec.fmu, st.st_mtime_ns, st.st_size)
        if key not in _PLATFORMS:
            _PLATFORMS[key] = fmpy.supported_platforms(spec.fmu)
        platforms = _PLATFORMS[key]
    except Exception as e:  # noqa: BLE001 - a broken archive: say what fmpy says
        return f"cannot list the FMU's binaries ({e})"
    if fmpy.platform not in platforms:
        have = ", ".join(p for p in platforms if p != "c-code") or "none"
        return (f"{spec.model_identifier} has no binary for this platform ({fmpy.platform}; "
                f"binaries in the FMU: {have})")
    return None


def check_parameters(scen, plans) -> list:
    """Set each case's parameters in a throw-away instance of every FMU; collect refusals.

    Parameters
    ----------
    scen : Scenario
    plans : list of Plan
        One per case (from :func:`orchestrator.plan.resolve`).

    Returns
    -------
    list of Problem
        Empty when every FMU accepted its parameters and initialized.
    """
    found: dict = {}          # (path, message with {cases}) -> cases, in order of discovery
    # an instance probed with the same FMU, parameters and interval in an earlier case (bump40:
    # the road, motors and body of every case) gives the same answer: it is asked once
    memo: dict = {}           # probe key -> the found keys its probe added
    for plan in plans:
        for k, spec in enumerate(plan.instances):
            entries = []
            for kind, (vrs, vals) in (("real", plan.real_params[k]), ("int", plan.int_params[k]),
                                      ("bool", plan.bool_params[k])):
                entries += [(kind, int(vr), val.item()) for vr, val in zip(vrs, vals)]
            key = fmu_key(scen, plan.case, spec.name)
            mkey = (str(spec.fmu), spec.name, key, tuple(entries), plan.start, plan.stop)
            if mkey in memo:
                for fk in memo[mkey]:
                    found[fk].append(plan.case)
                continue
            touched = memo[mkey] = []

            def add(fk, case=plan.case, touched=touched):
                found.setdefault(fk, []).append(case)
                touched.append(fk)
            rejected = set()
            why = _binary_problem(spec)
            if why is None:
                try:
                    probe = _Probe(plan, k)
                except Exception as e:  # noqa: BLE001 - dlopen, missing symbol, NULL instance
                    from .master import _unzip
                    text = str(e).replace(str(_unzip(spec.fmu)).rstrip("/") + "/",
                                          f"{Path(spec.fmu).name}:")
                    why = f"{spec.model_identifier}'s binary cannot be used: {text}"
            if why is not None:
                add((key, f"{why} ({{cases}})"))
                continue
            names = {v.vr: v.name for v in model_info(spec.fmu).vars.values()
                     if v.causality == "parameter"}
            try:
                for kind, vr, val in entries:
                    n_log = len(_LOGS.get(spec.name, ()))
                    if probe.set(kind, vr, val):
                        continue
                    name = names.get(vr, f"vr {vr}")
                    path = f"parameters.{spec.name}.{name}"
                    add((path, f"'{spec.name}.{name}' = {val!r} ({{cases}}) rejected by "
                               f"{spec.model_identifier}: {_fmu_message(spec.name, n_log)}"))
                    rejected.add(vr)
                    # the instance is in its error state now: start a new one without this value
                    probe.close()
                    probe = _Probe(plan, k)     # loaded once already: cannot fail to load
                    for kind2, vr2, val2 in entries:
                        if vr2 == vr:
                            break
                        if vr2 not in rejected:
                            probe.set(kind2, vr2, val2)
                if rejected or not probe.ok:
                    continue
                n_log = len(_LOGS.get(spec.name, ()))
                if not probe.initialize():
                    path = f"parameters.{spec.name}"
                    add((path, f"{spec.model_identifier} rejected the parameter "
                               f"combination ({{cases}}) at initialization: "
                               f"{_fmu_message(spec.name, n_log)}"))
            finally:
                probe.close()
    return [Problem(scen.origin(path), path,
                    msg.replace("{cases}", ("case " if len(cases) == 1 else "cases ")
                                + ", ".join(cases)))
            for (path, msg), cases in found.items()]
