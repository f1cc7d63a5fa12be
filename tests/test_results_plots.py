"""The result plots and files on their fast paths, each against an independent reference.

- figures: panels, titles, axis labels, legends and limit shading of the figure objects against
  the scenario file read here with yaml; the layout against matplotlib's own tight_layout;
  two one-column renders composed == the figure drawn whole, pixel for pixel; the PNG bytes ==
  ``Figure.savefig``'s;
- the renderer processes of ``python -m orchestrator run``: the PNG byte-identical to the one
  drawn in the calling process, and a renderer that died is replaced by drawing in place;
- ``csv_text`` == ``numpy.savetxt``, ``json_text`` == ``json.dumps(indent=2)`` (hypothesis).
"""
from __future__ import annotations

import io
import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml
from hypothesis import given, settings
from hypothesis import strategies as st

from orchestrator import results as R

ROOT = Path(__file__).resolve().parents[1]
T = np.linspace(0.0, 1.0, 2001)


def _scenario_plots(name, key):
    """The plotted variables of a scenario, read with yaml (following ``extends``)."""
    path = ROOT / "scenarios" / name
    d = yaml.safe_load(path.read_text())
    while "plots" not in d and "extends" in d:
        path = (path.parent / d["extends"]).resolve()
        d = yaml.safe_load(path.read_text())
    return d["plots"][key]


def _runs(variables):
    """Two synthetic runs of every variable (different amplitudes), units 'm'."""
    names = tuple(variables)
    units = tuple("m" for _ in names)
    out = []
    for k, label in enumerate(("passive", "active (H-inf)")):
        v = np.column_stack([(1 + k) * (j + 1) * 0.01 * np.sin(2 * np.pi * (j + 1) * T)
                             for j in range(len(names))])
        out.append((label, T, names, units, v))
    return out


def _violation(var, intervals, meaning="front wheel lift-off"):
    return (var, {"meaning": meaning, "intervals": intervals, "worst": 0.5, "max": 0.0,
                  "min": None, "abs_max": None})


def _spans(ax):
    from matplotlib.patches import Rectangle
    return [p for p in ax.patches if isinstance(p, Rectangle)]


def test_time_histories_figure_panels_labels_and_shading():
    variables = _scenario_plots("bump40.yaml", "time_histories")
    assert len(variables) == 6
    runs = _runs(variables)
    viol = [[_violation("body.wheel_lift_front", [[0.1, 0.2], [0.4, 0.45]])], []]
    pf = R.time_histories_figure(runs, variables, viol)
    shown = [ax for ax in pf.fig.axes if ax.get_visible()]
    assert len(shown) == len(variables) and pf.axes.shape == (3, 2)
    for ax, var in zip(shown, variables):
        assert ax.get_title() == f"{var} [m]"
        assert ax.get_xlabel() == "time [s]"
        assert [t.get_text() for t in ax.get_legend().get_texts()] == [r[0] for r in runs]
        assert [len(line.get_xdata()) for line in ax.get_lines()] == [len(T), len(T)]
        # the limit of a variable not plotted: its run's intervals shaded lightly on every panel
        sp = _spans(ax)
        assert len(sp) == 2 and all(p.get_alpha() == pytest.approx(0.1) for p in sp)
        x0 = sorted(round(p.get_x(), 6) for p in sp)
        assert x0 == [0.1, 0.4]
    assert "front wheel lift-off" in pf.note.get_text() and "passive" in pf.note.get_text()


def test_time_histories_violation_of_a_plotted_variable():
    variables = ["body.travel_front", "body.travel_rear"]
    runs = _runs(variables)
    viol = [[], [_violation("body.travel_rear", [[0.3, 0.5]], "bump stop")]]
    pf = R.time_histories_figure(runs, variables, viol)
    ax_front, ax_rear = pf.axes.flat[:2]
    sp = _spans(ax_rear)
    assert len(sp) == 1 and sp[0].get_alpha() == pytest.approx(0.15)
    # shaded in the violating run's colour, the bound drawn dotted
    assert sp[0].get_facecolor()[:3] == pytest.approx(_rgb(ax_rear.get_lines()[1].get_color()))
    assert _rgb(ax_rear.get_lines()[1].get_color()) == _rgb("C1")
    assert any(line.get_linestyle() == ":" for line in ax_rear.get_lines())
    assert len(_spans(ax_front)) == 1 and _spans(ax_front)[0].get_alpha() == pytest.approx(0.1)
    legend = [t.get_text() for t in ax_rear.get_legend().get_texts()]
    assert "active (H-inf): bump stop" in legend


