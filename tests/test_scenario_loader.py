"""Hostile scenario input (issue 12): every class of bad input gets the promised answer.

Exit code 2, no traceback, the file and the key path named, nothing written: bytes that are not
UTF-8, YAML that would exhaust memory or the stack, sizes that cannot fit, FMUs that are not
what they claim, paths and names that escape, errors buried under their consequences, Ctrl-C
while validating. The expected lines, columns and size estimates are computed here from the
corpus itself (byte offsets, the 9^k expansion of an alias chain, rows x columns x 8 bytes),
not taken from the loader's output.
"""
from __future__ import annotations

import ast
import shutil
import signal
import subprocess
import sys
import textwrap
import time
import zipfile
from pathlib import Path

import pytest

from orch_helpers import halfcar_yaml, write
from orchestrator.cli import main

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def fmus(fmu_path):
    return {b: fmu_path(b) for b in ("Road", "HalfCar", "Controller")}


def answer(capsys, *argv):
    """Run the CLI in this process: (exit code, stderr). A traceback would fail the test."""
    code = main(list(argv))
    err = capsys.readouterr().err
    assert "Traceback" not in err
    return code, err


def refused(capsys, tmp_path, scenario, *needles, command="run"):
    """``scenario`` is bad input: exit 2, its file and every needle in the message, no output."""
    out = tmp_path / "out"
    args = [command, str(scenario)] + (["--out", str(out), "--quiet"] if command == "run" else [])
    code, err = answer(capsys, *args)
    assert code == 2, err
    for n in needles:
        assert n in err, (n, err)
    assert not out.exists()
    return err


# ------------------------------------------------------------------------- encodings
def test_bytes_that_are_not_utf8(capsys, tmp_path, fmus):
    good = halfcar_yaml(fmus)
    # a Latin-1 e-acute in the description of the scenario itself, on its third line
    text = good.replace("name: t\n", "name: t\ndescription: caf\xe9\n").encode("latin-1")
    p = tmp_path / "latin1.yaml"
    p.write_bytes(text)
    pos = text.index(b"\xe9")
    line = text[:pos].count(b"\n") + 1
    col = pos - text.rfind(b"\n", 0, pos)
    refused(capsys, tmp_path, p, "latin1.yaml", "not UTF-8", "0xe9",
            f"line {line}, column {col}")
    # ... in a base it extends: the base is named, and the file that extends it
    (tmp_path / "base.yaml").write_bytes(good.encode() + b"description: \xff\xfe\n")
    child = write(tmp_path, "child.yaml", "extends: base.yaml\n")
    refused(capsys, tmp_path, child, "base.yaml", "0xff", "extended by", "child.yaml: extends")
    # UTF-16 (with its byte-order mark) is not UTF-8 either
    p16 = tmp_path / "utf16.yaml"
    p16.write_bytes(good.encode("utf-16"))
    refused(capsys, tmp_path, p16, "utf16.yaml", "not UTF-8", "line 1, column 1")


