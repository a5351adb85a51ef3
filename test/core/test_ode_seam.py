"""The solver seam (core/ode.py): both DOP853s behind one interface, step by step and whole.

References: the exact solution of a harmonic oscillator (for the seam's dense output on
scipy's coefficients), and the two independent implementations of the same method
stepping the same flyby side by side.
"""
import math
import pickle

import numpy as np
import pytest
from numba import njit, typeof

from tether_capture import data
from tether_capture.core import Flyby, InitialConditions, dop853, extrema as E, kernels as K, ode, solve
from tether_capture.core.flyby import make_solver
from tether_capture.core.jitarg import RightHandSide


def paper_flyby(planet, theta0_deg, rate_deg_s):
    ps = data.paper_system()
    return Flyby.hyperbolic(data.arrival(planet), ps.system(tether_mass=37.1),
                            InitialConditions(math.radians(theta0_deg), math.radians(rate_deg_s)),
                            ps.asymptote_margin_rad)


def _oscillator(t, y, a, b, c, dy):
    dy[0] = y[1]
    dy[1] = -y[0]


def test_dense_output_object_reproduces_a_harmonic_oscillator():
    s = ode.ScipyDOP853(_oscillator, 0.0, [0.0, 1.0], 10.0, (None, None, None), 1e-10, 1e-10)
    worst = 0.0
    while s.status == ode.RUNNING:
        s.step()
        d = s.dense_output()
        for x in (0.25, 0.5, 0.75):
            t = d.t_old + x * (d.t - d.t_old)
            worst = max(worst, abs(d(t)[0] - math.sin(t)))
    assert s.status == ode.FINISHED and worst < 1e-8


def _flyby_solver(name):
    fb = paper_flyby("venus", 95.0, 0.16)
    p = fb.params()
    nf, nl = fb.nodes()
    return fb, make_solver(name, fb.initial_state(), fb.f_start, fb.f_end, p, nf, nl, 1e-9, 1e-9)


def test_compiled_and_scipy_step_alike_behind_the_seam():
    _, a = _flyby_solver("compiled")
    _, b = _flyby_solver("scipy")
    n = 0
    while a.status == ode.RUNNING and n < 20:
        a.step()
        b.step()
        n += 1
        assert math.isclose(a.t, b.t, rel_tol=1e-9, abs_tol=1e-12)
        np.testing.assert_allclose(a.y, b.y, rtol=1e-8, atol=1e-10)
        da, db = a.dense_output(), b.dense_output()
        mid = 0.5 * (da.t_old + da.t)
        np.testing.assert_allclose(da(mid), db(mid), rtol=1e-8, atol=1e-10)
    assert n == 20


def test_whole_span_is_the_steps_taken_one_by_one():
    _, whole = _flyby_solver("compiled")
    d = whole.solve()
    _, stepped = _flyby_solver("compiled")
    ts = [stepped.t]
    while stepped.status == ode.RUNNING:
        stepped.step()
        ts.append(stepped.t)
    assert d.status == ode.FINISHED and stepped.status == ode.FINISHED
    assert len(ts) == len(d.ts) and d.Fs.shape == (len(d.ts) - 1, 7, 6)
    np.testing.assert_allclose(ts, d.ts, rtol=0, atol=1e-12)


def test_parameter_vector_only_through_kernels():
    """One place writes the layout: the builder gives what the named setters and readers see."""
    fb = paper_flyby("venus", 95.0, 0.16)
    p = fb.params()
    assert K.nominal_length(p) == fb.system.length
    assert K.gravitational_parameter(p) == fb.conic.mu
    m1, m2, mt = K.masses(p)
    assert (m1, m2, mt) == (fb.system.main_mass, fb.system.payload_mass, fb.system.tether_mass)
    K.set_length_law(p, 100.0, 10.0)
    K.set_held_tension(p, 5.0)
    assert (p[K.P_MODE], p[K.P_K1], p[K.P_K2], p[K.P_TENSION_HOLD]) == (K.MODE_LENGTH_LAW, 100.0, 10.0, 5.0)


# --- the right-hand side passed in (the solver seam) --------------------------------------------
@njit(cache=True, error_model="numpy", _nrt=False)
def _compiled_oscillator(t, y, a, b, c, dy):
    dy[0] = y[1]
    dy[1] = -a[0] * y[0]


OSCILLATOR = RightHandSide(_compiled_oscillator)


@pytest.mark.compiles     # a model of its own (an oscillator) through the compiled integrator
def test_another_model_runs_on_the_same_compiled_integrator():
    """A model that is not the flyby's, passed in: the compiled DOP853 follows the exact solution
    (sin 2t) and takes the steps scipy's DOP853 takes on the same right-hand side."""
    omega2 = np.array([4.0])
    none = np.zeros(0)
    a = ode.CompiledDOP853(OSCILLATOR, 0.0, [0.0, 2.0], 10.0, (omega2, none, none), 1e-10, 1e-10)
    b = ode.ScipyDOP853(OSCILLATOR, 0.0, [0.0, 2.0], 10.0, (omega2, none, none), 1e-10, 1e-10)
    d = a.solve()
    assert d.status == ode.FINISHED
    np.testing.assert_allclose(d.ys[:, 0], np.sin(2.0 * d.ts), rtol=0, atol=1e-8)
    ts = [b.t]
    while b.status == ode.RUNNING:
        b.step()
        ts.append(b.t)
    # the same method and step control: the same steps, up to the rounding of the step sizes
    assert len(d.ts) == len(ts)
    np.testing.assert_allclose(d.ts, ts, rtol=1e-5, atol=1e-9)


