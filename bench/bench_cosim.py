"""Co-simulation bench: ``make bench`` / ``python bench/bench_cosim.py [--repeat N] [--quick]``.

Measures side by side, in one process and one run, on this machine:

(a) the GB/T 4970 sweep (scenarios/gbt4970_sweep.yaml: 26 speeds x 6 cases, 1 s each at the
    default step 1e-4 s) through the orchestrator with the compiled loop on a process pool over
    all cores; also serially, with the CLI end to end, and its peak memory;
(b) bump40 (scenarios/bump40.yaml, 3 cases) with the compiled loop and with the Python loop;
(c) the same closed loops simulated monolithically in numpy (bench/monolithic.py): one run at a
    time (Python loop over the steps) and the whole sweep batched (vectorized across runs);
(d) the same system run by libcosim (libcosimpy API, bench/peers.py): bump40 and the sweep;
(e) a plain fmpy loop (FMU2Slave getReal/setReal/doStep from Python every step): bump40;
(f) the limit: the same closed loop fused into one C program from the blocks' own model.c
    (bench/fused.py, no FMI boundary) on the sweep and bump40, and each block's cost alone,
    through the FMI calls of the macro step and through its hooks;
(g) the user's whole commands as processes: both scenarios end to end with their plots and
    with --no-plots, ``validate``, and ``python -c "import numpy, fmpy"`` (the floor of any
    Python host), interleaved; and what validation costs inside a run;
plus a 100 s random-road run recorded with decimation (memory per kept row, not per step).
Every table states the load average it was measured at.

Wall times are the minimum over ``--repeat`` repetitions (the machine is shared: noise only
adds time). Every peer's results are checked against the orchestrator's (peaks, or bit for bit
where the call sequence is the same) so the timings compare the same computation.
"""
from __future__ import annotations

import argparse
import multiprocessing as mp
import os
import platform
import resource
import shutil
import subprocess
import sys
import tempfile
import time
import tracemalloc
from dataclasses import replace
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "bench"))

import numpy as np  # noqa: E402

import fused  # noqa: E402
import monolithic  # noqa: E402
import peers  # noqa: E402
from orchestrator import master  # noqa: E402
from orchestrator.errors import ScenarioError  # noqa: E402
from orchestrator.plan import sweep_plans, validate  # noqa: E402
from orchestrator.results import metrics  # noqa: E402
from orchestrator.sweep import run_many  # noqa: E402

SIX = ("body.z_s_ddot", "body.phi_ddot", "body.travel_front", "body.travel_rear",
       "body.tyre_load_front", "body.tyre_load_rear")


def _machine():
    """One line describing this machine and the software versions."""
    cpu = "?"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    import fmpy
    vers = [f"Python {platform.python_version()}", f"numpy {np.__version__}",
            f"fmpy {fmpy.__version__}"]
    try:
        from importlib.metadata import version
        vers.append(f"libcosimpy {version('libcosimpy')}")
        vers.append(f"dask {version('dask')}")
    except Exception:  # noqa: BLE001 - optional packages
        pass
    gcc = subprocess.run(["gcc", "-dumpfullversion"], capture_output=True, text=True).stdout.strip()
    return (f"{cpu}, {os.cpu_count()} cores, {platform.system()} {platform.release()}, "
            f"gcc {gcc}, " + ", ".join(vers))


def _best(fn, repeat):
    """(min wall time, last result) over ``repeat`` calls."""
    t_min, res = float("inf"), None
    for _ in range(repeat):
        t = time.perf_counter()
        res = fn()
        t_min = min(t_min, time.perf_counter() - t)
    return t_min, res


def _peaks_of(res):
    m = metrics(res.names, res.units, res.values)
    return {k: m[k]["peak_abs"] for k in SIX}


def _rel_dev(a, b):
    """Largest relative difference between two peak dicts."""
    return max(abs(a[k] / b[k] - 1.0) if b[k] else abs(a[k]) for k in SIX)


