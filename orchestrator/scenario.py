"""Scenario files: load, merge (``extends``), check the structure, build an immutable Scenario.

The format is documented key by key in ``docs/scenario-format.md``. This module checks
everything that can be checked without the FMUs' model descriptions (keys, types, numbers,
connection syntax, experiment times, files that must exist, sizes); :mod:`orchestrator.plan`
checks names, causalities, types, ranges, units and the dependency graph against the model
descriptions. Both collect every problem and raise one :class:`~orchestrator.errors.ScenarioError`.

Loading goes file by file, then key by key:

- each file is read as hostile input (:mod:`orchestrator.yamlfile`: encoding, size, YAML bombs,
  duplicate keys) and checked against the JSON Schema (:mod:`orchestrator.schema`: unknown
  keys, types, enumerations, ranges), then the files are merged (``extends``);
- the merged scenario is checked one top-level key at a time, each key's checks in one function
  (``_name``, ``_instances``, ``_parameters``, ``_connections``, ``_experiment``, ``_sweep``,
  ``_cases``, ``_output``, ``_plots``; ``limits`` and ``options`` in
  :mod:`orchestrator.limits`), then the sizes (:mod:`orchestrator.size`).
"""
from __future__ import annotations

import json
import math
import os
import re
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Any

from models.yamlsafe import YamlError, read_text

from . import limits as _lim
from . import schema as _schema
from . import size as _size
from . import yamlfile
from .errors import Problem, ScenarioError
from .errors import closest as _closest

# Keys and enumerations come from the JSON Schema (scenarios/scenario.schema.json).
ALGORITHMS = _schema.enum("experiment", "algorithm")
METRICS = _schema.enum("plots", "sweep_metric")
_DISTRIBUTIONS = ("uniform", "normal", "integers")

_NAME_RE = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")
_FILE_NAME_RE = re.compile(r"^(?!\.+$)[A-Za-z0-9_.-]+$")   # a file name that cannot escape
_REF_RE = re.compile(r"^([A-Za-z_][A-Za-z0-9_]*)\.([A-Za-z_][A-Za-z0-9_]*(?:\[[0-9, ]+\])?)$")
_CONN_RE = re.compile(r"^\s*(\S+)\s*->\s*(\S+)\s*$")
_BASE_SUFFIXES = (".yaml", ".yml")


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


def fmu_key(scen, case: str, instance: str) -> str:
    """Key path naming an instance's FMU in a case (a case may swap it)."""
    swapped = f"cases.{case}.instances.{instance}"
    return swapped + ".fmu" if swapped in (scen.origins or {}) else f"instances.{instance}.fmu"


def _is_file(p) -> bool:
    """``Path(p).is_file()``, False for a name the system cannot even look up (too long)."""
    try:
        return Path(p).is_file()
    except (OSError, ValueError):
        return False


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
    """Record the file of every mapping key path (a list is replaced whole: one origin)."""
    out[prefix] = file
    if isinstance(d, dict):
        for k, v in d.items():
            _walk(v, f"{prefix}.{k}" if prefix else str(k), out, file)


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


def _absolute(base_dir: Path, name: str) -> str:
    """``base_dir / name``, resolved; unresolved when it cannot be (a symbolic-link loop)."""
    try:
        return str((base_dir / name).resolve())
    except (OSError, RuntimeError, ValueError):
        return os.path.abspath(base_dir / name)


def _resolve_paths(data: dict, base_dir: Path) -> None:
    """Make the file-valued keys absolute, relative to the file they are written in."""
    def fix_instances(inst):
        if isinstance(inst, dict):
            for v in inst.values():
                if isinstance(v, dict) and isinstance(v.get("fmu"), str):
                    v["fmu"] = _absolute(base_dir, v["fmu"])

    def fix_params(par):
        if isinstance(par, dict):
            for v in par.values():
                if isinstance(v, dict) and isinstance(v.get("gains"), str):
                    v["gains"] = _absolute(base_dir, v["gains"])

    fix_instances(data.get("instances"))
    fix_params(data.get("parameters"))
    cases = data.get("cases")
    if isinstance(cases, dict):
        for c in cases.values():
            if isinstance(c, dict):
                fix_instances(c.get("instances"))
                fix_params(c.get("parameters"))


