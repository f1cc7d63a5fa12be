"""Build and run the libFuzzer harness of every FMU (``tests/fuzz/fmu_fuzz.c``).

::

    python tests/fuzz/fuzz.py run [--seconds 12] [BLOCK ...]   # build, replay, fuzz each FMU
    python tests/fuzz/fuzz.py replay [BLOCK ...]               # only the regression corpus

For each block the harness is compiled with the FMU's own ``sources/`` (from ``fmus/<Block>.fmu``,
rebuilt first if out of date) by ``clang-14 -fsanitize=fuzzer,address,undefined`` into
``build/fuzz/<Block>/fuzz`` (recompiled only when a source or a flag changed). ``replay`` runs it
once over every file of ``tests/fuzz/corpus/<Block>/`` (the inputs that once broke the FMU, kept
as regression tests, plus a few seeds). ``run`` then fuzzes for ``--seconds`` with
``build/fuzz/<Block>/corpus/`` as the growing working corpus (kept between runs) and the
regression corpus as read-only seeds; a crash, sanitizer report, contract violation, leak or
slow input writes its reproducer to ``build/fuzz/<Block>/artifacts/`` and fails the run.

Prints one line per block: executions, coverage, corpus size, result. Exit status 0 if every
block passed, 1 if any failed, 2 if clang-14 or its libFuzzer runtime is missing.
"""
from __future__ import annotations

import argparse
import hashlib
import os
import re
import shutil
import subprocess
import sys
import zipfile
from dataclasses import dataclass
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
HARNESS = HERE / "fmu_fuzz.c"
CORPUS = HERE / "corpus"
BUILD = ROOT / "build" / "fuzz"
CLANG = "clang-14"
CFLAGS = ("-std=gnu99", "-g", "-O1", "-fsanitize=fuzzer,address,undefined", "-fno-sanitize-recover=undefined",
          "-Wall", "-Wextra", "-Werror")
#: libFuzzer options of every run: 10 s per input at most, 2 GB, inputs up to 4 kB
RUN_FLAGS = ("-timeout=10", "-rss_limit_mb=2048", "-max_len=4096", "-print_final_stats=1")
#: sanitizer settings: stop at the first error, report leaks
ENV = {"ASAN_OPTIONS": "abort_on_error=1:detect_leaks=1:allocator_may_return_null=1",
       "UBSAN_OPTIONS": "halt_on_error=1:print_stacktrace=1"}


class MissingTool(RuntimeError):
    """clang-14 or the libFuzzer runtime (Debian libclang-rt-14-dev) is not installed."""


@dataclass
class Result:
    block: str
    ok: bool
    executions: int
    coverage: int
    corpus: int
    seconds: float
    artifact: str
    output: str

    def line(self) -> str:
        what = "ok" if self.ok else f"FAILED ({self.artifact or 'see output'})"
        return (f"{self.block}: {self.executions} executions in {self.seconds:.0f} s, coverage {self.coverage} "
                f"edges, corpus {self.corpus} inputs: {what}")


def blocks() -> list:
    sys.path.insert(0, str(ROOT))
    from models import build
    return build.available_blocks()


def _fmu(block: str) -> Path:
    sys.path.insert(0, str(ROOT))
    from models import build
    return build.build_fmu(block, out_dir=ROOT / "fmus")


def build_harness(block: str) -> Path:
    """Compile the harness of ``block``; returns the executable (cached by content hash)."""
    if shutil.which(CLANG) is None:
        raise MissingTool(f"{CLANG} not found: install clang-14 and libclang-rt-14-dev (.ci/run does)")
    out = BUILD / block
    src = out / "sources"
    fmu = _fmu(block)
    with zipfile.ZipFile(fmu) as z:
        files = {n[len("sources/"):]: z.read(n) for n in z.namelist() if n.startswith("sources/") and not n.endswith("/")}
    h = hashlib.sha256(HARNESS.read_bytes() + repr(CFLAGS).encode())
    for n in sorted(files):
        h.update(n.encode() + files[n])
    exe, stamp = out / "fuzz", out / "fuzz.sha256"
    if exe.exists() and stamp.exists() and stamp.read_text() == h.hexdigest():
        return exe
    shutil.rmtree(src, ignore_errors=True)
    src.mkdir(parents=True)
    for n, data in files.items():
        (src / n).write_bytes(data)
    cmd = [CLANG, *CFLAGS, f"-I{src}", "-o", str(exe), str(HARNESS),
           *sorted(str(src / n) for n in files if n.endswith(".c")), "-lm"]
    r = subprocess.run(cmd, capture_output=True, text=True)
    if r.returncode != 0:
        if "libclang_rt.fuzzer" in r.stderr or "cannot find" in r.stderr:
            raise MissingTool(f"the libFuzzer runtime is missing (Debian: libclang-rt-14-dev):\n{r.stderr}")
        raise RuntimeError(f"{' '.join(cmd)}\n{r.stderr}")
    stamp.write_text(h.hexdigest())
    return exe


