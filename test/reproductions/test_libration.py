"""Free in-plane libration (eq 34): Fig. 4a's turning point and the tumbling threshold of Ref. 24."""
import math

import pytest

from tether_capture import data
from tether_capture.core import Conic, InputError, extrema, libration as LIB

VENUS = data.arrival("venus")
JUPITER = data.arrival("jupiter")


def test_turning_point_moves_toward_periapsis_as_e_goes_to_1():
    # Fig. 4a: "a dramatic change at, or slightly following, the passage through periapsis ... For
    # eccentricities closer to 1, the change from negative to positive swing rate occurs closer to periapsis"
    tps = [LIB.turning_point(e, VENUS.mu, VENUS.periapsis_radius) for e in (1.1, 1.5, 2.0)]
    fs = [tp.true_anomaly for tp in tps]
    assert 0.0 <= fs[0] < fs[1] < fs[2]
    assert all(tp.theta < 0.0 for tp in tps)          # the swing before it is negative
    # "the tether spin rate increases with orbit eccentricity after the passage through periapsis"
    assert 0.0 < tps[0].final_rate < tps[1].final_rate < tps[2].final_rate


def test_turning_point_is_the_least_theta_where_the_rate_changes_sign():
    tp = LIB.turning_point(1.5, VENUS.mu, VENUS.periapsis_radius)
    sol = LIB.libration(1.5, *LIB.FIG4_SPAN, VENUS.mu, VENUS.periapsis_radius)
    d = 1e-4
    assert sol.state_at(tp.true_anomaly - d)[1] < 0.0 < sol.state_at(tp.true_anomaly + d)[1]


def test_eq34_does_not_depend_on_the_planet():
    # theta(f) obeys eq (34), which holds the eccentricity alone
    a = LIB.turning_point(1.5, VENUS.mu, VENUS.periapsis_radius)
    b = LIB.turning_point(1.5, JUPITER.mu, JUPITER.periapsis_radius)
    assert a.true_anomaly == pytest.approx(b.true_anomaly, abs=1e-7)
    assert a.theta == pytest.approx(b.theta, abs=1e-8)


def test_first_exceedance_of_a_small_libration_on_a_circular_orbit():
    # e = 0, small amplitude: theta = (w0 / sqrt(3)) sin(sqrt(3) f) with w0 = theta'(0); the first
    # crossing of half the amplitude is at sqrt(3) f = pi / 6
    w0 = 2e-4
    circ = Conic(VENUS.mu, 0.0, VENUS.periapsis_radius)   # initial rates are d/dt
    sol = LIB.libration(0.0, 0.0, 2.0, VENUS.mu, VENUS.periapsis_radius,
                        theta_rate0=w0 * circ.anomaly_rate(0.0))
    amplitude = w0 / math.sqrt(3.0)
    f = LIB.first_exceedance(sol, extrema.Q_THETA, 0.5 * amplitude)
    assert f == pytest.approx(math.pi / 6.0 / math.sqrt(3.0), rel=1e-6)
    assert LIB.first_exceedance(sol, extrema.Q_THETA, 1.01 * amplitude) is None


def test_libration_below_and_tumbling_above_about_031():
    # "The librations become chaotic at orbit eccentricities of about 0.31 (Ref. 24), which coincides with
    # the eccentricity required to cause an initially radially aligned tether at periapsis to start tumbling"
    low = LIB.tumbling(0.25, VENUS.mu, VENUS.periapsis_radius)
    high = LIB.tumbling(0.40, VENUS.mu, VENUS.periapsis_radius)
    assert not low.tumbles and low.max_abs_theta < math.radians(90.0)
    assert high.tumbles and 0.0 < high.onset_orbits < LIB.TUMBLE_ORBITS
    # at the onset |theta| is 90 deg
    sol = LIB.libration(0.40, 0.0, high.onset_true_anomaly + 0.1, VENUS.mu, VENUS.periapsis_radius)
    assert abs(sol.state_at(high.onset_true_anomaly)[0]) == pytest.approx(0.5 * math.pi, abs=1e-8)


def test_tumbling_threshold_is_about_031():
    threshold, scan = LIB.tumbling_threshold(VENUS.mu, VENUS.periapsis_radius)
    assert threshold == pytest.approx(0.31, abs=0.01)
    assert all(t.tumbles for t in scan if t.eccentricity >= threshold)
    assert not any(t.tumbles for t in scan if t.eccentricity < threshold)


def test_tumbling_needs_an_ellipse():
    with pytest.raises(InputError):
        LIB.tumbling(1.2, VENUS.mu, VENUS.periapsis_radius)
