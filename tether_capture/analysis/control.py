"""Controlled capture (Table 4, Figs. 15-18): optimise the commanded length.

The closed loop is eqs (13)-(15) with the tension law of eq (43); the commanded
length lambda_c(f) is linear between n nodes spread evenly over the flyby. The
optimiser minimises J = max |dl/dt| up to the release point (the payload's
minimum osculating eccentricity) subject to min e2 <= 0.995 and T > 0 up to the
release, both as penalties (simulated annealing cannot take constraints).

While the tension stays positive the law makes the length obey
lambda'' = -k1 (lambda - lambda_c) - k2 lambda': the reel rate is linear in the
node values. The polish uses that: along any direction d in node space the
reel rate scales with the step, so the least J that still captures along d is
found by a one-dimensional root search on e2 alone.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numba import njit

from .. import data
from ..core import (Flyby, InputError, IntegrationError, LengthControl, Material, errors,
                    solve)
from ..core import extrema as E, kernels as K, schema
from ..core.control import closed_loop, loop_summary, solve_between_nodes
from ..core.dop853 import STATUS_OK, state_at
from ..core.flyby import DEFAULT_TOLERANCE, EXTREMUM_XTOL, MAX_STEPS
from ..core.flyby import run_validity
from ..core.hill import apoapsis_over_hill, periapsis_radius
from ..core.system import diameter_from_area
from ..core.capture import (BOUND_ECCENTRICITY, DESIGN_MARGIN_ECCENTRICITY, STABLE_HILL_FRACTION,
                            judge)

OPTIMIZERS = schema.OPTIMIZERS

# The paper's T > 0 (eq 42) becomes T >= tension_floor_n up to the release (default 2 N): the passive,
# uncontrolled tether of Table 4 case 2 starts at 2.28 N of gravity-gradient tension, and a controller
# may not slacken the tether below what gravity alone keeps it at (a rigid model of a tether at 0.1 N,
# 20 times slacker than passive, is the model of a slack tether). The same value is the slack
# threshold a profile's time below is reported against (reel_report). The paper's own reading (T > 0,
# held at 0.1 N) is tension_floor_n: 0.1 with reel_power_cap_w: 0: what benchmarks/check_capped_case2.py
# and the reproductions of Table 4's numbers run.
TENSION_FLOOR_N = 2.0
# The reel power cap holds T_max x J <= reel_power_cap_w (default 5 kW), a bound on the peak T |dl/dt|
# (each factor is a maximum up to the release), kept as the optimiser's constraint because both factors
# are what one simulation returns; the profile's true peak power is reported beside it (reel_report).
# 5 kW is a quarter of what the solar arrays of an 8-tonne spacecraft give (20 kW class) for the hour of
# the pass; the reel energy reported says how much battery that takes.
REEL_POWER_CAP_W = 5000.0
# A profile meets the floor when its least tension is within this fraction below it: the polish holds
# the floor as an SLSQP constraint, met to its tolerance (about 1e-8 relative), not to the last bit.
# Below that the one verdict says "invalid: slack" (core.capture.violation), and the command exits 1.
FLOOR_TOLERANCE = 1e-6

# A control case file's parameters (core/schema.py's entries), with the defaults written here and in
# core/capture.py
CASE_SCHEMA = schema.view(schema.CASE, planet={"choices": data.planet_names},
                          capture_eccentricity={"default": DESIGN_MARGIN_ECCENTRICITY},
                          tension_floor_n={"default": TENSION_FLOOR_N},
                          reel_power_cap_w={"default": REEL_POWER_CAP_W},
                          hill_fraction={"default": STABLE_HILL_FRACTION})


@dataclass(frozen=True)
class ControlCase:
    values: dict
    source: str = "<dict>"

    def __getitem__(self, k):
        return self.values[k]

    @property
    def bounds(self):
        return tuple(self.values["node_bounds"])

    def flyby(self, node_values=None) -> Flyby:
        v = self.values
        nodes = np.ones(v["nodes"]) if node_values is None else np.asarray(node_values, float)
        return data.paper_flyby(v["planet"], math.radians(v["theta0_deg"]), math.radians(v["theta_rate0_deg_s"]),
                                length=v["tether_length_m"],
                                tether_mass=v["tether_line_density_kg_m"] * v["tether_length_m"],
                                control=lambda fb: LengthControl.law(v["k1"], v["k2"], fb.f_start, fb.f_end, nodes))


def case_from_dict(raw: dict, source="<dict>") -> ControlCase:
    v = schema.checked_values(raw, CASE_SCHEMA, "case_file", "a known case parameter (" + ", ".join(CASE_SCHEMA) + ")")
    if len(v["node_bounds"]) != 2 or not v["node_bounds"][0] < v["node_bounds"][1]:
        raise InputError("node_bounds", v["node_bounds"], "[lower, upper] with 0 < lower < upper")
    errors.cost("max_evaluations", v["max_evaluations"], v["max_evaluations"],
                schema.ARGUMENTS["max_evaluations"].high, "simulations")
    errors.cost("nodes", v["nodes"], v["nodes"], 1000, "nodes")
    case = ControlCase(v, source)
    case.flyby()
    return case


def load_case(path) -> ControlCase:
    raw = data.load_yaml(Path(path), "case_file")
    return case_from_dict(raw or {}, str(path))


@dataclass
class Evaluation:
    node_values: np.ndarray
    captured: bool
    e2_at_release: float
    release_true_anomaly: float      # rad
    max_reel_rate: float             # m/s, J, up to the release
    tension_min: float               # N, control tension up to the release
    tension_max: float               # N
    tension_cm_max: float            # N, eq (29) up to the release
    length_min: float                # m, up to the release
    length_max: float                # m
    ok: bool = True                  # the integration reached the end
    apoapsis_hill: float = math.inf  # payload apoapsis at release / Hill radius (inf: unbound)
    verdict: str = "not captured: not simulated to the end"   # core.capture.judge's reason
    physically_valid: bool = False

    def as_dict(self, case: ControlCase | None = None) -> dict:
        return {"captured": self.captured, "verdict": self.verdict, "physically_valid": self.physically_valid,
                "max_reel_rate_m_s": self.max_reel_rate,
                "e2_at_release": self.e2_at_release,
                "release_true_anomaly_deg": math.degrees(self.release_true_anomaly),
                "length_min_m": self.length_min, "length_max_m": self.length_max,
                "tension_min_n": self.tension_min, "tension_max_n": self.tension_max,
                "tension_cm_max_n": self.tension_cm_max, "node_values": [float(x) for x in self.node_values],
                "apoapsis_hill": self.apoapsis_hill if math.isfinite(self.apoapsis_hill) else None}


@dataclass(frozen=True)
class _Loop:
    """What every closed-loop simulation of a case shares (its flyby with the nominal profile,
    validated once): the span, the start state, the parameters, the nodes' true anomalies."""
    f0: float
    f1: float
    y0: np.ndarray
    p: np.ndarray
    node_f: np.ndarray
    hill_radius: float
    flyby: Flyby


