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

from suite_helpers import paper_flyby  # noqa: E402  (after the ROS environment above)


@pytest.fixture
def venus_optimum():
    return paper_flyby("venus", 95, 0.16, tether_mass=37.1)
