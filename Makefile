# Two commands on a fresh machine: `make install`, then `make test`.
PYTHON ?= python3
VENV ?= .venv
PY := $(VENV)/bin/python
ROBOT ?= panda

.PHONY: install test serve bench bench-quick soak lint clean

$(PY):
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip

# install also compiles the numba collision kernels and builds the robots' sphere trees once,
# so neither happens inside the first server start of the test suite.
install: $(PY)
	$(PY) -m pip install --quiet -e '.[server,test,viz]'
	$(PY) -m plansidecar.service.planning.spheres.warm panda ur5

test: $(PY)
	$(PY) -m pytest

serve: $(PY)
	$(VENV)/bin/plansidecar serve --robot $(ROBOT)

bench: $(PY)
	$(PY) -m bench

bench-quick: $(PY)
	$(PY) -m bench --quick

soak: $(PY)
	$(PY) -m bench.soak

lint: $(PY)
	$(PY) -m ruff check .
	$(PY) -m pytest -q tests/deploy

clean:
	rm -rf $(VENV) build *.egg-info .pytest_cache
