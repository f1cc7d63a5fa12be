"""Design specs: one YAML file describes one controller design (format: docs/design-specs.md).

:func:`load_spec` reads and checks a spec (every problem at once, each naming the file, the key
and the value); :func:`build_plant` builds its linear plant from the block's declaration
(``models/<Block>/model.yaml``, via :mod:`models.declarations`) with the spec's values on top;
:func:`run_spec` computes, certifies and returns the design. ``python -m synthesis design
FILE.yaml`` writes it. The specs of ``synthesis/designs/`` are the project's own designs
(:func:`registry`, ``make gains``).

Values are written as in scenarios: a number in the variable's own (SI) unit, or
``{value: 40, unit: km/h}`` in any unit of ``models/units.yaml`` with the same dimension
(:func:`models.units.convert`, the rule the orchestrator uses).
"""
from __future__ import annotations

import difflib
import hashlib
import math
import re
from dataclasses import dataclass, field
from pathlib import Path

from models.declarations import DeclarationError, load
from models.units import choices, convert, load_units
from models.yamlsafe import YamlError, read_yaml
from synthesis.methods import METHODS, design_function
from synthesis.plant import (LINEAR_PARAMETERS, PAPER_MEASUREMENTS, half_car, measured_indices,
                             plant_record, quarter_car)

__all__ = ["SpecError", "DesignSpec", "load_spec", "build_plant", "run_spec", "spec_files",
           "registry", "SPEC_DIR", "SOLVERS", "MAX_SIM_SECONDS"]

ROOT = Path(__file__).resolve().parent.parent
SPEC_DIR = Path(__file__).resolve().parent / "designs"
SOLVERS = ("CLARABEL", "SCS")
#: certificate cost cap for a half car: number of speeds x duration (s of simulated time)
MAX_SIM_SECONDS = 200.0
_NAME_RE = re.compile(r"^[A-Za-z][A-Za-z0-9_]*$")

_TOP = ("name", "description", "plant", "method", "constraints", "solver", "certificate")
_PLANT = ("model", "parameters", "measurements")
_MODELS = tuple(LINEAR_PARAMETERS)
#: constraint key -> (unit, plant keyword, required, what)
_CONSTRAINTS = {
    "HalfCar": {
        "actuator_force": ("N", "F_max", True, "actuator force limit, each actuator"),
        "travel_front": ("m", "z1_max", True, "front suspension travel limit"),
        "travel_rear": ("m", "z2_max", True, "rear suspension travel limit"),
        "tyre_load": ("1", "tyre_load_max", False,
                      "limit of the relative dynamic tyre load k_t (z_u - q) / G (1 = lift-off)")},
    "QuarterCar": {
        "actuator_force": ("N", "u_max", True, "actuator force limit"),
        "tyre_load": ("1", "tyre_load_max", False,
                      "limit of the tyre load ratio k_u (z_u - z_r) / ((m_s + m_u) g) (1 = lift-off)")},
}
#: parameters that must be > 0 for the design model although the FMU accepts 0: the springs
#: carry the static load (the model is linearized about the static equilibrium)
_STATIC = {"HalfCar": ("k_sf", "k_sr"), "QuarterCar": ("k_s",)}
#: certificate keys per plant, and the Road parameters each one's bump uses
_CERT = {"HalfCar": ("road", "speeds", "duration"), "QuarterCar": ("road", "speed")}
_CERT_ROAD = {"HalfCar": ("bump_height", "bump_length", "t_arrival"),
              "QuarterCar": ("cosine_height", "cosine_length", "cosine_count")}


class SpecError(ValueError):
    """A design spec is invalid; the message lists every problem, one per line."""

    def __init__(self, file, problems: list):
        self.file = str(file)
        self.problems = list(problems)
        super().__init__("\n".join(f"{self.file}: {k}: {m}" if k else f"{self.file}: {m}"
                                   for k, m in self.problems))

    def report(self) -> str:
        """Every problem, one per line, under a count header (as the orchestrator prints them)."""
        n = len(self.problems)
        return "\n".join([f"{n} problem{'s' if n != 1 else ''} found:"]
                         + ["  " + ln for ln in str(self).splitlines()])


