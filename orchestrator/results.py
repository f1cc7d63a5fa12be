"""Results: time-series CSV, metrics.json, PNG plots and the terminal summary.

Every file is written atomically: to a temporary name in the destination folder, flushed and
fsynced, then renamed over the final name with :func:`os.replace`, so an interrupted run never
leaves a file that looks complete. The command line writes them into a staging folder that
replaces the results folder as a whole (:mod:`orchestrator.outfolder`). A failed run
(:class:`~orchestrator.errors.RunFailure`) is marked in ``metrics.json``, the summary and the
sweep plot instead of its values.
"""
from __future__ import annotations

import io
import json
import math
from pathlib import Path

import numpy as np

from models.atomic import atomic_write  # noqa: F401 - results.atomic_write, as callers use it

from .errors import RunFailure


# --------------------------------------------------------------------------- metrics
def metrics(names, units, values, time=None, limits=()) -> dict:
    """Per recorded variable: peak absolute value, GB/T 4970 pulse index and RMS.

    GB/T 4970-2009 evaluates ride comfort on a pulse (bump) input by the maximum absolute value
    of the response time history (seed 000 sec. 4.4), so ``gbt4970_pulse`` equals
    ``peak_abs`` over the recorded interval; it is kept as its own key so reports can name the
    index. ``rms`` is the root mean square over the recorded samples (trapezoidal in time).

    Parameters
    ----------
    names, units : sequence of str
    values : ndarray, shape (n_samples, n_vars)
    time : ndarray, shape (n_samples,), optional
        Sample times, for the intervals of limit violations (default: sample indices).
    limits : sequence of Limit or dict, optional
        Validity limits (scenario key ``limits``, :mod:`orchestrator.limits`); each variable
        they cover gets a ``"limits"`` list, see :func:`limit_report`.

    Returns
    -------
    dict
        ``{name: {"unit", "peak_abs", "gbt4970_pulse", "rms"[, "limits"]}}``.
    """
    out = {}
    v = np.asarray(values, dtype=float)
    for j, n in enumerate(names):
        col = v[:, j]
        peak = float(np.max(np.abs(col))) if col.size else float("nan")
        if col.size > 1:
            sq = col * col
            rms = float(math.sqrt((0.5 * (sq[0] + sq[-1]) + sq[1:-1].sum()) / (col.size - 1)))
        else:
            rms = float(abs(col[0])) if col.size else float("nan")
        out[n] = {"unit": units[j], "peak_abs": peak, "gbt4970_pulse": peak, "rms": rms}
    if limits:
        t = np.arange(v.shape[0], dtype=float) if time is None else np.asarray(time, dtype=float)
        for lim in limits:
            lim = lim if isinstance(lim, dict) else lim.as_dict()
            for j, n in enumerate(names):
                if n == lim["variable"] or n.startswith(lim["variable"] + "["):
                    out[n].setdefault("limits", []).append(limit_report(t, v[:, j], lim))
    return out


#: At most this many violation intervals are listed per limit (all are counted).
MAX_INTERVALS = 20


def limit_report(time, values, limit) -> dict:
    """Whether, when and how far one recorded variable exceeds one validity limit.

    A sample violates the limit when ``value > max``, ``value < min`` or
    ``|value| > abs_max``. Intervals are runs of consecutive violating samples, from the first
    to the last violating sample time (resolution: the recording step).

    Parameters
    ----------
    time, values : ndarray, shape (n,)
    limit : dict
        ``{"variable", "min", "max", "abs_max", "meaning"}`` (:meth:`Limit.as_dict`).

    Returns
    -------
    dict
        ``meaning``, ``bound`` (text), ``min``/``max``/``abs_max``, ``violated`` (bool), ``first`` (time of the first
        violating sample or None), ``duration`` (sum of interval lengths, s), ``n_intervals``,
        ``intervals`` (the first :data:`MAX_INTERVALS` ``[start, end]``), ``worst`` (the value
        farthest beyond the bound, or None) and ``worst_time``, ``excess`` (by how much).
    """
    x = np.asarray(values, dtype=float)
    t = np.asarray(time, dtype=float)
    over = np.zeros(x.shape, dtype=float)     # amount beyond the bound (> 0 = violation)
    bad = np.zeros(x.shape, dtype=bool)
    if limit.get("max") is not None:
        bad |= x > limit["max"]
        over = np.maximum(over, x - limit["max"])
    if limit.get("min") is not None:
        bad |= x < limit["min"]
        over = np.maximum(over, limit["min"] - x)
    if limit.get("abs_max") is not None:
        bad |= np.abs(x) > limit["abs_max"]
        over = np.maximum(over, np.abs(x) - limit["abs_max"])
    parts = []
    for k in ("max", "min", "abs_max"):
        if limit.get(k) is not None:
            parts.append({"max": "> ", "min": "< ", "abs_max": "|.| > "}[k] + f"{limit[k]:g}")
    rep = {"meaning": limit.get("meaning", ""), "bound": " or ".join(parts),
           "min": limit.get("min"), "max": limit.get("max"), "abs_max": limit.get("abs_max"),
           "violated": bool(bad.any()), "first": None, "duration": 0.0, "n_intervals": 0,
           "intervals": [], "worst": None, "worst_time": None, "excess": 0.0}
    if not bad.any():
        return rep
    edges = np.flatnonzero(np.diff(np.concatenate(([0], bad.astype(np.int8), [0]))))
    starts, ends = edges[0::2], edges[1::2] - 1
    rep["first"] = float(t[starts[0]])
    rep["n_intervals"] = int(len(starts))
    rep["duration"] = float(np.sum(t[ends] - t[starts]))
    rep["intervals"] = [[float(t[a]), float(t[b])] for a, b in
                        zip(starts[:MAX_INTERVALS], ends[:MAX_INTERVALS])]
    w = int(np.argmax(np.where(bad, over, -np.inf)))
    rep["worst"], rep["worst_time"], rep["excess"] = float(x[w]), float(t[w]), float(over[w])
    return rep


