"""Scenario files: load, merge (``extends``), check the structure, build an immutable Scenario.

The format is documented key by key in ``docs/scenario-format.md``. This module checks
everything that can be checked without the FMUs' model descriptions (keys, types, numbers,
connection syntax, experiment times, files that must exist); :mod:`orchestrator.plan` checks
names, causalities, types, ranges, units and the dependency graph against the model
descriptions. Both collect every problem and raise one :class:`~orchestrator.errors.ScenarioError`.
"""
from __future__ import annotations

import difflib
import json
import math
import os
import re
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Any

import yaml

from models.yamlsafe import Loader as _Loader   # SafeLoader + YAML 1.2 floats (1e-4)

from . import designcheck as _dc
from . import limits as _lim
from .errors import Problem, ScenarioError

ALGORITHMS = ("gauss-seidel", "jacobi")

# ----------------------------------------------------------------------------- schema
# Each mapping level lists its allowed keys; "*" = any user-chosen name (instance, case...).
_SCHEMA_TOP = ("name", "description", "extends", "instances", "parameters", "connections",
               "experiment", "record", "cases", "sweep", "output", "plots",
               "limits", "options",   # limits, options: orchestrator/limits.py
               "design_mismatch")     # orchestrator/designcheck.py
_SCHEMA_INSTANCE = ("fmu",)
_SCHEMA_EXPERIMENT = ("start", "stop", "step", "algorithm", "step_rtol")
_SCHEMA_CASE = ("label", "description", "parameters", "instances", "options")
_SCHEMA_SWEEP = ("name", "unit", "values", "targets", "samples", "seed", "vary")
_SCHEMA_VARY = ("uniform", "normal", "integers", "relative", "unit")
_DISTRIBUTIONS = ("uniform", "normal", "integers")
_SCHEMA_RANGE = ("start", "stop", "step")
_SCHEMA_OUTPUT = ("dir", "sweep_timeseries", "decimate")
_SCHEMA_PLOTS = ("time_histories", "sweep_indices", "sweep_metric")
METRICS = ("gbt4970_pulse", "peak_abs", "rms")
_SCHEMA_PARAM_VALUE = ("value", "unit")

_NAME_RE = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")
_REF_RE = re.compile(r"^([A-Za-z_][A-Za-z0-9_]*)\.([A-Za-z_][A-Za-z0-9_]*(?:\[[0-9, ]+\])?)$")
_CONN_RE = re.compile(r"^\s*(\S+)\s*->\s*(\S+)\s*$")


# ----------------------------------------------------------------------------- data
@dataclass(frozen=True)
class ParamValue:
    """A parameter value as written in the scenario.

    Attributes
    ----------
    value : float, int or bool
        The number (or boolean) as written.
    unit : str or None
        The unit it is written in (``None`` = the variable's own SI unit).
    path : str
        Key path where it was written (for messages).
    source : str
        ``"scenario"`` or the gains file it came from.
    """

    value: Any
    unit: str | None
    path: str
    source: str = "scenario"


@dataclass(frozen=True)
class Ref:
    """A reference ``instance.variable`` (variable may be an element such as ``x[1]``)."""

    instance: str
    variable: str
    path: str

    def __str__(self) -> str:
        return f"{self.instance}.{self.variable}"


@dataclass(frozen=True)
class Connection:
    """A connection ``src -> dst`` by name."""

    src: Ref
    dst: Ref
    path: str


@dataclass(frozen=True)
class Case:
    """One case: parameter overrides and FMU swaps on top of the scenario's own values.

    Attributes
    ----------
    name, label : str
        Identifier (used in file names and metrics) and legend label.
    instances : Mapping
        ``instance -> Path`` of swapped FMUs.
    parameters : Mapping
        ``instance -> {variable: ParamValue}`` after merging case gains files and values
        over the scenario's parameters (the case wins).
    """

    name: str
    label: str
    instances: Any
    parameters: Any


@dataclass(frozen=True)
class Vary:
    """One target of a list / random sweep (``sweep.vary``): its value at every sample.

    Attributes
    ----------
    ref : Ref
    values : tuple
        One value per sample (drawn when the scenario is loaded, so every process, pool worker
        or Dask worker sees the same numbers).
    relative : bool
        ``values`` multiply the nominal value (the case's parameter value, else the FMU's
        start value).
    unit : str or None
        Unit of absolute values (``None`` = the variable's SI unit).
    """

    ref: Ref
    values: tuple
    relative: bool = False
    unit: str | None = None


