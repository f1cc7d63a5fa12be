# Top-level targets.
#   make fmus   install the Python dependencies (once), build every block's FMU into fmus/ and
#               compute the controller gains (gains/*.json, fmus/Controller_<design>.fmu)
#   make gains  recompute every certified design (python -m synthesis all)
#   make test   everything above, then the test suite
#   make reproduce          every figure and table of both papers from the FMUs -> results/report.md
#                           (docs/reproduce.md)
#   make update-references  the same, and rewrite tests/reference/*.json (the CI reference metrics;
#                           commit the diff with the reason in the message)
#   make bench  co-simulation timings side by side (bench/bench_cosim.py, docs/performance.md);
#               needs the FMUs and gains of `make fmus`
#   make mutation  mutation testing, long, not part of `make test` (docs/mutation.md): hand-written
#               mutants (certificate weakenings, C framework/blocks) and mutmut on orchestrator/ and
#               synthesis/, one process at nice 19
PYTHON ?= python
DEPS_STAMP := build/.deps-installed

.PHONY: deps fmus blocks gains test clean reproduce update-references bench mutation

deps: $(DEPS_STAMP)

# The project's own files install everything it needs (pyproject.toml).
$(DEPS_STAMP): pyproject.toml
	$(PYTHON) -m pip install --quiet --disable-pip-version-check -e ".[test]"
	@mkdir -p build && touch $@

blocks: deps
	$(PYTHON) -m models.build --out fmus

gains: blocks
	$(PYTHON) -m synthesis all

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