@dataclass(frozen=True)
class DesignSpec:
    """A checked design spec (values in SI).

    Attributes
    ----------
    name : str
        Identifier: ``gains/<name>.json``, ``fmus/Controller_<name>.fmu``.
    file : Path
    description : str
    model : str
        ``"HalfCar"`` or ``"QuarterCar"``.
    parameters : dict
        Plant parameters set by the spec (SI, the block's declared units); the others are the
        declaration defaults.
    measurements : tuple of str or None
        Static output feedback: the block outputs measured (``x[1]``...), else None.
    method : str
        Key of :data:`synthesis.methods.METHODS`.
    method_parameters : dict
        Every method parameter (spec value or the method's default), SI.
    constraints : dict
        Plant keyword -> limit (``F_max``, ``z1_max``... see ``_CONSTRAINTS``).
    solver : str
    certificate : dict
        Keyword arguments of the design function for the certificate's test inputs.
    raw : dict
        The spec as read (for the gains file).
    sha256 : str
        Of the file's bytes.
    """

    name: str
    file: Path
    description: str
    model: str
    parameters: dict
    measurements: tuple | None
    method: str
    method_parameters: dict
    constraints: dict
    solver: str
    certificate: dict
    raw: dict = field(repr=False, default_factory=dict)
    sha256: str = ""


def _closest(word, choices_) -> str:
    m = difflib.get_close_matches(str(word), [str(c) for c in choices_], n=1, cutoff=0.5)
    return f" (did you mean '{m[0]}'?)" if m else ""


def display_path(path) -> str:
    p = Path(path).resolve()
    try:
        return str(p.relative_to(Path.cwd()))
    except ValueError:
        return str(p)


class _Checker:
    """Collects (key path, message) problems of one spec."""

    def __init__(self):
        self.problems: list = []
        self.units = load_units()

    def add(self, key, msg):
        self.problems.append((key, msg))

    def mapping(self, v, key, allowed, required=()) -> dict | None:
        if v is None:
            v = {}
        if not isinstance(v, dict):
            self.add(key, f"{v!r}: expected a mapping with keys {', '.join(allowed)}")
            return None
        ok = True
        for k in v:
            if k not in allowed:
                self.add(f"{key}.{k}" if key else str(k),
                         f"unknown key{_closest(k, allowed)}; expected one of {', '.join(allowed)}")
                ok = False
        for k in required:
            if k not in v:
                self.add(f"{key}.{k}" if key else k, "missing (required)")
                ok = False
        return v if ok else None

    def quantity(self, v, key, unit, lo=None, lo_excl=False, hi=None, hi_excl=False,
                 integer=False, what="") -> float | None:
        """A number in ``unit`` or ``{value, unit}``; converted to ``unit`` and range-checked."""
        exp = f" ({what})" if what else ""
        written_unit = None
        if isinstance(v, dict):
            extra = [k for k in v if k not in ("value", "unit")]
            if extra or "value" not in v:
                self.add(key, f"{v!r}: expected a number or {{value: <number>, unit: <unit>}}{exp}")
                return None
            written_unit = v.get("unit")
            v = v["value"]
            if written_unit is not None and not isinstance(written_unit, str):
                self.add(key + ".unit", f"{written_unit!r}: expected a unit name")
                return None
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            self.add(key, f"{v!r}: expected a number{' in ' + unit if unit and unit != '1' else ''}{exp}")
            return None
        try:
            fv = float(v)
        except OverflowError:
            self.add(key, f"{str(v)[:20]}...: expected a finite number{exp}")
            return None
        if integer and (not fv.is_integer() or written_unit not in (None, "1")):
            self.add(key, f"{v!r}: expected an integer{exp}")
            return None
        si = convert(fv, written_unit, unit, self.units) if unit else (
            fv if written_unit in (None, "1") else None)
        if si is None:
            self.add(key, f"{v!r} {written_unit}: unit '{written_unit}' is not a unit of this "
                     f"value (expected {', '.join(choices(unit, self.units)) if unit else 'no unit'})")
            return None
        shown = f"{v!r}" + (f" {written_unit} (= {si!r} {unit})" if written_unit not in (None, unit)
                            else (f" {unit}" if unit and unit != "1" else ""))
        if not math.isfinite(si):
            self.add(key, f"{shown}: expected a finite number{exp}")
            return None
        if lo is not None and (si < lo or (lo_excl and si == lo)):
            self.add(key, f"{shown}: must be {'>' if lo_excl else '>='} {lo:g}{exp}")
            return None
        if hi is not None and (si > hi or (hi_excl and si == hi)):
            self.add(key, f"{shown}: must be {'<' if hi_excl else '<='} {hi:g}{exp}")
            return None
        return si

    def variable(self, var, v, key, what=""):
        """A value of a declared FMU variable (unit, min/max from its declaration)."""
        return self.quantity(v, key, var.unit, var.min, var.min_exclusive, var.max,
                             var.max_exclusive, integer=var.type == "Integer",
                             what=what or var.description.split("(")[0].strip())


