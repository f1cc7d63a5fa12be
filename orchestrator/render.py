"""Plots drawn beside the simulation: renderer processes for ``python -m orchestrator run``.

Importing matplotlib and drawing a figure of six panels cost more CPU time than the
co-simulation of a whole sweep (docs/performance.md, "The whole command"). ``run`` therefore
starts a renderer (:func:`start`) before it imports anything else: a forked process that
imports matplotlib while the parent validates and simulates, then waits for plot jobs. When a
job arrives (:meth:`Renderer.submit`, the arguments of a figure builder of
:mod:`orchestrator.results`), the renderer forwards it to a second renderer process (forked
from the first after its imports, so it imports nothing) and each draws one column of panels;
the first composes the two halves (:func:`orchestrator.results.compose`: pixel for pixel the
figure drawn whole, else it draws the figure whole) and writes the PNG atomically, while the
parent writes its CSV and JSON files. :meth:`Renderer.wait` returns the files written.

Nothing depends on the renderer working: a job it could not do (the process died, the figure
failed) is drawn in the calling process by the same code, so the PNG is the same. On a
one-core machine the renderer draws whole figures in one process.

The renderer processes ignore SIGINT (the parent handles Ctrl-C) and leave when the parent
closes the connection, dies, or sends the end marker.
"""
from __future__ import annotations

import os
import pickle
import signal
import sys
import threading
import traceback

from .interrupt import SIGNALS, die_with_parent

#: Seconds between checks that the parent process is still alive.
_POLL = 0.5


def _jobs(conn, ppid):
    """The messages arriving on ``conn`` (bytes), until the end marker, EOF or the death of
    the process ``ppid`` (checked every :data:`_POLL` seconds)."""
    while True:
        if not conn.poll(_POLL):
            if os.getppid() != ppid:
                return
            continue
        try:
            data = conn.recv_bytes()
        except (EOFError, OSError):
            return
        if not data:                   # end marker
            return
        yield data


def _imports():
    """Import what drawing and writing a PNG need (the renderer's start-up)."""
    import matplotlib.backends.backend_agg  # noqa: F401
    import matplotlib.figure  # noqa: F401
    import matplotlib.image  # noqa: F401
    import PIL.PngImagePlugin  # noqa: F401

    from . import results  # noqa: F401


def _build(job, column=None):
    from . import results
    builder, path, args = job
    return getattr(results, builder)(*args, column=column)


def _helper_loop(conn, ppid):
    """Second renderer: build and draw column 1 of every job; its pixels to the first.

    Per job: send the measurements of its panels (or None if it has none or failed), receive
    the first renderer's, place the panels, draw, send the pixels (or None).
    """
    for data in _jobs(conn, ppid):
        try:
            pf = _build(pickle.loads(data)[1], column=1)
            ok = pf is not None and pf.columns == 2
            conn.send(pf.measure() if ok else None)
        except Exception:  # noqa: BLE001 - the first renderer then draws the whole figure
            conn.send(None)
            continue
        if not ok:
            continue
        try:
            others = conn.recv()
        except (EOFError, OSError):
            return
        try:
            pf.layout(others)
            img = pf.rgba()
        except Exception:  # noqa: BLE001
            conn.send(None)
            continue
        conn.send(img.shape)
        conn.send_bytes(img.tobytes())


def _render(job, helper):
    """The PNG bytes of one job (None: the builder had nothing to plot).

    With the helper: this process builds column 0 and the helper column 1, they exchange
    their measurements, place the panels the same way and draw; the halves are composed
    (:func:`orchestrator.results.compose`). Whenever that is not possible (one column, the
    helper failed, an artist crossed the columns) the whole figure is drawn here.
    """
    import numpy as np

    from . import results
    if helper is None:
        pf = _build(job)
        return None if pf is None else pf.png()
    pf = _build(job, column=0)
    theirs = helper.recv()                      # the helper always answers first
    if pf is None:
        return None
    if theirs is None:                          # one column, or the helper failed
        return (pf if pf.columns == 1 else _build(job)).png()
    helper.send(pf.measure())
    pf.layout(theirs)
    left = pf.rgba()
    shape = helper.recv()
    img = None
    if shape is not None:
        right = np.frombuffer(helper.recv_bytes(), dtype=np.uint8).reshape(shape)
        img = results.compose(pf, left, right)
    return pf.png(img) if img is not None else _build(job).png()