@dataclass(frozen=True)
class Sweep:
    """A sweep: each value is applied (in ``unit``) to every target parameter.

    With ``vary`` (a list or random sweep), ``values`` are the sample indices 0..n-1 and each
    target takes its own value per sample from its :class:`Vary` entry.
    """

    name: str
    unit: str | None
    values: tuple
    targets: tuple  # of Ref
    path: str = "sweep"
    vary: tuple = ()   # of Vary (list / random sweeps)
    seed: int | None = None


@dataclass(frozen=True)
class Scenario:
    """A loaded, structurally valid scenario (immutable).

    Attributes
    ----------
    name : str
    path : Path
        The scenario file.
    description : str
    cases : tuple of Case
        At least one case (``default`` when the file declares none); every case carries the
        complete instance map and parameter set it runs with.
    connections : tuple of Connection
    start, stop, step : float
    algorithm : str
        ``gauss-seidel`` or ``jacobi``.
    n_steps : int
        Number of macro steps, ``round((stop - start) / step)``.
    record : tuple of Ref
    sweep : Sweep or None
    output_dir : Path
    sweep_timeseries : bool
    decimate : int
    plot_time : tuple of Ref
    plot_sweep : tuple of Ref
    plot_metric : str
        Metric plotted against the sweep value (``gbt4970_pulse``, ``peak_abs`` or ``rms``).
    origins : Mapping
        Key path -> file it came from (for messages; see :meth:`origin`).
    """

    name: str
    path: Path
    description: str
    cases: tuple
    connections: tuple
    start: float
    stop: float
    step: float
    algorithm: str
    n_steps: int
    record: tuple
    sweep: Sweep | None
    output_dir: Path
    sweep_timeseries: bool
    decimate: int
    plot_time: tuple
    plot_sweep: tuple
    plot_metric: str
    origins: Any = field(repr=False, default=None)
    limits: tuple = ()   # of orchestrator.limits.Limit (validity checks, docs/nonlinear.md)
    options: Any = None  # {option: {choice: {instance: {variable: ParamValue}}}} (limits.py)
    design_mismatch: Any = None  # {"reason", "allow"}: deliberate study (designcheck.py)

    def origin(self, path: str) -> str:
        """File a key path came from (the longest recorded prefix; else the scenario file)."""
        return _origin(self.origins, path, str(self.path))

    def case(self, name: str) -> Case:
        """The case called ``name``."""
        for c in self.cases:
            if c.name == name:
                return c
        raise KeyError(name)


# ----------------------------------------------------------------------------- helpers
def _display(p) -> str:
    """A path as short as possible for messages (relative to the working directory)."""
    try:
        return os.path.relpath(p)
    except ValueError:
        return str(p)


def _origin(origins, path: str, default: str) -> str:
    if not origins:
        return default
    p = path
    while p:
        if p in origins:
            return origins[p]
        cut = max(p.rfind("."), p.rfind("["))
        p = p[:cut] if cut > 0 else ""
    return default


def _walk(d, prefix: str, out: dict, file: str) -> None:
    out[prefix] = file
    if isinstance(d, dict):
        for k, v in d.items():
            _walk(v, f"{prefix}.{k}" if prefix else str(k), out, file)
    elif isinstance(d, list):
        for i, v in enumerate(d):
            _walk(v, f"{prefix}[{i}]", out, file)


def deep_merge(base, child):
    """Merge ``child`` over ``base`` (the rules of ``docs/scenario-format.md``).

    Mappings merge key by key, recursively; any other value (list, scalar) in ``child``
    replaces the one in ``base``; a ``null`` value in ``child`` deletes the key.

    Parameters
    ----------
    base, child : dict

    Returns
    -------
    dict
        A new mapping (inputs untouched).
    """
    out = dict(base)
    for k, v in child.items():
        if v is None:
            out.pop(k, None)
        elif isinstance(v, dict) and isinstance(out.get(k), dict):
            out[k] = deep_merge(out[k], v)
        else:
            out[k] = v
    return out


def _closest(word, choices) -> str:
    m = difflib.get_close_matches(str(word), list(choices), n=1, cutoff=0.5)
    return f" (did you mean '{m[0]}'?)" if m else ""


