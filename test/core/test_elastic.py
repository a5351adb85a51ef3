"""An elastic tether (eq 15 with T = EA (l/l0 - 1) + damping) and its lumped-mass check."""
import math

import pytest

from suite_helpers import VENUS_SIZED_MT as MT, material, venus  # noqa: F401  (fixtures)
from tether_capture import data
from tether_capture.core import Material, size_tether
from tether_capture.core.elastic import Elasticity, simulate_elastic, size_elastic
from tether_capture.core.lumped import simulate_lumped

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


@pytest.mark.parametrize("tabulated", ["stretched", "unstretched"])
def test_lumped_mass_agrees_with_the_dumbbell_and_converges_in_n(venus, material, tabulated):
    """The bar: min e2 within 1e-5 for a settled start, converging in N, in both readings of
    the 100 km (the default "stretched": each model's own rest length settles to 100 km)."""
    el = Elasticity(100e9, tabulated=tabulated)
    d = simulate_elastic(venus, material, el, tether_mass=MT)
    chains = [simulate_lumped(venus, material, el, n, tether_mass=MT) for n in (2, 4, 8)]
    diffs = [c.e2_min - d.e2_min for c in chains]
    assert all(abs(x) < 1e-5 for x in diffs)
    assert abs(diffs[2]) < 1e-6                                       # 1.7e-7 / -1.5e-7 at 8 segments
    assert abs(diffs[2] - diffs[1]) < 0.5 * abs(diffs[1] - diffs[0])  # converging in N (as 1/N^2)
    # the chain's largest segment tension (next to the centre of mass) is the dumbbell's eq (29)
    # with the axial inertia, not its spring tension (the tension averaged over the tether)
    assert chains[2].tension_max == pytest.approx(d.tension_cm_max, rel=1e-3)
    assert chains[2].tension_max > d.spring_tension_max * 1.004


def test_stretch_at_the_design_tension(venus, material):
    # expected: the tether stretches about 2.7 % (2.6 km) at the design tension
    r = simulate_elastic(venus, material, Elasticity(100e9), tether_mass=MT)
    assert r.strain_max == pytest.approx(0.027, abs=0.001)
    assert (r.length_max - r.rest_length) / 1e3 == pytest.approx(2.6, abs=0.1)
    assert r.break_load == pytest.approx(1531, rel=2e-3)           # sigma_ut A


@pytest.mark.parametrize("young_gpa", [50, 100, 150])
def test_margin_against_young_modulus(venus, material, young_gpa):
    # expected: min e2 rises by about 4.6e-4 x (100 GPa / E) (tabulated length = the settled length)
    rigid = size_tether(venus, material)
    r = simulate_elastic(venus, material, Elasticity(young_gpa * 1e9), tether_mass=rigid.tether_mass)
    assert r.e2_min - rigid.e2_min == pytest.approx(4.6e-4 * 100 / young_gpa, rel=0.1)


def test_slack_start_snaps_and_rings_up_to_the_break_load(venus, material):
    """A tether that starts slack (l = l0) takes its start tension T0 as a step load: it rings with
    amplitude T0 about the settled motion, decaying as exp(-zeta w t) (w the axial mode's), so the
    peak is about the settled peak plus T0 exp(-zeta w t_peak). At 100 GPa and zeta = 0.001 that
    is about 1.53 kN, the break load sigma A: a snap "above the break load" is marginal
    (the lumped chain, which resolves the snap's wave, peaks 3 % lower: docs/beyond_the_paper.md)."""
    from tether_capture.core import kernels as K

    settled = simulate_elastic(venus, material, Elasticity(100e9), tether_mass=MT)
    fb, p = settled.flyby, settled.solution.p
    t0 = K.elastic_tension(fb.f_start, fb.initial_state(), p)
    _, _, k, _, m_axial = K.elastic_spring(p)
    t_peak = fb.conic.time_from_periapsis(settled.f_at_tension_max) - fb.conic.time_from_periapsis(fb.f_start)
    for zeta in (1e-3, 1e-2):
        r = simulate_elastic(venus, material, Elasticity(100e9, damping_ratio=zeta, start="slack"), tether_mass=MT)
        predicted = settled.tension_cm_max + t0 * math.exp(-zeta * math.sqrt(k / m_axial) * t_peak)
        assert r.tension_cm_max == pytest.approx(predicted, rel=0.02)
        assert r.design_tension == r.tension_cm_max
    assert predicted < 1200.0                                       # zeta = 0.01 damps most of it
    snap = simulate_elastic(venus, material, Elasticity(100e9, start="slack"), tether_mass=MT)
    assert snap.tension_cm_max == pytest.approx(snap.break_load, rel=0.02)   # 1525 N vs 1531 N
    assert settled.tension_cm_max < snap.break_load / material.safety_factor * 1.01


