"""The results folder as a transaction: always one run's complete output, or the previous one.

A run writing the results folder ``P/NAME`` uses, next to it (the same file system, so that
renames are atomic):

``P/.NAME.lock``
    Held with ``fcntl.flock`` for the whole run: a second run into the same folder is refused
    (exit 2) with the holder's pid. Removed by its holder when the run ends, however it ends;
    after a ``kill -9`` the file stays but the kernel has released the lock, and the next run
    takes it over.
``P/.NAME.partial/``
    The staging folder: every file of the run is written there, never into ``P/NAME``. For a
    sweep it is also the checkpoint: ``.checkpoint.jsonl`` holds a header with the content key
    (:func:`run_key`) and one line per finished run (its metrics; its time-series CSV, when
    asked for, is already in ``timeseries/``). A run that is interrupted, killed or stopped by
    ``--fail-fast`` leaves it behind; ``--resume`` continues from it, for the same content only.
``P/.NAME.old/``
    Only with the fallback swap below, for an instant.

Commit, once every file is written: the checkpoint file is removed and the staging folder takes
the place of the results folder. With Linux ``renameat2(RENAME_EXCHANGE)`` the two folders are
exchanged in one atomic step, so at every instant ``P/NAME`` is either the previous results or
the new ones; the previous ones (now at the staging path) are then deleted. Where the exchange
is not available (other systems, file systems without it) the previous folder is renamed to
``.NAME.old``, the staging folder to ``NAME``, then ``.NAME.old`` is deleted: between the two
renames ``P/NAME`` does not exist for a moment, and a run killed exactly there leaves
``.NAME.old``, which the next run puts back. Signals are held during the commit and the lock
operations (:func:`orchestrator.interrupt.deferred`).

Only a folder that is empty or holds a ``metrics.json`` is ever replaced, as a whole: anything
else is refused, so that ``--out ~/Documents`` cannot delete a user's files.
"""
from __future__ import annotations

import ctypes
import dataclasses
import errno
import fcntl
import hashlib
import json
import os
import shutil
import struct
import sys
from pathlib import Path

import numpy as np

from models.atomic import atomic_write

from .errors import Problem, ScenarioError
from .interrupt import deferred

JOURNAL = ".checkpoint.jsonl"
_VERSION = 1
_AT_FDCWD = -100
_RENAME_EXCHANGE = 2


# --------------------------------------------------------------------------- content key
def _leaf(x):
    """Canonical bytes of an array, number, string, bool or None (None for anything else)."""
    if isinstance(x, np.ndarray):
        b = np.ascontiguousarray(x).tobytes()
        return b"A%s%r%d:" % (x.dtype.str.encode(), x.shape, len(b)) + b
    if isinstance(x, str):
        b = x.encode("utf-8", "surrogatepass")
        return b"S%d:" % len(b) + b
    if isinstance(x, (bool, np.bool_)) or x is None:
        return b"B" + repr(x).encode()
    if isinstance(x, (float, np.floating)):
        return b"F" + struct.pack("<d", float(x))
    if isinstance(x, (int, np.integer)):
        return b"I%d;" % int(x)
    return None


_FIELDS: dict = {}      # dataclass type -> field names


