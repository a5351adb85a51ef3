"""An elastic tether: eq (15) with T = EA (l / l0 - 1) (+ a small internal damping) when not reeled.

The paper's tether is rigid. Its material (4 GPa, 970 kg/m^3) is a Spectra/Dyneema-class
fibre with E of about 100 GPa, so at the design tension it stretches by a few per cent.
Here the length l is a free coordinate of eqs (13)-(15) (kernels.MODE_ELASTIC):

    T = k (l - l0) + c dl/dt  (T >= 0: a slack tether carries nothing),
    k = E A / l0,  c = 2 zeta sqrt(k m*),  m* l^2 the moment of inertia (the axial mass of a tether
    strained in place: eqs (13)-(15) with Phi2 = Phi4 = 1, Phi3 = 0, kernels.set_tether_mass),

with A = mt / (rho L) following the tether mass. Parameters (``Elasticity``):
- ``young_pa`` E (default 100 GPa), ``damping_ratio`` zeta of the axial mode (default 0.001:
  a fibre's internal loss, small enough that a snap's ringing survives to periapsis);
- ``tabulated``: what Table 1's 100 km means: "stretched" (default: the deployed, settled length
  at the start is L, so l0 < L) or "unstretched" (l0 = L); the expected figures (min e2 up by
  about 4.6e-4 x 100 GPa / E) are the stretched reading;
- ``start``: "settled" (default: pre-stretched so that l'' = 0 with l' = 0 at f0) or "slack"
  (l = ``slack_ratio`` x l0 with no tension: the tether snaps taut).

The release (min e2 on the dense output), the tension (eq 29 at the current, stretched
length; and the spring tension T itself) and the sizing (A <- F max(eq 29, T) / sigma_ut, each
iteration re-integrated from a re-settled start) all follow the stretch.

``gravity``: the paper's second-order model (eqs 13-15, the centre of mass on the conic), or
"exact": the same tether, its length free and its tension the spring's, in the vector model of
core/reeled_gravity.py with exact point-mass gravity on every element and the centre of mass free
(the rod integrals of core/rod_gravity.py; the elastic length mode sets that model's Phi2, Phi3
and axial mass). The start is settled, and the rest length found, in the paper's gravity: at the
flyby's start (the sphere of influence) the two fields' tides differ by O(l/R), a few 1e-4 of a
tension that is itself mostly the spin's.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, replace

import numpy as np

from . import errors, kernels as K, schema
from .dense_search import dense_extremum
from .flyby import DEFAULT_TOLERANCE, Flyby, LengthControl, solve, summarize
from .rod_gravity import EXACT_TOLERANCE, GRAVITY_EXACT, gravity_model
from .sizing import SIZING_TOLERANCE, iterate_area, size_tether
from .system import Material, diameter_from_area

DEFAULT_YOUNG_PA = schema.SCENARIO["young_modulus_pa"].default     # core/schema.py
DEFAULT_DAMPING_RATIO = schema.SCENARIO["damping_ratio"].default
ELASTIC = LengthControl(K.MODE_ELASTIC)


@dataclass(frozen=True)
class Elasticity:
    young_pa: float = DEFAULT_YOUNG_PA
    damping_ratio: float = DEFAULT_DAMPING_RATIO
    tabulated: str = schema.SCENARIO["tabulated_length"].default
    start: str = schema.SCENARIO["elastic_start"].default
    slack_ratio: float = 1.0

    def __post_init__(self):
        errors.positive("young_modulus_pa", self.young_pa)
        schema.SCENARIO["damping_ratio"].within(self.damping_ratio)
        object.__setattr__(self, "tabulated", schema.SCENARIO["tabulated_length"].choice(self.tabulated))
        object.__setattr__(self, "start", schema.SCENARIO["elastic_start"].choice(self.start))
        schema.ARGUMENTS["slack_ratio"].within(self.slack_ratio)


def elastic_params(flyby: Flyby, material: Material, elasticity: Elasticity, tether_mass: float, rest_length: float):
    p = replace(flyby, control=ELASTIC).params()
    K.set_elastic(p, elasticity.young_pa, material.density, rest_length, elasticity.damping_ratio)
    K.set_tether_mass(p, tether_mass)
    return p


def settled_length_ratio(flyby: Flyby, p, young_pa: float) -> float:
    """lambda at f_start with lambda'' = 0 and lambda' = 0: eq (15)'s free terms balance EA (l/l0 - 1)
    (``young_pa``, the E that ``p`` holds, names the parameter at fault when it cannot)."""
    from scipy.optimize import brentq

    f0 = flyby.f_start
    y = flyby.with_control(ELASTIC).initial_state()
    lam_rest = K.elastic_spring(p)[1] / K.nominal_length(p)

    def g(lam):
        y[4] = lam
        y[5] = 0.0
        return K.length_acceleration_free(f0, y, p) - K.elastic_tension(f0, y, p) / K.tension_scale(f0, p)

    lo, hi = lam_rest, lam_rest * 1.01
    while g(hi) > 0.0:
        hi = lam_rest + 2.0 * (hi - lam_rest)
        if hi > 2.0 * lam_rest:
            raise errors.InputError("young_modulus_pa", young_pa, "stiff enough to hold the tether (< 100 % stretch)")
    return brentq(g, lo, hi, xtol=1e-15, rtol=1e-14)


def rest_length_for(flyby: Flyby, material: Material, elasticity: Elasticity, tether_mass: float) -> float:
    """l0: L itself (tabulated unstretched), or the l0 whose settled start length is L (stretched)."""
    L = flyby.system.length
    if elasticity.tabulated == "unstretched":
        return L
    l0 = L
    for _ in range(60):   # fixed point: l0 <- L / (settled stretch ratio at l0)
        p = elastic_params(flyby, material, elasticity, tether_mass, l0)
        lam = settled_length_ratio(flyby, p, elasticity.young_pa)
        new = L * (l0 / L) / lam
        if abs(new - l0) < 1e-9 * L:
            return new
        l0 = new
    return l0


def elastic_flyby(flyby: Flyby, material: Material, elasticity: Elasticity, tether_mass: float | None = None):
    """(Flyby with the elastic length mode and its start length, parameter vector)."""
    mt = flyby.system.tether_mass if tether_mass is None else tether_mass
    if mt <= 0.0:
        raise errors.InputError("tether_mass_kg", mt, "> 0 for an elastic tether (EA follows the cross-section)")
    fb = flyby.with_system(flyby.system.with_tether_mass(mt))
    l0 = rest_length_for(fb, material, elasticity, mt)
    p = elastic_params(fb, material, elasticity, mt, l0)
    if elasticity.start == "settled":
        lam0 = settled_length_ratio(fb, p, elasticity.young_pa)
    else:
        lam0 = elasticity.slack_ratio * l0 / fb.system.length
    fb = replace(fb, control=ELASTIC, initial=replace(fb.initial, length_ratio=lam0, length_rate=0.0))
    return fb, p


def cm_tension(sol, f: float) -> float:
    """Tension at the centre of mass of the strained tether (N): eq (29) plus the axial inertia.

    Eq (29) is Newton's law on the segment m1 ... centre of mass of a rigid tether. Strained in
    place, that segment's own centre of mass sits at d = (m1 r1 + rho A r1^2 / 2) / m_s and moves
    along u with d'' = d l''/l, so T = eq (29) - (m1 r1 + rho A r1^2 / 2) l''/l: above eq (29)
    while the tether's stretch decelerates (its peak), the quasi-static lag of the axial mode."""
    p = sol.p
    y = sol.state_at(f)
    dy = np.empty(6)
    K.rhs(f, y, p, sol.node_f, sol.node_lambda, dy)
    ecc, mu, slr = K.conic_of(p)
    fd = K.conic_anomaly_rate(f, ecc, mu, slr)
    # l'' / l from lambda'' (in f): d2l/dt2 = L fdot^2 (lambda'' + lambda' f''/fdot^2), f''/fdot^2 = -2 e sin f / kappa
    accel = fd * fd * (dy[5] - 2.0 * ecc * math.sin(f) / (1.0 + ecc * math.cos(f)) * y[5]) / y[4]
    r1, _ = K.end_mass_distances(p, y[4])
    m1, _, mt = K.masses(p)
    return float(K.tension_cm(f, y, p)) - r1 * (m1 + 0.5 * mt / K.nominal_length(p) * r1) * accel


