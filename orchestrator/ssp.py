"""Export one case of a scenario as an SSP 1.0 archive (System Structure and Parameterization).

``python -m orchestrator export-ssp SCENARIO [--case NAME] [--sweep-value V] -o FILE.ssp``

The archive holds

* ``SystemStructure.ssd``: one ``<ssd:Component>`` per instance (``source="resources/X.fmu"``),
  its connectors (every connected input/output and every recorded output, typed ``ssc:Real``
  without a ``unit`` attribute: SSP 1.0 then takes the FMU variable's unit, so the units of
  the model descriptions apply, a generic port's none),
  the case's parameter values (scenario values, gains files, sweep value; already converted to
  the variables' SI units) as an inline ``<ssd:ParameterValues>`` parameter set, one
  ``<ssd:Connection>`` per scalar connection (array connections are expanded element by element)
  and a ``<ssd:DefaultExperiment>`` with the scenario's start and stop time. The communication
  step has no standard SSP 1.0 element: it is written as the Open Simulation Platform annotation
  ``<osp:FixedStepAlgorithm baseStepSize=...>`` (read by libcosim; see :func:`libcosim_step`)
  and as the ``com.ev-suspension-cosim`` annotation ``<evs:Experiment step=... algorithm=...>``;
* ``resources/<file>.fmu``: each FMU the case uses, once (two instances of one FMU share it).

The SSD is validated against the SSP 1.0 XML schema shipped with fmpy (``<fmpy>/ssp/schema``)
before anything is written; the archive is written to a temporary file in the target folder
and renamed (``os.replace``), so a failed export leaves nothing behind.

What an SSP cannot express is left to the importing tool: the master algorithm. The
orchestrator's semantics (``docs/scenario-format.md``, "Master algorithm") resolve direct
feedthrough within a communication point; a fixed-step Jacobi importer such as libcosim reads
feedthrough outputs one step late (``docs/using-elsewhere.md`` derives the consequence).
"""
from __future__ import annotations

import hashlib
import zipfile
from dataclasses import dataclass
from pathlib import Path

from models.atomic import atomic_file

from .errors import Problem, ScenarioError

SSD_NS = "http://ssp-standard.org/SSP1/SystemStructureDescription"
SSC_NS = "http://ssp-standard.org/SSP1/SystemStructureCommon"
SSV_NS = "http://ssp-standard.org/SSP1/SystemStructureParameterValues"
OSP_NS = "https://opensimulationplatform.com/SSP/OSPAnnotations"
EVS_NS = "https://github.com/ev-suspension-cosim/annotations"
EVS_TYPE = "com.ev-suspension-cosim"

@dataclass(frozen=True)
class ParameterBinding:
    """One parameter value of one instance, by FMI variable name.

    Attributes
    ----------
    name : str
        FMI variable name (``K[1,2]`` for array elements).
    type : str
        ``Real``, ``Integer`` or ``Boolean``.
    value : float, int or bool
        In the variable's own (SI) unit.
    """

    name: str
    type: str
    value: object


@dataclass(frozen=True)
class SystemDescription:
    """Everything an SSP export (or another importer) needs for one case, by name.

    Attributes
    ----------
    name : str
        System name (``<scenario>_<case>``).
    instances : tuple of (str, Path)
        Instance name and its FMU file, in declaration order.
    connectors : dict
        ``instance -> tuple of (variable, kind)`` with kind ``input`` or ``output``.
    connections : tuple of (str, str, str, str)
        ``(src_instance, src_variable, dst_instance, dst_variable)``, scalar.
    parameters : dict
        ``instance -> tuple of ParameterBinding``.
    start, stop, step : float
    algorithm : str
        The scenario's master algorithm (informative for other tools).
    record : tuple of (str, str)
        Recorded ``(instance, variable)`` pairs.
    gs_order : tuple of str
        Gauss-Seidel stepping order of the instances (orchestrator semantics).
    """

    name: str
    instances: tuple
    connectors: dict
    connections: tuple
    parameters: dict
    start: float
    stop: float
    step: float
    algorithm: str
    record: tuple
    gs_order: tuple


