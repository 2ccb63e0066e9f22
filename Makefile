# Two commands do everything on a fresh clone (Python 3.11+, pip, make):
#   make reproduce   install, then regenerate the paper's evidence into results/paper/
#   make test        install, then run the test suite
PYTHON ?= python3
VENV ?= .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: install reproduce test benchmark clean

install: $(STAMP)

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[test]'
	touch $(STAMP)

reproduce: install
	$(BIN)/fara-drake reproduce

test: install
	$(BIN)/python -m pytest -n auto --dist loadgroup

clean:
	rm -rf $(VENV) results build *.egg-info
