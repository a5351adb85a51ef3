"""The tension law of eq (43): as a controller applies it to a sampled state (a core/loop.py law),
and the continuous closed loop it makes integrated between the commanded length's nodes."""
from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
from numba import njit

from . import dop853, errors, extrema as E, kernels as K
from .jitarg import CompiledFunction
from .loop import TensionDecision, TensionLaw  # noqa: F401  (the law's types, named here too)


@njit(cache=True, inline="always")
def published_eq43(k1, k2, nominal_length, length, length_command, length_rate, true_anomaly_rate,
                   zero_acceleration_tension, tension_per_unit_u):
    """Eq (43)'s unclamped tension (N) from a published state's fields (SI) and the length command
    (m): docs/interfaces.md's recipe, its three lines in their order (IEEE doubles, no fused
    operations), so that a controller written from the recipe sends the same bits."""
    L = nominal_length
    u = k1 * (length - length_command) / L + k2 * length_rate / (L * true_anomaly_rate)
    return zero_acceleration_tension + tension_per_unit_u * u


@njit(cache=True, inline="always")
def length_rate_tension(q, f, y, p, g, lc):
    """Eq (43)'s unclamped tension (N) for the commanded length ratio lc[0] (core/loop.py's law
    kernel; ``g`` = (k1, k2)): ``published_eq43`` on the fields
    the stepper publishes for (f, y), computed by kernels.snapshot's operations, and the length
    command as the length_profile node computes it (lambda_c L), so that the compiled loop holds
    the tension the controller node sends."""
    L = K.nominal_length(p)
    ecc, mu, slr = K.conic_of(p)
    fd = K.conic_anomaly_rate(f, ecc, mu, slr)
    scale = K.tension_scale(f, p)
    return published_eq43(g[0], g[1], L, y[4] * L, lc[0] * L, y[5] * L * fd, fd,
                          K.length_acceleration_free(f, y, p) * scale, scale)


class LengthRateLaw(TensionLaw):
    """u = u0 + k1 (lambda - lambda_c) + k2 lambda' (eq 43), clamped to [T_min, T_max] in N: the
    law of the kernels' MODE_LENGTH_LAW, applied to a sampled state."""

    kernel = CompiledFunction(length_rate_tension)
    PARAMETERS = ("k1", "k2")

    def __init__(self, params: np.ndarray, k1: float, k2: float, tension_min: float, tension_max: float):
        super().__init__(params, tension_min, tension_max)
        self.k1 = float(errors.positive("k1", k1))
        self.k2 = float(errors.positive("k2", k2))
        self.gains = np.array([self.k1, self.k2])
        K.set_length_law(self.p, self.k1, self.k2)

    def published_tension(self, s, length_command: float) -> float:
        """Eq (43) in SI terms on the published fields (``published_eq43``, the compiled loop's
        formula too): u0 N_u is the state's zero_acceleration_tension, N_u its tension_per_unit_u;
        lambda - lambda_c = (l - l_c) / L and lambda' = (dl/dt) / (L df/dt)."""
        return float(published_eq43(self.k1, self.k2, s.nominal_length, s.length, length_command, s.length_rate,
                                    s.true_anomaly_rate, s.zero_acceleration_tension, s.tension_per_unit_u))


# --- the closed loop integrated between the commanded length's nodes ----------------------
# lambda_c is linear between nodes, so its slope jumps at every node: the solution's third
# derivative in lambda does. A step across a node has an error far above what the step size
# control expects, and is rejected and retried until a step ends near the node (on case 1 of
# Table 4 about 70 % of the evaluations went there). Between two nodes the right-hand side is
# smooth, so integrating each span as its own initial-value problem (from the state reached,
# a fresh initial step) is the same method used where its error estimate holds: the more
# accurate solution of the same problem, for less than half the evaluations.


@njit(cache=True)
def node_spans(f0, f1, node_f):
    """The spans [a_k, b_k] of [f0, f1] between consecutive nodes (the nodes inside (f0, f1)
    are the breaks): an array of shape (spans + 1,) of a_0 = f0 < ... < b_last = f1."""
    inner = 0
    for k in range(node_f.shape[0]):
        if f0 < node_f[k] < f1:
            inner += 1
    out = np.empty(inner + 2)
    out[0] = f0
    at = 1
    for k in range(node_f.shape[0]):
        if f0 < node_f[k] < f1:
            out[at] = node_f[k]
            at += 1
    out[at] = f1
    return out


