"""How big a scenario is, estimated while it is validated, and the limits it must fit.

A scenario can ask for more than a machine can give: ``stop: 1e12`` or ``step: 1e-300`` (a
17- or 300-digit step count), a sweep of 1e12 points, ``samples: 1e9``. Validation estimates,
before anything is allocated, drawn or run:

- **runs**: cases x sweep points (or samples);
- **steps**: macro steps over every run, runs x ``(stop - start) / step`` (about 1 us each with
  the compiled loop on the half car, ``docs/performance.md``; 1e9 is a quarter of an hour);
- **memory**: the recorded data held at once, ``(steps / record_every + 1) x (recorded
  columns + 1) x 8`` bytes per run, times the runs held together (every case of a scenario
  without sweep; one run per worker process for a sweep, plus the decimated time series kept
  with ``--timeseries``).

And of every FMU, from its zip directory before anything of it is read or unpacked:

- **fmu**: the bytes its files unpack to (each process that runs it unpacks it into a
  temporary folder: a few-MB "zip bomb" can ask for many GB of disk per worker), at most
  :data:`MAX_FMU_FILES` files, and a ``modelDescription.xml`` of at most
  :data:`MAX_MODEL_DESCRIPTION` bytes (fmpy builds every variable of it in memory).

What exceeds a limit is refused with the estimate and the limit in the message (exit code 2);
``--size-limit NAME=VALUE`` (``run``, ``validate``, ``export-ssp``) raises a limit
(``docs/scenario-format.md``, *Sizes*).
"""
from __future__ import annotations

import os
import re
import zipfile
from dataclasses import dataclass

from .errors import Problem

#: Most files in one FMU (its zip directory is read into memory before anything else).
MAX_FMU_FILES = 100_000
#: Largest ``modelDescription.xml`` (bytes unpacked): fmpy holds the parsed tree and a Python
#: object per variable (a 128 MiB description of a million variables takes several GB).
MAX_MODEL_DESCRIPTION = 128 * 2**20

_UNITS = {"": 1, "b": 1, "k": 2**10, "kb": 10**3, "kib": 2**10, "m": 2**20, "mb": 10**6,
          "mib": 2**20, "g": 2**30, "gb": 10**9, "gib": 2**30, "t": 2**40, "tb": 10**12,
          "tib": 2**40}


_SIZES = ("memory", "fmu")     # limits in bytes (a unit may follow the number)


@dataclass(frozen=True)
class Budget:
    """The size limits of one invocation, and the run options that change the estimate.

    Attributes
    ----------
    runs : int
        Most runs (cases x sweep points).
    steps : float
        Most macro steps over all runs.
    memory : int
        Most bytes of recorded data held at once.
    fmu : int
        Most bytes one FMU's files unpack to.
    record_every : int
        ``run --record-every``.
    timeseries : bool or None
        ``run --timeseries`` (None: the scenario's ``output.sweep_timeseries``).
    decimate : int or None
        ``run --decimate`` (None: the scenario's ``output.decimate``).
    jobs : int or None
        ``run --jobs`` (None: every core).
    """

    runs: int = 100_000
    steps: float = 1e9
    memory: int = 4 * 2**30
    fmu: int = 2 * 2**30
    record_every: int = 1
    timeseries: bool | None = None
    decimate: int | None = None
    jobs: int | None = None

    def raise_hint(self, name: str) -> str:
        """How to raise the limit ``name`` (for messages)."""
        return f"raise it with --size-limit {name}={'SIZE' if name in _SIZES else 'N'}"


def parse_limit(text: str):
    """``"steps=1e10"`` -> ``("steps", 1e10)``; ``"memory=16GiB"`` -> ``("memory", 17179869184)``.

    Raises
    ------
    ValueError
        With what was expected.
    """
    name, sep, value = text.partition("=")
    name = name.strip()
    if not sep or name not in ("runs", "steps") + _SIZES:
        raise ValueError(f"expected runs=N, steps=N, memory=SIZE or fmu=SIZE (e.g. "
                         f"memory=16GiB), got {text!r}")
    m = re.fullmatch(r"\s*([0-9.]+(?:[eE][-+]?[0-9]+)?)\s*([A-Za-z]*)\s*", value)
    unit = m.group(2).lower() if m else ""
    if m is None or unit not in _UNITS or (unit and name not in _SIZES):
        units = " with an optional unit (KiB, MiB, GiB, GB...)" if name in _SIZES else ""
        raise ValueError(f"{name}: expected a number{units}, got {value!r}")
    try:
        v = float(m.group(1)) * _UNITS[unit]
    except ValueError:
        raise ValueError(f"{name}: expected a number, got {value!r}") from None
    if not v >= 1 or v == float("inf"):
        raise ValueError(f"{name}: expected a number >= 1, got {value!r}")
    return name, (v if name == "steps" else int(v))


def _bytes(n: float) -> str:
    for unit, k in (("TiB", 2**40), ("GiB", 2**30), ("MiB", 2**20), ("KiB", 2**10)):
        if n >= k:
            return f"{n / k:.3g} {unit}"
    return f"{n:.0f} bytes"


def _count(n: float) -> str:
    return f"{n:,.0f}" if n < 1e7 else f"{n:.3g}"


def steps_problem(ratio: float, budget: Budget):
    """Message when one run's ``(stop - start) / step`` alone exceeds the step limit, else None."""
    if ratio <= budget.steps:
        return None
    return (f"(stop - start) / step = {_count(ratio)} macro steps per run, over the limit of "
            f"{_count(budget.steps)} macro steps ({budget.raise_hint('steps')})")


