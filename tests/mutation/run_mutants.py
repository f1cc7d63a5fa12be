"""Hand-written mutants: one-line patches applied one at a time to a copy of the repository.

    python tests/mutation/run_mutants.py [--set certificate|c|python|all] [--only ID ...] [--keep DIR]

Each mutant (``tests/mutation/mutants.py``) is an id, a file, the exact text of one line (without
its indentation) and its replacement, and the tests that should catch it. The repository is
copied to a temporary folder (``build/``, ``results/``, ``mutants/`` and caches left out; the
built ``fmus/`` and ``gains/`` copied), then for each mutant: the line is replaced, a C mutant's
block is rebuilt (``python -m models.build BLOCK --out fmus``; a mutant that does not compile is
reported ``invalid``), the tests run with ``nice -n 19 python -m pytest -x -q``, the line is
restored. ``killed``: the tests failed; ``survived``: they passed. One process at a time, lowest
priority (the machine is shared). Prints one line per mutant and a summary; the exit status is
the number of survivors (0: every mutant killed). docs/mutation.md lists the last run.
"""
from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
sys.path.insert(0, str(HERE))

from mutants import MUTANTS  # noqa: E402

_IGNORE = shutil.ignore_patterns("build", "results", "mutants", ".git", "__pycache__",
                                 ".pytest_cache", "*.egg-info", ".mutmut-cache", "html")


def _copy_repo(dst: Path):
    shutil.copytree(ROOT, dst, ignore=_IGNORE, symlinks=True, dirs_exist_ok=True)
    (dst / "build").mkdir(exist_ok=True)


def _apply(path: Path, old: str, new: str) -> str:
    """Replace the one line whose stripped text is ``old``; return the original file text."""
    text = path.read_text(encoding="utf-8")
    lines = text.split("\n")
    hits = [i for i, ln in enumerate(lines) if ln.strip() == old.strip()]
    if len(hits) != 1:
        raise SystemExit(f"{path}: line {old!r} found {len(hits)} times (expected once): "
                         "update tests/mutation/mutants.py")
    i = hits[0]
    indent = lines[i][:len(lines[i]) - len(lines[i].lstrip())]
    lines[i] = indent + new.strip()
    path.write_text("\n".join(lines), encoding="utf-8")
    return text


def _run(cmd, cwd, timeout):
    env = dict(os.environ, PYTHONDONTWRITEBYTECODE="1", OMP_NUM_THREADS="1",
               OPENBLAS_NUM_THREADS="1", MKL_NUM_THREADS="1")
    env.pop("PYTHONPATH", None)
    try:
        r = subprocess.run(["nice", "-n", "19", *cmd], cwd=cwd, env=env, capture_output=True,
                           text=True, timeout=timeout)
        return r.returncode, r.stdout + r.stderr
    except subprocess.TimeoutExpired:
        return None, "timeout"


def run(mutants, timeout=1800, keep=None):
    """Apply, test and restore each mutant; return ``[(mutant, verdict, seconds, note)]``."""
    tmp = Path(keep) if keep else Path(tempfile.mkdtemp(prefix="mutants-"))
    if keep and tmp.exists():
        shutil.rmtree(tmp)
    _copy_repo(tmp)
    out = []
    try:
        for m in mutants:
            path = tmp / m["file"]
            orig = _apply(path, m["old"], m["new"])
            t0 = time.perf_counter()
            note = ""
            try:
                verdict = None
                if m.get("block"):
                    rc, log = _run([sys.executable, "-m", "models.build", m["block"], "--out", "fmus"],
                                   tmp, timeout)
                    if rc != 0:
                        verdict, note = "invalid", log.strip().splitlines()[-1:] or ["build failed"]
                        note = note[0]
                if verdict is None:
                    rc, log = _run([sys.executable, "-m", "pytest", "-x", "-q", "-p", "no:cacheprovider",
                                    *m["tests"]], tmp, timeout)
                    if rc is None:
                        verdict, note = "killed", "timeout"
                    elif rc == 0:
                        verdict = "survived"
                    elif rc == 1:
                        verdict = "killed"
                        failed = [ln for ln in log.splitlines() if ln.startswith("FAILED")]
                        note = failed[0][7:].split(" - ")[0] if failed else ""
                    else:
                        verdict, note = "error", f"pytest exit {rc}: " + log.strip().splitlines()[-1]
            finally:
                path.write_text(orig, encoding="utf-8")
            dt = time.perf_counter() - t0
            out.append((m, verdict, dt, note))
            print(f"{m['id']:<28} {verdict:<9} {dt:7.1f} s  {note}", flush=True)
    finally:
        if not keep:
            shutil.rmtree(tmp, ignore_errors=True)
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python tests/mutation/run_mutants.py",
                                 description=__doc__.split("\n\n")[0])
    ap.add_argument("--set", default="all", help="certificate, c, python or all (default)")
    ap.add_argument("--only", nargs="*", help="mutant ids")
    ap.add_argument("--keep", help="work in this folder and keep it (default: a temporary one)")
    a = ap.parse_args(argv)
    sel = [m for m in MUTANTS if a.set == "all" or m["set"] == a.set]
    if a.only:
        sel = [m for m in sel if m["id"] in a.only]
    if not sel:
        print("no mutant selected", file=sys.stderr)
        return 2
    t0 = time.perf_counter()
    res = run(sel, keep=a.keep)
    n = {v: sum(1 for _, x, _, _ in res if x == v) for v in ("killed", "survived", "invalid", "error")}
    valid = n["killed"] + n["survived"]
    print(f"\n{len(res)} mutants: {n['killed']} killed, {n['survived']} survived, {n['invalid']} invalid, "
          f"{n['error']} errors; score {n['killed']}/{valid} "
          f"({100.0 * n['killed'] / max(valid, 1):.0f} %), {time.perf_counter() - t0:.0f} s")
    return n["survived"] + n["error"]


if __name__ == "__main__":
    sys.exit(main())
