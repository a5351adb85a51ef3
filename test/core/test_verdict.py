"""The one verdict (core/capture.py): captured only when the run is physically valid up to the
release, otherwise the first violated condition in one line; inputs that cannot be a flyby are
refused at the boundary. Reference values from physics and the planets' published data."""
import json
import math

import pytest

from tether_capture import cli, data
from tether_capture.core import Arrival, Flyby, InitialConditions, simulate
from tether_capture.core.capture import (Validity, check_flyby, judge, length_limit, periapsis_range,
                                         run_verdict, v_infinity_floor)
from tether_capture.core.flyby import run_validity, validity

VENUS = data.heliocentric("venus")


def _valid(**changes):
    v = dict(start_radius=3.4e7, sphere_of_influence=6.2e8, lowest_center_radius=6.55e6, longest_length=1e5,
             clearance_radius=6.2018e6, tension_min=1.0, f_slack=None, payload_periapsis=6.5e6)
    v.update(changes)
    return Validity(**v)


def test_the_first_violated_condition_is_named_in_order():
    assert judge("margin", 0.99, _valid()).captured
    everything_wrong = _valid(start_radius=1e9, longest_length=1e6, tension_min=-5.0, f_slack=-1.0,
                              payload_periapsis=6.0e6)
    order = []
    v = everything_wrong
    for fix in (dict(start_radius=3.4e7), dict(longest_length=1e5), dict(tension_min=1.0, f_slack=None),
                dict(payload_periapsis=6.5e6)):
        verdict = judge("margin", 0.99, v)
        assert not verdict.captured and not verdict.valid and verdict.reason.startswith("invalid: ")
        order.append(verdict.condition)
        v = Validity(**{**v.__dict__, **fix})
    assert order == ["sphere", "clearance", "slack", "impact"]
    assert judge("margin", 0.99, v).captured


def test_a_valid_run_that_misses_the_rule_is_not_captured_and_says_by_how_much():
    v = judge("margin", 0.9961, _valid())
    assert v.valid and not v.captured and v.reason == "not captured: e2 = 0.996100 >= 0.995"
    s = judge("stable", 0.999, _valid(), apoapsis_hill_ratio=0.7)
    assert s.valid and not s.captured and "0.700 Hill radii > 0.5" in s.reason
    assert run_verdict(None).reason == "not captured: no release"
    assert run_verdict(0.99, fault=3, slack=True).condition == "slack"


def test_sphere_of_influence_and_hill_radius_are_the_published_ones():
    # Venus: r_SOI = a (m/M)^(2/5) = 0.616 million km, r_H = 1.011 million km (textbook values)
    assert VENUS.sphere_of_influence == pytest.approx(6.16e8, rel=2e-3)
    assert VENUS.hill_radius == pytest.approx(1.011e9, rel=2e-3)
    assert periapsis_range(VENUS) == (VENUS.planet_radius + VENUS.atmosphere_margin, VENUS.hill_radius)
    # the escape speed at the sphere of influence: sqrt(2 mu / r_SOI) = 1.03 km/s at Venus
    assert v_infinity_floor(VENUS, 3.25e14) == pytest.approx(math.sqrt(2 * 3.25e14 / 6.16e8), rel=2e-3)
    # Table 2's Venus periapsis 6,550 km, surface 6,051.8 km, margin 150 km: 348.2 km of tether at most
    assert length_limit(VENUS, 6.55e6) == pytest.approx(348.2e3, abs=1.0)


@pytest.mark.parametrize("kw,name", [(dict(periapsis_radius=1e13), "periapsis_radius_m"),
                                     (dict(periapsis_radius=6.1e6), "periapsis_radius_m"),
                                     (dict(v_infinity=1e-3), "v_inf_m_s"),
                                     (dict(length=6.0e6), "tether_length_m")])