def _rgb(c):
    from matplotlib.colors import to_rgb
    return to_rgb(c)


def _sweep_cases(variables, bad_points=()):
    xs = [10.0, 20.0, 30.0, 40.0]
    cases = []
    for k, label in enumerate(("passive", "active")):
        mets = []
        for i, x in enumerate(xs):
            m = {v: {"unit": "m/s2", "gbt4970_pulse": (k + 1) * x * (j + 1)}
                 for j, v in enumerate(variables)}
            if (k, i) in bad_points:
                m[variables[0]]["limits"] = [{"violated": True, "meaning": "lift-off"}]
            mets.append(m)
        cases.append((label, xs, mets))
    return cases


def test_sweep_figure_panels_labels_and_rings():
    variables = _scenario_plots("gbt4970_sweep.yaml", "sweep_indices")
    cases = _sweep_cases(variables, bad_points={(0, 1), (1, 3)})
    pf = R.sweep_figure("speed", "km/h", cases, variables)
    shown = [ax for ax in pf.fig.axes if ax.get_visible()]
    assert len(shown) == len(variables)
    for ax, var in zip(shown, variables):
        assert ax.get_title() == f"max |{var}| [m/s2]"
        assert ax.get_xlabel() == "speed [km/h]"
        assert [t.get_text() for t in ax.get_legend().get_texts()] == ["passive", "active"]
        lines = ax.get_lines()
        assert [list(line.get_xdata()) for line in lines[:1]] == [[10.0, 20.0, 30.0, 40.0]]
        # one ring per (case, point) that violated a limit, in the case's colour
        rings = [line for line in lines if line.get_linestyle() == "None"]
        assert sorted(tuple(line.get_xdata()) for line in rings) == [(20.0,), (40.0,)]
    assert pf.note is not None and pf.note.get_text().startswith("ringed:")
    assert R.sweep_figure("speed", "km/h", _sweep_cases(variables), variables).note is None


@pytest.mark.parametrize("kind", ["time", "sweep"])
def test_layout_matches_tight_layout(kind):
    """The margins computed from the text == those tight_layout measures, within 2 pixels."""
    if kind == "time":
        variables = _scenario_plots("bump40.yaml", "time_histories")
        make = lambda: R.time_histories_figure(_runs(variables), variables)  # noqa: E731
    else:
        variables = _scenario_plots("gbt4970_sweep.yaml", "sweep_indices")
        make = lambda: R.sweep_figure("speed", "km/h", _sweep_cases(variables), variables)  # noqa: E731
    pf = make()
    pf.layout()
    W, H = pf.fig.get_size_inches()
    ours = pf.fig.subplotpars
    ours = [ours.left * W, ours.right * W, ours.bottom * H, ours.top * H,
            ours.wspace, ours.hspace]
    pf.fig.tight_layout()
    ref = pf.fig.subplotpars
    ref = [ref.left * W, ref.right * W, ref.bottom * H, ref.top * H, ref.wspace, ref.hspace]
    px = 2.0 / R.PLOT_DPI
    assert ours[:4] == pytest.approx(ref[:4], abs=px)
    assert ours[4:] == pytest.approx(ref[4:], abs=0.01)