# id(case) -> (case, _Loop): the case is held, so its id is not reused while cached; a case is not
# changed once made (case_from_dict makes a new one for other values)
_LOOPS: dict = {}


def _loop_of(case: ControlCase) -> _Loop:
    """The case's _Loop, built (its flyby made and validated) on the case's first evaluation."""
    hit = _LOOPS.get(id(case))
    if hit is not None and hit[0] is case:
        return hit[1]
    fb = case.flyby()
    nf, _ = fb.nodes()
    loop = _Loop(fb.f_start, fb.f_end, fb.initial_state(), fb.params(), nf,
                 errors.positive("hill_radius_m", data.hill_radius(case["planet"])), fb)
    if len(_LOOPS) >= 16:
        _LOOPS.clear()
    _LOOPS[id(case)] = (case, loop)
    return loop


def _not_ok(x) -> Evaluation:
    """The Evaluation of node values that could not be simulated to the end."""
    return Evaluation(x, False, math.inf, 0.0, math.inf, -math.inf, math.inf, math.inf, 0.0, math.inf, False)


def _judged(case: ControlCase, x, e2, f_rel, rmax, rmin, tmax, tmin, tcm, lmax, lmin, apo, hill) -> Evaluation:
    """The Evaluation of a simulation given loop_summary's values."""
    q = apoapsis_over_hill(float(apo), hill)
    v = _verdict(case, _loop_of(case).flyby, e2, f_rel, tmin, lmax, apo, q)
    return Evaluation(x, v.captured, float(e2), float(f_rel), max(abs(rmax), abs(rmin)), float(tmin), float(tmax),
                      float(tcm), float(lmin), float(lmax), apoapsis_hill=q, verdict=v.reason,
                      physically_valid=v.valid)