class _Files:
    """What loading the chain of files found: problems, schema problems, the files read."""

    def __init__(self):
        self.problems: list = []
        self.schema: list = []
        self.read: list = []


def _load_chain(path: Path, files: _Files, stack: tuple = ()):
    """Load ``path`` and, recursively, what it extends; return (merged dict, origins)."""
    path = path.resolve()
    if path in stack:
        chain = " -> ".join(_display(p) for p in stack + (path,))
        files.problems.append(Problem(_display(stack[-1]), "extends",
                                      f"circular extends: {chain}"))
        return None, {}
    shown = _display(path)
    n = len(files.problems)
    data = yamlfile.read(path, shown, files.problems)
    if data is None:
        if stack:   # the file that extends this one, and where
            for k in range(n, len(files.problems)):
                p = files.problems[k]
                files.problems[k] = Problem(p.file, p.path, f"{p.message} (extended by "
                                            f"{_display(stack[-1])}: extends)")
        return None, {}
    files.read.append(path)
    files.schema += _schema.problems(data, shown)
    _resolve_paths(data, path.parent)
    ext = data.pop("extends", None)
    merged: dict = {}
    origins: dict = {}
    if ext is not None:
        bases = [ext] if isinstance(ext, str) else ext
        if not isinstance(bases, list) or not all(isinstance(b, str) for b in bases):
            files.problems.append(Problem(shown, "extends", f"expected a file name or a list "
                                          f"of file names, got {ext!r}"))
            bases = []
        for b in bases:
            bp = (path.parent / b)
            if not _is_file(bp):
                files.problems.append(Problem(shown, "extends", f"base file '{b}' not found "
                                              f"(looked for {_display(bp)})"))
                continue
            if bp.suffix.lower() not in _BASE_SUFFIXES or \
                    bp.resolve().suffix.lower() not in _BASE_SUFFIXES:
                files.problems.append(Problem(shown, "extends", f"base file '{b}' is not a "
                                              f"scenario file: expected a .yaml or .yml file, "
                                              f"got {_display(bp.resolve())}"))
                continue
            bd, bo = _load_chain(bp, files, stack + (path,))
            if bd is not None:
                merged = deep_merge(merged, bd)
                origins.update(bo)
    merged = deep_merge(merged, data)
    _walk(data, "", origins, shown)
    return merged, origins


# ----------------------------------------------------------------------------- checker
class _Checker:
    def __init__(self, origins, default_file):
        self.origins = origins
        self.default = default_file
        self.problems: list = []

    def add(self, path, message, derived=False):
        self.problems.append(Problem(_origin(self.origins, path, self.default), path, message,
                                     derived))

    def keys(self, d, allowed, path) -> bool:
        """Whether ``d`` is a mapping (its keys are checked by the schema, file by file)."""
        if not isinstance(d, dict):
            self.add(path, f"expected a mapping with keys {', '.join(allowed)}, got {d!r}")
            return False
        return True

    def number(self, v, path, what="a number"):
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not _finite(v):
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


def _finite(v) -> bool:
    """A finite number that is also a finite float (an int beyond 1e308 is not)."""
    try:
        return math.isfinite(v)
    except OverflowError:
        return False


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
                if not ck.keys(v, _schema.keys("parameters", "*", "*"), vp):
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
                if not _finite(num):
                    ck.add(vp + ".value", f"expected a finite number, got {num!r}")
                    continue
                vals[var] = ParamValue(num, unit, vp)
            elif isinstance(v, (bool, int, float)):
                if not _finite(v):
                    ck.add(vp, f"expected a finite number, got {v!r}")
                    continue
                vals[var] = ParamValue(v, None, vp)
            elif isinstance(v, list):
                bad = _bad_array(v)
                if bad is not None:
                    ck.add(vp, f"expected a (nested) list of finite numbers, got {bad!r} in "
                           f"{v!r}")
                    continue
                vals[var] = ParamValue(v, None, vp)   # array shorthand, expanded by the plan
            else:
                ck.add(vp, f"expected a number, a boolean or {{value: ..., unit: ...}}, got {v!r}")
    return values, gains


