"""Run many plans (cases x sweep points): serially, on a local process pool or on a Dask cluster.

Each worker instantiates its own FMUs (the Plan carries only file names and value references);
a worker extracts each FMU and loads its library once and reuses them for every run it gets
(:mod:`orchestrator.master`). Runs are deterministic, so serial, pooled and Dask results are
identical; results come back in submission order.

A failed run either stops everything (``fail_fast=True``, the library default: the first
failure is raised once the other runs are stopped) or takes its place in the results as a
:class:`~orchestrator.errors.RunFailure` while the other runs go on (``fail_fast=False``, what
``python -m orchestrator run`` does). ``on_result`` sees every finished run as it arrives (the
command line checkpoints them, :mod:`orchestrator.outfolder`).

The local pool is this module's own: ``jobs`` processes forked from this one, each with its own
pipe, so nothing is shared between processes that a dying worker could leave locked (a
``multiprocessing.Pool`` whose workers die of a Ctrl-C hangs in ``terminate()`` on its queue
lock). Workers ignore SIGINT; whenever ``run_many`` leaves, normally, on a failure or on an
interrupt, it kills them (SIGKILL: a worker holds nothing to save) and reaps them, so no worker
and no zombie outlives it. A worker that dies on its own (a crashing FMU) fails its run only; a
new worker takes the remaining ones. Workers also die with this process (Linux
``PR_SET_PDEATHSIG``), should it be killed outright.

Dask (``dask`` + ``distributed``, optional dependencies, ``pip install -e .[dask]``): pass a
scheduler address (``tcp://host:8786``) or a ``distributed.Client``. The workers must import
this package and read the FMU files at the same absolute paths as the submitting process (a
shared file system, or a cluster on this machine such as ``distributed.LocalCluster``). On an
interrupt the client cancels its futures and disconnects; runs already executing on the
cluster's workers finish their chunk there.
"""
from __future__ import annotations

import collections
import os
import resource
import signal
import time
from multiprocessing.connection import Pipe, wait

from .errors import RunFailure, SimulationError
from .interrupt import SIGNALS, deferred, die_with_parent
from .master import _unzip, default_loop, run
from .results import csv_text, metrics

#: Seconds to wait for a Dask scheduler before giving up.
DASK_CONNECT_TIMEOUT = 10.0


