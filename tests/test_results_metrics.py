"""orchestrator.results: every metric against an analytic answer.

Signals whose largest magnitude is negative (so a peak taken as ``max`` instead of ``max |.|``
fails), sampled functions whose trapezoidal mean square is known in closed form, limit reports
of piecewise signals whose intervals, durations and worst samples are counted by hand, and the
summaries built from them. No FMU, no reference file.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from orchestrator import results as R


def _m(x, t=None, limits=()):
    """Metrics of one variable ``a.x``."""
    x = np.asarray(x, dtype=float)
    return R.metrics(["a.x"], ["m"], x[:, None], time=t, limits=limits)["a.x"]


# ----------------------------------------------------------------------------- peak, pulse index

@pytest.mark.parametrize("x, peak", [
    ([0.5, -2.0, 1.0], 2.0),              # largest magnitude negative: max would say 1.0
    ([-3.0, -1.0, -0.25], 3.0),           # all negative: max would say -0.25
    ([0.1, 0.4, -0.3], 0.4),              # largest magnitude positive
    ([-7.5], 7.5),                        # one sample
    ([0.0, 0.0], 0.0),
])
def test_peak_abs_and_gbt4970_pulse_are_max_of_magnitude(x, peak):
    m = _m(x)
    assert m["peak_abs"] == peak and m["gbt4970_pulse"] == peak
    assert m["unit"] == "m"


def test_peak_of_a_negative_half_sine():
    # x = -A sin(pi t) on [0, 1] sampled at t = k/100: the peak |x| = A at t = 1/2 (a sample)
    t = np.linspace(0.0, 1.0, 101)
    m = _m(-2.5 * np.sin(np.pi * t), t)
    assert m["peak_abs"] == pytest.approx(2.5, rel=1e-15)
    assert m["gbt4970_pulse"] == m["peak_abs"]


# ----------------------------------------------------------------------------- rms

def test_rms_of_a_constant_negative_signal():
    assert _m([-3.0] * 7)["rms"] == pytest.approx(3.0, rel=1e-15)
    assert _m([-4.0])["rms"] == 4.0               # one sample: |x|


@pytest.mark.parametrize("n", [5, 17, 1001])
def test_rms_of_a_sampled_sine_period_is_amplitude_over_sqrt2(n):
    # the trapezoidal rule integrates sin^2 over a whole period exactly for n >= 3 samples
    t = np.linspace(0.0, 1.0, n)
    assert _m(-1.7 * np.sin(2 * np.pi * t + 0.3))["rms"] == pytest.approx(1.7 / math.sqrt(2), rel=1e-12)


@pytest.mark.parametrize("n", [2, 3, 11, 101])
def test_rms_of_a_ramp_is_the_trapezoidal_mean_square(n):
    # x = -t on [0, 1], step h: trapezoidal integral of t^2 = 1/3 + h^2/6 (error term h^2 f''/12)
    t = np.linspace(0.0, 1.0, n)
    h = 1.0 / (n - 1)
    assert _m(-t)["rms"] == pytest.approx(math.sqrt(1 / 3 + h * h / 6), rel=1e-13)


def test_rms_weights_the_end_samples_by_one_half():
    # [a, b, c]: trapezoidal mean square (a^2/2 + b^2 + c^2/2) / 2; differs from the plain mean
    m = _m([-2.0, 1.0, 0.0])
    assert m["rms"] == pytest.approx(math.sqrt((4.0 / 2 + 1.0 + 0.0) / 2), rel=1e-15)
    assert m["rms"] != pytest.approx(math.sqrt(5.0 / 3))


def test_metrics_keep_columns_apart_and_empty_records_are_nan():
    v = np.array([[1.0, -10.0], [-2.0, 0.0], [0.5, 5.0]])
    m = R.metrics(["a.x", "b.y"], ["m", "N"], v)
    assert m["a.x"]["peak_abs"] == 2.0 and m["b.y"]["peak_abs"] == 10.0
    assert (m["a.x"]["unit"], m["b.y"]["unit"]) == ("m", "N")
    assert m["b.y"]["rms"] == pytest.approx(math.sqrt((100 / 2 + 0 + 25 / 2) / 2))
    e = R.metrics(["a.x"], ["m"], np.zeros((0, 1)))["a.x"]
    assert math.isnan(e["peak_abs"]) and math.isnan(e["rms"]) and math.isnan(e["gbt4970_pulse"])


# ----------------------------------------------------------------------------- limit reports

T = np.arange(10) * 0.5          # 0, 0.5, ..., 4.5 s
X = np.array([0.0, 2.0, 3.0, 0.0, -1.0, -5.0, -4.0, 0.0, 2.5, 0.0])


def _rep(limit, x=X, t=T):
    return R.limit_report(t, x, dict({"variable": "a.x", "meaning": "test"}, **limit))


def test_limit_report_max():
    r = _rep({"max": 1.0})
    # samples 1, 2 (t = 0.5, 1.0) and 8 (t = 4.0) exceed 1: two intervals
    assert r["violated"] and r["n_intervals"] == 2
    assert r["intervals"] == [[0.5, 1.0], [4.0, 4.0]]
    assert r["first"] == 0.5 and r["duration"] == 0.5
    assert (r["worst"], r["worst_time"], r["excess"]) == (3.0, 1.0, 2.0)
    assert r["bound"] == "> 1" and r["max"] == 1.0 and r["min"] is None


def test_limit_report_min_finds_the_most_negative_sample():
    r = _rep({"min": -2.0})
    assert r["intervals"] == [[2.5, 3.0]] and r["duration"] == 0.5
    assert (r["worst"], r["worst_time"], r["excess"]) == (-5.0, 2.5, 3.0)
    assert r["bound"] == "< -2"


def test_limit_report_abs_max_worst_is_the_largest_magnitude():
    r = _rep({"abs_max": 2.2})
    # |x| > 2.2 at samples 2 (3.0), 5 (-5), 6 (-4), 8 (2.5): worst is the negative -5
    assert r["intervals"] == [[1.0, 1.0], [2.5, 3.0], [4.0, 4.0]]
    assert r["n_intervals"] == 3 and r["first"] == 1.0 and r["duration"] == 0.5
    assert (r["worst"], r["worst_time"]) == (-5.0, 2.5)
    assert r["excess"] == pytest.approx(5.0 - 2.2)
    assert r["bound"] == "|.| > 2.2"


def test_limit_report_both_sides_and_no_violation():
    r = _rep({"min": -4.5, "max": 2.8})
    # above 2.8: sample 2 (3.0, excess 0.2); below -4.5: sample 5 (-5, excess 0.5) -> worst -5
    assert r["intervals"] == [[1.0, 1.0], [2.5, 2.5]] and r["duration"] == 0.0
    assert (r["worst"], r["excess"]) == (-5.0, pytest.approx(0.5))
    assert r["bound"] == "> 2.8 or < -4.5"
    ok = _rep({"abs_max": 5.0})           # |x| = 5 is not beyond 5
    assert not ok["violated"] and ok["first"] is None and ok["worst"] is None
    assert ok["n_intervals"] == 0 and ok["intervals"] == [] and ok["excess"] == 0.0


def test_limit_report_without_violation_is_complete_and_bounds_are_strict():
    # samples exactly on a bound do not violate it (value > max, < min, |value| > abs_max)
    for lim in ({"max": 3.0}, {"min": -5.0}, {"abs_max": 5.0}, {"min": -5.0, "max": 3.0}):
        r = R.limit_report(T, X, dict({"variable": "a.x"}, **lim))
        assert r == {"meaning": "", "bound": r["bound"], "min": lim.get("min"),
                     "max": lim.get("max"), "abs_max": lim.get("abs_max"), "violated": False,
                     "first": None, "duration": 0.0, "n_intervals": 0, "intervals": [],
                     "worst": None, "worst_time": None, "excess": 0.0}


def test_limit_report_max_and_abs_max_together():
    # max 2.6 flags 3.0 (t = 1.0); abs_max 4.5 flags -5.0 (t = 2.5): both bounds count
    r = _rep({"max": 2.6, "abs_max": 4.5})
    assert r["intervals"] == [[1.0, 1.0], [2.5, 2.5]] and r["n_intervals"] == 2
    assert (r["worst"], r["excess"]) == (-5.0, pytest.approx(0.5))
    assert r["bound"] == "> 2.6 or |.| > 4.5"


def test_limit_report_violation_at_the_last_sample():
    r = _rep({"max": 0.0}, x=np.array([0.0, 0.0, 1.0, 1.0]), t=np.array([0.0, 1.0, 2.0, 3.0]))
    assert r["intervals"] == [[2.0, 3.0]] and r["duration"] == 1.0 and r["first"] == 2.0


def test_limit_report_lists_at_most_max_intervals_but_counts_all():
    n = R.MAX_INTERVALS + 5
    x = np.tile([0.0, 1.0], n)            # n separate one-sample violations
    t = np.arange(x.size, dtype=float)
    r = _rep({"max": 0.5}, x=x, t=t)
    assert r["n_intervals"] == n and len(r["intervals"]) == R.MAX_INTERVALS
    assert r["intervals"][0] == [1.0, 1.0] and r["intervals"][-1] == [2.0 * R.MAX_INTERVALS - 1] * 2


def test_metrics_attach_limit_reports_by_name_and_element():
    v = np.column_stack([X, -X, X])
    m = R.metrics(["c.u[1]", "c.u[2]", "c.uu"], ["N"] * 3, v, time=T,
                  limits=[{"variable": "c.u", "abs_max": 4.5, "meaning": "actuator"},
                          {"variable": "c.uu", "min": -4.5, "meaning": "other"}])
    assert m["c.u[1]"]["limits"][0]["worst"] == -5.0 and m["c.u[2]"]["limits"][0]["worst"] == 5.0
    assert [n for n, _ in R.violations(m)] == ["c.u[1]", "c.u[2]", "c.uu"]
    assert len(R.limits_checked(m)) == 3
    # the limit of c.u is not applied to c.uu (a name that merely starts with "c.u")
    assert [r["meaning"] for r in m["c.uu"]["limits"]] == ["other"]
    # without a time vector the intervals are in sample indices
    mi = R.metrics(["c.u[1]"], ["N"], X[:, None], limits=[{"variable": "c.u", "max": 1.0,
                                                           "meaning": ""}])
    assert mi["c.u[1]"]["limits"][0]["intervals"] == [[1.0, 2.0], [8.0, 8.0]]


def test_metrics_take_limit_objects_of_the_scenario():
    from orchestrator.limits import Limit
    lim = Limit(variable="a.x", min=-2.0, max=None, abs_max=None, meaning="lift-off",
                path="limits.a.x")
    r = R.metrics(["a.x"], ["m"], X[:, None], time=T, limits=[lim])["a.x"]["limits"][0]
    assert r["violated"] and r["worst"] == -5.0 and r["meaning"] == "lift-off"


def test_violations_keep_only_violated_limits():
    m = R.metrics(["a.x"], ["m"], X[:, None], time=T,
                  limits=[{"variable": "a.x", "max": 10.0, "meaning": "never"},
                          {"variable": "a.x", "min": -1.0, "meaning": "sometimes"}])
    assert [r["meaning"] for _, r in R.violations(m)] == ["sometimes"]
    assert [r["meaning"] for _, r in R.limits_checked(m)] == ["never", "sometimes"]


def test_violations_skip_variables_without_limits():
    m = R.metrics(["a.x", "b.y"], ["m", "m"], np.column_stack([X, X]), time=T,
                  limits=[{"variable": "b.y", "max": 1.0, "meaning": "only b"}])
    assert "limits" not in m["a.x"]
    assert [n for n, _ in R.violations(m)] == ["b.y"] and [n for n, _ in R.limits_checked(m)] == ["b.y"]


def test_integer_samples_are_taken_as_floats():
    # (4e9)^2 overflows int64: the rms must be computed in floating point
    big = np.array([[4_000_000_000], [-4_000_000_000], [4_000_000_000]], dtype=np.int64)
    m = R.metrics(["a.n"], ["1"], big)["a.n"]
    assert m["peak_abs"] == 4e9 and m["rms"] == pytest.approx(4e9, rel=1e-15)


def test_bound_line_is_the_bound_the_worst_sample_crossed():
    assert R._bound_line(_rep({"max": 1.0}), X) == 1.0
    assert R._bound_line(_rep({"min": -2.0}), X) == -2.0
    assert R._bound_line(_rep({"abs_max": 2.2}), X) == -2.2      # worst is negative
    assert R._bound_line(_rep({"abs_max": 2.2}, x=-X), -X) == 2.2
    # worst sample exactly on the max (or min) bound but beyond abs_max: the abs_max line
    x = np.array([0.0, 2.0, 1.0])
    assert R._bound_line(_rep({"max": 2.0, "abs_max": 1.5}, x=x, t=T[:3]), x) == 1.5
    assert R._bound_line(_rep({"min": -2.0, "abs_max": 1.5}, x=-x, t=T[:3]), -x) == -1.5


# ----------------------------------------------------------------------------- summaries

def test_summary_table_prints_peak_and_rms_of_each_case():
    a = R.metrics(["a.x"], ["m"], np.array([[-2.0], [1.0], [0.0]]))
    b = R.metrics(["a.x"], ["m"], np.array([[0.5], [0.5], [0.5]]))
    txt = R.summary_table([("A", a), ("B", b)], ["a.x", "a.missing"])
    rows = {ln.split()[0]: ln.split()[1:] for ln in txt.splitlines()[2:]}
    assert rows["a.x"] == ["2", "0.5", f"{math.sqrt(1.5):.5g}", "0.5"]
    assert rows["a.missing"] == ["-"] * 4


def _sweep_points(peaks):
    return [R.metrics(["a.x"], ["m"], np.array([[0.0], [-p]])) for p in peaks]


def test_sweep_summary_table_per_point_and_mean():
    few = R.sweep_summary_table([("A", [1.0, 2.0], _sweep_points([3.0, 5.0]))], ["a.x"], "v")
    assert few.splitlines()[-1].split()[-2:] == ["3", "5"] and "v=1" in few and "v=2" in few
    many = R.sweep_summary_table([("A", list(range(9)), _sweep_points(range(1, 10)))], ["a.x"], "v")
    assert "mean over the v sweep" in many and many.splitlines()[-1].split()[-1] == "5"


def test_sweep_violations_summary_reports_the_largest_magnitude_and_spans():
    lim = [{"variable": "a.x", "abs_max": 1.0, "meaning": "lim"}]
    xs = [10.0, 20.0, 30.0, 40.0, 50.0]
    sig = [[0.0, 2.0], [0.0, -6.0], [0.0, 0.5], [0.0, 3.0], [0.0, 1.5]]
    mets = [R.metrics(["a.x"], ["m"], np.array(s)[:, None], limits=lim) for s in sig]
    txt = R.sweep_violations_summary([("A", xs, mets)], "speed", "km/h")
    assert "speed 10-20, 40-50 km/h" in txt and "(4 of 5 points; worst -6)" in txt
    assert R.sweep_violations_summary([("A", xs, _sweep_points([1, 2, 3, 4, 5]))]) == ""


def test_violations_summary_names_interval_worst_and_duration():
    m = R.metrics(["a.x"], ["m"], X[:, None], time=T,
                  limits=[{"variable": "a.x", "min": -2.0, "meaning": "lift-off"}])
    ok = R.metrics(["a.x"], ["m"], np.zeros((3, 1)), limits=[{"variable": "a.x", "min": -2.0,
                                                             "meaning": "lift-off"}])
    txt = R.violations_summary([("A", m), ("B", ok)])
    assert "A: lift-off: a.x < -2 at 2.5-3 s; worst -5 at 2.5 s, 500 ms in total" in txt
    assert "B: no limit exceeded" in txt
    assert R.violations_summary([("A", R.metrics(["a.x"], ["m"], X[:, None]))]) == ""


def test_groups_are_runs_of_consecutive_indices():
    assert R._groups([0, 1, 2, 5, 7, 8]) == [[0, 1, 2], [5], [7, 8]]
    assert R._groups([]) == []


def test_csv_text_round_trips_doubles():
    t = np.array([0.0, 0.1, 0.30000000000000004])
    v = np.array([[1 / 3, -2e-300], [np.pi, -0.0], [1e300, 5.0]])
    txt = R.csv_text(t, ["a.x", "b.y"], v)
    lines = txt.splitlines()
    assert lines[0] == "time,a.x,b.y"
    back = np.array([[float(c) for c in ln.split(",")] for ln in lines[1:]])
    assert np.array_equal(back[:, 0], t) and np.array_equal(back[:, 1:], v)


# ----------------------------------------------------------------------------- exact text
# The terminal summaries and the CSV, written out by hand for small inputs: column widths (the
# widest cell), the first column left-aligned and the others right-aligned, two spaces apart.

def test_summary_table_text():
    a = R.metrics(["a.x"], ["m"], np.array([[-2.0], [1.0], [0.0]]))     # peak 2, rms sqrt(1.5)
    b = R.metrics(["a.x"], ["m"], np.array([[0.5], [0.5], [0.5]]))
    assert R.summary_table([("A", a), ("B", b)], ["a.x", "b.missing"]).split("\n") == [
        "variable   A peak  B peak  A rms   B rms",
        "---------  ------  ------  ------  -----",
        "a.x             2     0.5  1.2247    0.5",
        "b.missing       -       -       -      -",
    ]


def test_sweep_summary_table_text_at_eight_points_and_above():
    eight = R.sweep_summary_table([("A", [1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0],
                                    _sweep_points(range(1, 9)))], ["a.x"])
    assert eight.split("\n") == [
        "gbt4970_pulse per sweep point",
        "variable  case  sweep=1  sweep=2  sweep=3  sweep=4  sweep=5  sweep=6  sweep=7  sweep=8",
        "--------  ----  -------  -------  -------  -------  -------  -------  -------  -------",
        "a.x          A        1        2        3        4        5        6        7        8",
    ]
    nine = R.sweep_summary_table([("case A", list(range(9)), _sweep_points(range(1, 10)))],
                                 ["a.x"], metric="peak_abs")
    assert nine.split("\n") == [
        "mean over the sweep sweep of peak_abs",
        "variable  case A",
        "--------  ------",
        "a.x            5",
    ]


def _intervals(n):
    """``a.x`` exceeding 0.5 in ``n`` one-sample intervals at t = 0.5, 1.5, ... (step 0.5 s)."""
    return np.tile([0.0, 1.0], n)


def test_violations_summary_text():
    lim = [{"variable": "a.x", "max": 0.5, "meaning": "lim"},
           {"variable": "b.y", "max": 0.5, "meaning": "lim"}]
    t = 0.5 * np.arange(10)
    ok = R.metrics(["a.x", "b.y"], ["m", "m"], np.zeros((10, 2)), time=t, limits=lim)
    bad = R.metrics(["a.x", "b.y"], ["m", "m"],
                    np.column_stack([_intervals(5), np.concatenate([_intervals(4), [0, 0]])]),
                    time=t, limits=lim)
    # one interval of 1.2449 ms: 1.24 ms in total (1001 us per ms would print 1.25)
    dur = R.metrics(["c.z"], ["m"], np.array([[5.0], [5.0]]), time=np.array([0.0, 0.0012449]),
                    limits=[{"variable": "c.z", "max": 1.0, "meaning": "other"}])
    assert R.violations_summary([("ok", ok), ("bad", bad), ("dur", dur)]).split("\n") == [
        "validity limits (where the model's assumptions stop being true)",
        "  ok: no limit exceeded",
        "  bad: lim: a.x > 0.5 at 0.5-0.5 s, 1.5-1.5 s, 2.5-2.5 s, 3.5-3.5 s (+1 more); "
        "worst 1 at 0.5 s, 0 ms in total",
        "  bad: lim: b.y > 0.5 at 0.5-0.5 s, 1.5-1.5 s, 2.5-2.5 s, 3.5-3.5 s; "
        "worst 1 at 0.5 s, 0 ms in total",
        "  dur: other: c.z > 1 at 0-0.001245 s; worst 5 at 0 s, 1.24 ms in total",
    ]


def test_sweep_violations_summary_text():
    lim = [{"variable": "a.x", "abs_max": 1.0, "meaning": "lim"}]
    xs = [10.0, 20.0, 30.0, 40.0, 50.0]
    # violated at 10, 20, 30 (a run of three) and 50; the largest magnitude 6 first as -6
    sig = [[0.0, 2.0], [0.0, -6.0], [0.0, 6.0], [0.0, 0.5], [0.0, 1.5]]
    mets = [R.metrics(["a.x"], ["m"], np.array(s)[:, None], limits=lim) for s in sig]
    clean = [R.metrics(["a.x"], ["m"], np.zeros((2, 1)), limits=lim) for _ in xs]
    assert R.sweep_violations_summary([("A", xs, mets), ("B", xs, clean)]).split("\n") == [
        "validity limits per sweep (where the model's assumptions stop being true)",
        "  A: lim: a.x |.| > 1 at sweep 10-30, 50 (4 of 5 points; worst -6)",
        "  B: no limit exceeded at any sweep",
    ]
    assert R.sweep_violations_summary([("A", xs, mets)], "speed", "km/h").split("\n")[1] == \
        "  A: lim: a.x |.| > 1 at speed 10-30, 50 km/h (4 of 5 points; worst -6)"


def test_csv_text_is_seventeen_significant_digits():
    txt = R.csv_text(np.array([0.0, 0.5]), ["a.x", "b.y"], np.array([[1e300, 1.0], [-0.1, -0.0]]))
    assert txt == "time,a.x,b.y\n0,1.0000000000000001e+300,1\n0.5,-0.10000000000000001,-0\n"


def test_sweep_summaries_with_failed_points():
    pts = _sweep_points([3.0, 5.0, 7.0])
    few = R.sweep_summary_table([("A", [1.0, 2.0, 3.0], [pts[0], None, pts[2]])], ["a.x"])
    assert few.split("\n")[-1] == "a.x          A        3   failed        7"
    many = [("A", list(range(9)), pts + [None] * 6), ("B", list(range(9)), [None] * 9)]
    assert R.sweep_summary_table(many, ["a.x"]).split("\n")[-1] == "a.x       5 (6 failed)  all failed"
    lim = [{"variable": "a.x", "abs_max": 1.0, "meaning": "lim"}]
    clean = R.metrics(["a.x"], ["m"], np.zeros((2, 1)), limits=lim)
    bad = R.metrics(["a.x"], ["m"], np.array([[0.0], [2.0]]), limits=lim)
    # a failed point is neither a violation nor a clean point; a clean case before a violated one
    txt = R.sweep_violations_summary([("A", [1.0, 2.0], [clean, None]),
                                      ("B", [1.0, 2.0], [None, bad])])
    assert txt.split("\n")[1:] == ["  A: no limit exceeded at any sweep",
                                    "  B: lim: a.x |.| > 1 at sweep 2 (1 of 2 points; worst 2)"]
