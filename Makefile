# Two entry points for a fresh machine (Debian, Python 3.11): `make run` and `make test`.
# Both create .venv and install the package with its test extra on first use.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
OUT ?= out
# Extras installed with the package: `make test EXTRAS=test,dask` adds dask.distributed
# (the sweep's --dask-local; its test is skipped without it, except in CI).
EXTRAS ?= test

.PHONY: setup run plan compare test diagrams clean

$(BIN)/drake-aerial: pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip
	$(BIN)/pip install --quiet -e '.[$(EXTRAS)]'
	touch $@

setup: $(BIN)/drake-aerial

run: setup
	$(BIN)/drake-aerial simulate --scenario_name paper --out $(OUT)

plan: setup
	$(BIN)/drake-aerial plan --scenario_name paper --out $(OUT)

compare: setup
	$(BIN)/drake-aerial compare --scenario_name paper --out $(OUT)/compare

diagrams: setup
	$(BIN)/drake-aerial diagram --out diagrams

test: setup
	MPLBACKEND=Agg $(BIN)/python -m pytest -q

clean:
	rm -rf $(VENV) $(OUT)
	find drake_aerial -name '*.nbi' -delete -o -name '*.nbc' -delete  # numba's kernel cache
