"""Failed runs, checkpoints and the results folder (docs/scenario-format.md, "Failures,
interrupts, resume").

A run is made to fail for real: a controller gain the Controller FMU accepts at set-up
(``K[1,1] = 1e12``) drives the actuator force to -inf during stepping, which the Controller FMU
refuses to hand over: its ``fmi2GetReal`` answers fmi2Error ("u[1] = -inf: not finite"). The
points that do not fail are compared with the same runs made one by one from plain scenarios
without a sweep.
"""
from __future__ import annotations

import json
import os
import shutil
import signal
import zipfile
from pathlib import Path

import pytest

from orch_helpers import halfcar_yaml, write
from orchestrator import outfolder
from orchestrator.cli import main
from orchestrator.errors import RunFailure, ScenarioError
from orchestrator.outfolder import OutputFolder
from orchestrator.plan import sweep_plans, validate
from orchestrator.sweep import run_many

import distributed  # noqa: E402 - a test dependency (pyproject [test])

EXPERIMENT = "{start: 0.0, stop: 0.3, step: 1.0e-4}"
SPEEDS = [6.0, 8.0, 10.0, 12.0, 14.0]          # m/s
GAINS = [0.0, 1.0e12, 0.0, 0.0, 1.0e12]        # ctrl.K[1,1]: points 1 and 4 fail
FAILING = {1, 4}
FMU_MESSAGE = "u[1] = -inf: not finite"


def _sweep_yaml(fmus, gains=GAINS):
    return halfcar_yaml(fmus, f"""\
        sweep:
          name: sample
          vary:
            road.speed: {SPEEDS}
            "ctrl.K[1,1]": {gains}
        """, EXPERIMENT)


@pytest.fixture(scope="module")
def fmus(fmu_path):
    return {b: str(fmu_path(b)) for b in ("Road", "HalfCar", "Controller")}


@pytest.fixture(scope="module")
def reference(fmus, tmp_path_factory):
    """Metrics of the points that do not fail, each from its own scenario without a sweep."""
    tmp = tmp_path_factory.mktemp("ref")
    out = {}
    for k, v in enumerate(SPEEDS):
        if k in FAILING:
            continue
        text = halfcar_yaml(fmus, "", EXPERIMENT).replace(
            "speed: {value: 40, unit: km/h}}", f'speed: {v}}}\n  ctrl: {{"K[1,1]": {GAINS[k]}}}')
        _, plans = validate(write(tmp, f"p{k}.yaml", text))
        ((m, _),) = run_many(plans, jobs=1, progress=False)
        out[k] = m
    return out


@pytest.fixture(scope="module")
def dask_address():
    with distributed.LocalCluster(processes=False, n_workers=1, threads_per_worker=2,
                                  dashboard_address=None) as cl:
        yield cl.scheduler_address


def _points(out: Path):
    return json.loads((out / "metrics.json").read_text())["cases"]["default"]["points"]


