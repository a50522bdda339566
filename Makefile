# `make demo` and `make test` each create the virtual environment they need by themselves.
PY ?= python3
VENV := .venv
BIN := $(VENV)/bin

.PHONY: demo test lint bench clean lock ros1-debs
LOCK := constraints.txt

$(BIN)/python:
	$(PY) -m venv $(VENV)
	$(BIN)/python -m pip install -q -c $(LOCK) --upgrade pip

$(VENV)/.base: pyproject.toml $(LOCK) | $(BIN)/python
	$(BIN)/python -m pip install -q -c $(LOCK) -e '.[bags]'
	touch $@

$(VENV)/.dev: pyproject.toml $(LOCK) $(VENV)/.base
	$(BIN)/python -m pip install -q -c $(LOCK) -e '.[dev,bags,ray,ros2,ros1]'
	touch $@

demo: $(VENV)/.base
	$(BIN)/ctxnav reproduce --quick --out demo_out

# Debian 12's ROS 1 Python (rospy, rosmaster, dynamic_reconfigure, messages) for the ros1 tests, when missing and
# installable (root, apt-get): 36 packages, 142 MB (mostly a Boost development package the message packages
# depend on). Elsewhere the ros1 tests skip.
ROS1_DEBS := python3-rosmaster python3-rospy python3-dynamic-reconfigure python3-sensor-msgs \
	python3-nav-msgs python3-geometry-msgs python3-std-msgs python3-diagnostic-msgs python3-tf2-msgs
ros1-debs:
	@if [ -d /usr/lib/python3/dist-packages/dynamic_reconfigure ] && [ -d /usr/lib/python3/dist-packages/tf2_msgs ] \
		&& command -v rosmaster >/dev/null; then :; \
	elif command -v apt-get >/dev/null && [ "$$(id -u)" = 0 ]; then \
		(timeout 120 apt-get update -qq || true) && DEBIAN_FRONTEND=noninteractive timeout 600 apt-get install \
			-y -qq --no-install-recommends $(ROS1_DEBS) >/dev/null; \
	else echo "note: Debian's ROS 1 packages missing and not installable here; the ros1 tests will skip" >&2; fi

test: $(VENV)/.dev ros1-debs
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
	.lockvenv/bin/python -m pip install -q -e '.[dev,bags,ray,ros2,ros1]'
	{ sed -n '1,2p' $(LOCK); .lockvenv/bin/python -m pip freeze --all --exclude-editable | grep -v '^setuptools==\|^wheel=='; } > $(LOCK).new
	mv $(LOCK).new $(LOCK)
	rm -rf .lockvenv

clean:
	rm -rf $(VENV) demo_out .pytest_cache
