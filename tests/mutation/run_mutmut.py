"""mutmut on orchestrator/ and synthesis/, scoped to where a wrong result is possible.

    python tests/mutation/run_mutmut.py [--patterns PATTERN ...] [--report FILE]

The configuration is ``[tool.mutmut]`` in pyproject.toml: the files (results, plan, master,
certificate, the two seeds' certificates and seed001_check), only the lines the selected unit-level
tests execute (``mutate_only_covered_lines``), and those tests. This script runs ``mutmut run``
with one worker at the lowest priority (``nice -n 19 mutmut run --max-children 1``) on the mutant
name patterns below (seed000.py and seed001.py: only their certificate functions; the synthesis
itself is tested by the slow design tests, outside this run), then prints the score and every
surviving mutant with its diff (``mutmut show``). docs/mutation.md records the last run.
Needs ``pip install -e ".[mutation]"`` (mutmut). Work folder: ``mutants/`` (git-ignored).
"""
from __future__ import annotations

import argparse
import re
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]

_S0 = ["certify", "lmi_checks", "closed_loop_checks", "bump_simulations", "bump_checks",
       "energy_checks", "_published_variables", "published_lmis", "solver_form_lmis",
       "simulate_sweep", "sweep_metrics"]
_S1 = ["certify", "lmi_check", "closed_loop_figures", "closed_loop_checks", "bump_figures",
       "bump_check", "band_peak", "_thm3_lmis", "_cov_residual"]

#: mutant-name patterns (fnmatch) of the run
PATTERNS = (["orchestrator.results.*", "orchestrator.plan.*", "orchestrator.master.*",
             "synthesis.certificate.*", "synthesis.seed001_check.*"]
            + [f"synthesis.seed000.x_{f}__mutmut_*" for f in _S0]
            + [f"synthesis.seed001.x_{f}__mutmut_*" for f in _S1])

_STATUS = re.compile(r"^\s+(\S+__mutmut_\d+): (\S.*)$")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python tests/mutation/run_mutmut.py",
                                 description=__doc__.split("\n\n")[0])
    ap.add_argument("--patterns", nargs="*", default=PATTERNS, help="mutant name patterns")
    ap.add_argument("--report", help="also write the survivors and their diffs to this file")
    a = ap.parse_args(argv)
    t0 = time.perf_counter()
    r = subprocess.run(["nice", "-n", "19", "mutmut", "run", "--max-children", "1", *a.patterns],
                       cwd=ROOT)
    dt = time.perf_counter() - t0
    res = subprocess.run(["mutmut", "results", "--all", "true"], cwd=ROOT, capture_output=True,
                         text=True)
    import fnmatch
    status = {}
    for line in res.stdout.splitlines():
        m = _STATUS.match(line)
        if m and any(fnmatch.fnmatch(m.group(1), p) for p in a.patterns):
            status[m.group(1)] = m.group(2).strip()
    counts: dict = {}
    for s in status.values():
        counts[s] = counts.get(s, 0) + 1
    killed = counts.get("killed", 0) + counts.get("timeout", 0)
    tested = sum(v for k, v in counts.items() if k not in ("no tests", "skipped", "not checked"))
    lines = [f"mutmut run: {dt / 60:.1f} min, exit {r.returncode}; "
             + ", ".join(f"{k}: {v}" for k, v in sorted(counts.items()))
             + f"; score {killed}/{tested} ({100.0 * killed / max(tested, 1):.1f} %)"]
    for name, s in sorted(status.items()):
        if s in ("survived", "suspicious"):
            diff = subprocess.run(["mutmut", "show", name], cwd=ROOT, capture_output=True,
                                  text=True).stdout
            lines.append(f"\n## {name} ({s})\n{diff}")
    text = "\n".join(lines)
    print(text)
    if a.report:
        Path(a.report).write_text(text + "\n", encoding="utf-8")
    return 0 if r.returncode == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