def _bad_array(v):
    """The first element of a nested list that is not a finite number or a boolean, else None."""
    for x in v:
        if isinstance(x, list):
            b = _bad_array(x)
            if b is not None:
                return b
        elif not isinstance(x, (bool, int, float)) or not (isinstance(x, bool) or _finite(x)):
            return x
    return None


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
    if not _is_file(p):
        ck.add(keypath, f"gains file '{shown}' does not exist (run `make gains` to produce "
               "the controller designs)")
        return {}
    try:
        text, _ = read_text(p, yamlfile.MAX_BYTES, "a gains file")
        data = json.loads(text)
    except YamlError as e:
        ck.add(keypath, f"gains file '{shown}': {e.what}")
        return {}
    except json.JSONDecodeError as e:
        ck.add(keypath, f"gains file '{shown}' is not valid JSON (line {e.lineno}, column "
               f"{e.colno}: {e.msg})")
        return {}
    except (RecursionError, ValueError) as e:
        ck.add(keypath, f"gains file '{shown}' cannot be read as JSON ({type(e).__name__})")
        return {}
    params = data.get("parameters") if isinstance(data, dict) else None
    if not isinstance(params, dict) or not params:
        ck.add(keypath, f"gains file '{shown}' has no \"parameters\" object "
               "(expected {\"parameters\": {\"K[1,1]\": ..., ...}})")
        return {}
    out = {}
    for k, v in params.items():
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not _finite(v):
            ck.add(keypath, f"gains file '{shown}': parameters.{k} = {v!r} is not a finite "
                   "number")
            continue
        out[k] = ParamValue(v, None, keypath, source=shown)
    return out


def _freeze_params(d: dict):
    return MappingProxyType({k: MappingProxyType(dict(v)) for k, v in d.items()})


# ----------------------------------------------------------------------------- loading
def load(path, out_dir=None, budget=None) -> Scenario:
    """Load a scenario file and check its structure; raise on any problem.

    Parameters
    ----------
    path : str or Path
        The scenario YAML file.
    out_dir : str or Path, optional
        Overrides the output folder (CLI ``--out``).
    budget : orchestrator.size.Budget, optional
        Size limits (default: :class:`~orchestrator.size.Budget`'s).

    Returns
    -------
    Scenario

    Raises
    ------
    ScenarioError
        With every problem found (YAML syntax, unknown keys, bad values, missing files...).
    """
    scen, problems = load_unchecked(path, out_dir, budget)
    if problems:
        raise ScenarioError(problems)
    return scen


def load_unchecked(path, out_dir=None, budget=None):
    """Load a scenario file and check its structure.

    Parameters
    ----------
    path : str or Path
        The scenario YAML file.
    out_dir : str or Path, optional
        Overrides the output folder (CLI ``--out``).
    budget : orchestrator.size.Budget, optional
        Size limits (default: :class:`~orchestrator.size.Budget`'s).

    Returns
    -------
    scenario : Scenario or None
        ``None`` when the file (or a base) cannot be read or parsed at all, or when the
        scenario is too large to be checked further (runs or macro steps over the budget).
    problems : list of Problem
        Every structural problem found (empty when the structure is valid).
    """
    path = Path(path)
    budget = budget or _size.Budget()
    if not _is_file(path):
        return None, [Problem(_display(path), "", "scenario file not found")]
    files = _Files()
    data, origins = _load_chain(path, files)
    if data is None or files.problems:   # unreadable file, YAML, bad extends: stop here
        return None, files.problems
    ck = _Checker(origins, _display(path))

    name = _name(ck, data, path)
    description = str(data.get("description", "") or "")
    inst_raw, instances = _instances(ck, data)
    base_vals, base_gains = _parameters(ck, data, inst_raw)
    connections = _connections(ck, data)
    start, stop, step, algorithm, n_steps = _experiment(ck, data, budget)
    record = ck.ref_list(data.get("record", []), "record")
    sweep = _sweep(ck, data, inst_raw, budget)
    options = _lim.check_options(ck, data.get("options"), inst_raw, _param_block)
    cases = _cases(ck, data, inst_raw, instances, base_vals, base_gains, options)
    output_dir, sweep_ts, decimate, out_key = _output(ck, data, name, out_dir)
    plot_time, plot_sweep, plot_metric = _plots(ck, data, record)
    limits, record = _limits(ck, data, record)
    design_mismatch = _design_mismatch(ck, data.get("design_mismatch"))
    # the schema's findings where the checks above said nothing (they say more elsewhere)
    problems = _schema.uncovered(files.schema, ck.problems) + ck.problems
    ck.problems = problems
    fits = _sizes(ck, len(cases), sweep, n_steps, budget)
    fits = _fmu_sizes(ck, instances, cases, budget) and fits
    _output_place(ck, output_dir, out_key, files.read, cases)
    if not fits:
        return None, ck.problems        # too large to be resolved against the FMUs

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
        design_mismatch=design_mismatch), ck.problems