@njit(cache=True, error_model="numpy")
def integrate_between_nodes(fun, f0, f1, y0, p, nf, nl, rtol, atol, max_steps):
    """``dop853.integrate_dense`` span after span between the nodes (node_spans), each span
    started afresh from the state the last one reached: (ts, ys, Fs, nfev, status) for the
    whole of [f0, f1], the spans' steps one after the other (a node is a step boundary)."""
    bounds = node_spans(f0, f1, nf)
    n = y0.shape[0]
    parts_t = []
    parts_y = []
    parts_F = []
    y = y0.copy()
    nfev = 0
    status = dop853.STATUS_OK
    steps = 0
    for k in range(bounds.shape[0] - 1):
        ts, ys, Fs, ne, status, _ = dop853.integrate_dense(fun, bounds[k], bounds[k + 1], y, p, nf, nl,
                                                           rtol, atol, 0.0, max_steps - steps)
        nfev += ne
        parts_t.append(ts)
        parts_y.append(ys)
        parts_F.append(Fs)
        steps += ts.shape[0] - 1
        if status != dop853.STATUS_OK:
            break
        y = ys[ys.shape[0] - 1].copy()
    count = steps + 1
    ts_all = np.empty(count)
    ys_all = np.empty((count, n))
    Fs_all = np.empty((steps, dop853.INTERPOLATOR_POWER, n))
    ts_all[0] = f0
    ys_all[0] = y0
    at = 0
    for i in range(len(parts_t)):
        m = parts_t[i].shape[0] - 1
        ts_all[at + 1:at + 1 + m] = parts_t[i][1:]
        ys_all[at + 1:at + 1 + m] = parts_y[i][1:]
        Fs_all[at:at + m] = parts_F[i]
        at += m
    return ts_all, ys_all, Fs_all, nfev, status


def solve_between_nodes(flyby, integrator: str = "compiled", rtol: float | None = None,
                        atol: float | None = None):
    """``flyby.solve`` for a tether under eq (43)'s law, integrated span by span between the
    commanded length's nodes (see above), on either path: the compiled one in one call
    (integrate_between_nodes), the reference one (scipy's DOP853) span by span through the
    solver seam; the same spans and the same fresh start on both. Other length modes, which
    have no nodes, are solved as a whole (flyby.solve)."""
    from . import flyby as F, ode

    rtol = F.DEFAULT_TOLERANCE if rtol is None else rtol
    atol = F.DEFAULT_TOLERANCE if atol is None else atol
    if flyby.control.mode != K.MODE_LENGTH_LAW:
        return F.solve(flyby, integrator, rtol, atol)
    F.solve_args(flyby, integrator, rtol, atol)   # what flyby.solve refuses, refused alike
    p = flyby.params()
    nf, nl = flyby.nodes()
    y0 = flyby.initial_state()
    t0 = time.perf_counter()
    if integrator == "compiled":
        ts, ys, Fs, nfev, status = integrate_between_nodes(K.rhs_for(p), flyby.f_start, flyby.f_end, y0, p, nf,
                                                           nl, rtol, atol, F.MAX_STEPS)
        if status != dop853.STATUS_OK:
            raise F.IntegrationError(f"compiled DOP853 stopped at f = {ts[-1]:.6g} rad (status {status})")
    else:
        ts, ys, Fs, nfev = [np.array([flyby.f_start])], [y0[None, :]], [], 0
        bounds = node_spans(flyby.f_start, flyby.f_end, nf)
        for a, b in zip(bounds[:-1], bounds[1:]):
            d = F.make_solver(integrator, ys[-1][-1], float(a), float(b), p, nf, nl, rtol, atol).solve()
            nfev += d.nfev
            if d.status != ode.FINISHED:
                raise F.IntegrationError(f"scipy DOP853 failed: {d.message}")
            ts.append(d.ts[1:])
            ys.append(d.ys[1:])
            Fs.append(d.Fs)
        ts, ys, Fs = np.concatenate(ts), np.ascontiguousarray(np.concatenate(ys)), np.concatenate(Fs)
    return F.Solution(ts, ys, Fs, np.ones(len(ts) - 1, dtype=np.int8), p, nf, nl, int(nfev),
                      time.perf_counter() - t0, integrator, flyby)


