# Two commands do all the set-up: `make run` and `make test` (each creates .venv as needed).
PYTHON ?= python3
VENV ?= .venv
BIN := $(VENV)/bin
OUT ?= out

.PHONY: run test lint bench clean

# Formatted with `ruff format` and type-checked by mypy (pyproject [tool.mypy]): the layers
# issue 13 reworked; the rest of the tree joins after the branches are merged.
FORMATTED := src/pmsmlab/report src/pmsmlab/analysis src/pmsmlab/files.py \
	tests/test_claims.py tests/test_reproduce.py tests/test_design.py tests/test_metrics.py \
	tests/test_executor.py tests/test_render.py tests/test_layers.py tests/test_docstrings.py \
	tests/test_files.py \
	benchmarks/compare_reproduce.py

$(BIN)/.installed: pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[dev]'
	touch $@

run: $(BIN)/.installed
	$(BIN)/pmsmlab reproduce --out $(OUT)

test: $(BIN)/.installed
	$(BIN)/ruff check src tests benchmarks
	$(BIN)/ruff format --check $(FORMATTED)
	$(BIN)/mypy
	$(BIN)/python -m pytest

bench: $(BIN)/.installed
	$(BIN)/python benchmarks/bench_engine.py

clean:
	rm -rf $(VENV) $(OUT) .pytest_cache