def violations(metrics_of_run) -> list:
    """The violated limits of one run: ``[(variable, report), ...]`` in record order.

    Parameters
    ----------
    metrics_of_run : dict
        From :func:`metrics` (with limits).

    Returns
    -------
    list of (str, dict)
    """
    return [(n, r) for n, m in metrics_of_run.items() for r in m.get("limits", ())
            if r["violated"]]


def limits_checked(metrics_of_run) -> list:
    """Every limit evaluated on a run: ``[(variable, report), ...]`` (violated or not)."""
    return [(n, r) for n, m in metrics_of_run.items() for r in m.get("limits", ())]


def _spans(ax, intervals, color, alpha=0.15, label=None):
    """Shade time intervals on an axis (zero-length intervals get a thin line)."""
    for k, (a, b) in enumerate(intervals):
        if b > a:
            ax.axvspan(a, b, color=color, alpha=alpha, lw=0, label=label if k == 0 else None)
        else:
            ax.axvline(a, color=color, alpha=2 * alpha, lw=0.8, label=label if k == 0 else None)


# --------------------------------------------------------------------------- CSV
def csv_text(time, names, values) -> str:
    """CSV text with ``time`` first, then one column per recorded variable (``%.17g``).

    The rows are the text of ``numpy.savetxt(..., delimiter=",", fmt="%.17g")`` (which
    formats each row with ``"%.17g,...,%.17g" % tuple(row)``), formatted by one ``%``
    operation per block of rows instead of one per row.
    """
    data = np.column_stack([np.asarray(time, dtype=float), np.asarray(values, dtype=float)])
    out = [",".join(["time"] + list(names)) + "\n"]
    row = ",".join(["%.17g"] * data.shape[1]) + "\n"
    step = 4096
    for a in range(0, data.shape[0], step):
        blk = data[a:a + step]
        out.append((row * blk.shape[0]) % tuple(blk.ravel().tolist()))
    return "".join(out)


# --------------------------------------------------------------------------- plots
#: Resolution of the PNG plots (dots per inch) and the size of one panel (inches).
PLOT_DPI = 110
PANEL_SIZE = (6.0, 2.6)
#: Space around and between the panels: tight_layout's default, 1.08 x the 10 pt font size.
_PAD_PT = 1.08 * 10.0
#: Space between the figure note and the panels' x labels above it (inches).
_NOTE_GAP = 0.05
#: PNG writer options: zlib level 1 (the PNG of six panels 10 % larger than at the default
#: level 6, written in half the time; the same pixels).
PNG_OPTIONS = (("compress_level", 1),)


def _pretty(name, unit):
    return f"{name} [{unit}]" if unit and unit != "1" else (f"{name} [-]" if unit == "1" else name)


