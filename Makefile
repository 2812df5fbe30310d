# Two commands on a fresh machine: `make demo` (set up + run the default mission) and
# `make test` (set up + run the tests). Both create the virtual environment if missing.
PYTHON ?= python3
VENV ?= .venv
BIN := $(VENV)/bin
# test: lean (GeoTIFF and Parquet tests skip, saying why); ci: every optional reader too
EXTRAS ?= test

.PHONY: setup demo test bench clean

setup: $(VENV)/.installed

$(VENV)/.installed: pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --upgrade pip
	$(BIN)/python -m pip install -e '.[$(EXTRAS)]'
	touch $@

demo: setup
	$(BIN)/augdrake simulate

test: setup
	$(BIN)/python -m pytest -q

bench: setup
	$(BIN)/python benchmarks/dynamics.py

clean:
	rm -rf $(VENV) augdrake-out build *.egg-info
