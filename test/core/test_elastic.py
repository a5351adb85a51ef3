"""An elastic tether (eq 15 with T = EA (l/l0 - 1) + damping) and its lumped-mass check."""
import math

import pytest

from suite_helpers import paper_flyby
from tether_capture import data
from tether_capture.core import Material, size_tether
from tether_capture.core.elastic import Elasticity, simulate_elastic, size_elastic
from tether_capture.core.lumped import simulate_lumped

MT = 37.124   # the rigid sizing's tether at the Venus optimum, kg


@pytest.fixture(scope="module")
def venus():
    return paper_flyby("venus", 95, 0.16, tether_mass=MT)


@pytest.fixture(scope="module")
def material():
    return data.paper_system().material


def test_massless_tether_dumbbell_and_chain_are_one_spring(venus, material):
    # with the tether's mass -> 0 (EA kept by a matching density) eq (15) and a one-segment chain
    # are the same two masses on a spring: an independent check of both codes
    mt = 1e-3
    light = Material(material.strength, material.density * mt / MT, material.safety_factor)
    for start in ("settled", "slack"):
        el = Elasticity(100e9, start=start)
        d = simulate_elastic(venus, light, el, tether_mass=mt)
        c = simulate_lumped(venus, light, el, 1, tether_mass=mt)
        assert c.e2_min == pytest.approx(d.e2_min, abs=1e-7)
        assert c.tension_max == pytest.approx(d.spring_tension_max, rel=1e-5)


def test_lumped_mass_agrees_with_the_dumbbell_and_converges_in_n(venus, material):
    el = Elasticity(100e9, tabulated="unstretched")   # both models on the same rest length
    d = simulate_elastic(venus, material, el, tether_mass=MT)
    diffs = [simulate_lumped(venus, material, el, n, tether_mass=MT).e2_min - d.e2_min for n in (2, 4, 8)]
    assert all(abs(x) < 1e-5 for x in diffs)
    assert abs(diffs[2] - diffs[1]) < abs(diffs[1] - diffs[0])      # converging in N
    c8 = simulate_lumped(venus, material, el, 8, tether_mass=MT)
    assert c8.tension_max == pytest.approx(d.spring_tension_max, rel=2e-3)


def test_stretch_at_the_design_tension(venus, material):
    # issue: the tether stretches about 2.7 % (2.6 km) at the design tension
    r = simulate_elastic(venus, material, Elasticity(100e9), tether_mass=MT)
    assert r.strain_max == pytest.approx(0.027, abs=0.001)
    assert (r.length_max - r.rest_length) / 1e3 == pytest.approx(2.6, abs=0.1)
    assert r.break_load == pytest.approx(1531, rel=2e-3)           # sigma_ut A


@pytest.mark.parametrize("young_gpa", [50, 100, 150])
def test_margin_against_young_modulus(venus, material, young_gpa):
    # issue: min e2 rises by about 4.6e-4 x (100 GPa / E) (tabulated length = the settled length)
    rigid = size_tether(venus, material)
    r = simulate_elastic(venus, material, Elasticity(young_gpa * 1e9), tether_mass=rigid.tether_mass)
    assert r.e2_min - rigid.e2_min == pytest.approx(4.6e-4 * 100 / young_gpa, rel=0.1)


def test_slack_start_snaps_above_the_break_load(venus, material):
    el = Elasticity(100e9, start="slack")
    r = simulate_elastic(venus, material, el, tether_mass=MT)
    assert r.spring_tension_max > r.break_load                      # about 1.6 kN vs 1.53 kN
    assert r.spring_tension_max == pytest.approx(1600, rel=0.05)
    settled = simulate_elastic(venus, material, Elasticity(100e9), tether_mass=MT)
    assert settled.spring_tension_max < r.break_load / material.safety_factor * 1.01
    # more damping, less overshoot
    damped = simulate_elastic(venus, material, Elasticity(100e9, damping_ratio=0.01, start="slack"), tether_mass=MT)
    assert damped.spring_tension_max < r.spring_tension_max


def test_sizing_follows_the_stretch(venus, material):
    r = size_elastic(venus, material, Elasticity(100e9))
    assert r.converged
    # the sized area holds the larger of eq (29) at the stretched length and the spring tension
    assert r.design_tension == max(r.tension_max, r.spring_tension_max) == r.spring_tension_max
    assert material.area_for(r.design_tension) == pytest.approx(math.pi / 4 * r.diameter ** 2, rel=1e-6)
    assert r.length_max > r.rest_length


