"""Shared fixtures: build every block's FMU once per session (rebuilt only if an input changed)."""
from __future__ import annotations

import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
TESTS = Path(__file__).resolve().parent
for p in (str(ROOT), str(TESTS)):
    if p not in sys.path:
        sys.path.insert(0, p)

from models import build as _build  # noqa: E402

FMU_DIR = ROOT / "fmus"
FMU3_DIR = ROOT / "fmus" / "fmi3"     # the FMI 3.0 builds, same file names
#: Blocks that have a model.c at collection time (tests parametrized "over every built FMU").
BUILDABLE = _build.available_blocks()


@pytest.fixture(scope="session")
def built_fmus():
    """``{block: Path to fmus/<block>.fmu, or the exception its build raised}``.

    ``models.build.build_fmu`` skips blocks whose FMU is up to date (input hash in the zip
    comment), so this costs a compile only when something changed.
    """
    out = {}
    for block in BUILDABLE:
        try:
            out[block] = _build.build_fmu(block, out_dir=FMU_DIR)
        except Exception as e:  # reported by the tests that need this block
            out[block] = e
    return out


@pytest.fixture(scope="session")
def fmu_path(built_fmus):
    """``fmu_path(block) -> Path``; fails the calling test if that block did not build."""
    def get(block):
        r = built_fmus.get(block)
        if r is None:
            pytest.fail(f"{block} has no model.c: nothing to test")
        if isinstance(r, Exception):
            pytest.fail(f"{block} FMU did not build: {r}")
        return r
    return get


@pytest.fixture(autouse=True)
def _fmpy_logger_stays_valid():
    """After every test, point fmpy's process-global logger proxy at a live callback.

    fmpy's native log formatter forwards to ONE global target, replaced by every
    ``addLoggerProxy`` call (``simulate_fmu(logger=...)`` and the tests' capturing callbacks
    register short-lived ctypes thunks). Once such a thunk is garbage-collected, the next FMU
    that logs through fmpy's default callbacks would jump to freed memory (a SIGSEGV seen in
    the container test). Re-registering a process-lifetime callback after each test keeps the
    target valid whatever order the tests run in.
    """
    yield
    from interop_helpers import revive_fmpy_logger
    revive_fmpy_logger()


@pytest.fixture(scope="session")
def fmu3_path():
    """``fmu3_path(block) -> Path`` of ``fmus/fmi3/<block>.fmu`` (FMI 3.0), built if needed."""
    cache = {}

    def get(block):
        if block not in cache:
            try:
                cache[block] = _build.build_fmu(block, out_dir=FMU3_DIR, fmi_version=3)
            except Exception as e:  # noqa: BLE001 - reported by the test that needs it
                cache[block] = e
        r = cache[block]
        if isinstance(r, Exception):
            pytest.fail(f"{block} FMI 3.0 FMU did not build: {r}")
        return r
    return get
