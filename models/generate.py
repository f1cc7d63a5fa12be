"""Generate a block's ``config.h``, ``variables.c`` and ``modelDescription.xml`` from its declaration.

Everything here is derived from one :class:`models.declarations.Declaration` (the block's
``model.yaml``, possibly with start values overridden by :mod:`models.build`), so the C code and
the XML cannot disagree. ``tests/test_build.py`` re-reads the generated files and checks it.
"""
from __future__ import annotations

import hashlib
import json
import math
import re
import uuid
import xml.etree.ElementTree as ET
from dataclasses import asdict

from .declarations import Declaration, DeclarationError, Variable
from .units import BASE_UNITS, UNITS_FILE, load_units  # noqa: F401 - re-exported (models.build)

GENERATION_TOOL = "models.generate (in-wheel-motor active suspension FMUs)"
LOG_CATEGORIES = (  # same order as the LogCategory enum in framework/framework.h
    ("logEvents", "initialization, reset, parameter changes"),
    ("logStatusWarning", "calls that returned fmi2Warning"),
    ("logStatusError", "calls that returned fmi2Error (always logged)"),
    ("logCalls", "every FMI API call"),
)
#: value reference of the FMI 3.0 independent variable ``time`` (FMI 3.0 requires exactly one
#: independent variable; the blocks' own value references start at 1)
TIME_VR = 0
_IDENT_RE = re.compile(r"^[A-Za-z][A-Za-z0-9_]*$")
#: C types allowed for `internal:` fields (plain data: the FMU state is one memcpy)
INTERNAL_TYPES = ("double", "int", "bool", "fmi2Boolean", "unsigned", "uint32_t", "uint64_t", "int32_t", "int64_t")
_INTERNAL_RE = re.compile(r"^(" + "|".join(INTERNAL_TYPES)
                          + r")\s+(?P<name>[A-Za-z_][A-Za-z0-9_]*)(\[[0-9]+\])*$")


# ----------------------------------------------------------------------------- helpers

def c_real(x) -> str:
    """A C double literal that round-trips ``x`` exactly."""
    r = repr(float(x))
    if "e" not in r and "." not in r:
        r += ".0"
    return r


def xml_value(v: Variable, x) -> str:
    """Start/min/max attribute text for a variable of ``v.type``."""
    if v.type == "Real":
        return repr(float(x))
    if v.type == "Integer":
        return str(int(x))
    return "true" if x else "false"


def check_declaration(decl: Declaration, units: dict) -> None:
    """Reject what the generator cannot turn into valid C and XML; messages name file and field."""
    where = str(decl.path)
    if not _IDENT_RE.match(str(decl.model_identifier)):
        raise DeclarationError(f"{where}: model_identifier '{decl.model_identifier}' is not a C identifier")
    for f in decl.internal:
        if not _INTERNAL_RE.match(str(f).strip()):
            raise DeclarationError(
                f"{where}: internal field '{f}' must look like 'double name[3][4]' (plain data, no "
                f"pointers; types: {', '.join(INTERNAL_TYPES)})")
    exp = decl.default_experiment
    for key in exp:
        if key not in ("start", "stop", "step"):
            raise DeclarationError(f"{where}: default_experiment: unknown key '{key}' (start, stop, step)")
    for v in decl.variables:
        vw = f"{where}: variable {v.name}"
        if v.vr == TIME_VR or v.name == "time":
            raise DeclarationError(f"{vw}: value reference {TIME_VR} and the name 'time' are reserved "
                                   "for the FMI 3.0 independent variable (time)")
        if v.unit is not None and str(v.unit) not in units:
            raise DeclarationError(f"{vw}: unit '{v.unit}' is not defined in {UNITS_FILE}")
        if v.unit is not None and v.type != "Real":
            raise DeclarationError(f"{vw}: only Real variables may have a unit")
        if v.type != "Real" and v.generic_unit:
            raise DeclarationError(f"{vw}: only Real variables have units (generic_unit on a {v.type})")
        if v.type == "Real" and v.unit is None and not v.generic_unit:
            raise DeclarationError(
                f"{vw}: a Real variable needs a unit (one of {UNITS_FILE}; \"1\" for a ratio), or for a "
                f"port wired to quantities of any unit 'generic_unit: <why it has none>'")
        if v.type == "Real":
            try:
                s = float(v.start)
            except (TypeError, ValueError):
                raise DeclarationError(f"{vw}: start '{v.start}' is not a number") from None
            if not math.isfinite(s):
                raise DeclarationError(f"{vw}: start {v.start} is not finite")
        elif v.type == "Integer":
            if isinstance(v.start, bool) or not isinstance(v.start, int):
                raise DeclarationError(f"{vw}: start '{v.start}' is not an integer")
            s = v.start
        else:
            if not isinstance(v.start, bool):
                raise DeclarationError(f"{vw}: start '{v.start}' is not true/false")
            s = None
        if v.type == "Boolean" and (v.min is not None or v.max is not None):
            raise DeclarationError(f"{vw}: a Boolean has no min/max")
        for bound in ("min", "max"):
            b = getattr(v, bound)
            if b is not None and (not isinstance(b, (int, float)) or not math.isfinite(float(b))):
                raise DeclarationError(f"{vw}: {bound} '{b}' is not a finite number")
        if v.min is not None and v.max is not None and not v.min <= v.max:
            raise DeclarationError(f"{vw}: min {v.min} > max {v.max}")
        if s is not None and v.causality in ("parameter", "input"):
            msg = range_problem(v, s)
            if msg:
                raise DeclarationError(f"{vw}: start {v.start} is out of range: {msg}")


