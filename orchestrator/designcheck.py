"""Does the controller run on the car it was designed for? (``design_mismatch``, issue 11)

A gains file written by the synthesis records the plant its design was computed for
(``"plant": {"model": "HalfCar", "parameters": {"m_s": 690.0, ...}, "units": {...}}``, SI).
For every case whose controller takes its parameters from a gains file, this module finds the
body instance the controller is wired to (through the connections), takes that instance's
parameter values as the case runs them (the scenario's value converted to SI, else the FMU's
start value, which the build generated from ``models/<Block>/model.yaml``) and compares them with
the recorded ones. Each difference is a problem naming both values and both files (exit code 2),
unless the scenario declares the study deliberate:

    design_mismatch:
      reason: "Monte-Carlo robustness of the nominal design"   # required text
      allow: [body.m_s, body.I_s]      # optional: only these may differ (default: any)

A sweep that varies a recorded parameter of the wired body (a robustness or Monte-Carlo study)
is a difference too. Two values are equal when ``|a - b| <= REL_TOL * max(|a|, |b|)``
(:data:`REL_TOL` = 1e-9: float noise of unit conversions, not a physical tolerance).
``metrics.json`` records, per case, the design the controller ran with and every difference
(``"design"``, see :func:`records`). Format: docs/scenario-format.md, "design_mismatch".

This module does not import the synthesis: the two meet only through the gains file.
"""
from __future__ import annotations

import json
import math
import re
import zipfile
from pathlib import Path

from .scenario import _display, fmu_key

__all__ = ["REL_TOL", "KEY", "check", "problems", "records"]

#: relative tolerance of the parameter comparison (float noise only)
REL_TOL = 1e-9
#: the scenario key declaring a deliberate mismatch
KEY = "design_mismatch"      # read and checked by orchestrator.scenario._design_mismatch


def _equal(a, b: float) -> bool:
    """``a`` (from a gains file: anything JSON) equals ``b`` within :data:`REL_TOL`."""
    if isinstance(a, bool) or not isinstance(a, (int, float)):
        return False
    try:
        a = float(a)
    except OverflowError:
        return False
    return a == b or abs(a - b) <= REL_TOL * max(abs(a), abs(b))


def _fmt(v, unit) -> str:
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        return f"{str(v)[:40]!r} (not a number)"
    if isinstance(v, int) and abs(v) > 1e300:
        return f"{str(v)[:20]}... (too large)"
    return f"{v:.10g}" + (f" {unit}" if isinstance(unit, str) and unit != "1" else "")


def _read_plant(path: Path):
    """``(record, None)``, ``(None, problem text)`` or ``(None, None)`` (nothing to check).

    ``path`` is a gains file, or a controller FMU built by the synthesis, which carries the
    same record in ``resources/design.json``.
    """
    try:
        if path.suffix == ".fmu":
            with zipfile.ZipFile(path) as z:
                if "resources/design.json" not in z.namelist():
                    return None, None      # a plain FMU: no design to check
                data = json.loads(z.read("resources/design.json"))
        else:
            data = json.loads(path.read_text())
    except (OSError, ValueError, zipfile.BadZipFile, KeyError):
        return None, None          # the loader reported it already (or the FMU is not ours)
    rec = data.get("plant") if isinstance(data, dict) else None
    if (not isinstance(rec, dict) or not isinstance(rec.get("model"), str)
            or not isinstance(rec.get("parameters"), dict)):
        return None, ("does not record the plant it was designed for (no \"plant\": {\"model\", "
                      "\"parameters\"}); recompute it: make gains, or python -m synthesis "
                      "design SPEC.yaml")
    return {"design": data.get("design", path.stem), "model": rec["model"],
            "parameters": rec["parameters"],
            "units": rec["units"] if isinstance(rec.get("units"), dict) else {},
            "measurements": ([str(m) for m in rec["measurements"]]
                             if isinstance(rec.get("measurements"), list) else None),
            "kcols": _kcols(data.get("parameters")),
            "spec": data.get("spec") if isinstance(data.get("spec"), str)
            else (data.get("spec") or {}).get("file")}, None


