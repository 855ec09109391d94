# roadest: every target creates .venv from environment.txt when it is missing or older.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
JOBS ?= 2
SNAKEMAKE := $(BIN)/snakemake --profile profiles/default

.PHONY: tables figures report test check bench bench-survey lint unlock clean survey

# Run Snakemake targets under a flock held for the run: a lock Snakemake left behind after a
# killed run (SIGKILL) is cleared first, which is safe because no other `make` run holds the
# flock (results/README.md, "Interrupted runs"). Clearing it is what `snakemake --unlock`
# does (it removes .snakemake/locks/*), without a second start of Snakemake.
run = mkdir -p .snakemake && flock .snakemake/make.lock sh -c 'rm -f .snakemake/locks/*; $(SNAKEMAKE) -j$(JOBS) $(1)'

$(STAMP): environment.txt pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -r environment.txt
	$(BIN)/python -m pip install --quiet --no-deps -e .
	touch $(STAMP)

tables: $(STAMP)
	$(call run,tables)

figures: $(STAMP)
	$(call run,figures)

report: $(STAMP)
	$(call run,all results_page)
	$(SNAKEMAKE) --report results/report.html

unlock: $(STAMP)
	$(SNAKEMAKE) --unlock

# One BLAS thread per test process (and per Snakemake job the tests start): the workers fill
# the cores already, and OpenBLAS's extra threads, spinning while they wait for a core, took
# 7 to 100 times the CPU of a fit's small SVDs on a loaded 2-core machine.
TEST_ENV := OPENBLAS_NUM_THREADS=1

# Every test, on two pytest-xdist workers (the session's tiny run is made once, tests/conftest.py).
test: $(STAMP)
	$(TEST_ENV) $(BIN)/python -m pytest -n $(JOBS) --dist loadgroup

# The edit loop: lint, and the tests that run no workflow and no long simulation.
check: lint
	$(TEST_ENV) $(BIN)/python -m pytest -n $(JOBS) -m "not slow and not heavy" -q

lint: $(STAMP)
	$(BIN)/ruff check scripts tests benchmarks docs experiments workflow/survey/scripts
	$(BIN)/ruff format --check scripts tests benchmarks docs experiments workflow/survey/scripts
	$(BIN)/snakefmt --check Snakefile workflow/rules workflow/survey
	$(BIN)/snakemake --lint --configfile config/config.yaml
	$(BIN)/snakemake -s workflow/survey/Snakefile --config survey=config/survey.yaml --lint

bench: $(STAMP)
	$(BIN)/python benchmarks/run.py
	$(MAKE) bench-survey

# The survey's benchmark (benchmarks/survey.py, docs/survey.md): the small run (6 km, 24
# drives, about 1 min); SURVEY_FULL=1 for the full one (50 km, 200 drives, about 20 min).
bench-survey: $(STAMP)
	mkdir -p results
	$(BIN)/python benchmarks/survey.py $(if $(SURVEY_FULL),--full) --jobs $(JOBS) \
		--out results/bench-survey$(if $(SURVEY_FULL),-full).json

clean:
	rm -rf results/tables results/figures results/data results/logs results/benchmarks results/report.html

# The survey workflow (workflow/survey/) on SURVEY (default: the phyphox drives in tests/data).
SURVEY ?= config/survey.yaml
survey: $(STAMP)
	$(BIN)/roadest survey $(SURVEY) -j$(JOBS)
