# Two entry points for a fresh machine (Debian, Python 3.11): `make run` and `make test`.
# Both create .venv, install the package with its test extra and compile the numba kernels
# of `make run` (`drake-aerial compile`, a line per kernel) on first use: that is `make
# setup`. `make test` also compiles the others (`drake-aerial compile --all`).
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
OUT ?= out
# Extras installed with the package: `make test EXTRAS=test,dask` adds dask.distributed
# (the sweep's --dask_local; its test is skipped without it, except in CI). Each set of
# extras has its own stamp, so a new set installs into an existing .venv.
EXTRAS ?= test
comma := ,
INSTALLED := $(VENV)/.installed-$(subst $(comma),-,$(EXTRAS))
# numba caches the compiled kernels beside their sources (`make clean` removes them): those
# `simulate --scenario_name paper` uses, and all of them.
COMPILED := $(VENV)/.compiled-kernels
COMPILED_ALL := $(VENV)/.compiled-all-kernels
# What the compiled kernels read (drake_aerial/kernel_cache.py drops the cache when it changes).
KERNELS := $(wildcard drake_aerial/*/*_kernel.py drake_aerial/*/*_kernels.py drake_aerial/*/layouts.py \
                     drake_aerial/math/layout.py drake_aerial/planning/trajectories.py)

.PHONY: setup run plan compare test diagrams clean

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip

$(INSTALLED): pyproject.toml | $(BIN)/python
	$(BIN)/pip install --quiet -e '.[$(EXTRAS)]'
	touch $@

$(COMPILED): $(INSTALLED) $(KERNELS)
	$(BIN)/drake-aerial compile
	touch $@

$(COMPILED_ALL): $(COMPILED)
	$(BIN)/drake-aerial compile --all
	touch $@

setup: $(INSTALLED) $(COMPILED)

run: setup
	$(BIN)/drake-aerial simulate --scenario_name paper --out $(OUT)

plan: setup
	$(BIN)/drake-aerial plan --scenario_name paper --out $(OUT)

compare: setup
	$(BIN)/drake-aerial compare --scenario_name paper --out $(OUT)/compare

diagrams: setup
	$(BIN)/drake-aerial diagram --out diagrams

test: setup $(COMPILED_ALL)
	MPLBACKEND=Agg $(BIN)/python -m pytest -q

clean:
	rm -rf $(VENV) $(OUT)
	find drake_aerial -name '*.nbi' -delete -o -name '*.nbc' -delete  # numba's kernel cache
