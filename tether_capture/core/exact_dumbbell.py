"""A rigid dumbbell tether under exact point-mass gravity, its centre of mass free: the equations.

The paper's eqs (13)-(15) keep the gravity-gradient torque to second order in l/R and fix
the centre of mass on a Keplerian conic. Here the same rigid system (m1 at x = -r1, m2 at
x = +r2, a uniform tether of line density rho A between them; r1, r2 as in the model notes)
moves under the exact point-mass gravity of the planet on every mass element:

    m dV/dt = F = sum_k m_k g(R + x_k u) + rho A  int_{-r1}^{r2} g(R + x u) dx,
    g(r) = -mu r / |r|^3,
    I u x du'/dt = u x G,  G = sum_k x_k m_k g(.) + rho A int x g(.) dx        (torque u x G),

with u the unit vector from m1 to m2 and I = m1 r1^2 + m2 r2^2 + rho A (r1^3 + r2^3)/3 (= m* l^2
of the paper). The rod has no inertia about its own axis, so w = du/dt obeys

    dw/dt = (G - (G.u) u) / I - |w|^2 u.

State (time as the independent variable, lengths in units of the conic's periapsis radius r_p,
time in sqrt(r_p^3 / mu)): y = [R (3), V (3), u (3), w (3)].

``GRAVITY_SECOND_ORDER`` runs the same vector equations with the paper's model: the centre of
mass on F = -mu m R / R^3 (a Keplerian conic) and the torque truncated to the second-order
gravity gradient 3 mu I (u.R) (u x R) / R^5. It reproduces eqs (13)-(14) and is how the
difference between the two gravity models is isolated.

The rod integrals are core/rod_gravity.py's (Gauss-Legendre quadrature); the reeled tether
under exact gravity is core/reeled_gravity.py.

Tension at the centre of mass (x = 0, where the paper's eq 29 puts the maximum), from
Newton's law on the segment [-r1, 0]:

    T = m_s (dV/dt . u) + (m1 r1 + rho A r1^2 / 2) |w|^2 - F_s . u,   m_s = m1 + rho A r1,

F_s the exact gravity on that segment. With dV/dt = -mu R / R^3 (second-order mode) this is
eq (29) exactly; in the exact mode dV/dt = F / m.

The flyby of this model (its dense solution, summary and sizing) is core/exact_gravity.py.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from . import errors
from .jitarg import RightHandSide
from .kernels import BODY_MAIN, distances_from_masses, eccentricity_vector
from .rod_gravity import GL_POINTS, GRAVITY_EXACT, Units, _g, attitude_state, rod_moments

# parameter vector (nondimensional: mu = 1, masses in kg)
Q_MU = 0
Q_M1 = 1
Q_M2 = 2
Q_RHOA = 3     # line density, kg per unit length
Q_R1 = 4
Q_R2 = 5
Q_INERTIA = 6
Q_MASS = 7
Q_MODEL = 8
Q_GL = 9       # number of Gauss-Legendre nodes per half (as float)
N_Q = 10


@njit(cache=True)
def gravity_moments(y, q, glx, glw, a, b):
    """Exact gravity on the rod part x in [a, b] (no end masses): (F, G = int x g dx) times rho A."""
    return rod_moments(y, q[Q_RHOA], q[Q_MU], glx, glw, a, b)


@njit(cache=True)
def rhs(t, y, q, glx, glw):
    """d/dt of y = [R, V, u, w] for the model in q[Q_MODEL]."""
    out = np.empty(12)
    rhs_into(t, y, q, glx, glw, out)
    return out


@njit(cache=True, error_model="numpy", _nrt=False)
def rhs_into(t, y, q, glx, glw, out):
    """``rhs`` written into ``out``: the right-hand side the solver seam integrates (args q, glx, glw)."""
    mu = q[Q_MU]
    r1 = q[Q_R1]
    r2 = q[Q_R2]
    m1 = q[Q_M1]
    m2 = q[Q_M2]
    ux, uy, uz = y[6], y[7], y[8]
    wx, wy, wz = y[9], y[10], y[11]
    if int(q[Q_MODEL]) == GRAVITY_EXACT:
        F1x, F1y, F1z, G1x, G1y, G1z = gravity_moments(y, q, glx, glw, -r1, 0.0)
        F2x, F2y, F2z, G2x, G2y, G2z = gravity_moments(y, q, glx, glw, 0.0, r2)
        ax, ay, az = _g(y[0], y[1], y[2], ux, uy, uz, -r1, mu)
        bx, by, bz = _g(y[0], y[1], y[2], ux, uy, uz, r2, mu)
        Fx = F1x + F2x + m1 * ax + m2 * bx
        Fy = F1y + F2y + m1 * ay + m2 * by
        Fz = F1z + F2z + m1 * az + m2 * bz
        Gx = G1x + G2x - r1 * m1 * ax + r2 * m2 * bx
        Gy = G1y + G2y - r1 * m1 * ay + r2 * m2 * by
        Gz = G1z + G2z - r1 * m1 * az + r2 * m2 * bz
        m = q[Q_MASS]
        out[3] = Fx / m
        out[4] = Fy / m
        out[5] = Fz / m
    else:
        R2 = y[0] * y[0] + y[1] * y[1] + y[2] * y[2]
        R = math.sqrt(R2)
        k = -mu / (R2 * R)
        out[3] = k * y[0]
        out[4] = k * y[1]
        out[5] = k * y[2]
        # second-order gravity gradient: G = 3 mu I (u.R) R / R^5 (its u-component does not matter)
        c = 3.0 * mu * q[Q_INERTIA] * (ux * y[0] + uy * y[1] + uz * y[2]) / (R2 * R2 * R)
        Gx = c * y[0]
        Gy = c * y[1]
        Gz = c * y[2]
    out[0] = y[3]
    out[1] = y[4]
    out[2] = y[5]
    I = q[Q_INERTIA]
    gu = Gx * ux + Gy * uy + Gz * uz
    w2 = wx * wx + wy * wy + wz * wz
    out[6] = wx
    out[7] = wy
    out[8] = wz
    out[9] = (Gx - gu * ux) / I - w2 * ux
    out[10] = (Gy - gu * uy) / I - w2 * uy
    out[11] = (Gz - gu * uz) / I - w2 * uz


RHS = RightHandSide(rhs_into)


@njit(cache=True)
def tension_cm(t, y, q, glx, glw):
    """Tension at the centre of mass (nondimensional force), see the module docstring."""
    mu = q[Q_MU]
    r1 = q[Q_R1]
    m1 = q[Q_M1]
    rhoa = q[Q_RHOA]
    ux, uy, uz = y[6], y[7], y[8]
    d = rhs(t, y, q, glx, glw)
    F1x, F1y, F1z, _, _, _ = gravity_moments(y, q, glx, glw, -r1, 0.0)
    ax, ay, az = _g(y[0], y[1], y[2], ux, uy, uz, -r1, mu)
    Fsu = (F1x + m1 * ax) * ux + (F1y + m1 * ay) * uy + (F1z + m1 * az) * uz
    ms = m1 + rhoa * r1
    w2 = y[9] * y[9] + y[10] * y[10] + y[11] * y[11]
    return ms * (d[3] * ux + d[4] * uy + d[5] * uz) + (m1 * r1 + 0.5 * rhoa * r1 * r1) * w2 - Fsu


@njit(cache=True)
def invariants(y, q, glx, glw):
    """(energy, angular momentum 3-vector) of the exact model (nondimensional): both are
    conserved, since the planet's field is conservative and central."""
    mu = q[Q_MU]
    r1 = q[Q_R1]
    r2 = q[Q_R2]
    m = q[Q_MASS]
    I = q[Q_INERTIA]
    U = 0.0
    for lo, hi in ((-r1, 0.0), (0.0, r2)):
        half = 0.5 * (hi - lo)
        mid = 0.5 * (hi + lo)
        for i in range(glx.shape[0]):
            x = mid + half * glx[i]
            px = y[0] + x * y[6]
            py = y[1] + x * y[7]
            pz = y[2] + x * y[8]
            U -= half * glw[i] * q[Q_RHOA] * mu / math.sqrt(px * px + py * py + pz * pz)
    for x, mk in ((-r1, q[Q_M1]), (r2, q[Q_M2])):
        px = y[0] + x * y[6]
        py = y[1] + x * y[7]
        pz = y[2] + x * y[8]
        U -= mk * mu / math.sqrt(px * px + py * py + pz * pz)
    v2 = y[3] * y[3] + y[4] * y[4] + y[5] * y[5]
    w2 = y[9] * y[9] + y[10] * y[10] + y[11] * y[11]
    energy = 0.5 * m * v2 + 0.5 * I * w2 + U
    h = np.empty(3)
    h[0] = m * (y[1] * y[5] - y[2] * y[4]) + I * (y[7] * y[11] - y[8] * y[10])
    h[1] = m * (y[2] * y[3] - y[0] * y[5]) + I * (y[8] * y[9] - y[6] * y[11])
    h[2] = m * (y[0] * y[4] - y[1] * y[3]) + I * (y[6] * y[10] - y[7] * y[9])
    return energy, h


