"""A tethered flyby: problem definition, integration on either path, summaries.

``Flyby`` holds a conic, a tether system, initial conditions and a length-mode;
``solve`` integrates it with the compiled DOP853 (default) or with
``scipy.integrate.DOP853`` stepping the right-hand side's Python source (the
reference path; the names are those of integrators.INTEGRATORS), both at
rtol = atol = 1e-9 unless told otherwise, and returns a ``Solution``: the
accepted steps plus a continuous (dense) solution on which extrema are located.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, replace

import numpy as np

from . import dop853, errors, extrema, kernels as K, ode, schema
from .capture import DESIGN_MARGIN_ECCENTRICITY, Validity, first_negative
from .arrival import Arrival
from .conic import Conic
from .system import TetherSystem

DEFAULT_TOLERANCE = 1e-9
CAPTURE_ECCENTRICITY = DESIGN_MARGIN_ECCENTRICITY  # kept for existing callers
MAX_STEPS = 1_000_000
EXTREMUM_XTOL = 1e-10   # rad of true anomaly


class IntegrationError(RuntimeError):
    """The integrator could not reach the end of the span."""


@dataclass(frozen=True)
class InitialConditions:
    """Libration and length at the start (SI; rates are d/dt).

    ``theta_rate`` is dtheta/dt, relative to the local vertical (see the model
    notes: this reading reproduces Table 3).
    """

    theta: float = 0.0          # rad
    theta_rate: float = 0.0     # rad/s
    phi: float = 0.0            # rad
    phi_rate: float = 0.0       # rad/s
    length_ratio: float = 1.0   # lambda0 = l0 / L
    length_rate: float = 0.0    # dl/dt, m/s

    def __post_init__(self):
        object.__setattr__(self, "theta", errors.finite("theta0_rad", self.theta))
        object.__setattr__(self, "theta_rate", errors.finite("theta_rate0_rad_s", self.theta_rate))
        object.__setattr__(self, "phi", errors.in_range(
            "phi0_rad", self.phi, -0.5 * math.pi, 0.5 * math.pi, low_open=True, high_open=True))
        object.__setattr__(self, "phi_rate", errors.finite("phi_rate0_rad_s", self.phi_rate))
        object.__setattr__(self, "length_ratio", errors.positive("length_ratio0", self.length_ratio))
        object.__setattr__(self, "length_rate", errors.finite("length_rate0_m_s", self.length_rate))


@dataclass(frozen=True)
class LengthControl:
    """How the length evolves: rigid, eq (43)'s law to a commanded length, or a held tension."""

    mode: int = K.MODE_RIGID
    k1: float = 0.0
    k2: float = 0.0
    node_true_anomaly: tuple = ()    # rad, increasing
    node_length_ratio: tuple = ()    # lambda_c at the nodes
    held_tension: float = 0.0        # N

    def __post_init__(self):
        if self.mode not in (K.MODE_RIGID, K.MODE_LENGTH_LAW, K.MODE_HELD_TENSION, K.MODE_ELASTIC):
            raise errors.InputError("length_mode", self.mode, "0 (rigid), 1 (law), 2 (held tension), 3 (elastic)")
        if self.mode == K.MODE_LENGTH_LAW:
            errors.positive("k1", self.k1)
            errors.positive("k2", self.k2)
            if len(self.node_true_anomaly) < 2 or len(self.node_true_anomaly) != len(self.node_length_ratio):
                raise errors.InputError("length_nodes", len(self.node_length_ratio),
                                        "at least 2 nodes, as many anomalies as values")
            for v in self.node_length_ratio:
                errors.positive("length_node", v)
            if np.any(np.diff(np.asarray(self.node_true_anomaly, float)) <= 0.0):
                raise errors.InputError("node_true_anomaly", self.node_true_anomaly, "strictly increasing")
        if self.mode == K.MODE_HELD_TENSION:
            errors.finite("held_tension_n", self.held_tension)

    @classmethod
    def law(cls, k1, k2, f_start, f_end, node_length_ratio):
        """Eq (43) with lambda_c linear between nodes spread evenly over [f_start, f_end]."""
        nodes = tuple(float(v) for v in node_length_ratio)
        if len(nodes) < 2:
            raise errors.InputError("nodes", len(nodes), "an integer >= 2")
        return cls(K.MODE_LENGTH_LAW, k1, k2,
                   tuple(np.linspace(f_start, f_end, len(nodes)).tolist()), nodes)

    @property
    def varies_length(self) -> bool:
        return self.mode != K.MODE_RIGID


