"""The compiled DOP853 and scipy's solve_ivp give the same answers."""

import pytest

from suite_helpers import paper_flyby
from tether_capture.core import LengthControl, summarize, solve


def _law(fb, nodes):
    return fb.with_control(LengthControl.law(100.0, 10.0, fb.f_start, fb.f_end, nodes))


CASES = {
    "venus optimum": lambda: paper_flyby("venus", 95, 0.16, tether_mass=37.1),
    "mars fast spin": lambda: paper_flyby("mars", 25, 0.40, tether_mass=151.5),
    "jupiter": lambda: paper_flyby("jupiter", 150, 0.19, tether_mass=33.1),
    "out of plane": lambda: paper_flyby("venus", 110, 0.16, tether_mass=37.1, phi0_deg=10.0),
    "out of plane rate": lambda: paper_flyby("venus", 60, 0.16, tether_mass=37.1, phi0_deg=5.0,
                                             phi_rate_deg_s=0.02),
    "varying length": lambda: _law(paper_flyby("venus", 120, 0.16, tether_mass=37.1),
                                   [1.0, 1.03, 0.97, 1.05, 1.0, 0.98, 1.0]),
    "held tension": lambda: paper_flyby("venus", 95, 0.16, tether_mass=37.1).with_control(
        LengthControl(mode=2, held_tension=700.0)),
}


@pytest.mark.compiles     # the held-tension model's plain integration
@pytest.mark.parametrize("name", list(CASES))
def test_compiled_and_scipy_agree(name):
    fb = CASES[name]()
    if name == "held tension":
        fb = type(fb)(fb.conic, fb.system, fb.initial, fb.f_start, -0.6, fb.control)
    a = summarize(solve(fb, "compiled"))
    b = summarize(solve(fb, "scipy"))
    assert a.e2_min == pytest.approx(b.e2_min, abs=1e-7)
    assert a.tension_max == pytest.approx(b.tension_max, rel=1e-6)
    assert a.f_at_e2_min == pytest.approx(b.f_at_e2_min, abs=1e-3)


def test_dense_output_matches_scipy_interpolant():
    fb = paper_flyby("venus", 95, 0.16, tether_mass=37.1)
    a = solve(fb, "compiled")
    b = solve(fb, "scipy")
    for f in (-1.9, -0.5, 0.01, 1.3):
        assert a.state_at(f) == pytest.approx(b.state_at(f), rel=1e-6, abs=1e-7)


def test_tighter_tolerance_converges():
    fb = paper_flyby("venus", 95, 0.16, tether_mass=37.1)
    a = summarize(solve(fb, rtol=1e-9, atol=1e-9))
    b = summarize(solve(fb, rtol=1e-12, atol=1e-12))
    assert a.e2_min == pytest.approx(b.e2_min, abs=1e-8)
