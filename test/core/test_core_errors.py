"""The core refuses bad values with one-line errors naming the parameter."""
import math

import pytest

from tether_capture.core import (Arrival, Conic, Flyby, InitialConditions, InputError, LengthControl,
                                 Material, TetherSystem)


@pytest.mark.parametrize("args,name", [
    ((0.0, 800.0, 1e5), "main_spacecraft_mass_kg"),
    ((8000.0, -1.0, 1e5), "payload_mass_kg"),
    ((8000.0, 800.0, 0.0), "tether_length_m"),
    ((8000.0, 800.0, float("inf")), "tether_length_m"),
    ((8000.0, 800.0, 1e5, float("nan")), "tether_mass_kg"),
])
def test_system(args, name):
    with pytest.raises(InputError, match=name) as exc:
        TetherSystem(*args)
    assert "\n" not in str(exc.value) and "allowed" in str(exc.value)


@pytest.mark.parametrize("mass", [-1.0, float("nan"), float("inf")])
def test_a_new_tether_mass_is_checked_and_the_rest_kept(mass):
    system = TetherSystem(8000.0, 800.0, 1e5)
    with pytest.raises(InputError, match="tether_mass_kg"):
        system.with_tether_mass(mass)
    heavier = system.with_tether_mass(37.1)
    assert heavier == TetherSystem(8000.0, 800.0, 1e5, 37.1) and system.tether_mass == 0.0
    with pytest.raises(AttributeError):   # still frozen
        heavier.tether_mass = 1.0


def test_a_flyby_with_another_tether_mass_is_that_flyby_with_its_own_parameters():
    from tether_capture import data
    from tether_capture.core import kernels as K

    fb = data.paper_flyby("venus", math.radians(95.0), math.radians(0.16))
    p = fb.params()
    p[K.P_MU] = 0.0                       # a caller's copy: the flyby's own is untouched
    assert fb.params()[K.P_MU] == fb.conic.mu
    heavier = fb.with_tether_mass(37.1)
    assert heavier == fb.with_system(fb.system.with_tether_mass(37.1)) and heavier.system.tether_mass == 37.1
    # the mass is in the parameters (m* of eqs 7-10 changes with it), the state and nodes are the same
    assert (heavier.params() != fb.params()).any()
    assert (heavier.params() == heavier.with_system(heavier.system).params()).all()
    assert (heavier.initial_state() == fb.initial_state()).all()
    with pytest.raises(InputError, match="tether_mass_kg"):
        fb.with_tether_mass(-1.0)


@pytest.mark.parametrize("args,name", [((0.0, 970.0, 1.5), "strength"), ((4e9, -1.0, 1.5), "density"),
                                       ((4e9, 970.0, 0.99), "safety_factor")])
def test_material(args, name):
    with pytest.raises(InputError, match=name):
        Material(*args)


def test_bound_arrival_is_not_a_flyby():
    with pytest.raises(InputError, match="eccentricity.*> 1"):
        Conic(3.25e14, 0.5, 6.55e6).flyby_start_anomaly(math.radians(30))


def test_span_outside_the_asymptotes():
    conic = Arrival(3.25e14, 2710.0, 6.55e6).conic
    with pytest.raises(InputError, match="true_anomaly_span"):
        Flyby(conic, TetherSystem(8000, 800, 1e5), InitialConditions(), -3.0, 1.0)


def test_control_validation():
    with pytest.raises(InputError, match="nodes"):
        LengthControl.law(100, 10, -1, 1, [1.0])
    with pytest.raises(InputError, match="k1"):
        LengthControl.law(0, 10, -1, 1, [1.0, 1.0])
    with pytest.raises(InputError, match="k2"):
        LengthControl.law(100, -1, -1, 1, [1.0, 1.0])
    with pytest.raises(InputError, match="length_node"):
        LengthControl.law(100, 10, -1, 1, [1.0, -1.0])


def test_phi_at_the_singularity():
    with pytest.raises(InputError, match="phi0_rad"):
        InitialConditions(phi=math.pi / 2)


def test_a_spin_that_no_uniform_tether_holds_is_refused_by_the_sizing():
    """Physics: a uniform tether's own spin load, rho A omega^2 r1^2 / 2, outgrows its strength sigma A / F
    once omega r1 exceeds sqrt(2 sigma / (F rho)). r1 only grows with the tether mass (m1 > m2), so a spin
    above that speed at r1 of a massless tether leaves eq (30) no fixed point: the sizing names the spin."""
    from tether_capture import data
    from tether_capture.core import size_tether

    ps = data.paper_system()
    m = ps.material
    s = ps.system()
    v_c = math.sqrt(2.0 * m.strength / (m.safety_factor * m.density))
    r1_massless = s.length * s.payload_mass / (s.main_mass + s.payload_mass)
    omega = 1.3 * v_c / r1_massless
    with pytest.raises(InputError, match="theta_rate0_rad_s") as exc:
        size_tether(data.paper_flyby("venus", math.radians(95), omega), m)
    assert "\n" not in str(exc.value) and "diverges" in str(exc.value)
    assert exc.value.value == pytest.approx(omega)
