"""Bounded libFuzzer run of every FMU's FMI API under ASan + UBSan (``tests/fuzz/``).

For each FMU: the harness ``tests/fuzz/fmu_fuzz.c`` is compiled with the FMU's own sources by
clang-14 (``-fsanitize=fuzzer,address,undefined``), replays the regression corpus
``tests/fuzz/corpus/<Block>/`` (every input that once broke an FMU, each fixed), then fuzzes for
``SECONDS`` from fresh seeds. Any crash, sanitizer report, leak, slow input or broken contract
(fmi2Error without a message, a non-finite value answered with fmi2OK, a time other than
tc + h, a deserialized state that does not serialize back; see the harness) fails the test with
the reproducer's path. clang-14 and libclang-rt-14-dev are required (``.ci/run`` installs
them): without them this test fails, it is not skipped. The longer run and its findings:
``docs/fuzzing.md``.
"""
from __future__ import annotations

import shutil
import sys

import pytest

from conftest import BUILDABLE, ROOT

sys.path.insert(0, str(ROOT / "tests" / "fuzz"))
import fuzz  # noqa: E402

#: fuzzing time per FMU (5 FMUs: about a minute)
SECONDS = 12


@pytest.fixture(scope="module")
def harnesses(built_fmus):
    if shutil.which(fuzz.CLANG) is None:
        pytest.fail(f"{fuzz.CLANG} is missing: install clang-14 and libclang-rt-14-dev (.ci/run does)")
    try:
        return fuzz.build_all(BUILDABLE)
    except fuzz.MissingTool as e:
        pytest.fail(str(e))


@pytest.mark.parametrize("block", BUILDABLE)
def test_regression_corpus_replays_clean(harnesses, block):
    r = fuzz.replay(block, harnesses[block])
    assert r.ok, r.output[-4000:]


@pytest.mark.parametrize("block", BUILDABLE)
def test_bounded_fuzz_run(harnesses, block, tmp_path):
    r = fuzz.fuzz(block, harnesses[block], SECONDS, work=tmp_path / "corpus")
    print(r.line())
    assert r.ok, f"{r.line()}\n{r.output[-4000:]}"
    assert r.executions > 500 and r.coverage > 100, r.line()   # the harness really ran