def _verdict(case: ControlCase, fb: Flyby, e2, f_rel, tmin, lmax, apo, q):
    """core.capture.judge on what a closed loop measured up to the release (the control tension's
    minimum against the case's tension floor, the longest length, the payload's orbit from its e2
    and apoapsis)."""
    validity = run_validity(fb, float(f_rel), data.heliocentric(case["planet"]), float(tmin),
                            periapsis_radius(float(apo), float(e2)), float(lmax), slack_threshold=floor_threshold(case))
    return judge(case["capture"], float(e2), validity, q, case["hill_fraction"], case["capture_eccentricity"])


def evaluate(case: ControlCase, node_values, integrator="compiled") -> Evaluation:
    """The closed loop for one set of node values: J, e2 at release, tension and length ranges.

    Compiled, with as many node values as the case has nodes: one compiled call
    (core.control.closed_loop) on what the case's flyby fixes (built and validated once per
    case); otherwise (scipy, another count of nodes) the flyby is built for these node values and
    solved span by span (solve_between_nodes), then summarised by the same loop_summary."""
    x = np.asarray(node_values, float)
    if case["gravity"] == "exact":
        return _evaluate_exact(case, x)
    if integrator == "compiled" and x.shape == (case["nodes"],):
        lp = _loop_of(case)
        r = closed_loop(lp.f0, lp.f1, lp.y0, lp.p, lp.node_f, np.ascontiguousarray(x), DEFAULT_TOLERANCE,
                        DEFAULT_TOLERANCE, MAX_STEPS, EXTREMUM_XTOL, E.BOUND_SAFETY)
        if r[0] != STATUS_OK:
            return _not_ok(x)
        return _judged(case, x, *r[5:], lp.hill_radius)
    try:
        sol = solve_between_nodes(case.flyby(x), integrator)
    except (IntegrationError, InputError):
        return _not_ok(x)
    fs, states = sol.dense_samples()
    *values, spent = loop_summary(sol.ts, sol.ys, sol.Fs, sol.have, sol.p, sol.node_f, sol.node_lambda,
                                  EXTREMUM_XTOL, fs, states, E.BOUND_SAFETY)
    sol.dense_evaluations += int(spent)
    return _judged(case, x, *values, data.hill_radius(case["planet"]))


def _evaluate_exact(case: ControlCase, x) -> Evaluation:
    """evaluate() with exact point-mass gravity, the centre of mass free."""
    from ..core.reeled_gravity import controlled_summary

    try:
        r = controlled_summary(case.flyby(x), "exact")
    except (IntegrationError, InputError):
        return _not_ok(x)
    q = apoapsis_over_hill(r["payload"]["apoapsis_m"], data.hill_radius(case["planet"]))
    tmin = r["control_tension_min"]
    apo = r["payload"]["apoapsis_m"]
    v = _verdict(case, case.flyby(x), r["e2_min"], r["f_release"], tmin, r["length_max"],
                 math.inf if apo is None else apo, q)
    return Evaluation(x, v.captured, r["e2_min"], r["f_release"], max(abs(r["reel_rate_max"]), abs(r["reel_rate_min"])),
                      tmin, r["control_tension_max"], r["tension_cm_max"], r["length_min"], r["length_max"],
                      apoapsis_hill=q, verdict=v.reason, physically_valid=v.valid)


def _eccentricity_target(case: ControlCase) -> float:
    """The e2 the optimiser aims below: the margin threshold, or 1 for bound/stable, less the design margin."""
    limit = case["capture_eccentricity"] if case["capture"] == "margin" else BOUND_ECCENTRICITY
    return limit - case["design_margin"]


def power_bound(ev: Evaluation) -> float:
    """T_max x J up to the release (W): at least the peak reel power T |dl/dt| there."""
    return ev.tension_max * ev.max_reel_rate


def within_power_cap(case: ControlCase, ev: Evaluation) -> bool:
    cap = case["reel_power_cap_w"]
    return cap <= 0.0 or power_bound(ev) <= cap * (1.0 + 1e-9)


def floor_threshold(case: ControlCase) -> float:
    """The least control tension (N) a profile may reach up to the release: the floor, FLOOR_TOLERANCE below."""
    return case["tension_floor_n"] * (1.0 - FLOOR_TOLERANCE)


def within_tension_floor(case: ControlCase, ev: Evaluation) -> bool:
    return ev.tension_min >= floor_threshold(case)


def within_length_cap(case: ControlCase, ev: Evaluation) -> bool:
    """The length up to the release stays at or below the case's cap (no cap: always)."""
    cap = case["length_cap_m"]
    return cap <= 0.0 or ev.length_max <= cap