# --- what one closed-loop simulation is judged by, in one compiled call ---------------------
# The searches evaluate their quantity through a CompiledFunction with extrema.value's signature
# (core/extrema.py): these are value's quantities without its dispatch, every callee inlined, so
# numba keeps no reference counts per evaluation (kernels.rhs_rigid explains why that matters);
# compiled once each, as the searches run them (core/extrema.py's payload_eccentricity).
@njit(cache=True, error_model="numpy", _nrt=False)
def reel_rate_value(q, f, y, p, nf, nl):
    """``extrema.value(Q_REEL_RATE, ...)`` without the dispatch (the same operations)."""
    return K.reel_rate(f, y, p)


@njit(cache=True, error_model="numpy", _nrt=False)
def law_tension_value(q, f, y, p, nf, nl):
    """``extrema.value(Q_CONTROL_TENSION, ...)`` for a tether under eq (43)'s law (MODE_LENGTH_LAW),
    without the mode dispatch: kernels.control_tension's operations in that mode."""
    return K.length_law_input(f, y, p, nf, nl, K.length_acceleration_free(f, y, p)) * K.tension_scale(f, p)


@njit(cache=True, error_model="numpy", _nrt=False)
def length_value(q, f, y, p, nf, nl):
    """``extrema.value(Q_LENGTH, ...)`` without the dispatch (the same operations)."""
    return K.tether_length(y, p)


REEL_RATE = CompiledFunction(reel_rate_value)
LAW_TENSION = CompiledFunction(law_tension_value)
LENGTH = CompiledFunction(length_value)


@njit(cache=True)
def loop_summary(ts, ys, Fs, have, p, nf, nl, xtol, fs, states, safety):
    """What one closed-loop simulation (MODE_LENGTH_LAW) is judged by, in one compiled call: the
    release at the global minimum of e2 over the flyby, and up to it the extrema of the reel rate,
    the control tension, eq (29) and the length, then the payload's apoapsis at the release. The
    same searches, in the same order, as Solution.extremum / Solution.extrema.

    Returns (e2, f_release, reel max, reel min, T max, T min, eq-29 max, length max, length min,
    payload apoapsis at the release (m; inf or negative when unbound), evaluations spent)."""
    fa = ts[0]
    f_end = ts[ts.shape[0] - 1]
    e2, f_rel, spent = E.extremum_of(E.PAYLOAD_ECCENTRICITY, K.Q_PAYLOAD_ECC, -1.0, fa, f_end, ts, ys, Fs, have,
                                     p, nf, nl, xtol, fs, states, safety)
    fb = min(f_rel, f_end)
    rmax, rmin, s = E.max_and_min(REEL_RATE, K.Q_REEL_RATE, fa, fb, ts, ys, Fs, have, p, nf, nl, xtol, fs, states,
                                  safety)
    spent += s
    tmax, tmin, s = E.max_and_min(LAW_TENSION, K.Q_CONTROL_TENSION, fa, fb, ts, ys, Fs, have, p, nf, nl, xtol, fs,
                                  states, safety)
    spent += s
    tcm, _, s = E.extremum_of(E.TENSION_AT_CM, K.Q_TENSION_CM, 1.0, fa, fb, ts, ys, Fs, have, p, nf, nl, xtol, fs,
                              states, safety)
    spent += s
    lmax, lmin, s = E.max_and_min(LENGTH, K.Q_LENGTH, fa, fb, ts, ys, Fs, have, p, nf, nl, xtol, fs, states, safety)
    spent += s
    y = np.empty(ys.shape[1])
    dop853.state_at(f_rel, ts, ys, Fs, y)
    pos = np.empty(3)
    vel = np.empty(3)
    el = np.empty(7)
    K.body_state(f_rel, y, p, K.BODY_PAYLOAD, pos, vel)
    K.orbital_elements(pos, vel, K.gravitational_parameter(p), el)
    return e2, f_rel, rmax, rmin, tmax, tmin, tcm, lmax, lmin, el[4], spent