def _check_marked(out: Path, reference, plot=True):
    pts = _points(out)
    assert [p["value"] for p in pts] == [0, 1, 2, 3, 4]
    for k, p in enumerate(pts):
        if k in FAILING:
            assert "metrics" not in p
            e = p["error"]
            assert (e["instance"], e["function"]) == ("ctrl", "fmi2GetReal")
            assert FMU_MESSAGE in e["message"] and 0 < e["time"] < 0.3
        else:
            assert p["metrics"] == reference[k]
    failed = json.loads((out / "metrics.json").read_text())["failed_runs"]
    assert [f["value"] for f in failed] == sorted(FAILING)
    assert all(FMU_MESSAGE in f["error"] for f in failed)
    if plot:
        assert (out / "sweep_indices.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def _siblings(out: Path):
    return sorted(p.name for p in out.parent.iterdir() if p.name.startswith(f".{out.name}"))


@pytest.mark.parametrize("backend", ["serial", "pool", "dask"])
def test_failed_points_are_marked_the_others_written(tmp_path, fmus, reference, backend,
                                                     dask_address, capsys):
    s = write(tmp_path, "s.yaml", _sweep_yaml(fmus))
    out = tmp_path / "out"
    opt = {"serial": ["--jobs", "1"], "pool": ["--jobs", "2", "--no-plots"],
           "dask": ["--dask", dask_address, "--no-plots"]}[backend]
    assert main(["run", str(s), "--out", str(out), *opt]) == 1
    _check_marked(out, reference, plot=backend == "serial")
    cap = capsys.readouterr()
    # summary: the failed points in the table, each with the FMU's message on stderr
    row = next(ln for ln in cap.out.splitlines() if ln.startswith("body.z_s_ddot"))
    assert row.split()[2:] == [f"{reference[0]['body.z_s_ddot']['gbt4970_pulse']:.5g}",
                               "failed", f"{reference[2]['body.z_s_ddot']['gbt4970_pulse']:.5g}",
                               f"{reference[3]['body.z_s_ddot']['gbt4970_pulse']:.5g}", "failed"]
    assert "failed runs (2 of 5" in cap.err
    assert cap.err.count(FMU_MESSAGE) == 2 and "default@1" in cap.err and "default@4" in cap.err
    assert f"results: {out} (2 of 5 runs failed)" in cap.out
    assert _siblings(out) == []


@pytest.mark.parametrize("resume_on", ["pool", "dask"])
def test_fail_fast_keeps_the_previous_results_and_a_checkpoint(tmp_path, fmus, reference,
                                                                resume_on, dask_address,
                                                                capsys):
    s = write(tmp_path, "s.yaml", _sweep_yaml(fmus))
    out = tmp_path / "out"
    out.mkdir()
    (out / "metrics.json").write_text('{"old": true}\n')
    assert main(["run", str(s), "--out", str(out), "--jobs", "1", "--fail-fast", "-q"]) == 1
    err = capsys.readouterr().err
    assert "simulation failed" in err and FMU_MESSAGE in err
    assert f"{out} is unchanged; the 1 finished run(s) of 5 are kept in" in err
    assert [p.name for p in out.iterdir()] == ["metrics.json"]
    assert (out / "metrics.json").read_text() == '{"old": true}\n'
    assert _siblings(out) == [".out.partial"]
    # resume (on the pool or Dask): only the 4 missing runs, the results of an uninterrupted run
    where = ["--jobs", "2"] if resume_on == "pool" else ["--dask", dask_address]
    assert main(["run", str(s), "--out", str(out), *where, "--resume", "-q", "--no-plots"]) == 1
    err = capsys.readouterr().err
    assert "resuming: 1 of 5 runs from the checkpoint, 4 to run" in err
    _check_marked(out, reference, plot=False)
    assert _siblings(out) == []


def test_resume_only_for_the_same_content(tmp_path, fmus, capsys):
    fm = dict(fmus, HalfCar=str(tmp_path / "HalfCar.fmu"))
    shutil.copy(fmus["HalfCar"], fm["HalfCar"])
    text = _sweep_yaml(fm)
    s = write(tmp_path, "s.yaml", text)
    out = tmp_path / "out"
    run = ["run", str(s), "--out", str(out), "--jobs", "1", "-q", "--no-plots"]
    assert main(run + ["--fail-fast"]) == 1
    stage = tmp_path / ".out.partial"
    before = {p.name: p.read_bytes() for p in stage.rglob("*") if p.is_file()}
    capsys.readouterr()

    # another time grid: refused (exit 2), the checkpoint untouched
    write(tmp_path, "s.yaml", text.replace("stop: 0.3", "stop: 0.31"))
    assert main(run + ["--resume"]) == 2
    err = capsys.readouterr().err
    assert f"{out}: --resume: the checkpoint in {stage} (1 of 5 runs) was made for other " \
           "content: the runs differ" in err
    # the same scenario, but the FMU's bytes changed (its zip comment): refused, named
    write(tmp_path, "s.yaml", text)
    with zipfile.ZipFile(fm["HalfCar"], "a") as z:
        z.comment = b"rebuilt"
    assert main(run + ["--resume"]) == 2
    err = capsys.readouterr().err
    assert f"{fm['HalfCar']} changed (sha256" in err and "the runs differ" not in err
    assert {p.name: p.read_bytes() for p in stage.rglob("*") if p.is_file()} == before
    assert not out.exists()
    # without --resume: a fresh start, saying what it discards
    assert main(run) == 1
    err = capsys.readouterr().err
    assert "discarding the checkpoint of an earlier run" in err and "(1 of 5 runs;" in err
    assert len(_points(out)) == 5 and _siblings(out) == []


def test_every_run_failed_writes_nothing(tmp_path, fmus, capsys):
    s = write(tmp_path, "s.yaml", _sweep_yaml(fmus, gains=[1.0e12] * 5))
    out = tmp_path / "out"
    out.mkdir()
    (out / "metrics.json").write_text("{}\n")
    assert main(["run", str(s), "--out", str(out), "--jobs", "2", "-q", "--no-plots"]) == 1
    err = capsys.readouterr().err
    assert "simulation failed: instance 'ctrl' (case default@0)" in err and "FMU log" in err
    assert "failed runs (5 of 5" in err and err.count(FMU_MESSAGE) == 1 + 5
    assert f"every run failed: nothing was written; {out} is unchanged" in err
    assert [p.name for p in out.iterdir()] == ["metrics.json"] and _siblings(out) == []


def test_a_failed_case_keeps_the_other_cases(tmp_path, fmus, capsys):
    s = write(tmp_path, "s.yaml", halfcar_yaml(fmus, """\
        cases:
          good: {}
          bad: {parameters: {ctrl: {"K[1,1]": 1.0e12}}}
        """, EXPERIMENT))
    alone = write(tmp_path, "alone.yaml", halfcar_yaml(fmus, "", EXPERIMENT))
    _, plans = validate(alone)
    ((ref, (t, v)),) = run_many(plans, jobs=1, progress=False, keep_series=True)
    out = tmp_path / "out"
    assert main(["run", str(s), "--out", str(out)]) == 1
    meta = json.loads((out / "metrics.json").read_text())
    assert meta["cases"]["good"]["metrics"] == ref
    assert meta["cases"]["bad"]["error"]["function"] == "fmi2GetReal"
    assert FMU_MESSAGE in meta["failed_runs"][0]["error"]
    assert sorted(p.name for p in out.iterdir()) == ["good.csv", "metrics.json",
                                                    "time_histories.png"]
    rows = (out / "good.csv").read_text().splitlines()
    assert len(rows) == len(t) + 1 and float(rows[-1].split(",")[1]) == v[-1, 0]
    cap = capsys.readouterr()
    assert "failed runs (1 of 2" in cap.err and "bad: instance 'ctrl'" in cap.err


def test_a_dying_worker_fails_only_its_run(tmp_path, fmus, reference):
    # SIGKILL to a busy pool worker (as the out-of-memory killer would): its run fails with
    # that cause, a new worker takes the remaining runs, the others' results are exact
    scen, plans = validate(write(tmp_path, "s.yaml", _sweep_yaml(fmus, gains=[0.0] * 5)))
    allp = sweep_plans(scen, plans[0]) * 2
    killed = []

    def on_result(i, entry):
        if not killed:
            me = os.getpid()
            kids = [int(p.name) for p in Path("/proc").iterdir() if p.name.isdigit()
                    and _ppid(p) == me]
            os.kill(kids[0], signal.SIGKILL)
            killed.append(kids[0])

    res = run_many(allp, jobs=2, progress=False, fail_fast=False, on_result=on_result)
    failed = [r for r in res if isinstance(r, RunFailure)]
    assert len(failed) <= 1 and len(res) == 10
    for r in failed:
        assert f"worker process {killed[0]} died (killed by signal SIGKILL)" in r.message
    for k, r in enumerate(res):
        if not isinstance(r, RunFailure) and k % 5 in reference:
            assert r[0] == reference[k % 5]
    assert not [p for p in Path("/proc").iterdir() if p.name.isdigit()
                and _ppid(p) == os.getpid()]          # every worker reaped


def _ppid(proc: Path) -> int:
    try:
        stat = (proc / "stat").read_text()
    except OSError:
        return -1
    return int(stat[stat.rindex(")") + 2:].split()[1])


# --------------------------------------------------------------------------- the folder itself
def _fill(d: Path, files: dict):
    d.mkdir(parents=True, exist_ok=True)
    for k, b in files.items():
        (d / k).write_text(b)


def _read(d: Path) -> dict:
    return {p.name: p.read_text() for p in d.iterdir()}


@pytest.mark.parametrize("exchange", [True, False])
def test_commit_replaces_the_whole_folder(tmp_path, monkeypatch, exchange):
    if not exchange:            # a system or file system without renameat2(RENAME_EXCHANGE)
        monkeypatch.setattr(outfolder, "_exchange", lambda a, b: False)
    out = tmp_path / "out"
    _fill(out, {"metrics.json": "old", "a.csv": "old a"})
    with OutputFolder(out) as f:
        _fill(f.dir, {"metrics.json": "new", "b.csv": "new b"})
        assert _read(out) == {"metrics.json": "old", "a.csv": "old a"}
        f.commit()
    assert _read(out) == {"metrics.json": "new", "b.csv": "new b"}
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]


