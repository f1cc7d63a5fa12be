"""Ctrl-C and SIGTERM: a clean stop within a second at any moment of a command.

:func:`handled` (used by ``python -m orchestrator``) turns the first SIGINT or SIGTERM into an
:class:`Interrupted` exception (a :class:`KeyboardInterrupt`) and ignores the ones after it, so
the clean-up it starts (pool workers killed and reaped, FMU folders removed, the results
folder's lock released, see :mod:`orchestrator.sweep` and :mod:`orchestrator.outfolder`) runs to
its end however often Ctrl-C is pressed. The command then exits with ``128 + signal``: 130 for
SIGINT, 143 for SIGTERM.

Python runs signal handlers only in the main thread and only between bytecodes, so a long run
of the compiled master loop (one C call) would hold the interrupt until it ends. :func:`handled`
therefore also watches the interpreter's wakeup file descriptor (written by the C-level signal
handler the moment a signal arrives) from a small thread, which sets the loop's abort flag
(:func:`orchestrator.master.request_abort`): the run stops before its next macro step.

:func:`deferred` holds signals for the few steps that must not be cut in half (taking or
releasing the lock, swapping the results folder in, forking a worker): a signal that arrives
inside is acted upon when the block ends.
"""
from __future__ import annotations

import contextlib
import os
import signal
import sys
import threading
import time

#: Signals handled as an interrupt.
SIGNALS = (signal.SIGINT, signal.SIGTERM)

_DEPTH = 0            # nesting of deferred() blocks (main thread)
_PENDING = None       # a signal received inside a deferred() block
_RESENT = None        # a signal received inside a callback, sent again but not yet raised
_RECEIVED = None      # the first signal our handler saw in this process (see received())


class Interrupted(KeyboardInterrupt):
    """SIGINT or SIGTERM received.

    Parameters
    ----------
    signum : int
    """

    def __init__(self, signum):
        self.signum = int(signum)
        super().__init__(signal.Signals(self.signum).name)

    @property
    def exit_code(self) -> int:
        """``128 + signum`` (130 for SIGINT, 143 for SIGTERM), as shells report a signal."""
        return 128 + self.signum


def exit_code(e: BaseException) -> int:
    """Exit code of an interrupt (a plain :class:`KeyboardInterrupt` counts as SIGINT)."""
    return e.exit_code if isinstance(e, Interrupted) else 128 + int(signal.SIGINT)


def in_chain(e: BaseException):
    """The interrupt behind ``e``, if any: a :class:`KeyboardInterrupt` in its cause/context chain.

    A signal that arrives while a C extension is being imported (numpy, scipy) is re-raised
    by that extension as an ``ImportError`` whose cause is the interrupt.
    """
    seen = set()
    while e is not None and id(e) not in seen:
        if isinstance(e, KeyboardInterrupt):
            return e
        seen.add(id(e))
        e = e.__cause__ or e.__context__
    return None


def die_with_parent(parent=None, code: int = 1) -> None:
    """In a forked child: be SIGKILLed when the parent dies (Linux ``PR_SET_PDEATHSIG``;
    elsewhere the parent's pipes reach EOF instead). With ``parent`` (its pid), exit with
    ``code`` at once if the parent already died before this took effect."""
    try:
        import ctypes
        ctypes.CDLL(None, use_errno=True).prctl(1, int(signal.SIGKILL), 0, 0, 0)  # PDEATHSIG
    except (AttributeError, OSError):  # pragma: no cover - not Linux
        pass
    if parent is not None and os.getppid() != parent:
        os._exit(code)


def received():
    """The interrupt our handler saw, as an :class:`Interrupted`, or None.

    For an error raised where the interrupt itself was swallowed: a C extension imported
    while the signal arrived can turn it into an ``ImportError`` that does not chain it
    (numpy: ``PyCapsule_Import could not import module "datetime"``).
    """
    return None if _RECEIVED is None else Interrupted(_RECEIVED)


def signal_name(e: BaseException) -> str:
    """``SIGINT`` or ``SIGTERM``: the signal an interrupt came from."""
    return signal.Signals(exit_code(e) - 128).name


_CALLBACKS: set = set()   # code objects of functions called from C


#: seconds after which an interrupt that arrived inside a callback is sent again
RESEND_S = 0.002


def callback(func):
    """Mark ``func`` as called from C (a ctypes callback such as the FMU logger).

    An exception raised inside a ctypes callback, or inside a function it calls, is printed
    ("Exception ignored on calling ctypes callback function") and dropped by ctypes, so an
    interrupt arriving there is not raised but sent again a moment later (:data:`RESEND_S`,
    from a helper thread), until it arrives outside every callback: it is then raised in the
    Python code that made the FMI call. (Sending it again from the handler itself would not
    do: ``signal.raise_signal`` and ``os.kill`` run the handler again at once, still inside
    the callback.)
    """
    _CALLBACKS.add(func.__code__)
    return func