LOOP_BAD_NODE = -1   # closed_loop's status for a node value that is not finite and > 0


@njit(cache=True, error_model="numpy")
def closed_loop(f0, f1, y0, p, nf, nl, rtol, atol, max_steps, xtol, safety):
    """One closed-loop simulation (MODE_LENGTH_LAW) from its node values to what it is judged by:
    the integration between the nodes (integrate_between_nodes), the dense samples
    (extrema.build_samples) and loop_summary, without a return to Python in between.

    Returns (status, f reached, steps, right-hand sides, evaluations spent on the samples and
    searches, then loop_summary's first ten values). status is a dop853.STATUS_* code, or
    LOOP_BAD_NODE when a node value (nl) is not finite and > 0 (nothing is integrated); the
    summary is NaN unless status is STATUS_OK."""
    nan = np.nan
    for k in range(nl.shape[0]):
        if not (math.isfinite(nl[k]) and nl[k] > 0.0):
            return LOOP_BAD_NODE, f0, 0, 0, 0, nan, nan, nan, nan, nan, nan, nan, nan, nan, nan
    ts, ys, Fs, nfev, status = integrate_between_nodes(K.RHS_LENGTH_LAW, f0, f1, y0, p, nf, nl, rtol, atol,
                                                       max_steps)
    steps = ts.shape[0] - 1
    if status != dop853.STATUS_OK:
        return status, ts[steps], steps, nfev, 0, nan, nan, nan, nan, nan, nan, nan, nan, nan, nan
    have = np.ones(steps, np.int8)
    fs, states, spent = E.build_samples(ts, ys, Fs, have, p, nf, nl, E.SAMPLES_PER_STEP)
    e2, f_rel, rmax, rmin, tmax, tmin, tcm, lmax, lmin, apo, s = loop_summary(ts, ys, Fs, have, p, nf, nl, xtol,
                                                                             fs, states, safety)
    return status, f1, steps, nfev, spent + s, e2, f_rel, rmax, rmin, tmax, tmin, tcm, lmax, lmin, apo


# --- what reeling asks of the deployer ---------------------------------------------------------
@dataclass(frozen=True)
class ReelAccount:
    """A flown length profile up to the release, as the deployer sees it (SI)."""

    tension_min: float        # N, the delivered tension's least value
    slack_threshold: float    # N
    time_below_s: float       # s spent with the tension below slack_threshold
    power_peak_w: float       # W, max |T dl/dt| (a motor reeling in, a brake paying out)
    energy_j: float           # J, the integral of |T dl/dt| over time
    energy_in_j: float        # J, of it reeling in (T dl/dt < 0: the motor's work)


def reel_account(sol, f_release: float, slack_threshold: float) -> ReelAccount:
    """ReelAccount of ``sol`` (a reeled tether's Solution) from its start to ``f_release`` (rad), on
    its dense samples (extrema.SAMPLES_PER_STEP a step), times from the conic (Kepler's equation):
    the trapezoid rule for the energy, the samples' intervals for the time below the threshold."""
    fb = sol.flyby
    fa = sol.f_start
    fr = min(max(float(f_release), fa), sol.f_end)
    fs, tension = sol._samples_of(K.Q_CONTROL_TENSION, fa, fr)
    _, rate = sol._samples_of(K.Q_REEL_RATE, fa, fr)
    fs, tension, rate = np.asarray(fs), np.asarray(tension), np.asarray(rate)
    c = fb.conic
    t = np.array([c.time_from_periapsis(float(f)) for f in fs])
    power = tension * rate
    dt = np.diff(t)
    mid_below = 0.5 * ((tension[:-1] < slack_threshold).astype(float) + (tension[1:] < slack_threshold))
    absp = np.abs(power)
    inward = np.minimum(power, 0.0)
    return ReelAccount(float(np.min(tension)), float(slack_threshold), float(np.sum(mid_below * dt)),
                       float(np.max(absp)), float(np.sum(0.5 * (absp[:-1] + absp[1:]) * dt)),
                       float(-np.sum(0.5 * (inward[:-1] + inward[1:]) * dt)))