def test_an_error_inside_leaves_the_previous_folder(tmp_path):
    out = tmp_path / "out"
    _fill(out, {"metrics.json": "old"})
    with pytest.raises(RuntimeError):
        with OutputFolder(out) as f:
            _fill(f.dir, {"metrics.json": "half"})
            raise RuntimeError("boom")
    assert _read(out) == {"metrics.json": "old"}
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]


def test_a_kill_between_the_fallback_renames_is_undone(tmp_path):
    # what the fallback swap leaves when killed between its two renames
    out = tmp_path / "out"
    _fill(tmp_path / ".out.old", {"metrics.json": "previous"})
    _fill(tmp_path / ".out.partial", {"metrics.json": "new, never committed"})
    with OutputFolder(out):
        assert _read(out) == {"metrics.json": "previous"}
    assert _read(out) == {"metrics.json": "previous"}
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]


def test_only_a_results_folder_is_replaced(tmp_path):
    docs = tmp_path / "docs"
    _fill(docs, {"thesis.tex": "years of work"})
    with pytest.raises(ScenarioError, match="is not a results folder .no metrics.json. and "
                                            "not empty: refusing to replace"):
        OutputFolder(docs).__enter__()
    (tmp_path / "file").write_text("x")
    with pytest.raises(ScenarioError, match="exists and is not a folder"):
        OutputFolder(tmp_path / "file").__enter__()
    assert _read(docs) == {"thesis.tex": "years of work"}
    assert sorted(p.name for p in tmp_path.iterdir()) == ["docs", "file"]