def _params_in_mode(mode):
    """A Venus flyby's parameter vector and length nodes in ``mode`` (with a profile for the law)."""
    fb = paper_flyby("venus", 120.0, 0.16)
    p = fb.params()
    nf, nl = fb.nodes()
    if mode == K.MODE_HELD_TENSION:
        K.set_mode(p, mode)
    elif mode == K.MODE_LENGTH_LAW:
        K.set_length_law(p, 100.0, 10.0)          # Table 4's gains
        nf, nl = np.linspace(-1.5, 1.5, 12), np.random.default_rng(5).uniform(0.6, 1.0, 12)
    return p, nf, nl


@pytest.mark.compiles     # the call-free right-hand sides called from Python
@pytest.mark.parametrize("mode,name", [(K.MODE_RIGID, "rhs_rigid"), (K.MODE_HELD_TENSION, "rhs_held_tension"),
                                       (K.MODE_LENGTH_LAW, "rhs_length_law")])
def test_each_call_free_right_hand_side_is_the_general_one_in_its_mode(mode, name):
    """The call-free right-hand sides (rigid flybies; the suite's and the Monte Carlo's held-tension
    steps; the closed loop's eq 43) give rhs's bits in their mode: random states, held tensions,
    inside and outside a commanded length profile's nodes."""
    p, nf, nl = _params_in_mode(mode)
    fast = getattr(K, name)
    rng = np.random.default_rng(3)
    a, b = np.empty(6), np.empty(6)
    for _ in range(200):
        if mode == K.MODE_HELD_TENSION:
            K.set_held_tension(p, rng.uniform(0.0, 2000.0))
        y = np.array([rng.uniform(-7, 7), rng.uniform(-2, 2), rng.uniform(-1.5, 1.5), rng.uniform(-1, 1),
                      rng.uniform(0.5, 1.5), rng.uniform(-0.1, 0.1)])
        f = rng.uniform(-2.0, 2.0)
        K.rhs(f, y, p, nf, nl, a)
        fast(f, y, p, nf, nl, b)
        assert a.tobytes() == b.tobytes() and (mode == K.MODE_RIGID) == (a[5] == 0.0)


def test_the_right_hand_side_is_chosen_by_the_length_mode():
    p, _, _ = _params_in_mode(K.MODE_RIGID)
    for mode, fun in ((K.MODE_RIGID, K.RHS_RIGID), (K.MODE_HELD_TENSION, K.RHS_HELD_TENSION),
                      (K.MODE_LENGTH_LAW, K.RHS_LENGTH_LAW), (K.MODE_ELASTIC, K.RHS)):
        K.set_mode(p, mode)
        assert K.rhs_for(p) is fun


def test_every_right_hand_side_has_the_one_type_the_cache_finds_again():
    """numba's cache index holds pickled argument types and finds a compiled integrator again only
    if the type read back equals the live one: so it must not hold the process's dispatcher
    object (which a new process does not have). Every right-hand side has the same type (the
    address of its compiled code is the value), so the integrator is compiled once for all."""
    from tether_capture.core import crtbp, exact_dumbbell, lumped, reeled_gravity

    ty = typeof(K.RHS_RIGID)
    back = pickle.loads(pickle.dumps(ty))
    assert back == ty and hash(back) == hash(ty)
    assert {typeof(f) for f in (K.RHS, K.RHS_HELD_TENSION, K.RHS_LENGTH_LAW, crtbp.RHS, exact_dumbbell.RHS,
                                lumped.RHS, reeled_gravity.RHS, OSCILLATOR)} == {ty}
    # a function the caller is specialised to (a search's quantity) is named by its module's key
    q = typeof(E.PAYLOAD_ECCENTRICITY)
    assert q.key == ("tether_capture.core.extrema:payload_eccentricity", E.PAYLOAD_ECCENTRICITY.digest)
    assert pickle.loads(pickle.dumps(q)) == q
    # a plain dispatcher's type is not stable in this sense: it is the dispatcher object itself
    assert typeof(K.rhs_rigid).dispatcher is K.rhs_rigid


@pytest.mark.compiles     # the oscillator of the test above, compiled on its own
def test_one_integrator_is_compiled_for_every_right_hand_side():
    """The flyby's and another model's right-hand sides run on the same compiled integrator: every
    version of it compiled or loaded in this process takes the one shared type."""
    none = np.zeros(0)
    ode.CompiledDOP853(OSCILLATOR, 0.0, [0.0, 2.0], 1.0, (np.array([4.0]), none, none), 1e-10, 1e-10).solve()
    fb = paper_flyby("venus", 120.0, 0.16)
    solve(fb)
    assert {sig[0] for sig in dop853.integrate_dense.signatures} == {typeof(K.RHS_RIGID)}


