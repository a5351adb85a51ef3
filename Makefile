# Everything runs from a venv in .venv, built from the registries on first use.
PYTHON ?= python3
VENV ?= .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed

.PHONY: setup demo test test-all bench clean

MSGS := msg_defs/tether_capture_msgs
MSG_SOURCES := $(wildcard $(MSGS)/msg/*.msg $(MSGS)/srv/*.srv $(MSGS)/action/*.action) $(MSGS)/CMakeLists.txt $(MSGS)/package.xml $(MSGS)/pyproject.toml

# The install runs in three parts, so that the two long chains of work, the numba compile of the
# demo's paths and the message package's C build, each start as soon as what they need is there:
# first the compiled core's four packages (the warm-up then compiles beside everything else), then
# what the message build needs (the section of requirements.txt so headed), then the message build
# beside the rest of requirements.txt, `pip install -e .` and the venv's byte-compile. The later
# parts leave the earlier ones' packages as they are: the rest is installed under a constraints file
# of what is installed when it starts (so nothing the message build is using changes under it).
CORE_REQUIREMENTS := $(shell grep -iE '^(numpy|scipy|numba|pyyaml)[<>=~! ]' requirements.txt | sed 's/ *\#.*//')
MSG_BUILD_REQUIREMENTS := $(shell awk '/^\# building msg_defs/{f=1;next} /^\#/{f=0} f && NF{sub(/ *\#.*/,""); print}' requirements.txt)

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
	  $(PY) -m pip install -q --no-compile $(foreach r,$(MSG_BUILD_REQUIREMENTS),'$(r)') \
	  && { $(PY) -m pip install -q --no-build-isolation --force-reinstall --no-deps ./$(MSGS) & msgs=$$!; \
	       $(PY) -m pip list -q --format=freeze --exclude-editable > $(VENV)/.constraints \
	       && $(PY) -m pip install -q --no-compile -r requirements.txt -c $(VENV)/.constraints \
	       && $(PY) -m pip install -q --no-deps -e . \
	       && $(PY) -m compileall -q -j 0 -x '/tests/' $(VENV)/lib; rest=$$?; \
	       wait $$msgs && test $$rest -eq 0; }; installed=$$?; \
	  wait $$warm && exit $$installed
	$(PY) -m compileall -q -j 0 $(VENV)/lib/python*/site-packages/tether_capture_msgs
	touch $(STAMP)

# The install above byte-compiles the venv's modules once (the message package's after its build,
# which ends later; not the installed packages' own test suites, which nothing here imports: a
# quarter of the venv's source), and setup the package's own (pip's
# --no-compile saves that time while installing, and an environment with PYTHONDONTWRITEBYTECODE
# never writes a .pyc on import): without it,
# every process compiles numpy, numba, scipy and rclpy from source as it imports them, about
# half of a node's start.
# setup also builds every compiled path into numba's cache (tether_capture/warmup.py), so that no command
# and no test compiles what it uses; the cache is kept per module, so after an edit only the
# modules that depend on the edited one compile again (none after a comment), and the rest loads
# in a few seconds.
setup: $(STAMP)
	$(PY) -m compileall -q tether_capture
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
# A third worker was measured side by side and not taken: 8 % more CPU (its collection, its own module
# fixtures), no shorter wall time, and a fixed 30-s wait in a ROS test ran out (docs/performance.md).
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
