# Two commands work on a fresh machine with Python >= 3.10 and make:
#   make reproduce   set up .venv, install, run the paper reproduction into results/
#   make test        set up .venv, install with test extras, run the test suite
PYTHON ?= python3
VENV   ?= .venv
PY      = $(VENV)/bin/python
OUT    ?= results
ARGS   ?=

.PHONY: reproduce test test-all install install-test clean

$(PY):
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip

$(VENV)/.installed: $(PY) pyproject.toml
	$(PY) -m pip install -q -e .
	touch $@

$(VENV)/.installed-test: $(PY) pyproject.toml
	$(PY) -m pip install -q -e '.[test,dask]'
	touch $@ $(VENV)/.installed

install: $(VENV)/.installed
install-test: $(VENV)/.installed-test

reproduce: install
	$(VENV)/bin/wagon-inverse reproduce --out $(OUT) $(ARGS)

test: install-test
	$(PY) -m pytest -q -m "not slow" $(ARGS)

test-all: install-test
	$(PY) -m pytest -q $(ARGS)

clean:
	rm -rf $(VENV) $(OUT) .pytest_cache