# ----------------------------------------------------------------------------- sections
def _name(ck: _Checker, data: dict, path: Path) -> str:
    """``name``: a file name of its own (it names the results folder)."""
    stem = path.stem if _FILE_NAME_RE.match(path.stem) else "scenario"
    name = data.get("name", path.stem)
    if isinstance(name, str) and re.match(r"^\.+$", name):
        ck.add("name", f"{name!r} is not a name: the results folder results/{name} would lie "
               "outside results/; expected letters, digits, '_', '-', '.'")
        return stem
    if not isinstance(name, str) or not re.match(r"^[A-Za-z0-9_.-]+$", name):
        ck.add("name", f"expected a name made of letters, digits, '_', '-', '.', got {name!r}")
        return stem
    return name


def _check_instances(ck: _Checker, raw: dict, prefix: str) -> dict:
    """``instance: {fmu: file}`` entries (top level or a case's swaps) -> {instance: Path}."""
    out = {}
    for iname, spec in raw.items():
        ip = f"{prefix}.{iname}"
        if not _NAME_RE.match(str(iname)):
            ck.add(ip, f"instance name '{iname}' must be an identifier (letters, digits, _)")
            continue
        if not ck.keys(spec, _schema.keys("instances", "*"), ip):
            continue
        fmu = spec.get("fmu")
        if not isinstance(fmu, str):
            ck.add(ip + ".fmu", f"expected the path of an .fmu file, got {fmu!r}")
            continue
        p = Path(fmu)
        if not _is_file(p):
            ck.add(ip + ".fmu", f"FMU file '{_display(p)}' not found (run `make fmus`)")
        elif not os.access(p, os.R_OK):
            ck.add(ip + ".fmu", f"FMU file '{_display(p)}' is not readable")
        out[iname] = p
    return out


def _instances(ck: _Checker, data: dict):
    """``instances``; return (the raw mapping, {instance: FMU Path})."""
    inst_raw = data.get("instances")
    if not isinstance(inst_raw, dict) or not inst_raw:
        ck.add("instances", f"expected a mapping instance name -> {{fmu: file}}, got {inst_raw!r}")
        inst_raw = {}
    return inst_raw, _check_instances(ck, inst_raw, "instances")


def _unknown_instances(ck: _Checker, names, inst_raw: dict, prefix: str) -> None:
    for inst in names:
        if inst not in inst_raw:
            ck.add(f"{prefix}.{inst}", f"unknown instance '{inst}'{_closest(inst, inst_raw)}")


def _parameters(ck: _Checker, data: dict, inst_raw: dict):
    """``parameters`` (+ ``gains``); return ({inst: {var: ParamValue}}, {inst: gains})."""
    base_vals, base_gains = _param_block(ck, data.get("parameters"), "parameters")
    _unknown_instances(ck, list(base_vals) + list(base_gains), inst_raw, "parameters")
    return base_vals, base_gains


def _connections(ck: _Checker, data: dict) -> list:
    """``connections``: ``"src.output -> dst.input"`` strings."""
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
    return connections


