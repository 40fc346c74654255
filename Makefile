# drake-hand: the two commands of the README, each self-sufficient on a fresh machine.
#   make run    sets everything up, then runs the study on the default model (report/)
#   make test   sets everything up, then runs the test suite
# Setup: Debian packages (graphviz, for pydot's diagrams) when missing, a virtual
# environment in .venv, and drake-hand installed into it in editable mode.

PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.drake-hand-installed
APT_PACKAGES := graphviz

.PHONY: run test setup benchmark clean

run: setup
	$(BIN)/drake-hand describe
	$(BIN)/drake-hand study --out report

test: setup
	$(BIN)/python -m pytest

benchmark: setup
	$(BIN)/python tools/benchmark.py

setup: $(STAMP)

$(STAMP): pyproject.toml
	@missing=""; for package in $(APT_PACKAGES); do \
		dpkg -s $$package >/dev/null 2>&1 || missing="$$missing $$package"; done; \
	if [ -n "$$missing" ]; then \
		if [ "$$(id -u)" = 0 ]; then \
			apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq $$missing; \
		else \
			echo "drake-hand: please install the Debian packages$$missing (sudo apt-get install$$missing)" >&2; \
			exit 1; \
		fi; \
	fi
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[test]'
	touch $(STAMP)

clean:
	rm -rf $(VENV) out report .pytest_cache .hypothesis
