# `make demo` and `make test` each create the virtual environment they need by themselves.
PY ?= python3
VENV := .venv
BIN := $(VENV)/bin

.PHONY: demo test lint bench clean lock
LOCK := constraints.txt

$(BIN)/python:
	$(PY) -m venv $(VENV)
	$(BIN)/python -m pip install -q -c $(LOCK) --upgrade pip

$(VENV)/.base: pyproject.toml $(LOCK) | $(BIN)/python
	$(BIN)/python -m pip install -q -c $(LOCK) -e '.[bags]'
	touch $@

$(VENV)/.dev: pyproject.toml $(LOCK) $(VENV)/.base
	$(BIN)/python -m pip install -q -c $(LOCK) -e '.[dev,bags,ray,ros2]'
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

# resolve the dependencies afresh in a scratch venv and record the exact versions in constraints.txt
lock:
	rm -rf .lockvenv
	$(PY) -m venv .lockvenv
	.lockvenv/bin/python -m pip install -q --upgrade pip
	.lockvenv/bin/python -m pip install -q -e '.[dev,bags,ray,ros2]'
	{ sed -n '1,2p' $(LOCK); .lockvenv/bin/python -m pip freeze --all --exclude-editable | grep -v '^setuptools==\|^wheel=='; } > $(LOCK).new
	mv $(LOCK).new $(LOCK)
	rm -rf .lockvenv

clean:
	rm -rf $(VENV) demo_out .pytest_cache