def _main_loop(conn, ppid):
    """First renderer: receive jobs, draw (with the helper), write, reply."""
    from . import results
    _imports()
    helper, helper_pid = None, 0
    kids = []

    def stop(signum, frame):
        # the parent gave up (abandon): the helper goes first and is reaped here, so that no
        # process of the command outlives it, not even as a zombie
        for k in kids:
            try:
                os.kill(k, signal.SIGKILL)
                os.waitpid(k, 0)
            except OSError:
                pass
        os._exit(1)
    signal.signal(signal.SIGTERM, stop)
    if (os.cpu_count() or 1) > 1:
        from multiprocessing.connection import Pipe
        a, b = Pipe()
        old = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGTERM})   # until kids is set
        pid = os.fork()
        if pid == 0:                       # the helper: forked after the imports
            try:
                signal.signal(signal.SIGTERM, signal.SIG_DFL)
                signal.pthread_sigmask(signal.SIG_SETMASK, old)
                die_with_parent()
                conn.close()
                a.close()
                _helper_loop(b, os.getppid())
            finally:
                os._exit(0)
        kids.append(pid)
        signal.pthread_sigmask(signal.SIG_SETMASK, old)
        b.close()
        helper, helper_pid = a, pid
    try:
        for data in _jobs(conn, ppid):
            if helper is not None:
                try:
                    helper.send_bytes(data)
                except OSError:
                    helper = None
            job_id, job = pickle.loads(data)
            try:
                png = _render(job, helper)
                if png is None:
                    conn.send((job_id, "ok", None))
                    continue
                path = results.atomic_write(job[1], png)
                conn.send((job_id, "ok", str(path)))
            except Exception:  # noqa: BLE001 - reported; the parent draws the figure itself
                if helper is not None:     # its state in this job is unknown: stop it
                    helper.close()
                    helper = None
                conn.send((job_id, "error", traceback.format_exc()))
    finally:
        if helper is not None:
            try:
                helper.send_bytes(b"")
                helper.close()
            except OSError:
                pass
        if helper_pid:
            try:
                os.waitpid(helper_pid, 0)
            except OSError:
                pass


class Renderer:
    """Handle on the renderer processes (see the module docstring).

    Parameters
    ----------
    conn : multiprocessing.connection.Connection
        The parent's end of the connection to the first renderer.
    pid : int
        The first renderer's process id.
    """

    def __init__(self, conn, pid):
        self._conn = conn
        self._pid = pid
        self._jobs = {}          # id -> (builder, path, args), in submission order
        self._next = 0
        self._sender = None      # the thread sending the last job

    def submit(self, builder, path, *args):
        """Queue one figure: ``results.<builder>(*args)`` written as a PNG to ``path``.

        Parameters
        ----------
        builder : str
            ``"time_histories_figure"`` or ``"sweep_figure"`` (a function of
            :mod:`orchestrator.results` returning a :class:`~orchestrator.results.PanelFigure`
            or None).
        path : Path
        *args
            The builder's arguments (pickled to the renderer).
        """
        job = (builder, path, args)
        k = self._next
        self._next += 1
        self._jobs[k] = job
        if self._conn is None:
            return
        data = pickle.dumps((k, job), protocol=pickle.HIGHEST_PROTOCOL)
        # sent from a thread: the renderer may still be importing, and a job larger than the
        # pipe's buffer would block this process until it reads
        prev = self._sender

        def send():
            if prev is not None:
                prev.join()
            try:
                self._conn.send_bytes(data)
            except (OSError, AttributeError):
                pass            # the renderer is gone: wait() draws the figure here
        self._sender = threading.Thread(target=send, daemon=True)
        self._sender.start()

    def _lost(self):
        try:
            if self._conn is not None:
                self._conn.close()
        except OSError:
            pass
        self._conn = None

    def wait(self):
        """Wait for every submitted figure.

        Returns
        -------
        list of Path
            The PNGs written, in submission order (builders that had nothing to plot give
            none). A figure the renderer did not write is drawn here.
        """
        from pathlib import Path

        from . import results
        if self._sender is not None:
            self._sender.join()
            self._sender = None
        done = {}
        while self._conn is not None and len(done) < len(self._jobs):
            try:
                k, status, value = self._conn.recv()
            except (EOFError, OSError):
                self._lost()
                break
            done[k] = (status, value)
        out = []
        for k, (builder, path, args) in self._jobs.items():
            status, value = done.get(k, ("lost", None))
            if status == "ok":
                if value is not None:
                    out.append(Path(value))
                continue
            pf = getattr(results, builder)(*args)      # the same figure, drawn here
            if pf is not None:
                out.append(results.atomic_write(path, pf.png()))
        self._jobs.clear()
        return out

    def close(self):
        """Stop the renderer processes (pending jobs are dropped)."""
        if self._sender is not None:
            self._sender.join()
            self._sender = None
        if self._conn is not None:
            try:
                self._conn.send_bytes(b"")
            except OSError:
                pass
            self._lost()
        if self._pid:
            try:
                os.waitpid(self._pid, 0)      # idle after the end marker: exits at once
            except OSError:
                pass
            self._pid = None

    def abandon(self):
        """Stop the renderer at once (the command failed or was interrupted): SIGTERM, on
        which the first renderer kills and reaps the second before it exits; then reaped."""
        if self._pid:
            try:
                os.kill(self._pid, signal.SIGTERM)
            except OSError:
                pass
        self.close()