# ------------------------------------------------------------------------- YAML itself
def test_yaml_resource_exhaustion(capsys, tmp_path, fmus):
    # alias bomb: each level lists the previous one 9 times -> 9^9 = 387 420 489 strings
    levels = ["a0: &a0 [" + ", ".join(['"x"'] * 9) + "]"]
    levels += [f"a{k}: &a{k} [" + ", ".join([f"*a{k - 1}"] * 9) + "]" for k in range(1, 9)]
    assert 9 ** 9 > 1_000_000
    text = halfcar_yaml(fmus) + "bomb:\n" + "\n".join("  " + ln for ln in levels) + "\n"
    bomb = write(tmp_path, "bomb.yaml", text)
    refused(capsys, tmp_path, bomb, "bomb.yaml", "bomb.a", "expands to more than 1,000,000")
    # 1000-deep nesting, in flow and in block style
    deep = write(tmp_path, "deep.yaml", halfcar_yaml(fmus) + "description: " + "[" * 1000 +
                 "]" * 1000 + "\n")
    refused(capsys, tmp_path, deep, "deep.yaml", "description", "nested more than 64 levels")
    block = "".join(" " * k + f"k{k}:\n" for k in range(1000)) + " " * 1000 + "x: 1\n"
    deep2 = write(tmp_path, "deep2.yaml", halfcar_yaml(fmus) + "description:\n" +
                  textwrap.indent(block, "  "))
    refused(capsys, tmp_path, deep2, "deep2.yaml", "nested more than 64 levels")
    # integers too large for C: as written (2e20 > 2^63), and 1e20 given to an FMI Integer
    big = write(tmp_path, "big.yaml", halfcar_yaml(fmus).replace(
        "road: {profile: 1,", "road: {seed: 200000000000000000000, profile: 1,"))
    refused(capsys, tmp_path, big, "big.yaml", "parameters.road.seed",
            "200000000000000000000", "too large")
    huge = write(tmp_path, "huge.yaml", halfcar_yaml(fmus).replace(
        "road: {profile: 1,", "road: {seed: " + "9" * 5000 + ", profile: 1,"))
    refused(capsys, tmp_path, huge, "huge.yaml", "parameters.road.seed", "too large")
    for seed in ("1e20", str(2**31)):     # Road.seed is an FMI 2.0 Integer: 32 bits
        p = write(tmp_path, "s32.yaml", halfcar_yaml(fmus).replace(
            "road: {profile: 1,", f"road: {{seed: {seed}, profile: 1,"))
        refused(capsys, tmp_path, p, "s32.yaml", "parameters.road.seed", "32 bits")
    # a key written twice: an error naming both lines (YAML would keep the last silently)
    text = halfcar_yaml(fmus) + "experiment: {start: 0.0, stop: 0.02, step: 1.0e-4}\n"
    lines = text.splitlines()
    first = 1 + next(i for i, ln in enumerate(lines) if ln.startswith("experiment:"))
    second = len(lines)
    dup = write(tmp_path, "dup.yaml", text)
    refused(capsys, tmp_path, dup, "dup.yaml: experiment: duplicate key 'experiment'",
            f"first at line {first}", f"(line {second})")
    nested = write(tmp_path, "dup2.yaml", halfcar_yaml(fmus).replace(
        "road: {profile: 1,", "road: {profile: 1, profile: 2,"))
    refused(capsys, tmp_path, nested, "dup2.yaml: parameters.road.profile: duplicate key")


