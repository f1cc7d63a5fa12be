"""Resolve a Scenario against the FMUs' model descriptions into Plans.

This is the one place where variable names become value references. A :class:`Plan` is plain
data (tuples of small integer/float numpy arrays and offsets) so that a compiled master loop
can consume it as well as :mod:`orchestrator.master`.

Ordering
--------
The variable graph has an edge ``src_output -> dst_input`` for each connection and an edge
``input -> output`` inside an FMU for each direct-feedthrough dependency declared in
``<ModelStructure><Outputs>`` (a missing ``dependencies`` attribute means "depends on every
input", as FMI 2.0 specifies). Each connected output gets a *level*: 0 if it depends on no
connected input, else one more than the highest level of the outputs driving the inputs it
depends on. A cycle in this graph is an algebraic loop that cannot be ordered and is reported.
Propagation runs level by level: one ``fmi2GetReal`` per source FMU for the outputs of that
level, then one ``fmi2SetReal`` per destination FMU for the inputs they drive.
"""
from __future__ import annotations

import difflib
import re
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
from fmpy import read_model_description

from models.units import convert, mismatch

from . import size as _size
from .errors import Problem, ScenarioError
from .scenario import ParamValue, Ref, Scenario, _display, _is_file, load_unchecked

_ELEM_RE = re.compile(r"^([A-Za-z_][A-Za-z0-9_]*)\[([0-9, ]+)\]$")
#: FMI 3.0 type names -> the FMI 2.0 names the resolver (and the SSP export) work with
_FMI3_TYPES = {"Float64": "Real", "Int32": "Integer"}


# ----------------------------------------------------------------------------- model info
@dataclass
class VarInfo:
    """What the orchestrator needs to know about one scalar FMI variable.

    ``type`` is ``Real``, ``Integer`` or ``Boolean`` for both FMI versions (FMI 3.0 ``Float64``
    and ``Int32`` are named as in FMI 2.0); other FMI 3.0 types keep their own name.
    """

    name: str
    vr: int
    type: str
    causality: str
    variability: str
    unit: str | None
    min: float | None
    max: float | None
    start: object
    depends_on: tuple | None = None   # outputs only: input names (None = all inputs)


class ModelInfo:
    """A parsed model description (cached per FMU file).

    Parameters
    ----------
    path : Path
        The ``.fmu`` file.
    """

    def __init__(self, path: Path):
        self.path = Path(path)
        md = read_model_description(str(self.path), validate=False)
        self.md = md
        self.guid = md.guid          # FMI 3.0: the instantiationToken
        self.fmi_version = 3 if str(md.fmiVersion).startswith("3") else 2
        if md.coSimulation is None:
            raise ValueError("the FMU does not support Co-Simulation")
        self.model_identifier = md.coSimulation.modelIdentifier
        self.log_categories = tuple(c.name if hasattr(c, "name") else str(c)
                                    for c in (md.logCategories or []))
        self.vars: dict = {}
        for v in md.modelVariables:
            unit = v.unit
            if unit is None and v.declaredType is not None:
                unit = getattr(v.declaredType, "unit", None)
            self.vars[v.name] = VarInfo(
                name=v.name, vr=int(v.valueReference), type=_FMI3_TYPES.get(v.type, v.type),
                causality=v.causality,
                variability=v.variability, unit=unit,
                min=float(v.min) if v.min not in (None, "") else None,
                max=float(v.max) if v.max not in (None, "") else None, start=v.start)
        inputs = tuple(n for n, v in self.vars.items() if v.causality == "input")
        for u in md.outputs:
            vi = self.vars[u.variable.name]
            vi.depends_on = (inputs if u.dependencies is None
                             else tuple(d.name for d in u.dependencies))
        for vi in self.vars.values():
            if vi.causality == "output" and vi.depends_on is None:
                vi.depends_on = inputs   # not listed in ModelStructure: assume feedthrough
        self.units = {u.name: u for u in (md.unitDefinitions or [])}
        self._unit_table = None

    def elements(self, base: str) -> list:
        """Element names of an array variable ``base`` (``x`` -> ``x[1]``.. in index order)."""
        out = []
        for n in self.vars:
            m = _ELEM_RE.match(n)
            if m and m.group(1) == base:
                out.append((tuple(int(i) for i in m.group(2).split(",")), n))
        return [n for _, n in sorted(out)]

    def scalars(self, name: str) -> list:
        """Scalar names of ``name``: itself, or the elements of an array base name (``[]``
        when it is neither)."""
        return [name] if name in self.vars else self.elements(name)

    def closest(self, name: str) -> str:
        """``" (did you mean 'x'?)"`` for the nearest variable name, or ``""``."""
        bases = set(self.vars) | {_ELEM_RE.match(n).group(1) for n in self.vars
                                  if _ELEM_RE.match(n)}
        m = difflib.get_close_matches(name, sorted(bases), n=1, cutoff=0.5)
        return f" (did you mean '{m[0]}'?)" if m else ""

    def to_si(self, var: VarInfo, value: float, unit: str | None):
        """Convert ``value`` written in ``unit`` to the variable's unit.

        Uses the variable's ``<Unit>`` and its ``<DisplayUnit>`` elements
        (FMI 2.0: ``display = factor * value + offset``), or another declared unit with the
        same base-unit exponents (the rule of :func:`models.units.convert`).

        Returns
        -------
        float or None
            ``None`` when the unit is not known for this variable.
        """
        return convert(value, unit, var.unit, self.unit_table)

    def unit_mismatch(self, var: VarInfo, other: "ModelInfo", ovar: VarInfo) -> str | None:
        """Why a connection from ``var`` (of this model) to ``ovar`` (of ``other``) joins
        incompatible units, or ``None`` (the rule of :func:`models.units.mismatch`)."""
        return mismatch(var.unit, self.unit_table, ovar.unit, other.unit_table)

    def unit_choices(self, var: VarInfo) -> str:
        u = self.unit_table.get(var.unit) if var.unit else None
        names = [var.unit or "(none)"] + ([d["name"] for d in u["display"]] if u else [])
        return ", ".join(names)

    @property
    def unit_table(self) -> dict:
        """The ``<UnitDefinitions>`` as a :func:`models.units.load_units` table."""
        if self._unit_table is None:
            exps = ("kg", "m", "s", "A", "K", "mol", "cd", "rad")
            t = {}
            for name, u in self.units.items():
                bu = u.baseUnit
                t[name] = {
                    "base": None if bu is None else {e: int(getattr(bu, e, 0) or 0) for e in exps},
                    "factor": 1.0 if bu is None else float(bu.factor),
                    "offset": 0.0 if bu is None else float(bu.offset),
                    "display": [{"name": d.name, "factor": float(d.factor or 1.0),
                                 "offset": float(d.offset or 0.0)} for d in u.displayUnits]}
            self._unit_table = t
        return self._unit_table


