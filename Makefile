# The README's two commands: `make sitl` and `make test`. Both create .venv on their own.
PYTHON ?= python3
VENV   ?= .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed
ARGS   ?=
# two pytest workers: the tests pick free ports and temporary directories, so they run side by side;
# a file stays on one worker (its shared set-ups are made once)
PYTEST_PAR ?= -n 2 --dist loadfile

.PHONY: sitl test bench study clean

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[test]'
	touch $(STAMP)

sitl: $(STAMP)
	$(VENV)/bin/minirotor sitl $(ARGS)

test: $(STAMP)
	$(PY) -m pytest -q $(PYTEST_PAR) $(ARGS)

bench: $(STAMP)
	for b in benchmarks/*.py; do $(PY) $$b || exit 1; done

study: $(STAMP)
	$(VENV)/bin/minirotor study estimators --out out/study $(ARGS)

clean:
	rm -rf $(VENV) out sitl-work .pytest_cache
