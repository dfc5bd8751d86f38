# Set-up is automatic: every target creates .venv and installs the project if needed.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed-stamp

.PHONY: all test demo bench lint recordings clean

all: test

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[dev]'
	touch $(STAMP)

test: $(STAMP)
	MPLBACKEND=Agg $(BIN)/python -m pytest -q

demo: $(STAMP)
	MPLBACKEND=Agg bash recordings/demo.sh

bench: $(STAMP)
	MPLBACKEND=Agg PYTHONPATH=tests $(BIN)/python bench/bench.py

lint: $(STAMP)
	$(BIN)/ruff check biotac_calib cli tests bench
	$(BIN)/mypy

recordings: $(STAMP)
	bash recordings/make_recordings.sh

clean:
	rm -rf reports/* .pytest_cache .mypy_cache .ruff_cache
