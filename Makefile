# nnsample: `make reproduce` reruns the paper's experiments and regenerates every figure and table;
# `make test` runs the test suite; `make baselines` runs the RRT and MPPI peers; `make figures` only
# re-executes the notebooks from the committed results. Each creates .venv when it is missing and
# installs the package into it (from scratch).
PY ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
export TI_SKIP_VERSION_CHECK := ON
export MPLBACKEND := Agg

.PHONY: venv test reproduce baselines figures lab lint bench clean-venv

venv: $(STAMP)

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PY) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e ".[dev,rrt,mppi,commonroad]"
	$(BIN)/python -m ipykernel install --sys-prefix --name python3 >/dev/null
	touch $(STAMP)

test: $(STAMP)
	$(BIN)/ruff check nnsample tests notebooks
	$(BIN)/python -m pytest -q tests
	$(BIN)/python scripts/run_notebooks.py

reproduce: $(STAMP)
	$(BIN)/python -m nnsample reproduce

baselines: $(STAMP)
	$(BIN)/python -m nnsample baselines

figures: $(STAMP)
	$(BIN)/python -m nnsample figures

bench: $(STAMP)
	$(BIN)/python -m nnsample bench all --out data/bench

lab: $(STAMP)
	$(BIN)/jupyter lab notebooks/

lint: $(STAMP)
	$(BIN)/ruff check nnsample tests notebooks

clean-venv:
	rm -rf $(VENV)
