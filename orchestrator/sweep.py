"""Run many plans (cases x sweep points): serially, on a local process pool or on a Dask cluster.

Each worker instantiates its own FMUs (the Plan carries only file names and value references);
a worker extracts each FMU and loads its library once and reuses them for every run it gets
(:mod:`orchestrator.master`). Runs are deterministic, so serial, pooled and Dask results are
identical; results come back in submission order.

Dask (``dask`` + ``distributed``, optional dependencies, ``pip install -e .[dask]``): pass a
scheduler address (``tcp://host:8786``) or a ``distributed.Client``. The workers must import
this package and read the FMU files at the same absolute paths as the submitting process (a
shared file system, or a cluster on this machine such as ``distributed.LocalCluster``).
"""
from __future__ import annotations

import multiprocessing as mp
import os
import resource
import time

from .errors import SimulationError
from .master import _unzip, default_loop, run
from .results import metrics

#: Seconds to wait for a Dask scheduler before giving up.
DASK_CONNECT_TIMEOUT = 10.0


def _one(args):
    """Worker: run one plan.

    Returns
    -------
    tuple
        ``(index, metrics, (time, values) or None, error text or None, (pid, maxrss_kB))``.
    """
    i, plan, keep_series, decimate, loop = args[:5]
    limits = args[5] if len(args) > 5 else ()     # validity limits (orchestrator/limits.py)
    record_every = args[6] if len(args) > 6 else 1
    try:
        res = run(plan, loop=loop, record_every=record_every)
    except SimulationError as e:
        return i, None, None, str(e), _rss()
    m = metrics(res.names, res.units, res.values, time=res.time, limits=limits)
    series = None
    if keep_series:
        series = (res.time[::decimate].copy(), res.values[::decimate].copy())
    return i, m, series, None, _rss()


def _rss():
    return os.getpid(), resource.getrusage(resource.RUSAGE_SELF).ru_maxrss


def _dask_client(dask):
    try:
        from distributed import Client
    except ImportError as e:  # pragma: no cover - depends on the installation
        raise SimulationError("dask", "connect", float("nan"), 3,
                              [f"Dask sweeps need dask and distributed: pip install -e .[dask] "
                               f"({e})"]) from e
    if isinstance(dask, Client):
        return dask, False
    try:
        return Client(dask, timeout=f"{DASK_CONNECT_TIMEOUT}s"), True
    except Exception as e:  # noqa: BLE001 - any connection failure is reported the same way
        raise SimulationError("dask", "connect", float("nan"), 3,
                              [f"cannot connect to the Dask scheduler at {dask!r}: {e}"]) from e


