"""Error types of the orchestrator.

User errors (a bad scenario, a missing FMU or gains file) are collected as :class:`Problem`
objects and raised together in one :class:`ScenarioError`; the CLI prints them all and exits
with code 2. A failure while FMUs are being stepped is a :class:`SimulationError` (exit code 1).
"""
from __future__ import annotations

import difflib
from dataclasses import dataclass, field

#: Messages longer than this are shortened when shown (a bad value can be a huge list).
_MAX_SHOWN = 600


def closest(word, choices) -> str:
    """`` (did you mean 'x'?)`` for the choice closest to ``word``, or ``""``.

    Choices that are not text (a YAML key such as ``1`` or ``on``) are compared as text.
    """
    m = difflib.get_close_matches(str(word), [str(c) for c in choices], n=1, cutoff=0.5)
    return f" (did you mean '{m[0]}'?)" if m else ""


@dataclass(frozen=True)
class Problem:
    """One problem found in a scenario.

    Attributes
    ----------
    file : str
        The file the offending key comes from (the scenario or a base it extends).
    path : str
        Key path inside the scenario, e.g. ``cases.active.parameters.ctrl.gains``.
    message : str
        What is wrong: the bad value and what was expected.
    derived : bool
        A consequence of another problem (e.g. a variable plotted but no longer recorded
        because a child replaced ``record``): listed after the causes.
    """

    file: str
    path: str
    message: str
    derived: bool = field(default=False, compare=False)

    def __str__(self) -> str:
        where = f"{self.file}: {self.path}" if self.path else f"{self.file}"
        msg = self.message
        if len(msg) > _MAX_SHOWN:
            msg = f"{msg[:_MAX_SHOWN - 100]} ... {msg[-80:]} ({len(msg)} characters)"
        return f"{where}: {msg}"


class ScenarioError(Exception):
    """One or more problems in a scenario; raised before any FMU is stepped.

    Parameters
    ----------
    problems : list of Problem
        Every problem found (never empty).
    """

    def __init__(self, problems):
        # causes first, their consequences after (stable: otherwise in the order found)
        self.problems = sorted(problems, key=lambda p: p.derived)
        super().__init__("\n".join(str(p) for p in self.problems))

    def report(self) -> str:
        """Human-readable list of every problem, one per line, with a count header."""
        n = len(self.problems)
        head = f"{n} problem{'s' if n != 1 else ''} found:"
        return "\n".join([head] + ["  " + str(p) for p in self.problems])


class SimulationError(Exception):
    """An FMU call failed while the scenario was running.

    Parameters
    ----------
    instance : str
        Name of the FMU instance whose call failed.
    function : str
        The FMI function, e.g. ``fmi2DoStep``.
    time : float
        Simulation time of the failure (the communication point).
    status : int
        The FMI status returned.
    log : list of str
        The instance's own log lines (captured through the logger callback).
    case : str, optional
        Case (and sweep point) being run.
    """

    def __init__(self, instance, function, time, status, log, case=""):
        self.instance = instance
        self.function = function
        self.time = time
        self.status = status
        self.log = list(log)
        self.case = case
        labels = ["OK", "Warning", "Discard", "Error", "Fatal", "Pending"]
        label = labels[status] if 0 <= status < len(labels) else str(status)
        where = f" (case {case})" if case else ""
        lines = [f"instance '{instance}'{where}: {function} returned {label} at t = {time:.6g} s"]
        if self.log:
            lines.append("  FMU log:")
            lines += ["    " + s for s in self.log]
        else:
            lines.append("  (the FMU logged nothing)")
        super().__init__("\n".join(lines))


@dataclass(frozen=True)
class RunFailure:
    """A run that failed, in the place of its results (sweeps that go on after a failure).

    Attributes
    ----------
    message : str
        The full message (``str`` of the :class:`SimulationError`: instance, function, time and
        the FMU's own log lines), or what happened to the worker process.
    instance, function : str
        The FMU instance and FMI function that failed ("" when not an FMU call).
    time : float
        Simulation time of the failure (NaN when unknown).
    """

    message: str
    instance: str = ""
    function: str = ""
    time: float = float("nan")

    @classmethod
    def of(cls, e: SimulationError) -> "RunFailure":
        """The failure a :class:`SimulationError` describes."""
        return cls(str(e), e.instance, e.function, float(e.time))

    def brief(self) -> str:
        """One line: the first line of the message and the FMU's last error log line."""
        lines = self.message.splitlines()
        logged = [s.strip() for s in lines[1:] if s.strip().startswith(("[Error]", "[Fatal]"))]
        head = lines[0] if lines else "failed"
        return head + (f": {logged[-1]}" if logged else "")

    def as_dict(self) -> dict:
        """For ``metrics.json``: ``instance``, ``function``, ``time``, ``message``."""
        return {"instance": self.instance, "function": self.function, "time": self.time,
                "message": self.message}