RIGID = LengthControl()


@dataclass(frozen=True)
class Flyby:
    """One simulation problem: conic, tether system, initial state, span, length mode."""

    conic: Conic
    system: TetherSystem
    initial: InitialConditions
    f_start: float            # rad
    f_end: float              # rad
    control: LengthControl = RIGID

    def __post_init__(self):
        object.__setattr__(self, "f_start", errors.finite("f_start_rad", self.f_start))
        object.__setattr__(self, "f_end", errors.finite("f_end_rad", self.f_end))
        if not self.f_end > self.f_start:
            raise errors.InputError("f_end_rad", self.f_end, f"> f_start_rad = {self.f_start:g}")
        if self.conic.eccentricity > 1.0:
            lim = self.conic.asymptote_anomaly
            if self.f_start <= -lim or self.f_end >= lim:
                raise errors.InputError("true_anomaly_span", (self.f_start, self.f_end),
                                        f"inside the asymptotes (-{lim:.6g}, {lim:.6g}) rad")
        longest = self.system.length * self.initial.length_ratio
        if longest >= self.conic.periapsis_radius:
            raise errors.InputError("tether_length_m", longest,
                                    f"< periapsis radius {self.conic.periapsis_radius:g} m")
        if self.control.mode == K.MODE_RIGID and self.initial.length_rate != 0.0:
            raise errors.InputError("length_rate0_m_s", self.initial.length_rate,
                                    "0 for a rigid (fixed-length) tether")

    @classmethod
    def hyperbolic(cls, arrival: Arrival, system: TetherSystem, initial: InitialConditions,
                   margin_rad: float = math.radians(30.0), control: LengthControl = RIGID):
        """The paper's flyby: from f0 = margin - acos(-1/e) to -f0 (Table 1)."""
        conic = arrival.conic
        f0 = conic.flyby_start_anomaly(schema.SCENARIO["asymptote_margin_deg"].within(
            margin_rad, "asymptote_margin_rad", 180.0 / math.pi, high=conic.asymptote_anomaly))
        return cls(conic, system, initial, f0, -f0, control)

    def with_system(self, system: TetherSystem) -> "Flyby":
        return replace(self, system=system)

    def with_tether_mass(self, tether_mass: float) -> "Flyby":
        """This flyby with another tether mass (TetherSystem.with_tether_mass): none of the flyby's
        own checks involves the mass, so they are not run again (a sizing makes one a call)."""
        new = object.__new__(Flyby)
        object.__setattr__(new, "__dict__", {f: v for f, v in self.__dict__.items() if not f.startswith("_")})
        object.__setattr__(new, "system", self.system.with_tether_mass(tether_mass))
        return new

    def with_control(self, control: LengthControl) -> "Flyby":
        return replace(self, control=control)

    def with_initial(self, initial: InitialConditions) -> "Flyby":
        return replace(self, initial=initial)

    # params, nodes and initial_state are built once a flyby (it is frozen, and so is what it holds)
    # and handed out as copies (callers write the tether mass into p): every solve and sizing asks
    # for all three, which cost about 5 us built afresh, as much as a twentieth of an integration
    def _built(self, name, build):
        value = self.__dict__.get(name)
        if value is None:
            value = build()
            object.__setattr__(self, name, value)
        return value

    def params(self) -> np.ndarray:
        def build():
            c, s, u = self.conic, self.system, self.control
            return K.build_params(c.eccentricity, c.mu, c.semi_latus_rectum, s.main_mass, s.payload_mass, s.length,
                                  s.tether_mass, u.mode, u.k1, u.k2, u.held_tension)
        return self._built("_params", build).copy()

    def nodes(self):
        nf, nl = self._built("_nodes", lambda: (np.asarray(self.control.node_true_anomaly, dtype=float),
                                                np.asarray(self.control.node_length_ratio, dtype=float)))
        return nf.copy(), nl.copy()

    def initial_state(self) -> np.ndarray:
        """Nondimensional state at f_start: rates divided by df/dt there."""
        def build():
            fd = self.conic.anomaly_rate(self.f_start)
            ic = self.initial
            return np.array([ic.theta, ic.theta_rate / fd, ic.phi, ic.phi_rate / fd,
                             ic.length_ratio, ic.length_rate / (self.system.length * fd)])
        return self._built("_initial_state", build).copy()


