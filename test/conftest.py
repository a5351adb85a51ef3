import math
import os
import random
import tempfile

import pytest

# ROS isolation for the whole test session: our own domain, localhost discovery,
# logs in a temporary directory (set before anything imports rclpy).
os.environ["ROS_DOMAIN_ID"] = str(random.Random(os.getpid()).randint(30, 200))
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ["ROS_LOG_DIR"] = tempfile.mkdtemp(prefix="tether_capture_test_roslog_")

from tether_capture import data
from tether_capture.core import Flyby, InitialConditions

# Table 3 of the paper (100-km tether): theta0 deg, rate deg/s, d mm, mt kg, % saving.
TABLE3 = {
    "venus": (95, 0.16, 0.6979, 37.1, 64.6),
    "earth": (340, 0.19, 0.7780, 46.1, 60.6),
    "mars": (25, 0.40, 1.410, 151.5, 29.2),
    "jupiter": (150, 0.19, 0.6594, 33.1, 56.6),
    "saturn": (25, 0.28, 0.9394, 67.2, 45.0),
    "uranus": (225, 0.33, 1.1195, 95.5, 38.4),
    "neptune": (190, 0.21, 0.7331, 40.9, 60.1),
}


def paper_flyby(planet, theta0_deg, rate_deg_s, length_m=None, tether_mass=0.0, phi0_deg=0.0,
                phi_rate_deg_s=0.0, control=None):
    ps = data.paper_system()
    ic = InitialConditions(math.radians(theta0_deg), math.radians(rate_deg_s),
                           math.radians(phi0_deg), math.radians(phi_rate_deg_s))
    fb = Flyby.hyperbolic(data.arrival(planet), ps.system(length_m, tether_mass), ic,
                          ps.asymptote_margin_rad)
    return fb if control is None else fb.with_control(control)


@pytest.fixture
def venus_optimum():
    return paper_flyby("venus", 95, 0.16, tether_mass=37.1)
