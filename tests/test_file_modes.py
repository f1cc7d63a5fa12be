"""Files the commands write get the mode ``open()`` would give them (0666 less the umask).

``tempfile.mkstemp`` makes 0600 files; results, gains files and SSP archives written through
it were readable by their owner only (models/atomic.py). Checked with two umasks, against the
mode of a file created by ``open()`` in the same folder (the independent reference).
"""
from __future__ import annotations

import json
import os
import stat
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _mode(p: Path) -> int:
    return stat.S_IMODE(p.stat().st_mode)


def _run(umask: int, *args, cwd=ROOT):
    code = ("import os, sys, runpy; os.umask(%d); sys.argv = sys.argv[1:]; "
            "runpy.run_module(sys.argv[0], run_name='__main__')" % umask)
    return subprocess.run([sys.executable, "-c", code, *args], cwd=cwd, capture_output=True,
                          text=True, timeout=300)


@pytest.mark.parametrize("umask", [0o022, 0o027])
def test_run_and_export_write_files_as_open_would(tmp_path, umask):
    old = os.umask(umask)
    try:
        ref = tmp_path / "ref.txt"
        with open(ref, "w") as f:
            f.write("x")
    finally:
        os.umask(old)
    want = _mode(ref)
    assert want == 0o666 & ~umask
    out = tmp_path / "res"
    scen = tmp_path / "short.yaml"
    scen.write_text(f"extends: {ROOT / 'scenarios' / 'bump40.yaml'}\n"
                    "experiment: {stop: 0.05}\n")
    r = _run(umask, "orchestrator", "run", str(scen), "--out", str(out), "--quiet")
    assert r.returncode == 0, r.stderr
    files = [p for p in out.rglob("*") if p.is_file()]
    assert {p.name for p in files} >= {"metrics.json", "passive.csv", "time_histories.png"}
    for p in files:
        assert _mode(p) == want, (p, oct(_mode(p)), oct(want))
    ssp = tmp_path / "bump40.ssp"
    r = _run(umask, "orchestrator", "export-ssp", str(scen), "--case", "active", "-o", str(ssp))
    assert r.returncode == 0, r.stderr
    assert _mode(ssp) == want


def test_gains_file_mode(tmp_path):
    """The synthesis's gains files (synthesis/gains.py) through the same helper."""
    from models.atomic import atomic_write, file_mode
    p = atomic_write(tmp_path / "g" / "x.json", json.dumps({"a": 1}))
    assert _mode(p) == file_mode() and json.loads(p.read_text()) == {"a": 1}
    from synthesis import gains
    gains._atomic_write(tmp_path / "y.json", b"{}")
    assert _mode(tmp_path / "y.json") == file_mode()


def test_failed_atomic_file_leaves_the_old_file_and_no_temporary(tmp_path):
    from models.atomic import atomic_file
    p = tmp_path / "out.bin"
    p.write_bytes(b"old")
    with pytest.raises(RuntimeError):
        with atomic_file(p) as f:
            f.write(b"half of the new")
            raise RuntimeError("interrupted")
    assert p.read_bytes() == b"old" and sorted(x.name for x in tmp_path.iterdir()) == ["out.bin"]
    with atomic_file(p) as f:
        f.write(b"new")
    assert p.read_bytes() == b"new" and sorted(x.name for x in tmp_path.iterdir()) == ["out.bin"]