def _cpu():
    t = os.times()
    return t.user + t.system + t.children_user + t.children_system


def _load():
    return os.getloadavg()[0]


class _Rows(list):
    """Result rows; each gets the 1-minute load average when it is measured."""

    def append(self, row):  # noqa: D102
        super().append(tuple(row) + (_load(),))


#: Validation phases of a run, timed in a fresh process (what ``run`` does before stepping).
_VALIDATION_SCRIPT = """
import json, sys, time
t0 = time.perf_counter()
from orchestrator.plan import validate
from orchestrator.size import Budget
from orchestrator.designcheck import problems as design_problems
from orchestrator.precheck import check_parameters
t1 = time.perf_counter()
scen, plans = validate(sys.argv[1], None, Budget())     # as orchestrator.cli._validate
assert not design_problems(scen, plans)
t2 = time.perf_counter()
assert not check_parameters(scen, plans)
t3 = time.perf_counter()
print(json.dumps({"imports": t1 - t0, "validate": t2 - t1, "precheck": t3 - t2}))
"""


#: What a renderer process does for bump40's figure, by phase, CPU time in a fresh process.
_PLOT_SCRIPT = """
import json, sys, time
cpu = time.process_time
t = cpu()
from orchestrator import render
render._imports()                      # what a renderer imports before its first job
imports = cpu() - t
from orchestrator import results as R
from orchestrator.plan import validate
from orchestrator.sweep import run_many
scen, plans = validate(sys.argv[1])
runs = run_many(plans, jobs=1, progress=False, keep_series=True, limits=scen.limits)
args = ([(p.label, t, p.record_names, p.record_units, v) for p, (m, (t, v)) in zip(plans, runs)],
        [str(r) for r in scen.plot_time], [R.violations(m) for m, _ in runs])
out = {"imports": imports}
t = cpu(); a = R.time_histories_figure(*args, column=0); out["build"] = cpu() - t
b = R.time_histories_figure(*args, column=1)
t = cpu(); ma = a.measure(); a.layout(b.measure()); out["place"] = cpu() - t
b.layout(ma)
t = cpu(); left = a.rgba(); out["draw"] = cpu() - t
right = b.rgba()
t = cpu(); img = R.compose(a, left, right); png = a.png(img); out["png"] = cpu() - t
t = cpu(); R.time_histories_figure(*args).png(); out["whole, one process"] = cpu() - t
print(json.dumps(out))
"""


def _plot_phases(snap, repeat):
    """CPU seconds of each renderer phase for bump40's figure (best of ``repeat`` processes)."""
    import json
    best = None
    for _ in range(repeat):
        r = subprocess.run([sys.executable, "-c", _PLOT_SCRIPT,
                            str(snap / "scenarios" / "bump40.yaml")], cwd=ROOT,
                           capture_output=True, text=True)
        assert r.returncode == 0, r.stderr
        ph = json.loads(r.stdout)
        best = ph if best is None else {k: min(v, best[k]) for k, v in ph.items()}
    return best, _load()