@dataclass(frozen=True)
class ElasticResult:
    e2_min: float
    f_at_e2_min: float
    tension_max: float          # eq (29) at the stretched length, N
    f_at_tension_max: float
    tension_min: float
    tension_cm_max: float       # cm_tension: eq (29) with the axial inertia, N (the tether's peak)
    spring_tension_max: float   # T = EA (l/l0 - 1) + c l', N (the tension averaged over the tether)
    spring_tension_min: float
    length_start: float         # m
    length_max: float           # m
    rest_length: float          # m
    tether_mass: float
    diameter: float
    break_load: float           # sigma_ut A, N
    iterations: int
    converged: bool
    wall_s: float
    flyby: Flyby
    solution: object            # a kernels Solution (the paper's gravity) or a ReeledSolution (exact)
    gravity: str = "second-order"
    t_release: float = math.nan  # exact: the release (min e2) on the solution's clock

    @property
    def design_tension(self) -> float:
        """What the sizing holds: the peak tension at the centre of mass (eq 29 with the axial
        inertia, cm_tension), or the spring's T if that is larger (it is the tension averaged
        over the tether, so it exceeds the centre's only in a snap's wave, which the lumped
        chain resolves)."""
        return max(self.tension_cm_max, self.spring_tension_max)

    @property
    def strain_max(self) -> float:
        return self.length_max / self.rest_length - 1.0


