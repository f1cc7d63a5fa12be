"""Load a block's ``model.yaml``: the one place its variables are declared.

The generator (``models.build``), the synthesis step and the tests all read the variables and
parameter defaults through this module, so there is never a second copy of a parameter value.
"""
from __future__ import annotations

import itertools
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

MODELS_DIR = Path(__file__).resolve().parent
BLOCKS = ("Road", "HubMotor", "HalfCar", "QuarterCar", "Controller")
TYPES = ("Real", "Integer", "Boolean")
CAUSALITIES = ("parameter", "input", "output", "local")
_NAME_RE = re.compile(r"^[A-Za-z][A-Za-z0-9_]*$")


class DeclarationError(ValueError):
    """A ``model.yaml`` is malformed; the message names the file and the field."""


@dataclass(frozen=True)
class Variable:
    """One scalar FMI variable (array declarations are expanded element by element)."""

    name: str            # FMI name, e.g. "m_s" or "K[1,2]"
    base: str            # declared name, e.g. "K"
    index: tuple         # 0-based index into the C array, () for scalars
    vr: int
    type: str            # Real | Integer | Boolean
    causality: str
    variability: str
    unit: str | None
    start: Any
    min: float | None = None
    max: float | None = None
    min_exclusive: bool = False
    max_exclusive: bool = False
    description: str = ""
    depends_on: tuple = ()   # names of scalar inputs (expanded)
    generic_unit: str = ""   # why this Real has no unit (a port wired to anything), else ""

    @property
    def c_name(self) -> str:
        """C identifier of the element, e.g. ``K_1_2`` for ``K[1,2]`` (used in ``vr_<c_name>``)."""
        return self.name.replace("[", "_").replace(",", "_").replace("]", "")

    @property
    def c_ref(self) -> str:
        """C lvalue inside ``ModelData *d``, e.g. ``d->K[0][1]``."""
        return "d->" + self.base + "".join(f"[{i}]" for i in self.index)


@dataclass(frozen=True)
class Declaration:
    """A block's declaration: identifier, experiment, internal C fields and variables."""

    model_identifier: str
    description: str
    default_experiment: dict
    internal: tuple
    variables: tuple = field(default_factory=tuple)
    raw: dict = field(default_factory=dict, repr=False)
    path: Path | None = None

    def by_name(self) -> dict:
        return {v.name: v for v in self.variables}

    def parameter_defaults(self) -> dict:
        """``{name: start}`` for every parameter (array elements by their FMI names)."""
        return {v.name: v.start for v in self.variables if v.causality == "parameter"}


def _element_names(base: str, shape: tuple) -> list:
    out = []
    for idx in itertools.product(*[range(n) for n in shape]):
        out.append((f"{base}[{','.join(str(i + 1) for i in idx)}]", idx))
    return out


def _element_units(v: dict, n: int, where: str) -> list:
    """Unit of each of the ``n`` elements: ``unit`` is one unit for all (a string), or for an
    array one entry per element in row-major order (a list; ``null`` = no unit)."""
    u = v.get("unit")
    if isinstance(u, list):
        if "shape" not in v:
            raise DeclarationError(f"{where}: a list of units needs an array (shape)")
        if len(u) != n:
            raise DeclarationError(f"{where}: {len(u)} units for {n} elements (one per element, row-major)")
        return [None if x is None else str(x) for x in u]
    return [None if u is None else str(u)] * n