_K = re.compile(r"K\[(\d+),(\d+)\]$")


def _kcols(params):
    """How many measurements a gain uses: the last column ``j`` with a nonzero ``K[i,j]`` of
    ``{name: value}`` (a gains file's ``"parameters"``, or a controller FMU's start values);
    None when nothing names a gain."""
    if not isinstance(params, dict):
        return None
    cols = [int(m.group(2)) for k, v in params.items() if (m := _K.match(str(k)))
            and isinstance(v, (int, float)) and not isinstance(v, bool) and v != 0]
    named = any(_K.match(str(k)) for k in params)
    return (max(cols) if cols else 0) if named else None


def _wiring(scen, plan, idx, ctrl: str, body: str, rec) -> list:
    """The controller's measurements as the design assumed them, against the connections.

    A static output feedback design records which body outputs it measures, in order
    (``"measurements": ["x[1]", "x[2]", "x[4]"]``: ``y[1] = x[1]``, ``y[2] = x[2]``,
    ``y[3] = x[4]``); a state feedback design measures the full state (``y[i] = x[i]`` for
    every element of the body's ``x``). Each ``ctrl.y[i]`` the design uses must be driven by
    that body output; anything else (another output, another instance, unconnected) is a
    difference ``{"parameter": "ctrl.y[i]", "design": "body.x[4]", "run": "body.x[3]" or None,
    "unit": None, "where": ..., "wiring": True}``.
    """
    from .plan import model_info, scalar_connections
    cinfo = model_info(plan.instances[idx[ctrl]].fmu)
    binfo = model_info(plan.instances[idx[body]].fmu)
    ys = cinfo.scalars("y")
    ncols = rec.get("kcols")
    if ncols is None:               # a controller FMU built by the synthesis: its start values
        starts = {}
        for n, v in cinfo.vars.items():
            try:
                starts[n] = float(v.start)
            except (TypeError, ValueError):
                pass
        ncols = _kcols(starts) or 0
    meas = rec["measurements"]
    # output feedback: the recorded measurements; state feedback (the gain has a column per
    # state, more than the plant's measurements): the body's state x in order
    expected = meas if meas and ncols <= len(meas) else binfo.scalars("x")
    expected = expected[:ncols]
    if not ys or not expected:
        return []                   # not the project's Controller / body, or a zero gain
    infos = {i.name: model_info(i.fmu) for i in plan.instances}
    driven = {b: (f"{si}.{a}", f"{scen.origin(c.path)}: {c.path}")   # ctrl.y[i] -> source, key
              for si, a, di, b, c in scalar_connections(scen, infos) if di == ctrl}
    out = []
    for i, m in enumerate(expected):
        y = f"y[{i + 1}]"
        want = f"{body}.{m}"
        got, where = driven.get(y, (None, "no connection"))
        if got != want:
            out.append({"parameter": f"{ctrl}.{y}", "design": want, "run": got, "unit": None,
                        "where": where, "wiring": True})
    return out


def _wired(scen, ctrl: str) -> list:
    """Instances connected to ``ctrl`` (either direction), in connection order."""
    out = []
    for c in scen.connections:
        other = (c.src.instance if c.dst.instance == ctrl else
                 c.dst.instance if c.src.instance == ctrl else None)
        if other is not None and other != ctrl and other not in out:
            out.append(other)
    return out


def _sweep_text(scen, ref) -> str:
    sw = scen.sweep
    vary = next((e for e in sw.vary if e.ref.instance == ref.instance
                 and e.ref.variable == ref.variable), None)
    if vary is not None:
        lo, hi = min(vary.values), max(vary.values)
        what = (f"x{lo:.4g} .. x{hi:.4g} of the nominal value" if vary.relative else
                f"{lo:.6g} .. {hi:.6g}" + (f" {vary.unit}" if vary.unit else ""))
        return f"{len(vary.values)} values, {what}"
    vals = [float(v) for v in sw.values]
    return f"{len(vals)} values, {min(vals):.6g} .. {max(vals):.6g}" + (f" {sw.unit}" if sw.unit else "")


