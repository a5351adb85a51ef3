"""A lumped-mass elastic tether: the check on core/elastic.py, slack / snap events, and the replay of
a commanded-length profile (replay_lumped: the segments' rest length follows the deployed length).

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
from .capture import first_negative
from .conic import true_anomaly_at
from .elastic import Elasticity, elastic_flyby
from .dense_search import dense_extremum
from .flyby import MAX_STEPS, Flyby, IntegrationError
from .jitarg import RightHandSide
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
def _spring_at(t, q, reel):
    """(k_s, c_s, segment rest length, its rate) at time t: q's own (a fixed rest length), or, with a
    ``reel`` table [times, rest lengths, their rates] (3 m values, a commanded length), the rest
    length's cubic Hermite interpolant and the spring of that length (k_s = EA / l0s, c_s as
    sqrt(k_s)): the deployer pays the tether out or takes it in, its mass staying as it was."""
    if reel.shape[0] < 6:
        return q[_KS], q[_CS], q[_L0S], 0.0
    m = reel.shape[0] // 3
    ts = reel[:m]
    i = K.interval_index(ts, t)
    h = ts[i + 1] - ts[i]
    s = min(max((t - ts[i]) / h, 0.0), 1.0)
    a, b = reel[m + i], reel[m + i + 1]
    da, db = reel[2 * m + i] * h, reel[2 * m + i + 1] * h
    s2 = s * s
    s3 = s2 * s
    l0s = (2 * s3 - 3 * s2 + 1) * a + (s3 - 2 * s2 + s) * da + (-2 * s3 + 3 * s2) * b + (s3 - s2) * db
    rate = ((6 * s2 - 6 * s) * a + (3 * s2 - 4 * s + 1) * da + (-6 * s2 + 6 * s) * b + (3 * s2 - 2 * s) * db) / h
    return q[_KS] * q[_L0S] / l0s, q[_CS] * math.sqrt(q[_L0S] / l0s), l0s, rate


@njit(cache=True, error_model="numpy", _nrt=False)
def chain_rhs(t, y, q, masses, reel, out):
    """d/dt [rho_0..rho_N, rho'_0..rho'_N] (m, m/s) into ``out``, t in s from periapsis: the right-hand
    side the solver seam integrates (args q, masses and the reel table of _spring_at)."""
    n = masses.shape[0]
    R, cx, cy = _conic(t, q)
    tide = q[_MU] / (R * R * R)
    ks, cs, l0s, r0 = _spring_at(t, q, reel)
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
        T, ex, ey, ez = _segment(y, n, i, ks, cs, l0s, r0)
        if T < 0.0:
            T = 0.0
        out[off + 3 * i] += T * ex / masses[i]
        out[off + 3 * i + 1] += T * ey / masses[i]
        out[off + 3 * i + 2] += T * ez / masses[i]
        out[off + 3 * (i + 1)] -= T * ex / masses[i + 1]
        out[off + 3 * (i + 1) + 1] -= T * ey / masses[i + 1]
        out[off + 3 * (i + 1) + 2] -= T * ez / masses[i + 1]


RHS = RightHandSide(chain_rhs)


@njit(cache=True)
def _segment(y, n, i, ks, cs, l0s, r0):
    """Segment i (nodes i, i+1) of an n-node chain: the tension its spring and damper would carry
    (negative: slack; a segment shorter than its rest length is slack whatever its rate) and its
    unit vector. ``r0``: the rest length's rate (the damper acts on the strain rate)."""
    off = 3 * n
    dx = y[3 * (i + 1)] - y[3 * i]
    dy = y[3 * (i + 1) + 1] - y[3 * i + 1]
    dz = y[3 * (i + 1) + 2] - y[3 * i + 2]
    d = math.sqrt(dx * dx + dy * dy + dz * dz)
    ex, ey, ez = dx / d, dy / d, dz / d
    rate = ((y[off + 3 * (i + 1)] - y[off + 3 * i]) * ex + (y[off + 3 * (i + 1) + 1] - y[off + 3 * i + 1]) * ey
            + (y[off + 3 * (i + 1) + 2] - y[off + 3 * i + 2]) * ez)
    T = ks * (d - l0s) + cs * (rate - r0)
    if d <= l0s and T > 0.0:
        T = ks * (d - l0s)
    return T, ex, ey, ez