def describe(scenario, case=None, sweep_value=None) -> SystemDescription:
    """Resolve one case of a scenario into a :class:`SystemDescription`.

    Parameters
    ----------
    scenario : str or Path
        The scenario YAML file.
    case : str, optional
        Case name; required when the scenario has more than one case.
    sweep_value : float, optional
        For a scenario with a sweep: the sweep value (in the sweep's unit) to bind; required
        then, and must be one of the sweep's values.

    Returns
    -------
    SystemDescription

    Raises
    ------
    ScenarioError
        The same problems ``python -m orchestrator validate`` reports, or a missing/unknown
        ``--case`` / ``--sweep-value``.
    """
    from .designcheck import validated
    from .plan import case_plan, model_info, resolve, scalar_connections

    # the gains checked against the body they drive, as `validate` checks them (an SSP of a
    # mismatched design would carry the trap to another tool)
    scen, plans = validated(scenario)
    f = str(scen.path)
    plan = case_plan(scen, plans, case)
    case = plan.case
    if scen.sweep is not None:
        vals = list(scen.sweep.values)
        if sweep_value is None:
            raise ScenarioError([Problem(f, "sweep", f"the scenario sweeps '{scen.sweep.name}' "
                                         f"over {len(vals)} values; an SSP holds one parameter "
                                         f"set: choose one with --sweep-value (one of "
                                         f"{', '.join(f'{v:g}' for v in vals)})")])
        hit = [v for v in vals if abs(v - sweep_value) <= 1e-12 * max(1.0, abs(v))]
        if not hit:
            raise ScenarioError([Problem(f, "--sweep-value", f"{sweep_value:g} is not a value "
                                         f"of the sweep '{scen.sweep.name}' ("
                                         f"{', '.join(f'{v:g}' for v in vals)})")])
        (plan,) = resolve(scen, sweep_value=hit[0], case=case)
    elif sweep_value is not None:
        raise ScenarioError([Problem(f, "--sweep-value", "the scenario has no sweep")])

    c = scen.case(case)
    infos = {i.name: model_info(i.fmu) for i in plan.instances}
    conns = []
    connectors: dict = {i.name: {} for i in plan.instances}
    for si, a, di, b, _ in scalar_connections(scen, infos):
        conns.append((si, a, di, b))
        connectors[si][a] = "output"
        connectors[di][b] = "input"
    record = []
    for r in scen.record:
        for n in infos[r.instance].scalars(r.variable):
            record.append((r.instance, n))
            if infos[r.instance].vars[n].causality == "output":
                connectors[r.instance].setdefault(n, "output")
    params: dict = {}
    for k, inst in enumerate(plan.instances):
        info = infos[inst.name]
        by_vr = {}
        for v in info.vars.values():
            by_vr.setdefault((v.type, v.vr), v.name)
        out = []
        for (vrs, vals), typ in ((plan.real_params[k], "Real"), (plan.int_params[k], "Integer"),
                                 (plan.bool_params[k], "Boolean")):
            for vr, val in zip(vrs.tolist(), vals.tolist()):
                name = by_vr[(typ, int(vr))]
                val = float(val) if typ == "Real" else (int(val) if typ == "Integer"
                                                          else bool(val))
                out.append(ParameterBinding(name, typ, val))
        params[inst.name] = tuple(out)

    return SystemDescription(
        name=f"{scen.name}_{case}",
        instances=tuple((i.name, Path(c.instances[i.name]).resolve()) for i in plan.instances),
        connectors={n: tuple(sorted(d.items(), key=lambda kv: infos[n].vars[kv[0]].vr))
                    for n, d in connectors.items()},
        connections=tuple(conns), parameters=params,
        start=plan.start, stop=plan.stop, step=plan.step, algorithm=plan.algorithm,
        record=tuple(record), gs_order=tuple(plan.instances[i].name for i in plan.gs_order))


def _resource_names(instances) -> dict:
    """``fmu path -> resources/<name>.fmu``; equal files share one entry, clashes get a suffix."""
    out: dict = {}
    taken: dict = {}
    for _, fmu in instances:
        key = str(fmu)
        if key in out:
            continue
        digest = hashlib.sha256(Path(fmu).read_bytes()).hexdigest()
        stem, name = Path(fmu).stem, Path(fmu).name
        k = 1
        while name in taken and taken[name] != digest:
            k += 1
            name = f"{stem}_{k}.fmu"
        taken[name] = digest
        out[key] = f"resources/{name}"
    return out