def _experiment(ck: _Checker, data: dict, budget):
    """``experiment``; return (start, stop, step, algorithm, n_steps)."""
    exp = data.get("experiment", {})
    start, stop, step, algorithm, n_steps = 0.0, 1.0, 1e-4, "gauss-seidel", 0
    if not ck.keys(exp, _schema.keys("experiment"), "experiment"):
        return start, stop, step, algorithm, n_steps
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
        too_many = _size.steps_problem(ratio, budget)
        if too_many:     # before the count is made an integer (1e300 steps, or inf)
            # named where the scenario itself writes it (a base may give the other keys)
            key = next((k for k in ("experiment.stop", "experiment.step", "experiment.start")
                        if ck.origins.get(k) == ck.default), "experiment.step")
            ck.add(key, too_many)
            return start, stop, step, algorithm, 0
        n_steps = int(round(ratio))
        if n_steps < 1 or abs(ratio - n_steps) > rtol * max(1.0, ratio):
            ck.add("experiment.step", f"step {step!r} does not divide the interval "
                   f"[{start!r}, {stop!r}] ((stop - start) / step = {ratio!r}, not an "
                   f"integer within relative tolerance {rtol:g})")
    return start, stop, step, algorithm, n_steps


def _sweep(ck: _Checker, data: dict, inst_raw: dict, budget):
    """``sweep``: values x targets, or ``vary`` (:func:`_vary_sweep`); return Sweep or None."""
    sw = data.get("sweep")
    if sw is None or not ck.keys(sw, _schema.keys("sweep"), "sweep"):
        return None
    if "vary" in sw:
        return _vary_sweep(ck, sw, inst_raw, budget)
    for k in ("samples", "seed"):
        if k in sw:
            ck.add(f"sweep.{k}", f"'{k}' only applies to a sweep with 'vary' (list or "
                   "random sweep)")
    sname = sw.get("name", "sweep")
    unit = sw.get("unit")
    if unit is not None and not isinstance(unit, str):
        ck.add("sweep.unit", f"expected a unit name, got {unit!r}")
        unit = None
    values = _sweep_values(ck, sw.get("values"), budget)
    targets = ck.ref_list(sw.get("targets"), "sweep.targets")
    if not targets:
        ck.add("sweep.targets", "a sweep needs at least one target 'instance.parameter'")
    for r in targets:
        if r.instance not in inst_raw:
            ck.add(r.path, f"unknown sweep target instance '{r.instance}'"
                   f"{_closest(r.instance, inst_raw)}")
    if values and targets:
        return Sweep(str(sname), unit, tuple(values), targets)
    return None


def _sweep_values(ck: _Checker, vals, budget) -> list:
    """``sweep.values``: a list of numbers or ``{start, stop, step}`` (inclusive)."""
    if isinstance(vals, list) and vals:
        values = [ck.number(v, f"sweep.values[{i}]") for i, v in enumerate(vals)]
        return [v for v in values if v is not None]
    if not isinstance(vals, dict) or not ck.keys(vals, _schema.keys("sweep", "values"),
                                                 "sweep.values"):
        ck.add("sweep.values", f"expected a list of numbers or {{start, stop, step}}, "
               f"got {vals!r}")
        return []
    a = ck.number(vals.get("start"), "sweep.values.start")
    b = ck.number(vals.get("stop"), "sweep.values.stop")
    s = ck.number(vals.get("step"), "sweep.values.step")
    if None in (a, b, s):
        return []
    if s <= 0 or b < a:
        ck.add("sweep.values", f"expected start <= stop and step > 0, got "
               f"start={a!r}, stop={b!r}, step={s!r}")
        return []
    n = (b - a) / s
    too_many = _size.points_problem(n + 1, budget, "sweep points ((stop - start) / step + 1)")
    if too_many:        # before the list is made
        ck.add("sweep.values", too_many)
        return []
    if abs(n - round(n)) > 1e-9 * max(1.0, n):
        ck.add("sweep.values.step", f"step {s!r} does not divide [{a!r}, {b!r}]")
        return []
    return [a + k * s for k in range(int(round(n)) + 1)]