def test_sizing_follows_the_stretch(venus, material):
    r = size_elastic(venus, material, Elasticity(100e9))
    assert r.converged
    # the sized area holds the peak tension at the centre of mass, with the axial inertia
    assert r.design_tension == max(r.tension_cm_max, r.spring_tension_max) == r.tension_cm_max
    assert r.tension_cm_max > r.tension_max                          # the lag at the peak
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


@pytest.mark.compiles     # the elastic model's dense integration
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
    """One might expect the settled start's peak tension within 0.1 % of eq (29); it is about 1 %
    above at 100 GPa. That is not ringing left from the start but the lag of a spring under a
    load that changes on a few hundred seconds: -T''/(w^2 T), from the rigid flyby's eq-29 curvature
    at its peak and the axial frequency alone (analysis/beyond.py, docs/beyond_the_paper.md)."""
    from tether_capture.analysis.beyond import axial_lag_rows

    from tether_capture.core import kernels as K

    res = axial_lag_rows(youngs_gpa=(50.0, 100.0, 150.0))
    assert 400.0 < res["load_time_scale_s"] < 460.0            # |T''/T|^-1/2 at the peak, s
    for r in res["rows"]:
        # the series' next term (fourth derivative over w^4) is about (T_axial / (2 pi 431 s))^2,
        # 2 % of the first at 50 GPa; ringing left from the start would show on top of it
        assert r["excess"] == pytest.approx(r["predicted"], rel=0.03)
    by_e = {r["young_gpa"]: r for r in res["rows"]}
    # the axial mode of a tether strained in place: m* on EA / L (Rayleigh's quotient, uniform strain)
    ps = data.paper_system()
    mstar = K.mass_parameters(ps.main_mass, ps.payload_mass, res["tether_mass_kg"])[1]
    ea = 100e9 * res["tether_mass_kg"] / (ps.material.density * 100e3)
    assert by_e[100.0]["axial_period_s"] == pytest.approx(2 * math.pi * math.sqrt(mstar * 100e3 / ea), rel=0.01)
    assert by_e[100.0]["excess"] > 0.01                          # so the 0.1 % bar cannot hold at 100 GPa
    assert by_e[50.0]["excess"] * 50 == pytest.approx(by_e[150.0]["excess"] * 150, rel=0.05)   # proportional to 1/E


def test_a_tether_strained_in_place_settles_as_the_chain(venus, material):
    """Why eq (15)'s coefficients are replaced for the elastic tether (docs/beyond_the_paper.md): they
    describe a tether deployed from m1, whose settled eq-(15) tension Phi4 M kappa l (kappa: spin plus
    tide per metre) is the tension at m1 and would stretch the whole tether Phi4 M / m* = Phi2 times
    too much. A tether strained in place stretches by the integral of its tension, kappa m* l l0 / EA
    (m* l^2 its moment of inertia): the settled chain, whose spacing follows each segment's own
    outboard load (core/lumped.py), must settle to the dumbbell's length."""
    import numpy as np

    from tether_capture.core import kernels as K
    from tether_capture.core.elastic import elastic_flyby
    from tether_capture.core.lumped import _initial_chain

    el = Elasticity(100e9, tabulated="unstretched")
    fb, p = elastic_flyby(venus, material, el, MT)
    l0 = K.elastic_spring(p)[1]
    m1, m2, _ = K.masses(p)
    n = 16
    masses = np.full(n + 1, MT / n)
    masses[0] += m1 - 0.5 * MT / n
    masses[-1] += m2 - 0.5 * MT / n
    _, chain_length = _initial_chain(fb, p, masses, fb.initial.length_ratio * fb.system.length, n, True, l0)
    dumbbell_length = fb.initial.length_ratio * fb.system.length
    assert (dumbbell_length - l0) / (chain_length - l0) == pytest.approx(1.0, abs=1e-4)
    # the deployment coefficients would have stretched it Phi2 = 1.006 times as much
    mass, mstar, _, phi2, _, phi4 = K.mass_parameters(m1, m2, MT)
    assert phi4 * m1 * (m2 + MT) / mass / mstar == pytest.approx(phi2, rel=1e-12)
    assert phi2 - 1.0 == pytest.approx(0.006, abs=5e-4)


def test_snap_start_design_load_is_the_undamped_peak():
    # a step load on an undamped spring overshoots the most; damping only lowers the peak, and the
    # fibre's damping is not known to a factor of ten, so the design load is the undamped peak
    from tether_capture.analysis.beyond import snap_rows

    r = snap_rows(damping_ratios=(0.0, 0.01), segments=0)
    undamped, damped = r["rows"]
    assert undamped["dumbbell_peak_n"] > damped["dumbbell_peak_n"]
    assert r["design_load_n"] == undamped["dumbbell_peak_n"]
    assert r["holds"] == (r["design_load_n"] < r["break_load_n"])
