"""A lumped-mass elastic tether: the check on core/elastic.py, and slack / snap events.

N segments, N + 1 nodes: m1 + half a segment's mass at node 0, m2 + half at node N, mt / N
at each inner node. Segment i (nodes i, i+1) carries tension only:

    T_i = max(0, k_s (d_i - l0/N) + c_s dd_i/dt),  k_s = N E A / l0,  c_s = N c,

(c the dumbbell's axial damping, core/elastic.py: the N dampers in series give it back).
Gravity is the paper's second-order model, written for a chain: the centre of mass flies
the Keplerian conic, and each node, at rho_i from it, feels the linear tide

    rho_i'' = -mu / R^3 (rho_i - 3 (R_hat . rho_i) R_hat) + (segment forces) / m_i,

which keeps the centre of mass on the conic (sum m_i rho_i = 0 is preserved). This is eqs
(13)-(15) for a flexible chain: with N = 1 and a massless tether it is the elastic dumbbell.
Integrated in time through the solver seam (core/ode.py), the integrator by its name.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
from numba import njit

from . import errors, kernels as K, ode, schema
from .conic import true_anomaly_at
from .elastic import Elasticity, elastic_flyby
from .dense_search import dense_extremum
from .flyby import MAX_STEPS, Flyby, IntegrationError
from .jitarg import CompiledFunction
from .system import Material

# The cost guard on the chain: its stiff axial modes set the step (a segment N times shorter rings
# N times faster) and every step moves N + 1 masses, so the work grows as N^2: 8 segments take
# about 16 s, 64 about 64 times that; 2000 would take days.
MAX_SEGMENTS = schema.ARGUMENTS["segments"].high   # core/schema.py

LUMPED_TOLERANCE = 1e-10

# parameters
_ECC, _MU, _SLR, _T0, _KS, _CS, _L0S, _N = range(8)


@njit(cache=True)
def _conic(t, q):
    """Centre of mass on the conic at time t (s from periapsis): R (3) and R_hat."""
    f = true_anomaly_at(t, q[_ECC], q[_MU], q[_SLR])
    r = q[_SLR] / (1.0 + q[_ECC] * math.cos(f))
    return r, math.cos(f), math.sin(f)


@njit(cache=True)
def chain_rhs(t, y, q, masses, unused, out):
    """d/dt [rho_0..rho_N, rho'_0..rho'_N] (m, m/s) into ``out``, t in s from periapsis: the right-hand
    side the solver seam integrates (args q, masses and an unused third)."""
    n = masses.shape[0]
    R, cx, cy = _conic(t, q)
    tide = q[_MU] / (R * R * R)
    off = 3 * n
    for i in range(3 * n):
        out[i] = y[off + i]
    for i in range(n):
        px = y[3 * i]
        py = y[3 * i + 1]
        pz = y[3 * i + 2]
        rr = px * cx + py * cy
        out[off + 3 * i] = -tide * (px - 3.0 * rr * cx)
        out[off + 3 * i + 1] = -tide * (py - 3.0 * rr * cy)
        out[off + 3 * i + 2] = -tide * pz
    for i in range(n - 1):
        T, ex, ey, ez = _segment(y, q, n, i)
        out[off + 3 * i] += T * ex / masses[i]
        out[off + 3 * i + 1] += T * ey / masses[i]
        out[off + 3 * i + 2] += T * ez / masses[i]
        out[off + 3 * (i + 1)] -= T * ex / masses[i + 1]
        out[off + 3 * (i + 1) + 1] -= T * ey / masses[i + 1]
        out[off + 3 * (i + 1) + 2] -= T * ez / masses[i + 1]


RHS = CompiledFunction(chain_rhs)


@njit(cache=True)
def _segment(y, q, n, i):
    """Segment i (nodes i, i+1) of an n-node chain: tension (tension only) and its unit vector."""
    off = 3 * n
    dx = y[3 * (i + 1)] - y[3 * i]
    dy = y[3 * (i + 1) + 1] - y[3 * i + 1]
    dz = y[3 * (i + 1) + 2] - y[3 * i + 2]
    d = math.sqrt(dx * dx + dy * dy + dz * dz)
    ex, ey, ez = dx / d, dy / d, dz / d
    rate = ((y[off + 3 * (i + 1)] - y[off + 3 * i]) * ex + (y[off + 3 * (i + 1) + 1] - y[off + 3 * i + 1]) * ey
            + (y[off + 3 * (i + 1) + 2] - y[off + 3 * i + 2]) * ez)
    T = q[_KS] * (d - q[_L0S]) + q[_CS] * rate
    if d <= q[_L0S] or T < 0.0:
        T = 0.0
    return T, ex, ey, ez


@njit(cache=True)
def segment_tensions(y, q, n):
    out = np.empty(n - 1)
    for i in range(n - 1):
        out[i] = _segment(y, q, n, i)[0]
    return out


@dataclass
class LumpedResult:
    segments: int
    e2_min: float
    t_at_e2_min: float        # s from the start
    tension_max: float        # N, largest segment tension over the flyby
    tension_max_segment: int
    strain_max: float
    wall_s: float
    rhs_evaluations: int
    solution: object
    masses: np.ndarray
    q: np.ndarray


def _initial_chain(fb: Flyby, p, masses, l_start, n, settled: bool, rest_length: float):
    """Nodes on the straight line of the dumbbell's start. Settled: spaced so that every segment
    (rest length ``rest_length`` / n) carries the tension its outboard nodes need (rigid rotation
    + tide along the tether), its own equilibrium; slack: evenly over ``l_start``. Velocities: the
    rigid rotation. Returns (state, end-to-end length)."""
    f0 = fb.f_start
    ic = fb.initial
    fd = fb.conic.anomaly_rate(f0)
    R = fb.conic.radius(f0)
    alpha = f0 + ic.theta
    u = np.array([math.cos(ic.phi) * math.cos(alpha), math.cos(ic.phi) * math.sin(alpha), math.sin(ic.phi)])
    w = ((fd + ic.theta_rate) * math.cos(ic.phi) * np.array([-math.sin(alpha), math.cos(alpha), 0.0])
         + ic.phi_rate * np.array([-math.sin(ic.phi) * math.cos(alpha), -math.sin(ic.phi) * math.sin(alpha),
                                   math.cos(ic.phi)]))
    rhat = np.array([math.cos(f0), math.sin(f0), 0.0])
    kappa = float(w @ w) + fb.conic.mu / R ** 3 * (3.0 * float(u @ rhat) ** 2 - 1.0)   # outward, per metre
    l0s = rest_length / n
    ks = K.elastic_spring(p)[0] / l0s
    x = np.linspace(0.0, l_start, n + 1)
    for _ in range(200 if settled else 0):
        xc = x - np.dot(masses, x) / masses.sum()
        T = np.array([np.dot(masses[i + 1:], kappa * xc[i + 1:]) for i in range(n)])   # segment i holds i+1..n
        new = np.concatenate([[0.0], np.cumsum(l0s * (1.0 + np.maximum(T, 0.0) / (ks * l0s)))])
        done = np.max(np.abs(new - x)) < 1e-9
        x = new
        if done:
            break
    xc = x - np.dot(masses, x) / masses.sum()
    return np.concatenate([np.outer(xc, u).ravel(), np.outer(xc, w).ravel()]), float(x[-1] - x[0])


def simulate_lumped(flyby: Flyby, material: Material, elasticity: Elasticity = Elasticity(), segments: int = 20,
                    tether_mass: float | None = None, rtol: float = LUMPED_TOLERANCE,
                    atol: float = LUMPED_TOLERANCE, integrator: str = "compiled") -> LumpedResult:
    """The chain from the elastic dumbbell's start (same rest length and start length)."""
    n = errors.integer_at_least("segments", segments, 1)
    errors.cost("segments", segments, n, MAX_SEGMENTS, "segments")
    ode.check_args(integrator, rtol, atol)
    t0 = time.perf_counter()
    fb, p = elastic_flyby(flyby, material, elasticity, tether_mass)
    m1, m2, mt = K.masses(p)
    masses = np.full(n + 1, mt / n)
    masses[0] = m1 + 0.5 * mt / n
    masses[-1] = m2 + 0.5 * mt / n
    ea, l0, k_dumbbell, c_dumbbell, _ = K.elastic_spring(p)
    l_start = fb.initial.length_ratio * fb.system.length
    settled = elasticity.start == "settled"
    y0, l_end = _initial_chain(fb, p, masses, l_start, n, settled, l0)
    if settled and elasticity.tabulated == "stretched":
        for _ in range(50):   # the chain's own rest length whose settled length is L
            l0 *= fb.system.length / l_end
            y0, l_end = _initial_chain(fb, p, masses, l_start, n, settled, l0)
            if abs(l_end - fb.system.length) < 1e-9 * l_end:
                break
    k = ea / l0
    c = c_dumbbell * math.sqrt(k / k_dumbbell)   # c = 2 zeta sqrt(k M) at the chain's own rest length
    conic = fb.conic
    q = np.zeros(8)
    q[_ECC], q[_MU], q[_SLR] = conic.eccentricity, conic.mu, conic.semi_latus_rectum
    q[_KS], q[_CS], q[_L0S], q[_N] = n * k, n * c, l0 / n, n
    ta = conic.time_from_periapsis(fb.f_start)
    tb = conic.time_from_periapsis(fb.f_end)
    sol = ode.solve_span(integrator, RHS, ta, tb, y0, (q, masses, np.zeros(1)), rtol, atol * l0, MAX_STEPS)
    if sol.status != ode.FINISHED:
        raise IntegrationError(f"lumped-mass integration failed: {sol.message}")
    mu = conic.mu
    off = 3 * (n + 1)

    def e2(t):
        y = sol(t)
        f = true_anomaly_at(t, q[_ECC], q[_MU], q[_SLR])
        r = q[_SLR] / (1.0 + q[_ECC] * math.cos(f))
        fdot = math.sqrt(mu / q[_SLR] ** 3) * (1.0 + q[_ECC] * math.cos(f)) ** 2
        rdot = math.sqrt(mu / q[_SLR]) * q[_ECC] * math.sin(f)
        Rv = np.array([r * math.cos(f), r * math.sin(f), 0.0])
        Vv = np.array([rdot * math.cos(f) - r * fdot * math.sin(f), rdot * math.sin(f) + r * fdot * math.cos(f), 0.0])
        pos = Rv + y[3 * n:3 * n + 3]
        vel = Vv + y[off + 3 * n:off + 3 * n + 3]
        ex, ey, ez = K.eccentricity_vector(pos[0], pos[1], pos[2], vel[0], vel[1], vel[2], mu)
        return math.sqrt(ex * ex + ey * ey + ez * ez)

    def tmax(t):
        return float(np.max(segment_tensions(sol(t), q, n + 1)))

    e2_min, te = dense_extremum(e2, sol.ts, -1.0, 4)
    t_max, tt = dense_extremum(tmax, sol.ts, +1.0, 4)
    seg = int(np.argmax(segment_tensions(sol(tt), q, n + 1)))
    strain = t_max / ea
    return LumpedResult(n, e2_min, te - ta, t_max, seg, strain, time.perf_counter() - t0, int(sol.nfev), sol,
                        masses, q)