_MODEL_CACHE: dict = {}


def model_info(path) -> ModelInfo:
    """Parsed model description of ``path`` (cached by path and modification time)."""
    p = Path(path).resolve()
    key = (str(p), p.stat().st_mtime_ns, p.stat().st_size)
    if key not in _MODEL_CACHE:
        _MODEL_CACHE[key] = ModelInfo(p)
    return _MODEL_CACHE[key]


def scalar_connections(scen, infos: dict):
    """Every connection of ``scen`` element by element, for a validated scenario.

    Parameters
    ----------
    scen : Scenario
    infos : dict
        ``{instance: ModelInfo}``; connections of other instances are left out, as are those
        whose ends do not expand to the same number of elements (validation reports them).

    Yields
    ------
    (str, str, str, str, Connection)
        Source instance and scalar, destination instance and scalar (``x[2]``), and the
        connection they come from.
    """
    for c in scen.connections:
        si, di = infos.get(c.src.instance), infos.get(c.dst.instance)
        if si is None or di is None:
            continue
        sn, dn = si.scalars(c.src.variable), di.scalars(c.dst.variable)
        if len(sn) == len(dn):
            for a, b in zip(sn, dn):
                yield c.src.instance, a, c.dst.instance, b, c


# ----------------------------------------------------------------------------- plan
@dataclass(frozen=True)
class Instance:
    """One FMU instance of a plan."""

    name: str
    fmu: str            # absolute path of the .fmu
    guid: str
    model_identifier: str
    log_categories: tuple
    fmi_version: int = 2   # 2 or 3: which API the master calls (orchestrator/fmiapi.py)


@dataclass(frozen=True)
class Get:
    """``fmi2GetReal(instance, vrs) -> buffer[offset : offset + len(vrs)]``."""

    instance: int
    vrs: np.ndarray      # uint32
    offset: int


@dataclass(frozen=True)
class Set:
    """``fmi2SetReal(instance, vrs, values[src])`` with ``src`` indices into the value buffer."""

    instance: int
    vrs: np.ndarray      # uint32
    src: np.ndarray      # intp, indices into the exchange buffer


@dataclass(frozen=True)
class Level:
    """One propagation level: the gets of outputs of this level, then the sets they drive."""

    gets: tuple
    sets: tuple