def test_what_cannot_be_a_flyby_is_refused_naming_the_parameter(kw, name):
    args = dict(mu=3.25e14, v_infinity=2710.0, periapsis_radius=6.55e6, length=1e5)
    args.update(kw)
    with pytest.raises(ValueError, match=name):
        check_flyby(VENUS, **args)
    with pytest.raises(ValueError, match=name):
        data.paper_flyby("venus", arrival_conditions=Arrival(args["mu"], args["v_infinity"],
                                                              args["periapsis_radius"]), length=args["length"])


def test_a_horizontal_tether_without_spin_is_slack_from_the_start():
    # theta = 90 deg, no rate relative to the local vertical: the massless tether's tension is
    # m* l (fdot^2 - mu / R^3) = m* l mu / R^3 (p / R - 1), and p / R = 1 + e cos f0 < 1 at the
    # start of Venus' flyby (f0 = 30 deg inside the asymptote): the rigid tether would push.
    fb = data.paper_flyby("venus", math.radians(90.0), 0.0)
    c = fb.conic
    assert 1.0 + c.eccentricity * math.cos(fb.f_start) < 1.0
    sol, summ = simulate(fb)
    v = validity(sol, summ.f_at_e2_min, VENUS, summ.tension_min)
    assert v.tension_min < 0.0 and v.f_slack == pytest.approx(fb.f_start, abs=1e-9)
    verdict = judge("bound", summ.e2_min, v)
    assert verdict.condition == "slack" and verdict.reason.startswith("invalid: slack at f = ")


def test_a_periapsis_in_the_atmosphere_is_judged_invalid_not_captured():
    # built past the boundary (as a dispersed Monte Carlo sample is): periapsis 100 km above Venus
    fb = Flyby.hyperbolic(Arrival(3.25e14, 2710.0, VENUS.planet_radius + 100e3), data.paper_system().system(),
                          InitialConditions(math.radians(95.0), math.radians(0.16)), math.radians(30.0))
    sol, summ = simulate(fb)
    v = judge("bound", summ.e2_min, validity(sol, summ.f_at_e2_min, VENUS, summ.tension_min))
    assert not v.captured and v.condition == "clearance"


def test_the_paper_optimum_stays_captured_and_valid(capsys):
    code = cli.main(["size", "--planet", "venus", "--theta0-deg", "95", "--rate0-deg-s", "0.16", "--json"])
    obj = json.loads(capsys.readouterr().out)
    assert code == 0 and obj["captured"] and obj["physically_valid"] and obj["verdict"] == "captured"


def test_simulate_with_a_pushing_tether_exits_1_naming_slack(capsys, tmp_path):
    code = cli.main(["simulate", "--planet", "venus", "--theta0-deg", "95", "--rate0-deg-s", "0",
                     "--line-density-kg-km", "0.371", "--no-plot", "--samples", "11", "--json",
                     "--out", str(tmp_path / "s")])
    obj = json.loads(capsys.readouterr().out)
    assert code == 1
    assert obj["captured"] is False and obj["verdict"].startswith("invalid: slack at f = ")
    assert json.loads((tmp_path / "s.json").read_text())["verdict"] == obj["verdict"]   # outputs readable


def test_run_validity_takes_the_longest_length_flown():
    fb = data.paper_flyby("venus", math.radians(95.0), math.radians(0.16))
    ok = run_validity(fb, 0.1, VENUS, 10.0, 6.6e6)
    assert judge("margin", 0.99, ok).captured
    grown = run_validity(fb, 0.1, VENUS, 10.0, 6.6e6, longest=400e3)   # reeled out past 348 km
    assert judge("margin", 0.99, grown).condition == "clearance"


def test_run_validity_carries_the_runs_slack_threshold():
    fb = data.paper_flyby("venus", math.radians(95.0), math.radians(0.16))
    assert judge("margin", 0.99, run_validity(fb, 0.1, VENUS, 10.0, 6.6e6)).captured
    floored = run_validity(fb, 0.1, VENUS, 10.0, 6.6e6, slack_threshold=20.0)   # 10 N flown, a 20-N floor
    assert floored.slack_threshold == 20.0
    assert judge("margin", 0.99, floored).condition == "slack"