def _commands(snap, repeat):
    """(g): whole commands as processes, interleaved ``repeat`` times.

    Returns
    -------
    rows : dict
        key -> (what, min wall [s], CPU [s] of that repetition, 1-min load before it).
    phases : dict
        scenario -> validation phases (s), best of ``repeat`` fresh processes.
    """
    py = sys.executable
    sw, b40 = str(snap / "scenarios" / "gbt4970_sweep.yaml"), str(snap / "scenarios" / "bump40.yaml")
    run = [py, "-m", "orchestrator", "run"]
    cmds = [
        ("g0", 'python -c "import numpy, fmpy"', [py, "-c", "import numpy, fmpy"]),
        ("g1", "bump40: run --quiet (CSVs, metrics.json, time_histories.png)",
         run + [b40, "--quiet", "--out", "{out}"]),
        ("g2", "bump40: run --quiet --no-plots", run + [b40, "--quiet", "--no-plots", "--out", "{out}"]),
        ("g3", "gbt4970 sweep: run --quiet (metrics.json, sweep_indices.png)",
         run + [sw, "--quiet", "--out", "{out}"]),
        ("g4", "gbt4970 sweep: run --quiet --no-plots",
         run + [sw, "--quiet", "--no-plots", "--out", "{out}"]),
        ("g5", "gbt4970 sweep: validate --quiet",
         [py, "-m", "orchestrator", "validate", sw, "--quiet"]),
    ]
    best: dict = {}
    for _ in range(repeat):
        for key, what, cmd in cmds:
            with tempfile.TemporaryDirectory() as d:
                argv = [c.replace("{out}", str(Path(d) / "out")) for c in cmd]
                load = _load()
                r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
                t = time.perf_counter()
                r = subprocess.run(argv, cwd=ROOT, capture_output=True, text=True)
                wall = time.perf_counter() - t
                r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
                assert r.returncode == 0, (argv, r.stderr)
                if "--no-plots" not in cmd and "run" in cmd:
                    assert list(Path(d, "out").glob("*.png")), argv
            cpu = (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime)
            if key not in best or wall < best[key][1]:
                best[key] = (what, wall, cpu, load)
    phases = {}
    import json
    for name, path in (("bump40", b40), ("gbt4970 sweep", sw)):
        for _ in range(repeat):
            r = subprocess.run([py, "-c", _VALIDATION_SCRIPT, path], cwd=ROOT,
                               capture_output=True, text=True)
            assert r.returncode == 0, r.stderr
            ph = json.loads(r.stdout)
            if name not in phases or sum(ph.values()) < sum(phases[name].values()):
                phases[name] = ph
    return best, phases


def _lc_worker(plan):
    r = peers.libcosim_run(plan)
    return r["setup"] + r["sim"], r["values"], r["ok"]