def _cases(ck: _Checker, data: dict, inst_raw: dict, instances: dict, base_vals: dict,
           base_gains: dict, options: dict) -> list:
    """``cases``: each case's complete instance map and parameter set, in precedence order."""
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
        if not _FILE_NAME_RE.match(str(cname)):
            ck.add(cp, f"case name '{cname}' must be made of letters, digits, '_', '-', '.'")
            continue
        spec = spec or {}
        if not ck.keys(spec, _schema.keys("cases", "*"), cp):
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
                inst.update(_check_instances(ck, {k: v for k, v in ci.items() if k in inst_raw},
                                             cp + ".instances"))
        cvals, cgains = _param_block(ck, spec.get("parameters"), cp + ".parameters")
        _unknown_instances(ck, list(cvals) + list(cgains), inst_raw, cp + ".parameters")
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
    return cases


def _output(ck: _Checker, data: dict, name: str, out_dir):
    """``output`` (or CLI ``--out``).

    Returns
    -------
    output_dir : Path
    sweep_timeseries : bool
    decimate : int
    key : str
        What set the folder (``--out``, ``output.dir``, ``output`` or ``name``), for messages.
    """
    out = data.get("output", {}) or {}
    odir, sweep_ts, decimate, key = None, False, 10, "output.dir"
    if isinstance(out, str):
        odir, key = out, "output"
    elif ck.keys(out, _schema.keys("output"), "output"):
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
        return Path(out_dir), sweep_ts, decimate, "--out"
    if odir is not None:
        if not isinstance(odir, str) or not odir.strip():
            ck.add(key, f"expected a folder name, got {odir!r}")
            return Path("results") / name, sweep_ts, decimate, "name"
        return Path(odir), sweep_ts, decimate, key
    return Path("results") / name, sweep_ts, decimate, "name"


def _output_place(ck: _Checker, odir: Path, key: str, scenario_files, cases) -> None:
    """The results folder (``output.dir`` or ``--out``) must be a folder of its own.

    Refused before anything runs: an existing file (or a file where a parent folder should
    be), and a folder that contains the working directory, a scenario file, an FMU or a gains
    file (the results folder holds one run's output and nothing else).
    """
    def add(msg):
        if key == "--out":
            ck.problems.append(Problem("--out", "", f"'{odir}' {msg}"))
        else:
            ck.add(key, f"results folder '{odir}' {msg}")

    p = Path(os.path.abspath(odir))
    try:
        for q in [p] + list(p.parents):
            if q.exists() and not q.is_dir():
                add("is an existing file; expected a folder" if q == p else
                    f"cannot be created: '{_display(q)}' is a file")
                return
    except OSError as e:            # e.g. a name longer than the system allows
        add(f"cannot be used ({e.strerror})")
        return
    inside = [Path.cwd()] + [Path(f) for f in scenario_files]
    for c in cases:
        inside += [Path(f) for f in c.instances.values()]
        inside += [Path(pv.source) for vs in c.parameters.values() for pv in vs.values()
                   if pv.source != "scenario"]
    for f in inside:
        f = Path(os.path.abspath(f))
        if f == p or p in f.parents:
            what = "the working directory" if f == Path.cwd() else f"'{_display(f)}'"
            add(f"would contain {what}; expected a folder of its own (e.g. results/<name>)")
            return


def _plots(ck: _Checker, data: dict, record: tuple):
    """``plots``; return (time histories, sweep indices, sweep metric)."""
    plots = data.get("plots", {}) or {}
    plot_time, plot_sweep, plot_metric = record, record, "gbt4970_pulse"
    if ck.keys(plots, _schema.keys("plots"), "plots"):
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
            # a consequence of what 'record' says: reported after the causes
            rec_file = ck.origins.get("record")
            where = (f" ('record' is written in {rec_file})"
                     if rec_file and rec_file != _origin(ck.origins, r.path, ck.default) else "")
            ck.add(r.path, f"'{r}' is plotted but not recorded; add it to 'record'{where}",
                   derived=True)
    return plot_time, plot_sweep, plot_metric


def _limits(ck: _Checker, data: dict, record: tuple):
    """``limits`` (orchestrator/limits.py): their variables are recorded automatically."""
    limits, lim_refs = _lim.parse_limits(ck, data.get("limits"), ck.ref)
    for r in lim_refs:
        if not any(x.instance == r.instance and x.variable in (r.variable, r.variable.split("[")[0])
                   for x in record):
            record = record + (r,)
    return limits, record