def test_a_symlinked_results_folder_keeps_its_link(tmp_path):
    target = tmp_path / "disk" / "res"
    _fill(target, {"metrics.json": "old"})
    link = tmp_path / "res"
    link.symlink_to(target)
    with OutputFolder(link) as f:
        _fill(f.dir, {"metrics.json": "new"})
        f.commit()
    assert link.is_symlink() and _read(target) == {"metrics.json": "new"}


def test_a_second_run_into_the_folder_is_refused(tmp_path):
    out = tmp_path / "out"
    with OutputFolder(out):
        with pytest.raises(ScenarioError, match=f"another run .pid {os.getpid()}. is writing "
                                                "these results now"):
            OutputFolder(out).__enter__()
        assert (tmp_path / ".out.lock").exists()
    assert not (tmp_path / ".out.lock").exists()
    with OutputFolder(out):           # free again
        pass


def test_a_torn_checkpoint_line_loses_only_itself(tmp_path, fmus):
    scen, plans = validate(write(tmp_path, "s.yaml", _sweep_yaml(fmus)))
    key = outfolder.run_key(sweep_plans(scen, plans[0]), {})
    out = tmp_path / "out"
    with pytest.raises(KeyboardInterrupt):
        with OutputFolder(out, key=key) as f:
            f.record(0, {"x": {"peak_abs": 1.0}})
            f.record(3, {"x": {"peak_abs": float("nan")}})
            raise KeyboardInterrupt
    with open(tmp_path / ".out.partial" / outfolder.JOURNAL, "a") as j:
        j.write('{"i": 4, "metr')                  # a crash in the middle of a line
    with OutputFolder(out, key=key, resume=True) as f:
        assert sorted(f.done) == [0, 3] and f.done[0] == {"x": {"peak_abs": 1.0}}
        f.record(4, {"x": {"peak_abs": 2.0}})
    with OutputFolder(out, key=key, resume=True) as f:
        assert sorted(f.done) == [0, 3, 4]