def range_problem(v: Variable, x) -> str | None:
    """Why value ``x`` violates ``v``'s declared bounds, or None if it does not."""
    if v.min is not None:
        if v.min_exclusive and not x > v.min:
            return f"must be > {v.min} (min, exclusive)"
        if not v.min_exclusive and not x >= v.min:
            return f"must be >= {v.min} (min)"
    if v.max is not None:
        if v.max_exclusive and not x < v.max:
            return f"must be < {v.max} (max, exclusive)"
        if not v.max_exclusive and not x <= v.max:
            return f"must be <= {v.max} (max)"
    return None


def instantiation_token(decl: Declaration, identifier: str) -> str:
    """GUID-like token: a hash of everything declared (identifier, variables, start values...).

    Parameters
    ----------
    decl : Declaration
    identifier : str
        The modelIdentifier actually built (variants differ from ``decl.model_identifier``).

    Returns
    -------
    str
        ``"{xxxxxxxx-xxxx-xxxx-xxxx-xxxxxxxxxxxx}"``.
    """
    content = {
        "identifier": identifier, "description": decl.description,
        "default_experiment": decl.default_experiment, "internal": list(decl.internal),
        "variables": [asdict(v) for v in decl.variables],
    }
    digest = hashlib.sha256(json.dumps(content, sort_keys=True, default=str).encode()).digest()
    return "{" + str(uuid.UUID(bytes=digest[:16], version=4)) + "}"


def _c_str(s: str) -> str:
    return '"' + s.replace("\\", "\\\\").replace('"', '\\"') + '"'


def _c_type(v: Variable) -> str:
    return {"Real": "double", "Integer": "int", "Boolean": "fmi2Boolean"}[v.type]


def _bases(decl: Declaration) -> list:
    """Declared (unexpanded) variables in order: (base name, C type, shape)."""
    seen, out = set(), []
    for v in decl.variables:
        if v.base in seen:
            continue
        seen.add(v.base)
        shape = tuple(decl_shape(decl, v.base))
        out.append((v.base, _c_type(v), shape))
    return out


def decl_shape(decl: Declaration, base: str) -> tuple:
    """Shape of declared variable ``base`` (``()`` for scalars), from its expanded elements."""
    idx = [v.index for v in decl.variables if v.base == base]
    if idx == [()]:
        return ()
    return tuple(max(i[k] for i in idx) + 1 for k in range(len(idx[0])))


# ----------------------------------------------------------------------------- config.h