def penalised(case: ControlCase, ev: Evaluation) -> float:
    """J plus penalties for the constraints (design margin on e2, T > 0, the length cap)."""
    if not ev.ok:
        return 1e6
    target = _eccentricity_target(case)
    pen = 0.0
    if case["capture"] == "stable" and not ev.apoapsis_hill <= case["hill_fraction"]:
        excess = ev.apoapsis_hill - case["hill_fraction"] if math.isfinite(ev.apoapsis_hill) else 10.0
        pen += 10.0 * excess + 50.0
    if ev.e2_at_release > target:
        pen += 1e4 * (ev.e2_at_release - target) + 50.0
    floor = case["tension_floor_n"]
    if ev.tension_min < floor:
        pen += 1.0 * (floor - ev.tension_min) + 50.0
    pcap = case["reel_power_cap_w"]
    if pcap > 0.0 and power_bound(ev) > pcap:
        pen += 1e-2 * (power_bound(ev) - pcap) + 50.0
    cap = case["length_cap_m"]
    if cap > 0.0 and ev.length_max > cap:
        pen += 1e-2 * (ev.length_max - cap) + 50.0
    return ev.max_reel_rate + pen


# and the length this far below a length cap (l <= cap): costs 0.2 mm/s on capped case 2; without it the
# polished profile broke the cap by 4 cm (the maxima move between the polish's rows)
LENGTH_CAP_CLEARANCE_M = 0.1


class _Budget(Exception):
    pass


@dataclass
class OptimizationResult:
    best: Evaluation
    evaluations: int
    wall_s: float
    method: str
    history: list = field(default_factory=list, repr=False)   # (simulations, penalised J, wall s) at each improvement

    @property
    def captured(self) -> bool:
        return self.best.captured


def optimize(case: ControlCase, method: str | None = None, progress=None, interrupt=None,
             global_fraction: float = 0.5, restarts: int = 3, rounds: int = 3) -> OptimizationResult:
    """Minimise J for ``case``; seeded and reproducible for a given evaluation budget.

    Stage 0 polishes the nominal profile (all nodes 1) with SLSQP on the epigraph form
    (see slsqp_polish): no seed enters, and it finds the case's capture with a small J
    within a few hundred simulations. Stage 1 (dual_annealing or differential_evolution,
    the paper's method class) searches the node box globally on the penalised objective
    with ``global_fraction`` of the budget left; stage 2 polishes the best profile found
    (if stage 1 improved on stage 0) and a few seeded restarts. ``polish`` skips stage 1.
    A target J (``target_reel_rate_m_s``) ends the search as soon as it is met.
    """
    from scipy import optimize as so

    method = method or case["optimizer"]
    if method not in OPTIMIZERS:
        raise InputError("optimizer", method, "one of " + ", ".join(OPTIMIZERS))
    n = case["nodes"]
    lo, hi = case.bounds
    evaluate(case, np.ones(n))   # compiled first (minutes on a cold cache): the time limit is the search's
    t0 = time.perf_counter()
    state = {"n": 0, "best": None, "best_val": math.inf, "limit": case["max_evaluations"]}
    history = []
    t_limit = case["time_limit_s"]
    target = case["target_reel_rate_m_s"]

    def good(ev):
        return (ev is not None and ev.captured and ev.e2_at_release <= _eccentricity_target(case)
                and within_length_cap(case, ev) and within_power_cap(case, ev)
                and within_tension_floor(case, ev))

    def counted(x) -> Evaluation:
        """One simulation, counted against the budget; the best one is kept."""
        if state["n"] >= state["limit"] or time.perf_counter() - t0 > t_limit or (interrupt and interrupt()):
            raise _Budget
        ev = evaluate(case, x)
        val = penalised(case, ev)
        state["n"] += 1
        if val < state["best_val"]:
            state["best_val"] = val
            state["best"] = ev
            history.append((state["n"], val, time.perf_counter() - t0))
        if progress:
            progress(state["n"], case["max_evaluations"], state["best"])
        if target > 0 and good(state["best"]) and state["best"].max_reel_rate <= target:
            raise _Budget
        return ev

    def f(x):
        return penalised(case, counted(x))

    x0 = np.ones(n)
    try:
        # stage 0: the local optimum next to the nominal profile (no seed involved): the epigraph
        # polish reaches a capture with a small J within a few hundred simulations, so a target
        # J is met here and the global stage below starts from a known good value
        slsqp_polish(case, x0, counted, rounds=rounds)
        polished_val = state["best_val"]
        if method != "polish":
            state["limit"] = state["n"] + max(1, int(global_fraction * (case["max_evaluations"] - state["n"])))
            try:
                if method == "dual_annealing":
                    so.dual_annealing(f, [(lo, hi)] * n, seed=case["seed"], x0=x0,
                                      maxfun=state["limit"] - state["n"], no_local_search=True)
                else:
                    so.differential_evolution(f, [(lo, hi)] * n, seed=case["seed"], maxiter=10**6, popsize=8,
                                              tol=0, polish=False, init="sobol", x0=x0)
            except _Budget:
                pass
            state["limit"] = case["max_evaluations"]
        rng = np.random.default_rng(case["seed"])
        # the global stage's best, unless it is the polished one already
        starts = [state["best"].node_values] if state["best_val"] < polished_val else []
        starts += [np.clip(1.0 + 0.02 * rng.standard_normal(n), lo, hi) for _ in range(restarts)]
        for start in starts:
            slsqp_polish(case, start, counted, rounds=rounds)
    except _Budget:
        pass
    best = state["best"] if state["best"] is not None else evaluate(case, x0)
    return OptimizationResult(best, state["n"], time.perf_counter() - t0, method, history)


