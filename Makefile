# Top-level targets.
#   make fmus   install the Python dependencies (once), build every block's FMU into fmus/
#               (FMI 2.0) and fmus/fmi3/ (FMI 3.0, same file names), each with linux64 and, when
#               the MinGW-w64 cross-compiler x86_64-w64-mingw32-gcc is installed, win64 binaries,
#               and compute the controller gains (gains/*.json, fmus/Controller_<design>.fmu,
#               fmus/fmi3/Controller_<design>.fmu)
#   make gains  compute every certified design: every spec of synthesis/designs/*.yaml
#               (python -m synthesis all; one spec: python -m synthesis design FILE.yaml); a
#               design whose gains file records the same inputs (spec, synthesis and models
#               code, declarations, solver, package versions) is skipped (--force: all again)
#   make test   everything above, then the test suite
#   make reproduce          every figure and table of both papers from the FMUs -> results/report.md
#                           (docs/reproduce.md)
#   make update-references  the same, and rewrite tests/reference/*.json (the CI reference metrics;
#                           commit the diff with the reason in the message)
#   make bench  co-simulation timings side by side (bench/bench_cosim.py, docs/performance.md);
#               needs the FMUs and gains of `make fmus`
#   make fuzz-fmus  the long libFuzzer run of every FMU's FMI API (docs/fuzzing.md; FUZZ_SECONDS
#               per FMU, default 600: ~50 min); `make test` runs a 12 s bounded run of each
#   make fuzz-scenarios  a long Hypothesis run of the scenario-loader fuzzer (FUZZ_EXAMPLES,
#               default 5000, about 10 min; docs/scenario-fuzzing.md)
#   make mutation  mutation testing, long, not part of `make test` (docs/mutation.md): hand-written
#               mutants (certificate weakenings, C framework/blocks) and mutmut on orchestrator/ and
#               synthesis/, one process at nice 19
PYTHON ?= python
DEPS_STAMP := build/.deps-installed

.PHONY: deps fmus blocks gains test clean reproduce update-references bench fuzz-fmus fuzz-scenarios mutation

deps: $(DEPS_STAMP)

# The project's own files install everything it needs (pyproject.toml).
$(DEPS_STAMP): pyproject.toml
	$(PYTHON) -m pip install --quiet --disable-pip-version-check -e ".[test]"
	@mkdir -p build && touch $@

blocks: deps
	$(PYTHON) -m models.build --out fmus
	$(PYTHON) -m models.build --fmi-version 3 --out fmus/fmi3

# the FMI 3.0 controller of each design, from the gains file the synthesis wrote
gains: blocks
	$(PYTHON) -m synthesis all
	$(PYTHON) -m models.build Controller --fmi-version 3 --designs gains --out fmus/fmi3

fmus: blocks gains

test: fmus
	$(PYTHON) -m pytest -q

reproduce: fmus
	$(PYTHON) docs/scripts/reproduce.py --out results

update-references: fmus
	$(PYTHON) docs/scripts/reproduce.py --out results --update-references

clean:
	rm -rf fmus build gains

# Co-simulation bench (docs/performance.md): the GB/T 4970 sweep, bump40, numpy monolithic,
# libcosim and a plain fmpy loop side by side; ~1.5 min (BENCH_ARGS=--quick: ~20 s).
# Depends on the FMU builds only (not on recomputing the gains): run `make fmus` once first.
bench: blocks
	$(PYTHON) bench/bench_cosim.py $(BENCH_ARGS)

# Long fuzz run (docs/fuzzing.md): the working corpus grows in build/fuzz/<Block>/corpus.
FUZZ_SECONDS ?= 600
fuzz-fmus: blocks
	$(PYTHON) tests/fuzz/fuzz.py run --seconds $(FUZZ_SECONDS)

# Long run of the scenario-loader fuzzer (tests/test_scenario_fuzz.py; `make test` runs 150
# examples). Failing examples are kept in build/hypothesis and replayed first next time.
FUZZ_EXAMPLES ?= 5000
fuzz-scenarios: blocks
	SCENARIO_FUZZ_EXAMPLES=$(FUZZ_EXAMPLES) $(PYTHON) -m pytest -q tests/test_scenario_fuzz.py \
	    --hypothesis-show-statistics

# Mutation testing (docs/mutation.md): first the hand-written one-line mutants (certificate
# weakenings and C mutants, each applied to a copy of the repository, the block rebuilt, its tests
# run), then mutmut ([tool.mutmut] in pyproject.toml). Installs the "mutation" extra once.
MUTATION_STAMP := build/.mutation-deps-installed

$(MUTATION_STAMP): pyproject.toml
	$(PYTHON) -m pip install --quiet --disable-pip-version-check -e ".[test,mutation]"
	@mkdir -p build && touch $@

mutation: fmus $(MUTATION_STAMP)
	-$(PYTHON) tests/mutation/run_mutants.py --set all
	$(PYTHON) tests/mutation/run_mutmut.py