def gen_config_h(decl: Declaration, identifier: str, token: str, fmi_version: int = 2) -> str:
    """The generated ``config.h``: FMI version, identifier, token, ValueReference enum, ModelData.

    ``FMI_VERSION`` selects the API layer's headers in ``framework.h``; ``fmi2TypesPlatform.h``
    gives the framework's internal types in both versions (``fmi2Boolean`` fields).
    """
    lines = [
        f"/* GENERATED by {GENERATION_TOOL} from {decl.path.name if decl.path else 'model.yaml'}"
        f" of {decl.model_identifier}: do not edit. */",
        "#ifndef CONFIG_H", "#define CONFIG_H", "", "#include <stdbool.h>", "#include <stddef.h>",
        "#include <stdint.h>",
        '#include "fmi2TypesPlatform.h"', "",
        f"#define FMI_VERSION {int(fmi_version)}",
        *([f"#define VR_TIME {TIME_VR} /* FMI 3.0 independent variable time */"]
          if int(fmi_version) == 3 else []),
        f"#define MODEL_IDENTIFIER {_c_str(identifier)}",
        f"#define INSTANTIATION_TOKEN {_c_str(token)}",
        f"#define N_VARIABLES {len(decl.variables)}", "",
        "typedef enum {",
    ]
    for v in decl.variables:
        lines.append(f"    vr_{v.c_name} = {v.vr},")
    lines += ["} ValueReference;", "", "typedef struct ModelData {"]
    for base, ctype, shape in _bases(decl):
        lines.append(f"    {ctype} {base}{''.join(f'[{n}]' for n in shape)};")
    if decl.internal:
        lines.append("    /* internal: */")
        for f in decl.internal:
            lines.append(f"    {str(f).strip()};")
    lines += ["} ModelData;", ""]
    # where the declared variables end and the block's internal fields begin (the fuzz harness
    # forges serialized states over the declared part only: internal fields are the block's)
    first_internal = (_INTERNAL_RE.match(str(decl.internal[0]).strip()).group("name")
                      if decl.internal else None)   # check_declaration matched every field
    lines += [f"#define MODEL_DATA_DECLARED_BYTES "
              f"{f'offsetof(ModelData, {first_internal})' if first_internal else 'sizeof(ModelData)'}", "",
              "#endif /* CONFIG_H */", ""]
    return "\n".join(lines)


# ----------------------------------------------------------------------------- variables.c

_SET_MASK = {
    "fixed": ("(STATE_INSTANTIATED | STATE_INITIALIZATION_MODE)",
              "fixed parameters can only be set before fmi{v}ExitInitializationMode"),
    "tunable": ("(STATE_INSTANTIATED | STATE_INITIALIZATION_MODE | STATE_STEP_COMPLETE)",
                "tunable parameters can be set in Instantiated, InitializationMode and StepComplete"),
    "input": ("(STATE_INSTANTIATED | STATE_INITIALIZATION_MODE | STATE_STEP_COMPLETE)",
              "inputs can be set in Instantiated, InitializationMode and StepComplete"),
}

_VARIABLES_C_HEAD = r'''
#include <math.h>
#include <stdio.h>
#include "framework.h"

static inline int data_error(char *why, size_t n, const char *name, double value, const char *what)
{
    snprintf(why, n, "%s = %.17g: %s", name, value, what);
    return 1;
}

static inline fmi2Status vr_error(ModelInstance *m, const char *fn, fmi2ValueReference vr, const char *want)
{
    const char *type = NULL;
    const char *name = cfg_variable_name(vr, &type);
    if (name)
        fmu_log_error(m, "%s: value reference %u (%s) is a %s variable, not a %s", fn, (unsigned)vr,
                      name, type, want);
    else
        fmu_log_error(m, "%s: unknown value reference %u", fn, (unsigned)vr);
    return fmi2Error;
}

static inline fmi2Status not_settable(ModelInstance *m, const char *fn, const char *name, const char *kind)
{
    fmu_log_error(m, "%s: %s is %s and can never be set", fn, name, kind);
    return fmi2Error;
}

static inline fmi2Status state_error(ModelInstance *m, const char *fn, const char *name, const char *why)
{
    fmu_log_error(m, "%s: cannot set %s in state %s (%s)", fn, name, fmu_state_name(m->state), why);
    return fmi2Error;
}

static inline fmi2Status real_error(ModelInstance *m, const char *fn, const char *name, double value, const char *why)
{
    fmu_log_error(m, "%s: %s = %.15g rejected: %s", fn, name, value, why);
    return fmi2Error;
}

static inline fmi2Status not_finite(ModelInstance *m, const char *fn, const char *name, double value)
{
    fmu_log_error(m, "%s: %s = %g is not finite (the last computation of the outputs failed)", fn, name, value);
    return fmi2Error;
}

static inline fmi2Status int_error(ModelInstance *m, const char *fn, const char *name, long value, const char *why)
{
    fmu_log_error(m, "%s: %s = %ld rejected: %s", fn, name, value, why);
    return fmi2Error;
}

static inline void mark_parameter(ModelInstance *m)
{
    /* parameters changed after initialization (tunable only) are read directly by the model;
       model_init (which recomputes the initial state) runs only before fmi2ExitInitializationMode */
    if (m->state & (STATE_INSTANTIATED | STATE_INITIALIZATION_MODE)) m->paramsDirty = true;
    m->outputsDirty = true;
}
'''

