"""Table 2: eqs (35)-(37) against every printed digit of the paper."""
import pytest

from tether_capture import data
from tether_capture.core import Arrival, InputError

# planet: e (3 decimals), dv km/s (3 decimals), m_prop kg (1 decimal), as printed
TABLE2 = {
    "venus": (1.148, 0.362, 104.7), "earth": (1.152, 0.402, 117.1),
    "mars": (1.640, 0.697, 213.9), "jupiter": (1.018, 0.268, 76.2),
    "saturn": (1.048, 0.418, 122.2), "uranus": (1.103, 0.521, 155.0),
    "neptune": (1.062, 0.355, 102.4),
}


@pytest.mark.parametrize("planet", sorted(TABLE2))
def test_table2_every_digit(planet):
    e, dv, mprop = TABLE2[planet]
    ps = data.paper_system()
    arr = data.arrival(planet)
    assert f"{arr.eccentricity:.3f}" == f"{e:.3f}"
    assert f"{arr.capture_delta_v / 1e3:.3f}" == f"{dv:.3f}"
    m = arr.propellant_mass(ps.payload_mass, ps.specific_impulse, ps.standard_gravity)
    assert f"{m:.1f}" == f"{mprop:.1f}"


def test_all_seven_planets_configured():
    assert set(data.planet_names()) == set(TABLE2)


def test_delta_v_reaches_escape_speed():
    # eq (36) is the periapsis burn from the hyperbola to a parabola: after it,
    # the periapsis speed equals the escape speed sqrt(2 mu / r_p)
    arr = data.arrival("venus")
    v_hyp = (2 * arr.mu / arr.periapsis_radius + arr.v_infinity ** 2) ** 0.5
    v_after = v_hyp - arr.capture_delta_v
    assert v_after == pytest.approx((2 * arr.mu / arr.periapsis_radius) ** 0.5, rel=1e-12)


def test_unknown_planet_is_a_clear_error():
    with pytest.raises(InputError, match="planet = 'pluto'.*venus"):
        data.arrival("pluto")


@pytest.mark.parametrize("kw", [dict(mu=0), dict(v_infinity=-1.0), dict(periapsis_radius=float("nan"))])
def test_bad_arrival_values(kw):
    args = dict(mu=3.25e14, v_infinity=2710.0, periapsis_radius=6.55e6)
    args.update(kw)
    with pytest.raises(InputError):
        Arrival(**args)
