"""Ctrl-C drills: SIGINT (and SIGTERM) to the process group of ``python -m orchestrator run`` at a
series of moments, from Python's start-up to the writing of the results.

Each drill checks what docs/scenario-format.md ("Failures, interrupts, resume") promises:
exit code 130 (143 for SIGTERM) within 2 s of the signal, the message and no traceback, no
process of the session left (workers, zombies), no temporary FMU folder, no lock, no stray
temporary file; the results folder is either the previous one, byte for byte, or this run's
complete output, equal to an uninterrupted run's; a checkpoint left behind holds only runs whose
files equal the uninterrupted run's, and ``--resume`` from it gives the uninterrupted results.

The moments are found by watching the run (Python's start-up time measured first, the
checkpoint's lines as runs finish), so they fall in the same phases on a fast or a loaded
machine.
"""
from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from orch_helpers import write

ROOT = Path(__file__).resolve().parents[1]

#: Seconds from the signal to the process's exit (docs: "within a second or two").
MAX_EXIT_S = 2.0
#: Runs of the drill's sweep (6 cases x 4 speeds).
N_RUNS = 24


def _tree(d: Path) -> dict:
    """``{relative path: bytes}`` of every file under ``d`` (PNG: only its signature)."""
    out = {}
    for f in sorted(d.rglob("*")):
        if f.is_file():
            b = f.read_bytes()
            out[str(f.relative_to(d))] = b[:8] if f.suffix == ".png" else b
    return out


def _session(pid: int) -> list:
    """Processes still in the session ``pid`` started (any state, zombies included)."""
    left = []
    for p in Path("/proc").iterdir():
        if not p.name.isdigit():
            continue
        try:
            stat = (p / "stat").read_text()
        except OSError:
            continue
        fields = stat[stat.rindex(")") + 2:].split()
        if int(fields[3]) == pid:          # field 6: session id
            left.append(f"{p.name} {fields[0]} {stat[:stat.rindex(')') + 1]}")
    return left


class _Drill:
    def __init__(self, tmp: Path, scenario: Path):
        self.tmp, self.scenario = tmp, scenario
        self.out = tmp / "res" / "sweep"
        self.tmpdir = tmp / "tmpdir"
        self.tmpdir.mkdir()

    def start(self, *extra):
        env = dict(os.environ, TMPDIR=str(self.tmpdir))
        cmd = [sys.executable, "-m", "orchestrator", "run", str(self.scenario), "--timeseries",
               "--quiet", "--out", str(self.out), *extra]
        return subprocess.Popen(cmd, cwd=ROOT, env=env, start_new_session=True,
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))

    def run(self, *extra):
        p = self.start(*extra)
        out, err = p.communicate(timeout=300)
        return p.returncode, err.decode()

    def interrupt(self, delay, *extra, sig=signal.SIGINT, after_runs=None):
        """Signal ``delay`` s after the start, or after ``after_runs`` runs are checkpointed
        (0: once the checkpoint is started, i.e. as the workers start)."""
        journal = self.out.parent / ".sweep.partial" / ".checkpoint.jsonl"
        if after_runs is not None:      # an earlier drill's checkpoint would trigger at once
            shutil.rmtree(journal.parent, ignore_errors=True)
        p = self.start(*extra)
        while after_runs is not None and p.poll() is None:
            try:
                if len(journal.read_bytes().splitlines()) > after_runs:
                    break
            except OSError:
                pass
            time.sleep(0.002)
        time.sleep(delay)
        t0 = time.perf_counter()
        try:
            os.killpg(p.pid, sig)
        except ProcessLookupError:      # already finished
            pass
        try:
            _, err = p.communicate(timeout=30)
        finally:
            if p.poll() is None:
                os.killpg(p.pid, signal.SIGKILL)
                p.communicate()
        return p, time.perf_counter() - t0, err.decode()

    def leftovers(self, pid=None):
        bad = _session(pid) if pid is not None else []
        # the session leader has exited and been reaped: a child that died with it (e.g. one
        # forked by a library and not yet exec'd when the signal came) is now init's, a zombie
        # until init reaps it, which on a loaded machine can take a moment; a zombie that stays
        # (or any live process) is a leak
        deadline = time.monotonic() + 2.0
        while bad and all(" Z " in b for b in bad) and time.monotonic() < deadline:
            time.sleep(0.05)
            bad = _session(pid)
        bad += [f"temporary: {f}" for f in self.tmpdir.iterdir()]
        parent = self.out.parent
        bad += [f"left in {parent}: {f.name}" for f in parent.iterdir()
                if f.name not in (self.out.name, f".{self.out.name}.partial")]
        return bad


@pytest.fixture(scope="module")
def scenario(tmp_path_factory):
    # the seed 000 sweep (gbt4970_sweep.yaml: its FMUs, gains, six cases), 4 speeds
    tmp = tmp_path_factory.mktemp("drill")
    return write(tmp, "sweep.yaml", f"""\
        name: sweep
        extends: {ROOT / 'scenarios' / 'gbt4970_sweep.yaml'}
        sweep:
          values: {{start: 10, stop: 55, step: 15}}
        """)