def reel_rate_basis(case: ControlCase, fs):
    """(R, Lam): reel rate (m/s) = R @ (x - 1) and length (m) = L + Lam @ (x - 1) at fs.

    Exact, not a linearisation: under the law the length obeys a linear ODE driven by
    the nodes, whatever the libration does."""
    n = case["nodes"]
    R = np.empty((len(fs), n))
    Lam = np.empty((len(fs), n))
    delta = 0.01
    L = case["tether_length_m"]
    fs = np.asarray(fs, float)
    for i in range(n):
        x = np.ones(n)
        x[i] += delta
        sol = solve_between_nodes(case.flyby(x))
        rate, length = _reel_and_length(fs, sol.ts, sol.ys, sol.Fs, sol.p, sol.node_f, sol.node_lambda)
        R[:, i] = rate / delta
        Lam[:, i] = (length - L) / delta
    return R, Lam


@njit(cache=True)
def _reel_and_length(fs, ts, ys, Fs, p, nf, nl):
    """The reel rate and the length at every f of fs on the dense output (Solution.quantity's
    state_at and extrema.value, without a Python call per point)."""
    y = np.empty(ys.shape[1])
    rate = np.empty(fs.shape[0])
    length = np.empty(fs.shape[0])
    for i in range(fs.shape[0]):
        state_at(fs[i], ts, ys, Fs, y)
        rate[i] = E.value(K.Q_REEL_RATE, fs[i], y, p, nf, nl)
        length[i] = E.value(K.Q_LENGTH, fs[i], y, p, nf, nl)
    return rate, length


def _length_maxima(case: ControlCase, x, fa, fb):
    """The true anomalies of the length's local maxima on [fa, fb] (the reel rate turning from out
    to in), bisected on the dense output to 1e-12 rad."""
    sol = solve_between_nodes(case.flyby(x))
    fs, states = sol.dense_samples()
    keep = (fs >= fa) & (fs <= fb)
    fs, rate = fs[keep], states[keep, 5]
    out = []
    for i in np.flatnonzero((rate[:-1] > 0.0) & (rate[1:] <= 0.0)):
        a, b = float(fs[i]), float(fs[i + 1])
        while b - a > 1e-12:
            m = 0.5 * (a + b)
            a, b = (m, b) if sol.state_at(m)[5] > 0.0 else (a, m)
        out.append(0.5 * (a + b))
    return np.array(out)


