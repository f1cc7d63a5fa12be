"""mutmut on orchestrator/ and synthesis/, scoped to where a wrong result is possible.

    python tests/mutation/run_mutmut.py [--patterns PATTERN ...] [--report FILE]

The configuration is ``[tool.mutmut]`` in pyproject.toml: the files (results, plan, master,
certificate), only the lines the selected unit-level tests execute
(``mutate_only_covered_lines``), and those tests. This script runs ``mutmut run`` with one worker
at the lowest priority (``nice -n 19 mutmut run --max-children 1``) on the mutant name patterns
below, then prints the score and every surviving mutant with its diff (``mutmut show``).
docs/mutation.md records the last run.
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

#: mutant-name patterns (fnmatch) of the run: every function of results.py; the plan's levels,
#: Gauss-Seidel order and refresh sets; the compiled loop's program; the certificate tools
PATTERNS = (["orchestrator.results.*"]
            + [f"orchestrator.plan.xǁ_Resolverǁ{f}__mutmut_*" for f in ("_build", "_order", "_gs_order")]
            + ["orchestrator.master.x__program__mutmut_*", "orchestrator.master.xǁ_Programǁ*"]
            + [f"synthesis.certificate.x_{f}__mutmut_*" for f in (
                "is_hurwitz", "min_eig_margin", "freq_response", "sigma_max_at", "peak_gain_sweep",
                "_hamiltonian", "_imag_axis_freqs", "_smax", "hinf_norm", "closed_loop_figures")]
            + ["synthesis.certificate.xǁCertificateǁ*", "synthesis.certificate.xǁCertificateErrorǁ*"])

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