def _read_yaml(path: Path, problems: list):
    try:
        text = path.read_text()
    except OSError as e:
        problems.append(Problem(_display(path), "", f"cannot read the file ({e.strerror})"))
        return None
    try:
        data = yaml.load(text, Loader=_Loader)  # noqa: S506 - safe loader subclass
    except yaml.YAMLError as e:
        mark = getattr(e, "problem_mark", None)
        loc = f"line {mark.line + 1}, column {mark.column + 1}" if mark else "unknown position"
        what = getattr(e, "problem", None) or str(e)
        problems.append(Problem(_display(path), "", f"YAML syntax error at {loc}: {what}"))
        return None
    if data is None:
        data = {}
    if not isinstance(data, dict):
        problems.append(Problem(_display(path), "", f"the top level must be a mapping, got "
                                f"{type(data).__name__}"))
        return None
    return data


def _resolve_paths(data: dict, base_dir: Path) -> None:
    """Make the file-valued keys absolute, relative to the file they are written in."""
    def fix_instances(inst):
        if isinstance(inst, dict):
            for v in inst.values():
                if isinstance(v, dict) and isinstance(v.get("fmu"), str):
                    v["fmu"] = str((base_dir / v["fmu"]).resolve())

    def fix_params(par):
        if isinstance(par, dict):
            for v in par.values():
                if isinstance(v, dict) and isinstance(v.get("gains"), str):
                    v["gains"] = str((base_dir / v["gains"]).resolve())

    fix_instances(data.get("instances"))
    fix_params(data.get("parameters"))
    cases = data.get("cases")
    if isinstance(cases, dict):
        for c in cases.values():
            if isinstance(c, dict):
                fix_instances(c.get("instances"))
                fix_params(c.get("parameters"))


def _load_chain(path: Path, problems: list, stack: tuple = ()):
    """Load ``path`` and, recursively, what it extends; return (merged dict, origins)."""
    path = path.resolve()
    if path in stack:
        chain = " -> ".join(_display(p) for p in stack + (path,))
        problems.append(Problem(_display(stack[-1]), "extends", f"circular extends: {chain}"))
        return None, {}
    data = _read_yaml(path, problems)
    if data is None:
        return None, {}
    _resolve_paths(data, path.parent)
    ext = data.pop("extends", None)
    merged: dict = {}
    origins: dict = {}
    if ext is not None:
        bases = [ext] if isinstance(ext, str) else ext
        if not isinstance(bases, list) or not all(isinstance(b, str) for b in bases):
            problems.append(Problem(_display(path), "extends",
                                    f"expected a file name or a list of file names, got {ext!r}"))
            bases = []
        for b in bases:
            bp = (path.parent / b)
            if not bp.is_file():
                problems.append(Problem(_display(path), "extends",
                                        f"base file '{b}' not found (looked for {_display(bp)})"))
                continue
            bd, bo = _load_chain(bp, problems, stack + (path,))
            if bd is not None:
                merged = deep_merge(merged, bd)
                origins.update(bo)
    merged = deep_merge(merged, data)
    _walk(data, "", origins, _display(path))
    return merged, origins


# ----------------------------------------------------------------------------- checker
class _Checker:
    def __init__(self, origins, default_file):
        self.origins = origins
        self.default = default_file
        self.problems: list = []

    def add(self, path, message):
        self.problems.append(Problem(_origin(self.origins, path, self.default), path, message))

    def keys(self, d, allowed, path) -> bool:
        if not isinstance(d, dict):
            self.add(path, f"expected a mapping with keys {', '.join(allowed)}, got {d!r}")
            return False
        for k in d:
            if k not in allowed:
                kp = f"{path}.{k}" if path else str(k)
                self.add(kp, f"unknown key '{k}'{_closest(k, allowed)}; valid keys: "
                         f"{', '.join(allowed)}")
        return True

    def number(self, v, path, what="a number"):
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            self.add(path, f"expected {what}, got {v!r}")
            return None
        return float(v)

    def ref(self, s, path):
        if not isinstance(s, str):
            self.add(path, f"expected 'instance.variable', got {s!r}")
            return None
        m = _REF_RE.match(s.strip())
        if not m:
            self.add(path, f"'{s}' is not of the form 'instance.variable' or "
                     "'instance.array[i]'")
            return None
        return Ref(m.group(1), m.group(2).replace(" ", ""), path)

    def ref_list(self, v, path):
        if not isinstance(v, list):
            self.add(path, f"expected a list of 'instance.variable', got {v!r}")
            return ()
        out = [self.ref(s, f"{path}[{i}]") for i, s in enumerate(v)]
        return tuple(r for r in out if r is not None)