def test_ctrl_c_stops_a_long_compiled_run_at_once(tmp_path, fmus):
    # 2e8 macro steps (about a minute in the compiled loop): the signal handler cannot run
    # while the loop holds the main thread; the interrupt watcher stops the loop instead
    import threading
    import time

    from orchestrator import interrupt, master
    from orchestrator.size import Budget
    # (recording every 1e7-th point, as the run below does: the memory estimate fits)
    _, plans = validate(write(tmp_path, "long.yaml", halfcar_yaml(
        fmus, "", "{start: 0.0, stop: 20000.0, step: 1.0e-4}")), budget=Budget(record_every=10**7))
    with interrupt.handled():
        threading.Timer(0.2, os.kill, (os.getpid(), signal.SIGINT)).start()
        t0 = time.perf_counter()
        with pytest.raises(interrupt.Interrupted):
            master.run(plans[0], loop="c", record_every=10 ** 7)
        waited = time.perf_counter() - t0
    assert waited < 10.0, waited
    # the FMUs were freed and the flag cleared: the next run is a normal one
    _, short = validate(write(tmp_path, "short.yaml", halfcar_yaml(fmus, "", EXPERIMENT)))
    assert master.run(short[0], loop="c").values.shape == (3001, 3)


@pytest.mark.parametrize("jobs", [1, 2])
def test_worker_formatted_csv_is_savetxt_of_the_series(tmp_path, fmus, jobs):
    """``series_csv``: the text a worker formats for the time-series CSV is numpy.savetxt's
    of the series it returns (header ``time,<record names>``), decimated, failures included."""
    import io

    import numpy as np
    scen, plans = validate(write(tmp_path, "s.yaml", _sweep_yaml(fmus)))
    (plan,) = plans
    allp = sweep_plans(scen, plan)
    out = run_many(allp, jobs=jobs, progress=False, fail_fast=False, decimate=7,
                   series_csv=True)
    for k, (p, e) in enumerate(zip(allp, out)):
        if k in FAILING:
            assert isinstance(e, RunFailure)
            continue
        _, (t, v, text) = e
        assert len(t) == (3000 // 7) + 1        # 0.3 s at 1e-4 s, every 7th point
        buf = io.StringIO()
        buf.write(",".join(["time", *p.record_names]) + "\n")
        np.savetxt(buf, np.column_stack([t, v]), delimiter=",", fmt="%.17g")
        assert text == buf.getvalue()


def test_scenario_output_sweep_timeseries_writes_the_csvs(tmp_path, fmus):
    """``output: {sweep_timeseries: true, decimate: 5}`` in the scenario does what
    ``--timeseries --decimate 5`` does (docs/scenario-format.md, ``output``)."""
    gains = [0.0] * len(SPEEDS)
    out = tmp_path / "res"
    text = _sweep_yaml(fmus, gains) + (f"output: {{dir: {out}, sweep_timeseries: true, "
                                       "decimate: 5}\n")
    assert main(["run", str(write(tmp_path, "ts.yaml", text)), "--quiet", "--no-plots"]) == 0
    csvs = sorted((out / "timeseries").glob("*.csv"))
    assert len(csvs) == len(SPEEDS), csvs
    rows = csvs[0].read_text().splitlines()
    assert rows[0].startswith("time,") and len(rows) == 1 + 3000 // 5 + 1
    assert [float(r.split(",")[0]) for r in rows[1:3]] == [0.0, 5e-4]