@njit(cache=False)
def _integrate_rigid_by_name(f0, f1, y0, p, nf, nl):
    ts, ys, _, status, _ = dop853.integrate(K.RHS_RIGID, f0, f1, y0, p, nf, nl, 1e-9, 1e-9, 0.0, 100000)
    return ts, ys, status


@pytest.mark.compiles     # a small caller of its own that names the right-hand side
def test_a_right_hand_side_named_in_compiled_code_is_the_one_passed_from_python():
    """Compiled code that names a RightHandSide (as the closed loop names the length law's) calls
    the same function as Python passing it in: the same steps and states, bit for bit."""
    fb = paper_flyby("venus", 120.0, 0.16)
    p, (nf, nl), y0 = fb.params(), fb.nodes(), fb.initial_state()
    ts, ys, status = _integrate_rigid_by_name(fb.f_start, fb.f_end, y0, p, nf, nl)
    ts2, ys2, _, status2, _ = dop853.integrate(K.RHS_RIGID, fb.f_start, fb.f_end, y0, p, nf, nl, 1e-9, 1e-9, 0.0,
                                               100000)
    assert status == status2 == dop853.STATUS_OK and len(ts) > 10
    assert ts.tobytes() == ts2.tobytes() and ys.tobytes() == ys2.tobytes()


def test_a_right_hand_side_must_compile_as_the_integrator_runs_it():
    """Called through its address, a right-hand side runs with its own compile options: the
    integrator's error model (numpy's: a division by zero gives inf, as inlined into the loop)."""
    def f(t, y, a, b, c, dy):
        dy[0] = 1.0 / y[0]

    with pytest.raises(TypeError, match="error_model='numpy'"):
        RightHandSide(njit(f))
    with pytest.raises(TypeError, match="error_model='numpy'"):
        RightHandSide(njit(error_model="python")(f))
    assert RightHandSide(njit(error_model="numpy")(f)).name.endswith(f.__qualname__)


def test_the_integrator_choices_are_one_list():
    from tether_capture.cli import _common
    from tether_capture import integrators

    assert _common.INTEGRATORS is integrators.INTEGRATORS is ode.INTEGRATORS
    assert all(hasattr(ode, cls) for cls in integrators.INTEGRATORS.values())


def test_any_polynomial_interpolant_goes_into_the_dop853_layout_exactly():
    """DenseOutput.from_monomials: a cubic y_old + c1 x + c2 x^2 + c3 x^3, evaluated through the
    DOP853 layout, is the cubic; cut short at t_end it is the same polynomial on [t_old, t_end]."""
    C = np.array([[1.0, -2.0], [0.5, 3.0], [-0.25, 1.0]])
    d = ode.DenseOutput.from_monomials(1.0, 3.0, [2.0, -1.0], C)

    def exact(t):
        x = (t - 1.0) / 2.0
        return np.array([2.0, -1.0]) + C[0] * x + C[1] * x ** 2 + C[2] * x ** 3

    for t in (1.0, 1.3, 2.0, 2.9, 3.0):
        np.testing.assert_allclose(d(t), exact(t), rtol=0, atol=1e-13)
    cut = d.truncated(2.2)
    for t in (1.0, 1.7, 2.2):
        np.testing.assert_allclose(cut(t), exact(t), rtol=0, atol=1e-13)


def test_events_are_located_on_the_dense_output_and_a_terminal_one_ends_the_span():
    """solve_span with solve_ivp's event rules, on y = sin t: y' = cos t vanishes at pi/2 (rising
    through zero only at 3 pi / 2, not counted with direction -1), and y falls through 1/2 at
    pi - asin(1/2), where the terminal event ends the span with the state there."""
    def apex(t, y):
        return y[1]
    apex.direction = -1

    def half(t, y):
        return y[0] - 0.5
    half.terminal = True
    half.direction = -1

    d = ode.solve_span("scipy", _oscillator, 0.0, 10.0, [0.0, 1.0], (None, None, None), 1e-11, 1e-11,
                       events=(apex, half))
    t_end = math.pi - math.asin(0.5)
    assert d.status == ode.FINISHED
    np.testing.assert_allclose(d.t_events[0], [0.5 * math.pi], atol=1e-9)
    np.testing.assert_allclose(d.t_events[1], [t_end], atol=1e-9)
    assert d.ts[-1] == d.t_events[1][0]
    np.testing.assert_allclose(d(d.ts[-1]), [0.5, math.cos(t_end)], atol=1e-9)
    np.testing.assert_allclose(d(0.5 * (d.ts[-2] + d.ts[-1])), [math.sin(0.5 * (d.ts[-2] + d.ts[-1]))] * 1 +
                               [math.cos(0.5 * (d.ts[-2] + d.ts[-1]))], atol=1e-9)