class Inline:
    """The same interface as :class:`Renderer`, drawing in this process (no renderer)."""

    def __init__(self):
        self._out = []

    def submit(self, builder, path, *args):
        """Draw ``results.<builder>(*args)`` now and write it to ``path``."""
        from . import results
        pf = getattr(results, builder)(*args)
        if pf is not None:
            self._out.append(results.atomic_write(path, pf.png()))

    def wait(self):
        """The files written since the last call."""
        out, self._out = self._out, []
        return out

    def close(self):
        """Nothing to stop."""

    abandon = close


def start():
    """Fork the first renderer process (it imports matplotlib and forks the second).

    Call before importing numpy and the FMI host, so that the renderer's imports overlap
    with the caller's. Without ``os.fork`` (not POSIX) the plots are drawn in the calling
    process.

    Returns
    -------
    Renderer or Inline
    """
    if not hasattr(os, "fork"):
        return Inline()
    from multiprocessing.connection import Pipe
    parent, child = Pipe()
    ppid = os.getpid()
    sys.stdout.flush()
    sys.stderr.flush()
    # SIGINT/SIGTERM held around the fork, so that the child ignores them before it can
    # receive one; an interrupt already pending in Python when it forks is raised in the child
    # too: any exception in the child ends it here (checked by pid, whatever line it hit)
    old = signal.pthread_sigmask(signal.SIG_BLOCK, SIGNALS)
    try:
        pid = os.fork()
        if pid == 0:
            _child(parent, child, ppid, old)
    except BaseException:
        if os.getpid() != ppid:
            os._exit(1)
        raise
    finally:
        if os.getpid() == ppid:
            signal.pthread_sigmask(signal.SIG_SETMASK, old)
    child.close()
    return Renderer(parent, pid)


def _child(parent, child, ppid, mask):
    """The first renderer's process, right after the fork; never returns."""
    code = 0
    try:
        signal.signal(signal.SIGINT, signal.SIG_IGN)    # the parent handles Ctrl-C
        signal.signal(signal.SIGTERM, signal.SIG_DFL)
        signal.pthread_sigmask(signal.SIG_SETMASK, mask)
        die_with_parent(ppid, code=0)  # the command ended (even by a signal): so do we
        parent.close()
        # never hold the caller's terminal or pipes (a caller capturing our output waits for
        # them to close); errors are reported through the connection
        null = os.open(os.devnull, os.O_RDWR)
        for fd in (0, 1, 2):
            os.dup2(null, fd)
        _main_loop(child, ppid)
    except BaseException:  # noqa: BLE001 - a renderer never reports to the terminal
        code = 1
    finally:
        os._exit(code)