def simulate_elastic(flyby: Flyby, material: Material, elasticity: Elasticity = Elasticity(),
                     tether_mass: float | None = None, rtol: float = DEFAULT_TOLERANCE,
                     atol: float = DEFAULT_TOLERANCE, iterations: int = 0, converged: bool = True,
                     t_start: float | None = None, integrator: str = "compiled",
                     gravity: str = "second-order") -> ElasticResult:
    """One flyby of the elastic tether through the solver seam (``integrator``: a name of
    tether_capture/integrators.py) under ``gravity`` (core/schema.py's GRAVITY_MODELS; exact:
    rtol and atol at most EXACT_TOLERANCE, the rigid exact model's)."""
    t0 = time.perf_counter() if t_start is None else t_start
    fb, p = elastic_flyby(flyby, material, elasticity, tether_mass)
    if gravity_model(gravity) == GRAVITY_EXACT:
        return _simulate_exact(fb, p, material, min(rtol, EXACT_TOLERANCE), min(atol, EXACT_TOLERANCE), iterations,
                               converged, t0, integrator)
    sol = solve(fb, integrator, rtol, atol, params=p)
    s = summarize(sol)
    tsmax, _ = sol.extremum(K.Q_CONTROL_TENSION, +1.0)
    tsmin, _ = sol.extremum(K.Q_CONTROL_TENSION, -1.0)
    lmax, _ = sol.extremum(K.Q_LENGTH, +1.0)
    tcm, _ = dense_extremum(lambda f: cm_tension(sol, f), sol.ts, +1.0)
    mt = fb.system.tether_mass
    area = mt / (material.density * fb.system.length)
    return ElasticResult(s.e2_min, s.f_at_e2_min, s.tension_max, s.f_at_tension_max, s.tension_min, tcm, tsmax, tsmin,
                         fb.initial.length_ratio * fb.system.length, lmax, K.elastic_spring(p)[1], mt,
                         diameter_from_area(area), material.strength * area, iterations, converged,
                         time.perf_counter() - t0, fb, sol)


def _simulate_exact(fb: Flyby, p, material: Material, rtol, atol, iterations, converged, t0,
                    integrator) -> ElasticResult:
    """simulate_elastic under exact gravity: core.reeled_gravity's vector model in the elastic
    length mode; the true anomalies are the actual centre of mass's."""
    from .reeled_gravity import solve_reeled

    s = solve_reeled(fb, "exact", rtol, atol, integrator=integrator, params=p)
    e2, te = s.extremum(s.eccentricity, -1.0)
    tmax, tt = s.extremum(s.tension, +1.0)
    tmin, _ = s.extremum(s.tension, -1.0)
    tcm, _ = s.extremum(s.strained_tension, +1.0)
    tsmax, _ = s.extremum(s.control_tension, +1.0)
    tsmin, _ = s.extremum(s.control_tension, -1.0)
    lmax, _ = s.extremum(s.length, +1.0)
    mt = fb.system.tether_mass
    area = mt / (material.density * fb.system.length)
    return ElasticResult(e2, s.true_anomaly(te), tmax, s.true_anomaly(tt), tmin, tcm, tsmax, tsmin,
                         fb.initial.length_ratio * fb.system.length, lmax, K.elastic_spring(p)[1], mt,
                         diameter_from_area(area), material.strength * area, iterations, converged,
                         time.perf_counter() - t0, fb, s, "exact", te)


def released_payload(r: ElasticResult, helio):
    """(the payload's elements at the release, min e2; core.capture.Validity of the run up to it) of
    either gravity's ElasticResult, for core.capture.judge."""
    from .flyby import run_validity, validity
    from .kernels import BODY_PAYLOAD

    sol = r.solution
    if r.gravity != "exact":        # a kernels Solution
        from . import body_elements
        return body_elements(sol, r.f_at_e2_min, BODY_PAYLOAD), validity(sol, r.f_at_e2_min, helio)
    payload = sol.body_elements(r.t_release, BODY_PAYLOAD)
    longest, _ = sol.extremum(sol.length, +1.0, r.t_release)
    tmin, _ = sol.extremum(sol.control_tension, -1.0, r.t_release)
    return payload, run_validity(r.flyby, r.f_at_e2_min, helio, tmin, payload["periapsis_m"], longest)