@dataclass
class Solution:
    """Accepted steps (ts, ys) and the continuous solution built over them."""

    ts: np.ndarray
    ys: np.ndarray
    Fs: np.ndarray
    have: np.ndarray
    p: np.ndarray
    node_f: np.ndarray
    node_lambda: np.ndarray
    nfev: int
    wall_s: float
    integrator: str
    flyby: Flyby | None = None
    dense_evaluations: int = 0
    samples: tuple | None = None   # (fs, states) of extrema.build_samples, built on first use

    @property
    def rhs_evaluations(self) -> int:
        return self.nfev + self.dense_evaluations

    @property
    def f_start(self) -> float:
        return float(self.ts[0])

    @property
    def f_end(self) -> float:
        return float(self.ts[-1])

    def state_at(self, f: float) -> np.ndarray:
        out = np.empty(self.ys.shape[1])
        dop853.state_at(f, self.ts, self.ys, self.Fs, out)
        return out

    def sample(self, fs) -> np.ndarray:
        return np.array([self.state_at(float(f)) for f in np.atleast_1d(fs)])

    def dense_samples(self):
        """(fs, states): the dense output at every step's sub-intervals (extrema.build_samples).

        The states are the trajectory's: they stay valid when only the tether mass in
        ``p`` changes on a fixed-length tether (the sizing's iterations).
        """
        if self.samples is None:
            fs, states, spent = extrema.build_samples(self.ts, self.ys, self.Fs, self.have, self.p,
                                                      self.node_f, self.node_lambda, extrema.SAMPLES_PER_STEP)
            self.dense_evaluations += int(spent)
            self.samples = (fs, states)
        return self.samples

    def _span(self, fa, fb):
        return (self.f_start if fa is None else max(fa, self.f_start),
                self.f_end if fb is None else min(fb, self.f_end))

    def _samples_of(self, q: int, fa, fb):
        fs, states = self.dense_samples()
        xs, vs, spent = extrema.sample_values(q, fa, fb, self.ts, self.ys, self.Fs, self.have, self.p,
                                              self.node_f, self.node_lambda, fs, states)
        self.dense_evaluations += int(spent)
        return xs, vs

    def _search(self, q: int, sign: float, xs, vs):
        v, f, spent, _ = extrema.search_samples(q, float(sign), xs, vs, self.ts, self.ys, self.Fs, self.have,
                                                self.p, self.node_f, self.node_lambda, EXTREMUM_XTOL,
                                                extrema.BOUND_SAFETY)
        self.dense_evaluations += int(spent)
        return float(v), float(f)

    def extremum(self, q: int, sign: float, fa: float | None = None, fb: float | None = None):
        """(value, f) of the global max (sign=+1) or min (sign=-1) of quantity q on [fa, fb].

        Every step of the dense output is examined (core/extrema.py), refined to EXTREMUM_XTOL.
        """
        fa, fb = self._span(fa, fb)
        return self._search(q, sign, *self._samples_of(q, fa, fb))

    def extrema(self, q: int, fa: float | None = None, fb: float | None = None):
        """((max, f), (min, f)) of quantity q on [fa, fb]: both from one pass over the samples."""
        fa, fb = self._span(fa, fb)
        xs, vs = self._samples_of(q, fa, fb)
        return self._search(q, +1.0, xs, vs), self._search(q, -1.0, xs, vs)

    def quantity(self, q: int, f: float, y=None) -> float:
        y = self.state_at(f) if y is None else y
        return float(extrema.value(q, f, y, self.p, self.node_f, self.node_lambda))