@njit(cache=True)
def segment_tensions(t, y, q, n, reel):
    """The n - 1 segments' tensions at t, unclamped (negative: that segment is slack)."""
    ks, cs, l0s, r0 = _spring_at(t, q, reel)
    out = np.empty(n - 1)
    for i in range(n - 1):
        out[i] = _segment(y, n, i, ks, cs, l0s, r0)[0]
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


@dataclass(frozen=True)
class _Chain:
    """A chain set up from the elastic dumbbell's start: its nodes' masses, parameters and start."""
    flyby: Flyby
    masses: np.ndarray
    q: np.ndarray
    y0: np.ndarray
    ea: float          # N
    rest_length: float  # m, the chain's own (settled to L in the stretched reading)
    ta: float          # s from periapsis
    tb: float

    @property
    def n(self) -> int:
        return self.masses.shape[0] - 1

    def payload(self, sol, t):
        """The payload node's (position, velocity) about the planet at t (m, m/s): the centre of
        mass on the conic plus the node's offset."""
        q, n = self.q, self.n
        mu = q[_MU]
        y = sol(t)
        f = true_anomaly_at(t, q[_ECC], q[_MU], q[_SLR])
        r = q[_SLR] / (1.0 + q[_ECC] * math.cos(f))
        fdot = math.sqrt(mu / q[_SLR] ** 3) * (1.0 + q[_ECC] * math.cos(f)) ** 2
        rdot = math.sqrt(mu / q[_SLR]) * q[_ECC] * math.sin(f)
        Rv = np.array([r * math.cos(f), r * math.sin(f), 0.0])
        Vv = np.array([rdot * math.cos(f) - r * fdot * math.sin(f), rdot * math.sin(f) + r * fdot * math.cos(f), 0.0])
        off = 3 * (n + 1)
        return Rv + y[3 * n:3 * n + 3], Vv + y[off + 3 * n:off + 3 * n + 3]

    def e2(self, sol, t) -> float:
        pos, vel = self.payload(sol, t)
        ex, ey, ez = K.eccentricity_vector(pos[0], pos[1], pos[2], vel[0], vel[1], vel[2], self.q[_MU])
        return math.sqrt(ex * ex + ey * ey + ez * ez)

    def solve(self, integrator, rtol, atol, reel=None):
        table = np.zeros(1) if reel is None else reel
        sol = ode.solve_span(integrator, RHS, self.ta, self.tb, self.y0, (self.q, self.masses, table), rtol,
                             atol * self.rest_length, MAX_STEPS)
        if sol.status != ode.FINISHED:
            raise IntegrationError(f"lumped-mass integration failed: {sol.message}")
        return sol


def _chain(flyby: Flyby, material: Material, elasticity: Elasticity, segments: int, tether_mass, rtol, atol,
           integrator) -> _Chain:
    n = errors.integer_at_least("segments", segments, 1)
    errors.cost("segments", segments, n, MAX_SEGMENTS, "segments")
    ode.check_args(integrator, rtol, atol)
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
    return _Chain(fb, masses, q, y0, ea, l0, conic.time_from_periapsis(fb.f_start),
                  conic.time_from_periapsis(fb.f_end))


def simulate_lumped(flyby: Flyby, material: Material, elasticity: Elasticity = Elasticity(), segments: int = 20,
                    tether_mass: float | None = None, rtol: float = LUMPED_TOLERANCE,
                    atol: float = LUMPED_TOLERANCE, integrator: str = "compiled") -> LumpedResult:
    """The chain from the elastic dumbbell's start (same rest length and start length)."""
    t0 = time.perf_counter()
    ch = _chain(flyby, material, elasticity, segments, tether_mass, rtol, atol, integrator)
    sol = ch.solve(integrator, rtol, atol)
    n, q, none = ch.n, ch.q, np.zeros(1)

    def tmax(t):
        return max(0.0, float(np.max(segment_tensions(t, sol(t), q, n + 1, none))))

    e2_min, te = dense_extremum(lambda t: ch.e2(sol, t), sol.ts, -1.0, 4)
    t_max, tt = dense_extremum(tmax, sol.ts, +1.0, 4)
    seg = int(np.argmax(segment_tensions(tt, sol(tt), q, n + 1, none)))
    strain = t_max / ch.ea
    return LumpedResult(n, e2_min, te - ch.ta, t_max, seg, strain, time.perf_counter() - t0, int(sol.nfev), sol,
                        ch.masses, q)


