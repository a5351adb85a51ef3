"""Table 3 at its tabulated initial conditions, and the Venus optimum's Fig. 10."""
import math

import pytest

from suite_helpers import TABLE3, paper_flyby
from tether_capture import data
from tether_capture.core import size_tether


@pytest.mark.parametrize("planet", list(TABLE3))
def test_table3_row(planet):
    th, rate, d_mm, mt, saving = TABLE3[planet]
    r = size_tether(paper_flyby(planet, th, rate), data.paper_system().material)
    assert r.converged
    assert r.tether_mass == pytest.approx(mt, rel=5e-3)
    assert r.diameter * 1e3 == pytest.approx(d_mm, rel=2e-3)
    assert r.e2_min < 0.995
    assert r.tension_min > 0.0


def test_venus_release_near_periapsis_and_peak_tension():
    th, rate, *_ = TABLE3["venus"]
    r = size_tether(paper_flyby("venus", th, rate), data.paper_system().material)
    # Fig. 10a: minimum of e2 at the closest approach; Fig. 10b: peak just over 1000 N
    assert abs(math.degrees(r.f_at_e2_min)) < 10.0
    assert 1000.0 < r.tension_max < 1100.0
    assert abs(math.degrees(r.f_at_tension_max)) < 10.0


def test_sizing_iterations_and_tolerance():
    th, rate, *_ = TABLE3["earth"]
    r = size_tether(paper_flyby("earth", th, rate), data.paper_system().material)
    # A = F Tmax / sigma holds at the converged point (eq 30)
    ps = data.paper_system()
    assert r.area == pytest.approx(ps.material.safety_factor * r.tension_max / ps.material.strength, rel=1e-6)
    # global searches of Tmax: A = 0, then at the fixed point with the peak held (core/sizing.py), which
    # the search at that mass confirms (or a moved peak asks for more)
    assert 2 <= r.iterations <= 12
