# socsim — `make run` starts the web service, `make test` runs the whole suite, `make bench` the benchmarks.
# Each target installs what it needs into .venv first (once; again when pyproject.toml changes).

PYTHON ?= python3
VENV   ?= .venv
PY     := $(VENV)/bin/python

.PHONY: run demo test test-fast bench clean

$(VENV)/.installed: pyproject.toml
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e .
	touch $@

$(VENV)/.installed-dev: $(VENV)/.installed
	$(PY) -m pip install --quiet -e '.[dev]'
	touch $@

$(VENV)/.installed-bench: $(VENV)/.installed
	$(PY) -m pip install --quiet -e '.[bench]'
	touch $@

# The web service on http://127.0.0.1:8000 (SQLite file socsim.db here; SOCSIM_* variables configure it).
run: $(VENV)/.installed
	$(VENV)/bin/socsim serve

# The command-line demo run that `make run` used to start.
demo: $(VENV)/.installed
	$(VENV)/bin/socsim run --controller fixed --q 540 --slow-fraction 0.2 --hours 3 --seed 1 --grid 4x4

# Everything (CI runs this).
test: $(VENV)/.installed-dev
	$(PY) -m pytest -n auto --dist worksteal -q

# The fast loop while working: everything but the tests marked slow (long integration, 3 h runs).
test-fast: $(VENV)/.installed-dev
	$(PY) -m pytest -n auto --dist worksteal -q -m "not slow"

bench: $(VENV)/.installed-bench
	$(PY) bench/bench_startup.py
	$(PY) bench/bench_compile.py
	$(PY) bench/bench_firstrun.py
	$(PY) bench/bench_sim.py
	$(PY) bench/bench_grid.py
	$(PY) bench/bench_stages.py
	$(PY) bench/bench_sweep.py
	$(PY) bench/bench_api.py
	$(PY) bench/bench_live.py
	$(PY) bench/bench_hardening.py

clean:
	rm -rf $(VENV) .pytest_cache .hypothesis   # the kernel cache is per machine (core/kernel_cache.py), shared by other checkouts
