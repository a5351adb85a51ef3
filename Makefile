# Everything runs from a venv in .venv, built from the registries on first use.
PYTHON ?= python3
VENV ?= .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed

.PHONY: setup demo test test-all bench clean

MSGS := msg_defs/tether_capture_msgs
MSG_SOURCES := $(wildcard $(MSGS)/msg/*.msg $(MSGS)/srv/*.srv $(MSGS)/action/*.action) $(MSGS)/CMakeLists.txt $(MSGS)/package.xml $(MSGS)/pyproject.toml

# What the compiled core needs is installed first, so that the demo's paths compile while the
# rest installs, which mostly waits on the registry and the message build. The rest leaves these
# installed as they are (nothing pins them lower).
CORE_REQUIREMENTS := $(shell grep -iE '^(numpy|scipy|numba|pyyaml)[<>=~! ]' requirements.txt | sed 's/ *\#.*//')

# What compiles beside the install: the demo's paths for `make demo` (its first result comes
# sooner), every path for `make setup`/`make test` (they need them all: the compile then overlaps
# the install instead of following it).
WARMUP_BESIDE_INSTALL ?= --demo
setup test test-all: WARMUP_BESIDE_INSTALL :=

$(STAMP): requirements.txt setup.py $(MSG_SOURCES)
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	$(PY) -m pip install -q --no-compile $(foreach r,$(CORE_REQUIREMENTS),'$(r)')
	PYTHONPATH=$(CURDIR) $(PY) -m tether_capture.warmup $(WARMUP_BESIDE_INSTALL) & warm=$$!; \
	  $(PY) -m pip install -q --no-compile -r requirements.txt \
	  && $(PY) -m pip install -q --no-build-isolation --force-reinstall --no-deps ./$(MSGS) \
	  && $(PY) -m pip install -q --no-deps -e .; installed=$$?; \
	  wait $$warm && exit $$installed
	touch $(STAMP)

# setup also builds every compiled path into numba's cache (tether_capture/warmup.py), so that no command
# and no test compiles what it uses; the cache is kept per module, so after an edit only the
# modules that depend on the edited one compile again (none after a comment), and the rest loads
# in a few seconds.
setup: $(STAMP)
	$(PY) -m tether_capture.warmup

# The main job: a capture scenario (the Venus optimum of Table 3) through the node suite. It
# compiles only its own paths first (the optional models wait for `make setup` or their first use).
demo: $(STAMP)
	$(PY) -m tether_capture.warmup --demo
	$(VENV)/bin/tether-capture run config/scenarios/table3_venus.yaml

# The default set (CI runs this too). The long reproductions marked slow (about 25 min more on
# 2 cores: Table 4 case 2 twice, the 2,000-flyby extremum property test, the colcon workspace, the
# quick report, a planet added to the YAML, a controller law and a TetherState field added on a copy
# of the package, the full four-process scenario files) no longer fit CI's 10-minute budget:
# `make test-all`.
# Two pytest workers (pytest-xdist), a test file to a worker so that a module's fixtures are built once:
# the ROS tests spend much of their time waiting on other processes, so this halves the wall time on 2 cores.
# `make test TEST_WORKERS=0` runs in one process.
TEST_WORKERS ?= 2
# A test that compiles what the set-up's warm-up did not fails, naming it (test/conftest.py).
test: setup
	TETHER_CAPTURE_NO_TEST_COMPILE=1 $(PY) -m pytest -q -n $(TEST_WORKERS) --dist loadfile

# The long reproductions too (marked slow).
test-all: setup
	$(PY) -m pytest -q -n $(TEST_WORKERS) --dist loadfile -m "slow or not slow"

bench: $(STAMP)
	$(PY) benchmarks/bench_startup.py
	$(PY) benchmarks/bench_core.py
	$(PY) benchmarks/bench_suite.py
	$(PY) benchmarks/bench_record.py
	$(PY) benchmarks/bench_search.py
	$(PY) benchmarks/bench_control.py
	$(PY) benchmarks/bench_montecarlo.py
	$(PY) benchmarks/bench_stepping.py
	$(PY) benchmarks/bench_cross_process.py
	$(PY) benchmarks/bench_setup.py

clean:
	rm -rf $(VENV) out .pytest_cache