def run_many(plans, jobs=None, progress=True, keep_series=False, decimate=1, desc="runs",
             loop=None, dask=None, stats=None, limits=(), record_every=1):
    """Run every plan and compute its metrics.

    Parameters
    ----------
    plans : list of Plan
    jobs : int, optional
        Worker processes (default: all cores; 1 = in this process). Ignored with ``dask``.
    progress : bool
        Show a tqdm progress bar (on stderr).
    keep_series : bool
        Also return the recorded series, decimated.
    decimate : int
        Keep every n-th sample of the returned series.
    desc : str
        Progress bar label.
    loop : {"c", "python"}, optional
        Master loop (default: compiled when available, see :func:`orchestrator.master.run`).
    dask : str or distributed.Client, optional
        Run on this Dask cluster instead of the local pool.
    stats : dict, optional
        Filled with ``wall`` (s), ``workers`` (``{pid: peak RSS in kB}``, from
        ``getrusage(RUSAGE_SELF).ru_maxrss`` of each worker after its last run), ``loop`` and
        ``backend``.
    record_every : int, optional
        Record every n-th communication point in the run itself (memory of a run is what is
        kept: ``n_steps // n + 1`` rows); the metrics are computed from the kept points.
    limits : sequence of Limit, optional
        Validity limits evaluated on every run in the worker (``metrics[...]["limits"]``,
        :func:`orchestrator.results.limit_report`).

    Returns
    -------
    list of (metrics, series)
        In the order of ``plans``.

    Raises
    ------
    SimulationError
        The first failed run (its message carries the FMU's log).
    """
    t_start = time.perf_counter()
    if loop is None:
        loop = default_loop()      # compiles in this process once, before any fork
    if dask is None:
        # extract every FMU here, once: forked workers inherit the folders (and never remove
        # them: only this process's exit handler does)
        for f in sorted({i.fmu for p in plans for i in p.instances}):
            _unzip(f)
    jobs = (os.cpu_count() or 1) if jobs is None else max(1, int(jobs))
    lim = tuple(x if isinstance(x, dict) else x.as_dict() for x in limits)
    tasks = [(i, p, keep_series, decimate, loop, lim, int(record_every))
             for i, p in enumerate(plans)]
    out = [None] * len(plans)
    rss: dict = {}
    bar = _bar(len(plans), desc, progress)
    errors = []
    backend = "dask" if dask is not None else ("serial" if jobs == 1 or len(plans) == 1
                                               else f"pool({min(jobs, len(plans))})")
    try:
        if dask is not None:
            _run_dask(dask, tasks, out, rss, bar, errors)
        else:
            if backend == "serial":
                it = map(_one, tasks)
                pool = None
            else:
                ctx = mp.get_context("fork")
                pool = ctx.Pool(min(jobs, len(plans)))
                it = pool.imap_unordered(_one, tasks, chunksize=1)
            try:
                for i, m, series, err, (pid, kb) in it:
                    rss[pid] = max(kb, rss.get(pid, 0))
                    if err is not None:
                        errors.append((i, err))
                        break
                    out[i] = (m, series)
                    bar.update(1)
            finally:
                if pool is not None:
                    pool.terminate()
                    pool.join()
    finally:
        bar.close()
    if stats is not None:
        stats.update(wall=time.perf_counter() - t_start, workers=rss, loop=loop,
                     backend=backend)
    if errors:
        i, err = errors[0]
        raise _WorkerFailure(err)
    return out


class _NoBar:
    """What run_many uses of a tqdm bar, doing nothing (``--quiet``: tqdm is not imported)."""

    def update(self, n=1):  # noqa: D102
        pass

    def close(self):  # noqa: D102
        pass


def _bar(total, desc, progress):
    """A tqdm progress bar on stderr, or :class:`_NoBar` (tqdm imported only when shown)."""
    if not progress:
        return _NoBar()
    from tqdm import tqdm
    return tqdm(total=total, desc=desc, unit="run", leave=False)


def _chunk(tasks):
    """Dask worker: run several plans (one task per chunk keeps the scheduler's per-task cost,
    milliseconds, small against runs of a few milliseconds)."""
    out = []
    for t in tasks:
        r = _one(t)
        out.append(r)
        if r[3] is not None:
            break
    return out


def _run_dask(dask, tasks, out, rss, bar, errors):
    from distributed import as_completed

    client, own = _dask_client(dask)
    try:
        try:
            threads = max(1, sum(client.nthreads().values()))
        except Exception:  # noqa: BLE001 - an unreachable cluster is reported by map below
            threads = 1
        size = max(1, min(64, len(tasks) // (8 * threads)))
        chunks = [tasks[k:k + size] for k in range(0, len(tasks), size)]
        futures = client.map(_chunk, chunks, pure=False)
        try:
            for fut in as_completed(futures):
                for i, m, series, err, (pid, kb) in fut.result():
                    rss[pid] = max(kb, rss.get(pid, 0))
                    if err is not None:
                        errors.append((i, err))
                        break
                    out[i] = (m, series)
                    bar.update(1)
                if errors:
                    break
        finally:
            client.cancel(futures)
    finally:
        if own:
            client.close()


class _WorkerFailure(SimulationError):
    """A SimulationError re-raised from a worker's message text."""

    def __init__(self, text):  # noqa: D107 - keeps the worker's full message
        Exception.__init__(self, text)
        self.instance, self.function, self.time, self.status, self.log, self.case = (
            "", "", float("nan"), 3, [], "")