@dataclass(frozen=True)
class Refresh:
    """Gauss-Seidel: before ``instance`` steps, get its already-stepped sources, set its inputs."""

    instance: int
    gets: tuple
    set: Set | None


@dataclass(frozen=True)
class Plan:
    """Everything the master needs, by value reference; no names in the loop.

    Attributes
    ----------
    scenario, case : str
    label : str
        Case label (legend).
    sweep_value : float or None
        The sweep value (as written, in the sweep's unit) of this run.
    instances : tuple of Instance
    real_params, int_params, bool_params : tuple of (vrs, values) per instance
    n_values : int
        Size of the exchange buffer (one slot per connected output).
    value_names : tuple of str
        ``instance.variable`` of each slot (diagnostics only).
    levels : tuple of Level
        Propagation in dependency order.
    gs_order : tuple of int
        Gauss-Seidel stepping order (instance indices).
    gs_refresh : tuple of Refresh
        Input refresh before each Gauss-Seidel step (same order as ``gs_order``).
    record : tuple of Get
        Recorded variables, one get per instance, into the record row.
    record_names : tuple of str
    record_units : tuple of str
    start, step : float
    n_steps : int
    algorithm : str
    """

    scenario: str
    case: str
    label: str
    sweep_value: float | None
    instances: tuple
    real_params: tuple
    int_params: tuple
    bool_params: tuple
    n_values: int
    value_names: tuple
    levels: tuple
    gs_order: tuple
    gs_refresh: tuple
    record: tuple
    record_names: tuple
    record_units: tuple
    start: float
    step: float
    n_steps: int
    algorithm: str

    @property
    def stop(self) -> float:
        """``start + n_steps * step``."""
        return self.start + self.n_steps * self.step

    @property
    def run_id(self) -> str:
        """``case`` or ``case@value`` for sweep points."""
        return self.case if self.sweep_value is None else f"{self.case}@{self.sweep_value:g}"


# ----------------------------------------------------------------------------- resolution
def _pack(p, dtype):
    """``([vr], [value])`` -> (uint32 vrs, values); later duplicates win (sweep values override
    case values)."""
    d = dict(zip(p[0], p[1]))
    return (np.array(list(d.keys()), dtype=np.uint32), np.array(list(d.values()), dtype=dtype))