def points_problem(n: float, budget: Budget, what: str):
    """Message when a sweep's ``n`` points alone exceed the run limit, else None."""
    if n <= budget.runs:
        return None
    return (f"{_count(n)} {what}, over the limit of {_count(budget.runs)} runs "
            f"({budget.raise_hint('runs')})")


def totals(n_cases: int, n_points: int, n_steps: int, budget: Budget) -> list:
    """Messages for the runs and macro steps of the whole scenario (cases x points x steps)."""
    out = []
    runs = n_cases * n_points
    what = f"{n_cases} case(s) x {_count(n_points)} sweep point(s)" if n_points > 1 else \
        f"{n_cases} case(s)"
    if runs > budget.runs:
        out.append(f"{what} = {_count(runs)} runs, over the limit of {_count(budget.runs)} runs "
                   f"({budget.raise_hint('runs')})")
    elif runs * n_steps > budget.steps:
        out.append(f"{what} x {_count(n_steps)} macro steps = {_count(runs * n_steps)} macro "
                   f"steps, over the limit of {_count(budget.steps)} "
                   f"(about {runs * n_steps * 1e-6 / 3600:.2g} h at 1 us per step; "
                   f"{budget.raise_hint('steps')})")
    return out


def memory(scen, plans, budget: Budget) -> list:
    """The recorded data held at once, against ``budget.memory``.

    Parameters
    ----------
    scen : Scenario
    plans : list of Plan
        One per case (their ``record_names`` are the recorded columns).
    budget : Budget

    Returns
    -------
    list of Problem
        One problem (at ``record``) when the estimate exceeds the limit, else empty.
    """
    if not plans:
        return []
    rows = scen.n_steps // max(1, budget.record_every) + 1
    per = [rows * (len(p.record_names) + 1) * 8 for p in plans]
    cols = max(len(p.record_names) for p in plans)
    if scen.sweep is None:
        held, how = sum(per), f"{len(plans)} case(s) kept until written"
    else:
        n_runs = len(plans) * len(scen.sweep.values)
        workers = min(budget.jobs or os.cpu_count() or 1, n_runs)
        held, how = max(per) * workers, f"{workers} worker process(es) with one run each"
        ts = scen.sweep_timeseries if budget.timeseries is None else budget.timeseries
        if ts:
            dec = budget.decimate or scen.decimate
            kept = sum(p * len(scen.sweep.values) for p in per) / dec
            held += kept
            how += f" + {_count(n_runs)} time series decimated by {dec}"
    if held <= budget.memory:
        return []
    return [Problem(scen.origin("record"), "record",
                    f"recording {cols} column(s) at {_count(rows)} communication points takes "
                    f"{_bytes(max(per))} per run; {how}: {_bytes(held)} held at once, over the "
                    f"limit of {_bytes(budget.memory)} (record fewer variables, use "
                    f"--record-every N, or {budget.raise_hint('memory')})")]


def fmu_problem(path, budget: Budget):
    """Message when the FMU ``path`` is too large to be opened and unpacked, else None.

    Reads only the zip's directory (the sizes it declares bound what Python's ``zipfile``
    unpacks: a member that inflates past its declared size is an error, not more bytes). A
    file that is not a zip is left to the model-description reader, which reports it.
    """
    name = os.path.basename(str(path))
    try:
        size = os.path.getsize(path)
        if size > budget.fmu:
            return (f"'{name}' is {_bytes(size)}, over the limit of {_bytes(budget.fmu)} for an "
                    f"FMU ({budget.raise_hint('fmu')})")
        with open(path, "rb") as f:
            n = _zip_entries(f)
            if n is not None and n > MAX_FMU_FILES:
                return (f"'{name}' holds {_count(n)} files, over the limit of "
                        f"{_count(MAX_FMU_FILES)} files for an FMU")
            with zipfile.ZipFile(f) as z:
                infos = z.infolist()
    except (OSError, ValueError, EOFError, zipfile.BadZipFile):
        return None
    md = max((i.file_size for i in infos if i.filename == "modelDescription.xml"), default=0)
    if md > MAX_MODEL_DESCRIPTION:
        return (f"the modelDescription.xml of '{name}' unpacks to {_bytes(md)}, over the limit "
                f"of {_bytes(MAX_MODEL_DESCRIPTION)} for a model description")
    total = sum(i.file_size for i in infos)
    if total > budget.fmu:
        return (f"'{name}' unpacks to {_bytes(total)} ({len(infos):,} files), over the limit of "
                f"{_bytes(budget.fmu)} for an FMU: every process that runs it unpacks it into a "
                f"temporary folder ({budget.raise_hint('fmu')})")
    return None


def _zip_entries(f):
    """Number of entries the zip's end-of-central-directory record declares (None: not found).

    Read before ``zipfile.ZipFile`` builds an object per entry (about 0.5 kB each).
    """
    f.seek(0, os.SEEK_END)
    end = f.tell()
    f.seek(max(0, end - (22 + 65535)))
    tail = f.read()
    i = tail.rfind(b"PK\x05\x06")
    if i < 0 or len(tail) < i + 22:
        return None
    n = int.from_bytes(tail[i + 10:i + 12], "little")
    if n == 0xFFFF:                       # ZIP64: the count is in the ZIP64 record
        j = tail.rfind(b"PK\x06\x06", 0, i)
        if j < 0 or len(tail) < j + 40:
            return None
        n = int.from_bytes(tail[j + 32:j + 40], "little")
    return n