def _in_callback(frame) -> bool:
    """Is ``frame``, or any frame it was called from, a :func:`callback`?"""
    while frame is not None:
        if frame.f_code in _CALLBACKS:
            return True
        frame = frame.f_back
    return False


def _send_later(signum) -> None:
    def send():
        time.sleep(RESEND_S)
        if signal.getsignal(signum) is _handler:    # still ours (not restored meanwhile)
            os.kill(os.getpid(), signum)
    threading.Thread(target=send, name="orchestrator-resend", daemon=True).start()


def _handler(signum, frame):
    global _PENDING, _RECEIVED, _RESENT
    if _RECEIVED is None:
        _RECEIVED = int(signum)
    if _DEPTH:
        if _PENDING is None:
            _PENDING = signum
        return
    if _in_callback(frame):
        _RESENT = signum
        _send_later(signum)              # raised once the callback has returned
        return
    _RESENT = None
    if _OURS:
        # the first signal interrupts; the clean-up it starts is not cut short by more
        for s in SIGNALS:
            signal.signal(s, signal.SIG_IGN)
    raise Interrupted(signum)


_OURS = False         # handled() is active: later signals are ignored after the first


def _main_thread() -> bool:
    return threading.current_thread() is threading.main_thread()


@contextlib.contextmanager
def deferred():
    """Hold SIGINT/SIGTERM until the block ends (main thread; elsewhere a no-op).

    Outside :func:`handled`, the handlers found (Python's ``KeyboardInterrupt``, SIGTERM's
    default) are put back at the end and a held signal is then delivered to them.
    """
    global _DEPTH, _PENDING
    if not _main_thread():
        yield
        return
    prev = {}
    for s in SIGNALS:
        h = signal.getsignal(s)
        if h is not _handler and h not in (signal.SIG_IGN, None):
            prev[s] = h
            signal.signal(s, _handler)
    _DEPTH += 1
    try:
        yield
    finally:
        _DEPTH -= 1
        for s, h in prev.items():
            signal.signal(s, h)
        if _DEPTH == 0 and _PENDING is not None:
            s, _PENDING = _PENDING, None
            h = prev.get(s, _handler)
            if callable(h):
                h(s, None)
            else:                 # SIG_DFL: what the signal would have done
                os.kill(os.getpid(), s)


def _watch(fd):
    """Thread: on a SIGINT/SIGTERM byte from the wakeup fd, stop compiled-loop runs."""
    while True:
        try:
            data = os.read(fd, 64)
        except OSError:
            return
        if not data or 0 in data:
            return
        if any(b in (int(s) for s in SIGNALS) for b in data):
            master = sys.modules.get("orchestrator.master")   # no run without it
            if master is not None:
                master.request_abort()


@contextlib.contextmanager
def handled():
    """Within the block, the first SIGINT/SIGTERM raises :class:`Interrupted` (see module doc).

    The previous handlers and wakeup fd are restored at the end (for callers that run
    :func:`orchestrator.cli.main` in-process). Outside the main thread: a no-op.
    """
    global _OURS, _RECEIVED, _RESENT
    if not _main_thread():
        yield
        return
    _RECEIVED = _RESENT = None   # a new command (cli.main may run in-process more than once)
    old = {s: signal.getsignal(s) for s in SIGNALS}
    r, w = os.pipe()
    os.set_blocking(w, False)
    old_fd = signal.set_wakeup_fd(w, warn_on_full_buffer=False)
    watcher = threading.Thread(target=_watch, args=(r,), name="orchestrator-interrupt",
                               daemon=True)
    watcher.start()
    _OURS = True
    for s in SIGNALS:
        if old[s] is not signal.SIG_IGN:    # an ignored signal stays ignored (`cmd &` in sh)
            signal.signal(s, _handler)
    try:
        yield
    finally:
        with deferred():
            for s, h in old.items():
                signal.signal(s, h if h is not None else signal.SIG_DFL)
            _OURS = False
            signal.set_wakeup_fd(old_fd)
            os.write(w, b"\0")
            watcher.join(1.0)
            os.close(w)
            os.close(r)
            master = sys.modules.get("orchestrator.master")
            if master is not None:
                master.request_abort(False)
        if _RESENT is not None:
            # arrived in a callback of the block's last FMI calls and not raised before the
            # block ended (the handlers are restored now, so it is not sent again): raise it
            signum, _RESENT = _RESENT, None
            raise Interrupted(signum)