def _one(args):
    """Worker: run one plan.

    Returns
    -------
    tuple
        ``(index, metrics, series or None, RunFailure or None, (pid, maxrss_kB))``; ``series``
        is ``(time, values)``, with the CSV text appended when ``series_csv``.
    """
    # limits: the validity limits (orchestrator/limits.py)
    i, plan, keep_series, decimate, loop, limits, record_every, series_csv = args
    try:
        res = run(plan, loop=loop, record_every=record_every)
    except SimulationError as e:
        return i, None, None, RunFailure.of(e), _rss()
    m = metrics(res.names, res.units, res.values, time=res.time, limits=limits)
    series = None
    if keep_series or series_csv:
        series = (res.time[::decimate].copy(), res.values[::decimate].copy())
        if series_csv:      # the CSV text formatted here, in parallel with the other runs
            series += (csv_text(series[0], plan.record_names, series[1]),)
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
             loop=None, dask=None, stats=None, limits=(), record_every=1, fail_fast=True,
             on_result=None, resumed=0, series_csv=False):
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
    fail_fast : bool, optional
        True (default): the first failed run stops the others and is raised. False: a failed
        run's entry is its :class:`~orchestrator.errors.RunFailure` and the others go on.
    on_result : callable, optional
        ``on_result(index, entry)``, called in this process as each run finishes (in
        completion order; ``entry`` is ``(metrics, series)`` or a ``RunFailure``). When it
        returns something else than None, that is stored in place of ``entry`` (e.g. the
        series dropped once written).
    resumed : int, optional
        Runs done before (from a checkpoint): the progress bar starts there.
    series_csv : bool, optional
        Also format each run's (decimated) series as the text of its time-series CSV
        (:func:`orchestrator.results.csv_text`) in the worker that ran it, so that the
        formatting (about 0.6 us per value, the larger part of writing a run's results) is
        spread over the workers instead of done by this process alone; implies
        ``keep_series``, and the series is then ``(time, values, text)``.

    Returns
    -------
    list of (metrics, series) or RunFailure
        In the order of ``plans``.

    Raises
    ------
    SimulationError
        With ``fail_fast``: the first failed run (its message carries the FMU's log).
    KeyboardInterrupt
        Ctrl-C: every worker is killed and reaped before it propagates.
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
    tasks = [(i, p, keep_series, decimate, loop, lim, int(record_every), bool(series_csv))
             for i, p in enumerate(plans)]
    out = [None] * len(plans)
    rss: dict = {}
    bar = _bar(len(plans) + resumed, desc, progress, initial=resumed)
    backend = "dask" if dask is not None else ("serial" if jobs == 1 or len(plans) <= 1
                                               else f"pool({min(jobs, len(plans))})")

    def take(r):
        i, m, series, err, (pid, kb) = r
        rss[pid] = max(kb, rss.get(pid, 0))
        entry = (m, series) if err is None else err
        kept = on_result(i, entry) if on_result is not None else None
        out[i] = entry if kept is None else kept
        bar.update(1)
        if err is not None and fail_fast:
            raise _WorkerFailure(err)

    try:
        if dask is not None:
            _run_dask(dask, tasks, take, fail_fast)
        elif backend == "serial":
            for t in tasks:
                take(_one(t))
        else:
            pool = _Pool(min(jobs, len(plans)), tasks)
            try:
                pool.run(take)
            finally:
                pool.close()
    finally:
        bar.close()
    if stats is not None:
        stats.update(wall=time.perf_counter() - t_start, workers=rss, loop=loop,
                     backend=backend)
    return out


class _NoBar:
    """What run_many uses of a tqdm bar, doing nothing (``--quiet``: tqdm is not imported)."""

    def update(self, n=1):  # noqa: D102
        pass

    def close(self):  # noqa: D102
        pass


def _bar(total, desc, progress, initial=0):
    """A tqdm progress bar on stderr, or :class:`_NoBar` (tqdm imported only when shown)."""
    if not progress:
        return _NoBar()
    from tqdm import tqdm
    return tqdm(total=total, initial=initial, desc=desc, unit="run", leave=False)


# --------------------------------------------------------------------------- local pool
def _worker(conn, others, tasks, parent):
    """Body of a forked worker: run the task indices received on ``conn`` until EOF or None."""
    code = 0
    try:
        signal.signal(signal.SIGINT, signal.SIG_IGN)   # the parent decides; it kills us
        signal.signal(signal.SIGTERM, signal.SIG_DFL)
        signal.pthread_sigmask(signal.SIG_UNBLOCK, SIGNALS)
        die_with_parent(parent)
        for c in others:          # other workers' pipe ends: their EOF must not wait for us
            c.close()
        while True:
            try:
                i = conn.recv()
            except (EOFError, OSError):
                break
            if i is None:
                break
            conn.send(_one(tasks[i]))
    except BaseException:  # noqa: BLE001 - a worker never runs the parent's clean-up code
        code = 1
    finally:
        os._exit(code)


def _death(status: int) -> str:
    if os.WIFSIGNALED(status):
        sig = os.WTERMSIG(status)
        try:
            name = signal.Signals(sig).name
        except ValueError:
            name = str(sig)
        return f"killed by signal {name}"
    return f"exit code {os.waitstatus_to_exitcode(status)}"


class _Pool:
    """``n`` forked workers, one duplex pipe each; tasks are sent by index (inherited)."""

    def __init__(self, n, tasks):
        self.tasks = tasks
        self.workers = {}          # parent-side Connection -> [pid, task index or None]
        self.todo = collections.deque(range(len(tasks)))
        try:
            for _ in range(n):
                self._spawn()
        except BaseException:
            self.close()
            raise

    def _spawn(self):
        mine, theirs = Pipe(duplex=True)
        # an interrupt is held until the pid is recorded (deferred: Python level, as other
        # threads may take the signal); SIGINT/SIGTERM blocked in this thread around fork, so
        # that the child ignores SIGINT before it can receive one
        with deferred():
            old = signal.pthread_sigmask(signal.SIG_BLOCK, SIGNALS)
            try:
                pid = os.fork()
                if pid == 0:  # pragma: no cover - child
                    mine.close()
                    _worker(theirs, list(self.workers), self.tasks, os.getppid())
                self.workers[mine] = [pid, None]
            finally:
                signal.pthread_sigmask(signal.SIG_SETMASK, old)
            theirs.close()
        return mine

    def _feed(self, conn):
        while self.todo:
            i = self.todo.popleft()
            try:
                conn.send(i)
            except OSError:         # died after its last result: the task goes to a new one
                self.todo.appendleft(i)
                self._reap(conn)
                conn = self._spawn()
                continue
            self.workers[conn][1] = i
            return

    def _reap(self, conn):
        """Forget a dead worker; its wait status."""
        with deferred():
            pid, _ = self.workers.pop(conn)
            conn.close()
            return os.waitpid(pid, 0)[1]

    def run(self, take):
        """Run every task; ``take(result)`` for each, in completion order."""
        for conn in list(self.workers):
            self._feed(conn)
        while True:
            busy = [c for c, (_, i) in self.workers.items() if i is not None]
            if not busy:
                return
            for conn in wait(busy):
                pid, i = self.workers[conn]
                try:
                    r = conn.recv()
                except (EOFError, OSError):
                    # the worker died on its own (a crashing FMU, the OOM killer): its run
                    # fails, a new worker takes the remaining runs
                    status = self._reap(conn)
                    plan = self.tasks[i][1]
                    r = (i, None, None, RunFailure(
                        f"run {plan.run_id}: worker process {pid} died ({_death(status)})"),
                        (pid, 0))
                    if self.todo:
                        self._feed(self._spawn())
                    take(r)
                    continue
                self.workers[conn][1] = None
                self._feed(conn)
                take(r)

    def close(self):
        """Kill and reap every worker (a SIGINT/SIGTERM is held until that is done)."""
        with deferred():
            for pid, _ in self.workers.values():
                try:
                    os.kill(pid, signal.SIGKILL)
                except ProcessLookupError:
                    pass
            for conn, (pid, _) in self.workers.items():
                conn.close()
                try:
                    os.waitpid(pid, 0)
                except ChildProcessError:
                    pass
            self.workers.clear()


# --------------------------------------------------------------------------- Dask
def _chunk(tasks, fail_fast=True):
    """Dask worker: run several plans (one task per chunk keeps the scheduler's per-task cost,
    milliseconds, small against runs of a few milliseconds)."""
    out = []
    for t in tasks:
        r = _one(t)
        out.append(r)
        if r[3] is not None and fail_fast:
            break
    return out


def _run_dask(dask, tasks, take, fail_fast):
    from distributed import as_completed

    client, own = _dask_client(dask)
    try:
        try:
            threads = max(1, sum(client.nthreads().values()))
        except Exception:  # noqa: BLE001 - an unreachable cluster is reported by map below
            threads = 1
        size = max(1, min(64, len(tasks) // (8 * threads)))
        chunks = [tasks[k:k + size] for k in range(0, len(tasks), size)]
        futures = client.map(_chunk, chunks, pure=False, fail_fast=fail_fast)
        of = {f.key: c for f, c in zip(futures, chunks)}
        try:
            for fut in as_completed(futures):
                try:
                    results = fut.result()
                except Exception as e:  # noqa: BLE001 - a lost worker fails its chunk's runs
                    results = [(t[0], None, None, RunFailure(
                        f"run {t[1].run_id}: Dask task failed: {type(e).__name__}: {e}"),
                        (0, 0)) for t in of[fut.key]]
                for r in results:
                    take(r)
        finally:
            client.cancel(futures)
    finally:
        if own:
            client.close(timeout=2)


class _WorkerFailure(SimulationError):
    """A SimulationError re-raised from a worker's :class:`RunFailure`."""

    def __init__(self, failure):  # noqa: D107 - keeps the worker's full message
        Exception.__init__(self, failure.message)
        self.instance, self.function, self.time, self.status, self.log, self.case = (
            failure.instance, failure.function, failure.time, 3, [], "")