def slsqp_polish(case: ControlCase, x0, counted, rounds: int = 3, grid: int = 240):
    """Least J near x0 by SLSQP on the epigraph form: minimise t subject to
    |R (x - 1)| <= t on a grid up to the release (linear), e2 <= target and T > 0 (nonlinear).
    ``counted(x)`` is the counted simulation (an Evaluation; it records the best one)."""
    from scipy import optimize as so

    n = case["nodes"]
    lo, hi = case.bounds
    target = _eccentricity_target(case)
    cache = {}

    def ev(x):
        key = tuple(np.round(x, 13))
        if key not in cache:
            cache[key] = counted(x)
        return cache[key]

    def fd_grad(fun, x, h=1e-4):
        g = np.empty(n)
        f0 = fun(x)
        for i in range(n):
            xp = x.copy()
            xp[i] += h if xp[i] + h <= hi else -h
            g[i] = (fun(xp) - f0) / (xp[i] - x[i])
        return g

    x = np.clip(np.asarray(x0, float), lo, hi)
    for _ in range(rounds):
        e0 = ev(x)
        f_rel = e0.release_true_anomaly if e0.ok else 0.0
        fb = case.flyby(x)
        fs = np.linspace(fb.f_start, f_rel, grid)
        cap = case["length_cap_m"]
        fc = np.empty(0)
        if cap > 0.0:
            # the length is linear in the nodes, exactly, at any f; its maxima fall between the
            # points of the coarse grid (by metres where the loop overshoots a commanded peak: enough
            # for a polished profile to break the cap), so its rows are a fine grid and every local
            # maximum of the length at the round's start
            fc = np.linspace(fb.f_start, f_rel, 4 * grid)
            if e0.ok:
                fc = np.concatenate([fc, _length_maxima(case, x, fb.f_start, f_rel)])
        R, Lam = reel_rate_basis(case, np.concatenate([fs, fc]))
        R, Lc = R[:len(fs)], Lam[len(fs):]
        z0 = np.append(x, np.max(np.abs(R @ (x - 1.0))))
        I = np.hstack([-R, np.ones((len(fs), 1))])
        J = np.hstack([R, np.ones((len(fs), 1))])
        e2f = lambda z: target - ev(z[:-1]).e2_at_release              # noqa: E731
        floor = case["tension_floor_n"]
        tf = lambda z: ev(z[:-1]).tension_min - floor                    # noqa: E731
        cons = [
            {"type": "ineq", "fun": lambda z: z[-1] - R @ (z[:-1] - 1.0), "jac": lambda z: I},
            {"type": "ineq", "fun": lambda z: z[-1] + R @ (z[:-1] - 1.0), "jac": lambda z: J},
            {"type": "ineq", "fun": e2f,
             "jac": lambda z: np.append(fd_grad(lambda xx: target - ev(xx).e2_at_release, z[:-1]), 0.0)},
            {"type": "ineq", "fun": tf,
             "jac": lambda z: np.append(fd_grad(lambda xx: ev(xx).tension_min, z[:-1]), 0.0)},
        ]
        pcap = case["reel_power_cap_w"]
        if pcap > 0.0 and e0.ok and power_bound(e0) > 0.5 * pcap:
            # T_max(x) t <= cap, t the epigraph's J; held only near the cap (its gradient costs a
            # simulation per node each iteration, and far from the cap it is inactive)
            cons.append({"type": "ineq", "fun": lambda z: pcap - ev(z[:-1]).tension_max * z[-1],
                         "jac": lambda z: np.append(-z[-1] * fd_grad(lambda xx: ev(xx).tension_max, z[:-1]),
                                                    -ev(z[:-1]).tension_max)})
        if case["capture"] == "stable":
            k_hill = case["hill_fraction"]
            hf = lambda xx: k_hill - min(ev(xx).apoapsis_hill, 10.0)     # noqa: E731
            cons.append({"type": "ineq", "fun": lambda z: hf(z[:-1]),
                         "jac": lambda z: np.append(fd_grad(hf, z[:-1]), 0.0)})
        if cap > 0.0:
            L = case["tether_length_m"]
            C = np.hstack([-Lc, np.zeros((len(fc), 1))])
            # what the rows miss (the maxima move with the nodes) is kept free below the cap, and
            # LENGTH_CAP_CLEARANCE_M more: the penalty counts any excess, by a millimetre too
            overshoot = max(0.0, e0.length_max - L - float(np.max(Lc @ (x - 1.0)))) if e0.ok else 0.0
            room = cap - overshoot - LENGTH_CAP_CLEARANCE_M - L
            cons.append({"type": "ineq", "fun": lambda z, r=room: r - Lc @ (z[:-1] - 1.0), "jac": lambda z: C})
        res = so.minimize(lambda z: z[-1], z0, jac=lambda z: np.append(np.zeros(n), 1.0), method="SLSQP",
                          bounds=[(lo, hi)] * n + [(0.0, None)], constraints=cons,
                          options={"maxiter": 60, "ftol": 1e-7})
        x_new = np.clip(res.x[:-1], lo, hi)
        if np.allclose(x_new, x, atol=1e-7):
            break
        x = x_new
    return x


def sized_mass(case: ControlCase, ev: Evaluation) -> dict:
    """Tether mass for the controlled manoeuvre: A from the peak tension up to release (eq 30),
    mt = rho A l_max (eq 31 at the longest length reached); and the paper's reading, the
    design line density times l_max."""
    mat: Material = data.paper_system().material
    area = mat.area_for(ev.tension_cm_max)
    return {"tether_mass_kg": mat.density * area * ev.length_max, "diameter_mm": diameter_from_area(area) * 1e3,
            "line_density_mass_kg": case["tether_line_density_kg_m"] * ev.length_max}


