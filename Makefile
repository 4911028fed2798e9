# Two commands do all the set-up: `make run` and `make test` (each creates .venv as needed).
PYTHON ?= python3
VENV ?= .venv
BIN := $(VENV)/bin
OUT ?= out

.PHONY: run test lint bench clean

# Formatted with `ruff format`: the files issue 13 wrote or reworked. The rest of the tree,
# and the files other branches rewrite now (analysis/linear.py, sweep.py, warm.py,
# executor.py, report/compare.py, sweeps.py, figures.py, style.py), join after the merge.
# mypy checks report/, analysis/ and files.py (pyproject [tool.mypy]).
NOT_YET := src/pmsmlab/report/compare.py src/pmsmlab/report/sweeps.py \
	src/pmsmlab/report/figures.py src/pmsmlab/report/style.py
FORMATTED := $(filter-out $(NOT_YET),$(wildcard src/pmsmlab/report/*.py)) \
	src/pmsmlab/report/claims src/pmsmlab/files.py src/pmsmlab/analysis/__init__.py \
	src/pmsmlab/analysis/cache.py src/pmsmlab/analysis/design.py \
	src/pmsmlab/analysis/estimate.py src/pmsmlab/analysis/metrics.py \
	tests/test_claims.py tests/test_reproduce.py tests/test_design.py tests/test_metrics.py \
	tests/test_executor.py tests/test_render.py tests/test_layers.py tests/test_docstrings.py \
	tests/test_files.py \
	benchmarks/compare_reproduce.py \
	src/pmsmlab/analysis/switching.py src/pmsmlab/analysis/switching_design.py \
	src/pmsmlab/analysis/ripple.py tests/test_switching.py \
	benchmarks/bench_switching.py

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