# ------------------------------------------------------------------------- sizes
def test_sizes_are_estimated_and_refused_with_the_estimate(capsys, tmp_path, fmus):
    # one run of (stop - start) / step macro steps, far over the 1e9 default
    for exp, steps in (("{start: 0, stop: 1.0e12, step: 1.0e-4}", 1e16),
                       ("{start: 0, stop: 0.01, step: 1.0e-300}", 1e298)):
        p = write(tmp_path, "steps.yaml", halfcar_yaml(fmus, experiment=exp))
        refused(capsys, tmp_path, p, "steps.yaml: experiment.stop", f"{steps:.3g} macro steps",
                "limit of 1e+09", "--size-limit steps=", command="validate")
    # sweeps of 1e6 and 1e12 points and a vary sweep of 1e9 samples: refused before the
    # points are listed or drawn
    for n in (10**6, 10**12):
        values = f"{{start: 1, stop: {n}, step: 1}}"
        p = write(tmp_path, "sw.yaml", halfcar_yaml(
            fmus, f"sweep: {{values: {values}, targets: [road.bump_height]}}\n"))
        refused(capsys, tmp_path, p, "sw.yaml: sweep.values", f"{n:,}" if n < 1e7 else f"{n:.3g}",
                "limit of 100,000 runs", "--size-limit runs=", command="validate")
    vary = "{body.m_s: {uniform: [0.9, 1.1], relative: true}}"
    p = write(tmp_path, "mc.yaml",
              halfcar_yaml(fmus, f"sweep: {{samples: 1000000000, vary: {vary}}}\n"))
    refused(capsys, tmp_path, p, "mc.yaml: sweep.samples", "1e+09 samples", command="validate")
    # the totals: 3 cases x 40 points = 120 runs against a lowered limit, raised again
    extra = ("cases: {a: {}, b: {}, c: {}}\n"
             "sweep: {values: {start: 0.01, stop: 0.4, step: 0.01}, targets: [road.bump_height]}\n")
    p = write(tmp_path, "tot.yaml", halfcar_yaml(fmus, extra))
    code, err = answer(capsys, "validate", str(p), "--size-limit", "runs=100")
    assert code == 2 and "3 case(s) x 40 sweep point(s) = 120 runs" in err and \
        "over the limit of 100 runs" in err, err
    code, err = answer(capsys, "validate", str(p), "--size-limit", "runs=120", "--quiet")
    assert code == 0, err
    # 120 runs x 100 steps = 12 000 macro steps
    code, err = answer(capsys, "validate", str(p), "--size-limit", "steps=11999")
    assert code == 2 and "= 12,000 macro steps, over the limit of 11,999" in err, err
    # memory: 101 rows x (3 recorded + time) columns x 8 bytes = 3232 bytes per run, times
    # the 1 case of the scenario without sweep
    p = write(tmp_path, "mem.yaml", halfcar_yaml(fmus))
    per_run = (round(0.01 / 1e-4) + 1) * (3 + 1) * 8
    code, err = answer(capsys, "validate", str(p), "--size-limit", f"memory={per_run - 1}")
    assert code == 2 and f"{per_run / 1024:.3g} KiB per run" in err and "record" in err, err
    assert answer(capsys, "validate", str(p), "--size-limit", f"memory={per_run}", "-q")[0] == 0
    # ... which --record-every 2 halves (51 rows), so that run fits
    code, err = answer(capsys, "run", str(p), "--size-limit", f"memory={per_run - 1}",
                       "--record-every", "2", "--out", str(tmp_path / "o"), "--quiet",
                       "--no-plots")
    assert code == 0, err
    # a bad option value is a usage error (argparse: exit 2), not a traceback
    with pytest.raises(SystemExit) as e:
        main(["validate", str(p), "--size-limit", "memory=lots"])
    assert e.value.code == 2 and "memory" in capsys.readouterr().err


# ------------------------------------------------------------------------- FMUs
def _fmu_without_binary(src: Path, dst: Path, junk: bytes | None) -> Path:
    with zipfile.ZipFile(src) as zi, zipfile.ZipFile(dst, "w") as zo:
        for item in zi.infolist():
            if item.filename.startswith("binaries/"):
                if junk is not None and item.filename.endswith((".so", ".dll", ".dylib")):
                    zo.writestr(item, junk)
                continue
            zo.writestr(item, zi.read(item))
    return dst


@pytest.mark.parametrize("junk, needle", [(None, "has no binary for this platform"),
                                          (b"\x7fELF not really", "binary cannot be used")])
def test_fmus_that_are_not_what_they_claim(capsys, tmp_path, fmus, junk, needle):
    bad = _fmu_without_binary(Path(fmus["Road"]), tmp_path / "Road.fmu", junk)
    p = write(tmp_path, "s.yaml", halfcar_yaml(fmus).replace(str(fmus["Road"]), bad.name))
    for command in ("validate", "run"):
        refused(capsys, tmp_path, p, "s.yaml: instances.road.fmu", needle, command=command)


def _fmu_with(src: Path, dst: Path, extra: dict, md_pad: int = 0) -> Path:
    """A copy of ``src`` with ``extra`` files ({name: bytes}) and a model description padded
    with ``md_pad`` spaces (zeros and spaces deflate about 1000:1: a "zip bomb")."""
    with zipfile.ZipFile(src) as zi, zipfile.ZipFile(dst, "w", zipfile.ZIP_DEFLATED) as zo:
        for item in zi.infolist():
            data = zi.read(item)
            if item.filename == "modelDescription.xml" and md_pad:
                head, sep, rest = data.partition(b"?>")
                data = head + sep + b"\n<!--" + b" " * md_pad + b"-->" + rest
            zo.writestr(item.filename, data)
        for name, data in extra.items():
            zo.writestr(name, data)
    return dst


def _unpacked(fmu: Path) -> int:
    with zipfile.ZipFile(fmu) as z:
        return sum(i.file_size for i in z.infolist())


