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

#: Seconds between checks that the parent process is still alive.
_POLL = 0.5


def _parent_gone(ppid):
    return os.getppid() != ppid


def _warm():
    """Import what drawing needs and draw a small figure once (fonts, PNG writer)."""
    import numpy as np

    from . import results
    pf = results.PanelFigure(2)
    t = np.linspace(0.0, 1.0, 11)
    for ax in pf.axes.flat:
        ax.plot(t, t, lw=1.0, label="a", marker="o", ms=3)
        ax.axvspan(0.2, 0.3, color="C1", alpha=0.15, lw=0)
        ax.set_title("x [m]", fontsize=9, y=1.0)
        ax.set_xlabel("time [s]", fontsize=8)
        ax.grid(True, alpha=0.3)
        ax.tick_params(labelsize=7)
        ax.legend(fontsize=7)
    pf.layout("note")
    pf.png()


def _build(job):
    from . import results
    builder, path, args = job
    return getattr(results, builder)(*args)


def _helper_loop(conn, ppid):
    """Second renderer: draw column 1 of every job, send its pixels to the first."""
    while True:
        if not conn.poll(_POLL):
            if _parent_gone(ppid):
                return
            continue
        try:
            data = conn.recv_bytes()
        except (EOFError, OSError):
            return
        if not data:
            return
        try:
            pf = _build(pickle.loads(data)[1])
            if pf is None or pf.columns < 2:
                conn.send(None)
                continue
            pf.only_column(1)
            img = pf.rgba()
            conn.send(img.shape)
            conn.send_bytes(img.tobytes())
        except Exception:  # noqa: BLE001 - the first renderer then draws the whole figure
            conn.send(None)


def _main_loop(conn, ppid):
    """First renderer: receive jobs, draw (with the helper), write, reply."""
    import numpy as np

    from . import results
    _warm()
    helper = None
    if (os.cpu_count() or 1) > 1:
        from multiprocessing.connection import Pipe
        a, b = Pipe()
        pid = os.fork()
        if pid == 0:                       # the helper: forked after the imports
            try:
                conn.close()
                a.close()
                _helper_loop(b, os.getppid())
            finally:
                os._exit(0)
        b.close()
        helper = (a, pid)
    try:
        while True:
            if not conn.poll(_POLL):
                if _parent_gone(ppid):
                    return
                continue
            try:
                data = conn.recv_bytes()
            except (EOFError, OSError):
                return
            if not data:                   # end marker
                return
            if helper is not None:
                try:
                    helper[0].send_bytes(data)
                except OSError:
                    helper = None
            job_id, job = pickle.loads(data)
            try:
                pf = _build(job)
                if pf is None:
                    conn.send((job_id, "ok", None))
                    continue
                img = None
                right = None
                if helper is not None:
                    try:
                        shape = helper[0].recv()
                        if shape is not None:
                            right = np.frombuffer(helper[0].recv_bytes(),
                                                  dtype=np.uint8).reshape(shape)
                    except (EOFError, OSError):
                        helper = None
                if right is not None and pf.columns == 2:
                    pf.only_column(0)
                    img = results.compose(pf, pf.rgba(), right)
                    pf.only_column(None)
                if img is None:
                    img = pf.rgba()
                path = results.atomic_write(job[1], pf.png(img))
                conn.send((job_id, "ok", str(path)))
            except Exception:  # noqa: BLE001 - reported; the parent draws the figure itself
                conn.send((job_id, "error", traceback.format_exc()))
    finally:
        if helper is not None:
            try:
                helper[0].send_bytes(b"")
                helper[0].close()
                os.waitpid(helper[1], 0)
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
        """Stop the renderer at once (the command failed before it plots)."""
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
    pid = os.fork()
    if pid == 0:
        code = 0
        try:
            signal.signal(signal.SIGINT, signal.SIG_IGN)
            parent.close()
            # never hold the caller's terminal or pipes (a caller capturing our output waits
            # for them to close); errors are reported through the connection
            null = os.open(os.devnull, os.O_RDWR)
            for fd in (0, 1, 2):
                os.dup2(null, fd)
            _main_loop(child, ppid)
        except BaseException:  # noqa: BLE001 - a renderer never reports to the terminal
            code = 1
        finally:
            os._exit(code)
    child.close()
    return Renderer(parent, pid)