def scenario_for(case: ControlCase, ev: Evaluation, step_s: float = 1.0) -> dict:
    """A node-suite scenario that plays the optimised profile (params-file layout)."""
    v = case.values
    # the controller's lower clamp below the tension the profile needs (the polish's floor, or the least
    # tension of a profile that ended a little under it): the suite plays the law unclamped
    floor = v["tension_floor_n"]
    clamp = 0.5 * (min(floor, ev.tension_min) if ev.tension_min > 0.0 else floor)
    params = {"planet": v["planet"], "tether_length_m": v["tether_length_m"],
              "tether_mass_kg": v["tether_line_density_kg_m"] * v["tether_length_m"],
              "theta0_deg": v["theta0_deg"], "theta_rate0_deg_s": v["theta_rate0_deg_s"], "step_s": step_s,
              "mode": "lockstep", "controller": True, "k1": v["k1"], "k2": v["k2"],
              "length_profile": [float(x) for x in ev.node_values],
              "tension_min_n": clamp,
              "capture_eccentricity": v["capture_eccentricity"]}
    return {"/**": {"ros__parameters": params}}


def uncontrolled_scan(planet, length_m, line_density, rate_deg_s=0.0, step_deg=1.0):
    """min e2 against theta0 for a rigid tether: (theta0 of the least min e2, that e2)."""
    best = (None, math.inf)
    for th in np.arange(0.0, 360.0, step_deg):
        fb = data.paper_flyby(planet, math.radians(th), math.radians(rate_deg_s), length=length_m,
                              tether_mass=line_density * length_m)
        sol = solve(fb)
        e2, _ = sol.extremum(K.Q_PAYLOAD_ECC, -1.0)
        if e2 < best[1]:
            best = (float(th), float(e2))
    return best


PAPER_REEL_RATE_M_S = {"table4_case1": 100.0, "table4_case2": 135.0}


def reel_report(case: ControlCase, ev: Evaluation) -> dict:
    """What the optimised profile asks of the deployer up to the release (core.control.reel_account,
    the slack threshold the case's tension floor) and what the fixed tether mass leaves out: the
    dynamics fly the nominal mass (line density x L) whatever the length, so the profile is flown
    again with the mass of the longest length reached (line density x l_max); the changes in J and
    e2 bound the simplification's effect (the true mass lies between the two)."""
    from ..core.control import reel_account

    out = {"tension_floor_n": case["tension_floor_n"], "reel_power_cap_w": case["reel_power_cap_w"] or None,
           "reel_power_bound_w": power_bound(ev), "within_power_cap": within_power_cap(case, ev),
           "within_tension_floor": within_tension_floor(case, ev)}
    if not ev.ok:
        return out
    sol = solve_between_nodes(case.flyby(ev.node_values))
    a = reel_account(sol, ev.release_true_anomaly, case["tension_floor_n"])
    out.update({"tension_min_n": a.tension_min, "time_below_floor_s": a.time_below_s,
                "reel_power_peak_w": a.power_peak_w, "reel_energy_j": a.energy_j,
                "reel_energy_in_j": a.energy_in_j})
    L = case["tether_length_m"]
    if ev.length_max > L:
        heavy = case_from_dict(dict(case.values, tether_line_density_kg_m=case["tether_line_density_kg_m"]
                                    * ev.length_max / L), case.source)
        h = evaluate(heavy, ev.node_values)
        out["fixed_mass"] = {"flown_mass_kg": case["tether_line_density_kg_m"] * L,
                             "mass_at_longest_kg": case["tether_line_density_kg_m"] * ev.length_max,
                             "e2_change": h.e2_at_release - ev.e2_at_release,
                             "reel_rate_change_m_s": h.max_reel_rate - ev.max_reel_rate,
                             "captured_with_it": h.captured}
    return out