def test_fmus_too_large_to_unpack(capsys, tmp_path, fmus, monkeypatch):
    road = Path(fmus["Road"])
    # unpacked size: the default limit is 2 GiB; a limit just below this FMU's own size stands
    # for it (the message and the path through the loader are the same, without writing GBs)
    bomb = _fmu_with(road, tmp_path / "Bomb.fmu", {"resources/zeros.bin": bytes(8 * 2**20)})
    total = _unpacked(bomb)
    assert bomb.stat().st_size < total / 20          # a bomb: mostly zeros
    p = write(tmp_path, "s.yaml", halfcar_yaml(fmus).replace(str(road), bomb.name))
    for command in ("validate", "run"):
        out = tmp_path / "out"
        code, err = answer(capsys, command, str(p), "--size-limit", f"fmu={total - 1}",
                           *(["--out", str(out), "--quiet"] if command == "run" else []))
        assert code == 2 and not out.exists(), err
        assert (f"s.yaml: instances.road.fmu: 'Bomb.fmu' unpacks to {total / 2**20:.3g} MiB "
                f"(") in err and "--size-limit fmu=SIZE" in err, err
    assert answer(capsys, "validate", str(p), "--size-limit", f"fmu={total}", "-q")[0] == 0
    assert answer(capsys, "validate", str(p), "-q")[0] == 0      # within the default 2 GiB
    # the default limit itself: an entry whose directory declares 3 GiB (a forged directory
    # record: nothing is unpacked to find out)
    forged = _fmu_with(road, tmp_path / "Forged.fmu", {"resources/big.bin": b"\0" * 16})
    data = bytearray(forged.read_bytes())
    rec = data.rindex(b"PK\x01\x02", 0, data.index(b"resources/big.bin", data.index(b"PK\x01\x02")))
    data[rec + 24:rec + 28] = (3 * 2**30).to_bytes(4, "little")     # uncompressed size
    forged.write_bytes(bytes(data))
    with zipfile.ZipFile(forged) as z:
        assert z.getinfo("resources/big.bin").file_size == 3 * 2**30
    f = write(tmp_path, "f.yaml", halfcar_yaml(fmus).replace(str(road), forged.name))
    refused(capsys, tmp_path, f, "f.yaml: instances.road.fmu", "'Forged.fmu' unpacks to 3 GiB",
            "over the limit of 2 GiB for an FMU", "--size-limit fmu=SIZE")
    # the same FMU swapped in by a case: named at the case's key
    q = write(tmp_path, "c.yaml", halfcar_yaml(fmus) + f"cases: {{a: {{instances: {{road: "
              f"{{fmu: {bomb.name}}}}}}}}}\n")
    code, err = answer(capsys, "validate", str(q), "--size-limit", f"fmu={total - 1}")
    assert code == 2 and "c.yaml: cases.a.instances.road.fmu: 'Bomb.fmu' unpacks" in err, err
    # the .fmu file itself larger than the limit
    code, err = answer(capsys, "validate", str(p), "--size-limit",
                       f"fmu={bomb.stat().st_size - 1}")
    assert code == 2 and f"'Bomb.fmu' is " in err, err
    # a model description over its own limit (128 MiB; lowered here), and more files than
    # an FMU may hold (100 000; lowered here): refused from the zip directory, before parsing
    from orchestrator import size
    padded = _fmu_with(road, tmp_path / "Pad.fmu", {}, md_pad=200_000)   # the largest here
    with zipfile.ZipFile(padded) as z:
        md = z.getinfo("modelDescription.xml").file_size
    monkeypatch.setattr(size, "MAX_MODEL_DESCRIPTION", md - 1)
    p = write(tmp_path, "m.yaml", halfcar_yaml(fmus).replace(str(road), padded.name))
    refused(capsys, tmp_path, p, "m.yaml: instances.road.fmu",
            "the modelDescription.xml of 'Pad.fmu' unpacks to", "for a model description",
            command="validate")
    monkeypatch.setattr(size, "MAX_MODEL_DESCRIPTION", md)
    code, err = answer(capsys, "validate", str(p), "-q")
    assert code == 0, err
    with zipfile.ZipFile(road) as z:
        n = len(z.infolist())
    monkeypatch.setattr(size, "MAX_FMU_FILES", n - 1)
    p = write(tmp_path, "n.yaml", halfcar_yaml(fmus))
    refused(capsys, tmp_path, p, "n.yaml: instances.road.fmu", f"holds {n} files",
            "files for an FMU", command="validate")


