"""Command line: ``python -m orchestrator {run,validate,export-ssp,diagram} SCENARIO``.

Exit codes: 0 success, 1 simulation failure (a run failed; the others' results are written),
2 bad input (scenario, FMU or gains file, options, a results folder in use), 130 interrupted
(SIGINT, Ctrl-C), 143 terminated (SIGTERM). User errors are printed as a list of problems,
never as a Python traceback.
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from . import interrupt
from .errors import ScenarioError, SimulationError

EXIT_OK, EXIT_SIM, EXIT_INPUT = 0, 1, 2
_EPILOG = ("exit codes: 0 success, 1 simulation failure, 2 bad input, 130 interrupted "
           "(Ctrl-C), 143 terminated (SIGTERM)")


def _size_limit(text):
    """``--size-limit NAME=VALUE`` (orchestrator/size.py)."""
    from .size import parse_limit
    try:
        return parse_limit(text)
    except ValueError as e:
        raise argparse.ArgumentTypeError(str(e)) from None


def _add_size_limit(p):
    p.add_argument("--size-limit", type=_size_limit, action="append", default=[],
                   metavar="NAME=VALUE",
                   help="raise a size limit checked during validation (repeatable): runs=N "
                   "(cases x sweep points, default 1e5), steps=N (macro steps over all runs, "
                   "default 1e9), memory=SIZE (recorded data held at once, default 4GiB), fmu=SIZE "
                   "(what one FMU unpacks to, default 2GiB)")


def _parser():
    p = argparse.ArgumentParser(
        prog="python -m orchestrator",
        description="Co-simulate FMI 2.0 and 3.0 Co-Simulation FMUs wired by a YAML scenario "
                    "(format: docs/scenario-format.md).",
        epilog=_EPILOG)
    sub = p.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    r = sub.add_parser("run", help="validate, simulate every case (and sweep point), write results",
                       description="Validate the scenario, run every case (and sweep point) and "
                       "write CSV, metrics.json, PNG plots to the output folder "
                       "(default results/<scenario name>/); print a summary table. A failed "
                       "run does not stop the others: their results are written, the failed "
                       "ones marked, exit code 1. The results folder is replaced as a whole "
                       "only when every file is written (docs/scenario-format.md, 'Failures, "
                       "interrupts, resume').",
                       epilog=_EPILOG)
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
    r.add_argument("--fail-fast", action="store_true",
                   help="stop at the first failed run and write nothing (exit code 1)")
    r.add_argument("--resume", action="store_true",
                   help="sweeps: continue an interrupted, killed or --fail-fast run of the same "
                   "scenario content from its checkpoint, running only the missing runs")
    _add_size_limit(r)
    v = sub.add_parser("validate", help="check a scenario (nothing is simulated or written)",
                       description="Check the scenario against the FMUs' model descriptions and "
                       "the gains files, and let each FMU accept its parameters in a throw-away "
                       "instance (instantiate, set, initialize, free); print every problem at "
                       "once. Nothing is stepped or written.", epilog="exit codes: 0 valid, 2 problems found")
    v.add_argument("scenario", help="scenario YAML file")
    v.add_argument("--quiet", "-q", action="store_true", help="print nothing when valid")
    _add_size_limit(v)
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
    _add_size_limit(d)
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
    renderer = None
    code = EXIT_SIM
    try:
        if background_plots and args.command == "run" and not args.no_plots:
            from .render import start
            renderer = start()      # before numpy and fmpy: its imports overlap with ours
        args.renderer = renderer
        with interrupt.handled():
            code = _main(args)
            return code
    except KeyboardInterrupt as e:
        note = getattr(e, "orchestrator_note", None) or "nothing was written"
        print(f"interrupted ({interrupt.signal_name(e)}); {note}", file=sys.stderr)
        return interrupt.exit_code(e)
    except ImportError as e:            # Ctrl-C while numpy/scipy imported their C parts
        k = interrupt.in_chain(e) or interrupt.received()
        if k is None:
            raise
        print(f"interrupted ({interrupt.signal_name(k)}); nothing was written", file=sys.stderr)
        return interrupt.exit_code(k)
    finally:
        if renderer is not None:
            if code == EXIT_OK:
                renderer.close()
            else:
                renderer.abandon()


def _main(args) -> int:
    """:func:`main` after parsing: validate, then run or report (exit code); ``args.renderer``:
    the renderer processes of ``run``, if any."""
    if args.command == "export-ssp":
        return _export_ssp(args)
    try:
        scen, plans = _validate(args)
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
        out, failures, n_runs = execute(
            scen, plans, jobs=args.jobs, quiet=args.quiet, timeseries=args.timeseries,
            decimate=args.decimate, plots=not args.no_plots,
            loop="python" if args.python_loop else None, dask=args.dask,
            record_every=args.record_every, fail_fast=args.fail_fast, resume=args.resume,
            renderer=getattr(args, "renderer", None))
    except ScenarioError as e:
        print(e.report(), file=sys.stderr)
        return EXIT_INPUT
    except (SimulationError, OSError) as e:
        what = "simulation failed" if isinstance(e, SimulationError) else \
            f"cannot write the results ({e.strerror or e}: {e.filename})"
        print(f"{what}: {e}" if isinstance(e, SimulationError) else what, file=sys.stderr)
        note = getattr(e, "orchestrator_note", None)
        if note:
            print(note, file=sys.stderr)
        return EXIT_SIM
    if failures:
        from .results import failures_summary
        if out is None:
            print(f"simulation failed: {failures[0][1].message}", file=sys.stderr)
            if len(failures) > 1:
                print(failures_summary(failures, n_runs), file=sys.stderr)
            print(f"every run failed: nothing was written; {scen.output_dir} is unchanged",
                  file=sys.stderr)
            return EXIT_SIM
        print(failures_summary(failures, n_runs), file=sys.stderr)
        print(f"results: {out} ({len(failures)} of {n_runs} runs failed)")
        return EXIT_SIM
    print(f"results: {out}")
    return EXIT_OK


def _validate(args):
    """Every check of ``validate`` (and of ``run`` before anything runs); raise ScenarioError."""
    from .designcheck import validated      # and the gains against the body they drive
    from .size import Budget
    run = args.command == "run"
    budget = Budget(**dict(args.size_limit),
                    **({"record_every": args.record_every, "timeseries": args.timeseries or None,
                        "decimate": args.decimate, "jobs": args.jobs} if run else {}))
    scen, plans = validated(args.scenario, getattr(args, "out", None), budget)
    # what the XML cannot express (exclusive bounds, relations between parameters): ask
    # the FMUs, in throw-away instances, before anything is stepped
    from .precheck import check_parameters
    refused = check_parameters(scen, plans)
    if refused:
        raise ScenarioError(refused)
    return scen, plans


def _export_ssp(args) -> int:
    from .ssp import export_ssp
    return _write_output("export-ssp", "ssp", args.output, lambda: export_ssp(
        args.scenario, args.output, case=args.case, sweep_value=args.sweep_value))


def _diagram(args, scen, plans) -> int:
    from .diagram import DiagramToolError, write_diagram
    return _write_output("diagram", "diagram", args.output,
                         lambda: write_diagram(scen, plans, args.output, case=args.case),
                         tool_error=DiagramToolError)


def _write_output(command, done, output, write, tool_error=()) -> int:
    """Run ``write()`` (it returns the file written) with the exit codes of a one-file command:
    a bad scenario or an unwritable ``output`` 2, the external tool failing 1, else 0."""
    try:
        out = write()
    except ScenarioError as e:
        print(e.report(), file=sys.stderr)
        return EXIT_INPUT
    except tool_error as e:
        print(f"{command}: {e}", file=sys.stderr)
        return EXIT_SIM
    except OSError as e:
        print(f"{command}: cannot write '{output}': {e.strerror or e}", file=sys.stderr)
        return EXIT_INPUT
    print(f"{done}: {out}")
    return EXIT_OK


def execute(scen, plans, jobs=None, quiet=False, timeseries=False, decimate=None, plots=True,
            loop=None, dask=None, record_every=1, fail_fast=False, resume=False, renderer=None):
    """Run a validated scenario and write its results.

    Every file goes to a staging folder next to the output folder, which replaces the output
    folder as a whole once everything is written (:mod:`orchestrator.outfolder`). A sweep
    checkpoints each finished run there, for ``resume``.

    Parameters
    ----------
    scen : Scenario
    plans : list of Plan
        One per case (from :func:`orchestrator.plan.validate`).
    jobs : int, optional
        Worker processes for sweeps.
    quiet : bool
    timeseries : bool
        Sweeps: also write decimated per-point CSVs (also when the scenario sets
        ``output.sweep_timeseries: true``).
    decimate : int, optional
    plots : bool
    loop : {"c", "python"}, optional
        Master loop (default: compiled).
    dask : str, optional
        Dask scheduler address: run on that cluster instead of the local process pool.
    record_every : int
        Record every n-th communication point (1 = all).
    fail_fast : bool
        Stop at the first failed run (raise it; nothing is written).
    resume : bool
        Sweeps: reuse the finished runs of a checkpoint of the same content.
    renderer : orchestrator.render.Renderer, optional
        Draw the plots there, while this process writes the other files (default: here).

    Returns
    -------
    out : Path or None
        The output folder (None: every run failed, nothing was written).
    failures : list of (run id, RunFailure)
    n_runs : int

    Raises
    ------
    SimulationError
        ``fail_fast`` and a run failed.
    KeyboardInterrupt
        Ctrl-C / SIGTERM. Both carry ``orchestrator_note``: what is left where.
    """
    from .outfolder import OutputFolder, run_key
    from .plan import sweep_plans

    t0 = time.perf_counter()
    timeseries = bool(timeseries or scen.sweep_timeseries)    # --timeseries or the scenario's
    dec = decimate or scen.decimate
    sw = scen.sweep
    allp = [q for p in plans for q in sweep_plans(scen, p)] if sw is not None else list(plans)
    key = None
    if sw is not None:
        key = run_key(allp, {"limits": [x.as_dict() for x in scen.limits],
                             "record_every": int(record_every), "timeseries": bool(timeseries),
                             "decimate": int(dec) if timeseries else None})
    folder = OutputFolder(scen.output_dir, key=key, resume=resume)
    try:
        with folder:
            try:
                out, failures, table, files = _execute_in(
                    folder, scen, plans, allp, jobs=jobs, quiet=quiet, timeseries=timeseries,
                    dec=dec, plots=plots, loop=loop, dask=dask, record_every=record_every,
                    fail_fast=fail_fast, renderer=renderer)
            except BaseException:
                if renderer is not None:    # before the staging folder is removed
                    renderer.abandon()
                raise
    except (KeyboardInterrupt, SimulationError, OSError) as e:
        e.orchestrator_note = folder.unchanged()
        raise
    if out is not None and not quiet:
        print(table)
        print(f"{scen.name}: {files} file(s) written in {time.perf_counter() - t0:.1f} s")
    return out, failures, len(allp)


def _execute_in(folder, scen, plans, allp, *, jobs, quiet, timeseries, dec, plots, loop, dask,
                record_every, fail_fast, renderer=None):
    """The body of :func:`execute`: run what the checkpoint lacks, write into ``folder.dir``,
    commit; ``(out or None, failures, summary table, number of files)``."""
    from . import results as R
    from .errors import RunFailure
    from .render import Inline
    from .sweep import run_many

    stage = folder.dir
    sw = scen.sweep
    n = len(allp)
    todo = [k for k in range(n) if k not in folder.done]
    if folder.done:
        print(f"{folder.shown}: resuming: {len(folder.done)} of {n} runs from the checkpoint, "
              f"{len(todo)} to run", file=sys.stderr)
    files = 0
    plotter = renderer or Inline()

    def point_csv(k):
        return stage / "timeseries" / f"{allp[k].case}_{allp[k].sweep_value:g}.csv"

    def on_result(j, entry):
        k = todo[j]
        if isinstance(entry, RunFailure) or sw is None:
            return None
        m, series = entry
        if timeseries:
            R.atomic_write(point_csv(k), series[2])     # formatted by the worker
        folder.record(k, m)
        return m                          # the series is on disk: not kept in memory

    runs = run_many([allp[k] for k in todo], jobs=jobs, progress=not quiet,
                    decimate=dec if sw else 1,
                    desc=scen.name, loop=loop, dask=dask, limits=scen.limits,
                    record_every=record_every, fail_fast=fail_fast, on_result=on_result,
                    resumed=len(folder.done), series_csv=timeseries or sw is None)
    entries = [folder.done.get(k) for k in range(n)]
    for j, k in enumerate(todo):
        entries[k] = runs[j]
    failures = [(allp[k].run_id, e) for k, e in enumerate(entries) if isinstance(e, RunFailure)]
    if len(failures) == n:
        return None, failures, "", 0
    if sw is None:
        meta = R.case_metrics_json(scen, plans, entries)
        _record_designs(meta, scen, plans)
        ran = [(p, r) for p, r in zip(plans, entries) if not isinstance(r, RunFailure)]
        if plots:           # first: a renderer draws it while the CSVs are written
            plotter.submit("time_histories_figure", stage / "time_histories.png",
                           [(p.label, t, p.record_names, p.record_units, v)
                            for p, (m, (t, v, _)) in ran], [str(r) for r in scen.plot_time],
                           [R.violations(m) for p, (m, _) in ran])
        for p, (m, (t, v, text)) in ran:
            R.atomic_write(stage / f"{p.case}.csv", text)     # formatted by the worker
            files += 1
        R.write_json(stage / "metrics.json", meta)
        files += 1
        ok = [(p.label, meta["cases"][p.case].get("metrics", {})) for p in plans]
        table = R.summary_table(ok, list(plans[0].record_names))
        lim_text = R.violations_summary([c for c, r in zip(ok, entries)
                                         if not isinstance(r, RunFailure)])
    else:
        if timeseries:
            files += sum(1 for k, e in enumerate(entries) if not isinstance(e, RunFailure))
        meta, per_case = R.sweep_metrics_json(scen, plans, entries)
        _record_designs(meta, scen, plans)
        if plots:
            plotter.submit("sweep_figure", stage / "sweep_indices.png", sw.name, sw.unit,
                           per_case, [str(r) for r in scen.plot_sweep], scen.plot_metric)
        R.write_json(stage / "metrics.json", meta)
        files += 1
        table = R.sweep_summary_table(per_case, list(plans[0].record_names),
                                      sw.name, scen.plot_metric)
        lim_text = R.sweep_violations_summary(per_case, sw.name, sw.unit)
    if lim_text:
        table += "\n\n" + lim_text
    files += len(plotter.wait())
    folder.commit()
    return Path(scen.output_dir), failures, table, files


def _record_designs(meta, scen, plans):
    """``metrics.json``: the design each case's controller ran with, and any allowed mismatch."""
    from .designcheck import records
    for case, rec in records(scen, plans).items():
        meta["cases"][case]["design"] = rec
