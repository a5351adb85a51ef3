"""The paper's readings of Figs. 12a and 13: the capture window and the 0.18-deg inclination change."""
import math

import pytest

from tether_capture.analysis import maps
from tether_capture.core.capture import BOUND_ECCENTRICITY, DESIGN_MARGIN_ECCENTRICITY


def test_fig12a_window_is_the_bound_orbit_window(tmp_path):
    # "only a small range of initial angles for which capture is possible (50 deg < theta0 < 108 deg)":
    # the e2 < 1 window; the design-margin window (e2 < 0.995) lies inside it
    res = maps.sensitivity("venus", 95.0, 0.16, 37.1, tmp_path, theta_step_deg=2.0, rate_step_deg_s=0.05)
    (a, b), = res["bound_windows_deg"]
    assert a == pytest.approx(50.0, abs=1.0) and b == pytest.approx(108.0, abs=1.0)
    (c, d), = res["design_margin_windows_deg"]
    assert a < c < 95.0 < d < b
    # the edges are where min e2 crosses the named thresholds
    for edge, threshold in ((a, BOUND_ECCENTRICITY), (b, BOUND_ECCENTRICITY), (c, DESIGN_MARGIN_ECCENTRICITY)):
        inside = edge + (0.05 if edge in (a, c) else -0.05)
        outside = edge - (0.05 if edge in (a, c) else -0.05)
        assert maps.min_eccentricity("venus", inside, 0.16, 37.1) < threshold
        assert maps.min_eccentricity("venus", outside, 0.16, 37.1) >= threshold


def test_fig13_point_matches_the_eq21_reading():
    # "only slight changes in orbit inclination appear to be possible (0.18 deg for theta0 = 95 deg,
    # phi0 = 13 deg)": eq (21) (the periapsis latitude) gives about 0.17 deg, the inclination from h about 0.32
    r = maps.release_orbit("venus", 95.0, 0.16, 13.0, 37.1)
    assert r["e2_min"] < DESIGN_MARGIN_ECCENTRICITY
    eq21, from_h = math.degrees(r["eq21_rad"]), math.degrees(r["inclination_rad"])
    assert eq21 == pytest.approx(0.18, abs=0.02)
    assert from_h == pytest.approx(0.32, abs=0.02)
    assert abs(eq21 - 0.18) < abs(from_h - 0.18)
    # in plane, both readings vanish
    r0 = maps.release_orbit("venus", 95.0, 0.16, 0.0, 37.1)
    assert r0["inclination_rad"] == pytest.approx(0.0, abs=1e-12) and r0["eq21_rad"] == pytest.approx(0.0, abs=1e-12)
