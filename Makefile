# flexflock — `make verify` (main job) and `make test` (test suite).
# Both (re)create .venv from pyproject.toml when it is missing or stale.
PY ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
PROFILE ?= quick
THEOREM ?= 1
export HYPOTHESIS_PROFILE ?= ci

.PHONY: help venv test test-timing verify thresholds bench lint clean

help:  ## list the targets
	@grep -E '^[a-z-]+:.*## ' $(MAKEFILE_LIST) | awk -F':.*## ' '{printf "  %-8s %s\n", $$1, $$2}'

$(STAMP): pyproject.toml
	@test -x $(BIN)/python || $(PY) -m venv $(VENV)
	$(BIN)/pip install -q --upgrade pip
	$(BIN)/pip install -q -e '.[dev]'
	@touch $(STAMP)

venv: $(STAMP)  ## create or refresh .venv from pyproject.toml

# one pytest-xdist worker per core (TEST_WORKERS=0: in process); each module stays on one worker, so its
# module-scoped fixtures are computed once, and the modules with a slow test go first (tests/conftest.py);
# the slow tests run too (skip them locally: pytest -m "not slow")
# Bytecode is written (PYTHONDONTWRITEBYTECODE emptied for the run): with it set, every worker and every command
# a test starts compiled the packages and the tests again (pytest's assertion rewriting included)
TEST_WORKERS ?= auto
TEST_OPTS := -q -n $(TEST_WORKERS) --dist loadscope --no-loadscope-reorder
TEST_ENV := HYPOTHESIS_PROFILE=ci PYTHONDONTWRITEBYTECODE=
test: $(STAMP)  ## run the test suite on every core (Hypothesis profile 'ci'; prints the 15 slowest tests)
	$(TEST_ENV) $(BIN)/python -m pytest $(TEST_OPTS) --durations=15 tests

# the same run, measured: wall, CPU seconds (user + sys of every process) and the slowest test phases
test-timing: $(STAMP)  ## the suite as `make test` runs it, with its wall time, CPU seconds and 15 slowest phases (-> out/suite_timing.json)
	$(TEST_ENV) $(BIN)/python benchmarks/suite_timing.py --json out/suite_timing.json -- $(TEST_OPTS) tests

verify: $(STAMP)  ## claims ledger (PROFILE=quick|full) -> out/ledger.json + out/artifacts/, then the reports -> reports/out/
	$(BIN)/flexflock verify --profile $(PROFILE) --json out/ledger.json
	@$(MAKE) --no-print-directory reports/out/report.html
	@echo "ledger:  out/ledger.json (trajectories: out/artifacts/)"
	@echo "reports: reports/out/report.html  reports/out/report.pdf  reports/out/appendix.pdf"
	@echo "screenshots: reports/out/screenshot.png  reports/out/screenshot-phone.png  reports/out/screenshot-erratum.png"

# the report is drawn from the ledger and the artifacts it references (it runs no simulation); the
# screenshots are of this real report (the test fixture's stay in the tests' temporary folders)
# (with the baseline curve of `make bench` in the scale section when out/bench.json exists)
REPORT_SOURCES := $(wildcard reports/*.py reports/templates/*)
reports/out/report.html: out/ledger.json $(REPORT_SOURCES) $(wildcard out/bench.json)
	$(BIN)/flexflock report out/ledger.json --out reports/out --screenshots $(if $(wildcard out/bench.json),--bench out/bench.json)

thresholds: $(STAMP)  ## the full profile's lambda_c brackets alone (THEOREM=1|2|both), on Dask at low priority -> out/thresholds_full[_thm2].json (THEOREM=both: 14 cases, about 7 min on an idle 2-core machine)
	nice -n 19 $(BIN)/flexflock thresholds --profile full --theorem $(THEOREM) --workers 2 --json out/thresholds_full$(if $(filter 2,$(THEOREM)),_thm2,).json

bench: $(STAMP)  ## run the benchmarks (ratios against an in-process baseline); the table also to out/bench.json
	$(BIN)/python benchmarks/bench_simulate.py --json out/bench.json

lint: $(STAMP)  ## ruff
	$(BIN)/ruff check flexflock_base analysis flexflock_ref proofs_numeric reports flexflock tests benchmarks

clean:  ## remove outputs and local caches (keeps .venv; the per-user cache: flexflock cache --clear)
	rm -rf out .pytest_cache .hypothesis