class _Resolver:
    def __init__(self, scen: Scenario, problems: list):
        self.s = scen
        self.problems = problems

    def add(self, path, msg):
        p = Problem(self.s.origin(path), path, msg)
        if p not in self.problems:
            self.problems.append(p)

    def expand(self, infos, ref: Ref, path: str):
        """Scalar variable names for a reference (array base names expand)."""
        info = infos.get(ref.instance)
        if info is None:
            return None
        el = info.scalars(ref.variable)
        if el:
            return el
        self.add(path, f"'{ref}': {Path(info.path).name} has no variable '{ref.variable}'"
                 f"{info.closest(ref.variable)}")
        return None

    def case(self, case, sweep_value=None):
        s = self.s
        nprob = len(self.problems)
        infos: dict = {}
        names = list(case.instances)
        for iname, fmu in case.instances.items():
            if not _is_file(fmu):
                continue    # reported by the loader
            try:
                infos[iname] = model_info(fmu)
            except Exception as e:  # noqa: BLE001 - any parse failure is a user error here
                self.add(f"instances.{iname}.fmu", f"cannot read the model description of "
                         f"'{_display(fmu)}': {e}")
        idx = {n: i for i, n in enumerate(names)}

        def known(ref, path):
            if ref.instance not in case.instances:
                m = difflib.get_close_matches(ref.instance, names, n=1, cutoff=0.5)
                hint = f" (did you mean '{m[0]}'?)" if m else ""
                self.add(path, f"'{ref}': unknown instance '{ref.instance}'{hint}")
                return False
            return ref.instance in infos

        real_p, int_p, bool_p = self.params(case, sweep_value, infos, idx, known)
        # ---- connections
        conns = []   # (src_inst, src_var, dst_inst, dst_var, path)
        for c in s.connections:
            ok = known(c.src, c.path) & known(c.dst, c.path)
            if not ok:
                continue
            sn = self.expand(infos, c.src, c.path)
            dn = self.expand(infos, c.dst, c.path)
            if sn is None or dn is None:
                continue
            if len(sn) != len(dn):
                self.add(c.path, f"'{c.src} -> {c.dst}': {len(sn)} source element(s) but "
                         f"{len(dn)} destination element(s)")
                continue
            for a, b in zip(sn, dn):
                conns.append((c.src.instance, a, c.dst.instance, b, c.path))
        driven: dict = {}
        good = []
        for si, sv, di, dv, path in conns:
            a, b = infos[si].vars[sv], infos[di].vars[dv]
            text = f"'{si}.{sv} -> {di}.{dv}'"
            bad = False
            if a.causality != "output":
                self.add(path, f"{text}: source '{si}.{sv}' is not an output (causality "
                         f"'{a.causality}')")
                bad = True
            if b.causality != "input":
                self.add(path, f"{text}: destination '{di}.{dv}' is not an input (causality "
                         f"'{b.causality}')")
                bad = True
            if not bad and a.type != b.type:
                self.add(path, f"{text}: type mismatch, source is {a.type}, destination is "
                         f"{b.type}")
                bad = True
            elif not bad and a.type != "Real":
                self.add(path, f"{text}: only Real connections are supported, got {a.type}")
                bad = True
            elif not bad and (why := infos[si].unit_mismatch(a, infos[di], b)):
                self.add(path, f"{text}: unit mismatch, source is {a.unit}, destination is {b.unit} ({why})")
                bad = True
            key = (di, dv)
            if key in driven:
                self.add(path, f"{text}: input '{di}.{dv}' is already driven by "
                         f"'{driven[key][0]}' ({driven[key][1]}); an input takes one source")
                bad = True
            else:
                driven[key] = (f"{si}.{sv}", path)
            if not bad:
                good.append((si, sv, di, dv, path))
        # ---- record
        rec = []
        for r in s.record:
            if not known(r, r.path):
                continue
            ns = self.expand(infos, r, r.path)
            for n in ns or ():
                vi = infos[r.instance].vars[n]
                if vi.type != "Real":
                    self.add(r.path, f"'{r.instance}.{n}' is {vi.type}; only Real variables "
                             "can be recorded")
                else:
                    rec.append((r.instance, n))
        if len(self.problems) > nprob or len(infos) < len(names):
            return None
        levels_ok = self._order(good, infos)
        if levels_ok is None:
            return None
        return self._build(case, sweep_value, names, idx, infos, real_p, int_p, bool_p, good,
                           levels_ok, rec)

    def params(self, case, sweep_value, infos, idx, known):
        """Parameter values of a case (and sweep value), checked; problems are added.

        Returns
        -------
        real_p, int_p, bool_p : list of ([vr], [value]) per instance
        """
        s = self.s
        names = list(case.instances)
        real_p = [([], []) for _ in names]
        int_p = [([], []) for _ in names]
        bool_p = [([], []) for _ in names]
        for iname, vals in case.parameters.items():
            if iname not in infos:
                continue
            info = infos[iname]
            for var, pv in vals.items():
                self._param(info, iname, var, pv, real_p[idx[iname]], int_p[idx[iname]],
                            bool_p[idx[iname]])
        # ---- sweep
        if s.sweep is not None:
            for r in s.sweep.targets:
                if not known(r, r.path):
                    continue
                info = infos[r.instance]
                vi = info.vars.get(r.variable)
                if vi is None:
                    self.add(r.path, f"unknown sweep target '{r}': {Path(info.path).name} has "
                             f"no variable '{r.variable}'{info.closest(r.variable)}")
                    continue
                vals = [sweep_value] if sweep_value is not None else list(s.sweep.values)
                bad = []
                vary = next((e for e in s.sweep.vary if e.ref is r), None)
                for v in vals:
                    pv = (ParamValue(v, s.sweep.unit, r.path) if vary is None
                          else self._vary_value(case, info, vi, vary, int(v)))
                    if isinstance(pv, str):
                        bad.append((v, pv))
                        continue
                    k = idx[r.instance]
                    sinks = ((real_p[k], int_p[k], bool_p[k]) if sweep_value is not None
                             else (([], []), ([], []), ([], [])))
                    ok = self._param(info, r.instance, r.variable, pv, *sinks, report=False)
                    if ok is not True:
                        bad.append((v, ok))
                if bad:
                    self.add(r.path, f"sweep target '{r}': {bad[0][1]}" +
                             (f" (and {len(bad) - 1} more sweep values)" if len(bad) > 1 else ""))
        return real_p, int_p, bool_p

    @staticmethod
    def _vary_value(case, info, vi, vary, k):
        """ParamValue of a list / random sweep target at sample ``k`` (or a problem text).

        ``relative`` values multiply the nominal value: the case's parameter value (converted
        to SI), else the FMU's start value.
        """
        raw = vary.values[k]
        if not vary.relative:
            return ParamValue(raw, vary.unit, vary.ref.path)
        if vi.type != "Real":
            return f"relative variations need a Real parameter, '{vary.ref}' is {vi.type}"
        given = case.parameters.get(vary.ref.instance, {}).get(vary.ref.variable)
        if given is not None and not isinstance(given.value, (bool, list)):
            nominal = info.to_si(vi, float(given.value), given.unit)
        else:
            try:
                nominal = float(vi.start)
            except (TypeError, ValueError):
                nominal = None
        if nominal is None:
            return f"no nominal value for the relative variation of '{vary.ref}'"
        return ParamValue(nominal * raw, None, vary.ref.path)

    def _param(self, info, iname, var, pv, rp, ip, bp, report=True):
        """Check and store one parameter value; return True or the problem text."""
        fail = (lambda m: (self.add(pv.path, m) if report else None) or m)
        where = f"'{iname}.{var}'" + (f" (from {pv.source})" if pv.source != "scenario" else "")
        vi = info.vars.get(var)
        if vi is None and isinstance(pv.value, list):
            el = info.elements(var)
            flat = list(np.ravel(np.asarray(pv.value, dtype=object)))
            if not el:
                return fail(f"{where}: {Path(info.path).name} has no variable '{var}'"
                            f"{info.closest(var)}")
            if len(flat) != len(el):
                return fail(f"{where}: {len(flat)} values given for {len(el)} elements")
            res = True
            for n, v in zip(el, flat):
                r = self._param(info, iname, n, ParamValue(v, pv.unit, pv.path, pv.source),
                                rp, ip, bp, report)
                res = res if r is True else r
            return res
        if vi is None:
            return fail(f"{where}: {Path(info.path).name} has no variable '{var}'"
                        f"{info.closest(var)}")
        if vi.causality != "parameter":
            return fail(f"{where} is not a parameter (causality '{vi.causality}'); only "
                        "parameters can be set")
        v = pv.value
        if isinstance(v, list):
            return fail(f"{where} is a scalar, got a list {v!r}")
        if vi.type == "Boolean":
            if not isinstance(v, bool):
                return fail(f"{where} is Boolean, got {v!r} (expected true or false)")
            bp[0].append(vi.vr)
            bp[1].append(int(v))
            return True
        if isinstance(v, bool):
            return fail(f"{where} is {vi.type}, got the boolean {v!r}")
        if vi.type == "Integer":
            if not isinstance(v, int) and not float(v).is_integer():
                return fail(f"{where} is Integer, got {v!r}")
        elif vi.type != "Real":
            return fail(f"{where} has type {vi.type}, which cannot be set from a scenario")
        si = info.to_si(vi, float(v), pv.unit)
        if si is None:
            return fail(f"{where}: unit '{pv.unit}' is not known for this variable (declared "
                        f"unit and display units: {info.unit_choices(vi)})")
        shown = f"{v!r}" + (f" {pv.unit} (= {si!r} {vi.unit})" if pv.unit and pv.unit != vi.unit
                            else (f" {vi.unit}" if vi.unit else ""))
        if vi.min is not None and si < vi.min:
            return fail(f"{where} = {shown} is below its declared minimum {vi.min!r}")
        if vi.max is not None and si > vi.max:
            return fail(f"{where} = {shown} is above its declared maximum {vi.max!r}")
        if vi.type == "Integer":
            if not -2**31 <= si <= 2**31 - 1:
                return fail(f"{where} = {shown} is outside the range of an FMI 2.0 Integer "
                            f"(32 bits, [{-2**31}, {2**31 - 1}])")
            ip[0].append(vi.vr)
            ip[1].append(int(si))
        else:
            rp[0].append(vi.vr)
            rp[1].append(si)
        return True

    def _order(self, conns, infos):
        """Levels of connected outputs; report a cycle of direct-feedthrough dependencies."""
        src_of = {(di, dv): (si, sv) for si, sv, di, dv, _ in conns}
        outputs = sorted({(si, sv) for si, sv, _, _, _ in conns})
        # each connected output depends on the outputs driving its feedthrough inputs
        deps = {}
        for o in outputs:
            vi = infos[o[0]].vars[o[1]]
            deps[o] = [(src_of[(o[0], i)], i) for i in (vi.depends_on or ())
                       if (o[0], i) in src_of]
        level: dict = {}
        state: dict = {}
        cycle = []

        def visit(o, stack):
            st = state.get(o)
            if st == 2:
                return True
            if st == 1:
                k = stack.index(o)
                cycle.extend(stack[k:] + [o])
                return False
            state[o] = 1
            stack.append(o)
            lv = 0
            for src, _inp in deps[o]:
                if src not in deps:   # source not connected anywhere (cannot happen)
                    continue
                if not visit(src, stack):
                    return False
                lv = max(lv, level[src] + 1)
            stack.pop()
            state[o] = 2
            level[o] = lv
            return True

        for o in outputs:
            if not visit(o, []):
                # describe the loop with the inputs in between
                cyc = list(reversed(cycle))   # source -> ... order
                parts = []
                for a, b in zip(cyc, cyc[1:]):
                    inp = next(i for s_, i in deps[b] if s_ == a)
                    parts.append(f"{a[0]}.{a[1]} -> {b[0]}.{inp}")
                chain = ", ".join(parts)
                path = next((p for si, sv, di, dv, p in conns
                             if (si, sv) == cyc[0]), "connections")
                self.add(path, "algebraic loop: a cycle of direct-feedthrough dependencies "
                         f"cannot be ordered: {chain} (each output depends directly on the "
                         "input that precedes it in the loop)")
                return None
        return level

    def _build(self, case, sweep_value, names, idx, infos, real_p, int_p, bool_p, conns,
               level, rec):
        s = self.s
        instances = tuple(Instance(n, str(Path(case.instances[n]).resolve()), infos[n].guid,
                                   infos[n].model_identifier, infos[n].log_categories,
                                   infos[n].fmi_version)
                          for n in names)

        pack = _pack
        outputs = sorted({(si, sv) for si, sv, _, _, _ in conns},
                         key=lambda o: (level[o], idx[o[0]], infos[o[0]].vars[o[1]].vr))
        slot: dict = {}
        gets_by_level: dict = {}
        for o in outputs:
            gets_by_level.setdefault(level[o], {}).setdefault(o[0], []).append(o)
        off = 0
        levels = []
        for lv in sorted(gets_by_level):
            gets = []
            for iname in sorted(gets_by_level[lv], key=lambda n: idx[n]):
                outs = gets_by_level[lv][iname]
                vrs = np.array([infos[iname].vars[o[1]].vr for o in outs], dtype=np.uint32)
                gets.append(Get(idx[iname], vrs, off))
                for o in outs:
                    slot[o] = off
                    off += 1
            sets_by_dst: dict = {}
            for si, sv, di, dv, _ in conns:
                if level[(si, sv)] == lv:
                    sets_by_dst.setdefault(di, []).append((infos[di].vars[dv].vr, slot[(si, sv)]))
            sets = []
            for di in sorted(sets_by_dst, key=lambda n: idx[n]):
                items = sorted(sets_by_dst[di])
                sets.append(Set(idx[di], np.array([a for a, _ in items], dtype=np.uint32),
                                np.array([b for _, b in items], dtype=np.intp)))
            levels.append(Level(tuple(gets), tuple(sets)))
        value_names = tuple(f"{o[0]}.{o[1]}" for o in sorted(slot, key=slot.get))

        gs_order = self._gs_order(names, idx, infos, conns)
        pos = {i: k for k, i in enumerate(gs_order)}
        refresh = []
        for j in gs_order:
            by_src: dict = {}
            items = []
            for si, sv, di, dv, _ in conns:
                if idx[di] == j and pos[idx[si]] < pos[j]:
                    by_src.setdefault(si, []).append((si, sv))
                    items.append((infos[di].vars[dv].vr, slot[(si, sv)]))
            gets = []
            for si in sorted(by_src, key=lambda n: idx[n]):
                outs = sorted(set(by_src[si]), key=lambda o: slot[o])
                # contiguous slots are not guaranteed: one get per output run
                run = []
                for o in outs:
                    if run and slot[o] != slot[run[-1]] + 1:
                        gets.append(Get(idx[si], np.array([infos[si].vars[x[1]].vr for x in run],
                                                          dtype=np.uint32), slot[run[0]]))
                        run = []
                    run.append(o)
                if run:
                    gets.append(Get(idx[si], np.array([infos[si].vars[x[1]].vr for x in run],
                                                      dtype=np.uint32), slot[run[0]]))
            items.sort()
            st = (Set(j, np.array([a for a, _ in items], dtype=np.uint32),
                      np.array([b for _, b in items], dtype=np.intp)) if items else None)
            refresh.append(Refresh(j, tuple(gets), st))

        rec_by_inst: dict = {}
        for k, (iname, n) in enumerate(rec):
            rec_by_inst.setdefault(iname, []).append((k, n))
        rgets = []
        order_names = []
        off = 0
        for iname in sorted(rec_by_inst, key=lambda n: idx[n]):
            items = rec_by_inst[iname]
            rgets.append(Get(idx[iname], np.array([infos[iname].vars[n].vr for _, n in items],
                                                  dtype=np.uint32), off))
            off += len(items)
            order_names += [(iname, n) for _, n in items]
        return Plan(
            scenario=s.name, case=case.name, label=case.label, sweep_value=sweep_value,
            instances=instances,
            real_params=tuple(pack(p, np.float64) for p in real_p),
            int_params=tuple(pack(p, np.int32) for p in int_p),
            bool_params=tuple(pack(p, np.int32) for p in bool_p),
            n_values=len(slot), value_names=value_names, levels=tuple(levels),
            gs_order=tuple(gs_order), gs_refresh=tuple(refresh), record=tuple(rgets),
            record_names=tuple(f"{i}.{n}" for i, n in order_names),
            record_units=tuple(infos[i].vars[n].unit or "" for i, n in order_names),
            start=s.start, step=s.step, n_steps=s.n_steps, algorithm=s.algorithm)

    @staticmethod
    def _gs_order(names, idx, infos, conns):
        """Gauss-Seidel order: topological on the FMU graph, upstream first.

        An edge A -> B exists for each connection from A to B. Cycles between FMUs are broken
        by dropping edges whose every connection comes from an output without direct
        feedthrough (e.g. the body state x -> controller); remaining ties (or cycles) fall
        back to the order of declaration.
        """
        n = len(names)
        strong = set()
        weak = set()
        for si, sv, di, dv, _ in conns:
            a, b = idx[si], idx[di]
            if a == b:
                continue
            if infos[si].vars[sv].depends_on:
                strong.add((a, b))
            else:
                weak.add((a, b))
        weak -= strong

        def topo(edges):
            indeg = [0] * n
            succ = [[] for _ in range(n)]
            for a, b in edges:
                indeg[b] += 1
                succ[a].append(b)
            ready = sorted(i for i in range(n) if indeg[i] == 0)
            out = []
            while ready:
                i = ready.pop(0)
                out.append(i)
                for b in succ[i]:
                    indeg[b] -= 1
                    if indeg[b] == 0:
                        ready.append(b)
                        ready.sort()
            return out if len(out) == n else None

        order = topo(strong | weak)
        if order is None:
            order = topo(strong)
        if order is None:
            order = list(range(n))
        return order