def test_sigint_at_every_moment(tmp_path, scenario):
    from orchestrator.cli import main

    d = _Drill(tmp_path, scenario)
    # the uninterrupted run; meanwhile a second run into the same folder is refused
    ref_dir = tmp_path / "ref"
    p = d.start()
    lock = d.out.parent / ".sweep.lock"
    while not lock.exists() and p.poll() is None:
        time.sleep(0.01)
    assert main(["run", str(scenario), "--quiet", "--no-plots", "--out", str(d.out)]) == 2
    _, err = p.communicate(timeout=300)
    assert p.returncode == 0, err.decode()
    assert d.leftovers(p.pid) == []
    shutil.move(d.out, ref_dir)
    ref = _tree(ref_dir)
    assert len([k for k in ref if k.startswith("timeseries/")]) == N_RUNS
    assert {"metrics.json", "sweep_indices.png"} <= set(ref)
    old = {"metrics.json": b'{"scenario": "old"}\n', "old.csv": b"time\n0\n"}

    # moments: just after Python's own start-up (a signal while Python imports its site module
    # is Python's: "Fatal Python error: init_import_site", before any code of ours runs), in
    # the loading and validation, as the workers start, after some runs, once every run is
    # done (writing the metrics, the plot), and into the plotting
    t_py = max(_python_start() for _ in range(3))
    j1 = ("--jobs", "1")
    moments = [(1.3 * t_py, None, ()), (1.3 * t_py + 0.25, None, j1),
               (1.3 * t_py + 0.5, None, ()), (0, 0, ()), (0, 1, j1), (0, 12, ()),
               (0, N_RUNS, ()), (0, N_RUNS, j1), (0.3, N_RUNS, ())]
    codes, waits = [], []
    for delay, runs, extra in moments:
        shutil.rmtree(d.out, ignore_errors=True)
        d.out.mkdir(parents=True)
        for k, b in old.items():
            (d.out / k).write_bytes(b)
        p, waited, err = d.interrupt(delay, *extra, after_runs=runs)
        for _ in range(3):          # still in Python's own start-up (a slow moment): later
            in_site = p.returncode == 1 and "Fatal Python error: init_import_site" in err
            # earlier still, before Python has installed its SIGINT handler (exec, dynamic
            # loading): the signal's default action ends the process, silently
            before_python = p.returncode == -signal.SIGINT and not err.strip()
            if not (in_site or before_python):
                break
            assert d.leftovers(p.pid) == [] and _tree(d.out) == old, "start-up left files"
            delay += 0.1
            p, waited, err = d.interrupt(delay, *extra, after_runs=runs)
        what = (f"SIGINT at {delay:.2f} s / after {runs} runs {extra}: rc {p.returncode}, "
                f"{waited:.2f} s\n{err}")
        assert "Traceback" not in err, what
        assert p.returncode in (130, 0), what
        if p.returncode == 130:
            assert "interrupted (SIGINT)" in err, what
            assert waited < MAX_EXIT_S, what
        codes.append(p.returncode)
        waits.append(waited)
        assert d.leftovers(p.pid) == [], what
        now = _tree(d.out)
        assert now == old or now == ref, what + f"\nfiles: {sorted(now)[:5]}..."
        if p.returncode == 0:
            assert now == ref, what
        _check_checkpoint(d.out.parent / ".sweep.partial", ref, what)
    assert codes.count(130) >= len(moments) - 2, codes    # the drill did interrupt
    print(f"\nexit after the signal: max {max(waits):.2f} s; codes {codes}")

    # SIGTERM in the middle of the runs, then --resume: only the missing runs, same results
    shutil.rmtree(d.out)
    p, waited, err = d.interrupt(0, sig=signal.SIGTERM, after_runs=5)
    assert p.returncode == 143 and "interrupted (SIGTERM)" in err, err
    assert waited < MAX_EXIT_S and d.leftovers(p.pid) == []
    stage = d.out.parent / ".sweep.partial"
    kept = len(_check_checkpoint(stage, ref, err))
    assert 0 < kept < N_RUNS, err
    assert f"the {kept} finished run(s) of {N_RUNS} are kept" in err
    rc, err = d.run("--resume", "--jobs", "1")
    assert rc == 0, err
    assert f"resuming: {kept} of {N_RUNS} runs from the checkpoint, {N_RUNS - kept} to run" in err
    assert _tree(d.out) == ref
    assert not stage.exists() and d.leftovers() == []


def _python_start() -> float:
    """Seconds for this Python to start and import the orchestrator package."""
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-c", "import orchestrator"], cwd=ROOT, check=True)
    return time.perf_counter() - t0


def _check_checkpoint(stage: Path, ref: dict, what: str) -> dict:
    """A checkpoint's journal: every journaled run's CSV equals the uninterrupted run's."""
    if not stage.exists():
        return {}
    lines = (stage / ".checkpoint.jsonl").read_text().splitlines()
    header = json.loads(lines[0])
    assert header["n"] == N_RUNS, what
    done = {}
    for ln in lines[1:]:
        r = json.loads(ln)
        done[r["i"]] = r["metrics"]
    for rel in (p for p in _tree(stage) if p.startswith("timeseries/")):
        assert (stage / rel).read_bytes() == ref[rel], what + rel
    csvs = {str(p.relative_to(stage)) for p in stage.rglob("*.csv")}
    assert len(csvs) >= len(done), what
    ref_metrics = json.loads(ref["metrics.json"])
    points = [pt for c in ref_metrics["cases"].values() for pt in c["points"]]
    for i, m in done.items():
        assert m == points[i]["metrics"], what
    return done
