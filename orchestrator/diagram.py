"""Block diagram of one case: ``python -m orchestrator diagram FILE.yaml [--case NAME] -o OUT``.

The wired system as a Simulink user would draw it (docs/scenario-format.md, "Block diagram"):

* one block per instance: its name, its FMU file, the parameters the case sets (as written,
  with their units; values from a gains file are summarised as that file), and, in the block's
  header, its place in the master's evaluation order (Gauss-Seidel: the stepping order from
  ``<ModelStructure>``; Jacobi: the propagation level of its outputs);
* its input ports on the left and output ports on the right, by name, arrays as one port
  (``x[1..8]``);
* one arrow per connection, an array connection drawn once with its width;
* direct-feedthrough chains made visible: a connected output that depends on connected
  inputs (``<ModelStructure>`` dependencies) passes a value through its block within one
  communication point; the arrows into those inputs and out of those outputs are drawn bold in
  orange and the ports at their ends shaded (the path the master resolves level by level
  at each communication point, e.g. body.x -> ctrl.y => ctrl.u -> body.F_act);
* below the blocks, the order in words (stepping order and propagation levels).

Drawn by Graphviz (the ``graphviz`` Python package and the ``dot`` program): ``.svg``,
``.png`` or ``.pdf`` from the output's suffix, written atomically.
"""
from __future__ import annotations

import html
import re
from collections import OrderedDict
from pathlib import Path

from .errors import Problem, ScenarioError

FORMATS = ("svg", "png", "pdf")
#: Colour of direct-feedthrough ports and arrows.
FEEDTHROUGH = "#d95f02"
_HEADER = "#dde6f3"
_PORT_FT = "#fde3cf"
_ELEM = re.compile(r"^(.*)\[(\d+(?:,\d+)*)\]$")


class DiagramToolError(Exception):
    """Graphviz (the Python package or the ``dot`` program) is missing or failed."""


def _base(name):
    """``("x", (3,))`` for ``x[3]``, ``("m_s", ())`` for a scalar."""
    m = _ELEM.match(name)
    if not m:
        return name, ()
    return m.group(1), tuple(int(i) for i in m.group(2).split(","))


def _port_id(kind, base):
    return kind + "_" + re.sub(r"[^A-Za-z0-9_]", "_", base)


def _ports(info, causality):
    """``{base: [element names]}`` of an FMU's inputs or outputs, in value-reference order."""
    out = OrderedDict()
    for name, v in sorted(info.vars.items(), key=lambda kv: kv[1].vr):
        if v.causality == causality:
            out.setdefault(_base(name)[0], []).append(name)
    return out


def _port_label(base, elems):
    if len(elems) == 1 and elems[0] == base:
        return base
    idx = sorted(_base(e)[1] for e in elems)
    if all(len(i) == 1 for i in idx):
        return f"{base}[{idx[0][0]}..{idx[-1][0]}]" if len(idx) > 1 else f"{base}[{idx[0][0]}]"
    return f"{base}[{','.join(map(str, idx[0]))}..{','.join(map(str, idx[-1]))}]"


def _fmt_value(pv):
    v = pv.value
    if isinstance(v, bool):
        s = "true" if v else "false"
    elif isinstance(v, float):
        s = f"{v:.6g}"
    else:
        s = str(v)
    return s + (f" {pv.unit}" if pv.unit else "")