def _design_mismatch(ck: _Checker, raw):
    """``design_mismatch``: a deliberate gains/plant mismatch (orchestrator/designcheck.py).

    Returns
    -------
    dict or None
        ``{"reason": str, "allow": tuple of Ref or None}``; None when not declared.
    """
    key = "design_mismatch"
    if raw is None:
        return None
    if not isinstance(raw, dict):
        ck.add(key, f"expected a mapping {{reason: text, allow: [instance.parameter, ...]}}, "
               f"got {raw!r}")
        return None
    reason = raw.get("reason")
    if not isinstance(reason, str) or not reason.strip():
        ck.add(f"{key}.reason", f"expected a text saying why the controller deliberately runs "
               f"on a car other than its design's (a robustness or Monte-Carlo study), got "
               f"{reason!r}")
        reason = ""
    allow = raw.get("allow")
    if allow is not None:
        if not isinstance(allow, list) or not allow:
            ck.add(f"{key}.allow", f"expected a list of 'instance.parameter', got {allow!r}")
            allow = None
        else:
            allow = tuple(r for r in (ck.ref(s, f"{key}.allow[{i}]") for i, s in enumerate(allow))
                          if r is not None)
    return {"reason": reason.strip(), "allow": allow}


def _sizes(ck: _Checker, n_cases: int, sweep, n_steps: int, budget) -> bool:
    """Runs and macro steps of the whole scenario against the budget (orchestrator/size.py).

    Returns
    -------
    bool
        Whether the scenario fits.
    """
    n_points = len(sweep.values) if sweep is not None else 1
    too_large = _size.totals(n_cases, n_points, n_steps, budget)
    for msg in too_large:
        ck.add("sweep" if sweep is not None else "experiment", msg)
    return not too_large


def _fmu_sizes(ck: _Checker, instances: dict, cases, budget) -> bool:
    """Every FMU's unpacked size (and file count, model description size) against the budget,
    from its zip directory alone (orchestrator/size.py); each FMU once, at its first key.

    Returns
    -------
    bool
        Whether every FMU fits (if not, none is opened: the scenario is not resolved).
    """
    where = {}
    for iname, p in instances.items():
        where.setdefault(Path(p), f"instances.{iname}.fmu")
    for c in cases:
        for iname, p in c.instances.items():
            where.setdefault(Path(p), f"cases.{c.name}.instances.{iname}.fmu")
    fits = True
    for p, key in where.items():
        msg = _size.fmu_problem(p, budget)      # None for a missing file: reported already
        if msg:
            ck.add(key, msg)
            fits = False
    return fits


def _vary_sweep(ck: _Checker, sw: dict, inst_raw: dict, budget):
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
    too_many = _size.points_problem(n, budget, "samples")
    if too_many:        # before anything is drawn
        ck.add("sweep.samples", too_many)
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
                if isinstance(v, bool) or not isinstance(v, (int, float)) or not _finite(v):
                    ck.add(f"{path}[{i}]", f"expected a number, got {v!r}")
                else:
                    vals.append(v)
            entries.append(Vary(r, tuple(vals)))
            continue
        if not ck.keys(spec, _schema.keys("sweep", "vary", "*"), path):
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
                       or not _finite(x) for x in ab)):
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
        elif d == "integers" and not -2**31 <= a <= b <= 2**31 - 1:
            ck.add(f"{path}.integers", f"expected integers within the 32-bit range of an FMI "
                   f"Integer ([{-2**31}, {2**31 - 1}]), got {ab!r}")
        else:
            if d == "uniform":
                vals = rng.uniform(a, b, n).tolist()
            elif d == "normal":
                vals = rng.normal(a, b, n).tolist()
            else:
                vals = rng.integers(a, b, n, endpoint=True).tolist()
            bad = next((v for v in vals if not math.isfinite(v)), None)
            if bad is not None:     # uniform(-1e308, 1e308) overflows
                ck.add(f"{path}.{d}", f"the drawn values are not finite ({bad!r}) for {ab!r}")
                continue
            entries.append(Vary(r, tuple(vals), rel, unit))
    if len(ck.problems) > nprob or not entries:
        return None
    return Sweep(str(sname), None, tuple(float(k) for k in range(n)),
                 tuple(e.ref for e in entries), vary=tuple(entries), seed=seed)