def _param_block(ck: _Checker, par, path: str) -> tuple:
    """Check a ``parameters:`` mapping; return ({inst: {var: ParamValue}}, {inst: gains path})."""
    values: dict = {}
    gains: dict = {}
    if par is None:
        return values, gains
    if not isinstance(par, dict):
        ck.add(path, f"expected a mapping instance -> {{variable: value}}, got {par!r}")
        return values, gains
    for inst, vars_ in par.items():
        ip = f"{path}.{inst}"
        if not isinstance(vars_, dict):
            ck.add(ip, f"expected a mapping variable -> value, got {vars_!r}")
            continue
        vals = values.setdefault(inst, {})
        for var, v in vars_.items():
            vp = f"{ip}.{var}"
            if var == "gains":
                if not isinstance(v, str):
                    ck.add(vp, f"expected the path of a gains JSON file, got {v!r}")
                else:
                    gains[inst] = (v, vp)
                continue
            if isinstance(v, dict):
                if not ck.keys(v, _SCHEMA_PARAM_VALUE, vp):
                    continue
                if "value" not in v:
                    ck.add(vp, f"a parameter given as a mapping needs 'value' (and optionally "
                           f"'unit'), got {v!r}")
                    continue
                unit = v.get("unit")
                if unit is not None and not isinstance(unit, str):
                    ck.add(vp + ".unit", f"expected a unit name, got {unit!r}")
                    continue
                num = v["value"]
                if isinstance(num, bool) or not isinstance(num, (int, float)):
                    ck.add(vp + ".value", f"expected a number, got {num!r}")
                    continue
                vals[var] = ParamValue(num, unit, vp)
            elif isinstance(v, (bool, int, float)):
                if isinstance(v, float) and not math.isfinite(v):
                    ck.add(vp, f"expected a finite number, got {v!r}")
                    continue
                vals[var] = ParamValue(v, None, vp)
            elif isinstance(v, list):
                vals[var] = ParamValue(v, None, vp)   # array shorthand, expanded by the plan
            else:
                ck.add(vp, f"expected a number, a boolean or {{value: ..., unit: ...}}, got {v!r}")
    return values, gains


def read_gains(path: str, keypath: str, ck: _Checker) -> dict:
    """Read a gains file's ``"parameters"`` object; report problems through ``ck``.

    Parameters
    ----------
    path : str
        Absolute path of the JSON file.
    keypath : str
        Scenario key path that names it (for messages).
    ck : _Checker

    Returns
    -------
    dict
        ``{variable: ParamValue}`` (empty on error).
    """
    shown = _display(path)
    p = Path(path)
    if not p.is_file():
        ck.add(keypath, f"gains file '{shown}' does not exist (run `make gains` to produce "
               "the controller designs)")
        return {}
    try:
        data = json.loads(p.read_text())
    except OSError as e:
        ck.add(keypath, f"cannot read gains file '{shown}' ({e.strerror})")
        return {}
    except json.JSONDecodeError as e:
        ck.add(keypath, f"gains file '{shown}' is not valid JSON (line {e.lineno}, column "
               f"{e.colno}: {e.msg})")
        return {}
    params = data.get("parameters") if isinstance(data, dict) else None
    if not isinstance(params, dict) or not params:
        ck.add(keypath, f"gains file '{shown}' has no \"parameters\" object "
               "(expected {\"parameters\": {\"K[1,1]\": ..., ...}})")
        return {}
    out = {}
    for k, v in params.items():
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            ck.add(keypath, f"gains file '{shown}': parameters.{k} = {v!r} is not a finite "
                   "number")
            continue
        out[k] = ParamValue(v, None, keypath, source=shown)
    return out


def _freeze_params(d: dict):
    return MappingProxyType({k: MappingProxyType(dict(v)) for k, v in d.items()})


def load(path, out_dir=None) -> Scenario:
    """Load a scenario file and check its structure; raise on any problem.

    Parameters
    ----------
    path : str or Path
        The scenario YAML file.
    out_dir : str or Path, optional
        Overrides the output folder (CLI ``--out``).

    Returns
    -------
    Scenario

    Raises
    ------
    ScenarioError
        With every problem found (YAML syntax, unknown keys, bad values, missing files...).
    """
    scen, problems = load_unchecked(path, out_dir)
    if problems:
        raise ScenarioError(problems)
    return scen


