"""The centre of mass's Keplerian conic: geometry, rates and time of flight.

Elliptic (circular included), parabolic and hyperbolic orbits; true anomaly f
in radians, time from periapsis in seconds. The convention a < 0 for
hyperbolas follows the paper (eqs 11-12).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from llvmlite import ir
from numba import njit, types
from numba.extending import intrinsic

from . import errors
from .kernels import conic_anomaly_rate, conic_radial_rate, conic_radius

TWO_PI = 2.0 * math.pi


@intrinsic
def _fma(typingctx, a, b, c):
    """a * b + c rounded once (LLVM's llvm.fma: the CPU's fused multiply-add, or libm's fma where
    there is none; correctly rounded either way)."""
    def codegen(context, builder, signature, args):
        d = ir.DoubleType()
        return builder.call(builder.module.declare_intrinsic("llvm.fma", [d], ir.FunctionType(d, [d, d, d])), args)
    return types.float64(types.float64, types.float64, types.float64), codegen


@njit(cache=True)
def dot3(a, b):
    """The dot product of two 3-vectors, accumulated in a fixed order with fused multiply-adds.

    Not numpy's ``@`` (nor ``np.linalg.norm``, which calls the same): numpy hands it to BLAS, and
    OpenBLAS picks its kernel by the CPU at load, some accumulating with fused multiply-adds and
    some without, so the released bodies of a lockstep run differed in their last bits from one
    machine to another (the golden stream, every state after the cut). The reference stream was
    recorded with the fused accumulation, which this is on every machine."""
    return _fma(a[2], b[2], _fma(a[1], b[1], a[0] * b[0]))


@njit(cache=True)
def _time_in_branch(f, ecc, mu, slr):
    """Time from periapsis for f in (-pi, pi] (within the asymptotes if e > 1)."""
    if ecc < 1.0:
        a = slr / (1.0 - ecc * ecc)
        n = math.sqrt(mu / (a * a * a))
        E = 2.0 * math.atan2(math.sqrt(1.0 - ecc) * math.sin(0.5 * f),
                             math.sqrt(1.0 + ecc) * math.cos(0.5 * f))
        return (E - ecc * math.sin(E)) / n
    if ecc == 1.0:
        D = math.tan(0.5 * f)
        return 0.5 * math.sqrt(slr ** 3 / mu) * (D + D ** 3 / 3.0)
    a = slr / (1.0 - ecc * ecc)   # negative
    n = math.sqrt(mu / (-a) ** 3)
    H = 2.0 * math.atanh(math.sqrt((ecc - 1.0) / (ecc + 1.0)) * math.tan(0.5 * f))
    return (ecc * math.sinh(H) - H) / n


@njit(cache=True)
def time_from_periapsis(f, ecc, mu, slr):
    """Time since periapsis at true anomaly f (s); many revolutions when bound."""
    if ecc < 1.0:
        a = slr / (1.0 - ecc * ecc)
        period = TWO_PI * math.sqrt(a * a * a / mu)
        k = math.floor((f + math.pi) / TWO_PI)
        return _time_in_branch(f - k * TWO_PI, ecc, mu, slr) + k * period
    return _time_in_branch(f, ecc, mu, slr)


@njit(cache=True)
def true_anomaly_at(t, ecc, mu, slr):
    """Inverse of time_from_periapsis: solves Kepler's (or Barker's) equation."""
    if ecc < 1.0:
        a = slr / (1.0 - ecc * ecc)
        n = math.sqrt(mu / (a * a * a))
        period = TWO_PI / n
        k = math.floor((t + 0.5 * period) / period)
        M = n * (t - k * period)          # in [-pi, pi)
        E = M if ecc < 0.8 else math.pi * (1.0 if M >= 0.0 else -1.0)
        for _ in range(60):
            dE = (E - ecc * math.sin(E) - M) / (1.0 - ecc * math.cos(E))
            E -= dE
            if abs(dE) < 1e-15:
                break
        f = 2.0 * math.atan2(math.sqrt(1.0 + ecc) * math.sin(0.5 * E),
                             math.sqrt(1.0 - ecc) * math.cos(0.5 * E))
        return f + k * TWO_PI
    if ecc == 1.0:
        # Barker: D + D^3/3 = 2 t sqrt(mu / p^3), solved in closed form
        B = 3.0 * t * math.sqrt(mu / slr ** 3)
        s = (B + math.sqrt(B * B + 1.0)) ** (1.0 / 3.0)
        return 2.0 * math.atan(s - 1.0 / s)
    a = slr / (1.0 - ecc * ecc)
    n = math.sqrt(mu / (-a) ** 3)
    M = n * t
    H = math.asinh(M / ecc)
    for _ in range(100):
        dH = (ecc * math.sinh(H) - H - M) / (ecc * math.cosh(H) - 1.0)
        H -= dH
        if abs(dH) < 1e-15 * max(1.0, abs(H)):
            break
    return 2.0 * math.atan(math.sqrt((ecc + 1.0) / (ecc - 1.0)) * math.tanh(0.5 * H))


@dataclass(frozen=True)
class Conic:
    """A Keplerian conic about a planet: gravitational parameter, e and r_p."""

    mu: float                 # m^3/s^2
    eccentricity: float
    periapsis_radius: float   # m

    def __post_init__(self):
        object.__setattr__(self, "mu", errors.positive("mu_m3_s2", self.mu))
        object.__setattr__(self, "eccentricity", errors.non_negative("eccentricity", self.eccentricity))
        object.__setattr__(self, "periapsis_radius", errors.positive("periapsis_radius_m", self.periapsis_radius))

    @property
    def semi_latus_rectum(self) -> float:
        return self.periapsis_radius * (1.0 + self.eccentricity)

    @property
    def semi_major_axis(self) -> float:
        """a = r_p / (1 - e): negative for hyperbolas, infinite for a parabola."""
        if self.eccentricity == 1.0:
            return math.inf
        return self.periapsis_radius / (1.0 - self.eccentricity)

    @property
    def is_bound(self) -> bool:
        return self.eccentricity < 1.0

    @property
    def period(self) -> float:
        if not self.is_bound:
            return math.inf
        a = self.semi_major_axis
        return TWO_PI * math.sqrt(a ** 3 / self.mu)

    @property
    def asymptote_anomaly(self) -> float:
        """acos(-1/e): the true anomaly of the outgoing asymptote (hyperbola)."""
        if self.eccentricity <= 1.0:
            return math.pi
        return math.acos(-1.0 / self.eccentricity)

    def flyby_start_anomaly(self, margin_rad: float) -> float:
        """f0 = margin - acos(-1/e): ``margin`` inside the incoming asymptote."""
        if self.eccentricity <= 1.0:
            raise errors.InputError("eccentricity", self.eccentricity,
                                    "> 1 (a hyperbolic arrival) for a flyby")
        return margin_rad - self.asymptote_anomaly

    def radius(self, f):
        return conic_radius(f, self.eccentricity, self.semi_latus_rectum)

    def anomaly_rate(self, f):
        return conic_anomaly_rate(f, self.eccentricity, self.mu, self.semi_latus_rectum)

    def radial_rate(self, f):
        return conic_radial_rate(f, self.eccentricity, self.mu, self.semi_latus_rectum)

    def time_from_periapsis(self, f):
        return time_from_periapsis(f, self.eccentricity, self.mu, self.semi_latus_rectum)

    def true_anomaly_at(self, t):
        return true_anomaly_at(t, self.eccentricity, self.mu, self.semi_latus_rectum)

    def state(self, f):
        """Inertial position and velocity on the conic (periapsis along +x)."""
        R = self.radius(f)
        fd = self.anomaly_rate(f)
        Rd = self.radial_rate(f)
        c, s = math.cos(f), math.sin(f)
        pos = np.array([R * c, R * s, 0.0])
        vel = np.array([Rd * c - R * fd * s, Rd * s + R * fd * c, 0.0])
        return pos, vel


class KeplerBody:
    """A point mass on its own Keplerian orbit (after the tether is cut)."""

    def __init__(self, position, velocity, mu: float):
        r0 = np.asarray(position, dtype=float)
        v0 = np.asarray(velocity, dtype=float)
        self.mu = float(mu)
        h = np.cross(r0, v0)
        hn = math.sqrt(dot3(h, h))
        if not hn > 0.0:
            raise errors.InputError("angular_momentum", hn, "> 0 (a body not on a radial line)")
        rn = math.sqrt(dot3(r0, r0))
        e_vec = ((dot3(v0, v0) - self.mu / rn) * r0 - dot3(r0, v0) * v0) / self.mu
        self.eccentricity = math.sqrt(dot3(e_vec, e_vec))
        self.slr = hn * hn / self.mu
        w = h / hn
        p_hat = e_vec / self.eccentricity if self.eccentricity > 1e-12 else r0 / rn
        self._p = p_hat
        self._q = np.cross(w, p_hat)
        nu0 = math.atan2(dot3(r0, self._q), dot3(r0, self._p))
        self._t0 = time_from_periapsis(nu0, self.eccentricity, self.mu, self.slr)

    def state_after(self, dt: float):
        """Position (m) and velocity (m/s) ``dt`` seconds after the initial state."""
        nu = true_anomaly_at(self._t0 + dt, self.eccentricity, self.mu, self.slr)
        c, s = math.cos(nu), math.sin(nu)
        r = self.slr / (1.0 + self.eccentricity * c)
        k = math.sqrt(self.mu / self.slr)
        pos = r * (c * self._p + s * self._q)
        vel = k * (-s * self._p + (self.eccentricity + c) * self._q)
        return pos, vel