def _block_params(ck: _Checker, block: str, given, key: str, allowed: tuple, not_here: str,
                  label: str) -> dict:
    """Values of ``block``'s parameters ``allowed`` given in the mapping ``given`` (SI).

    ``not_here`` says why a parameter of the block outside ``allowed`` is refused, ``label``
    introduces the list of the allowed ones.
    """
    try:
        decl = load(block)
    except DeclarationError as e:
        ck.add(key, str(e))
        return {}
    byname = decl.by_name()
    if given is None:
        return {}
    if not isinstance(given, dict):
        ck.add(key, f"{given!r}: expected a mapping parameter name -> value")
        return {}
    out = {}
    for name, v in given.items():
        k = f"{key}.{name}"
        var = byname.get(name)
        if var is None or var.causality != "parameter":
            ck.add(k, f"unknown parameter of {block}{_closest(name, allowed)}; {label}: "
                   f"{', '.join(allowed)}")
            continue
        if name not in allowed:
            ck.add(k, f"{block} parameter '{name}' {not_here}; {label}: {', '.join(allowed)}")
            continue
        val = ck.variable(var, v, k)
        if val is not None:
            out[name] = val
    return out


def _speeds(ck: _Checker, v, key) -> list | None:
    """Certificate speeds (half car): a list of values or ``{start, stop, step, unit}``; km/h."""
    units = ck.units

    def kmh(x, unit):   # a range written in km/h stays exact
        return x if unit == "km/h" else 3.6 * convert(x, unit, "m/s", units)

    if isinstance(v, dict) and "start" in v:
        rng = ck.mapping(v, key, ("start", "stop", "step", "unit"), ("start", "stop", "step"))
        if rng is None:
            return None
        unit = rng.get("unit")
        vals = [ck.quantity({"value": rng[k], "unit": unit}, f"{key}.{k}", "m/s", 0.0, True)
                for k in ("start", "stop", "step")]
        if None in vals:
            return None
        a, b, d = (float(rng[k]) for k in ("start", "stop", "step"))
        if b < a:
            ck.add(key + ".stop", f"{rng['stop']!r}: must be >= start {rng['start']!r}")
            return None
        n = int(math.floor((b - a) / d + 1e-9)) + 1
        if n > 1000:
            ck.add(key, f"{n} speeds: at most 1000")
            return None
        return [kmh(a + i * d, unit) for i in range(n)]
    if not isinstance(v, list) or not v:
        ck.add(key, f"{v!r}: expected a list of speeds or {{start, stop, step, unit}}")
        return None
    if len(v) > 1000:
        ck.add(key, f"{len(v)} speeds: at most 1000")
        return None
    out = []
    for i, x in enumerate(v):
        si = ck.quantity(x, f"{key}[{i}]", "m/s", 0.0, True, what="vehicle speed")
        if si is None:
            return None
        unit = x.get("unit") if isinstance(x, dict) else None
        out.append(float(x["value"]) if unit == "km/h" else 3.6 * si)
    return out


