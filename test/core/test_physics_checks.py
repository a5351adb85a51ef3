"""Checks that come from physics, not from the paper or from this code's output."""
import math

import numpy as np
import pytest

from suite_helpers import paper_flyby
from tether_capture.core import (BODY_MAIN, BODY_PAYLOAD, Conic, Flyby, InitialConditions,
                                 LengthControl, TetherSystem, elements_of, point_elements, solve)
from tether_capture.core import kernels as K

MU = 3.986e14
R_CIRC = 7.0e6


def _crossing_times(sol, index, conic, n_grid=20000):
    """Times of the upward zero crossings of state[index] on the dense solution."""
    fs = np.linspace(sol.f_start, sol.f_end, n_grid)
    vals = np.array([sol.state_at(f)[index] for f in fs])
    times = []
    for k in np.nonzero((vals[:-1] < 0) & (vals[1:] >= 0))[0]:
        a, b = fs[k], fs[k + 1]
        for _ in range(60):  # bisection on the continuous solution
            m = 0.5 * (a + b)
            if sol.state_at(m)[index] < 0:
                a = m
            else:
                b = m
        times.append(conic.time_from_periapsis(0.5 * (a + b)))
    return np.array(times)


@pytest.mark.parametrize("which,index,divisor", [("in-plane", 0, math.sqrt(3.0)), ("out-of-plane", 2, 2.0)])
def test_circular_orbit_small_libration_periods(which, index, divisor):
    conic = Conic(MU, 0.0, R_CIRC)
    system = TetherSystem(8000.0, 800.0, 10e3, 5.0)
    ic = InitialConditions(theta=0.01) if index == 0 else InitialConditions(phi=0.01)
    fb = Flyby(conic, system, ic, 0.0, 12 * math.pi)
    sol = solve(fb)
    times = _crossing_times(sol, index, conic)
    assert len(times) >= 5
    period = np.mean(np.diff(times))
    assert period == pytest.approx(conic.period / divisor, rel=1e-3)


@pytest.mark.parametrize("ecc", [0.0, 0.3, 0.9, 1.0, 1.148, 2.5])
def test_time_true_anomaly_round_trip(ecc):
    conic = Conic(MU, ecc, R_CIRC)
    lim = conic.asymptote_anomaly if ecc >= 1 else 3.0
    for f in np.linspace(-0.95 * lim, 0.95 * lim, 13):
        t = conic.time_from_periapsis(f)
        assert conic.true_anomaly_at(t) == pytest.approx(f, abs=1e-10)
        # dt/df = 1 / fdot: the time law agrees with eq (12)
        h = 1e-6
        dtdf = (conic.time_from_periapsis(f + h) - conic.time_from_periapsis(f - h)) / (2 * h)
        assert dtdf == pytest.approx(1.0 / conic.anomaly_rate(f), rel=1e-6)


def test_ellipse_period_from_time_law():
    conic = Conic(MU, 0.4, R_CIRC)
    assert conic.time_from_periapsis(2 * math.pi) - conic.time_from_periapsis(0.0) == pytest.approx(
        conic.period, rel=1e-12)
    assert conic.true_anomaly_at(conic.period * 2.25) == pytest.approx(4 * math.pi + conic.true_anomaly_at(
        conic.period * 0.25), abs=1e-10)


@pytest.mark.parametrize("ecc", [0.0, 0.5, 1.148])
def test_centre_of_mass_elements_equal_its_conic(ecc):
    conic = Conic(MU, ecc, R_CIRC)
    for f in (-1.0, 0.0, 0.7):
        el = point_elements(*conic.state(f), MU)
        assert el["e"] == pytest.approx(ecc, abs=1e-12)
        assert el["periapsis_m"] == pytest.approx(R_CIRC, rel=1e-12)
        if ecc != 1.0:
            assert el["a_m"] == pytest.approx(conic.semi_major_axis, rel=1e-10)
        assert el["i_rad"] == pytest.approx(0.0, abs=1e-12)


def _varying_flyby():
    ctl = LengthControl.law(100.0, 10.0, -2.0, 2.0, [1.0, 1.05, 0.95, 1.02, 1.0])
    fb = paper_flyby("venus", 110, 0.16, tether_mass=37.1, phi0_deg=10.0, phi_rate_deg_s=0.01)
    return fb.with_control(LengthControl.law(100.0, 10.0, fb.f_start, fb.f_end, ctl.node_length_ratio))


