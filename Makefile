# Set-up is automatic: every target creates .venv and installs the project if needed.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed-stamp

.PHONY: all test test-fast demo calibrate bench lint recordings clean

all: test

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[dev]'
	touch $(STAMP)

# One BLAS thread: the same sums in the same order (same input, same output) and no
# oversubscription of the small matrices the fits solve (measured: 23 ms vs 0.75 s per eigh).
BLAS := OPENBLAS_NUM_THREADS=1 OMP_NUM_THREADS=1 MKL_NUM_THREADS=1

# The suite in parallel (pytest-xdist), one worker per core of the project's 2-core machines
# (WORKERS=0 runs it in this process), each test file whole on one worker (--dist loadfile):
# a module's costly fixture (scope="module") is built once, not once per worker.
# PYTHONDONTWRITEBYTECODE (set on this project's machines) emptied: with it, every worker and
# every command a test starts compiles the library and the tests again (measured: collecting
# the suite takes 9.6 s of CPU without the __pycache__ folders, 3.7 s with them).
WORKERS ?= 2
XDIST := $(if $(filter 0,$(WORKERS)),-p no:xdist,-n $(WORKERS) --dist loadfile)
PYTEST := $(BLAS) MPLBACKEND=Agg PYTHONDONTWRITEBYTECODE= $(BIN)/python -m pytest -q $(XDIST)

test: $(STAMP)
	$(PYTEST)

# Everything but the tests marked slow (report, robustness, hypothesis, the long CLI chains):
# under a minute.
test-fast: $(STAMP)
	$(PYTEST) -m "not slow"

demo: $(STAMP)
	$(BLAS) MPLBACKEND=Agg bash recordings/demo.sh

# make calibrate COLDSTART=cold.bag PROBE=probe.bag RIG=probe.rig.yaml [GRASP=grasp.bag]
# [SENSOR=ff] [FAIL_ON=attention]: the whole calibration of your recordings into reports/
# (reports/latest points to the run); with none given, on the built-in samples.
calibrate: $(STAMP)
	$(BLAS) MPLBACKEND=Agg $(BIN)/biotac-calib report \
	  $(if $(COLDSTART),--coldstart $(COLDSTART)) $(if $(PROBE),--probe $(PROBE)) \
	  $(if $(RIG),--rig $(RIG)) $(if $(GRASP),--grasp $(GRASP)) \
	  $(if $(SENSOR),--sensor $(SENSOR)) $(if $(FAIL_ON),--fail-on $(FAIL_ON))

bench: $(STAMP)
	$(BLAS) MPLBACKEND=Agg PYTHONPATH=tests $(BIN)/python bench/bench.py

lint: $(STAMP)
	$(BIN)/ruff check biotac_calib cli tests bench
	$(BIN)/mypy
	$(BIN)/lint-imports

recordings: $(STAMP)
	bash recordings/make_recordings.sh

clean:
	rm -rf reports/* .pytest_cache .mypy_cache .ruff_cache
