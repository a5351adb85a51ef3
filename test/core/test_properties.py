"""Property-based tests of the core (hypothesis): finite results and invariants; clean errors."""
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings, strategies as st

from tether_capture import data
from tether_capture.core import (BODY_MAIN, BODY_PAYLOAD, Flyby, InitialConditions, InputError, TetherSystem,
                                 elements_of, point_elements, solve, summarize)
from tether_capture.core import kernels as K

planets = st.sampled_from(data.PLANETS)
systems = st.tuples(st.floats(500.0, 5e4), st.floats(20.0, 5e3), st.floats(0.0, 300.0), st.floats(5e3, 1.5e5))
initials = st.tuples(st.floats(0.0, 2 * math.pi), st.floats(-0.3, 0.3), st.floats(-0.4, 0.4), st.floats(-0.02, 0.02))

SETTINGS = settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])


def _flyby(planet, sysv, icv):
    m1, m2, mt, L = sysv
    th, rate, ph, phr = icv
    ps = data.paper_system()
    return Flyby.hyperbolic(data.arrival(planet), TetherSystem(m1, m2, L, mt),
                            InitialConditions(th, math.radians(rate), ph, math.radians(phr)),
                            ps.asymptote_margin_rad)


@SETTINGS
@given(planets, systems, initials, st.floats(0.05, 0.95))
def test_random_flybys_are_finite_and_keep_the_invariants(planet, sysv, icv, where):
    fb = _flyby(planet, sysv, icv)
    sol = solve(fb)
    s = summarize(sol)
    assert all(math.isfinite(v) for v in (s.e2_min, s.tension_max, s.tension_min, s.f_at_e2_min))
    assert np.all(np.isfinite(sol.ys))
    f = fb.f_start + where * (fb.f_end - fb.f_start)
    y = sol.state_at(f)
    mu = sol.p[K.P_MU]
    # the centre of mass's osculating elements are its conic's
    cm = point_elements(*fb.conic.state(f), mu)
    assert cm["e"] == pytest.approx(fb.conic.eccentricity, rel=1e-9)
    assert cm["periapsis_m"] == pytest.approx(fb.conic.periapsis_radius, rel=1e-9)
    # the end masses' specific energies straddle the centre of mass's whenever the
    # first-order (opposite-sign) terms outweigh the second-order (same-sign) ones
    e1 = elements_of(f, y, sol.p, BODY_MAIN)["energy_j_kg"]
    e2 = elements_of(f, y, sol.p, BODY_PAYLOAD)["energy_j_kg"]
    R = fb.conic.radius(f)
    fd = fb.conic.anomaly_rate(f)
    r1, r2 = fb.system.distances()
    omega2 = (fd * (1 + y[1])) ** 2 + (fd * y[3]) ** 2
    second = (omega2 + 3 * mu / R ** 3) * max(r1, r2) ** 2
    if abs(e1 - e2) > 20 * second:
        assert min(e1, e2) < cm["energy_j_kg"] < max(e1, e2)
    # with a massless tether the mass-weighted end energies equal the centre's to second order
    if fb.system.tether_mass == 0.0:
        m1, m2 = fb.system.main_mass, fb.system.payload_mass
        assert abs((m1 * e1 + m2 * e2) / (m1 + m2) - cm["energy_j_kg"]) <= 2 * second


bad = st.one_of(st.just(float("nan")), st.just(float("inf")), st.just(-float("inf")), st.floats(-1e9, 0.0))


@SETTINGS
@given(bad, st.integers(0, 3))
def test_random_invalid_systems_are_refused(value, which):
    args = [8000.0, 800.0, 1e5, 10.0]
    if which == 3 and value == 0.0:
        return   # a massless tether is valid
    args[which] = value
    with pytest.raises(InputError) as exc:
        TetherSystem(*args)
    assert "\n" not in str(exc.value) and "allowed" in str(exc.value)


@SETTINGS
@given(st.one_of(st.just(float("nan")), st.just(float("inf")), st.floats(-1e6, -1e-9)))
def test_random_invalid_initial_rates_and_angles(value):
    with pytest.raises(InputError):
        InitialConditions(theta=0.0, theta_rate=0.0, phi=value if not math.isfinite(value) else 2.0,
                          length_ratio=value)