def make_solver(integrator: str, y0, f0, f1, p, nf, nl, rtol, atol) -> ode.OdeSolver:
    """The flyby's ODE solver behind the seam of core/ode.py, by its name in tether_capture/integrators.py,
    on the right-hand side of the flyby's length mode."""
    return ode.solver_class(integrator)(K.rhs_for(p), f0, y0, f1, (p, nf, nl), rtol, atol, MAX_STEPS)


def solve_args(flyby: Flyby, integrator: str, rtol: float, atol: float):
    """What ``solve`` refuses: an unknown integrator, tolerances out of range (InputError)."""
    ode.check_args(integrator, rtol, atol)


def solve(flyby: Flyby, integrator: str = "compiled", rtol: float = DEFAULT_TOLERANCE,
          atol: float = DEFAULT_TOLERANCE, params: np.ndarray | None = None,
          f_end: float | None = None) -> Solution:
    """Integrate ``flyby`` from f_start to f_end (default: the flyby's end)."""
    solve_args(flyby, integrator, rtol, atol)
    p = flyby.params() if params is None else params
    nf, nl = flyby.nodes()
    y0 = flyby.initial_state()
    f1 = flyby.f_end if f_end is None else f_end
    t0 = time.perf_counter()
    d = make_solver(integrator, y0, flyby.f_start, f1, p, nf, nl, rtol, atol).solve()
    if d.status != ode.FINISHED:
        raise IntegrationError(d.message if integrator == "compiled" else f"scipy DOP853 failed: {d.message}")
    return Solution(d.ts, d.ys, d.Fs, np.ones(len(d.ts) - 1, dtype=np.int8), p, nf, nl, d.nfev,
                    time.perf_counter() - t0, integrator, flyby)


@dataclass(frozen=True)
class FlybySummary:
    e2_min: float                 # payload's osculating eccentricity, minimum over the span
    f_at_e2_min: float            # rad
    e1_at_e2_min: float           # main spacecraft's eccentricity at that point
    tension_max: float            # eq (29), N
    f_at_tension_max: float       # rad
    tension_min: float            # eq (29), N
    f_at_tension_min: float       # rad
    rhs_evaluations: int
    steps: int
    wall_s: float


def summarize(sol: Solution) -> FlybySummary:
    """Min e2 (e1 there) and the extrema of eq (29): Solution.extremum's searches, in one compiled call."""
    t0 = time.perf_counter()
    if sol.samples is None:   # the samples and the searches in one compiled call
        fs, states, (e2, fe, e1, tmax, fmax, tmin, fmin, spent) = extrema.sampled_summary(
            sol.ts, sol.ys, sol.Fs, sol.have, sol.p, sol.node_f, sol.node_lambda, EXTREMUM_XTOL,
            extrema.SAMPLES_PER_STEP, extrema.BOUND_SAFETY)
        sol.samples = (fs, states)
    else:
        fs, states = sol.samples
        e2, fe, e1, tmax, fmax, tmin, fmin, spent = extrema.flyby_summary(
            sol.ts, sol.ys, sol.Fs, sol.have, sol.p, sol.node_f, sol.node_lambda, EXTREMUM_XTOL, fs, states,
            extrema.BOUND_SAFETY)
    sol.dense_evaluations += int(spent)
    return FlybySummary(float(e2), float(fe), float(e1), float(tmax), float(fmax), float(tmin), float(fmin),
                        sol.rhs_evaluations, len(sol.ts) - 1, sol.wall_s + time.perf_counter() - t0)