def load_unchecked(path, out_dir=None):
    """Load a scenario file and check its structure.

    Parameters
    ----------
    path : str or Path
        The scenario YAML file.
    out_dir : str or Path, optional
        Overrides the output folder (CLI ``--out``).

    Returns
    -------
    scenario : Scenario or None
        ``None`` only when the file (or a base) cannot be read or parsed at all.
    problems : list of Problem
        Every structural problem found (empty when the structure is valid).
    """
    path = Path(path)
    problems: list = []
    if not path.is_file():
        return None, [Problem(_display(path), "", "scenario file not found")]
    data, origins = _load_chain(path, problems)
    if data is None or problems:     # unreadable file, YAML syntax, bad extends: stop here
        return None, problems
    ck = _Checker(origins, _display(path))
    ck.problems = problems
    ck.keys(data, _SCHEMA_TOP, "")

    name = data.get("name", path.stem)
    if not isinstance(name, str) or not re.match(r"^[A-Za-z0-9_.-]+$", name):
        ck.add("name", f"expected a name made of letters, digits, '_', '-', '.', got {name!r}")
        name = path.stem
    description = str(data.get("description", "") or "")

    # ---- instances
    instances: dict = {}
    inst_raw = data.get("instances")
    if not isinstance(inst_raw, dict) or not inst_raw:
        ck.add("instances", f"expected a mapping instance name -> {{fmu: file}}, got {inst_raw!r}")
        inst_raw = {}

    def check_instances(raw, prefix):
        out = {}
        for iname, spec in raw.items():
            ip = f"{prefix}.{iname}"
            if not _NAME_RE.match(str(iname)):
                ck.add(ip, f"instance name '{iname}' must be an identifier (letters, digits, _)")
                continue
            if not ck.keys(spec, _SCHEMA_INSTANCE, ip):
                continue
            fmu = spec.get("fmu")
            if not isinstance(fmu, str):
                ck.add(ip + ".fmu", f"expected the path of an .fmu file, got {fmu!r}")
                continue
            p = Path(fmu)
            if not p.is_file():
                ck.add(ip + ".fmu", f"FMU file '{_display(p)}' not found (run `make fmus`)")
            elif not os.access(p, os.R_OK):
                ck.add(ip + ".fmu", f"FMU file '{_display(p)}' is not readable")
            out[iname] = p
        return out

    instances = check_instances(inst_raw, "instances")

    # ---- parameters (+ gains)
    base_vals, base_gains = _param_block(ck, data.get("parameters"), "parameters")
    for inst in list(base_vals) + list(base_gains):
        if inst not in inst_raw:
            ck.add(f"parameters.{inst}", f"unknown instance '{inst}'{_closest(inst, inst_raw)}")

    # ---- connections
    connections = []
    conns = data.get("connections", [])
    if not isinstance(conns, list):
        ck.add("connections", f"expected a list of 'a.x -> b.y' strings, got {conns!r}")
        conns = []
    for i, c in enumerate(conns):
        cp = f"connections[{i}]"
        m = _CONN_RE.match(c) if isinstance(c, str) else None
        if not m:
            ck.add(cp, f"expected 'source.output -> destination.input', got {c!r}")
            continue
        s, d = ck.ref(m.group(1), cp), ck.ref(m.group(2), cp)
        if s and d:
            connections.append(Connection(s, d, cp))

    # ---- experiment
    exp = data.get("experiment", {})
    start, stop, step, algorithm, n_steps = 0.0, 1.0, 1e-4, "gauss-seidel", 0
    if ck.keys(exp, _SCHEMA_EXPERIMENT, "experiment"):
        start = ck.number(exp.get("start", 0.0), "experiment.start")
        stop = ck.number(exp.get("stop"), "experiment.stop", "a number (stop time in s)")
        step = ck.number(exp.get("step"), "experiment.step", "a number (communication step in s)")
        rtol = ck.number(exp.get("step_rtol", 1e-9), "experiment.step_rtol")
        algorithm = exp.get("algorithm", "gauss-seidel")
        if algorithm not in ALGORITHMS:
            ck.add("experiment.algorithm", f"unknown master algorithm {algorithm!r}"
                   f"{_closest(algorithm, ALGORITHMS)}; expected one of {', '.join(ALGORITHMS)}")
        if step is not None and step <= 0:
            ck.add("experiment.step", f"the communication step must be > 0, got {step!r}")
            step = None
        if start is not None and stop is not None and stop <= start:
            ck.add("experiment.stop", f"stop time {stop!r} must be greater than start time "
                   f"{start!r}")
        elif None not in (start, stop, step, rtol):
            ratio = (stop - start) / step
            n_steps = int(round(ratio))
            if n_steps < 1 or abs(ratio - n_steps) > rtol * max(1.0, ratio):
                ck.add("experiment.step", f"step {step!r} does not divide the interval "
                       f"[{start!r}, {stop!r}] ((stop - start) / step = {ratio!r}, not an "
                       f"integer within relative tolerance {rtol:g})")

    # ---- record
    record = ck.ref_list(data.get("record", []), "record")

    # ---- sweep
    sweep = None
    sw = data.get("sweep")
    if sw is not None and isinstance(sw, dict) and "vary" in sw:
        if ck.keys(sw, _SCHEMA_SWEEP, "sweep"):
            sweep = _vary_sweep(ck, sw, inst_raw if isinstance(inst_raw, dict) else {})
    elif sw is not None and ck.keys(sw, _SCHEMA_SWEEP, "sweep"):
        for k in ("samples", "seed"):
            if k in sw:
                ck.add(f"sweep.{k}", f"'{k}' only applies to a sweep with 'vary' (list or "
                       "random sweep)")
        sname = sw.get("name", "sweep")
        unit = sw.get("unit")
        if unit is not None and not isinstance(unit, str):
            ck.add("sweep.unit", f"expected a unit name, got {unit!r}")
            unit = None
        vals = sw.get("values")
        values: list = []
        if isinstance(vals, list) and vals:
            values = [ck.number(v, f"sweep.values[{i}]") for i, v in enumerate(vals)]
            values = [v for v in values if v is not None]
        elif isinstance(vals, dict) and ck.keys(vals, _SCHEMA_RANGE, "sweep.values"):
            a = ck.number(vals.get("start"), "sweep.values.start")
            b = ck.number(vals.get("stop"), "sweep.values.stop")
            s = ck.number(vals.get("step"), "sweep.values.step")
            if None not in (a, b, s):
                if s <= 0 or b < a:
                    ck.add("sweep.values", f"expected start <= stop and step > 0, got "
                           f"start={a!r}, stop={b!r}, step={s!r}")
                else:
                    n = (b - a) / s
                    if abs(n - round(n)) > 1e-9 * max(1.0, n):
                        ck.add("sweep.values.step", f"step {s!r} does not divide "
                               f"[{a!r}, {b!r}]")
                    else:
                        values = [a + k * s for k in range(int(round(n)) + 1)]
        else:
            ck.add("sweep.values", f"expected a list of numbers or {{start, stop, step}}, "
                   f"got {vals!r}")
        targets = ck.ref_list(sw.get("targets"), "sweep.targets")
        if not targets:
            ck.add("sweep.targets", "a sweep needs at least one target 'instance.parameter'")
        for r in targets:
            if r.instance not in inst_raw:
                ck.add(r.path, f"unknown sweep target instance '{r.instance}'"
                       f"{_closest(r.instance, inst_raw)}")
        if values and targets:
            sweep = Sweep(str(sname), unit, tuple(values), targets)

    # ---- named options (orchestrator/limits.py), selected by cases
    options = _lim.check_options(ck, data.get("options"),
                                 inst_raw if isinstance(inst_raw, dict) else {}, _param_block)

    # ---- cases
    cases = []
    craw = data.get("cases")
    if craw is None:
        craw = {"default": {}}
    if not isinstance(craw, dict) or not craw:
        ck.add("cases", f"expected a mapping case name -> overrides, got {craw!r}")
        craw = {"default": {}}
    gains_cache: dict = {}

    def gains_values(g):
        gpath, kp = g
        if gpath not in gains_cache:
            gains_cache[gpath] = read_gains(gpath, kp, ck)
        return gains_cache[gpath]

    for cname, spec in craw.items():
        cp = f"cases.{cname}"
        if not re.match(r"^[A-Za-z0-9_.-]+$", str(cname)):
            ck.add(cp, f"case name '{cname}' must be made of letters, digits, '_', '-', '.'")
            continue
        spec = spec or {}
        if not ck.keys(spec, _SCHEMA_CASE, cp):
            continue
        inst = dict(instances)
        ci = spec.get("instances")
        if ci is not None:
            if not isinstance(ci, dict):
                ck.add(cp + ".instances", f"expected a mapping instance -> {{fmu: file}}, got {ci!r}")
            else:
                for k in ci:
                    if k not in inst_raw:
                        ck.add(f"{cp}.instances.{k}", f"unknown instance '{k}'"
                               f"{_closest(k, inst_raw)} (a case may only swap the FMU of a "
                               "declared instance)")
                inst.update(check_instances({k: v for k, v in ci.items() if k in inst_raw},
                                            cp + ".instances"))
        cvals, cgains = _param_block(ck, spec.get("parameters"), cp + ".parameters")
        for k in list(cvals) + list(cgains):
            if k not in inst_raw:
                ck.add(f"{cp}.parameters.{k}", f"unknown instance '{k}'{_closest(k, inst_raw)}")
        # precedence (low -> high): base gains, base values, case gains, case values
        params: dict = {}
        for k, g in base_gains.items():
            params.setdefault(k, {}).update(gains_values(g))
        for k, v in base_vals.items():
            params.setdefault(k, {}).update(v)
        for k, v in _lim.selected_values(ck, options, spec.get("options"),
                                         cp + ".options").items():
            params.setdefault(k, {}).update(v)     # selected options, after the base values
        for k, g in cgains.items():
            params.setdefault(k, {}).update(gains_values(g))
        for k, v in cvals.items():
            params.setdefault(k, {}).update(v)
        label = spec.get("label", cname)
        cases.append(Case(str(cname), str(label), MappingProxyType(inst), _freeze_params(params)))

    # ---- output
    out = data.get("output", {}) or {}
    odir, sweep_ts, decimate = None, False, 10
    if isinstance(out, str):
        odir = out
    elif ck.keys(out, _SCHEMA_OUTPUT, "output"):
        odir = out.get("dir")
        sweep_ts = out.get("sweep_timeseries", False)
        if not isinstance(sweep_ts, bool):
            ck.add("output.sweep_timeseries", f"expected true or false, got {sweep_ts!r}")
            sweep_ts = False
        decimate = out.get("decimate", 10)
        if isinstance(decimate, bool) or not isinstance(decimate, int) or decimate < 1:
            ck.add("output.decimate", f"expected an integer >= 1, got {decimate!r}")
            decimate = 10
    if out_dir is not None:
        output_dir = Path(out_dir)
    elif odir is not None:
        if not isinstance(odir, str):
            ck.add("output.dir", f"expected a folder name, got {odir!r}")
            odir = f"results/{name}"
        output_dir = Path(odir)
    else:
        output_dir = Path("results") / name

    # ---- plots
    plots = data.get("plots", {}) or {}
    plot_time, plot_sweep, plot_metric = record, record, "gbt4970_pulse"
    if ck.keys(plots, _SCHEMA_PLOTS, "plots"):
        plot_metric = plots.get("sweep_metric", plot_metric)
        if plot_metric not in METRICS:
            ck.add("plots.sweep_metric", f"unknown metric {plot_metric!r}"
                   f"{_closest(plot_metric, METRICS)}; expected one of {', '.join(METRICS)}")
        if "time_histories" in plots:
            plot_time = ck.ref_list(plots["time_histories"], "plots.time_histories")
        if "sweep_indices" in plots:
            plot_sweep = ck.ref_list(plots["sweep_indices"], "plots.sweep_indices")
    rec_names = {str(r) for r in record}
    for r in plot_time + plot_sweep:
        if str(r) not in rec_names and r.variable.split("[")[0] not in {
                x.variable for x in record if x.instance == r.instance}:
            ck.add(r.path, f"'{r}' is plotted but not recorded; add it to 'record'")

    # ---- limits (orchestrator/limits.py): their variables are recorded automatically
    limits, lim_refs = _lim.parse_limits(ck, data.get("limits"), ck.ref)
    for r in lim_refs:
        if not any(x.instance == r.instance and x.variable in (r.variable, r.variable.split("[")[0])
                   for x in record):
            record = record + (r,)

    start = 0.0 if start is None else start
    stop = start + 1.0 if stop is None or stop <= start else stop
    step = (stop - start) if step is None else step
    return Scenario(
        name=name, path=path.resolve(), description=description, cases=tuple(cases),
        connections=tuple(connections), start=start, stop=stop, step=step, algorithm=algorithm,
        n_steps=n_steps, record=record, sweep=sweep, output_dir=output_dir,
        sweep_timeseries=sweep_ts, decimate=decimate, plot_time=plot_time,
        plot_sweep=plot_sweep, plot_metric=plot_metric, origins=MappingProxyType(origins),
        limits=limits, options=MappingProxyType(options),
        design_mismatch=_dc.parse(ck, data.get(_dc.KEY), ck.ref)), ck.problems