def _certificate(ck: _Checker, raw, model: str, params: dict) -> dict:
    """Keyword arguments of the design function for the certificate's test inputs."""
    cert = ck.mapping(raw, "certificate", _CERT[model]) or {}
    road_keys = _CERT_ROAD[model]
    road = _block_params(ck, "Road", cert.get("road"), "certificate.road", road_keys,
                         "is not used by the certificate", "the certificate's bump is set by")
    if model == "HalfCar":
        from synthesis.bumps import SPEEDS_KMH, T_SIM, seed000_bump
        bump = seed000_bump()             # the Road declaration's bump
        bump.update({k: float(road[k]) for k in road_keys if k in road})
        # the rear wheel meets the bump L / u later: L is the plant's own wheelbase
        bump["wheelbase"] = params["L_f"] + params["L_r"]
        bump["source"] += " + spec" if road else ""
        speeds = (SPEEDS_KMH.tolist() if "speeds" not in cert
                  else _speeds(ck, cert["speeds"], "certificate.speeds"))
        t_sim = (T_SIM if "duration" not in cert else
                 ck.quantity(cert["duration"], "certificate.duration", "s", 0.0, True, 10.0,
                             what="duration of each certificate simulation"))
        if speeds and t_sim and len(speeds) * t_sim > MAX_SIM_SECONDS:
            ck.add("certificate", f"{len(speeds)} speeds x {t_sim:g} s: at most "
                   f"{MAX_SIM_SECONDS:g} s of simulated time")
        return {"bump": bump, "speeds_kmh": speeds, "t_sim": t_sim}
    from synthesis.bumps import seed001_bump
    bump = seed001_bump()                 # eq. (35) from the Road declaration, V = BUMP_SPEED
    for key, k in (("cosine_height", "h"), ("cosine_length", "L")):
        if key in road:
            bump[k] = float(road[key])
    if "cosine_count" in road:
        bump["count"] = int(road["cosine_count"])
    if "speed" in cert:
        bump["V"] = ck.quantity(cert["speed"], "certificate.speed", "m/s", 0.0, True, 100.0,
                                what="speed over the eq. (35) bumps")
    return {"bump": bump}


def _method(ck: _Checker, raw, model: str):
    m = raw if isinstance(raw, dict) else None
    if m is None:
        if raw is not None:      # a missing method is reported once, as missing
            ck.add("method", f"{raw!r}: expected a mapping with 'name' and the method's "
                   "parameters")
        return None, {}
    name = m.get("name")
    if name not in METHODS:
        fits = [k for k, v in METHODS.items() if v.plant == model] if model else list(METHODS)
        ck.add("method.name", f"{name!r}: unknown method{_closest(name, METHODS)}; methods"
               + (f" for a {model}" if model else "") + f": {', '.join(fits)}")
        return None, {}
    meth = METHODS[name]
    if model and meth.plant != model:
        fits = [k for k, v in METHODS.items() if v.plant == model]
        ck.add("method.name", f"{name!r} designs for a {meth.plant}, the plant is a {model}; "
               f"methods for a {model}: {', '.join(fits)}")
    ck.mapping(m, "method", ("name",) + tuple(meth.params))
    out = {}
    for k, p in meth.params.items():
        key = f"method.{k}"
        arg = p.arg or k
        if k not in m:
            out[arg] = p.default
            continue
        if p.band:
            v, unit = m[k], None
            if isinstance(v, dict) and set(v) <= {"value", "unit"} and "value" in v:
                v, unit = v["value"], v.get("unit")
            if not isinstance(v, list) or len(v) != 2:
                ck.add(key, f"{m[k]!r}: expected [f1, f2] or {{value: [f1, f2], unit: Hz}}")
                continue
            f = [ck.quantity({"value": x, "unit": unit}, f"{key}[{i}]", p.unit, 0.0)
                 for i, x in enumerate(v)]
            if None in f:
                continue
            if not f[0] < f[1]:
                ck.add(key, f"{m[k]!r}: expected 0 <= f1 < f2")
                continue
            out[arg] = tuple(f)
        else:
            val = ck.quantity(m[k], key, p.unit, p.min, p.min_exclusive, p.max, what=p.doc)
            if val is not None:
                out[arg] = val
    return name, out