def simulate(flyby: Flyby, integrator: str = "compiled", rtol=DEFAULT_TOLERANCE,
             atol=DEFAULT_TOLERANCE):
    """Integrate and summarise one flyby: (Solution, FlybySummary)."""
    sol = solve(flyby, integrator, rtol, atol)
    return sol, summarize(sol)


def body_elements(sol: Solution, f: float, body: int, y=None) -> dict:
    """Osculating elements of an end mass (BODY_MAIN or BODY_PAYLOAD) at f."""
    y = sol.state_at(f) if y is None else y
    return elements_of(f, y, sol.p, body)


def elements_of(f, y, p, body) -> dict:
    pos = np.empty(3)
    vel = np.empty(3)
    K.body_state(f, np.asarray(y, float), p, body, pos, vel)
    return point_elements(pos, vel, K.gravitational_parameter(p))


def point_elements(pos, vel, mu) -> dict:
    el = np.empty(7)
    K.orbital_elements(np.asarray(pos, float), np.asarray(vel, float), float(mu), el)
    return {"a_m": float(el[0]), "e": float(el[1]), "i_rad": float(el[2]),
            "periapsis_m": float(el[3]), "apoapsis_m": float(el[4]),
            "energy_j_kg": float(el[5]), "periapsis_latitude_rad": float(el[6]),
            "position_m": [float(v) for v in pos], "velocity_m_s": [float(v) for v in vel]}


def validity(sol: Solution, f_release: float, helio, tension_min: float | None = None) -> Validity:
    """What ``sol`` did from its start to the release at ``f_release`` (rad), for core.capture.judge:
    the tension is eq (29) for a rigid tether, the delivered (control) tension otherwise; ``helio``
    the planet's core.hill.Heliocentric. ``tension_min``: a minimum the caller already has over
    the span (the summary's); the span up to the release is searched only when it is negative."""
    fb = sol.flyby
    f_rel = min(max(float(f_release), sol.f_start), sol.f_end)
    rigid = fb.control.mode == K.MODE_RIGID
    longest = None if rigid else sol.extremum(K.Q_LENGTH, +1.0, None, f_rel)[0]
    q = K.Q_TENSION_CM if rigid else K.Q_CONTROL_TENSION
    f_slack = None
    if tension_min is None or tension_min < 0.0:
        tension_min, f_min = sol.extremum(q, -1.0, None, f_rel)
        if tension_min < 0.0:
            xs, vs = sol._samples_of(q, sol.f_start, f_rel)
            f_slack = first_negative(xs, vs)
            if f_slack is None:   # the minimum lies between two non-negative samples
                f_slack = f_min
    per = body_elements(sol, f_rel, K.BODY_PAYLOAD)["periapsis_m"]
    return run_validity(fb, f_rel, helio, tension_min, per, longest, f_slack)


def run_validity(fb: Flyby, f_release: float, helio, tension_min: float, payload_periapsis: float,
                 longest: float | None = None, f_slack: float | None = None,
                 slack_threshold: float = 0.0) -> Validity:
    """core.capture.Validity of a run of ``fb`` released at ``f_release`` (rad) given what its model
    measured: the centre of mass on the flyby's conic (its lowest radius up to the release), the
    longest deployed length (default: the initial length, a fixed-length tether); ``slack_threshold``
    the run's (N, Validity's)."""
    c = fb.conic
    f0 = fb.f_start
    start = float(c.radius(f0))
    lowest = c.periapsis_radius if f0 <= 0.0 <= f_release else min(start, c.radius(f_release))
    if longest is None:
        longest = fb.system.length * fb.initial.length_ratio
    return Validity(start, helio.sphere_of_influence, float(lowest), float(longest),
                    helio.clearance_radius, float(tension_min), f_slack, float(payload_periapsis),
                    float(slack_threshold))