# ------------------------------------------------------------------------- paths, names
def test_paths_and_names_that_escape(capsys, tmp_path, fmus, monkeypatch):
    passwd = tmp_path / "passwd"
    passwd.write_text("root:x:0:0:root:/root:/bin/bash\n")
    for target in (str(passwd), "/etc/passwd"):
        p = write(tmp_path, "ext.yaml", f"extends: {target}\n")
        refused(capsys, tmp_path, p, "ext.yaml: extends:", "not a scenario file",
                command="validate")
    # name '..' would put results/<name> into the working directory
    monkeypatch.chdir(tmp_path)
    before = sorted(x.name for x in tmp_path.iterdir())
    p = write(tmp_path, "dots.yaml", halfcar_yaml(fmus).replace("name: t", "name: '..'"))
    code, err = answer(capsys, "run", str(p), "--quiet")
    assert code == 2 and "dots.yaml: name: '..' is not a name" in err, err
    assert sorted(x.name for x in tmp_path.iterdir()) == sorted(before + ["dots.yaml"])
    # --out that is an existing file: refused before any run, the file untouched
    p = write(tmp_path, "ok.yaml", halfcar_yaml(fmus))
    blocker = tmp_path / "blocker"
    blocker.write_text("keep me")
    for out in (blocker, blocker / "sub"):
        code, err = answer(capsys, "run", str(p), "--out", str(out), "--quiet")
        assert code == 2 and err.startswith("1 problem found") and "--out: " in err, err
        assert blocker.read_text() == "keep me"
    # run --out gets the checks validate applies to output.dir: not the working directory,
    # nor a folder holding the scenario or its FMUs
    code, err = answer(capsys, "run", str(p), "--out", ".", "--quiet")
    assert code == 2 and "would contain the working directory" in err, err
    q = write(tmp_path, "od.yaml", halfcar_yaml(fmus, f"output: {{dir: {tmp_path}}}\n"))
    code, err = answer(capsys, "validate", str(q))
    assert code == 2 and "od.yaml: output.dir: results folder" in err, err
    code, err = answer(capsys, "run", str(p), "--out", str(Path(fmus["Road"]).parent), "-q")
    assert code == 2 and "Road.fmu" in err, err
    # an FMU path that is a symbolic-link loop, a gains file name longer than the system allows
    (tmp_path / "loop.fmu").symlink_to("loop.fmu")
    q = write(tmp_path, "loop.yaml", halfcar_yaml(fmus).replace(str(fmus["Road"]), "loop.fmu")
              + "cases: {a: {parameters: {ctrl: {gains: " + "g" * 300 + ".json}}}}\n")
    code, err = answer(capsys, "validate", str(q))
    assert code == 2 and "instances.road.fmu: FMU file 'loop.fmu' not found" in err, err
    assert "cases.a.parameters.ctrl.gains: gains file" in err, err


# ------------------------------------------------------------------------- buried errors
def test_cause_first_then_consequences(capsys, tmp_path, fmus):
    base = halfcar_yaml(fmus, "plots: {time_histories: [body.z_s_ddot, body.travel_front]}\n")
    write(tmp_path, "base.yaml", base)
    child = write(tmp_path, "child.yaml", "extends: base.yaml\nrecord: [body.z_s_dddot]\n")
    code, err = answer(capsys, "validate", str(child))
    lines = [ln.strip() for ln in err.splitlines()[1:]]
    assert code == 2 and len(lines) == 3, err
    assert "child.yaml: record[0]: 'body.z_s_dddot'" in lines[0], lines
    assert all("plotted but not recorded" in ln and "written in" in ln for ln in lines[1:]), lines


