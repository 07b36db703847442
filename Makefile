# Every target creates .venv on first use (fresh machine: only python3 is needed).
VENV    ?= .venv
PY      := $(VENV)/bin/python
STAMP   := $(VENV)/.installed
export AMENT_PREFIX_PATH := $(abspath $(VENV))
export PYTHONUNBUFFERED := 1

.PHONY: demo test check bench soak figures lint clean

$(STAMP): requirements.txt requirements-dev.txt setup.py
	test -x $(PY) || python3 -m venv $(VENV)
	$(PY) -m pip install -q -r requirements-dev.txt
	$(PY) -m pip install -q --no-deps -e .
	touch $(STAMP)

demo: $(STAMP)
	$(VENV)/bin/fuzzy-hdc demo -o out/demo

# pytest-xdist workers for make test and make check (each takes one test file at a time; 0:
# one process)
TEST_WORKERS ?= 2
XDIST   := -n $(TEST_WORKERS) --dist loadfile --no-loadscope-reorder

# both lanes, test/unit and test/integration (what CI runs)
test: $(STAMP)
	$(PY) -m pytest -q $(XDIST)

# the fast answer: lint, then the unit lane (no process, no ROS graph, no network)
check: lint
	$(PY) -m pytest -q $(XDIST) test/unit

# every workload of tools/bench, then docs/BENCHMARKS.md; WORKLOAD=NAME re-runs one (or a
# space-separated list) and replaces its table in the page
WORKLOAD ?=
bench: $(STAMP)
	$(PY) -m tools.bench $(WORKLOAD)

# hdc_node for SOAK_MINUTES at 1 kHz with recording: flat RSS, <= 1 % late ticks (PASS/FAIL);
# the tick thread at thread_priority 50 (--priorities 50,0 adds a run with normal scheduling)
SOAK_MINUTES ?= 10
soak: $(STAMP)
	$(PY) -m tools.bench.soak --minutes $(SOAK_MINUTES) --priorities 50

figures: $(STAMP)
	$(VENV)/bin/fuzzy-hdc figures -o docs/figures

lint: $(STAMP)
	$(VENV)/bin/ruff check .
	$(VENV)/bin/ruff format --check .
	$(VENV)/bin/lint-imports

clean:
	rm -rf $(VENV) build install log out .pytest_cache
