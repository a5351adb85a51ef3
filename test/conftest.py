import os
import random
import tempfile

import pytest

# ROS isolation for the whole test session: our own domain, localhost discovery,
# logs in a temporary directory (set before anything imports rclpy).
os.environ["ROS_DOMAIN_ID"] = str(random.Random(os.getpid()).randint(30, 200))
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ["ROS_LOG_DIR"] = tempfile.mkdtemp(prefix="tether_capture_test_roslog_")

from suite_helpers import paper_flyby  # noqa: E402  (after the ROS environment above)


@pytest.fixture
def venus_optimum():
    return paper_flyby("venus", 95, 0.16, tether_mass=37.1)