_TYPE_INFO = {
    "Real": ("fmi2Real", "cfg_get_real", "cfg_set_real", "fmi2GetReal", "fmi2SetReal"),
    "Integer": ("fmi2Integer", "cfg_get_integer", "cfg_set_integer", "fmi2GetInteger", "fmi2SetInteger"),
    "Boolean": ("fmi2Boolean", "cfg_get_boolean", "cfg_set_boolean", "fmi2GetBoolean", "fmi2SetBoolean"),
}
#: declared type -> FMI 3.0 type (the variables stay scalars: docs/using-elsewhere.md, "FMI 3.0")
FMI3_TYPES = {"Real": "Float64", "Integer": "Int32", "Boolean": "Boolean"}


def api_type_name(typ: str, fmi_version: int) -> str:
    """The type's name in the FMI version's API and XML (``Real`` or ``Float64``, ...)."""
    return FMI3_TYPES[typ] if int(fmi_version) == 3 else typ


def _bounds(v: Variable) -> list:
    """``(C condition on `value` that holds inside the bound, message)`` for each declared bound."""
    out = []
    lit = c_real if v.type == "Real" else (lambda x: str(int(x)))
    if v.min is not None:
        op, txt = (">", f"must be > {v.min} (min, exclusive)") if v.min_exclusive else (">=", f"must be >= {v.min} (min)")
        out.append((f"value {op} {lit(v.min)}", txt))
    if v.max is not None:
        op, txt = ("<", f"must be < {v.max} (max, exclusive)") if v.max_exclusive else ("<=", f"must be <= {v.max} (max)")
        out.append((f"value {op} {lit(v.max)}", txt))
    return out


def _bound_checks(v: Variable, fn: str, errf: str) -> list:
    return [f"        if (!({cond})) return {errf}(m, \"{fn}\", \"{v.name}\", value, \"{txt}\");"
            for cond, txt in _bounds(v)]


#: causalities the model computes (model_outputs writes them); the setters and a deserialized
#: state's check guard every other declared variable, so only these can turn invalid in a step
_COMPUTED = ("output", "local")


def _data_checks(decl: Declaration, fname: str = "cfg_check_data", causalities=None) -> list:
    """A generated check of ModelData variables as the setters check them: ``cfg_check_data``
    (every declared variable) or, with ``causalities``, only those variables
    (``cfg_check_outputs``, run after each ``model_outputs``)."""
    L = [f"int {fname}(const ModelData *d, char *why, size_t n)", "{", "    double value;"]
    for v in decl.variables:
        if causalities is not None and v.causality not in causalities:
            continue
        if v.type == "Boolean":
            conds = [(f"{v.c_ref} == fmi2True || {v.c_ref} == fmi2False", "a Boolean must be 0 or 1")]
        else:
            conds = ([("isfinite(value)", "not finite")] if v.type == "Real" else []) + _bounds(v)
        if not conds:
            continue
        L.append(f"    value = (double){v.c_ref};")
        for cond, txt in conds:
            L.append(f"    if (!({cond})) return data_error(why, n, \"{v.name}\", value, \"{txt}\");")
    L += ["    (void)d; (void)value;", "    return 0;", "}", ""]
    return L