# ------------------------------------------------------------------------- Ctrl-C
# python -m orchestrator validate FILE, after a handshake once the interpreter has started (a
# SIGINT during Python's own start-up or runpy, before any project code, is Python's business)
_READY = ("import sys; sys.argv = ['orchestrator', 'validate', sys.argv[1]]; import orchestrator; "
          "print('ready', flush=True); import orchestrator.__main__")


def test_ctrl_c_while_validating(tmp_path, fmus):
    """SIGINT at several moments of a validation that takes about a second: no traceback."""
    sweep = "{values: {start: 0.001, stop: 30, step: 0.001}, targets: [road.bump_height]}"
    p = write(tmp_path, "slow.yaml", halfcar_yaml(fmus, f"sweep: {sweep}\n"))
    delays = (0.02, 0.1, 0.3, 0.6, 1.0)
    procs = [subprocess.Popen([sys.executable, "-c", _READY, str(p)], cwd=ROOT, text=True,
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE) for _ in delays]
    for proc, d in zip(procs, delays):
        assert proc.stdout.readline().strip() == "ready"
        time.sleep(d)
        proc.send_signal(signal.SIGINT)
    for proc in procs:
        out, err = proc.communicate(timeout=120)
        assert "Traceback" not in err, err
        assert proc.returncode in (0, 130), (proc.returncode, err)
        if proc.returncode == 130:
            assert "interrupted" in err and "nothing was written" in err, err
    assert any(proc.returncode == 130 for proc in procs)


def test_ctrl_c_inside_a_c_extension_import(monkeypatch, capsys, tmp_path):
    """SIGINT while numpy imports its C parts surfaces as an ImportError caused by the
    interrupt (seen in the drill above at load 5): an interrupt, not a traceback."""
    from orchestrator import cli, interrupt

    def importing_numpy(args):
        try:
            raise interrupt.Interrupted(signal.SIGINT)
        except KeyboardInterrupt as k:
            raise ImportError("PyCapsule_Import could not import module \"datetime\"") from k

    monkeypatch.setattr(cli, "_main", importing_numpy)
    assert main(["validate", str(tmp_path / "any.yaml")]) == 130
    assert "interrupted (SIGINT); nothing was written" in capsys.readouterr().err

    def swallowed(args):
        # the same where the extension swallows the interrupt and raises an ImportError of
        # its own (numpy's PyCapsule_Import: no cause, no context; seen in a full-suite run)
        try:
            interrupt._handler(signal.SIGINT, None)
        except KeyboardInterrupt:
            pass
        raise ImportError("PyCapsule_Import could not import module \"datetime\"")
    monkeypatch.setattr(cli, "_main", swallowed)
    assert main(["validate", str(tmp_path / "any.yaml")]) == 130
    assert "interrupted (SIGINT); nothing was written" in capsys.readouterr().err

    def broken_install(args):       # an ImportError of its own stays an error (in a new
        # command: the interrupt of the previous one is forgotten)
        raise ImportError("no module named numpy")
    monkeypatch.setattr(cli, "_main", broken_install)
    with pytest.raises(ImportError):
        main(["validate", str(tmp_path / "any.yaml")])


# ------------------------------------------------------------------------- structure
def test_orchestrator_imports_have_no_cycle():
    """The scenario -> limits -> plan -> scenario cycle is gone, and no other (lazy imports too)."""
    graph = {}
    for f in (ROOT / "orchestrator").glob("*.py"):
        deps = set()
        for n in ast.walk(ast.parse(f.read_text())):
            if isinstance(n, ast.ImportFrom) and n.level == 1:
                deps |= {n.module.split(".")[0]} if n.module else {a.name for a in n.names}
        graph[f.stem] = deps
    state: dict = {}

    def visit(m, stack):
        assert state.get(m) != 1, " -> ".join(stack[stack.index(m):] + [m])
        if state.get(m) == 2:
            return
        state[m] = 1
        for d in graph.get(m, ()):
            visit(d, stack + [m])
        state[m] = 2

    for m in graph:
        visit(m, [])
    assert "plan" not in graph["limits"] and "plan" not in graph["scenario"]