def test_panels_inside_the_figure_and_apart():
    """After drawing: every panel with its labels inside the figure, no two overlapping."""
    variables = ["body.z_s_ddot", "body.travel_front", "ctrl.u_unsat[1]"]
    runs = _runs(variables)
    for run in runs:
        run[4][:, 2] *= 1e5             # wide tick labels in the right column
    pf = R.time_histories_figure(runs, variables, [[_violation("x", [[0.1, 0.2]])], []])
    pf.rgba()
    r = pf.fig.canvas.get_renderer()
    boxes = [ax.get_tightbbox(r) for ax in pf.fig.axes if ax.get_visible()]
    w, h = pf.fig.canvas.get_width_height()
    for b in boxes:
        assert b.x0 >= 0 and b.y0 >= 0 and b.x1 <= w and b.y1 <= h
    for i in range(len(boxes)):
        for j in range(i + 1, len(boxes)):
            assert not boxes[i].overlaps(boxes[j]), (i, j)
    note = pf.note.get_window_extent(r)
    assert all(note.y1 <= b.y0 for b in boxes)


@pytest.mark.parametrize("kind", ["time", "sweep", "one"])
def test_columns_compose_to_the_whole_figure(kind):
    """Each column built and drawn alone, placed from both columns' measurements (as the two
    renderer processes do), composes to the figure drawn whole, pixel for pixel."""
    variables = _scenario_plots("bump40.yaml", "time_histories")
    if kind == "time":
        args = (_runs(variables), variables, [[_violation("x", [[0.1, 0.2]])], []])
        make = lambda c=None: R.time_histories_figure(*args, column=c)  # noqa: E731
    elif kind == "sweep":
        cases = _sweep_cases(variables, {(0, 0)})
        make = lambda c=None: R.sweep_figure("speed", "km/h", cases, variables,  # noqa: E731
                                             column=c)
    else:
        args = (_runs(variables[:3]), variables[:3])
        make = lambda c=None: R.time_histories_figure(*args, column=c)  # noqa: E731
    whole = make().rgba()
    a, b = make(0), make(1)
    ma, mb = a.measure(), b.measure()
    assert [p[1] for p in ma] == [0] * len(ma) and [p[1] for p in mb] == [1] * len(mb)
    a.layout(mb)
    b.layout(ma)
    left, right = a.rgba(), b.rgba()
    out = R.compose(a, left, right)
    assert out is not None and np.array_equal(out, whole)
    # an artist of column 0 reaching into column 1: not composable
    ax = a.axes[0, 0]
    ax.text(0.5, 0.5, "x" * 200, transform=ax.transAxes, clip_on=False)
    assert R.compose(a, a.rgba(), right) is None


def test_png_is_what_savefig_writes():
    variables = ["body.z_s_ddot", "body.phi_ddot"]
    pf = R.time_histories_figure(_runs(variables), variables)
    png = pf.png()
    buf = io.BytesIO()
    pf.fig.savefig(buf, format="png", dpi=R.PLOT_DPI, pil_kwargs=dict(R.PNG_OPTIONS))
    assert png == buf.getvalue()
    # the same pixels as at matplotlib's default compression
    from PIL import Image
    buf6 = io.BytesIO()
    pf.fig.savefig(buf6, format="png", dpi=R.PLOT_DPI)
    assert np.array_equal(np.asarray(Image.open(io.BytesIO(png))),
                          np.asarray(Image.open(buf6)))


