import os
import random
import tempfile

import pytest

# ROS isolation for the whole test session: our own domain, localhost discovery,
# logs in a temporary directory (set before anything imports rclpy).
# Under `pytest -n N` each worker (PYTEST_XDIST_WORKER = gw0, gw1, ...) takes the next domain after
# one drawn from the controlling process's pid, so the workers never share a domain.
_WORKER = os.environ.get("PYTEST_XDIST_WORKER", "")
_BASE_DOMAIN = random.Random(os.getppid() if _WORKER else os.getpid()).randint(30, 190)
os.environ["ROS_DOMAIN_ID"] = str(_BASE_DOMAIN + (int(_WORKER[2:]) if _WORKER else 0))
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ["ROS_LOG_DIR"] = tempfile.mkdtemp(prefix="tether_capture_test_roslog_")

from suite_helpers import COMPILED, PATIENT_TIMEOUT_S, paper_flyby, record_compiles  # noqa: E402  (after the ROS environment above)

# --- the lockstep watchdog does not depend on the machine's speed ------------------------------
# The watchdog (command_timeout_s, wall time) integrates a step on the held tension when an answer
# is late, which changes the run. A busy machine can hold a process longer than the 2-s default
# (it did, under load 19-23, inside an in-process suite), so in this test session a scenario that
# does not set command_timeout_s waits PATIENT_TIMEOUT_S: no lockstep run can depend on the clock. The
# watchdog's own tests set theirs; a run in another process gets suite_helpers.PATIENT_ARGS.
from dataclasses import replace as _replace  # noqa: E402

from tether_capture import scenario as _scenario  # noqa: E402

for _table in (_scenario.SCHEMA, _scenario.ALL_SCHEMA):     # the tables the scenarios and nodes read
    _table["command_timeout_s"] = _replace(_table["command_timeout_s"], default=PATIENT_TIMEOUT_S)


@pytest.fixture
def venus_optimum():
    return paper_flyby("venus", 95, 0.16, tether_mass=37.1)


# --- what compiles at test time ---------------------------------------------------------------
# `make setup` compiles every path the commands and tests use (tether_capture/warmup.py); a test
# that compiles anything else says so with @pytest.mark.compiles. Each numba compilation (not a
# cache load) during a test is recorded; with TETHER_CAPTURE_NO_TEST_COMPILE=1 (set by `make
# test`) a test not so marked that compiled fails, naming what it compiled, so a path missing from
# the warm-up shows up as a failure and not as minutes of compiling inside the suite.
@pytest.hookimpl(tryfirst=True)
def pytest_runtest_setup(item):
    record_compiles()
    item._compiled_before = len(COMPILED)     # before the test's fixtures: they count too


@pytest.fixture(autouse=True)
def _no_compile_at_test_time(request):
    yield
    compiled = COMPILED[getattr(request.node, "_compiled_before", len(COMPILED)):]
    if compiled and request.node.get_closest_marker("compiles") is None \
            and os.environ.get("TETHER_CAPTURE_NO_TEST_COMPILE") == "1":
        pytest.fail("compiled at test time (missing from tether_capture/warmup.py's paths, or mark the test "
                    f"@pytest.mark.compiles): {', '.join(sorted(set(compiled)))}", pytrace=False)
