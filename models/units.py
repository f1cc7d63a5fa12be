"""Units: read ``models/units.yaml`` and convert a value written in one unit into another.

One conversion rule for everyone who reads a value with a unit: the orchestrator (scenario
values, against the ``<UnitDefinitions>`` of an FMU's model description) and the synthesis
(design specs, against ``models/units.yaml``, the file those definitions are generated from).
Both hand :func:`convert` a table in the shape :func:`load_units` returns.

The rule is FMI 2.0's (sec. 2.2.2): a value shown in a display unit is
``display = factor * value + offset`` of the variable's unit; a value in another unit with the
same SI base-unit exponents is converted through the base units
(``base = factor * value + offset``).
"""
from __future__ import annotations

from pathlib import Path

import yaml

from .declarations import MODELS_DIR, DeclarationError

__all__ = ["UNITS_FILE", "BASE_UNITS", "load_units", "convert", "choices", "mismatch"]

UNITS_FILE = MODELS_DIR / "units.yaml"
BASE_UNITS = ("kg", "m", "s", "A", "K", "mol", "cd", "rad")


def load_units(path: Path = UNITS_FILE) -> dict:
    """Read ``models/units.yaml``.

    Parameters
    ----------
    path : Path
        The units file.

    Returns
    -------
    dict
        ``{unit name: {"base": {exponent name: int}, "factor": float, "offset": float,
        "display": [{"name", "factor", "offset"}]}}`` (``"base": None`` in a table built from
        a model description whose unit has no ``<BaseUnit>``).
    """
    try:
        raw = yaml.safe_load(path.read_text())
    except OSError as e:
        raise DeclarationError(f"{path}: cannot read ({e.strerror})") from None
    except yaml.YAMLError as e:
        raise DeclarationError(f"{path}: YAML syntax error: {e}") from None
    if not isinstance(raw, dict):
        raise DeclarationError(f"{path}: top level must be a mapping of unit name -> definition")
    units = {}
    for name, spec in raw.items():
        spec = dict(spec or {})
        display = spec.pop("display", [])
        factor = float(spec.pop("factor", 1.0))
        offset = float(spec.pop("offset", 0.0))
        for k, e in spec.items():
            if k not in BASE_UNITS or not isinstance(e, int):
                raise DeclarationError(
                    f"{path}: unit '{name}': '{k}: {e}' is not an integer exponent of an SI base unit "
                    f"({', '.join(BASE_UNITS)})")
        disp = []
        for dsp in display:
            if "name" not in dsp:
                raise DeclarationError(f"{path}: unit '{name}': display unit without 'name'")
            disp.append({"name": str(dsp["name"]), "factor": float(dsp.get("factor", 1.0)),
                         "offset": float(dsp.get("offset", 0.0))})
        units[str(name)] = {"base": spec, "factor": factor, "offset": offset, "display": disp}
    return units


def convert(value: float, unit: str | None, declared: str | None, units: dict):
    """Convert ``value`` written in ``unit`` into the ``declared`` unit of a variable.

    Parameters
    ----------
    value : float
    unit : str or None
        The unit the value is written in; ``None`` or ``declared`` means no conversion.
    declared : str or None
        The variable's own unit.
    units : dict
        Unit table in the shape of :func:`load_units`.

    Returns
    -------
    float or None
        The value in ``declared``; ``None`` when ``unit`` is neither a display unit of
        ``declared`` nor a unit of the table with the same base-unit exponents.
    """
    if unit is None or unit == declared:
        return value
    u = units.get(declared) if declared else None
    if u is None:
        return None
    for du in u["display"]:
        if du["name"] == unit:
            return (value - du["offset"]) / du["factor"]
    other = units.get(unit)
    if other is None or not _same_quantity(u, other):   # unknown, or no <BaseUnit>
        return None
    base = other["factor"] * value + other["offset"]
    return (base - u["offset"]) / u["factor"]


def choices(declared: str | None, units: dict) -> list:
    """Units a value of a variable declared in ``declared`` may be written in.

    Returns
    -------
    list of str
        ``declared`` first (``"(none)"`` for a variable without unit), then its display units,
        then the other units of the table with the same base-unit exponents.
    """
    if not declared:
        return ["(none)"]
    out = [declared]
    u = units.get(declared)
    if u is None:
        return out
    out += [d["name"] for d in u["display"]]
    out += [name for name, o in units.items() if name != declared and _same_quantity(u, o)]
    return out


def _same_quantity(u: dict, o: dict) -> bool:
    """Do two unit-table entries both have a ``<BaseUnit>`` with the same exponents?"""
    return (u["base"] is not None and o["base"] is not None
            and all(u["base"].get(e, 0) == o["base"].get(e, 0) for e in BASE_UNITS))


def mismatch(a: str | None, table_a: dict, b: str | None, table_b: dict) -> str | None:
    """Why a value in unit ``a`` cannot be copied unchanged into a variable in unit ``b``, or None.

    A connection copies the value and converts nothing. Compatible: either side without a unit
    (FMI 2.0: not known, e.g. a generic port that takes any measurement), the same unit name, or
    two units with the same base-unit exponents, factor and offset.

    Parameters
    ----------
    a, b : str or None
        Units of the source and the destination.
    table_a, table_b : dict
        Their unit tables (shape of :func:`load_units`).
    """
    if a is None or b is None or a == b:
        return None
    ua, ub = table_a.get(a), table_b.get(b)
    if ua is None or ub is None or ua["base"] is None or ub["base"] is None:
        return "a unit without a definition cannot be compared"
    if not _same_quantity(ua, ub):
        return "different physical quantities"
    if (ua["factor"], ua["offset"]) != (ub["factor"], ub["offset"]):
        return "same quantity, different scale: a connection does not convert units"
    return None