def load_spec(path) -> DesignSpec:
    """Read and check a design spec.

    Parameters
    ----------
    path : str or Path

    Returns
    -------
    DesignSpec

    Raises
    ------
    SpecError
        Every problem found (unknown key with a did-you-mean, unknown parameter, wrong unit,
        non-physical value, hostile file), each naming the key and the value.
    """
    path = Path(path)
    shown = display_path(path)
    try:
        raw, data = read_yaml(path, with_bytes=True)   # data: hashed into the gains record
    except YamlError as e:
        raise SpecError(shown, [("", e.what)]) from None
    if not isinstance(raw, dict):
        raise SpecError(shown, [("", f"the top level must be a mapping, got {type(raw).__name__}")])
    ck = _Checker()
    ck.mapping(raw, "", _TOP, ("name", "plant", "method", "constraints"))
    name = raw.get("name", path.stem)
    if not isinstance(name, str) or not _NAME_RE.match(name) or len(name) > 64:
        ck.add("name", f"{name!r}: expected an identifier (letters, digits, '_', starting with a "
               "letter, at most 64 characters): it names gains/<name>.json and the FMU")
        name = "invalid"
    desc = raw.get("description", "")
    if not isinstance(desc, str):
        ck.add("description", f"{desc!r}: expected a text")
        desc = ""
    # ---- plant
    plant = ck.mapping(raw.get("plant"), "plant", _PLANT, ("model",)) or {}
    model = plant.get("model")
    if model not in _MODELS:
        if "model" in plant:
            ck.add("plant.model", f"{model!r}: unknown plant model{_closest(model, _MODELS)}; "
                   f"expected one of {', '.join(_MODELS)}")
        model = None
    params = {}
    defaults = {}
    if model:
        params = _block_params(ck, model, plant.get("parameters"), "plant.parameters",
                               LINEAR_PARAMETERS[model],
                               "enters only the nonlinear FMU, not the linear design model",
                               "the design model's parameters are")
        defaults = {k: float(v) for k, v in load(model).parameter_defaults().items()
                    if k in LINEAR_PARAMETERS[model]}
        for k in _STATIC[model]:
            if params.get(k, defaults[k]) <= 0.0:
                ck.add(f"plant.parameters.{k}", f"{params.get(k, defaults[k])!r}: must be > 0 for a "
                       "design (the spring carries the static load; the design model is "
                       "linearized about the static equilibrium)")
    merged = dict(defaults, **params)
    # ---- method
    method, mparams = _method(ck, raw.get("method"), model)
    meth = METHODS.get(method)
    meas = None
    if "measurements" in plant:
        if meth is not None and not meth.sof:
            ck.add("plant.measurements", f"method '{method}' is a state feedback on the full "
                   "state; measurements apply to static output feedback methods only")
        else:
            v = plant["measurements"]
            names = [f"x[{i}]" for i in range(1, 5)]
            if (not isinstance(v, list) or not 1 <= len(v) <= 3 or len(set(map(str, v))) != len(v)
                    or any(str(x) not in names for x in v)):
                ck.add("plant.measurements", f"{v!r}: expected 1 to 3 distinct QuarterCar "
                       f"outputs among {', '.join(names)}")
            else:
                meas = tuple(str(x) for x in v)
    elif meth is not None and meth.sof:
        meas = PAPER_MEASUREMENTS
    # ---- constraints
    constraints = {}
    if model:
        table = _CONSTRAINTS[model]
        craw = raw.get("constraints")
        if model == "QuarterCar" and isinstance(craw, dict) and "travel" in craw:
            ck.add("constraints.travel", "the quarter car's travel limit is its parameter z_max "
                   "(set it in plant.parameters: the FMU's travel ratio uses it too)")
            craw = {k: v for k, v in craw.items() if k != "travel"}
        ck.mapping(craw, "constraints", tuple(table), tuple(k for k, v in table.items() if v[2]))
        src = craw if isinstance(craw, dict) else {}
        for k, (unit, kw, req, what) in table.items():
            if k in src:
                val = ck.quantity(src[k], f"constraints.{k}", unit, 0.0, True, what=what)
                if val is not None:
                    constraints[kw] = val
            elif not req:
                constraints[kw] = 1.0
    # ---- solver, certificate
    solver = raw.get("solver", "CLARABEL")
    if not isinstance(solver, str) or solver.upper() not in SOLVERS:
        ck.add("solver", f"{solver!r}: expected one of {', '.join(SOLVERS)}{_closest(solver, SOLVERS)}")
        solver = "CLARABEL"
    cert = _certificate(ck, raw.get("certificate"), model, merged) if model else {}
    if ck.problems:
        raise SpecError(shown, ck.problems)
    return DesignSpec(name=name, file=path.resolve(), description=desc, model=model,
                      parameters=params, measurements=meas, method=method,
                      method_parameters=mparams, constraints=constraints,
                      solver=solver.upper(), certificate=cert, raw=raw,
                      sha256=hashlib.sha256(data).hexdigest())


