# Two commands on a fresh machine: `make install`, then `make test`.
PYTHON ?= python3
VENV ?= .venv
PY := $(VENV)/bin/python
ROBOT ?= panda

.PHONY: install test serve bench bench-quick lint clean

$(PY):
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip

install: $(PY)
	$(PY) -m pip install --quiet -e '.[server,test,viz]'

test: $(PY)
	$(PY) -m pytest

serve: $(PY)
	$(VENV)/bin/plansidecar serve --robot $(ROBOT)

bench: $(PY)
	$(PY) -m bench

bench-quick: $(PY)
	$(PY) -m bench --quick

lint: $(PY)
	$(PY) -m ruff check .
	$(PY) -m pytest -q tests/deploy

clean:
	rm -rf $(VENV) build *.egg-info .pytest_cache