def _vary_sweep(ck: _Checker, sw: dict, inst_raw: dict):
    """A list / random sweep (``sweep.vary``); the random values are drawn here, once.

    Every ``vary`` entry is ``instance.variable: [v0, v1, ...]`` (one value per sample) or a
    distribution ``{uniform: [low, high]}``, ``{normal: [mean, std]}``,
    ``{integers: [low, high]}`` (inclusive), optionally ``relative: true`` (the values multiply
    the nominal value) or ``unit``. Draws come from ``numpy.random.default_rng(seed)``, entry
    after entry in file order, ``samples`` values each.
    """
    import numpy as np

    sname = sw.get("name", "sample")
    for k in ("values", "targets", "unit"):
        if k in sw:
            ck.add(f"sweep.{k}", f"'{k}' cannot be combined with 'sweep.vary' (each vary entry "
                   "names its target, its values and its unit)")
    vary = sw.get("vary")
    if not isinstance(vary, dict) or not vary:
        ck.add("sweep.vary", "expected a mapping 'instance.variable' -> list of values or "
               f"{{uniform|normal|integers: [a, b]}}, got {vary!r}")
        return None
    n = sw.get("samples")
    lists = [v for v in vary.values() if isinstance(v, list)]
    if n is None:
        if not lists:
            ck.add("sweep.samples", "required when every vary entry is a distribution "
                   "(number of samples to draw)")
            return None
        n = len(lists[0])
    elif isinstance(n, bool) or not isinstance(n, int) or n < 1:
        ck.add("sweep.samples", f"expected an integer >= 1, got {n!r}")
        return None
    seed = sw.get("seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        ck.add("sweep.seed", f"expected an integer >= 0, got {seed!r}")
        return None
    rng = np.random.default_rng(seed)
    entries = []
    nprob = len(ck.problems)
    for key, spec in vary.items():
        path = f"sweep.vary.{key}"
        r = ck.ref(key, path)
        if r is None:
            continue
        if r.instance not in inst_raw:
            ck.add(path, f"unknown sweep target instance '{r.instance}'"
                   f"{_closest(r.instance, inst_raw)}")
        if isinstance(spec, list):
            if len(spec) != n:
                ck.add(path, f"{len(spec)} values given for {n} samples")
                continue
            vals = []
            for i, v in enumerate(spec):
                if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                    ck.add(f"{path}[{i}]", f"expected a number, got {v!r}")
                else:
                    vals.append(v)
            entries.append(Vary(r, tuple(vals)))
            continue
        if not ck.keys(spec, _SCHEMA_VARY, path):
            continue
        dists = [d for d in _DISTRIBUTIONS if d in spec]
        if len(dists) != 1:
            ck.add(path, f"expected exactly one of {', '.join(_DISTRIBUTIONS)} (or a list of "
                   f"{n} values), got {spec!r}")
            continue
        d = dists[0]
        ab = spec[d]
        if (not isinstance(ab, list) or len(ab) != 2
                or any(isinstance(x, bool) or not isinstance(x, (int, float))
                       or not math.isfinite(x) for x in ab)):
            ck.add(f"{path}.{d}", f"expected [a, b] (two numbers), got {ab!r}")
            continue
        a, b = ab
        rel = spec.get("relative", False)
        unit = spec.get("unit")
        if not isinstance(rel, bool):
            ck.add(f"{path}.relative", f"expected true or false, got {rel!r}")
            continue
        if unit is not None and (not isinstance(unit, str) or rel):
            ck.add(f"{path}.unit", f"expected a unit name for absolute values, got {unit!r}"
                   + (" (relative values are factors without unit)" if rel else ""))
            continue
        if d == "uniform" and not a <= b:
            ck.add(f"{path}.uniform", f"expected low <= high, got {ab!r}")
        elif d == "normal" and not b >= 0:
            ck.add(f"{path}.normal", f"expected [mean, std] with std >= 0, got {ab!r}")
        elif d == "integers" and (not all(isinstance(x, int) for x in ab) or a > b or rel):
            ck.add(f"{path}.integers", f"expected integers low <= high (absolute values), got "
                   f"{ab!r}")
        else:
            if d == "uniform":
                vals = rng.uniform(a, b, n).tolist()
            elif d == "normal":
                vals = rng.normal(a, b, n).tolist()
            else:
                vals = rng.integers(a, b, n, endpoint=True).tolist()
            entries.append(Vary(r, tuple(vals), rel, unit))
    if len(ck.problems) > nprob or not entries:
        return None
    return Sweep(str(sname), None, tuple(float(k) for k in range(n)),
                 tuple(e.ref for e in entries), vary=tuple(entries), seed=seed)
