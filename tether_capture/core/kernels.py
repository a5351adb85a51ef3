"""Compiled physics kernels: every equation of the model, written once.

All functions here are numba ``njit`` functions on plain floats and arrays, so
that the compiled integrator calls them at machine speed and the scipy
reference path calls the very same functions. Equation numbers refer to the
paper (Williams/Blanksby-style dumbbell model of tethered planetary capture).

State vector ``y`` (independent variable: the centre of mass's true anomaly f,
primes are d/df):  y = [theta, theta', phi, phi', lambda, lambda']
with theta the in-plane and phi the out-of-plane libration angle (rad) and
lambda = l / L the nondimensional tether length.

System parameters travel in one float64 array ``p`` indexed by the constants
below; commanded-length nodes travel as two arrays (true anomaly, lambda_c).
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from .jitarg import RightHandSide

# --- layout of the parameter vector -------------------------------------------
P_ECC = 0          # eccentricity of the centre of mass's conic
P_MU = 1           # gravitational parameter, m^3/s^2
P_SLR = 2          # semi-latus rectum of the conic, m
P_M1 = 3           # main spacecraft mass, kg
P_M2 = 4           # payload mass, kg
P_MT = 5           # tether mass, kg
P_LENGTH = 6       # nominal tether length L, m
P_LINE_DENSITY = 7  # rho*A, kg/m
P_PHI2 = 8         # eqs (8)-(10); for MODE_ELASTIC those of a tether strained in place (set_tether_mass)
P_PHI3 = 9
P_PHI4 = 10
P_MODE = 11        # length mode, see MODE_*
P_K1 = 12          # eq (43) length gain
P_K2 = 13          # eq (43) length-rate gain
P_TENSION_HOLD = 14  # held control tension, N (MODE_HELD_TENSION)
P_MASS = 15        # total mass m = m1 + m2 + mt
P_YOUNG = 16       # MODE_ELASTIC: Young's modulus E, Pa (core/elastic.py)
P_DENSITY = 17     # MODE_ELASTIC: tether density rho, kg/m^3 (A = line density / rho)
P_REST_LENGTH = 18  # MODE_ELASTIC: unstretched length l0, m
P_DAMPING = 19     # MODE_ELASTIC: damping ratio of the axial mode
P_AXIAL_MASS = 20  # eq (15)'s mass for l'': m1 (m2 + mt) / m (deployed from m1); MODE_ELASTIC: m*
N_PARAMS = 21

MODE_RIGID = 0         # u = u0: the length stays as it is (fixed-length tether)
MODE_LENGTH_LAW = 1    # eq (43): u = u0 + k1 (lambda - lambda_c) + k2 lambda'
MODE_HELD_TENSION = 2  # dimensional tension held constant (zero-order hold)
MODE_ELASTIC = 3       # T = EA (l / l0 - 1) + c dl/dt, tension only (core/elastic.py)

# quantities that the extremum search understands
Q_PAYLOAD_ECC = 0
Q_MAIN_ECC = 1
Q_TENSION_CM = 2       # eq (29)
Q_REEL_RATE = 3        # dl/dt, m/s
Q_CONTROL_TENSION = 4  # T of eq (15), N
Q_LENGTH = 5           # l, m

BODY_MAIN = 1
BODY_PAYLOAD = 2


@njit(cache=True)
def mass_parameters(m1, m2, mt):
    """Total mass, reduced mass m* and eqs (7)-(10): returns (m, m*, Phi1..Phi4)."""
    m = m1 + m2 + mt
    mstar = (m1 + 0.5 * mt) * (m2 + 0.5 * mt) / m - mt / 6.0
    phi1 = mstar / m
    phi2 = m1 * (m2 + 0.5 * mt) / (m * mstar)
    phi3 = (2.0 * m1 - m) * (0.5 * mt) / (m1 * (m2 + mt))
    phi4 = (m2 + 0.5 * mt) / (m2 + mt)
    return m, mstar, phi1, phi2, phi3, phi4


@njit(cache=True)
def set_tether_mass(p, mt):
    """Put a tether mass into ``p``: line density and the mass parameters follow.

    Eqs (13)-(15)'s Phi2-Phi4 and axial mass m1 (m2 + mt)/m are those of a tether deployed from
    m1 (the paper's assumption 5). A tether that is not reeled but strains in place (MODE_ELASTIC)
    stretches uniformly, every element at x moving with x l'/l: its Lagrangian has the axial
    kinetic energy m* l'^2 / 2 and no mass through a deployer, so Phi2 = Phi4 = 1, Phi3 = 0 and
    the axial mass is m* (docs/beyond_the_paper.md)."""
    m, mstar, phi1, phi2, phi3, phi4 = mass_parameters(p[P_M1], p[P_M2], mt)
    p[P_MT] = mt
    p[P_MASS] = m
    p[P_LINE_DENSITY] = mt / p[P_LENGTH]
    if int(p[P_MODE]) == MODE_ELASTIC:
        p[P_PHI2] = 1.0
        p[P_PHI3] = 0.0
        p[P_PHI4] = 1.0
        p[P_AXIAL_MASS] = mstar
    else:
        p[P_PHI2] = phi2
        p[P_PHI3] = phi3
        p[P_PHI4] = phi4
        p[P_AXIAL_MASS] = p[P_M1] * (p[P_M2] + mt) / m


@njit(cache=True, inline="always")
def distances_from_masses(l, m1, m2, mt):
    """r1, r2: m1 sits at x = -r1 and m2 at x = +r2 from the centre of mass (m)."""
    m = m1 + m2 + mt
    return l * (m2 + 0.5 * mt) / m, l * (m1 + 0.5 * mt) / m


@njit(cache=True, inline="always")
def end_mass_distances(p, lam):
    """Distances of m1 and m2 from the centre of mass at lambda = l / L (m)."""
    return distances_from_masses(lam * p[P_LENGTH], p[P_M1], p[P_M2], p[P_MT])



# --- the parameter vector: built, changed and read only through these -------------
def build_params(eccentricity, mu, semi_latus_rectum, main_mass, payload_mass, length, tether_mass,
                 mode=MODE_RIGID, k1=0.0, k2=0.0, held_tension=0.0):
    """A new parameter vector ``p`` (the P_* layout): conic, system, length mode and gains."""
    p = np.zeros(N_PARAMS)
    p[P_ECC] = eccentricity
    p[P_MU] = mu
    p[P_SLR] = semi_latus_rectum
    p[P_M1] = main_mass
    p[P_M2] = payload_mass
    p[P_LENGTH] = length
    p[P_MODE] = mode
    set_tether_mass(p, tether_mass)
    p[P_K1] = k1
    p[P_K2] = k2
    p[P_TENSION_HOLD] = held_tension
    return p


@njit(cache=True)
def set_mode(p, mode):
    """The length mode (MODE_*) of ``p``."""
    p[P_MODE] = mode


@njit(cache=True)
def set_length_law(p, k1, k2):
    """Eq (43)'s law with gains k1, k2 as the length mode of ``p``."""
    p[P_MODE] = MODE_LENGTH_LAW
    p[P_K1] = k1
    p[P_K2] = k2


@njit(cache=True)
def set_held_tension(p, tension):
    """The tension (N) held over a step in MODE_HELD_TENSION."""
    p[P_TENSION_HOLD] = tension


@njit(cache=True)
def set_elastic(p, young, density, rest_length, damping):
    """MODE_ELASTIC with Young's modulus (Pa), density (kg/m^3), rest length (m), damping ratio."""
    p[P_MODE] = MODE_ELASTIC
    p[P_YOUNG] = young
    p[P_DENSITY] = density
    p[P_REST_LENGTH] = rest_length
    p[P_DAMPING] = damping
    set_tether_mass(p, p[P_MT])   # the coefficients of a tether strained in place


@njit(cache=True)
def gravitational_parameter(p):
    return p[P_MU]


@njit(cache=True)
def nominal_length(p):
    """L, m: lambda = l / L."""
    return p[P_LENGTH]


@njit(cache=True)
def masses(p):
    """(m1, m2, mt), kg."""
    return p[P_M1], p[P_M2], p[P_MT]


@njit(cache=True)
def conic_of(p):
    """(eccentricity, mu, semi-latus rectum) of the centre of mass's conic."""
    return p[P_ECC], p[P_MU], p[P_SLR]


@njit(cache=True)
def elastic_spring(p):
    """MODE_ELASTIC's axial spring: (EA (N), rest length l0 (m), k = EA/l0 (N/m),
    c = 2 zeta sqrt(k M) (N s/m), M the axial mass (kg; m* for MODE_ELASTIC, set_tether_mass))."""
    ea = p[P_YOUNG] * p[P_LINE_DENSITY] / p[P_DENSITY]
    l0 = p[P_REST_LENGTH]
    k = ea / l0
    m_axial = p[P_AXIAL_MASS]
    return ea, l0, k, 2.0 * p[P_DAMPING] * math.sqrt(k * m_axial), m_axial

# --- the centre of mass's Keplerian conic, eqs (11)-(12) -----------------------
@njit(cache=True, inline="always")
def conic_radius(f, ecc, slr):
    return slr / (1.0 + ecc * math.cos(f))


@njit(cache=True, inline="always")
def conic_anomaly_rate(f, ecc, mu, slr):
    """df/dt of eq (12), written with the semi-latus rectum p = a(1 - e^2)."""
    kappa = 1.0 + ecc * math.cos(f)
    return math.sqrt(mu / (slr * slr * slr)) * kappa * kappa


@njit(cache=True, inline="always")
def conic_radial_rate(f, ecc, mu, slr):
    return math.sqrt(mu / slr) * ecc * math.sin(f)


# --- control ------------------------------------------------------------------
@njit(cache=True, inline="always")
def interval_index(xs, x):
    """k with xs[k] <= x < xs[k+1] (xs increasing), clamped to [0, len(xs) - 2]."""
    n = xs.shape[0]
    if x <= xs[0]:
        return 0
    if x >= xs[n - 1]:
        return n - 2
    lo = 0
    hi = n - 1
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if xs[mid] <= x:
            lo = mid
        else:
            hi = mid
    return lo


@njit(cache=True, inline="always")
def commanded_length(f, node_f, node_lambda):
    """lambda_c(f): linear between nodes, held flat outside them."""
    n = node_f.shape[0]
    if n == 0:
        return 1.0
    if f <= node_f[0]:
        return node_lambda[0]
    if f >= node_f[n - 1]:
        return node_lambda[n - 1]
    lo = interval_index(node_f, f)
    hi = lo + 1
    w = (f - node_f[lo]) / (node_f[hi] - node_f[lo])
    return node_lambda[lo] + w * (node_lambda[hi] - node_lambda[lo])


@njit(cache=True, inline="always")
def tension_scale(f, p):
    """N per unit of nondimensional tension u: the axial mass (m1 (m2 + mt) / m) * L * fdot^2."""
    fd = conic_anomaly_rate(f, p[P_ECC], p[P_MU], p[P_SLR])
    return p[P_AXIAL_MASS] * p[P_LENGTH] * fd * fd


@njit(cache=True, inline="always")
def length_acceleration_free(f, y, p):
    """Eq (15) without the tension term: u0, the u that makes lambda'' = 0."""
    ecc = p[P_ECC]
    kappa = 1.0 + ecc * math.cos(f)
    esk = ecc * math.sin(f) / kappa
    w = y[1] + 1.0
    cth = math.cos(y[0])
    cph = math.cos(y[2])
    lam = y[4]
    dlam = y[5]
    return (2.0 * esk * dlam - p[P_PHI3] * dlam * dlam / lam
            + p[P_PHI4] * lam * (y[3] * y[3] + w * w * cph * cph
                                 + (3.0 * cth * cth * cph * cph - 1.0) / kappa))


@njit(cache=True)
def control_input(f, y, p, node_f, node_lambda):
    """Nondimensional control tension u in the current mode (eq 43 for the law)."""
    return control_input_from_free(f, y, p, node_f, node_lambda,
                                   length_acceleration_free(f, y, p))


@njit(cache=True, inline="always")
def length_law_input(f, y, p, node_f, node_lambda, u0):
    """Eq (43): u = u0 + k1 (lambda - lambda_c) + k2 lambda' (MODE_LENGTH_LAW)."""
    lam_c = commanded_length(f, node_f, node_lambda)
    return u0 + p[P_K1] * (y[4] - lam_c) + p[P_K2] * y[5]


@njit(cache=True, inline="always")
def held_tension_input(f, p):
    """u of the held tension T: T / (N per unit u) (MODE_HELD_TENSION)."""
    return p[P_TENSION_HOLD] / tension_scale(f, p)


@njit(cache=True)
def control_input_from_free(f, y, p, node_f, node_lambda, u0):
    """u given u0 (eq 43's zero-acceleration input), so callers compute u0 once."""
    mode = int(p[P_MODE])
    if mode == MODE_LENGTH_LAW:
        return length_law_input(f, y, p, node_f, node_lambda, u0)
    if mode == MODE_HELD_TENSION:
        return held_tension_input(f, p)
    if mode == MODE_ELASTIC:
        return elastic_tension(f, y, p) / tension_scale(f, p)
    return u0


@njit(cache=True)
def elastic_tension(f, y, p):
    """Eq (15)'s T for an elastic tether not being reeled (N): EA (l/l0 - 1) plus a damping
    force c dl/dt with c = 2 zeta sqrt(k M), k = EA/l0, M the axial mass (m*); zero when slack."""
    ea, l0, k, c, _ = elastic_spring(p)
    l = y[4] * p[P_LENGTH]
    if l <= l0:
        return 0.0
    t = k * (l - l0) + c * reel_rate(f, y, p)
    return t if t > 0.0 else 0.0


# --- equations of motion (13)-(15) -------------------------------------------
@njit(cache=True, inline="always", error_model="numpy", _nrt=False)
def rhs_rigid(f, y, p, node_f, node_lambda, dy):
    """Eqs (13)-(15) for a fixed length (lambda'' = 0), whatever the mode in p says; writes dy/df
    into ``dy``. Calls no function: a call (``rhs``'s length modes) makes numba keep reference
    counts on every array at every evaluation, about half of what an evaluation costs."""
    ecc = p[P_ECC]
    kappa = 1.0 + ecc * math.cos(f)
    esk = ecc * math.sin(f) / kappa
    th = y[0]
    w = y[1] + 1.0
    ph = y[2]
    dph = y[3]
    lam = y[4]
    dlam = y[5]
    sth = math.sin(th)
    cth = math.cos(th)
    sph = math.sin(ph)
    cph = math.cos(ph)
    rate_ratio = p[P_PHI2] * dlam / lam
    dy[0] = y[1]
    # eq (13)
    dy[1] = 2.0 * w * (esk + dph * sph / cph - rate_ratio) - 3.0 / kappa * sth * cth
    dy[2] = dph
    # eq (14)
    dy[3] = (2.0 * esk * dph - 2.0 * rate_ratio * dph
             - (w * w + 3.0 / kappa * cth * cth) * sph * cph)
    dy[4] = dlam
    dy[5] = 0.0


@njit(cache=True, inline="always", error_model="numpy", _nrt=False)
def rhs(f, y, p, node_f, node_lambda, dy):
    """Eqs (13)-(15) in true anomaly, in the length mode of ``p``; writes dy/df into ``dy``
    (in MODE_RIGID exactly ``rhs_rigid``)."""
    rhs_rigid(f, y, p, node_f, node_lambda, dy)
    # eq (15): lambda'' = (free terms) - u
    if int(p[P_MODE]) != MODE_RIGID:
        u0 = length_acceleration_free(f, y, p)
        dy[5] = u0 - control_input_from_free(f, y, p, node_f, node_lambda, u0)


@njit(cache=True, inline="always", error_model="numpy", _nrt=False)
def rhs_held_tension(f, y, p, node_f, node_lambda, dy):
    """``rhs`` in MODE_HELD_TENSION (the suite's and the Monte Carlo's controlled steps), the same
    operations without the mode dispatch: every callee is inlined, so numba keeps no reference
    counts per evaluation (see rhs_rigid)."""
    rhs_rigid(f, y, p, node_f, node_lambda, dy)
    u0 = length_acceleration_free(f, y, p)
    dy[5] = u0 - held_tension_input(f, p)


@njit(cache=True, inline="always", error_model="numpy", _nrt=False)
def rhs_length_law(f, y, p, node_f, node_lambda, dy):
    """``rhs`` in MODE_LENGTH_LAW (eq 43 on the commanded length: the closed loop and the control
    optimiser), the same operations without the mode dispatch, every callee inlined."""
    rhs_rigid(f, y, p, node_f, node_lambda, dy)
    u0 = length_acceleration_free(f, y, p)
    dy[5] = u0 - length_law_input(f, y, p, node_f, node_lambda, u0)


# The right-hand sides as arguments of the compiled integrator (core/jitarg.py, core/ode.py).
RHS = RightHandSide(rhs)
RHS_RIGID = RightHandSide(rhs_rigid)
RHS_HELD_TENSION = RightHandSide(rhs_held_tension)
RHS_LENGTH_LAW = RightHandSide(rhs_length_law)


def rhs_for_mode(mode) -> RightHandSide:
    """The right-hand side to integrate a tether in length mode ``mode`` with."""
    mode = int(mode)
    if mode == MODE_RIGID:
        return RHS_RIGID
    if mode == MODE_HELD_TENSION:
        return RHS_HELD_TENSION
    return RHS_LENGTH_LAW if mode == MODE_LENGTH_LAW else RHS


def rhs_for(p) -> RightHandSide:
    """The right-hand side to integrate the parameter vector ``p`` with (by its length mode)."""
    return rhs_for_mode(p[P_MODE])


# --- end-mass kinematics (16)-(17) and osculating elements (19)-(20) -----------
@njit(cache=True, inline="always")
def body_position_velocity(f, y, p, body):
    """Inertial position and velocity of an end mass, eqs (16)-(17), as a 6-tuple.

    body = BODY_MAIN (m1 at x = -r1) or BODY_PAYLOAD (m2 at x = +r2). The length
    rate enters through dx/dt, since r1 and r2 scale with l.
    """
    ecc = p[P_ECC]
    mu = p[P_MU]
    slr = p[P_SLR]
    R = conic_radius(f, ecc, slr)
    fd = conic_anomaly_rate(f, ecc, mu, slr)
    Rd = conic_radial_rate(f, ecc, mu, slr)
    r1, r2 = end_mass_distances(p, y[4])
    if body == BODY_MAIN:
        x = -r1
    else:
        x = r2
    # dx/dt = x * (dl/dt) / l = x * lambda' * fdot / lambda
    xd = x * y[5] * fd / y[4]
    th = y[0]
    ph = y[2]
    phd = y[3] * fd
    cf = math.cos(f)
    sf = math.sin(f)
    ca = math.cos(f + th)
    sa = math.sin(f + th)
    cph = math.cos(ph)
    sph = math.sin(ph)
    spin = fd + y[1] * fd
    return (R * cf + x * cph * ca,
            R * sf + x * cph * sa,
            x * sph,
            Rd * cf - R * fd * sf + xd * cph * ca - x * phd * sph * ca - x * spin * cph * sa,
            Rd * sf + R * fd * cf + xd * cph * sa - x * phd * sph * sa + x * spin * cph * ca,
            xd * sph + x * phd * cph)


@njit(cache=True)
def body_state(f, y, p, body, pos, vel):
    """body_position_velocity into two 3-arrays."""
    px, py, pz, vx, vy, vz = body_position_velocity(f, y, p, body)
    pos[0] = px
    pos[1] = py
    pos[2] = pz
    vel[0] = vx
    vel[1] = vy
    vel[2] = vz


@njit(cache=True, inline="always")
def eccentricity_vector(px, py, pz, vx, vy, vz, mu):
    """Eq (20): e = ((V^2 - mu/R) R - (R.V) V) / mu."""
    r = math.sqrt(px * px + py * py + pz * pz)
    v2 = vx * vx + vy * vy + vz * vz
    rv = px * vx + py * vy + pz * vz
    c = v2 - mu / r
    return (c * px - rv * vx) / mu, (c * py - rv * vy) / mu, (c * pz - rv * vz) / mu


@njit(cache=True)
def orbital_elements(pos, vel, mu, out):
    """Osculating elements of a point mass.

    out = [a (m, eq 19; < 0 when unbound), e (eq 20), i (rad, from h = R x V, not
    eq 21), periapsis radius (m), apoapsis radius (m, inf when unbound),
    specific energy (J/kg, eq 18), latitude of periapsis (rad, what eq 21 gives)].
    """
    r = math.sqrt(pos[0] * pos[0] + pos[1] * pos[1] + pos[2] * pos[2])
    v2 = vel[0] * vel[0] + vel[1] * vel[1] + vel[2] * vel[2]
    ex, ey, ez = eccentricity_vector(pos[0], pos[1], pos[2], vel[0], vel[1], vel[2], mu)
    ecc = math.sqrt(ex * ex + ey * ey + ez * ez)
    hx = pos[1] * vel[2] - pos[2] * vel[1]
    hy = pos[2] * vel[0] - pos[0] * vel[2]
    hz = pos[0] * vel[1] - pos[1] * vel[0]
    h = math.sqrt(hx * hx + hy * hy + hz * hz)
    slr = h * h / mu
    out[0] = r / (2.0 - r * v2 / mu)
    out[1] = ecc
    out[2] = math.acos(min(1.0, max(-1.0, hz / h)))
    out[3] = slr / (1.0 + ecc)
    out[4] = slr / (1.0 - ecc) if ecc < 1.0 else math.inf
    out[5] = 0.5 * v2 - mu / r
    out[6] = math.atan2(ez, math.sqrt(ex * ex + ey * ey))


@njit(cache=True, inline="always")
def body_eccentricity(f, y, p, body):
    px, py, pz, vx, vy, vz = body_position_velocity(f, y, p, body)
    ex, ey, ez = eccentricity_vector(px, py, pz, vx, vy, vz, p[P_MU])
    return math.sqrt(ex * ex + ey * ey + ez * ez)


# --- tension: eqs (28), (29) and the control tension of eq (15) -------------------
@njit(cache=True, inline="always")
def libration_geometry(f, y, p):
    """What eqs (28)-(29) take of the state whatever the tether mass: R, cos(phi)cos(theta) and
    the squared rotation rate (a sizing changes the mass on one trajectory: core/extrema.py)."""
    ecc = p[P_ECC]
    slr = p[P_SLR]
    R = conic_radius(f, ecc, slr)
    fd = conic_anomaly_rate(f, ecc, p[P_MU], slr)
    cc = math.cos(y[2]) * math.cos(y[0])
    spin = fd * (1.0 + y[1])
    phd = fd * y[3]
    omega2 = phd * phd + spin * spin * math.cos(y[2]) ** 2
    return R, cc, omega2


@njit(cache=True, inline="always")
def _tension_geometry(f, y, p):
    """What eqs (28)-(29) share: R, r1, r2, cos(phi)cos(theta), the squared rotation rate."""
    R, cc, omega2 = libration_geometry(f, y, p)
    r1, r2 = end_mass_distances(p, y[4])
    return R, r1, r2, cc, omega2


@njit(cache=True, inline="always")
def tension_cm_from(R, r1, cc, omega2, p):
    """Eq (29) given the geometry (_tension_geometry's R, r1, cc, omega2), N."""
    mu = p[P_MU]
    m1 = p[P_M1]
    rho_a = p[P_LINE_DENSITY]
    R1 = math.sqrt(R * R + r1 * r1 - 2.0 * R * r1 * cc)
    return (r1 * (m1 + rho_a * 0.5 * r1) * omega2
            - mu / R * (m1 / R * cc + rho_a * (1.0 + r1 / R * cc))
            + mu / R1 * (rho_a + m1 * (R * cc - r1) / (R1 * R1)))


@njit(cache=True, inline="always")
def tension_cm(f, y, p):
    """Eq (29): the tether's maximum tension, at the centre of mass (N)."""
    R, r1, _, cc, omega2 = _tension_geometry(f, y, p)
    return tension_cm_from(R, r1, cc, omega2, p)


@njit(cache=True)
def end_tensions(f, y, p):
    """Tension at m1 (eq 28) and, by the same derivation, at m2 (N)."""
    mu = p[P_MU]
    R, r1, r2, cc, omega2 = _tension_geometry(f, y, p)
    g_cm = mu / (R * R) * cc
    R1 = math.sqrt(R * R + r1 * r1 - 2.0 * R * r1 * cc)
    R2 = math.sqrt(R * R + r2 * r2 + 2.0 * R * r2 * cc)
    t1 = p[P_M1] * (r1 * omega2 - g_cm + mu * (R * cc - r1) / (R1 * R1 * R1))
    t2 = p[P_M2] * (r2 * omega2 + g_cm - mu * (R * cc + r2) / (R2 * R2 * R2))
    return t1, t2


@njit(cache=True)
def control_tension(f, y, p, node_f, node_lambda):
    """The control tension T of eq (15), N."""
    return control_input(f, y, p, node_f, node_lambda) * tension_scale(f, p)


@njit(cache=True, inline="always")
def reel_rate(f, y, p):
    """dl/dt = lambda' * L * fdot (m/s)."""
    return y[5] * p[P_LENGTH] * conic_anomaly_rate(f, p[P_ECC], p[P_MU], p[P_SLR])


@njit(cache=True, inline="always")
def tether_length(y, p):
    """l = lambda L (m)."""
    return y[4] * p[P_LENGTH]


@njit(cache=True, inline="always")
def quantity(q, f, y, p, node_f, node_lambda):
    """The scalar ``q`` (one of Q_*) at (f, y): what extremum searches look at."""
    if q == Q_PAYLOAD_ECC:
        return body_eccentricity(f, y, p, BODY_PAYLOAD)
    if q == Q_MAIN_ECC:
        return body_eccentricity(f, y, p, BODY_MAIN)
    if q == Q_TENSION_CM:
        return tension_cm(f, y, p)
    if q == Q_REEL_RATE:
        return reel_rate(f, y, p)
    if q == Q_CONTROL_TENSION:
        return control_tension(f, y, p, node_f, node_lambda)
    return tether_length(y, p)


# --- one call for everything a published state carries ---------------------------
S_RADIUS = 0
S_RADIAL_RATE = 1
S_ANOMALY_RATE = 2
S_THETA_RATE = 3
S_PHI_RATE = 4
S_LENGTH = 5
S_LENGTH_RATE = 6
S_TENSION_CM = 7
S_CONTROL_TENSION = 8
S_ZERO_ACCEL_TENSION = 9
S_TENSION_PER_U = 10
S_PAYLOAD = 11   # 13 values: 7 elements (orbital_elements order), position, velocity
S_MAIN = 24      # 13 values, likewise
N_SNAPSHOT = 37


@njit(cache=True)
def _body_into(f, y, p, body, out, at):
    pos = np.empty(3)
    vel = np.empty(3)
    body_state(f, y, p, body, pos, vel)
    el = np.empty(7)
    orbital_elements(pos, vel, p[P_MU], el)
    for i in range(7):
        out[at + i] = el[i]
    for i in range(3):
        out[at + 7 + i] = pos[i]
        out[at + 10 + i] = vel[i]


@njit(cache=True)
def snapshot(f, y, p, node_f, node_lambda, out):
    """Every derived quantity of the state at (f, y), SI units, into ``out`` (S_* layout)."""
    ecc = p[P_ECC]
    mu = p[P_MU]
    slr = p[P_SLR]
    fd = conic_anomaly_rate(f, ecc, mu, slr)
    scale = tension_scale(f, p)
    out[S_RADIUS] = conic_radius(f, ecc, slr)
    out[S_RADIAL_RATE] = conic_radial_rate(f, ecc, mu, slr)
    out[S_ANOMALY_RATE] = fd
    out[S_THETA_RATE] = y[1] * fd
    out[S_PHI_RATE] = y[3] * fd
    out[S_LENGTH] = y[4] * p[P_LENGTH]
    out[S_LENGTH_RATE] = y[5] * p[P_LENGTH] * fd
    out[S_TENSION_CM] = tension_cm(f, y, p)
    out[S_CONTROL_TENSION] = control_input(f, y, p, node_f, node_lambda) * scale
    out[S_ZERO_ACCEL_TENSION] = length_acceleration_free(f, y, p) * scale
    out[S_TENSION_PER_U] = scale
    _body_into(f, y, p, BODY_PAYLOAD, out, S_PAYLOAD)
    _body_into(f, y, p, BODY_MAIN, out, S_MAIN)