def test_bad_elastic_input():
    from tether_capture.core import InputError
    with pytest.raises(InputError):
        Elasticity(-1.0)
    with pytest.raises(InputError):
        Elasticity(tabulated="both")
    with pytest.raises(InputError):
        Elasticity(start="loose")


def test_scenario_parameter_runs_the_elastic_tether_in_core(venus, material):
    from suite_helpers import scenario
    from tether_capture.core import InputError
    from tether_capture.incore import run_in_core

    scen = scenario("table3_venus", tether_mass_kg=MT, tether_model="elastic", young_modulus_pa=100e9)
    r = run_in_core(scen)
    d = simulate_elastic(venus, material, Elasticity(100e9), tether_mass=MT)
    assert r.captured
    assert r.release.payload.eccentricity == pytest.approx(d.e2_min, abs=2e-6)   # 1-s steps vs dense minimum
    assert r.release.length > d.rest_length                                      # released stretched
    with pytest.raises(InputError):
        run_in_core(scenario("table3_venus", tether_model="elastic", controller=True))


@pytest.mark.slow
def test_node_suite_runs_the_elastic_tether():
    from suite_helpers import scenario
    from tether_capture.incore import run_in_core
    from tether_capture.ros.bringup import run_suite

    scen = scenario("table3_venus", tether_mass_kg=MT, tether_model="elastic", elastic_start="slack")
    r = run_suite(scen)
    core = run_in_core(scen)
    assert r.release.step == core.release.step and r.fault == 0
    assert r.release.payload.eccentricity == pytest.approx(core.release.payload.eccentricity, abs=1e-12)


def test_settled_peak_tension_excess_is_the_quasi_static_axial_lag():
    """Issue 18 expected the settled start's peak tension within 0.1 % of eq (29); it is about 1 %
    above at 100 GPa. That is not ringing left from the start but the lag of a spring under a
    load that changes on a few hundred seconds: -T''/(w^2 T), from the rigid flyby's eq-29 curvature
    at its peak and the axial frequency alone (analysis/beyond.py, docs/beyond_the_paper.md)."""
    from tether_capture.analysis.beyond import axial_lag_rows

    res = axial_lag_rows(youngs_gpa=(50.0, 100.0, 150.0))
    assert 400.0 < res["load_time_scale_s"] < 460.0            # |T''/T|^-1/2 at the peak, s
    for r in res["rows"]:
        assert r["excess"] == pytest.approx(r["predicted"], abs=2e-4)   # what is left for ringing: < 0.02 %
    by_e = {r["young_gpa"]: r for r in res["rows"]}
    assert by_e[100.0]["axial_period_s"] == pytest.approx(279, rel=0.01)
    assert by_e[100.0]["excess"] > 0.01                          # so the 0.1 % bar cannot hold at 100 GPa
    assert by_e[50.0]["excess"] * 50 == pytest.approx(by_e[150.0]["excess"] * 150, rel=0.05)   # proportional to 1/E


def test_dumbbell_overstretches_a_massive_tether_by_phi2(venus, material):
    """Why the stretched reading's dumbbell and chain differ (docs/beyond_the_paper.md): eq (15)'s one
    spring carries T = Phi4 M kappa l over the whole tether, while a tether's tension falls from the
    centre of mass to its ends and stretches it by kappa m* l l0 / EA, so the settled dumbbell is
    stretched Phi4 M / m* = Phi2 (eqs 7-10) times as much as a settled chain on the same rest length."""
    import numpy as np

    from tether_capture.core import kernels as K
    from tether_capture.core.elastic import elastic_flyby
    from tether_capture.core.lumped import _initial_chain

    el = Elasticity(100e9, tabulated="unstretched")
    fb, p = elastic_flyby(venus, material, el, MT)
    l0 = p[K.P_REST_LENGTH]
    n = 16
    masses = np.full(n + 1, MT / n)
    masses[0] += p[K.P_M1] - 0.5 * MT / n
    masses[-1] += p[K.P_M2] - 0.5 * MT / n
    _, chain_length = _initial_chain(fb, p, masses, fb.initial.length_ratio * fb.system.length, n, True, l0)
    dumbbell_length = fb.initial.length_ratio * fb.system.length
    phi2 = K.mass_parameters(p[K.P_M1], p[K.P_M2], MT)[3]
    assert (dumbbell_length - l0) / (chain_length - l0) == pytest.approx(phi2, rel=3e-4)
    assert phi2 - 1.0 == pytest.approx(0.006, abs=5e-4)