@dataclass(frozen=True)
class ReplayResult:
    """A commanded-length profile flown through the chain (replay_lumped)."""

    segments: int
    e2_min: float               # the payload's least e2: the release
    f_release: float            # rad, the conic's true anomaly at the release
    tension_min: float          # N, the least segment tension up to the release (< 0: a slack segment)
    tension_max: float          # N, the largest
    f_slack: float | None       # rad: where a segment first goes slack (None: never)
    slack_segment: int | None   # which (0: at m1)
    longest: float              # m, the chain's longest length (sum of its segments) up to the release
    payload: dict               # the payload's elements at the release (core.flyby.point_elements)
    rest_ratio: float           # l0 / L: the rest length scaled with the deployed length by this
    wall_s: float
    solution: object


def reel_table(rigid, ratio: float, n: int) -> np.ndarray:
    """The reel table of _spring_at from ``rigid`` (a reeled tether's Solution): at its dense samples,
    their times from periapsis (Kepler's equation), the segment rest length ratio l / n and its rate."""
    fs, ls = rigid._samples_of(K.Q_LENGTH, rigid.f_start, rigid.f_end)
    _, rates = rigid._samples_of(K.Q_REEL_RATE, rigid.f_start, rigid.f_end)
    conic = rigid.flyby.conic
    times = np.array([conic.time_from_periapsis(float(f)) for f in fs])
    keep = np.concatenate([[True], np.diff(times) > 0.0])
    return np.concatenate([times[keep], ratio * np.asarray(ls)[keep] / n, ratio * np.asarray(rates)[keep] / n])


def replay_lumped(flyby: Flyby, material: Material, elasticity: Elasticity = Elasticity(), segments: int = 8,
                  rtol: float = LUMPED_TOLERANCE, atol: float = LUMPED_TOLERANCE,
                  integrator: str = "compiled") -> ReplayResult:
    """A reeled flyby (``flyby``'s length mode, eq 43's law) replayed through the chain: the rigid model
    flies the profile, the deployer of the chain pays out and takes in what the rigid length does,
    the chain's rest length scaled with it (l0(t) = (l0 / L) l(t), l0 / L the settled start's), and
    the chain's own tensions, slack segments and release are what it reports."""
    from .control import solve_between_nodes
    from .flyby import point_elements

    t0 = time.perf_counter()
    ch = _chain(flyby, material, elasticity, segments, flyby.system.tether_mass, rtol, atol, integrator)
    n, q = ch.n, ch.q
    ratio = ch.rest_length / flyby.system.length
    table = reel_table(solve_between_nodes(flyby), ratio, n)
    sol = ch.solve(integrator, rtol, atol, table)
    e2_min, te = dense_extremum(lambda t: ch.e2(sol, t), sol.ts, -1.0, 4)
    ts = np.concatenate([np.linspace(a, b, 4, endpoint=False) for a, b in zip(sol.ts[:-1], sol.ts[1:])] + [[te]])
    ts = np.sort(ts[ts <= te])
    tens = np.array([segment_tensions(t, sol(t), q, n + 1, table) for t in ts])
    lengths = [sum(float(np.linalg.norm(sol(t)[3 * (i + 1):3 * (i + 2)] - sol(t)[3 * i:3 * i + 3])) for i in range(n))
               for t in ts[::16]]
    least = tens.min(axis=1)
    slack_t = first_negative(ts, least)
    seg = None if slack_t is None else int(np.argmin(segment_tensions(slack_t, sol(slack_t), q, n + 1, table)))
    pos, vel = ch.payload(sol, te)

    def anomaly(t):
        return true_anomaly_at(t, q[_ECC], q[_MU], q[_SLR])

    return ReplayResult(n, e2_min, anomaly(te), float(least.min()), float(tens.max()),
                        None if slack_t is None else anomaly(slack_t), seg, max(lengths), point_elements(pos, vel, q[_MU]),
                        ratio, time.perf_counter() - t0, sol)


def replay_validity(r: ReplayResult, flyby: Flyby, helio):
    """core.capture.Validity of a replay, for core.capture.judge: a slack segment is the slack condition."""
    from .flyby import run_validity

    return run_validity(flyby, r.f_release, helio, r.tension_min, r.payload["periapsis_m"], r.longest, r.f_slack)
