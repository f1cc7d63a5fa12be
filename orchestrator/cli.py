"""Command line: ``python -m orchestrator {run,validate,export-ssp,diagram} SCENARIO``.

Exit codes: 0 success, 1 simulation failure, 2 bad input (scenario, FMU or gains file).
User errors are printed as a list of problems, never as a Python traceback.
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from .errors import ScenarioError, SimulationError

EXIT_OK, EXIT_SIM, EXIT_INPUT = 0, 1, 2


def _parser():
    p = argparse.ArgumentParser(
        prog="python -m orchestrator",
        description="Co-simulate FMI 2.0 FMUs wired by a YAML scenario "
                    "(format: docs/scenario-format.md).",
        epilog="exit codes: 0 success, 1 simulation failure, 2 bad input")
    sub = p.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    r = sub.add_parser("run", help="validate, simulate every case (and sweep point), write results",
                       description="Validate the scenario, run every case (and sweep point) and "
                       "write CSV, metrics.json, PNG plots to the output folder "
                       "(default results/<scenario name>/); print a summary table.",
                       epilog="exit codes: 0 success, 1 simulation failure, 2 bad input")
    r.add_argument("scenario", help="scenario YAML file")
    r.add_argument("--out", metavar="DIR", help="output folder (overrides the scenario's output.dir)")
    r.add_argument("--jobs", "-j", type=int, metavar="N", default=None,
                   help="worker processes for sweeps (default: all cores; 1 = serial)")
    r.add_argument("--quiet", "-q", action="store_true",
                   help="no progress bar and no summary table; only the results folder is printed")
    r.add_argument("--timeseries", action="store_true",
                   help="for sweeps, also write one (decimated) CSV per case and sweep point")
    r.add_argument("--decimate", type=int, metavar="N", default=None,
                   help="keep every N-th sample in sweep CSVs (default: output.decimate, 10)")
    r.add_argument("--no-plots", action="store_true", help="do not write PNG plots")
    r.add_argument("--case", action="append", metavar="NAME", default=None,
                   help="run only this case (repeatable; default: every case)")
    r.add_argument("--record-every", type=int, metavar="N", default=1,
                   help="record only every N-th communication point (memory per run = the "
                   "kept points; metrics and CSVs from the kept points; default 1 = all)")
    r.add_argument("--python-loop", action="store_true",
                   help="step with the Python master loop instead of the compiled one "
                   "(orchestrator/cmaster.c; identical results, ~20x slower)")
    r.add_argument("--dask", metavar="ADDRESS", default=None,
                   help="run the runs on the Dask cluster at ADDRESS (e.g. tcp://host:8786; "
                   "needs pip install -e .[dask]; workers must see the FMU files at the same "
                   "paths)")
    v = sub.add_parser("validate", help="check a scenario (nothing is simulated or written)",
                       description="Check the scenario against the FMUs' model descriptions and "
                       "the gains files, and let each FMU accept its parameters in a throw-away "
                       "instance (instantiate, set, initialize, free); print every problem at "
                       "once. Nothing is stepped or written.", epilog="exit codes: 0 valid, 2 problems found")
    v.add_argument("scenario", help="scenario YAML file")
    v.add_argument("--quiet", "-q", action="store_true", help="print nothing when valid")
    e = sub.add_parser("export-ssp", help="write one case as an SSP 1.0 archive (.ssp)",
                       description="Validate the scenario and write one case as an SSP 1.0 "
                       "archive: SystemStructure.ssd (components, connectors, connections, the "
                       "case's parameter values incl. gains, default experiment) and the FMUs "
                       "under resources/. See docs/using-elsewhere.md.",
                       epilog="exit codes: 0 written, 2 bad input (nothing written)")
    e.add_argument("scenario", help="scenario YAML file")
    e.add_argument("-o", "--output", required=True, metavar="FILE.ssp", help="archive to write")
    e.add_argument("--case", metavar="NAME", default=None,
                   help="the case to export (required when the scenario has several)")
    e.add_argument("--sweep-value", type=float, metavar="V", default=None,
                   help="for a scenario with a sweep: the sweep value to bind")
    d = sub.add_parser("diagram", help="draw one case as a block diagram (Graphviz)",
                       description="Validate the scenario and draw one case as a block "
                       "diagram: a block per instance (FMU, the parameters the case sets, "
                       "gains file), its ports by name, an arrow per connection (arrays once, "
                       "with their width), the master's evaluation order and the "
                       "direct-feedthrough paths. Needs Graphviz's dot "
                       "(docs/scenario-format.md, 'Block diagram').",
                       epilog="exit codes: 0 written, 1 Graphviz missing or failed, 2 bad input "
                       "(nothing written)")
    d.add_argument("scenario", help="scenario YAML file")
    d.add_argument("-o", "--output", required=True, metavar="OUT.svg|.png|.pdf",
                   help="file to write (format from the suffix)")
    d.add_argument("--case", metavar="NAME", default=None,
                   help="the case to draw (required when the scenario has several)")
    return p


def main(argv=None, background_plots=False) -> int:
    """Entry point.

    Parameters
    ----------
    argv : list of str, optional
    background_plots : bool
        ``run``: draw the plots in renderer processes started now, beside the validation and
        the simulation (:mod:`orchestrator.render`; forks this process, so only for the
        command-line process, ``python -m orchestrator``). Default: draw them in this
        process. The PNGs are the same either way.

    Returns
    -------
    int
        Exit code.
    """
    args = _parser().parse_args(argv)
    if args.command == "export-ssp":
        return _export_ssp(args)
    renderer = None
    if background_plots and args.command == "run" and not args.no_plots:
        from .render import start
        renderer = start()          # before numpy and fmpy: its imports overlap with ours
    code = EXIT_SIM
    try:
        code = _main(args, renderer)
        return code
    finally:
        if renderer is not None:
            if code == EXIT_OK:
                renderer.close()
            else:
                renderer.abandon()


def _main(args, renderer) -> int:
    """:func:`main` after parsing: validate, then run or report (exit code)."""
    from .plan import validate
    try:
        scen, plans = validate(args.scenario, getattr(args, "out", None))
        from .limits import unmatched
        bad_limits = unmatched(scen, plans)
        if bad_limits:
            raise ScenarioError(bad_limits)
        # what the XML cannot express (exclusive bounds, relations between parameters): ask
        # the FMUs, in throw-away instances, before anything is stepped
        from .precheck import check_parameters
        refused = check_parameters(scen, plans)
        if refused:
            raise ScenarioError(refused)
    except ScenarioError as e:
        print(e.report(), file=sys.stderr)
        return EXIT_INPUT
    if args.command == "diagram":
        return _diagram(args, scen, plans)
    if args.command == "validate":
        if not args.quiet:
            n = sum(len(scen.sweep.values) if scen.sweep else 1 for _ in plans)
            print(f"{args.scenario}: valid ({len(plans)} case(s), {n} run(s), "
                  f"{scen.n_steps} steps of {scen.step:g} s, {scen.algorithm})")
        return EXIT_OK
    if args.case:
        names = [p.case for p in plans]
        bad = [c for c in args.case if c not in names]
        if bad:
            import difflib
            for c in bad:
                m = difflib.get_close_matches(c, names, n=1, cutoff=0.5)
                hint = f" (did you mean '{m[0]}'?)" if m else ""
                print(f"--case: {args.scenario} has no case '{c}'{hint}; cases: "
                      f"{', '.join(names)}", file=sys.stderr)
            return EXIT_INPUT
        plans = [p for p in plans if p.case in args.case]
    if args.decimate is not None and args.decimate < 1:
        print(f"--decimate: expected an integer >= 1, got {args.decimate}", file=sys.stderr)
        return EXIT_INPUT
    if args.record_every < 1:
        print(f"--record-every: expected an integer >= 1, got {args.record_every}",
              file=sys.stderr)
        return EXIT_INPUT
    if args.jobs is not None and args.jobs < 1:
        print(f"--jobs: expected an integer >= 1, got {args.jobs}", file=sys.stderr)
        return EXIT_INPUT
    try:
        out = execute(scen, plans, jobs=args.jobs, quiet=args.quiet,
                      timeseries=args.timeseries, decimate=args.decimate,
                      plots=not args.no_plots, loop="python" if args.python_loop else None,
                      dask=args.dask, record_every=args.record_every, renderer=renderer)
    except ScenarioError as e:
        print(e.report(), file=sys.stderr)
        return EXIT_INPUT
    except SimulationError as e:
        print(f"simulation failed: {e}", file=sys.stderr)
        return EXIT_SIM
    except KeyboardInterrupt:
        print("interrupted; no result file was left half-written", file=sys.stderr)
        return EXIT_SIM
    print(f"results: {out}")
    return EXIT_OK


def _export_ssp(args) -> int:
    from .ssp import export_ssp
    try:
        out = export_ssp(args.scenario, args.output, case=args.case, sweep_value=args.sweep_value)
    except ScenarioError as e:
        print(e.report(), file=sys.stderr)
        return EXIT_INPUT
    except OSError as e:
        print(f"export-ssp: cannot write '{args.output}': {e.strerror or e}", file=sys.stderr)
        return EXIT_INPUT
    print(f"ssp: {out}")
    return EXIT_OK


def _diagram(args, scen, plans) -> int:
    from .diagram import DiagramToolError, write_diagram
    try:
        out = write_diagram(scen, plans, args.output, case=args.case)
    except ScenarioError as e:
        print(e.report(), file=sys.stderr)
        return EXIT_INPUT
    except DiagramToolError as e:
        print(f"diagram: {e}", file=sys.stderr)
        return EXIT_SIM
    except OSError as e:
        print(f"diagram: cannot write '{args.output}': {e.strerror or e}", file=sys.stderr)
        return EXIT_INPUT
    print(f"diagram: {out}")
    return EXIT_OK


def execute(scen, plans, jobs=None, quiet=False, timeseries=False, decimate=None, plots=True,
            loop=None, dask=None, record_every=1, renderer=None):
    """Run a validated scenario and write its results.

    Parameters
    ----------
    scen : Scenario
    plans : list of Plan
        One per case (from :func:`orchestrator.plan.validate`).
    jobs : int, optional
        Worker processes for sweeps.
    quiet : bool
    timeseries : bool
        Sweeps: also write decimated per-point CSVs.
    decimate : int, optional
    plots : bool
    loop : {"c", "python"}, optional
        Master loop (default: compiled).
    dask : str, optional
        Dask scheduler address: run on that cluster instead of the local process pool.
    record_every : int
        Record every n-th communication point (1 = all).
    renderer : orchestrator.render.Renderer, optional
        Draw the plots there, while this process writes the other files (default: here).

    Returns
    -------
    Path
        The output folder.
    """
    from . import results as R
    from .plan import sweep_plans
    from .render import Inline
    from .sweep import run_many

    outdir = Path(scen.output_dir)
    t0 = time.perf_counter()
    dec = decimate or scen.decimate
    files = []
    plotter = renderer or Inline()
    if scen.sweep is None:
        runs = run_many(plans, jobs=jobs, progress=not quiet, keep_series=True, decimate=1,
                        desc=scen.name, loop=loop, dask=dask, limits=scen.limits,
                        record_every=record_every)
        # all runs succeeded: write (the plot first: a renderer draws it meanwhile)
        if plots:
            plotter.submit("time_histories_figure", outdir / "time_histories.png",
                           [(p.label, t, p.record_names, p.record_units, v)
                            for p, (m, (t, v)) in zip(plans, runs)],
                           [str(r) for r in scen.plot_time], [R.violations(m) for m, _ in runs])
        meta = R.case_metrics_json(scen, plans, runs)
        for p, (m, (t, v)) in zip(plans, runs):
            files.append(R.atomic_write(outdir / f"{p.case}.csv",
                                        R.csv_text(t, p.record_names, v)))
        files.append(R.write_json(outdir / "metrics.json", meta))
        table = R.summary_table([(p.label, meta["cases"][p.case]["metrics"]) for p in plans],
                                [n for n in plans[0].record_names])
        lim_text = R.violations_summary([(p.label, meta["cases"][p.case]["metrics"])
                                         for p in plans])
        if lim_text:
            table += "\n\n" + lim_text
    else:
        allp = []
        for p in plans:
            allp += sweep_plans(scen, p)
        runs = run_many(allp, jobs=jobs, progress=not quiet, keep_series=timeseries,
                        decimate=dec, desc=scen.name, loop=loop, dask=dask, limits=scen.limits,
                        record_every=record_every)
        sw = scen.sweep
        if timeseries:
            k = 0
            for p in plans:
                for v in sw.values:
                    t, vals = runs[k][1]
                    files.append(R.atomic_write(outdir / "timeseries" / f"{p.case}_{v:g}.csv",
                                                R.csv_text(t, allp[k].record_names, vals)))
                    k += 1
        meta, per_case = R.sweep_metrics_json(scen, plans, [m for m, _ in runs])
        if plots:
            plotter.submit("sweep_figure", outdir / "sweep_indices.png", sw.name, sw.unit,
                           per_case, [str(r) for r in scen.plot_sweep], scen.plot_metric)
        files.append(R.write_json(outdir / "metrics.json", meta))
        table = R.sweep_summary_table(per_case, list(plans[0].record_names),
                                      sw.name, scen.plot_metric)
        lim_text = R.sweep_violations_summary(per_case, sw.name, sw.unit)
        if lim_text:
            table += "\n\n" + lim_text
    files += plotter.wait()
    dt = time.perf_counter() - t0
    if not quiet:
        print(table)
        print(f"{scen.name}: {len(files)} file(s) written in {dt:.1f} s")
    return outdir
