"""Tether sizing, eqs (30)-(31): the cross-section that survives the flyby's peak tension.

Following the model notes: A starts at 0; every iteration puts the tether mass
mt = rho A L into the system (r1, r2, m*, Phi1-Phi4 all follow), takes T_max of
eq (29) over the whole flyby on the continuous solution, and sets
A = F T_max / sigma_ut, until the relative change is below 1e-7.

With a fixed length the libration does not depend on the tether mass, so one
trajectory serves every iteration; with a varying length it is re-integrated.

T_max is always the global maximum over the dense output (core/extrema.py). On a
fixed-length tether the first search (A = 0) finds the peak; with its location held,
eq (30) is a scalar equation in A, whose fixed point costs one evaluation of eq (29)
a step (``_held_peak_area``). The global search at that area (the flyby summary's own,
which the result needs anyway) then confirms A = F T_max / sigma to the tolerance, or
gives the peak's new location to hold (another peak overtook it): usually two global
searches where the plain iteration ran six. The result is the plain iteration's fixed
point, to the same tolerance (benchmarks/check_extrema_accuracy.py compares both with an
independent reference).
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, replace

import numpy as np
from numba import njit

from . import dop853, errors, extrema, kernels as K, schema
from .flyby import (EXTREMUM_XTOL, DEFAULT_TOLERANCE, MAX_STEPS, Flyby, FlybySummary, IntegrationError, Solution,
                    solve, solve_args, summarize)
from .system import Material, diameter_from_area

SIZING_TOLERANCE = 1e-7
MAX_ITERATIONS = 100
HELD_PEAK_STEPS = 200
HELD_PEAK_RTOL = 4e-16   # the held-peak fixed point: A changes by less than about 2 ulps


@dataclass(frozen=True)
class SizingResult:
    diameter: float          # m
    area: float              # m^2
    tether_mass: float       # kg
    iterations: int
    converged: bool
    e2_min: float
    f_at_e2_min: float       # rad
    tension_max: float       # N
    f_at_tension_max: float  # rad
    tension_min: float       # N
    rhs_evaluations: int
    wall_s: float
    flyby: Flyby             # the flyby with the sized tether mass
    solution: Solution


@njit(cache=True, error_model="numpy")
def _area_for(safety_factor, strength, tension):
    """Eq (30), as Material.area_for writes it (the same operations, so the same bits)."""
    return safety_factor * tension / strength


@njit(cache=True, error_model="numpy")
def _held_peak_area(area, fpeak, ts, ys, Fs, p, density, length, safety_factor, strength):
    """The fixed point of eq (30), A = F T(f, A) / sigma_ut, with eq (29) taken at f = fpeak whatever
    the mass: the plain iteration from ``area``, on the peak's mass-free geometry read once, until A
    changes by less than a few ulps (each step is one evaluation of eq 29)."""
    y = np.empty(ys.shape[1])
    dop853.state_at(fpeak, ts, ys, Fs, y)
    R, cc, omega2 = K.libration_geometry(fpeak, y, p)
    for _ in range(HELD_PEAK_STEPS):
        K.set_tether_mass(p, density * area * length)
        r1, _ = K.end_mass_distances(p, y[4])
        new_area = _area_for(safety_factor, strength, K.tension_cm_from(R, r1, cc, omega2, p))
        if new_area <= 0.0 or abs(new_area - area) <= HELD_PEAK_RTOL * new_area:
            return new_area
        area = new_area
    return area


@njit(cache=True, error_model="numpy")
def rigid_sizing(ts, ys, Fs, have, p, nf, nl, fs, states, density, length, safety_factor, strength,
                 tolerance, max_iterations, fb_limit, xtol, safety):
    """The fixed-length iteration of ``size_tether`` on one trajectory, compiled end to end.

    p is the solution's parameter vector (the tether mass goes into it). Every iteration is a global
    search of T_max up to fb_limit (core/extrema.py); between two, the area goes to the fixed point of
    eq (30) with the last peak's location held (``_held_peak_area``), and the iteration ends when the
    global search at that area confirms A = F T_max / sigma to ``tolerance``. At the final mass the
    global search is the flyby summary's. Returns (area, iterations (global searches), converged,
    summary done, e2, f_e2, e1, tmax, f_tmax, tmin, f_tmin, spent).
    """
    fa = ts[0]
    fb_end = ts[ts.shape[0] - 1]
    geometry = extrema.tension_geometry(fs, states, p)   # eq (29)'s mass-free part at every sample
    tf = extrema.TENSION_AT_CM
    q = K.Q_TENSION_CM
    K.set_tether_mass(p, 0.0)
    xs, vs, spent = extrema.tension_samples(fa, fb_limit, ts, ys, Fs, have, p, nf, nl, fs, states, geometry)
    tmax, fmax, s2, _ = extrema.search_of(tf, q, 1.0, xs, vs, ts, ys, Fs, have, p, nf, nl, xtol, safety)
    spent += s2
    iterations = 1
    converged = False
    summary = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0)
    summarised = False
    area = _area_for(safety_factor, strength, tmax)
    while area > 0.0 and iterations < max_iterations:
        area = _held_peak_area(area, fmax, ts, ys, Fs, p, density, length, safety_factor, strength)
        if area <= 0.0:
            break
        iterations += 1
        K.set_tether_mass(p, density * area * length)
        xs, vs, sp = extrema.tension_samples(fa, fb_end, ts, ys, Fs, have, p, nf, nl, fs, states, geometry)
        summary = extrema.summary_given_tension(xs, vs, sp, ts, ys, Fs, have, p, nf, nl, xtol, fs, states, safety)
        summarised = True
        spent += summary[7]
        if fb_limit >= fb_end:
            t_check = summary[3]
            fmax = summary[4]
        else:
            xs, vs, sp = extrema.tension_samples(fa, fb_limit, ts, ys, Fs, have, p, nf, nl, fs, states, geometry)
            t_check, fmax, s2, _ = extrema.search_of(tf, q, 1.0, xs, vs, ts, ys, Fs, have, p, nf, nl, xtol, safety)
            spent += sp + s2
        check = _area_for(safety_factor, strength, t_check)
        if check > 0.0 and abs(check - area) / check < tolerance:
            converged = True
            break
        summarised = False   # the peak moved (or another overtook it): hold the new one
        area = check
    return (area, iterations, converged, summarised) + summary


@njit(cache=True, error_model="numpy")
def rigid_sizing_summary(ts, ys, Fs, have, p, nf, nl, fs, states, density, length, safety_factor, strength,
                         tolerance, max_iterations, fb_limit, xtol, safety):
    """``rigid_sizing`` and the flyby summary at the sized mass, whatever the iteration ended with:
    (area, iterations, converged, e2, f_e2, e1, tmax, f_tmax, tmin, f_tmin, spent)."""
    r = rigid_sizing(ts, ys, Fs, have, p, nf, nl, fs, states, density, length, safety_factor, strength,
                     tolerance, max_iterations, fb_limit, xtol, safety)
    area = r[0]
    if r[3]:
        return (area, r[1], r[2]) + r[4:]
    K.set_tether_mass(p, density * max(area, 0.0) * length)
    summary = extrema.flyby_summary(ts, ys, Fs, have, p, nf, nl, xtol, fs, states, safety)
    return (area, r[1], r[2]) + summary[:7] + (r[11] + summary[7],)


@njit(cache=True, error_model="numpy")
def size_rigid(fun, f0, f1, y0, p, nf, nl, rtol, atol, max_steps, samples_per_step, density, length,
               safety_factor, strength, tolerance, max_iterations, f_limit, xtol, safety):
    """A fixed-length sizing end to end in one compiled call: the integration with dense output
    (``dop853.integrate_dense``), the dense samples (``extrema.build_samples``) and
    ``rigid_sizing_summary`` on them, T_max up to min(f_limit, the end).

    Returns (status, ts, ys, Fs, nfev, fs, states, sizing): ``sizing`` is rigid_sizing_summary's
    tuple, zeros when the integration failed (status != STATUS_OK)."""
    ts, ys, Fs, nfev, status, _ = dop853.integrate_dense(fun, f0, f1, y0, p, nf, nl, rtol, atol, 0.0, max_steps)
    have = np.ones(max(ts.shape[0] - 1, 0), np.int8)
    fs, states, spent = extrema.build_samples(ts, ys, Fs, have, p, nf, nl, samples_per_step)
    if status != dop853.STATUS_OK or ts.shape[0] < 2:
        return status, ts, ys, Fs, nfev, fs, states, (0.0, 0, False, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, spent)
    fb = min(f_limit, ts[ts.shape[0] - 1])
    r = rigid_sizing_summary(ts, ys, Fs, have, p, nf, nl, fs, states, density, length, safety_factor, strength,
                             tolerance, max_iterations, fb, xtol, safety)
    return status, ts, ys, Fs, nfev, fs, states, r[:10] + (r[10] + spent,)


@njit(cache=True, error_model="numpy", nogil=True)   # nogil: the search runs rows in threads (analysis/search.py)
def size_rigid_row(fun, f0, f1, y0s, p0, nf, nl, rtol, atol, max_steps, samples_per_step, density, length,
                   safety_factor, strength, tolerance, max_iterations, f_limit, xtol, safety, body):
    """``size_rigid`` for every initial state y0s[i] of one flyby (p0: its parameters with no tether
    mass), and the osculating elements of ``body`` at the minimum of e2 (kernels.orbital_elements
    order): what a search grid keeps of each sizing, without a Python round trip per point.

    Returns (status, area, iterations, converged, e2, f_e2, tmax, tmin, elements), one row per point."""
    n = y0s.shape[0]
    status = np.zeros(n, np.int64)
    out = np.zeros((n, 7))
    iterations = np.zeros(n, np.int64)
    converged = np.zeros(n, np.bool_)
    elements = np.zeros((n, 7))
    y = np.empty(y0s.shape[1])
    pos = np.empty(3)
    vel = np.empty(3)
    for i in range(n):
        p = p0.copy()
        st, ts, ys, Fs, _, _, _, r = size_rigid(fun, f0, f1, y0s[i], p, nf, nl, rtol, atol, max_steps,
                                                samples_per_step, density, length, safety_factor, strength,
                                                tolerance, max_iterations, f_limit, xtol, safety)
        status[i] = st
        if st != dop853.STATUS_OK or ts.shape[0] < 2:
            continue
        area, iterations[i], converged[i], e2, fe, _, tmax, _, tmin = r[:9]
        out[i, 0] = area
        out[i, 1] = e2
        out[i, 2] = fe
        out[i, 3] = tmax
        out[i, 4] = tmin
        dop853.state_at(fe, ts, ys, Fs, y)
        K.body_state(fe, y, p, body, pos, vel)
        K.orbital_elements(pos, vel, K.gravitational_parameter(p), elements[i])
    return status, out, iterations, converged, elements


def size_row(flyby: Flyby, thetas, material: Material, rtol: float = DEFAULT_TOLERANCE,
             atol: float = DEFAULT_TOLERANCE, body: int = K.BODY_PAYLOAD) -> dict:
    """``size_tether`` (compiled) of ``flyby`` started at each in-plane angle of ``thetas`` (rad), the
    rest of its initial state as it is: {area, tether_mass, diameter, iterations, converged, e2_min,
    f_at_e2_min, tension_max, tension_min, elements (at min e2, of ``body``)} as arrays. Fixed-length
    tethers only; the same operations as size_tether point by point, so the same bits."""
    if flyby.control.varies_length:
        raise errors.InputError("length_mode", flyby.control.mode, "0 (rigid) for a sizing row")
    sized = flyby.with_system(flyby.system.with_tether_mass(0.0))
    solve_args(sized, "compiled", rtol, atol)
    p = sized.params()
    nf, nl = sized.nodes()
    y0 = sized.initial_state()
    y0s = np.repeat(y0[None, :], len(thetas), axis=0)
    y0s[:, 0] = [errors.finite("theta0_rad", float(t)) for t in thetas]   # state component 0: theta
    length = sized.system.length
    status, out, iterations, converged, elements = size_rigid_row(
        K.rhs_for(p), sized.f_start, sized.f_end, y0s, p, nf, nl, float(rtol), float(atol), MAX_STEPS,
        extrema.SAMPLES_PER_STEP, material.density, length, material.safety_factor, material.strength,
        SIZING_TOLERANCE, MAX_ITERATIONS, math.inf, EXTREMUM_XTOL, extrema.BOUND_SAFETY, body)
    for i in np.flatnonzero(status != dop853.STATUS_OK):
        solve(sized.with_initial(replace(sized.initial, theta=float(thetas[i]))), "compiled", rtol, atol,
              params=p.copy())   # raises the integrator's own error
        raise IntegrationError(f"compiled DOP853 failed at theta0 = {thetas[i]:g} rad (status {status[i]})")
    area = out[:, 0]
    mass = np.array([material.density * max(a, 0.0) * length for a in area.tolist()])
    return {"area": area, "tether_mass": mass,
            "diameter": np.array([diameter_from_area(max(a, 0.0)) for a in area.tolist()]),
            "iterations": iterations, "converged": converged, "e2_min": out[:, 1], "f_at_e2_min": out[:, 2],
            "tension_max": out[:, 3], "tension_min": out[:, 4], "elements": elements}


def _size_rigid(flyby: Flyby, p, material: Material, integrator: str, rtol, atol, tolerance, f_limit):
    """The fixed-length sizing of ``flyby`` (tether mass 0 in ``p``): (Solution, rigid_sizing_summary's
    tuple). The compiled integrator does it all in one call (size_rigid); another integrator's
    solution goes through the same compiled iteration."""
    f_lim = math.inf if f_limit is None else float(f_limit)
    args = (EXTREMUM_XTOL, extrema.BOUND_SAFETY)
    if integrator != "compiled":
        sol = solve(flyby, integrator, rtol, atol, params=p)
        fs, states = sol.dense_samples()
        return sol, rigid_sizing_summary(
            sol.ts, sol.ys, sol.Fs, sol.have, sol.p, sol.node_f, sol.node_lambda, fs, states, material.density,
            flyby.system.length, material.safety_factor, material.strength, tolerance, MAX_ITERATIONS,
            min(f_lim, sol.f_end), *args)
    t0 = time.perf_counter()
    solve_args(flyby, integrator, rtol, atol)   # the same checks as solve
    nf, nl = flyby.nodes()
    status, ts, ys, Fs, nfev, fs, states, r = size_rigid(
        K.rhs_for(p), flyby.f_start, flyby.f_end, flyby.initial_state(), p, nf, nl, float(rtol), float(atol),
        MAX_STEPS, extrema.SAMPLES_PER_STEP, material.density, flyby.system.length, material.safety_factor,
        material.strength, tolerance, MAX_ITERATIONS, f_lim, *args)
    if status != dop853.STATUS_OK or len(ts) < 2:
        solve(flyby, integrator, rtol, atol, params=p)   # raises the integrator's own error
        raise IntegrationError(f"compiled DOP853 stopped at f = {ts[-1]:.6g} rad (status {status})")
    sol = Solution(ts, ys, Fs, np.ones(len(ts) - 1, dtype=np.int8), p, nf, nl, int(nfev),
                   time.perf_counter() - t0, integrator, flyby, samples=(fs, states))
    return sol, r


def size_tether(flyby: Flyby, material: Material, integrator: str = "compiled",
                rtol: float = DEFAULT_TOLERANCE, atol: float = DEFAULT_TOLERANCE,
                tolerance: float = SIZING_TOLERANCE, f_limit: float | None = None) -> SizingResult:
    """Size the tether of ``flyby`` for ``material``.

    ``f_limit`` restricts T_max to f <= f_limit (a controlled manoeuvre is sized
    up to its release point); the default is the whole flyby.
    """
    schema.ARGUMENTS["sizing_tolerance"].within(tolerance)
    t0 = time.perf_counter()
    length = flyby.system.length
    area = 0.0
    # the flyby with no tether mass (a dataclass copy only when it has one: the copies cost as much as a search)
    sized = flyby if flyby.system.tether_mass == 0.0 else flyby.with_system(flyby.system.with_tether_mass(0.0))
    p = sized.params()
    sol = None
    iterations = 0
    converged = False
    rigid = not flyby.control.varies_length
    summary = None
    if rigid:
        # one trajectory serves every iteration: the whole iteration in one compiled call
        sol, (area, iterations, converged, e2, fe, e1, tmax, fmax, tmin, fmin, spent) = _size_rigid(
            sized, p, material, integrator, rtol, atol, tolerance, f_limit)
        sol.dense_evaluations += int(spent)
        summary = FlybySummary(float(e2), float(fe), float(e1), float(tmax), float(fmax), float(tmin),
                               float(fmin), sol.rhs_evaluations, len(sol.ts) - 1, 0.0)
        p = sol.p
    while not rigid and iterations < MAX_ITERATIONS:
        # a varying length: the mass enters the dynamics, so every iteration re-integrates
        iterations += 1
        K.set_tether_mass(p, material.density * area * length)
        sol = solve(sized, integrator, rtol, atol, params=p.copy())
        tmax, _ = sol.extremum(K.Q_TENSION_CM, +1.0, fb=f_limit)
        new_area = material.area_for(tmax)
        if new_area <= 0.0:
            area = new_area
            break
        change = abs(new_area - area) / new_area
        area = new_area
        if change >= tolerance:
            continue
        mass = material.density * area * length
        K.set_tether_mass(p, mass)
        sol = solve(sized.with_system(sized.system.with_tether_mass(mass)), integrator, rtol, atol,
                    params=p.copy())
        summary = summarize(sol)
        converged = True
        break
    if not math.isfinite(area):
        # eq (30) has no fixed point: a uniform tether's own spin load, rho A omega^2 r1^2 / 2, grows
        # with A as fast as its strength sigma A / F once omega r1 reaches sqrt(2 sigma / (F rho)), so A
        # grows without bound (the iteration overflows); named by the spin, what a user would lower
        raise errors.InputError("theta_rate0_rad_s", flyby.initial.theta_rate,
                                "a spin a finite tether holds at this length: eq (30) diverges, the tether's own "
                                "spin load outgrowing its strength")
    mass = material.density * max(area, 0.0) * length
    sized = sized.with_system(sized.system.with_tether_mass(mass))
    if summary is None:
        K.set_tether_mass(p, mass)
        sol = solve(sized, integrator, rtol, atol, params=p.copy())
        summary = summarize(sol)
    sol.flyby = sized
    return SizingResult(diameter_from_area(max(area, 0.0)), area, mass, iterations, converged,
                        summary.e2_min, summary.f_at_e2_min, summary.tension_max,
                        summary.f_at_tension_max, summary.tension_min, sol.rhs_evaluations,
                        time.perf_counter() - t0, sized, sol)