def test_cli_renderer_png_equals_in_process(tmp_path, fmu_path):
    """``python -m orchestrator run`` (renderer processes) == ``cli.main`` (drawn in place)."""
    for b in ("Road", "HubMotor", "HalfCar", "Controller"):
        fmu_path(b)
    from orchestrator.cli import main
    scen = ROOT / "scenarios" / "bump40.yaml"
    a, b = tmp_path / "a", tmp_path / "b"
    r = subprocess.run([sys.executable, "-m", "orchestrator", "run", str(scen), "--quiet",
                        "--out", str(a)], cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert main(["run", str(scen), "--quiet", "--out", str(b)]) == 0
    names = sorted(p.name for p in a.iterdir())
    cases = yaml.safe_load(scen.read_text())["cases"]
    assert names == sorted([f"{c}.csv" for c in cases] + ["metrics.json", "time_histories.png"])
    assert names == sorted(p.name for p in b.iterdir())
    for n in names:
        assert (a / n).read_bytes() == (b / n).read_bytes(), n


def test_renderer_that_died_is_replaced(tmp_path):
    """A renderer killed before the job: wait() draws the figure in place, same bytes."""
    script = f"""
import os, signal, sys, time
sys.path.insert(0, {str(ROOT)!r})
import numpy as np
from orchestrator import render, results as R
t = np.linspace(0, 1, 101)
args = ([("a", t, ("x", "y"), ("m", "m"), np.column_stack([t, t * t]))], ["x", "y"], None)
r = render.start()
os.kill(r._pid, signal.SIGKILL)
os.waitpid(r._pid, 0)
r.submit("time_histories_figure", {str(tmp_path / "dead.png")!r}, *args)
print([str(p) for p in r.wait()])
r.close()
r = render.start()
r.submit("time_histories_figure", {str(tmp_path / "live.png")!r}, *args)
r.submit("sweep_figure", {str(tmp_path / "none.png")!r}, "v", "", [], ["x"])
print([str(p) for p in r.wait()])
r.close()
R.plot_time_histories({str(tmp_path / "here.png")!r}, *args)
"""
    r = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                       timeout=120)
    assert r.returncode == 0, r.stderr
    lines = r.stdout.splitlines()
    assert lines == [str([str(tmp_path / "dead.png")]), str([str(tmp_path / "live.png")])]
    here = (tmp_path / "here.png").read_bytes()
    assert (tmp_path / "dead.png").read_bytes() == here
    assert (tmp_path / "live.png").read_bytes() == here
    assert not (tmp_path / "none.png").exists()


# --------------------------------------------------------------------------- CSV and JSON
def _savetxt(t, names, v):
    buf = io.StringIO()
    buf.write(",".join(["time"] + list(names)) + "\n")
    np.savetxt(buf, np.column_stack([t, v]), delimiter=",", fmt="%.17g")
    return buf.getvalue()


finite_or_not = st.one_of(st.floats(allow_nan=True, allow_infinity=True, width=64),
                          st.sampled_from([0.0, -0.0, 5e-324, 1e308, 1e-4, 1 / 3]))


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 9000), st.integers(1, 6), st.lists(finite_or_not, min_size=1, max_size=40))
def test_csv_text_equals_savetxt(n, m, pool):
    rng = np.random.default_rng(n + 17 * m)
    v = rng.choice(np.array(pool), size=(n, m))
    t = np.arange(n) * 1e-4
    names = [f"v[{j}]" for j in range(m)]
    assert R.csv_text(t, names, v) == _savetxt(t, names, v)


json_leaf = st.one_of(st.none(), st.booleans(), st.integers(-10**30, 10**30), finite_or_not,
                      st.text(max_size=8))
json_tree = st.recursive(json_leaf, lambda c: st.one_of(
    st.lists(c, max_size=4), st.tuples(c, c),
    st.dictionaries(st.text(max_size=6), c, max_size=4)), max_leaves=40)


@settings(max_examples=200, deadline=None)
@given(json_tree)
def test_json_text_equals_json_dumps(obj):
    assert R.json_text(obj) == json.dumps(obj, indent=2, allow_nan=True)


@pytest.mark.parametrize("obj", [{1: 2.0, "a": [1, {}]}, {"x": np.int64(3)}, {(1, 2): 3},
                                 {"x": {"y": [math.nan, -math.inf, np.float64(0.1)]}}])
def test_json_text_other_types_as_json(obj):
    try:
        want = json.dumps(obj, indent=2, allow_nan=True)
    except TypeError as e:
        with pytest.raises(TypeError, match=str(e)[:20]):
            R.json_text(obj)
        return
    assert R.json_text(obj) == want


def test_json_text_of_a_metrics_file(tmp_path, fmu_path):
    """The metrics.json of a run: json's text (write_json) == json.dumps of what it holds."""
    from orchestrator.cli import main
    for b in ("Road", "HubMotor", "HalfCar", "Controller"):
        fmu_path(b)
    out = tmp_path / "m"
    assert main(["run", str(ROOT / "scenarios" / "bump40.yaml"), "--quiet", "--no-plots",
                 "--out", str(out)]) == 0
    text = (out / "metrics.json").read_text()
    assert text == json.dumps(json.loads(text), indent=2, allow_nan=True) + "\n"