def build_plant(spec: DesignSpec):
    """The linear plant of a spec (declaration defaults + the spec's parameters, its limits).

    Parameters
    ----------
    spec : DesignSpec

    Returns
    -------
    LTIPlant
    """
    c = spec.constraints
    if spec.model == "HalfCar":
        return half_car(spec.parameters, z1_max=c["z1_max"], z2_max=c["z2_max"],
                        F_max=c["F_max"], tyre_load_max=c["tyre_load_max"])
    meas = measured_indices(spec.measurements or PAPER_MEASUREMENTS)
    return quarter_car(spec.parameters, u_max=c["u_max"], tyre_load_max=c["tyre_load_max"],
                       measured=meas)


def run_spec(spec: DesignSpec, solver: str | None = None):
    """Compute and certify the design of a spec (nothing is written).

    Parameters
    ----------
    spec : DesignSpec
    solver : str, optional
        Overrides the spec's solver.

    Returns
    -------
    DesignResult
        With ``plant`` (:func:`synthesis.plant.plant_record`) and ``spec`` filled in, and the
        actuator limit ``u_max`` among the controller parameters.

    Raises
    ------
    CertificateError, DesignError, SolverFailure
        From the design function (infeasible LMIs, failed certificate).
    """
    plant = build_plant(spec)
    fn = design_function(METHODS[spec.method])
    res = fn(solver=(solver or spec.solver).upper(), plant=plant, name=spec.name,
             **spec.method_parameters, **spec.certificate)
    res.plant = dict(plant_record(plant), set_by_spec=sorted(spec.parameters))
    res.spec = {"file": display_path(spec.file), "sha256": spec.sha256, "method": spec.method,
                "method_parameters": spec.method_parameters,
                "constraints": spec.constraints, "certificate": spec.certificate,
                "as_written": spec.raw}
    res.controller_parameters = dict(res.controller_parameters,
                                     u_max=plant.limits["F_max" if spec.model == "HalfCar" else "u_max"])
    return res


def spec_files(folder=SPEC_DIR) -> list:
    """The spec files of a folder (``*.yaml``, sorted)."""
    return sorted(Path(folder).glob("*.yaml"))


def registry(folder=SPEC_DIR) -> dict:
    """Every spec of ``folder`` as ``{name: callable(solver=None) -> DesignResult}``.

    A spec that does not load is registered under its file stem as a callable raising its
    :class:`SpecError`, so that ``python -m synthesis all`` reports it and goes on.
    """
    out = {}
    for f in spec_files(folder):
        try:
            spec = load_spec(f)
            name = spec.name
        except SpecError as e:
            err = e
            name = f.stem

            def fn(solver=None, _e=err):
                raise _e
            out[name] = fn
            continue
        if name in out:
            raise SpecError(display_path(f), [("name", f"{name!r}: already used by another spec in "
                                                  f"{display_path(folder)}")])
        out[name] = (lambda s: (lambda solver=None: run_spec(s, solver)))(spec)
        out[name].spec_file = Path(f)          # for the up-to-date check of `synthesis all`
    return out
