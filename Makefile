# Two commands do all the set-up: `make run` and `make test` (each creates .venv as needed).
PYTHON ?= python3
VENV ?= .venv
BIN := $(VENV)/bin
OUT ?= out

.PHONY: run test lint bench docs clean

# `ruff format` and mypy (pyproject [tool.mypy]) cover the whole tree.

$(BIN)/.installed: pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[dev]'
	touch $@

run: $(BIN)/.installed
	$(BIN)/pmsmlab reproduce --out $(OUT)

test: $(BIN)/.installed
	$(BIN)/ruff check src tests benchmarks
	$(BIN)/ruff format --check src tests benchmarks
	$(BIN)/mypy
	$(BIN)/python -m pytest

bench: $(BIN)/.installed
	$(BIN)/python benchmarks/bench_engine.py

# The API reference from the docstrings and the docs pages (Sphinx, numpydoc, MyST), into
# docs/_build/html; a warning fails the build. Not part of `make test` (it takes minutes).
$(VENV)/.docs-installed: $(BIN)/.installed pyproject.toml
	$(BIN)/python -m pip install --quiet -e '.[docs]'
	touch $@

docs: $(VENV)/.docs-installed
	$(BIN)/sphinx-build -b html -W --keep-going -q docs docs/_build/html
	@echo "docs/_build/html/index.html"

# The reproduction, the environment, the test cache and the built docs; never runs/ (your own runs).
clean:
	@for d in $(VENV) $(OUT) .pytest_cache docs/_build docs/api/generated; do \
	  if [ -e "$$d" ]; then echo "removing $$d"; rm -rf "$$d"; fi; \
	done
	@if [ -d runs ]; then echo "keeping runs/ (your own runs; remove it yourself)"; fi
