# The README's two commands: `make sitl` and `make test`. Both create .venv on their own.
PYTHON ?= python3
VENV   ?= .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed
ARGS   ?=
# three pytest workers on two cores: the tests pick free ports and temporary directories, so they run side
# by side, and many of them wait on wall-clock-paced flights and ground-station timeouts, which a third
# worker fills (the common tests: 70 s against 84 s with two workers, 77 s with four); a file stays on one
# worker (its shared set-ups are made once)
PYTEST_PAR ?= -n 3 --dist loadfile

.PHONY: sitl test bench study clean chromium

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[test]'
	touch $(STAMP)

sitl: $(STAMP)
	$(VENV)/bin/minirotor sitl $(ARGS)

test: $(STAMP) chromium
	$(PY) -m pytest -q $(PYTEST_PAR) $(ARGS)

# The browser tests (tests/gui) drive Debian's Chromium: Playwright cannot download a browser here.
chromium:
	@if [ -x /usr/bin/chromium ] || [ -n "$$MINIROTOR_CHROMIUM" ]; then :; \
	elif [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then \
	  echo "make: installing chromium for the browser tests (apt-get install -y chromium)"; \
	  DEBIAN_FRONTEND=noninteractive apt-get install -y -q chromium >/dev/null 2>&1 || \
	  { DEBIAN_FRONTEND=noninteractive apt-get update -q >/dev/null 2>&1 && \
	    DEBIAN_FRONTEND=noninteractive apt-get install -y -q chromium >/dev/null 2>&1; } || \
	  echo "make: apt-get could not install chromium: the browser tests will skip (and fail under CI=true)"; \
	else \
	  echo "make: no /usr/bin/chromium, and installing it needs root and apt-get: run 'sudo apt-get install chromium'" \
	       "or set MINIROTOR_CHROMIUM=/path/to/chromium; the browser tests will skip (and fail under CI=true)"; \
	fi

bench: $(STAMP)
	for b in benchmarks/*.py; do $(PY) $$b || exit 1; done

study: $(STAMP)
	$(VENV)/bin/minirotor study estimators --out out/study $(ARGS)

clean:
	rm -rf $(VENV) out sitl-work .pytest_cache