def main(argv=None) -> int:
    """Run the bench and print the tables.

    Parameters
    ----------
    argv : list of str, optional

    Returns
    -------
    int
        0 (the table reports which targets were met); 2 if a scenario cannot be loaded.
    """
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeat", type=int, default=3, help="repetitions, min taken (default 3)")
    ap.add_argument("--quick", action="store_true",
                    help="skip the libcosim sweep and the 100 s random-road run")
    args = ap.parse_args(argv)
    R = max(1, args.repeat)
    rows = _Rows()   # (key, what, workload, runs, steps, wall, note, load after it)
    load0 = os.getloadavg()
    print(f"machine: {_machine()}")
    print(f"date: {time.strftime('%Y-%m-%d %H:%M:%S %Z')}; load average at start "
          f"{load0[0]:.2f} {load0[1]:.2f} {load0[2]:.2f}; repeat {R} (min)")

    # a private snapshot of the FMUs, gains and scenarios: other jobs on a shared checkout may
    # rebuild fmus/ while the bench runs
    snap = Path(tempfile.mkdtemp(prefix="bench_cosim_"))
    for d in ("fmus", "gains", "scenarios"):
        shutil.copytree(ROOT / d, snap / d)
    try:
        scen_s, plans_s = validate(snap / "scenarios" / "gbt4970_sweep.yaml")
        _, bump = validate(snap / "scenarios" / "bump40.yaml")
    except ScenarioError as e:
        print(e.report(), file=sys.stderr)
        return 2
    allp = [p for c in plans_s for p in sweep_plans(scen_s, c)]
    n_sweep = sum(p.n_steps for p in allp)
    n_bump = sum(p.n_steps for p in bump)
    lib = master.cmaster_library()          # compile (once) outside the timings
    master.run(bump[0])                     # warm: extraction, library loading

    # ---------------------------------------------------------------- (a) sweep, compiled
    st = {}
    c0 = _cpu()
    t_a, sweep_res = _best(lambda: run_many(allp, progress=False, stats=st), 2 * R)
    cpu_a = (_cpu() - c0) / (2 * R)
    rows.append(("a", f"orchestrator, compiled loop, {st['backend']}", "gbt4970 sweep",
                 len(allp), n_sweep, t_a, f"CPU {cpu_a:.2f} s per sweep"))
    t_a1, serial_res = _best(lambda: run_many(allp, jobs=1, progress=False), R)
    rows.append(("a1", "orchestrator, compiled loop, serial", "gbt4970 sweep", len(allp),
                 n_sweep, t_a1, f"identical to pool: {serial_res == sweep_res}"))
    rss = st["workers"]

    def cli():
        with tempfile.TemporaryDirectory() as d:
            r = subprocess.run([sys.executable, "-m", "orchestrator", "run",
                                str(snap / "scenarios" / "gbt4970_sweep.yaml"), "--quiet",
                                "--no-plots", "--out", d], cwd=ROOT, capture_output=True,
                               text=True)
            assert r.returncode == 0, r.stderr
    t_cli, _ = _best(cli, R)
    rows.append(("a2", "CLI end to end (start-up, validation, metrics.json)", "gbt4970 sweep",
                 len(allp), n_sweep, t_cli, "python -m orchestrator run ... --quiet --no-plots"))

    # ---------------------------------------------------------------- (d2) libcosim sweep
    # before (d1): forks a pool before this process has started any libcosim threads
    lc_reason = peers.libcosim_available()
    lc_sweep = None
    if lc_reason is None and not args.quick:
        ctx = mp.get_context("fork")
        c0 = _cpu()
        t = time.perf_counter()
        with ctx.Pool(os.cpu_count() or 1) as pool:
            lc_res = pool.map(_lc_worker, allp, chunksize=1)
        lc_sweep = time.perf_counter() - t
        lc_cpu = _cpu() - c0
        rows.append(("d2", "libcosim, process pool", "gbt4970 sweep", len(allp), n_sweep,
                     lc_sweep, f"CPU {lc_cpu:.1f} s; all ok: {all(r[2] for r in lc_res)}"))

    # ---------------------------------------------------------------- (b) bump40
    t_b, bres = _best(lambda: [master.run(p, loop="c") for p in bump], R)
    rows.append(("b", "orchestrator, compiled loop", "bump40", len(bump), n_bump, t_b,
                 "serial, incl. instantiation"))
    t_bp, bpy = _best(lambda: [master.run(p, loop="python") for p in bump], 1)
    same = all(np.array_equal(x.values, y.values) for x, y in zip(bres, bpy))
    rows.append(("b1", "orchestrator, Python loop", "bump40", len(bump), n_bump, t_bp,
                 f"bit-identical to compiled: {same}"))
    bump_peaks = [_peaks_of(r) for r in bres]

    # ---------------------------------------------------------------- (c) numpy
    monolithic.run_one(bump[0])            # warm the discretization cache like a user would
    t_c1, c1 = _best(lambda: [monolithic.run_one(p) for p in bump], R)
    dev_c1 = max(_rel_dev(a, b) for a, b in zip(c1, bump_peaks))
    rows.append(("c1", "numpy monolithic, one run at a time", "bump40", len(bump), n_bump, t_c1,
                 f"peaks vs co-sim: max rel. dev. {dev_c1:.1e}"))
    t_c2, c2 = _best(lambda: monolithic.run_batch(allp), max(1, R - 1))
    sweep_peaks = [{k: m[k]["peak_abs"] for k in SIX} for m, _ in sweep_res]
    dev_c2 = max(_rel_dev(a, b) for a, b in zip(c2, sweep_peaks))
    rows.append(("c2", "numpy monolithic, batched across runs", "gbt4970 sweep", len(allp),
                 n_sweep, t_c2, f"serial; peaks vs co-sim: max rel. dev. {dev_c2:.1e}"))

    # ---------------------------------------------------------------- (d1) libcosim bump40
    if lc_reason is None:
        lcs = [peers.libcosim_run(p) for p in bump]
        t_d = min(sum(r["setup"] + r["sim"] for r in [peers.libcosim_run(p) for p in bump])
                  for _ in range(R))
        jac = [master.run(replace(p, algorithm="jacobi")) for p in bump]
        dev_d = max(_rel_dev({k: float(np.nanmax(np.abs(r["values"][:, j.names.index(k)])))
                             for k in SIX}, _peaks_of(j)) for r, j in zip(lcs, jac))
        rows.append(("d1", "libcosim (fixed-step, libcosimpy)", "bump40", len(bump), n_bump,
                     t_d, f"incl. setup; peaks vs orchestrator Jacobi: max rel. dev. "
                     f"{dev_d:.1e}"))
        if lc_sweep is not None:
            lc_peaks = [{k: float(np.nanmax(np.abs(v[:, allp[0].record_names.index(k)])))
                         for k in SIX} for _, v, _ in lc_res]
            dev = max(_rel_dev(a, b) for a, b in zip(lc_peaks, sweep_peaks))
            j = next(i for i, r in enumerate(rows) if r[0] == "d2")
            rows[j] = rows[j][:6] + (rows[j][6] + f"; peaks vs orchestrator: max rel. dev. "
                                                  f"{dev:.1e}",) + rows[j][7:]
    else:
        print(f"libcosim: cannot run: {lc_reason}")

    # ---------------------------------------------------------------- (e) plain fmpy
    t_e, eres = _best(lambda: [peers.fmpy_run(p, master._unzip) for p in bump], 1)
    same_e = all(np.array_equal(e["values"], b.values) for e, b in zip(eres, bres))
    rows.append(("e", "plain fmpy loop (FMU2Slave get/set/doStep)", "bump40", len(bump), n_bump,
                 t_e, f"bit-identical to the orchestrator: {same_e}"))

    # ---------------------------------------------------------------- (f) fused C loop
    fused.check_wiring(scen_s)
    fused.library()                         # compile once, outside the timings
    f_loop = f_setup = 0.0
    same_f, dev_f = True, 0.0
    for p, (m, _) in zip(allp, sweep_res):
        best_loop = float("inf")
        for _ in range(max(1, R - 1)):
            vals, loop_s, setup_s = fused.run_timed(p)
            best_loop = min(best_loop, loop_s)
        f_loop += best_loop
        f_setup += setup_s
        mf = metrics(p.record_names, p.record_units, vals)
        same_f &= mf == m
        dev_f = max(dev_f, _rel_dev({k: mf[k]["peak_abs"] for k in SIX},
                                    {k: m[k]["peak_abs"] for k in SIX}))
    rows.append(("f", "fused C loop (blocks' model.c, no FMI), serial", "gbt4970 sweep",
                 len(allp), n_sweep, f_loop,
                 f"thread CPU of the loops (+{f_setup:.3f} s setup); metrics identical to the "
                 f"co-simulation: {same_f}; peaks max rel. dev. {dev_f:.1e}"))
    fb = [fused.run_timed(p) for p in bump]
    t_f1 = min(sum(fused.run_timed(p)[1] for p in bump) for _ in range(R))
    same_f1 = all(np.array_equal(v, r.values) for (v, _, _), r in zip(fb, bres))
    rows.append(("f1", "fused C loop", "bump40", len(bump), n_bump, t_f1,
                 f"thread CPU; recorded values bit-identical to the co-simulation: {same_f1}"))
    costs = fused.block_costs(bump[-1])
    # one sweep run in this process, CPU: the whole master.run, its metrics with the scenario's
    # limits (what a pool worker computes per run), the fused loop
    pm = allp[len(allp) // 2]
    per_run = {}
    for key, fn in (("run", lambda: master.run(pm)),
                    ("metrics", lambda: metrics(pm.record_names, pm.record_units, pr.values,
                                                time=pr.time, limits=scen_s.limits)),
                    ("fused", lambda: fused.run_timed(pm))):
        pr = master.run(pm) if key == "metrics" else None
        best_t = float("inf")
        for _ in range(R):
            t = time.process_time()
            fn()
            best_t = min(best_t, time.process_time() - t)
        per_run[key] = best_t
    load_f = _load()

    # ---------------------------------------------------------------- (g) whole commands
    cmd_rows, phases = _commands(snap, R)
    plot_ph, load_ph = _plot_phases(snap, R)

    # ---------------------------------------------------------------- memory
    mem = {}
    tracemalloc.start()
    master.run(allp[0])
    mem["run_traced"] = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    mem["workers_rss"] = rss
    mem["self_rss"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    if not args.quick:
        _, rplans = validate(snap / "scenarios" / "seed001_random.yaml")
        p100 = replace(rplans[1], n_steps=1_000_000)         # 100 s at 1e-4 s
        dec = 100
        master.run(replace(p100, n_steps=1000), record_every=dec)
        rss0 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
        tracemalloc.start()
        t = time.perf_counter()
        r100 = master.run(p100, record_every=dec)
        mem["rr_wall"] = time.perf_counter() - t
        mem["rr_traced"] = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
        mem["rr_rss_growth"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - rss0
        mem["rr_kept"] = r100.values.nbytes + r100.time.nbytes
        mem["rr_full"] = (p100.n_steps + 1) * (len(p100.record_names) + 1) * 8
        mem["rr_shape"] = r100.values.shape
        mem["rr_case"] = p100.case

    # ---------------------------------------------------------------- report
    load1 = os.getloadavg()
    print(f"load average at end {load1[0]:.2f} {load1[1]:.2f} {load1[2]:.2f}\n")
    print("| key | what | workload | runs | macro steps | wall [s] | us per macro step | load | "
          "notes |")
    print("|---|---|---|---|---|---|---|---|---|")
    order = ["a", "a1", "a2", "b", "b1", "c1", "c2", "d1", "d2", "e", "f", "f1"]
    by = {r[0]: r for r in rows}
    for k in order:
        if k in by:
            _, what, wl, runs, steps, wall, note, load = by[k]
            print(f"| ({k}) | {what} | {wl} | {runs} | {steps:,} | {wall:.3f} | "
                  f"{1e6 * wall / steps:.3f} | {load:.2f} | {note} |")
    us = {k: 1e6 * r[5] / r[4] for k, r in by.items()}
    keys = [k for k in ("a", "b", "c1", "c2", "d1", "d2", "e", "f") if k in us]
    print("\nRatios of the cost per macro step (row / column; > 1: the row is slower):\n")
    print("| | " + " | ".join(f"({k})" for k in keys) + " |")
    print("|---" * (len(keys) + 1) + "|")
    for a in keys:
        print(f"| ({a}) | " + " | ".join(f"{us[a] / us[b]:.2f}" for b in keys) + " |")

    # ------------------------------------------------ (f) the limit: fused loop and blocks
    ncpu = os.cpu_count() or 1
    us_f = 1e6 * by["f"][5] / by["f"][4]
    us_cpu_a = 1e6 * cpu_a / n_sweep
    print(f"\n(f) The limit (load average {load_f:.2f}): the orchestrator's CPU time per macro "
          f"step on the sweep (all processes, incl. instantiation, metrics, pool) "
          f"{us_cpu_a:.3f} us = {us_cpu_a / us_f:.2f}x the fused C loop's {us_f:.3f} us; "
          f"the compiled master loop alone on bump40 (b) {us['b']:.3f} us = "
          f"{us['b'] / us['f1']:.2f}x the fused loop's {us['f1']:.3f} us (f1).")
    print(f"\nOne sweep run ({pm.run_id}, {pm.n_steps} steps) in this process, CPU: "
          f"master.run {1e3 * per_run['run']:.2f} ms (instantiation, initialization, the "
          f"compiled loop, teardown), its metrics with the scenario's limits "
          f"{1e3 * per_run['metrics']:.2f} ms, the fused loop with its setup "
          f"{1e3 * per_run['fused']:.2f} ms.")
    print(f"\nCost of each block alone, ns per macro step (bump40 case '{bump[-1].case}', "
          f"{bump[-1].n_steps} steps on the inputs of the closed loop; thread CPU time): its "
          "FMI calls of the orchestrator's macro step (fmi2DoStep only; with the fmi2GetReal "
          "that evaluate its outputs; every call), and its hooks called directly as in the "
          "fused loop (model_step; with model_outputs):\n")
    print("| instance | FMI calls per step | fmi2DoStep | + fmi2GetReal | all calls | "
          "model_step | + model_outputs | FMI boundary (all calls - hooks) |")
    print("|---|---|---|---|---|---|---|---|")
    tot = dict.fromkeys(("doStep", "doStep+get", "all calls", "hooks step",
                         "hooks step+outputs", "calls"), 0.0)
    for name, c in costs.items():
        for k in tot:
            tot[k] += c[k]
        print(f"| {name} | {c['calls']} | {c['doStep']:.0f} | {c['doStep+get']:.0f} | "
              f"{c['all calls']:.0f} | {c['hooks step']:.0f} | {c['hooks step+outputs']:.0f} | "
              f"{c['all calls'] - c['hooks step+outputs']:.0f} |")
    print(f"| sum | {tot['calls']:.0f} | {tot['doStep']:.0f} | {tot['doStep+get']:.0f} | "
          f"{tot['all calls']:.0f} | {tot['hooks step']:.0f} | {tot['hooks step+outputs']:.0f} | "
          f"{tot['all calls'] - tot['hooks step+outputs']:.0f} |")
    dom = max(costs, key=lambda n: costs[n]["all calls"])
    print(f"\nDominant block: {dom} ({costs[dom]['all calls']:.0f} of {tot['all calls']:.0f} ns "
          f"through FMI, {costs[dom]['hooks step+outputs']:.0f} of "
          f"{tot['hooks step+outputs']:.0f} ns in its hooks).")

    # ------------------------------------------------ (g) the whole commands
    g = cmd_rows
    floor = g["g0"][1]
    print(f"\n(g) The user's commands, whole processes (min of {R}, interleaved; CPU of all "
          f"processes incl. pool workers and renderers):\n")
    print("| key | command | wall [s] | CPU [s] | load (1 min) | wall / floor (g0) |")
    print("|---|---|---|---|---|---|")
    for k in sorted(g):
        what, wall, cpu, load = g[k]
        print(f"| ({k}) | {what} | {wall:.3f} | {cpu:.3f} | {load:.2f} | {wall / floor:.2f} |")
    r_b, r_s = g["g1"][1] / g["g2"][1], g["g3"][1] / g["g4"][1]
    print(f"\nWith plots / --no-plots: bump40 {r_b:.2f}x, sweep {r_s:.2f}x.")
    print(f"\nbump40's figure in a renderer, CPU time by phase (fresh process, best of {R}, "
          f"load {load_ph:.2f}): " + ", ".join(f"{k} {v:.3f} s" for k, v in plot_ph.items())
          + " (build, place and draw: one column, done by each of the two renderers; "
          "'whole, one process': the figure drawn without the renderers).")
    print("\nValidation inside a run (fresh process; imports of the orchestrator, numpy and "
          "fmpy separate):\n")
    print("| scenario | imports [s] | validate (incl. limits, sizes, designs) [s] | FMU parameter check [s] | "
          "validation / run --no-plots |")
    print("|---|---|---|---|---|")
    frac = {}
    for name, key in (("bump40", "g2"), ("gbt4970 sweep", "g4")):
        ph = phases[name]
        v = ph["validate"] + ph["precheck"]
        frac[name] = v / g[key][1]
        print(f"| {name} | {ph['imports']:.3f} | {ph['validate']:.3f} | {ph['precheck']:.3f} | "
              f"{100 * frac[name]:.1f} % |")

    print("\nTargets:")
    tgt = []
    tgt.append(("whole sweep <= 2 s wall (run_many, pool)", t_a <= 2.0, f"{t_a:.2f} s"))
    tgt.append(("whole sweep <= 2 s wall (CLI end to end)", t_cli <= 2.0, f"{t_cli:.2f} s"))
    tgt.append((f"whole sweep: CPU time / {ncpu} cores <= 2 s (the wall time on an idle machine)",
                cpu_a / ncpu <= 2.0, f"{cpu_a / ncpu:.2f} s"))
    tgt.append((">= 10x faster than the plain fmpy loop (per macro step, bump40)",
                us["e"] / us["b"] >= 10, f"{us['e'] / us['b']:.1f}x"))
    tgt.append(("faster than numpy monolithic, one run at a time (bump40)", us["c1"] > us["b"],
                f"{us['c1'] / us['b']:.2f}x"))
    tgt.append(("faster than numpy monolithic batched across the sweep (sweep wall)",
                t_c2 > t_a, f"{t_c2 / t_a:.2f}x"))
    if "d1" in us:
        tgt.append(("faster than libcosim (per macro step, bump40)", us["d1"] > us["b"],
                    f"{us['d1'] / us['b']:.1f}x"))
    if "d2" in by:
        tgt.append(("faster than libcosim (sweep wall, both on a pool)", by["d2"][5] > t_a,
                    f"{by['d2'][5] / t_a:.1f}x"))
    tgt.append(("bump40 with plots <= 1.25x --no-plots (whole process)", r_b <= 1.25,
                f"{r_b:.2f}x"))
    tgt.append(("sweep with plots <= 1.25x --no-plots (whole process)", r_s <= 1.25,
                f"{r_s:.2f}x"))
    tgt.append(("bump40 end to end with plots <= 1.0 s (idle machine)", g["g1"][1] <= 1.0,
                f"{g['g1'][1]:.2f} s at load {g['g1'][3]:.2f}"))
    tgt.append(("sweep end to end with plots <= 1.5 s (idle machine)", g["g3"][1] <= 1.5,
                f"{g['g3'][1]:.2f} s at load {g['g3'][3]:.2f}"))
    tgt.append(("sweep CPU per macro step within 3x the fused C loop", us_cpu_a / us_f <= 3.0,
                f"{us_cpu_a / us_f:.2f}x"))
    for name in frac:
        tgt.append((f"validation < 20 % of the --no-plots run ({name})", frac[name] < 0.2,
                    f"{100 * frac[name]:.1f} %"))
    for what, ok, val in tgt:
        print(f"  [{'met' if ok else 'NOT met'}] {what}: {val}")

    print("\nMemory:")
    w = ", ".join(f"{kb / 1024:.0f}" for kb in sorted(mem["workers_rss"].values()))
    print(f"  sweep workers peak RSS (getrusage ru_maxrss): {w} MiB; bench process "
          f"{mem['self_rss'] / 1024:.0f} MiB")
    print(f"  one sweep run (1 s, 10 001 rows x 10 recorded): peak traced allocation "
          f"{mem['run_traced'] / 2**20:.2f} MiB (tracemalloc)")
    if "rr_wall" in mem:
        print(f"  100 s random road (seed001_random, case {mem['rr_case']}, 1 000 000 steps, "
              f"every 100th point kept, {mem['rr_shape'][0]:,} rows): {mem['rr_wall']:.1f} s, "
              f"{1e6 * mem['rr_wall'] / 1e6:.1f} us/step; peak traced allocation "
              f"{mem['rr_traced'] / 2**20:.2f} MiB for {mem['rr_kept'] / 2**20:.2f} MiB kept "
              f"(all points would be {mem['rr_full'] / 2**20:.0f} MiB); RSS growth "
              f"{mem['rr_rss_growth'] / 1024:.1f} MiB")
    del lib
    shutil.rmtree(snap, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