def chain_replay(case: ControlCase, ev: Evaluation, segments: int = 8) -> dict:
    """The profile flown through the lumped-mass chain (core.lumped.replay_lumped: the design
    material at the default E, the case's tether, the rest length following the rigid model's
    length) and judged by the one verdict: a segment that goes slack is "invalid: slack"."""
    from ..core.elastic import Elasticity
    from ..core.lumped import replay_lumped, replay_validity

    fb = case.flyby(ev.node_values)
    el = Elasticity()
    r = replay_lumped(fb, data.paper_system().material, el, segments)
    apo = r.payload["apoapsis_m"]
    q = apoapsis_over_hill(math.inf if apo is None else apo, data.hill_radius(case["planet"]))
    v = judge(case["capture"], r.e2_min, replay_validity(r, fb, data.heliocentric(case["planet"])), q,
              case["hill_fraction"], case["capture_eccentricity"])
    return {"segments": r.segments, "young_gpa": el.young_pa / 1e9, "e2_min": r.e2_min,
            "release_true_anomaly_deg": math.degrees(r.f_release), "tension_min_n": r.tension_min,
            "tension_max_n": r.tension_max,
            "slack_true_anomaly_deg": None if r.f_slack is None else math.degrees(r.f_slack),
            "slack_segment": r.slack_segment, "wall_s": r.wall_s, **v.as_dict()}


def histories(case: ControlCase, node_values, samples: int = 1201) -> dict:
    """Payload eccentricity, control tension, length and reel rate against true anomaly,
    with the control (node_values) and without it (rigid length)."""
    out = {}
    for label, fb in (("controlled", case.flyby(node_values)),
                      ("uncontrolled", case.flyby().with_control(LengthControl()))):
        sol = solve_between_nodes(fb)
        fs = np.linspace(sol.f_start, sol.f_end, samples)
        cols = {q: np.empty(samples) for q in ("e2", "tension", "length", "reel")}
        for i, f in enumerate(fs):
            y = sol.state_at(f)
            cols["e2"][i] = sol.quantity(K.Q_PAYLOAD_ECC, f, y)
            cols["tension"][i] = sol.quantity(K.Q_CONTROL_TENSION, f, y)
            cols["length"][i] = sol.quantity(K.Q_LENGTH, f, y)
            cols["reel"][i] = sol.quantity(K.Q_REEL_RATE, f, y)
        cols["f_deg"] = np.degrees(fs)
        out[label] = cols
    return out


def control_figures(case: ControlCase, ev: Evaluation, out_dir: Path, name: str) -> list:
    """Figs. 15-18: (a) payload eccentricity, (b) control tension; length and reel rate."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from ..outputs import ensure_writable_dir, save_figure

    out_dir = ensure_writable_dir(Path(out_dir), "out")
    h = histories(case, ev.node_values)
    f_rel = math.degrees(ev.release_true_anomaly)
    files = []
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(7.5, 7), sharex=True)
    for label, style in (("uncontrolled", "C7--"), ("controlled", "C0-")):
        a1.plot(h[label]["f_deg"], h[label]["e2"], style, label=f"{label}")
        a2.plot(h[label]["f_deg"], h[label]["tension"], style, label=f"{label}")
    a1.axhline(case["capture_eccentricity"], color="k", lw=0.8, ls=":", label="capture threshold")
    for ax in (a1, a2):
        ax.axvline(f_rel, color="r", lw=0.8, ls=":", label="release")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    a1.set_ylabel("payload eccentricity e2")
    a1.set_ylim(min(0.98, np.min(h["controlled"]["e2"]) - 0.005), 1.3)
    a2.set_ylabel("control tension at the deployer [N]")
    a2.set_xlabel("true anomaly of the centre of mass [deg]")
    fig.suptitle(f"{name}: controlled capture, payload eccentricity and control tension (Figs. 15, 17)")
    fig.tight_layout()
    files.append(str(save_figure(fig, out_dir / f"{name}_eccentricity_tension.png")))
    plt.close(fig)
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(7.5, 7), sharex=True)
    a1.plot(h["controlled"]["f_deg"], h["controlled"]["length"] / 1e3, "C0-", label="controlled")
    a1.plot(h["uncontrolled"]["f_deg"], h["uncontrolled"]["length"] / 1e3, "C7--", label="uncontrolled")
    a2.plot(h["controlled"]["f_deg"], h["controlled"]["reel"], "C2-", label="controlled")
    for ax in (a1, a2):
        ax.axvline(f_rel, color="r", lw=0.8, ls=":", label="release")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    a1.set_ylabel("tether length [km]")
    a2.set_ylabel("reel rate dl/dt [m/s]")
    a2.set_xlabel("true anomaly of the centre of mass [deg]")
    fig.suptitle(f"{name}: length and reel rate, max |dl/dt| = {ev.max_reel_rate:.2f} m/s up to release "
                 f"(Figs. 16, 18)")
    fig.tight_layout()
    files.append(str(save_figure(fig, out_dir / f"{name}_length_reel_rate.png")))
    plt.close(fig)
    return files