def resolve(scen: Scenario, problems=None, sweep_value=None, case=None):
    """Resolve every case of a scenario into Plans (no FMU is loaded or stepped).

    Parameters
    ----------
    scen : Scenario
    problems : list, optional
        Problems found so far (e.g. by the loader); new ones are appended.
    sweep_value : float, optional
        Resolve for this one sweep value (default: check all sweep values, build the plan
        with the first one).
    case : str, optional
        Only this case.

    Returns
    -------
    list of Plan
        One per case (empty if any problem was found).

    Raises
    ------
    ScenarioError
        With every problem (the loader's and the resolver's).
    """
    problems = [] if problems is None else problems
    r = _Resolver(scen, problems)
    plans = []
    for c in scen.cases:
        if case is not None and c.name != case:
            continue
        p = r.case(c, sweep_value)
        if p is not None:
            plans.append(p)
    if problems:
        raise ScenarioError(problems)
    return plans


def sweep_plans(scen: Scenario, plan: Plan) -> list:
    """One plan per sweep value for a case plan (parameters re-resolved for each value).

    Parameters
    ----------
    scen : Scenario
    plan : Plan
        A case plan from :func:`resolve`.

    Returns
    -------
    list of Plan
    """
    if scen.sweep is None:
        return [plan]
    values = list(scen.sweep.values)
    (first,) = resolve(scen, sweep_value=values[0], case=plan.case)
    out = [replace(first, sweep_value=values[0])]
    # everything but the parameter values is the same for every sweep value: re-resolve only
    # the parameters (same checks, same precedence) and reuse the rest of the plan
    case = scen.case(plan.case)
    problems: list = []
    r = _Resolver(scen, problems)
    infos = {n: model_info(f) for n, f in case.instances.items()}
    idx = {n: i for i, n in enumerate(case.instances)}
    for v in values[1:]:
        real_p, int_p, bool_p = r.params(case, v, infos, idx, lambda ref, path: True)
        if problems:
            raise ScenarioError(problems)
        out.append(replace(first, sweep_value=v,
                           real_params=tuple(_pack(x, np.float64) for x in real_p),
                           int_params=tuple(_pack(x, np.int32) for x in int_p),
                           bool_params=tuple(_pack(x, np.int32) for x in bool_p)))
    return out