class PanelFigure:
    """n panels on two columns (one for a single panel), drawn without pyplot.

    A bare :class:`matplotlib.figure.Figure` on an Agg canvas (no pyplot import, no global
    figure manager, nothing to close), laid out by :meth:`layout` from the text the panels
    show instead of ``tight_layout`` (which lays the whole figure out once more to measure
    it), drawn once. Built with ``column=c``, it holds only the panels of column ``c`` (the
    note is drawn with column 0): two renderer processes each build and draw one column,
    exchange their panels' measurements (:meth:`measure`) so that both place the panels the
    same way, and the two halves compose to the whole figure pixel for pixel
    (:func:`compose`).

    Parameters
    ----------
    n : int
        Number of panels.
    column : {None, 0, 1}
        Build every panel (None) or only those of one column.

    Attributes
    ----------
    fig : matplotlib.figure.Figure
    axes : ndarray of Axes or None, shape (rows, columns)
        The panels in reading order are ``axes.flat[:n]``; None where not built.
    n : int
    column : int or None
    note : matplotlib.text.Text or None
        The figure note below the panels (:meth:`set_note`).
    """

    def __init__(self, n, column=None):
        import numpy as np
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure
        ncol = 2 if n > 1 else 1
        nrow = (n + ncol - 1) // ncol
        self.n, self.column = n, column
        self.fig = Figure(figsize=(PANEL_SIZE[0] * ncol, PANEL_SIZE[1] * nrow), dpi=PLOT_DPI)
        FigureCanvasAgg(self.fig)
        gs = self.fig.add_gridspec(nrow, ncol)
        self.axes = np.full((nrow, ncol), None, dtype=object)
        for k in range(min(n, nrow * ncol)):
            i, j = divmod(k, ncol)
            if column is None or j == column:
                self.axes[i, j] = self.fig.add_subplot(gs[i, j])
        self.note = None
        self._split = None
        self._placed = False

    def panels(self, items):
        """``(axes, item)`` for every item whose panel this figure holds (reading order)."""
        for ax, it in zip(self.axes.flat, items):
            if ax is not None:
                yield ax, it

    @property
    def columns(self):
        """Number of columns (1 or 2)."""
        return self.axes.shape[1]

    def set_note(self, note):
        """The figure note below the panels (7 pt, left aligned; '' = none)."""
        if note:
            self.note = self.fig.text(0.01, 0.005, note, fontsize=7, va="bottom", ha="left",
                                      visible=self.column in (None, 0))

    def measure(self):
        """What the layout needs from this figure's panels (their text), as plain data.

        The only decorations outside a panel are its title (above), x tick labels and x label
        (below), y tick labels (left) and the overhang of the outer x tick labels (sides).
        Each is measured with the canvas's text metrics: titles and labels as set, tick labels
        as the locator and formatter give them at the current limits.

        Returns
        -------
        list of tuple
            Per panel: ``(row, column, left, top, bottom, [(x tick position in [0, 1], label
            width)])``, inches.
        """
        import matplotlib as mpl
        from matplotlib.font_manager import FontProperties
        r = self.fig.canvas.get_renderer()
        dpi = self.fig.dpi
        ncol = self.columns
        metrics = _text_metrics()

        def width(s, prop):
            return metrics(r, s, prop, _is_math(s), dpi)[0] / dpi

        def text_h(t):
            return t.get_window_extent(r).height / dpi if t.get_text() else 0.0

        def ticks(axis):
            """(tick length + pad [in], label font, [(position in [0, 1], label width [in])])"""
            kw = axis.get_tick_params()
            a = axis.axis_name
            length = kw.get("length", mpl.rcParams[f"{a}tick.major.size"])
            tpad = kw.get("pad", mpl.rcParams[f"{a}tick.major.pad"])
            prop = FontProperties(size=kw.get("labelsize", mpl.rcParams[f"{a}tick.labelsize"]))
            lo, hi = sorted(axis.get_view_interval())
            tol = 1e-10 * (hi - lo)
            locs = [x for x in axis.get_majorticklocs() if lo - tol <= x <= hi + tol]
            labels = axis.get_major_formatter().format_ticks(locs)
            span = hi - lo if hi > lo else 1.0
            return ((length + tpad) / 72.0, prop,
                    [((x - lo) / span, width(s, prop)) for x, s in zip(locs, labels) if s])

        out = []
        for k, ax in enumerate(self.axes.flat):
            if ax is None:
                continue
            ylen, _, ylab = ticks(ax.yaxis)
            xlen, xprop, xlab = ticks(ax.xaxis)
            line_h = metrics(r, "lp", xprop, False, dpi)[1] / dpi
            xl = ax.xaxis.label
            bottom = xlen + (line_h if xlab else 0.0) + \
                ((ax.xaxis.labelpad / 72.0 + text_h(xl)) if xl.get_text() else 0.0)
            # the title's baseline is titlepad above the panel: its descent lies inside the pad
            descent = metrics(r, "lp", ax.title.get_fontproperties(), False, dpi)[2] / dpi
            top = (mpl.rcParams["axes.titlepad"] / 72.0 + text_h(ax.title) - descent
                   if ax.title.get_text() else 0.0)
            left = ylen + max([w for _, w in ylab] or [0.0])
            out.append((k // ncol, k % ncol, left, top, bottom, xlab))
        return out

    def layout(self, others=()):
        """Place the panels as ``tight_layout`` does, from what :meth:`measure` gives.

        Margins and gaps are computed as ``matplotlib._tight_layout._auto_adjust_subplotpars``
        does (padding 1.08 x the 10 pt font size around and between the panels); the note goes
        below the panels. Called by :meth:`rgba` if not called before.

        Parameters
        ----------
        others : list of tuple, optional
            The measurements of the panels this figure does not hold (the other column's
            :meth:`measure`, from the other renderer).
        """
        import numpy as np
        r = self.fig.canvas.get_renderer()
        dpi = self.fig.dpi
        W, H = self.fig.get_size_inches()
        nrow, ncol = self.axes.shape
        pad = _PAD_PT / 72.0
        panels = sorted(self.measure() + [tuple(p) for p in others], key=lambda p: p[:2])
        note_h = 0.0
        if self.note is not None:       # measured visible (column 1 holds it hidden)
            shown = self.note.get_visible()
            self.note.set_visible(True)
            note_h = self.note.get_window_extent(r).height / dpi + 0.005 * H
            self.note.set_visible(shown)
        axw = W / ncol                  # first pass: the overhang of x labels needs the width
        for _ in range(2):
            hsp = np.zeros((nrow, ncol + 1))
            vsp = np.zeros((nrow + 1, ncol))
            right0 = 0.0                # the overhang of column 0 into the gap
            for i, j, left, top, bottom, xlab in panels:
                # an x tick label centred at fraction f of the width overhangs by w/2 - f axw
                # on the left and f axw + w/2 - axw on the right
                xl_over = max([0.5 * w - f * axw for f, w in xlab] or [0.0])
                xr_over = max([f * axw + 0.5 * w - axw for f, w in xlab] or [0.0])
                hsp[i, j] += max(left, xl_over)
                hsp[i, j + 1] += max(xr_over, 0.0)
                if j == 0:
                    right0 = max(right0, xr_over)
                vsp[i, j] += top
                vsp[i + 1, j] += bottom
            left_m = hsp[:, 0].max() + pad
            right_m = hsp[:, -1].max() + pad
            top_m = vsp[0, :].max() + pad
            bottom_m = vsp[-1, :].max() + (max(pad, note_h + _NOTE_GAP) if note_h else pad)
            gap_w = hsp[:, 1:-1].max() + pad if ncol > 1 else 0.0
            gap_h = vsp[1:-1, :].max() + pad if nrow > 1 else 0.0
            axw = (W - left_m - right_m - gap_w * (ncol - 1)) / ncol
        axh = (H - top_m - bottom_m - gap_h * (nrow - 1)) / nrow
        kw = dict(left=left_m / W, right=1 - right_m / W, bottom=bottom_m / H, top=1 - top_m / H)
        if ncol > 1:
            kw["wspace"] = gap_w / axw
        if nrow > 1:
            kw["hspace"] = gap_h / axh
        self.fig.subplots_adjust(**kw)
        if ncol > 1:
            # the middle of the free space between the columns: left of it only column 0
            # draws, right of it only column 1 (compose checks it)
            left_1 = max([p[2] for p in panels if p[1] == 1] or [0.0])
            self._split = int(round(0.5 * ((left_m + axw + right0)
                                           + (left_m + axw + gap_w - left_1)) * dpi))
        self._note_px = int(np.ceil(note_h * dpi))
        self._placed = True

    def region(self):
        """``(rows, columns)`` slices of the pixels column 1 owns (None for one column)."""
        if self.columns < 2:
            return None
        h = int(round(self.fig.get_size_inches()[1] * self.fig.dpi))
        return slice(0, h - self._note_px), slice(self._split, None)

    def rgba(self):
        """Draw and return the pixels, shape (height, width, 4), uint8 (a copy)."""
        import numpy as np
        if not self._placed:
            self.layout()
        self.fig.canvas.draw()
        return np.array(self.fig.canvas.buffer_rgba())

    def png(self, rgba=None):
        """PNG bytes of ``rgba`` (default: draw the figure), written as ``Figure.savefig``
        writes them with ``pil_kwargs=PNG_OPTIONS``."""
        import matplotlib.image as mimage
        if rgba is None:
            rgba = self.rgba()
        buf = io.BytesIO()
        mimage.imsave(buf, rgba, format="png", origin="upper", dpi=self.fig.dpi,
                      pil_kwargs=dict(PNG_OPTIONS))
        return buf.getvalue()


def _text_metrics():
    """The text-metrics cache the draw itself uses (keyed by renderer, text, font)."""
    try:
        from matplotlib.text import _get_text_metrics_with_cache
        return _get_text_metrics_with_cache
    except ImportError:  # pragma: no cover - other matplotlib versions

        def metrics(r, s, prop, ismath, dpi):
            return r.get_text_width_height_descent(s, prop, ismath=ismath)
        return metrics


def _is_math(s):
    from matplotlib import cbook
    return cbook.is_math_text(s)


def compose(fig, left, right):
    """The whole figure from two renders of one :class:`PanelFigure`, or None.

    Parameters
    ----------
    fig : PanelFigure
    left : ndarray
        Pixels with only column 0 and the note drawn.
    right : ndarray
        Pixels with only column 1 drawn.

    Returns
    -------
    ndarray or None
        ``left`` with column 1's region (:meth:`PanelFigure.region`) taken from ``right``:
        the whole figure, pixel for pixel, provided each render left the other's region
        untouched (its pixels all background); None otherwise (an artist crossed the split:
        draw the whole figure instead).
    """
    import numpy as np
    rows, cols = fig.region()
    bg = left[0, 0].copy()
    if not ((left[rows, cols] == bg).all() and (right[:, :cols.start] == bg).all()
            and (right[rows.stop:, cols] == bg).all()):
        return None
    out = left.copy()
    out[rows, cols] = right[rows, cols]
    return np.ascontiguousarray(out)


def time_histories_figure(runs, variables, violations_by_run=None,
                          column=None) -> PanelFigure | None:
    """Time histories with cases overlaid (seed 000 Fig. 4 layout: one panel per variable).

    Parameters
    ----------
    runs : list of (label, time, names, units, values)
    variables : list of str
        Recorded names to plot (array bases expand to their elements).
    violations_by_run : list of list of (variable, report), optional
        Per run, its violated limits (:func:`violations`): shaded spans in the run's colour on
        the variable's panel, lighter on the other panels.
    column : {None, 0, 1}
        Only the panels of this column (:class:`PanelFigure`).

    Returns
    -------
    PanelFigure or None
        None when there is nothing to plot.
    """
    if not runs or not variables:
        return None
    pf = PanelFigure(len(variables), column)
    for ax, var in pf.panels(variables):
        for k, (label, time, names, units, values) in enumerate(runs):
            cols = [j for j, nm in enumerate(names) if nm == var or nm.startswith(var + "[")]
            for j in cols:
                line, = ax.plot(time, values[:, j], lw=1.0, label=label if len(cols) == 1
                                else f"{label} {names[j]}",
                                color=f"C{k % 10}" if len(cols) == 1 else None)
                # limit violations of this run (shaded in the run's colour, every panel)
                if violations_by_run and k < len(violations_by_run):
                    for vn, rep in violations_by_run[k]:
                        if vn == names[j]:
                            _spans(ax, rep["intervals"], line.get_color(),
                                   label=f"{label}: {rep['meaning']}")
                            ax.axhline(_bound_line(rep, values[:, j]), color=line.get_color(),
                                       ls=":", lw=0.8)
            unit = units[cols[0]] if cols else ""
        if violations_by_run:
            for k, run_v in enumerate(violations_by_run):
                for vn, rep in run_v:
                    if vn != var and not vn.startswith(var + "[") and k < len(runs):
                        # a limit of another variable: the same run's colour, lighter
                        _spans(ax, rep["intervals"], f"C{k % 10}", alpha=0.1)
        ax.set_title(_pretty(var, unit), fontsize=9, y=1.0)
        ax.set_xlabel("time [s]", fontsize=8)
        ax.grid(True, alpha=0.3)
        ax.tick_params(labelsize=7)
        ax.legend(fontsize=7)
    pf.set_note(_violation_note(violations_by_run, [r[0] for r in runs]))
    return pf


def plot_time_histories(path, runs, variables, violations_by_run=None) -> Path | None:
    """Write :func:`time_histories_figure` as a PNG (atomically).

    Parameters
    ----------
    path : Path
        PNG file to write.
    runs, variables, violations_by_run
        As :func:`time_histories_figure`.

    Returns
    -------
    Path or None
    """
    pf = time_histories_figure(runs, variables, violations_by_run)
    return None if pf is None else atomic_write(path, pf.png())


def _violation_note(violations_by_run, labels):
    """One-line figure note naming the shaded validity-limit violations, or ''."""
    if not violations_by_run or not any(violations_by_run):
        return ""
    parts = []
    for lab, v in zip(labels, violations_by_run):
        names = sorted({r["meaning"] for _, r in v})
        if names:
            parts.append(f"{lab}: " + "; ".join(names))
    import textwrap
    return "\n".join(textwrap.wrap("shaded (run colour): validity limit exceeded -- " +
                                   " | ".join(parts), 230))


def sweep_figure(sweep_name, sweep_unit, cases, variables, index="gbt4970_pulse", column=None):
    """Index-versus-sweep-value curves, one line per case (seed 000 Fig. 5 layout).

    Parameters
    ----------
    sweep_name, sweep_unit : str
    cases : list of (label, values, metrics_per_point)
        ``metrics_per_point[i][variable][index]``; None for a run that failed (marked with
        an ``x`` on the axis, :func:`mark_failed`).
    variables : list of str
    index : str
        Metric key to plot.
    column : {None, 0, 1}
        Only the panels of this column (:class:`PanelFigure`).

    Returns
    -------
    PanelFigure or None
        None when there is nothing to plot.
    """
    if not cases or not variables:
        return None
    pf = PanelFigure(len(variables), column)
    markers = "os^vDx+*"
    any_bad = any(m is not None and violations(m) for _, _, mets in cases for m in mets)
    any_failed = any(m is None for _, _, mets in cases for m in mets)
    for ax, var in pf.panels(variables):
        unit = ""
        for k, (label, xs, mets) in enumerate(cases):
            ys = [m[var][index] if m is not None else math.nan for m in mets]
            unit = next((m[var]["unit"] for m in mets if m is not None), unit)
            line, = ax.plot(xs, ys, marker=markers[k % len(markers)], ms=3, lw=1.0, label=label)
            failed = [x for x, m in zip(xs, mets) if m is None]
            if failed:
                mark_failed(ax, failed, line.get_color())
            # sweep points where this run exceeded any validity limit: ringed
            bad = [i for i, m in enumerate(mets) if m is not None and violations(m)]
            if bad:
                ax.plot([xs[i] for i in bad], [ys[i] for i in bad], ls="none", marker="o",
                        ms=7, mfc="none", mec=line.get_color(), mew=0.6, alpha=0.6)
        ax.set_title(f"max |{var}|" + (f" [{unit}]" if unit and unit != "1" else ""), fontsize=9,
                     y=1.0)
        ax.set_xlabel(f"{sweep_name}" + (f" [{sweep_unit}]" if sweep_unit else ""), fontsize=8)
        ax.grid(True, alpha=0.3)
        ax.tick_params(labelsize=7)
        ax.legend(fontsize=7)
    notes = []
    if any_bad:
        notes.append("ringed: sweep points where the run exceeded a validity limit "
                     "(scenario 'limits'; see the terminal summary / metrics.json 'violations')")
    if any_failed:
        notes.append(FAILED_NOTE)
    pf.set_note("\n".join(notes))
    return pf


def plot_sweep(path, sweep_name, sweep_unit, cases, variables, index="gbt4970_pulse"):
    """Write :func:`sweep_figure` as a PNG (atomically).

    Parameters
    ----------
    path : Path
    sweep_name, sweep_unit, cases, variables, index
        As :func:`sweep_figure`.

    Returns
    -------
    Path or None
    """
    pf = sweep_figure(sweep_name, sweep_unit, cases, variables, index)
    return None if pf is None else atomic_write(path, pf.png())


#: Figure note under a sweep plot with failed points.
FAILED_NOTE = ("x on the axis: sweep points whose run failed (no value; the FMU's message is in "
               "the terminal summary and metrics.json 'error')")


def mark_failed(ax, xs, color):
    """Mark failed sweep points: an ``x`` at each value, on the bottom of the axes.

    Parameters
    ----------
    ax : matplotlib Axes
    xs : list of float
        Sweep values whose run failed.
    color : color of the case's line

    Returns
    -------
    matplotlib.lines.Line2D
    """
    line, = ax.plot(xs, [0.03] * len(xs), transform=ax.get_xaxis_transform(), ls="none",
                    marker="x", ms=7, mew=1.5, color=color, clip_on=False, zorder=5)
    return line


def _bound_line(rep, col):
    """The bound the worst sample crossed (for a dotted line on the plot)."""
    w = rep["worst"]
    if rep.get("max") is not None and w > rep["max"]:
        return rep["max"]
    if rep.get("min") is not None and w < rep["min"]:
        return rep["min"]
    return math.copysign(rep["abs_max"], w)


# --------------------------------------------------------------------------- summary
def summary_table(cases, variables) -> str:
    """Plain-text table: one row per variable, peak and RMS for each case.

    Parameters
    ----------
    cases : list of (label, metrics)
    variables : list of str

    Returns
    -------
    str
    """
    head = ["variable"] + [f"{lab} peak" for lab, _ in cases] + [f"{lab} rms" for lab, _ in cases]
    rows = []
    for v in variables:
        r = [v]
        r += [f"{m[v]['peak_abs']:.5g}" if v in m else "-" for _, m in cases]
        r += [f"{m[v]['rms']:.5g}" if v in m else "-" for _, m in cases]
        rows.append(r)
    return _table(head, rows)


def sweep_summary_table(cases, variables, sweep_name="sweep", metric="gbt4970_pulse") -> str:
    """Sweep summary: ``metric`` per case and variable.

    With at most 8 sweep points every point is shown; with more, the mean over the sweep.

    Parameters
    ----------
    cases : list of (label, sweep values, metrics_per_point)
    variables : list of str
    sweep_name : str
    metric : str

    Returns
    -------
    str
    """
    if cases and len(cases[0][1]) <= 8:
        head = ["variable", "case"] + [f"{sweep_name}={v:g}" for v in cases[0][1]]
        rows = []
        for v in variables:
            for lab, _, mets in cases:
                rows.append([v, lab] + [f"{m[v][metric]:.5g}" if m is not None else "failed"
                                        for m in mets])
        return f"{metric} per sweep point\n" + _table(head, rows)
    head = ["variable"] + [lab for lab, _, _ in cases]
    rows = []
    for v in variables:
        rows.append([v] + [_mean_text([m[v][metric] for m in mets if m is not None], len(mets))
                           for _, _, mets in cases])
    return f"mean over the {sweep_name} sweep of {metric}\n" + _table(head, rows)


def _mean_text(values, n) -> str:
    """Mean of the values of the runs that did not fail, naming how many failed."""
    if not values:
        return "all failed"
    s = f"{np.mean(values):.5g}"
    return s if len(values) == n else s + f" ({n - len(values)} failed)"


def failures_summary(failures, n_runs) -> str:
    """Terminal text: every failed run with the FMU's message (first line + last error line).

    Parameters
    ----------
    failures : list of (run id, RunFailure)
    n_runs : int

    Returns
    -------
    str
        Empty when nothing failed.
    """
    if not failures:
        return ""
    lines = [f"failed runs ({len(failures)} of {n_runs}; full messages in metrics.json)"]
    lines += [f"  {rid}: {f.brief()}" for rid, f in failures]
    return "\n".join(lines)


def violations_summary(cases) -> str:
    """Terminal text: per case, the validity limits it violated and when.

    Parameters
    ----------
    cases : list of (label, metrics)

    Returns
    -------
    str
        Empty when no limit is declared.
    """
    if not any(limits_checked(m) for _, m in cases):
        return ""
    lines = ["validity limits (where the model's assumptions stop being true)"]
    for label, m in cases:
        v = violations(m)
        if not v:
            lines.append(f"  {label}: no limit exceeded")
            continue
        for n, r in v:
            iv = ", ".join(f"{a:.4g}-{b:.4g} s" for a, b in r["intervals"][:4])
            more = f" (+{r['n_intervals'] - 4} more)" if r["n_intervals"] > 4 else ""
            lines.append(f"  {label}: {r['meaning']}: {n} {r['bound']} at {iv}{more}; "
                         f"worst {r['worst']:.4g} at {r['worst_time']:.4g} s, "
                         f"{r['duration'] * 1e3:.3g} ms in total")
    return "\n".join(lines)


def sweep_violations_summary(cases, sweep_name="sweep", sweep_unit=None) -> str:
    """Terminal text: per case and violated limit, the sweep values where it happens.

    Parameters
    ----------
    cases : list of (label, sweep values, metrics_per_point)
    sweep_name, sweep_unit : str

    Returns
    -------
    str
        Empty when no limit is declared.
    """
    if not any(limits_checked(m) for _, _, mets in cases for m in mets if m is not None):
        return ""
    u = f" {sweep_unit}" if sweep_unit else ""
    lines = [f"validity limits per {sweep_name} (where the model's assumptions stop being true)"]
    for label, xs, mets in cases:
        found: dict = {}
        for x, m in zip(xs, mets):
            for n, r in (violations(m) if m is not None else ()):
                key = (r["meaning"], n, r["bound"])
                e = found.setdefault(key, {"xs": [], "worst": r["worst"]})
                e["xs"].append(x)
                if abs(r["worst"]) > abs(e["worst"]):
                    e["worst"] = r["worst"]
        if not found:
            lines.append(f"  {label}: no limit exceeded at any {sweep_name}")
            continue
        for (meaning, n, bound), e in found.items():
            idx = [xs.index(x) for x in e["xs"]]
            spans = ", ".join(f"{a:g}" if a == b else f"{a:g}-{b:g}"
                              for a, b in ((xs[r[0]], xs[r[-1]]) for r in _groups(idx)))
            lines.append(f"  {label}: {meaning}: {n} {bound} at {sweep_name} {spans}{u} "
                         f"({len(e['xs'])} of {len(xs)} points; worst {e['worst']:.4g})")
    return "\n".join(lines)


def _groups(idx):
    out = []
    for i in idx:
        if out and i == out[-1][-1] + 1:
            out[-1].append(i)
        else:
            out.append([i])
    return out


def _table(head, rows) -> str:
    w = [max(len(str(x)) for x in col) for col in zip(head, *rows)]
    line = "  ".join(h.ljust(w[i]) for i, h in enumerate(head))
    out = [line, "  ".join("-" * x for x in w)]
    for r in rows:
        out.append("  ".join(str(c).rjust(w[i]) if i else str(c).ljust(w[i])
                             for i, c in enumerate(r)))
    return "\n".join(out)


def write_json(path, obj) -> Path:
    """Write ``obj`` as indented JSON, atomically (the text of :func:`json_text`)."""
    return atomic_write(path, json_text(obj) + "\n")


class _NotPlain(Exception):
    """A value json_text leaves to the json module."""


def json_text(obj) -> str:
    """``json.dumps(obj, indent=2, allow_nan=True)``, the same text in half the time.

    With ``indent`` the json module encodes in Python through generators; this writes the
    same text by one recursive walk for the plain types metrics.json holds (dict with str
    keys, list, tuple, str, int, float, bool, None; strings and floats encoded by the json
    module's own functions). Anything else (other key types, objects json cannot encode) is
    handed to ``json.dumps``, so the text, or the error, is always json's.

    Parameters
    ----------
    obj : object

    Returns
    -------
    str
    """
    from json.encoder import encode_basestring_ascii as enc
    parts = []
    app = parts.append
    frepr, irepr = float.__repr__, int.__repr__

    def walk(o, ind):
        if isinstance(o, str):
            app(enc(o))
        elif o is None:
            app("null")
        elif o is True:
            app("true")
        elif o is False:
            app("false")
        elif isinstance(o, int):
            app(irepr(o))
        elif isinstance(o, float):
            if o - o == 0.0:                    # finite
                app(frepr(o))
            else:
                app("NaN" if o != o else ("Infinity" if o > 0 else "-Infinity"))
        elif isinstance(o, dict):
            if not o:
                app("{}")
                return
            inner = ind + "  "
            sep = "{" + inner
            for k, v in o.items():
                if not isinstance(k, str):
                    raise _NotPlain
                app(sep)
                app(enc(k))
                app(": ")
                walk(v, inner)
                sep = "," + inner
            app(ind)
            app("}")
        elif isinstance(o, (list, tuple)):
            if not o:
                app("[]")
                return
            inner = ind + "  "
            sep = "[" + inner
            for v in o:
                app(sep)
                walk(v, inner)
                sep = "," + inner
            app(ind)
            app("]")
        else:
            raise _NotPlain

    try:
        walk(obj, "\n")
    except (_NotPlain, RecursionError):
        return json.dumps(obj, indent=2, allow_nan=True)
    return "".join(parts)


# --------------------------------------------------------------------------- metrics.json
INDEX_NOTE = "gbt4970_pulse = max |response| (GB/T 4970-2009 pulse input)"


def _run_header(scen) -> dict:
    """The scenario-level part of ``metrics.json`` (name, file, algorithm, time grid, limits)."""
    meta = {"scenario": scen.name, "file": str(scen.path), "algorithm": scen.algorithm,
            "start": scen.start, "stop": scen.stop, "step": scen.step,
            "index": INDEX_NOTE}
    return meta


def _with_violations(entry: dict, m: dict, scen) -> dict:
    if scen.limits:
        entry["violations"] = [dict(variable=n, **r) for n, r in violations(m)]
    return entry


def case_metrics_json(scen, plans, runs) -> dict:
    """``metrics.json`` of a scenario without a sweep.

    Parameters
    ----------
    scen : Scenario
    plans : list of Plan
        One per case.
    runs : list of (dict, object)
        ``(metrics, series)`` per plan, as :func:`orchestrator.sweep.run_many` returns them.

    Returns
    -------
    dict
    """
    meta = _run_header(scen)
    meta["cases"] = {}
    if scen.limits:
        meta["limits"] = [x.as_dict() for x in scen.limits]
    failed = []
    for p, r in zip(plans, runs):
        if isinstance(r, RunFailure):
            meta["cases"][p.case] = {"label": p.label, "error": r.as_dict()}
            failed.append({"case": p.case, "error": r.brief()})
            continue
        m = r[0]
        meta["cases"][p.case] = _with_violations({"label": p.label, "metrics": m}, m, scen)
    if failed:
        meta["failed_runs"] = failed
    return meta


def sweep_metrics_json(scen, plans, point_metrics) -> tuple:
    """``metrics.json`` of a sweep, and the per-case series the plot and summary use.

    Parameters
    ----------
    scen : Scenario
        With ``scen.sweep`` set.
    plans : list of Plan
        One per case; the runs are ordered case by case, sweep value by sweep value.
    point_metrics : list of dict or RunFailure
        The metrics of every run, in that order (a failed run: its RunFailure, written as the
        point's ``"error"`` and listed under ``"failed_runs"``).

    Returns
    -------
    meta : dict
    per_case : list of (label, values, list of metrics or None for a failed run)
    """
    sw = scen.sweep
    meta = _run_header(scen)
    meta["sweep"] = {"name": sw.name, "unit": sw.unit, "values": list(sw.values),
                     "targets": [str(t) for t in sw.targets]}
    meta["cases"] = {}
    if sw.vary:   # list / random sweep: the value every target took at every sample
        meta["sweep"]["seed"] = sw.seed
        meta["sweep"]["vary"] = {str(e.ref): {"relative": e.relative, "unit": e.unit,
                                              "values": list(e.values)} for e in sw.vary}
    if scen.limits:
        meta["limits"] = [x.as_dict() for x in scen.limits]
    k = 0
    per_case = []
    failed = []
    for p in plans:
        pts = []
        for v in sw.values:
            m = point_metrics[k]
            if isinstance(m, RunFailure):
                pts.append({"value": v, "error": m.as_dict()})
                failed.append({"case": p.case, "value": v, "error": m.brief()})
            else:
                pts.append(_with_violations({"value": v, "metrics": m}, m, scen))
            k += 1
        meta["cases"][p.case] = {"label": p.label, "points": pts}
        per_case.append((p.label, list(sw.values), [x.get("metrics") for x in pts]))
    if failed:
        meta["failed_runs"] = failed
    return meta, per_case
