"""Point-mass gravity on a rigid rod: what the exact-gravity models share.

The gravity-model names (``GRAVITY_MODELS``: the paper's second-order gravity gradient or the
exact point-mass field), the exact field g(r) = -mu r / |r|^3 at a point R + x u of the tether,
its integrals over a part of the rod (``rod_moments``: the force and the first moment), the
nondimensional units (the conic's periapsis radius and sqrt(r_p^3 / mu)) and the attitude
state [R, V, u, w] at the start of a flyby.

The rod integrals use Gauss-Legendre quadrature (GL_POINTS nodes on each side of the centre
of mass); the integrand is analytic for l << R, so the quadrature error is far below the
integration tolerance (checked in test_gravity.py against twice as many nodes).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from . import errors, schema

GRAVITY_MODELS = schema.GRAVITY_MODELS     # core/schema.py
GRAVITY_SECOND_ORDER = 0
GRAVITY_EXACT = 1
EXACT_TOLERANCE = 1e-12
GL_POINTS = 8


def gravity_model(name: str) -> int:
    key = str(name).strip().lower().replace("_", "-")
    if key not in GRAVITY_MODELS:
        raise errors.InputError("gravity", name, "one of " + ", ".join(GRAVITY_MODELS))
    return GRAVITY_EXACT if key == "exact" else GRAVITY_SECOND_ORDER


def gauss_legendre(n: int):
    return np.polynomial.legendre.leggauss(int(n))


@njit(cache=True)
def _g(Rx, Ry, Rz, ux, uy, uz, x, mu):
    """Point-mass gravity (per unit mass) at R + x u."""
    px = Rx + x * ux
    py = Ry + x * uy
    pz = Rz + x * uz
    r2 = px * px + py * py + pz * pz
    k = -mu / (r2 * math.sqrt(r2))
    return k * px, k * py, k * pz


@njit(cache=True)
def rod_moments(y, rhoa, mu, glx, glw, a, b):
    """Exact gravity on the rod part x in [a, b] (no end masses), (F, G = int x g dx) times the line
    density rhoa (the reeled tether's changes with l)."""
    Fx = Fy = Fz = 0.0
    Gx = Gy = Gz = 0.0
    half = 0.5 * (b - a)
    mid = 0.5 * (b + a)
    for i in range(glx.shape[0]):
        x = mid + half * glx[i]
        wgt = half * glw[i] * rhoa
        gx, gy, gz = _g(y[0], y[1], y[2], y[6], y[7], y[8], x, mu)
        Fx += wgt * gx
        Fy += wgt * gy
        Fz += wgt * gz
        Gx += wgt * x * gx
        Gy += wgt * x * gy
        Gz += wgt * x * gz
    return Fx, Fy, Fz, Gx, Gy, Gz



@dataclass(frozen=True)
class Units:
    length: float   # m (the conic's periapsis radius)
    time: float     # s
    mu: float       # m^3/s^2

    @property
    def velocity(self) -> float:
        return self.length / self.time

    def force(self) -> float:
        """N per (kg x nondimensional acceleration)."""
        return self.length / self.time ** 2


    @classmethod
    def of(cls, conic) -> "Units":
        """The conic's periapsis radius and sqrt(r_p^3 / mu)."""
        return cls(conic.periapsis_radius, math.sqrt(conic.periapsis_radius ** 3 / conic.mu), conic.mu)


def libration_of(y):
    """(theta, phi) of the tether direction u = y[6:9] against the local vertical of the centre of
    mass at y[0:3] (the vector models' state [R, V, u, w, ...])."""
    f = math.atan2(y[1], y[0])
    phi = math.asin(max(-1.0, min(1.0, y[8])))
    return math.remainder(math.atan2(y[7], y[6]) - f, 2.0 * math.pi), phi


def attitude_state(flyby, units: Units) -> np.ndarray:
    """[R, V, u, w] at f_start: the centre of mass on the conic, u and du/dt from (theta, phi)."""
    f0 = flyby.f_start
    pos, vel = flyby.conic.state(f0)
    fd = flyby.conic.anomaly_rate(f0)
    ic = flyby.initial
    a = f0 + ic.theta
    ad = fd + ic.theta_rate
    ph, phd = ic.phi, ic.phi_rate
    u = np.array([math.cos(ph) * math.cos(a), math.cos(ph) * math.sin(a), math.sin(ph)])
    w = (ad * math.cos(ph) * np.array([-math.sin(a), math.cos(a), 0.0])
         + phd * np.array([-math.sin(ph) * math.cos(a), -math.sin(ph) * math.sin(a), math.cos(ph)]))
    return np.concatenate([pos / units.length, vel / units.velocity, u, w * units.time])