def _fmt(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    return repr(float(v))     # shortest repr: round-trips exactly


def libcosim_step(step: float):
    """The ``osp:FixedStepAlgorithm baseStepSize`` that makes libcosim step exactly ``step``.

    libcosim counts time in integer nanoseconds and converts the annotation with a truncating
    ``duration_cast``: ``1.3e-4`` (``1.3e-4 * 1e9 = 129999.99999999999``) would become
    129999 ns. The returned value is the nearest double at or above ``step`` whose product
    with 1e9 truncates to the intended number of nanoseconds (at most a few ulps above
    ``step``; the exact step stays in the ``com.ev-suspension-cosim`` annotation).

    Parameters
    ----------
    step : float
        Seconds.

    Returns
    -------
    float or None
        ``None`` when ``step`` is not a whole number of nanoseconds (libcosim cannot represent
        it; the annotation is then omitted).
    """
    import math
    ns = round(step * 1e9)
    if ns < 1 or abs(ns - step * 1e9) > 1e-6 * step * 1e9:
        return None
    v = step
    for _ in range(64):
        if math.floor(v * 1e9) == ns:
            return v
        v = math.nextafter(v, math.inf)
    return None


def ssd_xml(desc: SystemDescription, sources: dict) -> bytes:
    """The ``SystemStructure.ssd`` document of a :class:`SystemDescription`.

    Parameters
    ----------
    desc : SystemDescription
    sources : dict
        ``str(fmu path) -> source URI`` inside the archive (``resources/X.fmu``).

    Returns
    -------
    bytes
        UTF-8 XML.
    """
    from lxml import etree

    E = lambda ns, tag, **kw: etree.Element(f"{{{ns}}}{tag}", **kw)  # noqa: E731
    nsmap = {"ssd": SSD_NS, "ssc": SSC_NS, "ssv": SSV_NS, "osp": OSP_NS, "evs": EVS_NS}
    root = etree.Element(f"{{{SSD_NS}}}SystemStructureDescription", nsmap=nsmap,
                         version="1.0", name=desc.name,
                         generationTool="ev-suspension-cosim orchestrator export-ssp")
    system = etree.SubElement(root, f"{{{SSD_NS}}}System", name=desc.name)
    elements = etree.SubElement(system, f"{{{SSD_NS}}}Elements")
    for name, fmu in desc.instances:
        comp = etree.SubElement(elements, f"{{{SSD_NS}}}Component", name=name,
                                type="application/x-fmu-sharedlibrary",
                                source=sources[str(fmu)])
        cons = desc.connectors.get(name, ())
        if cons:
            ce = etree.SubElement(comp, f"{{{SSD_NS}}}Connectors")
            for var, kind in cons:
                c = etree.SubElement(ce, f"{{{SSD_NS}}}Connector", name=var, kind=kind)
                c.append(E(SSC_NS, "Real"))
        ps = desc.parameters.get(name, ())
        if ps:
            pb = etree.SubElement(comp, f"{{{SSD_NS}}}ParameterBindings")
            b = etree.SubElement(pb, f"{{{SSD_NS}}}ParameterBinding")
            pv = etree.SubElement(b, f"{{{SSD_NS}}}ParameterValues")
            pset = etree.SubElement(pv, f"{{{SSV_NS}}}ParameterSet", version="1.0",
                                    name=f"{desc.name}.{name}")
            plist = etree.SubElement(pset, f"{{{SSV_NS}}}Parameters")
            for p in ps:
                pe = etree.SubElement(plist, f"{{{SSV_NS}}}Parameter", name=p.name)
                pe.append(E(SSV_NS, p.type, value=_fmt(p.value)))
    if desc.connections:
        ce = etree.SubElement(system, f"{{{SSD_NS}}}Connections")
        for si, sv, di, dv in desc.connections:
            etree.SubElement(ce, f"{{{SSD_NS}}}Connection", startElement=si, startConnector=sv,
                             endElement=di, endConnector=dv)
    de = etree.SubElement(root, f"{{{SSD_NS}}}DefaultExperiment", startTime=_fmt(desc.start),
                          stopTime=_fmt(desc.stop))
    ann = etree.SubElement(de, f"{{{SSD_NS}}}Annotations")
    osp_step = libcosim_step(desc.step)
    if osp_step is not None:
        a1 = etree.SubElement(ann, f"{{{SSC_NS}}}Annotation", type="com.opensimulationplatform")
        alg = etree.SubElement(a1, f"{{{OSP_NS}}}Algorithm")
        etree.SubElement(alg, f"{{{OSP_NS}}}FixedStepAlgorithm", baseStepSize=_fmt(osp_step))
    a2 = etree.SubElement(ann, f"{{{SSC_NS}}}Annotation", type=EVS_TYPE)
    etree.SubElement(a2, f"{{{EVS_NS}}}Experiment", step=_fmt(desc.step),
                     algorithm=desc.algorithm, order=" ".join(desc.gs_order))
    return etree.tostring(root, xml_declaration=True, encoding="UTF-8", pretty_print=True)


def schema_dir() -> Path:
    """The SSP 1.0 XML schema folder shipped inside the fmpy package."""
    import fmpy
    return Path(fmpy.__file__).resolve().parent / "ssp" / "schema"


def validate_ssd(xml: bytes) -> list:
    """Validate an SSD document against the SSP 1.0 schemas shipped with fmpy.

    The document against ``SystemStructureDescription.xsd``; every inline
    ``ssv:ParameterSet`` against ``SystemStructureParameterValues.xsd``.

    Parameters
    ----------
    xml : bytes

    Returns
    -------
    list of str
        Schema violations (empty when valid), each with its line number.
    """
    import copy

    from lxml import etree
    d = schema_dir()
    ssd = etree.XMLSchema(etree.parse(str(d / "SystemStructureDescription.xsd")))
    ssv = etree.XMLSchema(etree.parse(str(d / "SystemStructureParameterValues.xsd")))
    doc = etree.fromstring(xml)
    errors = []
    if not ssd.validate(doc):
        errors += [f"line {e.line}: {e.message}" for e in ssd.error_log]
    # the SSD schema admits any content inside ssd:ParameterValues (processContents="lax",
    # the ssv schema is not imported): validate each inline ssv:ParameterSet on its own
    for ps in doc.iter(f"{{{SSV_NS}}}ParameterSet"):
        if not ssv.validate(etree.ElementTree(copy.deepcopy(ps))):
            errors += [f"line {ps.sourceline}: {e.message}" for e in ssv.error_log]
    return errors


def export_ssp(scenario, output, case=None, sweep_value=None) -> Path:
    """Write one case of a scenario as an SSP 1.0 archive.

    Parameters
    ----------
    scenario : str or Path
        The scenario YAML file.
    output : str or Path
        The ``.ssp`` file to write (its folder is created if needed).
    case : str, optional
        Case name (required when the scenario has several cases).
    sweep_value : float, optional
        The sweep value to bind, for scenarios with a sweep.

    Returns
    -------
    Path
        The archive written.

    Raises
    ------
    ScenarioError
        Bad scenario (the problems ``validate`` reports), unknown case or sweep value, or an
        output name not ending in ``.ssp``. Nothing is written.
    """
    output = Path(output)
    if output.suffix.lower() != ".ssp":
        raise ScenarioError([Problem(str(output), "-o", f"'{output.name}': an SSP archive must "
                                     "have the extension .ssp")])
    for parent in [output.parent, *output.parent.parents]:
        if parent.exists():
            if not parent.is_dir():
                raise ScenarioError([Problem(str(output), "-o", f"'{parent}' is a file, not a "
                                             "folder: cannot write the archive under it")])
            break
    desc = describe(scenario, case, sweep_value)
    sources = _resource_names(desc.instances)
    xml = ssd_xml(desc, sources)
    errors = validate_ssd(xml)
    if errors:   # a bug in this exporter, not a user error
        raise RuntimeError("the generated SystemStructure.ssd violates the SSP 1.0 schema:\n  "
                           + "\n  ".join(errors))
    with atomic_file(output) as f:       # mode as open() would give it (not mkstemp's 0600)
        with zipfile.ZipFile(f, "w", zipfile.ZIP_DEFLATED) as z:
            z.writestr("SystemStructure.ssd", xml)
            written = set()
            for fmu, arc in sorted(sources.items(), key=lambda kv: kv[1]):
                if arc in written:      # another path to identical bytes
                    continue
                written.add(arc)
                # FMUs are zip files already: stored, not recompressed
                z.write(fmu, arc, compress_type=zipfile.ZIP_STORED)
    return output
