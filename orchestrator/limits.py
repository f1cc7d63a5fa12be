"""Scenario keys ``limits`` (validity checks of the models) and ``options`` (named choices).

``limits`` declares, per recorded variable, where a model's assumptions stop being true
(``docs/scenario-format.md``, *limits*; ``docs/nonlinear.md``)::

    limits:
      body.wheel_lift_front: {max: 0.0, meaning: "front wheel lift-off"}
      body.travel_front:     {abs_max: 0.1, meaning: "front bump stop"}
      "ctrl.u_unsat[1]":     {abs_max: 1500, meaning: "front actuator limit"}

A sample violates a limit when ``value > max``, ``value < min`` or ``|value| > abs_max``
(strict). The variables are recorded automatically; :func:`orchestrator.results.metrics`
evaluates the limits on every run and reports whether, when and by how much they were
exceeded.

``options`` names parameter sets that cases select by name::

    options:
      tyre_contact:
        linear:     {body: {tyre_contact: 0}}
        unilateral: {body: {tyre_contact: 1}}
    cases:
      nonlinear: {options: {tyre_contact: unilateral}}

The parameter blocks have the syntax of ``parameters`` (numbers, booleans, ``{value, unit}``,
lists; no ``gains``). Precedence: scenario gains < scenario values < selected options < case
gains < case values < sweep value.

This module knows no FMU: names are checked against the model descriptions by
:mod:`orchestrator.plan` (limits through ``record``, options through the case parameters,
:func:`orchestrator.plan.unmatched` for the rest).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from . import schema as _schema
from .errors import closest

_SCHEMA_LIMIT = _schema.keys("limits", "*")
_BOUNDS = ("min", "max", "abs_max")


@dataclass(frozen=True)
class Limit:
    """One validity limit on a recorded variable (or every element of an array).

    Attributes
    ----------
    variable : str
        ``instance.variable`` as written (an array base name covers every element).
    min, max, abs_max : float or None
        Bounds; a sample violates the limit when ``value < min``, ``value > max`` or
        ``|value| > abs_max``.
    meaning : str
        What a violation means physically (``"lift-off"``), for reports.
    path : str
        Key path in the scenario (for messages).
    """

    variable: str
    min: float | None
    max: float | None
    abs_max: float | None
    meaning: str
    path: str

    def describe(self) -> str:
        """The bound as text: ``"> 1"``, ``"|.| > 0.1"``, ``"< -2"`` (what is flagged)."""
        parts = []
        if self.max is not None:
            parts.append(f"> {self.max:g}")
        if self.min is not None:
            parts.append(f"< {self.min:g}")
        if self.abs_max is not None:
            parts.append(f"|.| > {self.abs_max:g}")
        return " or ".join(parts)

    def as_dict(self) -> dict:
        """Plain-data form (JSON, pickling to workers)."""
        return {"variable": self.variable, "min": self.min, "max": self.max,
                "abs_max": self.abs_max, "meaning": self.meaning}


def parse_limits(ck, raw, ref_of):
    """Check a ``limits:`` mapping.

    Parameters
    ----------
    ck : orchestrator.scenario._Checker
        Collects the problems.
    raw : dict or None
        The merged ``limits`` value.
    ref_of : callable
        ``ref_of(text, path) -> Ref or None`` (the scenario's reference parser).

    Returns
    -------
    limits : tuple of Limit
    refs : tuple of Ref
        The variables, for recording.
    """
    if raw is None:
        return (), ()
    if not isinstance(raw, dict):
        ck.add("limits", f"expected a mapping 'instance.variable' -> {{max|min|abs_max: number, "
               f"meaning: text}}, got {raw!r}")
        return (), ()
    limits, refs = [], []
    for key, spec in raw.items():
        kp = f"limits.{key}"
        ref = ref_of(key, kp)
        if ref is None:
            continue
        if not ck.keys(spec, _SCHEMA_LIMIT, kp):
            continue
        bounds = {}
        for b in _BOUNDS:
            if b in spec:
                v = spec[b]
                if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                    ck.add(f"{kp}.{b}", f"expected a finite number, got {v!r}")
                    continue
                bounds[b] = float(v)
        if not any(b in spec for b in _BOUNDS):
            ck.add(kp, f"a limit needs at least one of {', '.join(_BOUNDS)}, got {spec!r}")
            continue
        if "abs_max" in bounds and bounds["abs_max"] < 0:
            ck.add(f"{kp}.abs_max", f"abs_max must be >= 0, got {bounds['abs_max']!r}")
        if "min" in bounds and "max" in bounds and bounds["min"] > bounds["max"]:
            ck.add(kp, f"min {bounds['min']!r} is greater than max {bounds['max']!r}")
        meaning = spec.get("meaning", "")
        if not isinstance(meaning, str):
            ck.add(f"{kp}.meaning", f"expected a text, got {meaning!r}")
            meaning = str(meaning)
        limits.append(Limit(str(ref), bounds.get("min"), bounds.get("max"),
                            bounds.get("abs_max"), meaning or f"{ref} {_text(bounds)}", kp))
        refs.append(ref)
    return tuple(limits), tuple(refs)


def _text(bounds):
    return " / ".join(f"{k} {v:g}" for k, v in bounds.items())


def check_options(ck, raw, inst_names, param_block):
    """Check the ``options:`` mapping; return ``{option: {choice: ({inst: {var: ParamValue}})}}``.

    Parameters
    ----------
    ck : orchestrator.scenario._Checker
    raw : dict or None
    inst_names : collection of str
        Declared instances.
    param_block : callable
        The scenario's ``parameters`` checker, ``param_block(ck, block, path) -> (values,
        gains)``.

    Returns
    -------
    dict
    """
    out: dict = {}
    if raw is None:
        return out
    if not isinstance(raw, dict):
        ck.add("options", f"expected a mapping option -> {{choice: parameters}}, got {raw!r}")
        return out
    for opt, choices in raw.items():
        op = f"options.{opt}"
        if not isinstance(choices, dict) or not choices:
            ck.add(op, f"expected a mapping choice name -> parameters (e.g. "
                   f"{{linear: {{body: {{tyre_contact: 0}}}}}}), got {choices!r}")
            continue
        out[opt] = {}
        for choice, block in choices.items():
            cp = f"{op}.{choice}"
            if not isinstance(choice, str):
                ck.add(cp, f"choice names must be text, got {choice!r} (quote YAML words such "
                       "as on/off/yes/no, which YAML reads as booleans)")
                continue
            vals, gains = param_block(ck, block or {}, cp)
            for inst, (_, gp) in gains.items():
                ck.add(gp, "'gains' is not allowed inside an option (select a gains file in the "
                       "case's parameters)")
            for inst in vals:
                if inst not in inst_names:
                    ck.add(f"{cp}.{inst}", f"unknown instance '{inst}'{closest(inst, inst_names)}")
            out[opt][choice] = vals
    return out


def selected_values(ck, options: dict, selection, path: str) -> dict:
    """Parameter values of a case's ``options`` selection, merged in selection order.

    Parameters
    ----------
    ck : orchestrator.scenario._Checker
    options : dict
        From :func:`check_options`.
    selection : dict or None
        The case's ``options: {option: choice}``.
    path : str
        Key path of the selection (``cases.<name>.options``).

    Returns
    -------
    dict
        ``{instance: {variable: ParamValue}}``.
    """
    out: dict = {}
    if selection is None:
        return out
    if not isinstance(selection, dict):
        ck.add(path, f"expected a mapping option -> choice, got {selection!r}")
        return out
    for opt, choice in selection.items():
        sp = f"{path}.{opt}"
        if opt not in options:
            known = (", ".join(map(str, options))
                     or "none (declare them under the top-level 'options')")
            ck.add(sp, f"unknown option '{opt}'{closest(opt, options)}; options: {known}")
            continue
        if not isinstance(choice, str) or choice not in options[opt]:
            ck.add(sp, f"unknown choice {choice!r} for option '{opt}'"
                   f"{closest(choice, options[opt])}; choices: {', '.join(options[opt])}")
            continue
        for inst, vals in options[opt][choice].items():
            out.setdefault(inst, {}).update(vals)
    return out