def validate(path, out_dir=None, budget=None):
    """Load, check and resolve a scenario; collect every problem.

    Parameters
    ----------
    path : str or Path
    out_dir : str or Path, optional
    budget : orchestrator.size.Budget, optional
        Size limits and the run options that change the estimate (default limits).

    Returns
    -------
    scenario : Scenario
    plans : list of Plan
        One per case.

    Raises
    ------
    ScenarioError
        Every problem found, from YAML syntax to algebraic loops, limits that match no
        recorded variable and a recording too large for the memory limit.
    """
    budget = budget or _size.Budget()
    scen, problems = load_unchecked(path, out_dir, budget)
    if scen is None:
        raise ScenarioError(problems)
    plans = resolve(scen, problems)
    problems = unmatched(scen, plans) + _size.memory(scen, plans, budget)
    if problems:
        raise ScenarioError(problems)
    return scen, plans


def unmatched(scen, plans) -> list:
    """Checks that need the resolved plans and the model descriptions.

    - a limit whose variable matches no recorded column of a case (a limit on an element of an
      array recorded as a whole, ``ctrl.u_unsat[3]`` with ``ctrl.u_unsat`` in ``record``, is not
      re-resolved by the plan; this catches an element that does not exist);
    - option choices that no case selects (the selected ones are checked as case parameters
      by the plan): each variable must be a parameter of the instance's FMU.

    Parameters
    ----------
    scen : Scenario
    plans : list of Plan

    Returns
    -------
    list of Problem
    """
    out = []
    for lim in getattr(scen, "limits", ()):
        for p in plans:
            if not any(n == lim.variable or n.startswith(lim.variable + "[")
                       for n in p.record_names):
                out.append(Problem(scen.origin(lim.path), lim.path,
                                   f"'{lim.variable}' matches no recorded variable of case "
                                   f"'{p.case}' (recorded: {', '.join(p.record_names)})"))
                break
    out += _unselected_options(scen)
    return out