def gen_variables_c(decl: Declaration, fmi_version: int = 2) -> str:
    """The generated ``variables.c``: defaults, lookup table and typed getters/setters.

    The C is the same for both FMI versions except the API names and type names in messages
    (``fmi3SetFloat64: u_max = 0 rejected``).
    """
    v3 = int(fmi_version) == 3
    L = [f"/* GENERATED by {GENERATION_TOOL} from model.yaml of {decl.model_identifier}: do not edit.\n   (static inline helpers: not all blocks use all of them) */",
         _VARIABLES_C_HEAD]
    # defaults
    L += ["void cfg_set_defaults(ModelData *d)", "{"]
    for v in decl.variables:
        if v.type == "Real":
            val = c_real(v.start)
        elif v.type == "Integer":
            val = str(int(v.start))
        else:
            val = "fmi2True" if v.start else "fmi2False"
        L.append(f"    {v.c_ref} = {val};")
    L += ["}", ""]
    L += _data_checks(decl) + _data_checks(decl, "cfg_check_outputs", _COMPUTED)
    # name lookup
    L += ["const char *cfg_variable_name(fmi2ValueReference vr, const char **type)", "{",
          "    switch (vr) {"]
    for v in decl.variables:
        L.append(f"    case vr_{v.c_name}: if (type) *type = \"{api_type_name(v.type, fmi_version)}\"; "
                 f"return \"{v.name}\";")
    L += ["    default: if (type) *type = NULL; return NULL;", "    }", "}", ""]
    for typ, (ctype, getter, setter, fget, fset) in _TYPE_INFO.items():
        vs = [v for v in decl.variables if v.type == typ]
        if v3:
            fget, fset = (f"fmi3{a}{FMI3_TYPES[typ]}" for a in ("Get", "Set"))
        want = api_type_name(typ, fmi_version)
        # getter
        L += [f"fmi2Status {getter}(ModelInstance *m, fmi2ValueReference vr, {ctype} *value)", "{"]
        if vs:
            L += ["    const ModelData *d = &m->d;", "    switch (vr) {"]
            for v in vs:
                if typ == "Real" and v.causality in _COMPUTED:
                    # in the Error state the values are returned as they are (parameters and
                    # inputs cannot be non-finite: their setters refuse it)
                    L.append(f"    case vr_{v.c_name}: *value = {v.c_ref}; return isfinite(*value) ? fmi2OK : "
                             f"not_finite(m, \"{fget}\", \"{v.name}\", *value);")
                else:
                    L.append(f"    case vr_{v.c_name}: *value = {v.c_ref}; return fmi2OK;")
            L += [f"    default: return vr_error(m, \"{fget}\", vr, \"{want}\");", "    }", "}", ""]
        else:
            L += ["    (void)value;", f"    return vr_error(m, \"{fget}\", vr, \"{want}\");", "}", ""]
        # setter
        L += [f"fmi2Status {setter}(ModelInstance *m, fmi2ValueReference vr, {ctype} value)", "{"]
        if vs:
            L += ["    ModelData *d = &m->d;", "    switch (vr) {"]
            for v in vs:
                L.append(f"    case vr_{v.c_name}:")
                if v.causality in ("output", "local"):
                    kind = "an output" if v.causality == "output" else "a local variable"
                    L.append(f"        (void)d; return not_settable(m, \"{fset}\", \"{v.name}\", \"{kind}\");")
                    continue
                key = v.variability if v.causality == "parameter" else "input"
                mask, why = _SET_MASK[key]
                why = why.format(v=3 if v3 else 2)
                L.append(f"        if (!(m->state & {mask})) return state_error(m, \"{fset}\", \"{v.name}\", \"{why}\");")
                if typ == "Real":
                    L.append(f"        if (!isfinite(value)) return real_error(m, \"{fset}\", \"{v.name}\", value, \"not finite\");")
                    L += _bound_checks(v, fset, "real_error")
                elif typ == "Integer":
                    L += [ln.replace("value,", "(long)value,") for ln in _bound_checks(v, fset, "int_error")]
                else:
                    L.append(f"        if (value != fmi2True && value != fmi2False) return int_error(m, \"{fset}\", \"{v.name}\", (long)value, \"a Boolean must be fmi2True (1) or fmi2False (0)\");")
                L.append(f"        {v.c_ref} = value;")
                if v.causality == "parameter":
                    L.append("        mark_parameter(m);")
                else:
                    L.append("        m->outputsDirty = true;")
                L.append("        return fmi2OK;")
            L += [f"    default: (void)d; return vr_error(m, \"{fset}\", vr, \"{want}\");", "    }", "}", ""]
        else:
            L += ["    (void)value;", f"    return vr_error(m, \"{fset}\", vr, \"{want}\");", "}", ""]
    return "\n".join(L)


# ----------------------------------------------------------------------------- XML