def _analyse(scen, plans) -> dict:
    """``{case: [entry, ...]}``: one entry per designed controller of the case (gains file, or
    a synthesis-built controller FMU without one)."""
    from .plan import model_info
    out = {}
    for plan in plans:
        case = scen.case(plan.case)
        idx = {inst.name: i for i, inst in enumerate(plan.instances)}
        entries = []
        designs = []      # (controller instance, gains file or FMU, scenario key path)
        for ctrl, vals in case.parameters.items():
            srcs = {}
            for pv in vals.values():
                if pv.source != "scenario":
                    srcs.setdefault(pv.source, pv.path)
            designs += [(ctrl, Path(src).resolve(), key) for src, key in srcs.items()]
        with_gains = {d[0] for d in designs}
        # a controller FMU built by the synthesis (Controller_<design>.fmu) without a gains file
        for inst in plan.instances:
            if inst.name not in with_gains:
                designs.append((inst.name, Path(inst.fmu), fmu_key(scen, plan.case, inst.name)))
        for ctrl, gpath, key in designs:
            rec, bad = _read_plant(gpath)
            if rec is None and bad is None and gpath.suffix == ".fmu":
                continue
            entry = {"controller": ctrl, "gains": _display(gpath), "key": key,
                     "design": rec["design"] if rec else gpath.stem, "body": None,
                     "plant": rec["model"] if rec else None, "differences": []}
            entries.append(entry)
            if rec is None:
                if bad:
                    entry["problem"] = bad
                continue
            entry["spec"] = rec["spec"]
            wired = [w for w in _wired(scen, ctrl) if w in idx]
            match = [w for w in wired
                     if plan.instances[idx[w]].model_identifier == rec["model"]
                     or plan.instances[idx[w]].model_identifier.startswith(rec["model"] + "_")]
            if not match:
                models = ", ".join(f"'{w}' ({plan.instances[idx[w]].model_identifier})"
                                   for w in wired) or "no instance"
                entry["problem"] = (f"was designed for a {rec['model']}, but '{ctrl}' is "
                                    f"wired to {models}")
                continue
            body = match[0]
            entry["body"] = body
            inst = plan.instances[idx[body]]
            info = model_info(inst.fmu)
            vrs, values = plan.real_params[idx[body]]
            given = dict(zip((int(v) for v in vrs), (float(x) for x in values)))
            bvals = case.parameters.get(body, {})
            swept = {t.variable: t for t in (scen.sweep.targets if scen.sweep else ())
                     if t.instance == body}
            for name, dv in rec["parameters"].items():
                unit = rec["units"].get(name)
                vi = info.vars.get(name)
                d = {"parameter": f"{body}.{name}", "design": dv, "unit": unit}
                if vi is None or vi.causality != "parameter":
                    d.update(run=None, where=f"{_display(inst.fmu)} has no parameter '{name}'")
                    entry["differences"].append(d)
                    continue
                if vi.vr in given:
                    run = given[vi.vr]
                    pv = bvals.get(name)
                    where = (f"{scen.origin(pv.path)}: {pv.path}" if pv is not None
                             else "the scenario")
                else:
                    try:
                        run = float(vi.start)
                    except (TypeError, ValueError):
                        run = math.nan
                    where = f"start value of {_display(inst.fmu)}"
                if name in swept:
                    d.update(run=run, where=f"{scen.origin(swept[name].path)}: "
                             f"{swept[name].path}", swept=_sweep_text(scen, swept[name]))
                    entry["differences"].append(d)
                elif not _equal(dv, run):
                    d.update(run=run, where=where)
                    entry["differences"].append(d)
            entry["differences"] += _wiring(scen, plan, idx, ctrl, body, rec)
        out[plan.case] = entries
    return out