def size_elastic(flyby: Flyby, material: Material, elasticity: Elasticity = Elasticity(),
                 rtol: float = DEFAULT_TOLERANCE, atol: float = DEFAULT_TOLERANCE,
                 tolerance: float = SIZING_TOLERANCE, max_iterations: int = 60,
                 integrator: str = "compiled", gravity: str = "second-order") -> ElasticResult:
    """Eqs (30)-(31) for the elastic tether (core.sizing.iterate_area), from the rigid sizing's
    cross-section (EA = 0 would hold nothing); every iteration re-settles the start and re-integrates."""
    t0 = time.perf_counter()
    L = flyby.system.length

    def peak_tension(area):
        return simulate_elastic(flyby, material, elasticity, material.density * area * L, rtol, atol,
                                integrator=integrator, gravity=gravity).design_tension

    area, it, converged = iterate_area(peak_tension, material, size_tether(flyby, material, integrator).area,
                                       tolerance, max_iterations)
    return simulate_elastic(flyby, material, elasticity, material.density * area * L, rtol, atol, it, converged, t0,
                            integrator, gravity)


def elastic_stepper(flyby: Flyby, material: Material, elasticity: Elasticity, step_s: float,
                    rtol: float = DEFAULT_TOLERANCE, atol: float = DEFAULT_TOLERANCE, gravity: str = "second-order"):
    """A FlybyStepper (what the dynamics node runs) on the elastic tether: nobody commands the
    tension, the spring law sets it; a slack tether is allowed (tension only), not a fault. Under
    exact gravity the whole flyby is integrated once (core.exact_stepper's way: nothing commands
    it) and each step reads the dense solution."""
    from .stepper import FAULT_NONE, FAULT_SLACK_TETHER, FlybyStepper

    fb, p = elastic_flyby(flyby, material, elasticity)

    class SlackIsNoFault:
        def advance(self, tension=None):
            st = super().advance(None)
            if self.fault == FAULT_SLACK_TETHER:
                self.fault = FAULT_NONE
                st = self.state()
            return st

    if gravity_model(gravity) == GRAVITY_EXACT:
        return _exact_stepper(fb, p, step_s, rtol, atol, SlackIsNoFault)

    class ElasticFlybyStepper(SlackIsNoFault, FlybyStepper):
        def __init__(self):
            super().__init__(fb, step_s, False, rtol, atol)
            self.p = p.copy()
            self.y = fb.initial_state()
            self.applied_tension = float(K.elastic_tension(self.f, self.y, self.p))

    return ElasticFlybyStepper()


def _exact_stepper(fb: Flyby, p, step_s, rtol, atol, slack_is_no_fault):
    """elastic_stepper under exact gravity: core.exact_stepper.ExactFlybyStepper on the elastic
    tether's vector solution (core.reeled_gravity), its length and the spring's tension."""
    from .exact_stepper import ExactFlybyStepper
    from .kernels import BODY_MAIN, BODY_PAYLOAD
    from .reeled_gravity import reeled_body, solve_reeled

    sol = solve_reeled(fb, "exact", min(rtol, EXACT_TOLERANCE), min(atol, EXACT_TOLERANCE), params=p)

    class ElasticExactStepper(slack_is_no_fault, ExactFlybyStepper):
        def __init__(self):
            super().__init__(fb, step_s, False, rtol, atol, solution=sol)
            self.p = p.copy()

        def _bodies_at(self, t: float):
            s = self.exact
            y = s.sol(self._tau(t))
            L, V = s.units.length, s.units.velocity
            pos2, vel2 = reeled_body(y, s.q, BODY_PAYLOAD)
            pos1, vel1 = reeled_body(y, s.q, BODY_MAIN)
            return (pos2 * L, vel2 * V), (pos1 * L, vel1 * V), y

        def _tension_cm(self, y) -> float:
            return self.exact.strained_tension(self._tau(self.sim_time()))

        def _end_tension(self, y) -> float:
            return self.exact.control_tension(self._tau(self.sim_time()))

        def _length(self, y, fd: float):
            u = self.exact.units
            L = fb.system.length
            length, rate = float(y[12]) * u.length, float(y[13]) * u.velocity
            return length, rate, length / L, rate / (L * fd)

    return ElasticExactStepper()
