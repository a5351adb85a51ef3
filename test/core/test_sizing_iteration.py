"""The one sizing iteration of eqs (30)-(31), core.sizing.iterate_area, on a peak tension known in
closed form: T_max(A) = T0 + c A (a tether whose own load grows with its cross-section) has the fixed
point A* = F T0 / (sigma - F c), which the iteration reaches from A = 0; with F c >= sigma there is
none and A grows without bound."""
import math

import pytest

from tether_capture.core import Material
from tether_capture.core.sizing import iterate_area

MATERIAL = Material(4e9, 970.0, 1.5)


def test_the_iteration_reaches_the_closed_form_fixed_point():
    t0, c = 2000.0, 1e9   # N, N/m^2: F c / sigma = 0.375
    area, iterations, converged = iterate_area(lambda a: t0 + c * a, MATERIAL, 0.0, 1e-12, 200)
    expected = 1.5 * t0 / (4e9 - 1.5 * c)
    assert converged and 1 < iterations < 200
    assert area == pytest.approx(expected, rel=1e-11)


def test_a_load_that_outgrows_the_strength_does_not_converge():
    area, iterations, converged = iterate_area(lambda a: 1.0 + 3e9 * a, MATERIAL, 0.0, 1e-9, 30)
    # A_{n+1} = F / sigma + 1.125 A_n: geometric growth, about 260 times the first step after 30
    assert not converged and iterations == 30 and area > 200 * 1.5 / 4e9


def test_a_tether_that_carries_nothing_stops_at_once():
    area, iterations, converged = iterate_area(lambda a: -5.0, MATERIAL)
    assert area < 0.0 and iterations == 1 and not converged and math.isfinite(area)