@pytest.mark.parametrize("body", [BODY_MAIN, BODY_PAYLOAD])
def test_velocity_eq17_is_time_derivative_of_eq16(body):
    fb = _varying_flyby()
    sol = solve(fb)
    p = sol.p
    for f in np.linspace(fb.f_start + 0.1, fb.f_end - 0.1, 7):
        h = 1e-5
        pos_p, pos_m, pos, vel = np.empty(3), np.empty(3), np.empty(3), np.empty(3)
        K.body_state(f + h, sol.state_at(f + h), p, body, pos_p, vel)
        K.body_state(f - h, sol.state_at(f - h), p, body, pos_m, vel)
        K.body_state(f, sol.state_at(f), p, body, pos, vel)
        dt = fb.conic.time_from_periapsis(f + h) - fb.conic.time_from_periapsis(f - h)
        fd_vel = (pos_p - pos_m) / dt
        assert np.allclose(fd_vel, vel, rtol=1e-6, atol=1e-6 * np.linalg.norm(vel))


def test_mass_weighted_positions_give_the_centre_of_mass():
    fb = _varying_flyby()
    sol = solve(fb)
    p = sol.p
    m1, m2, mt = p[K.P_M1], p[K.P_M2], p[K.P_MT]
    for f in (-1.5, 0.0, 1.2):
        y = sol.state_at(f)
        p1, p2, v = np.empty(3), np.empty(3), np.empty(3)
        K.body_state(f, y, p, BODY_MAIN, p1, v)
        K.body_state(f, y, p, BODY_PAYLOAD, p2, v)
        centroid = 0.5 * (p1 + p2)  # uniform tether
        cm = (m1 * p1 + m2 * p2 + mt * centroid) / (m1 + m2 + mt)
        assert np.allclose(cm, fb.conic.state(f)[0], rtol=0, atol=1e-6)


def test_end_mass_energies_straddle_the_centre_of_mass():
    sol = solve(paper_flyby("venus", 95, 0.16, tether_mass=37.1))
    f = 0.3
    y = sol.state_at(f)
    e1 = elements_of(f, y, sol.p, BODY_MAIN)["energy_j_kg"]
    e2 = elements_of(f, y, sol.p, BODY_PAYLOAD)["energy_j_kg"]
    cm = point_elements(*sol.flyby.conic.state(f), sol.p[K.P_MU])["energy_j_kg"]
    assert min(e1, e2) < cm < max(e1, e2)


def test_rigid_tension_law_holds_length():
    fb = paper_flyby("venus", 95, 0.16, tether_mass=37.1)
    fb = fb.with_control(LengthControl.law(100.0, 10.0, fb.f_start, fb.f_end, [1.0, 1.0]))
    sol = solve(fb)
    lam = sol.ys[:, 4]
    assert np.max(np.abs(lam - 1.0)) < 1e-9


@pytest.mark.compiles     # end_tensions called from Python on its own arrays
def test_fixed_length_control_tension_matches_end_tension():
    # With a fixed length, eq (15)'s control tension is the tension needed to hold m1
    # on its circle: it agrees with eq (28) up to the linearised gravity gradient.
    sol = solve(paper_flyby("venus", 95, 0.16, tether_mass=37.1))
    for f in (-1.0, 0.0, 1.0):
        y = sol.state_at(f)
        t1, _ = K.end_tensions(f, y, sol.p)
        tc = K.control_tension(f, y, sol.p, sol.node_f, sol.node_lambda)
        assert tc == pytest.approx(t1, rel=1e-3)
        assert K.tension_cm(f, y, sol.p) > t1  # eq (29) peaks at the centre of mass


def test_the_released_bodies_dot_product_is_the_same_on_every_machine():
    """conic.dot3 (the released bodies' vector algebra) is the fused accumulation
    fma(a2, b2, fma(a1, b1, a0 b0)), each step rounded once, computed here exactly with fractions:
    not whatever BLAS kernel numpy's ``@`` reaches on this CPU (with or without fused adds)."""
    from fractions import Fraction

    import numpy as np

    from tether_capture.core.conic import dot3

    def fma(x, y, z):
        return float(Fraction(x) * Fraction(y) + Fraction(z))   # correctly rounded

    rng = np.random.default_rng(26)
    differs_from_plain = 0
    for _ in range(500):
        a, b = rng.normal(size=3) * 1e6, rng.normal(size=3) * 1e4
        exact = fma(a[2], b[2], fma(a[1], b[1], float(a[0] * b[0])))
        assert dot3(a, b) == exact
        differs_from_plain += exact != (a[0] * b[0] + a[1] * b[1]) + a[2] * b[2]
    assert differs_from_plain > 50        # the two roundings are distinguishable: the check can fail