def _digest(x, memo: dict) -> bytes:
    """Canonical encoding of ``x`` (plans: dataclasses, tuples, arrays, numbers).

    A container is encoded once per identity (``memo``; a long encoding is replaced by its
    sha256): the sweep points of a case share everything but their parameter values, so a
    2000-point sweep costs little more than a case.
    """
    leaf = _leaf(x)
    if leaf is not None:
        return leaf
    key = id(x)
    if key in memo:
        return memo[key][0]
    names = _FIELDS.get(type(x))
    if names is None and dataclasses.is_dataclass(x) and not isinstance(x, type):
        names = _FIELDS[type(x)] = tuple(f.name for f in dataclasses.fields(x))
    if names is not None:
        parts = [b"D" + type(x).__name__.encode()]
        for f in names:
            parts += [f.encode(), _digest(getattr(x, f), memo)]
    elif isinstance(x, (tuple, list)):
        parts = [b"L%d(" % len(x)] + [_digest(e, memo) for e in x] + [b")"]
    elif isinstance(x, dict):
        parts = [b"M%d(" % len(x)]
        for k in sorted(x, key=repr):
            parts += [_digest(k, memo), _digest(x[k], memo)]
        parts.append(b")")
    else:
        parts = [b"R" + repr(x).encode()]
    d = b"".join(parts)
    if len(d) > 64:
        d = b"H" + hashlib.sha256(d).digest()
    memo[key] = (d, x)           # x kept alive: its id is not reused while memo lives
    return d