#: starting programs for an empty working corpus (the byte code of fmu_fuzz.c: a variant byte,
#: then per operation its number and arguments): a normal run with steps, getters and a state
#: round trip; a parameter change before initialization; steps of extreme sizes
SEEDS = {
    "seed-run": bytes([0, 3, 6, 1, 0, 1, 0, 2, 14, 0, 1, 0, 0, 14, 0, 1, 1, 0, 10, 3, 1, 1, 2, 3, 17, 0,
                       20, 0, 1, 21, 0, 0, 1, 14, 0, 1, 2, 0, 11, 3, 1, 1, 2, 3, 12, 2, 1, 1, 2, 18, 0,
                       14, 0, 1, 0, 0, 22, 1, 0, 2, 4, 5]),
    "seed-parameters": bytes([0, 7, 2, 1, 1, 3, 0, 4, 2, 2, 1, 0, 6, 0, 1, 6, 1, 1, 5, 0, 3, 14, 0, 1, 6, 0,
                              10, 3, 1, 1, 2, 3, 4, 13, 1, 1, 1]),
    "seed-extreme-steps": bytes([0, 3, 14, 0, 1, 4, 0, 14, 0, 1, 4, 0, 10, 3, 1, 1, 2, 3, 14, 0, 1, 3, 0,
                                 14, 3, 0, 9, 1, 10, 3, 1, 5, 6, 7]),
    # Reals 1-3 (parameters) at 1e300 before initialization, the last known Reals at DBL_MAX after
    "seed-extreme-values": bytes([0, 6, 3, 1, 1, 12, 0, 0, 1, 0, 2, 12, 0, 0, 1, 0, 3, 12, 0, 0, 1, 0, 3,
                                  6, 3, 1, 17, 10, 0, 0, 1, 0, 18, 10, 0, 0, 1, 0, 19, 10, 0, 0, 1, 0,
                                  14, 0, 1, 0, 0, 14, 0, 1, 1, 0]),
    # the contact options (first Integer and first Boolean parameter = 1: HalfCar tyre_contact,
    # bump_stops), then Real inputs 22 and 23 of the known list at 1e6 (HalfCar F_act_*), steps
    # of 1 ms, the forces off, more steps: wheel lift-off and bump-stop events inside steps
    "seed-contact": bytes([0, 7, 1, 1, 2, 0, 0, 1, 1, 0, 8, 1, 1, 1, 0, 0, 1, 1, 0, 3,
                           6, 2, 1, 22, 14, 0, 0, 1, 0, 23, 14, 0, 0, 1, 0] + [14, 0, 1, 0, 0] * 12 +
                          [6, 2, 1, 22, 0, 0, 0, 1, 0, 23, 0, 0, 0, 1, 0] + [14, 0, 1, 0, 0] * 12 +
                          [10, 3, 1, 30, 31, 32]),
}


def _stat(output: str, name: str) -> int:
    m = re.findall(rf"stat::{name}:\s+(\d+)", output)
    return int(m[-1]) if m else 0


def replay(block: str, exe: Path) -> Result:
    """Run the harness once over every regression-corpus file of ``block``."""
    files = sorted(p for p in (CORPUS / block).glob("*") if p.is_file())
    if not files:        # (without file arguments libFuzzer would start fuzzing)
        return Result(block, True, 0, 0, 0, 0.0, "", "")
    env = dict(os.environ, **ENV)
    r = subprocess.run([str(exe), *RUN_FLAGS, *map(str, files)], capture_output=True, text=True, env=env,
                       timeout=600)
    return Result(block, r.returncode == 0, len(files), 0, len(files), 0.0, "", r.stdout + r.stderr)


def build_all(todo, jobs: int = 2) -> dict:
    """``{block: executable}``, compiled ``jobs`` at a time (raises MissingTool/RuntimeError)."""
    from concurrent.futures import ThreadPoolExecutor
    for b in todo:
        _fmu(b)                      # the FMU builds first, one at a time (they share build/)
    with ThreadPoolExecutor(max_workers=jobs) as ex:
        return dict(zip(todo, ex.map(build_harness, todo)))


def fuzz(block: str, exe: Path, seconds: int, work: Path | None = None) -> Result:
    """Fuzz ``block`` for ``seconds``; the working corpus grows in ``work`` (default
    build/fuzz/<block>/corpus, kept between runs)."""
    work = Path(work) if work else BUILD / block / "corpus"
    art = BUILD / block / "artifacts"
    work.mkdir(parents=True, exist_ok=True)
    art.mkdir(parents=True, exist_ok=True)
    seeds = CORPUS / block
    seeds.mkdir(parents=True, exist_ok=True)
    for name, data in SEEDS.items():            # (again if the corpus was reduced)
        if not (work / name).exists():
            (work / name).write_bytes(data)
    before = set(art.iterdir())
    env = dict(os.environ, **ENV)
    cmd = [str(exe), *RUN_FLAGS, f"-max_total_time={seconds}", f"-artifact_prefix={art}/", str(work), str(seeds)]
    r = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=seconds + 300)
    out = r.stdout + r.stderr
    new = sorted(set(art.iterdir()) - before)
    cov = re.findall(r"cov: (\d+)", out)
    return Result(block, r.returncode == 0 and not new, _stat(out, "number_of_executed_units"),
                  int(cov[-1]) if cov else 0, len(list(work.iterdir())), float(_stat(out, "total_time") or seconds),
                  ", ".join(str(p.relative_to(ROOT)) for p in new), out)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("command", choices=("run", "replay"))
    ap.add_argument("blocks", nargs="*", help="default: every block with a model.c")
    ap.add_argument("--seconds", type=int, default=12, help="fuzzing time per block (run)")
    a = ap.parse_intermixed_args(argv)
    todo = a.blocks or blocks()
    failed = False
    try:
        exes = build_all(todo)
    except MissingTool as e:
        print(f"fuzz.py: {e}", file=sys.stderr)
        return 2
    for b in todo:
        exe = exes[b]
        rp = replay(b, exe)
        print(f"{b}: regression corpus, {rp.executions} inputs replayed: {'ok' if rp.ok else 'FAILED'}", flush=True)
        if not rp.ok:
            print(rp.output[-6000:], file=sys.stderr)
            failed = True
            continue
        if a.command == "run":
            res = fuzz(b, exe, a.seconds)
            print(res.line(), flush=True)
            if not res.ok:
                print(res.output[-6000:], file=sys.stderr)
                failed = True
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