def _unit_definitions(root, variables, units: dict) -> None:
    """``<UnitDefinitions>`` of the units ``variables`` use (same schema in FMI 2.0 and 3.0)."""
    used = []
    for v in variables:
        if v.unit is not None and str(v.unit) not in used:
            used.append(str(v.unit))
    if not used:
        return
    ud = ET.SubElement(root, "UnitDefinitions")
    for name in sorted(used):
        u = units[name]
        ue = ET.SubElement(ud, "Unit", {"name": name})
        attrs = {k: str(e) for k, e in u["base"].items() if e != 0}
        if u["factor"] != 1.0:
            attrs["factor"] = repr(u["factor"])
        if u["offset"] != 0.0:
            attrs["offset"] = repr(u["offset"])
        ET.SubElement(ue, "BaseUnit", attrs)
        for dsp in u["display"]:
            da = {"name": dsp["name"], "factor": repr(dsp["factor"])}
            if dsp["offset"] != 0.0:
                da["offset"] = repr(dsp["offset"])
            ET.SubElement(ue, "DisplayUnit", da)


def _log_and_experiment(root, decl: Declaration) -> None:
    """``<LogCategories>`` and ``<DefaultExperiment>`` (same schema in FMI 2.0 and 3.0)."""
    lc = ET.SubElement(root, "LogCategories")
    for name, desc in LOG_CATEGORIES:
        ET.SubElement(lc, "Category", {"name": name, "description": desc})
    exp = decl.default_experiment
    de = {}
    for key, attr in (("start", "startTime"), ("stop", "stopTime"), ("step", "stepSize")):
        if key in exp:
            de[attr] = repr(float(exp[key]))
    ET.SubElement(root, "DefaultExperiment", de)


def _variable_attrs(v: Variable) -> dict:
    """Name, value reference, description, causality, variability and initial of ``v``."""
    a = {"name": v.name, "valueReference": str(v.vr)}
    if v.description:
        a["description"] = v.description
    a["causality"] = v.causality
    a["variability"] = v.variability
    if v.causality == "parameter":
        a["initial"] = "exact"
    elif v.causality in ("output", "local"):
        a["initial"] = "calculated"
    return a


def _type_attrs(v: Variable) -> dict:
    """Unit, start (parameters and inputs), min and max of ``v``."""
    a = {}
    if v.unit is not None:
        a["unit"] = str(v.unit)
    if v.causality in ("parameter", "input"):
        a["start"] = xml_value(v, v.start)
    if v.min is not None:
        a["min"] = xml_value(v, v.min)
    if v.max is not None:
        a["max"] = xml_value(v, v.max)
    return a


def gen_model_description(decl: Declaration, identifier: str, token: str, units: dict,
                          source_files: list) -> str:
    """The generated ``modelDescription.xml`` (FMI 2.0 Co-Simulation)."""
    root = ET.Element("fmiModelDescription", {
        "fmiVersion": "2.0", "modelName": identifier, "guid": token,
        "description": decl.description, "generationTool": GENERATION_TOOL,
        "variableNamingConvention": "structured", "numberOfEventIndicators": "0"})
    cs = ET.SubElement(root, "CoSimulation", {
        "modelIdentifier": identifier,
        "needsExecutionTool": "false",
        "canHandleVariableCommunicationStepSize": "true",
        "canInterpolateInputs": "false",
        "maxOutputDerivativeOrder": "0",
        "canRunAsynchronuously": "false",
        "canBeInstantiatedOnlyOncePerProcess": "false",
        "canNotUseMemoryManagementFunctions": "false",
        "canGetAndSetFMUstate": "true",
        "canSerializeFMUstate": "true",
        "providesDirectionalDerivative": "false"})
    sf = ET.SubElement(cs, "SourceFiles")
    for f in source_files:
        ET.SubElement(sf, "File", {"name": f})
    _unit_definitions(root, decl.variables, units)
    _log_and_experiment(root, decl)
    mv = ET.SubElement(root, "ModelVariables")
    index = {}
    for i, v in enumerate(decl.variables, start=1):
        index[v.name] = i
        se = ET.SubElement(mv, "ScalarVariable", _variable_attrs(v))
        ET.SubElement(se, v.type, _type_attrs(v))
    ms = ET.SubElement(root, "ModelStructure")
    outs = [v for v in decl.variables if v.causality == "output"]
    if outs:
        oe = ET.SubElement(ms, "Outputs")
        for v in outs:
            deps = [index[n] for n in v.depends_on]
            ET.SubElement(oe, "Unknown", {
                "index": str(index[v.name]),
                "dependencies": " ".join(str(k) for k in deps),
                "dependenciesKind": " ".join("dependent" for _ in deps)})
        ie = ET.SubElement(ms, "InitialUnknowns")
        for v in outs:
            # no 'dependencies' attribute: an initial output may depend on every parameter and input
            ET.SubElement(ie, "Unknown", {"index": str(index[v.name])})
    ET.indent(root, space="  ")
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="unicode") + "\n"


