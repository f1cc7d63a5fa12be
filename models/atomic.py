"""Write a file atomically with the permissions of a file ``open()`` would create.

``tempfile.mkstemp`` creates its file with mode 0600 whatever the umask, so a results folder,
a gains file or an SSP archive written through it would be readable by its owner only; on a
shared machine (a team's results, a web server showing the report) that is a surprise. Written
in ``models/`` so that the orchestrator and the synthesis share it without importing each other.
"""
from __future__ import annotations

import contextlib
import os
import tempfile
from pathlib import Path

__all__ = ["atomic_file", "atomic_write", "file_mode", "temporary"]


def file_mode() -> int:
    """``0o666`` less the process's umask: the mode ``open(path, "w")`` gives a new file."""
    mask = os.umask(0o022)
    os.umask(mask)
    return 0o666 & ~mask


def temporary(path: Path):
    """``(fd, name)`` of a new hidden temporary file beside ``path``, with :func:`file_mode`."""
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        os.fchmod(fd, file_mode())
    except OSError:  # pragma: no cover - a file system without permissions (e.g. FAT)
        pass
    return fd, tmp


@contextlib.contextmanager
def atomic_file(path, fsync: bool = True):
    """``with atomic_file(path) as f:`` write to ``f`` (binary); ``path`` is replaced when the
    block ends without an error, and untouched (the temporary file removed) otherwise.

    The data go to a hidden temporary file in the same folder (:func:`temporary`), which then
    replaces ``path`` (``os.replace``): a reader sees the old file or the new one, never a part
    of it. ``fsync``: flush the data to the disk before the replace (a crash then leaves the
    old or the new file, not an empty one).
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = temporary(path)
    try:
        with os.fdopen(fd, "wb") as f:
            yield f
            if fsync:
                f.flush()
                os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise


def atomic_write(path, data, fsync: bool = True) -> Path:
    """Write ``data`` (bytes or str, UTF-8) to ``path`` atomically (:func:`atomic_file`).

    Parameters
    ----------
    path : str or Path
    data : bytes or str
    fsync : bool

    Returns
    -------
    Path
    """
    if isinstance(data, str):
        data = data.encode("utf-8")
    with atomic_file(path, fsync) as f:
        f.write(data)
    return Path(path)
