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
plus a 100 s random-road run recorded with decimation (memory per kept row, not per step).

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
    rows = []        # (key, what, workload, runs, steps, wall, note)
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
                                                  f"{dev:.1e}",)
    else:
        print(f"libcosim: cannot run: {lc_reason}")

    # ---------------------------------------------------------------- (e) plain fmpy
    t_e, eres = _best(lambda: [peers.fmpy_run(p, master._unzip) for p in bump], 1)
    same_e = all(np.array_equal(e["values"], b.values) for e, b in zip(eres, bres))
    rows.append(("e", "plain fmpy loop (FMU2Slave get/set/doStep)", "bump40", len(bump), n_bump,
                 t_e, f"bit-identical to the orchestrator: {same_e}"))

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
    print("| key | what | workload | runs | macro steps | wall [s] | us per macro step | notes |")
    print("|---|---|---|---|---|---|---|---|")
    order = ["a", "a1", "a2", "b", "b1", "c1", "c2", "d1", "d2", "e"]
    by = {r[0]: r for r in rows}
    for k in order:
        if k in by:
            _, what, wl, runs, steps, wall, note = by[k]
            print(f"| ({k}) | {what} | {wl} | {runs} | {steps:,} | {wall:.3f} | "
                  f"{1e6 * wall / steps:.3f} | {note} |")
    us = {k: 1e6 * r[5] / r[4] for k, r in by.items()}
    keys = [k for k in ("a", "b", "c1", "c2", "d1", "d2", "e") if k in us]
    print("\nRatios of the cost per macro step (row / column; > 1: the row is slower):\n")
    print("| | " + " | ".join(f"({k})" for k in keys) + " |")
    print("|---" * (len(keys) + 1) + "|")
    for a in keys:
        print(f"| ({a}) | " + " | ".join(f"{us[a] / us[b]:.2f}" for b in keys) + " |")

    print("\nTargets:")
    tgt = []
    tgt.append(("whole sweep <= 2 s wall (run_many, pool)", t_a <= 2.0, f"{t_a:.2f} s"))
    tgt.append(("whole sweep <= 2 s wall (CLI end to end)", t_cli <= 2.0, f"{t_cli:.2f} s"))
    ncpu = os.cpu_count() or 1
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