class Diagram:
    """The diagram of one case, as data (what is drawn) and as Graphviz source.

    Parameters
    ----------
    scen : Scenario
    plan : Plan
        The case's plan (``orchestrator.plan.validate``).

    Attributes
    ----------
    blocks : list of dict
        Per instance: ``name``, ``fmu`` (file name), ``order`` (header text), ``parameters``
        (lines), ``gains`` (file names), ``inputs``/``outputs`` (``[(base, label,
        feedthrough)]``).
    edges : list of dict
        Per drawn connection: ``src``, ``src_port``, ``dst``, ``dst_port`` (bases), ``width``
        (scalar connections it stands for), ``feedthrough``.
    order_text : str
        The evaluation order in words.
    """

    def __init__(self, scen, plan):
        from .plan import model_info, scalar_connections
        self.scen, self.plan = scen, plan
        case = scen.case(plan.case)
        infos = {i.name: model_info(i.fmu) for i in plan.instances}
        names = [i.name for i in plan.instances]
        swept = {str(t) for t in scen.sweep.targets} if scen.sweep is not None else set()
        # connections, scalar, and which inputs / outputs are connected
        scalar = [(si, a, di, b) for si, a, di, b, _ in scalar_connections(scen, infos)]
        conn_in = {(d, b) for _, _, d, b in scalar}
        conn_out = {(s, a) for s, a, _, _ in scalar}
        # direct-feedthrough chains (ModelStructure dependencies): a connected output that
        # depends on connected inputs passes a value through its block within one
        # communication point; those ports, and the arrows into and out of them, are marked
        ft_in = {n: set() for n in names}
        ft_out = {n: set() for n in names}
        for n in names:
            for vname, v in infos[n].vars.items():
                if v.causality != "output" or (n, vname) not in conn_out:
                    continue
                dep = {u for u in (v.depends_on or ()) if (n, u) in conn_in}
                if dep:
                    ft_out[n].add(vname)
                    ft_in[n].update(dep)
        order = self._order(names, infos)
        # array elements grouped per (src base, dst base): one arrow with its width
        groups = OrderedDict()
        for s, a, d, b in scalar:
            groups.setdefault((s, _base(a)[0], d, _base(b)[0]), []).append((a, b))
        self.edges = []
        for (s, sb, d, db), pairs in groups.items():
            self.edges.append({"src": s, "src_port": sb, "dst": d, "dst_port": db,
                               "width": len(pairs),
                               "feedthrough": any(b in ft_in[d] or a in ft_out[s]
                                                  for a, b in pairs)})
        # the ports at both ends of the chain's arrows are shaded
        marked_in = {(e["dst"], e["dst_port"]) for e in self.edges if e["feedthrough"]}
        marked_out = {(e["src"], e["src_port"]) for e in self.edges if e["feedthrough"]}
        self.blocks = []
        for n in names:
            info = infos[n]
            params, gains = [], OrderedDict()
            for var, pv in (case.parameters.get(n) or {}).items():
                if pv.source != "scenario":
                    gains.setdefault(Path(pv.source).name, []).append(var)
                elif f"{n}.{var}" in swept:
                    params.append(f"{var} = swept ({scen.sweep.name}"
                                  + (f", {scen.sweep.unit}" if scen.sweep.unit else "") + ")")
                else:
                    params.append(f"{var} = {_fmt_value(pv)}")
            for t in sorted(swept):
                inst, var = t.split(".", 1)
                if inst == n and var not in (case.parameters.get(n) or {}):
                    params.append(f"{var} = swept ({scen.sweep.name}"
                                  + (f", {scen.sweep.unit}" if scen.sweep.unit else "") + ")")
            ins = [(b, _port_label(b, e), (n, b) in marked_in)
                   for b, e in _ports(info, "input").items()]
            outs = [(b, _port_label(b, e), (n, b) in marked_out)
                    for b, e in _ports(info, "output").items()]
            self.blocks.append({"name": n, "fmu": Path(case.instances[n]).name,
                                "order": order[n], "parameters": params,
                                "gains": [f"{g} ({len(v)} values)" for g, v in gains.items()],
                                "inputs": ins, "outputs": outs})

    def _order(self, names, infos):
        """Header text per instance, and ``order_text``: the master's evaluation order."""
        plan = self.plan
        by_vr = {n: {v.vr: k for k, v in infos[n].vars.items()} for n in names}
        levels = []
        level_of = {}
        for k, lv in enumerate(plan.levels):
            outs = []
            for g in lv.gets:
                n = names[g.instance]
                vs = [by_vr[n][int(v)] for v in g.vrs]
                bases = list(OrderedDict.fromkeys(_base(v)[0] for v in vs))
                outs.append(f"{n}." + ",".join(bases))
                level_of.setdefault(n, k)
            levels.append(f"level {k}: " + "; ".join(outs))
        prop = ("outputs propagated at each communication point in dependency order:\n"
                + "\n".join(levels))
        if plan.algorithm == "jacobi":
            self.order_text = ("Jacobi: every block steps from t_k with the inputs of t_k;\n"
                               + prop)
            return {n: "Jacobi" + (f", outputs level {level_of[n]}" if n in level_of else "")
                    for n in names}
        seq = [names[i] for i in plan.gs_order]
        self.order_text = ("Gauss-Seidel stepping order (from <ModelStructure>): "
                           + " \u2192 ".join(f"{k + 1} {n}" for k, n in enumerate(seq))
                           + ";\n" + prop)
        return {n: f"Gauss-Seidel step {seq.index(n) + 1}" for n in names}

    def _label(self, b):
        e = html.escape
        rows = [f'<TR><TD COLSPAN="2" BGCOLOR="{_HEADER}"><B>{e(b["name"])}</B><BR/>'
                f'<FONT POINT-SIZE="9">{e(b["fmu"])}</FONT><BR/>'
                f'<FONT POINT-SIZE="9"><I>{e(b["order"])}</I></FONT></TD></TR>']
        extra = b["parameters"] + [f"gains: {g}" for g in b["gains"]]
        if extra:
            rows.append('<TR><TD COLSPAN="2" ALIGN="LEFT" BALIGN="LEFT"><FONT POINT-SIZE="9">'
                        + "<BR/>".join(e(x) for x in extra) + "</FONT></TD></TR>")
        ins, outs = b["inputs"], b["outputs"]
        for k in range(max(len(ins), len(outs), 1)):
            cells = []
            for side, ports, align in (("i", ins, "LEFT"), ("o", outs, "RIGHT")):
                if k < len(ports):
                    base, text, ft = ports[k]
                    bg = f' BGCOLOR="{_PORT_FT}"' if ft else ""
                    cells.append(f'<TD PORT="{_port_id(side, base)}" ALIGN="{align}"{bg}>'
                                 f'<FONT POINT-SIZE="9">{e(text)}</FONT></TD>')
                else:
                    cells.append('<TD BORDER="0"></TD>')
            rows.append("<TR>" + "".join(cells) + "</TR>")
        return ('<<TABLE BORDER="0" CELLBORDER="1" CELLSPACING="0" CELLPADDING="3">'
                + "".join(rows) + "</TABLE>>")

    def graph(self):
        """The :class:`graphviz.Digraph` (needs the ``graphviz`` Python package)."""
        try:
            import graphviz
        except ImportError as e:
            raise DiagramToolError(f"the graphviz Python package is not installed ({e}); "
                                   "pip install graphviz") from None
        scen, plan = self.scen, self.plan
        g = graphviz.Digraph(name=f"{scen.name}_{plan.case}")
        title = f"{scen.name}, case {plan.case}: {plan.label}"
        g.attr(rankdir="LR", nodesep="0.3", ranksep="0.9", fontname="Helvetica",
               fontsize="10", labelloc="b", labeljust="l",
               label=f"{title}\\l" + self.order_text.replace("\n", "\\l") + "\\l"
                     "shaded ports, bold orange arrows: direct-feedthrough chain (a value "
                     "crosses a block within one communication point)\\l")
        g.attr("node", shape="plain", fontname="Helvetica")
        g.attr("edge", fontname="Helvetica", fontsize="9", arrowsize="0.7")
        for b in self.blocks:
            g.node(b["name"], label=self._label(b), id=f"block:{b['name']}")
        for ed in self.edges:
            # the SVG element's id names the connection (tools and tests find it by name)
            kw = {"id": f"{ed['src']}.{ed['src_port']}->{ed['dst']}.{ed['dst_port']}"}
            if ed["width"] > 1:
                kw.update(label=f"\u00d7{ed['width']}", penwidth="2.2")
            if ed["feedthrough"]:
                kw.update(color=FEEDTHROUGH, fontcolor=FEEDTHROUGH,
                          penwidth=str(float(kw.get("penwidth", "1.0")) + 1.0))
            g.edge(f"{ed['src']}:{_port_id('o', ed['src_port'])}:e",
                   f"{ed['dst']}:{_port_id('i', ed['dst_port'])}:w", **kw)
        return g

    def source(self):
        """Graphviz dot source text."""
        return self.graph().source

    def render(self, fmt):
        """The drawing as bytes in ``fmt`` (``svg``, ``png``, ``pdf``), by ``dot``."""
        import graphviz
        try:
            return self.graph().pipe(format=fmt, engine="dot")
        except graphviz.ExecutableNotFound:
            raise DiagramToolError("Graphviz's 'dot' program was not found on PATH (install "
                                   "Graphviz: apt-get install graphviz, or see "
                                   "https://graphviz.org/download/)") from None
        except graphviz.CalledProcessError as e:
            msg = (e.stderr or b"").decode("utf-8", "replace").strip()
            raise DiagramToolError(f"dot failed (exit {e.returncode}): {msg}") from None


def write_diagram(scen, plans, output, case=None):
    """Draw one case and write it to ``output`` (format from its suffix), atomically.

    Parameters
    ----------
    scen : Scenario
    plans : list of Plan
    output : str or Path
        ``.svg``, ``.png`` or ``.pdf``.
    case : str, optional

    Returns
    -------
    Path

    Raises
    ------
    ScenarioError
        Bad ``--case`` or output suffix.
    DiagramToolError
        Graphviz missing or failing.
    OSError
        The file cannot be written.
    """
    out = Path(output)
    fmt = out.suffix.lower().lstrip(".")
    if fmt not in FORMATS:
        raise ScenarioError([Problem(str(out), "-o", f"'{out.suffix or out.name}': expected "
                                     "a file ending in .svg, .png or .pdf")])
    from .plan import case_plan
    plan = case_plan(scen, plans, case)
    data = Diagram(scen, plan).render(fmt)
    from .results import atomic_write
    return atomic_write(out, data)