def _file_sha(path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def run_key(plans, options: dict) -> dict:
    """What a checkpoint is valid for: the resolved runs, the FMUs' bytes and the run options.

    Parameters
    ----------
    plans : list of Plan
        Every run (cases x sweep points) in order: FMU paths, parameter values after units,
        gains files and sweep values, wiring, time grid, record list.
    options : dict
        JSON-able options that change what a run produces (limits, ``--record-every``,
        ``--timeseries`` and ``--decimate``).

    Returns
    -------
    dict
        ``key`` (sha256 of everything), ``runs`` (sha256 of the plans), ``fmus``
        (``{path: sha256 of the file}``), ``options``, ``n`` (number of runs).
    """
    runs = hashlib.sha256(_digest(list(plans), {})).hexdigest()
    fmus = {f: _file_sha(f) for f in sorted({i.fmu for p in plans for i in p.instances})}
    opts = json.loads(json.dumps(options))
    key = hashlib.sha256(json.dumps([runs, fmus, opts], sort_keys=True).encode()).hexdigest()
    return {"key": key, "runs": runs, "fmus": fmus, "options": opts, "n": len(plans)}


def _changes(old: dict, new: dict) -> list:
    """What differs between two :func:`run_key` results, in words."""
    out = []
    if old.get("runs") != new["runs"]:
        out.append("the runs differ (scenario or a base, parameter values, gains files, sweep, "
                   "wiring, time grid or record list)")
    fm = old.get("fmus") or {}
    for f, sha in new["fmus"].items():
        if f not in fm:
            out.append(f"{f} was not used then")
        elif fm[f] != sha:
            out.append(f"{f} changed (sha256 {fm[f][:12]}... then, {sha[:12]}... now)")
    ops = old.get("options") or {}
    for k, v in new["options"].items():
        if ops.get(k) != v:
            out.append(f"option {k}: {ops.get(k)!r} then, {v!r} now")
    return out or ["the content key differs"]


# --------------------------------------------------------------------------- lock, swap
def _lock(path: Path):
    """Take the lock file ``path``: ``(fd, None)``, or ``(None, holder's pid text)`` when held."""
    while True:
        fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            try:
                holder = os.read(fd, 64).decode("ascii", "replace").strip()
            finally:
                os.close(fd)
            return None, holder
        try:
            same = os.stat(path).st_ino == os.fstat(fd).st_ino
        except FileNotFoundError:
            same = False
        if same:
            os.ftruncate(fd, 0)
            os.write(fd, f"{os.getpid()}\n".encode())
            return fd, None
        # the holder removed the file between our open and our flock: take the new one
        os.close(fd)


def _exchange(a: Path, b: Path) -> bool:
    """Exchange two directory entries atomically (Linux renameat2); False if not available."""
    try:
        f = ctypes.CDLL(None, use_errno=True).renameat2
    except (AttributeError, OSError):  # pragma: no cover - not glibc >= 2.28
        return False
    f.argtypes = [ctypes.c_int, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_uint]
    f.restype = ctypes.c_int
    if f(_AT_FDCWD, os.fsencode(a), _AT_FDCWD, os.fsencode(b), _RENAME_EXCHANGE) == 0:
        return True
    e = ctypes.get_errno()
    if e in (errno.EINVAL, errno.ENOSYS, errno.EOPNOTSUPP, errno.ENOTSUP):
        return False
    raise OSError(e, os.strerror(e), str(b))


def _note(text: str) -> None:
    print(text, file=sys.stderr)


class OutputFolder:
    """Context manager owning a results folder for one run (see the module docstring).

    Parameters
    ----------
    out : str or Path
        The results folder (a symbolic link to a folder: its target is replaced).
    key : dict, optional
        :func:`run_key` of the runs: keep a checkpoint (sweeps). None: no checkpoint.
    resume : bool
        Continue from a checkpoint of the same content (``--resume``).
    note : callable, optional
        Where notices go (default: stderr).

    Attributes
    ----------
    dir : Path
        The staging folder: write every file here.
    done : dict
        ``{run index: metrics}`` from the checkpoint (``resume`` only).
    committed : bool
    """

    def __init__(self, out, key=None, resume=False, note=_note):
        self.shown = str(out)
        self.real = Path(os.path.realpath(out))
        parent, name = self.real.parent, self.real.name
        self.lock_path = parent / f".{name}.lock"
        self.dir = parent / f".{name}.partial"
        self.old = parent / f".{name}.old"
        self.key, self.resume, self.note = key, resume, note
        self.done: dict = {}
        self.recorded = 0
        self.committed = False
        self.existed = os.path.lexists(self.real)
        self._fd = None
        self._journal = None
        self._staged = False       # self.dir is this run's (removed at the end unless kept)

    # ---- enter / exit
    def __enter__(self):
        try:
            try:
                with deferred():
                    self.real.parent.mkdir(parents=True, exist_ok=True)
                    self._fd, holder = _lock(self.lock_path)
                if self._fd is None:
                    raise self._problem(f"another run (pid {holder or 'unknown'}) is writing "
                                        "these results now; wait for it to end, or choose "
                                        "another --out")
                self._prepare()
            except OSError as e:
                raise self._problem(
                    f"cannot prepare the results folder ({e.strerror or e}: "
                    f"{e.filename or self.real.parent}); the folder that holds it must be "
                    "writable (the run writes next to it, then swaps)") from e
        except BaseException:
            self._close()
            raise
        return self

    def __exit__(self, exc_type, exc, tb):
        self._close()
        return False

    def _close(self):
        with deferred():
            if self._journal is not None:
                self._journal.close()
                self._journal = None
            if self._fd is not None:
                if self._staged and not self.committed and not self.kept:
                    shutil.rmtree(self.dir, ignore_errors=True)
                try:
                    os.unlink(self.lock_path)
                except FileNotFoundError:
                    pass
                os.close(self._fd)
                self._fd = None

    @property
    def kept(self) -> int:
        """Finished runs in the checkpoint (kept when the run ends without a commit)."""
        return 0 if self.key is None else len(self.done) + self.recorded

    def _problem(self, msg):
        return ScenarioError([Problem(self.shown, "", msg)])

    def _prepare(self):
        # leftovers of a run that was killed (we hold the lock: nobody uses them)
        if self.old.exists():
            if os.path.lexists(self.real):
                shutil.rmtree(self.old, ignore_errors=True)
            else:
                os.rename(self.old, self.real)
        if os.path.lexists(self.real):
            if not self.real.is_dir():
                raise self._problem("exists and is not a folder; expected a results folder "
                                    "(or a new name)")
            if any(self.real.iterdir()) and not (self.real / "metrics.json").is_file():
                raise self._problem("is not a results folder (no metrics.json) and not "
                                    "empty: refusing to replace what is in it; choose a new "
                                    "or an empty folder")
        ck = self._read_checkpoint() if self.dir.exists() else None
        if self.resume and self.key is None:
            self.note(f"{self.shown}: --resume: only sweeps keep a checkpoint; running every "
                      "case")
        elif self.resume and ck is None:
            self.note(f"{self.shown}: --resume: no checkpoint of an earlier run in {self.dir}; "
                      "running every run")
        elif self.resume:
            header, done = ck
            if header.get("key") != self.key["key"]:
                raise self._problem(
                    f"--resume: the checkpoint in {self.dir} ({len(done)} of "
                    f"{header.get('n', '?')} runs) was made for other content: "
                    + "; ".join(_changes(header, self.key))
                    + ". Run without --resume to start afresh (the checkpoint is then "
                    "discarded), or restore what changed")
            self.done = done
        elif ck is not None and ck[1]:
            self.note(f"{self.shown}: discarding the checkpoint of an earlier run in {self.dir} "
                      f"({len(ck[1])} of {ck[0].get('n', '?')} runs; --resume would have "
                      "continued it)")
        if not self.done and self.dir.exists():
            shutil.rmtree(self.dir)
        self.dir.mkdir(exist_ok=True)
        self._staged = True
        if self.key is not None:
            # (re)written whole: a line torn by a crash is not appended to
            lines = [json.dumps({"version": _VERSION, **self.key})]
            lines += [json.dumps({"i": i, "metrics": m}, allow_nan=True)
                      for i, m in sorted(self.done.items())]
            atomic_write(self.dir / JOURNAL, "\n".join(lines) + "\n")
            self._journal = open(self.dir / JOURNAL, "a", encoding="utf-8")

    def _read_checkpoint(self):
        """``(header, {index: metrics})`` from the staging folder, or None if it has none."""
        try:
            lines = (self.dir / JOURNAL).read_text(encoding="utf-8").splitlines()
            header = json.loads(lines[0])
            n = int(header["n"])
        except (OSError, UnicodeDecodeError, ValueError, IndexError, KeyError, TypeError):
            return None
        if header.get("version") != _VERSION:
            return None
        done = {}
        for ln in lines[1:]:
            try:
                r = json.loads(ln)
                i = int(r["i"])
                m = r["metrics"]
            except (ValueError, KeyError, TypeError):
                break                      # a line torn by a crash: the runs before it count
            if 0 <= i < n and isinstance(m, dict):
                done[i] = m
        return header, done

    # ---- during the run
    def record(self, index: int, metrics: dict) -> None:
        """Checkpoint a finished run (after its files are in :attr:`dir`)."""
        if self._journal is None:
            return
        line = json.dumps({"i": int(index), "metrics": metrics}, allow_nan=True) + "\n"
        with deferred():        # the journal line and the count agree, whenever Ctrl-C comes
            self._journal.write(line)
            self._journal.flush()
            self.recorded += 1

    def commit(self) -> None:
        """Put the staging folder in the results folder's place (atomically where possible)."""
        with deferred():
            if self._journal is not None:
                self._journal.close()
                self._journal = None
                os.unlink(self.dir / JOURNAL)
            if not os.path.lexists(self.real):
                os.rename(self.dir, self.real)
            elif _exchange(self.dir, self.real):
                shutil.rmtree(self.dir, ignore_errors=True)     # the previous results
            else:
                os.rename(self.real, self.old)
                os.rename(self.dir, self.real)
                shutil.rmtree(self.old, ignore_errors=True)
            self.committed = True

    def unchanged(self) -> str:
        """For messages when the run ends without a commit: what is where now."""
        if self.committed:
            return f"{self.shown} holds this run's complete results"
        s = f"{self.shown} is unchanged" if self.existed else f"{self.shown} was not created"
        if self.kept:
            n = self.key["n"]
            s += (f"; the {self.kept} finished run(s) of {n} are kept in {self.dir}: the same "
                  f"command with --resume runs only the other {n - self.kept}")
        return s