@njit(cache=True)
def body_eccentricity(y, q, body):
    """Osculating eccentricity (eq 20) of an end mass (nondimensional, mu = 1)."""
    x = -q[Q_R1] if body == BODY_MAIN else q[Q_R2]
    ex, ey, ez = eccentricity_vector(y[0] + x * y[6], y[1] + x * y[7], y[2] + x * y[8],
                                     y[3] + x * y[9], y[4] + x * y[10], y[5] + x * y[11], q[Q_MU])
    return math.sqrt(ex * ex + ey * ey + ez * ez)



def parameters(flyby, tether_mass: float, model: int, units: Units, gl_points: int = GL_POINTS):
    s = flyby.system
    L = s.length * flyby.initial.length_ratio
    r1, r2 = distances_from_masses(L, s.main_mass, s.payload_mass, tether_mass)
    rhoa = tether_mass / s.length          # the tether's line density (kg/m), fixed material
    q = np.zeros(N_Q)
    q[Q_MU] = 1.0
    q[Q_M1] = s.main_mass
    q[Q_M2] = s.payload_mass
    q[Q_RHOA] = rhoa * units.length
    q[Q_R1] = r1 / units.length
    q[Q_R2] = r2 / units.length
    q[Q_INERTIA] = (s.main_mass * r1 ** 2 + s.payload_mass * r2 ** 2 + rhoa * (r1 ** 3 + r2 ** 3) / 3.0) \
        / units.length ** 2
    q[Q_MASS] = s.main_mass + s.payload_mass + rhoa * L
    q[Q_MODEL] = model
    q[Q_GL] = gl_points
    return q


def initial_state(flyby, units: Units) -> np.ndarray:
    """Centre of mass on the conic at f_start; u and du/dt from (theta, phi) and their rates."""
    if flyby.control.varies_length or flyby.initial.length_rate != 0.0:
        raise errors.InputError("length_mode", flyby.control.mode, "rigid (0) for the exact-gravity model")
    return attitude_state(flyby, units)