def load(block_or_path) -> Declaration:
    """Load and expand a block declaration.

    Parameters
    ----------
    block_or_path : str or Path
        A block name in :data:`BLOCKS` (read from ``models/<block>/model.yaml``) or a path.

    Returns
    -------
    Declaration
    """
    p = Path(block_or_path)
    if not p.suffix:
        p = MODELS_DIR / str(block_or_path) / "model.yaml"
    try:
        raw = yaml.safe_load(p.read_text())
    except OSError as e:
        raise DeclarationError(f"{p}: cannot read ({e.strerror})") from None
    except yaml.YAMLError as e:
        raise DeclarationError(f"{p}: YAML syntax error: {e}") from None
    if not isinstance(raw, dict):
        raise DeclarationError(f"{p}: top level must be a mapping")
    for key in ("model_identifier", "variables"):
        if key not in raw:
            raise DeclarationError(f"{p}: missing key '{key}'")
    variables = []
    # first pass: expand names so depends_on can refer to arrays by base name
    expanded_inputs: dict = {}
    for i, v in enumerate(raw["variables"]):
        shape = tuple(v.get("shape", ()))
        names = _element_names(v["name"], shape) if shape else [(v["name"], ())]
        expanded_inputs[v["name"]] = [n for n, _ in names]
    seen_vr: dict = {}
    for i, v in enumerate(raw["variables"]):
        where = f"{p}: variables[{i}] ({v.get('name', '?')})"
        for key in ("name", "vr", "type", "causality"):
            if key not in v:
                raise DeclarationError(f"{where}: missing key '{key}'")
        shape = tuple(v.get("shape", ()))
        names = _element_names(v["name"], shape) if shape else [(v["name"], ())]
        deps: list = []
        if v["causality"] == "output":
            if "depends_on" not in v:
                raise DeclarationError(f"{where}: outputs must declare depends_on (use [] for none)")
            for d in v["depends_on"]:
                if d not in expanded_inputs:
                    raise DeclarationError(f"{where}: depends_on names unknown variable '{d}'")
                deps.extend(expanded_inputs[d])
        if v["type"] not in TYPES:
            raise DeclarationError(f"{where}: type '{v['type']}' is not one of {', '.join(TYPES)}")
        if v["causality"] not in CAUSALITIES:
            raise DeclarationError(
                f"{where}: causality '{v['causality']}' is not one of {', '.join(CAUSALITIES)}")
        if v["causality"] == "parameter":
            default_var = "fixed"
        else:
            default_var = "continuous" if v["type"] == "Real" else "discrete"
        variability = v.get("variability", default_var)
        allowed = ("fixed", "tunable") if v["causality"] == "parameter" else (
            ("continuous", "discrete") if v["type"] == "Real" else ("discrete",))
        if variability not in allowed:
            raise DeclarationError(
                f"{where}: variability '{variability}' not allowed for a {v['type']} "
                f"{v['causality']} (use {' or '.join(allowed)})")
        if "start" not in v:
            raise DeclarationError(f"{where}: missing key 'start'")
        if not isinstance(v["name"], str) or not _NAME_RE.match(v["name"]):
            raise DeclarationError(f"{where}: name '{v['name']}' is not a C identifier")
        if shape and not all(isinstance(n, int) and n > 0 for n in shape):
            raise DeclarationError(f"{where}: shape {list(shape)} must be positive integers")
        units = _element_units(v, len(names), where)
        generic = v.get("generic_unit", "")
        if not isinstance(generic, str):
            raise DeclarationError(f"{where}: generic_unit must be a text (why the variable has no unit)")
        if generic and "unit" in v:
            raise DeclarationError(f"{where}: a variable with generic_unit declares no unit")
        for k, (name, idx) in enumerate(names):
            vr = int(v["vr"]) + k
            if vr in seen_vr:
                raise DeclarationError(f"{where}: value reference {vr} already used by {seen_vr[vr]}")
            seen_vr[vr] = name
            variables.append(Variable(
                name=name, base=v["name"], index=idx, vr=vr, type=v["type"],
                causality=v["causality"], variability=variability,
                unit=units[k], start=v.get("start"), min=v.get("min"), max=v.get("max"),
                min_exclusive=bool(v.get("min_exclusive", False)),
                max_exclusive=bool(v.get("max_exclusive", False)),
                description=str(v.get("description", "")).strip(), depends_on=tuple(deps),
                generic_unit=" ".join(generic.split())))
    return Declaration(
        model_identifier=raw["model_identifier"], description=str(raw.get("description", "")).strip(),
        default_experiment=dict(raw.get("default_experiment", {})),
        internal=tuple(raw.get("internal", ())), variables=tuple(variables), raw=raw, path=p)


def parameter_defaults(block: str) -> dict:
    """Shortcut: ``load(block).parameter_defaults()``."""
    return load(block).parameter_defaults()
