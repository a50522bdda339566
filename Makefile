# `make demo` and `make test` each create the virtual environment they need by themselves.
PY ?= python3
VENV := .venv
BIN := $(VENV)/bin

.PHONY: demo test lint bench clean

$(BIN)/python:
	$(PY) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip

$(VENV)/.base: pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install -q -e '.[bags]'
	touch $@

$(VENV)/.dev: pyproject.toml $(VENV)/.base
	$(BIN)/python -m pip install -q -e '.[dev,bags,ray]'
	touch $@

demo: $(VENV)/.base
	$(BIN)/ctxnav reproduce --quick --out demo_out

test: $(VENV)/.dev
	$(BIN)/ruff check src tests benchmarks
	$(BIN)/python -m pytest

lint: $(VENV)/.dev
	$(BIN)/ruff check src tests benchmarks

bench: $(VENV)/.base
	$(BIN)/ctxnav bench --json

clean:
	rm -rf $(VENV) demo_out .pytest_cache