def _unselected_options(scen) -> list:
    out = []
    if not getattr(scen, "options", None) or not scen.cases:
        return out
    fmus = dict(scen.cases[0].instances)
    for opt, choices in scen.options.items():
        for choice, vals in choices.items():
            for inst, vs in vals.items():
                if inst not in fmus:
                    continue            # reported by the loader
                try:
                    info = model_info(fmus[inst])
                except Exception:  # noqa: BLE001 - reported by the plan
                    continue
                for var, pv in vs.items():
                    vi = info.vars.get(var)
                    if vi is None and info.elements(var):
                        vi = info.vars[info.elements(var)[0]]     # an array: its elements
                    if vi is None:
                        out.append(Problem(scen.origin(pv.path), pv.path,
                                           f"'{inst}.{var}': {Path(info.path).name} has no "
                                           f"variable '{var}'{info.closest(var)}"))
                    elif vi is not None and vi.causality != "parameter":
                        out.append(Problem(scen.origin(pv.path), pv.path,
                                           f"'{inst}.{var}' is not a parameter (causality "
                                           f"'{vi.causality}')"))
    # the selected ones are reported by the plan as well: keep one message per path
    seen, uniq = set(), []
    for p in out:
        if p.path not in seen:
            seen.add(p.path)
            uniq.append(p)
    return uniq


def case_plan(scen, plans, case=None):
    """The plan of ``case`` (``--case NAME`` of export-ssp and diagram).

    Parameters
    ----------
    scen : Scenario
    plans : list of Plan
        One per case (:func:`validate`).
    case : str, optional
        Required when the scenario has more than one case.

    Returns
    -------
    Plan

    Raises
    ------
    ScenarioError
        No case given for a scenario with several, or an unknown case (with the closest name).
    """
    f = str(scen.path)
    names = [p.case for p in plans]
    if case is None:
        if len(plans) > 1:
            raise ScenarioError([Problem(f, "cases", f"the scenario has {len(plans)} cases "
                                         f"({', '.join(names)}); choose one with --case NAME")])
        return plans[0]
    if case not in names:
        m = difflib.get_close_matches(case, names, n=1, cutoff=0.5)
        hint = f" (did you mean '{m[0]}'?)" if m else ""
        raise ScenarioError([Problem(f, "--case", f"no case '{case}'{hint}; cases: "
                                     f"{', '.join(names)}")])
    return next(p for p in plans if p.case == case)