def gen_model_description_fmi3(decl: Declaration, identifier: str, token: str, units: dict) -> str:
    """The generated ``modelDescription.xml`` (FMI 3.0 Co-Simulation) of the same declaration.

    Same variables, names, value references, starts, bounds and units as the FMI 2.0
    description (scalars: ``K[1,2]``; why, ``docs/using-elsewhere.md``), typed ``Float64``,
    ``Int32``, ``Boolean``, plus the independent variable ``time`` (value reference 0).
    ``UnitDefinitions``, ``LogCategories`` and ``DefaultExperiment`` have the same schema in
    both standards and are built by the same functions as in :func:`gen_model_description`,
    as are the variables' attributes, so they cannot differ.
    ``ModelStructure`` names value references instead of indices. No event mode, clocks,
    intermediate update or early return (docs/using-elsewhere.md, "FMI 3.0").
    """
    time = Variable(name="time", base="time", index=(), vr=TIME_VR, type="Real",
                    causality="local", variability="continuous", unit="s", start=0.0)
    root = ET.Element("fmiModelDescription", {
        "fmiVersion": "3.0", "modelName": identifier, "instantiationToken": token,
        "description": decl.description, "generationTool": GENERATION_TOOL,
        "variableNamingConvention": "structured"})
    ET.SubElement(root, "CoSimulation", {
        "modelIdentifier": identifier,
        "needsExecutionTool": "false",
        "canBeInstantiatedOnlyOncePerProcess": "false",
        "canGetAndSetFMUState": "true",
        "canSerializeFMUState": "true",
        "providesDirectionalDerivatives": "false",
        "providesAdjointDerivatives": "false",
        "providesPerElementDependencies": "false",
        "canHandleVariableCommunicationStepSize": "true",
        "maxOutputDerivativeOrder": "0",
        "providesIntermediateUpdate": "false",
        "mightReturnEarlyFromDoStep": "false",
        "canReturnEarlyAfterIntermediateUpdate": "false",
        "hasEventMode": "false",
        "providesEvaluateDiscreteStates": "false"})
    _unit_definitions(root, decl.variables + (time,), units)    # with the unit time uses
    _log_and_experiment(root, decl)
    mv = ET.SubElement(root, "ModelVariables")
    ET.SubElement(mv, "Float64", {"name": "time", "valueReference": str(TIME_VR),
                                  "description": "simulation time", "causality": "independent",
                                  "variability": "continuous", "unit": "s"})
    for v in decl.variables:
        ET.SubElement(mv, FMI3_TYPES[v.type], {**_variable_attrs(v), **_type_attrs(v)})
    ms = ET.SubElement(root, "ModelStructure")
    by_name = decl.by_name()
    outs = [v for v in decl.variables if v.causality == "output"]
    for v in outs:
        deps = [by_name[n].vr for n in v.depends_on]
        ET.SubElement(ms, "Output", {
            "valueReference": str(v.vr),
            "dependencies": " ".join(str(k) for k in deps),
            "dependenciesKind": " ".join("dependent" for _ in deps)})
    for v in outs:
        # no 'dependencies' attribute: an initial output may depend on every parameter and input
        ET.SubElement(ms, "InitialUnknown", {"valueReference": str(v.vr)})
    ET.indent(root, space="  ")
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="unicode") + "\n"


def gen_build_description(identifier: str, source_files: list) -> str:
    """``sources/buildDescription.xml`` in the FMI 3.0 format (FMI 2.0.4 allows it for 2.0 FMUs)."""
    root = ET.Element("fmiBuildDescription", {"fmiVersion": "3.0"})
    bc = ET.SubElement(root, "BuildConfiguration", {"modelIdentifier": identifier})
    sfs = ET.SubElement(bc, "SourceFileSet", {"language": "C99"})
    for f in source_files:
        ET.SubElement(sfs, "SourceFile", {"name": f})
    ET.SubElement(sfs, "IncludeDirectory", {"name": "."})
    ET.SubElement(bc, "Library", {"name": "m"})
    ET.indent(root, space="  ")
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="unicode") + "\n"