def _allowed(scen, param: str) -> bool:
    dm = getattr(scen, "design_mismatch", None)
    if not dm:
        return False
    return dm["allow"] is None or any(str(r) == param for r in dm["allow"])


def problems(scen, plans) -> list:
    """Every difference between a controller's design plant and the body it drives.

    Parameters
    ----------
    scen : Scenario
    plans : list of Plan
        One per case (:func:`orchestrator.plan.validate`).

    Returns
    -------
    list of Problem
        Empty when every design matches its body or the differences are declared deliberate.
    """
    from .errors import Problem
    out = []
    for case, entries in _analyse(scen, plans).items():
        for e in entries:
            file = scen.origin(e["key"])
            head = f"case '{case}': design '{e['design']}' ({e['gains']})"
            if "problem" in e:
                out.append(Problem(file, e["key"], f"{head} {e['problem']}"))
                continue
            for d in e["differences"]:
                if _allowed(scen, d["parameter"]):
                    continue
                if d.get("wiring"):
                    src = (f"'{d['parameter']}' is driven by '{d['run']}' ({d['where']})"
                           if d["run"] is not None else f"'{d['parameter']}' is not connected")
                    msg = (f"measures '{d['design']}' as {d['parameter'].split('.', 1)[1]} "
                           f"(the design's measurements), but {src}")
                elif d["run"] is None:
                    msg = f"was designed for {e['plant']} {d['parameter'].split('.', 1)[1]} = " \
                          f"{_fmt(d['design'], d['unit'])}, but {d['where']}"
                elif "swept" in d:
                    msg = (f"was designed for {d['parameter']} = {_fmt(d['design'], d['unit'])}, "
                           f"but the sweep varies it ({d['swept']}; {d['where']})")
                else:
                    msg = (f"was designed for {d['parameter']} = {_fmt(d['design'], d['unit'])}, "
                           f"but '{e['controller']}' drives '{e['body']}' with "
                           f"{_fmt(d['run'], d['unit'])} ({d['where']})")
                out.append(Problem(file, e["key"], f"{head} {msg}; declare `{KEY}:` for a "
                                   "deliberate robustness study (docs/scenario-format.md)"))
    return out


def check(scen, plans) -> None:
    """Raise :class:`~orchestrator.errors.ScenarioError` with :func:`problems`, if any (every
    command that trusts a scenario's designs: ``validate``, ``run``, ``export-ssp``)."""
    found = problems(scen, plans)
    if found:
        from .errors import ScenarioError
        raise ScenarioError(found)


def validated(path, out_dir=None, budget=None):
    """:func:`orchestrator.plan.validate` and then :func:`check`: the scenario of every command
    that trusts its designs (``validate``, ``run``, ``export-ssp``).

    Returns
    -------
    (Scenario, list of Plan)

    Raises
    ------
    ScenarioError
    """
    from .plan import validate
    scen, plans = validate(path, out_dir, budget)
    check(scen, plans)
    return scen, plans


def records(scen, plans) -> dict:
    """What ``metrics.json`` records per case about the design its controller ran with.

    Returns
    -------
    dict
        ``{case: None or {"controller", "gains", "design", "spec", "plant", "body",
        "differences": [{"parameter", "design", "run", "unit", "where"[, "swept"]}],
        "allowed": {"reason", "allow"} or None}}``; None for a case without a gains-file
        controller (e.g. passive).
    """
    out = {}
    dm = getattr(scen, "design_mismatch", None)
    for case, entries in _analyse(scen, plans).items():
        recs = []
        for e in entries:
            r = {k: e.get(k) for k in ("controller", "gains", "design", "spec", "plant", "body")}
            r["differences"] = [{k: v for k, v in d.items()} for d in e["differences"]]
            r["allowed"] = ({"reason": dm["reason"],
                             "allow": None if dm["allow"] is None else [str(x) for x in dm["allow"]]}
                            if dm and r["differences"] else None)
            recs.append(r)
        out[case] = None if not recs else (recs[0] if len(recs) == 1 else recs)
    return out
