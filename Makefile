# Two commands on a fresh machine; each creates and fills its own venv.
#   make demo   the main job: scripted-baseline evaluation of paper_example (torch-free)
#   make test   the test suite with line + branch coverage and its floors (docs/testing.md;
#               the kernels' tests once more with NUMBA_DISABLE_JIT=1, so coverage sees them)
#               (make test-slow: the slow paper-result checks, ~10 min)
#   make figures / bench / lint / docs   extras
#   make mutation [MODULE=deployment]   mutation testing of the model/core modules (slow, not in
#     CI; one worker; docs/testing.md). MODULE picks one of [tool.wisar-mutation.modules].
# TORCH_SPEC picks the torch wheel installed before the [train] extra (CI sets it to the CPU build).
# It is passed to pip unquoted, so it may carry pip arguments, e.g. the CPU-only build:
#   make test TORCH_SPEC='torch --index-url https://download.pytorch.org/whl/cpu'
# (the shell reads it, so quote a specifier with < or >: TORCH_SPEC='"torch>=2.8" --index-url ...')
PYTHON ?= python3
VENV ?= .venv
TORCH_SPEC ?= "torch>=2.8"
BIN := $(VENV)/bin
STAMP_RUN := $(VENV)/.installed-run
STAMP_DEV := $(VENV)/.installed-dev
# Coverage floors, set just under the measured values (docs/testing.md): the combined line +
# branch total of the three packages (pytest-cov), then the lines of each package.
COV_FLAGS := --cov=wisar_env --cov=baselines --cov=training --cov-branch
# The compiled kernels are invisible to coverage: their tests run once more as Python
# (NUMBA_DISABLE_JIT=1, small scenarios), appended to the same data, before the floors.
NOJIT_TESTS := tests/test_observe.py tests/test_neighbours.py tests/test_reset_kernels.py tests/test_core.py tests/test_core_person.py tests/test_sensing.py \
	tests/test_mutation_kills_core_sensing.py tests/test_mutation_kills_contours.py tests/test_metrics.py tests/test_core_coverage.py \
	tests/test_baselines.py tests/test_strategy.py tests/test_ray_jitter.py tests/test_detection.py \
	tests/test_behaviour.py
LINE_FLOORS := wisar_env=97 baselines=89 training=81
STAMP_MUT := $(VENV)/.installed-mutation
MODULE ?=

.PHONY: demo test test-slow figures lint bench docs mutation clean

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip

$(STAMP_RUN): pyproject.toml | $(BIN)/python
	$(BIN)/pip install --quiet -e .
	touch $@

$(STAMP_DEV): pyproject.toml | $(BIN)/python
	$(BIN)/pip install --quiet $(TORCH_SPEC)
	$(BIN)/pip install --quiet -e ".[dev,train,geo,docs]"
	touch $(STAMP_RUN) $@

$(STAMP_MUT): pyproject.toml | $(BIN)/python
	$(BIN)/pip install --quiet -e ".[dev,mutation]"
	touch $(STAMP_RUN) $@

demo: $(STAMP_RUN)
	$(BIN)/python -m baselines.evaluate --out results/demo

figures: $(STAMP_RUN)
	$(BIN)/python docs/make_figures.py --out docs/figures

test: $(STAMP_DEV)
	$(BIN)/python -m pytest -q $(COV_FLAGS) --cov-report=
	NUMBA_DISABLE_JIT=1 $(BIN)/python -m pytest -q -p no:cacheprovider $(COV_FLAGS) --cov-append \
		--cov-report=term --cov-fail-under=92 $(NOJIT_TESTS)
	$(BIN)/python .ci/coverage_floor.py $(LINE_FLOORS)

test-slow: $(STAMP_DEV)
	$(BIN)/python -m pytest -q -m slow

lint: $(STAMP_DEV)
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .
	$(BIN)/mypy wisar_env baselines training

docs: $(STAMP_DEV)
	$(BIN)/mkdocs build --strict

bench: $(STAMP_RUN)
	$(BIN)/python bench/bench_prediction.py
	$(BIN)/python bench/bench_env.py
	$(BIN)/python bench/bench_evaluate.py
	$(BIN)/python bench/bench_core.py

mutation: $(STAMP_MUT)
	nice -n 10 $(BIN)/python .ci/mutation.py run $(subst wisar_env/,,$(MODULE:.py=))
	$(BIN)/python .ci/mutation.py report

clean:
	rm -rf $(VENV) build site *.egg-info .coverage .coverage.* .mutation
