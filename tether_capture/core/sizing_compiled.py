"""The fixed-length tether's sizing, compiled end to end: the compiled entry of eqs (30)-(31).

One trajectory serves every cross-section A on a fixed-length tether (its libration does not
depend on the tether mass), so the iteration runs on one dense solution (core/sizing.py's
module docstring: the held peak and the global search that confirms it). ``size_rigid``
integrates with the compiled DOP853 and sizes in one call; ``size_rigid_row`` does it for every
start angle of a search row. This module imports only the compiled layers below it (the
integrator, the extremum search, the kernels), so that its compiled code does not follow the
Python-level modules (the solver seam, the flyby) in numba's cache (core/_numba_cache.py).
"""
from __future__ import annotations

import numpy as np
from numba import njit

from . import dop853, extrema, kernels as K

HELD_PEAK_STEPS = 200
HELD_PEAK_RTOL = 4e-16   # the held-peak fixed point: A changes by less than about 2 ulps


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
