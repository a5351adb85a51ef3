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

from . import dop853, errors, extrema, kernels as K, schema
from .flyby import (EXTREMUM_XTOL, DEFAULT_TOLERANCE, MAX_STEPS, Flyby, FlybySummary, IntegrationError, Solution,
                    solve, solve_args, summarize)
from .sizing_compiled import (HELD_PEAK_RTOL, HELD_PEAK_STEPS, _area_for, _held_peak_area,  # noqa: F401
                              rigid_sizing, rigid_sizing_summary, size_rigid, size_rigid_row)
from .system import Material, diameter_from_area

SIZING_TOLERANCE = 1e-7
MAX_ITERATIONS = 100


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


def iterate_area(peak_tension, material: Material, area: float = 0.0, tolerance: float = SIZING_TOLERANCE,
                 max_iterations: int = MAX_ITERATIONS):
    """Eqs (30)-(31), the one sizing iteration of every model that re-integrates to size:
    A <- F T_max(A) / sigma_ut from ``area`` until the relative change is below ``tolerance``,
    ``peak_tension(A)`` the model's peak tension (N) with the cross-section A. Returns (A,
    iterations, converged); it stops at a non-positive A (a tether that carries nothing). The
    fixed-length tether's compiled iteration (``rigid_sizing``) is its compiled entry: one
    trajectory serves every A there, and the peak's location is held between global searches
    (core/sizing_compiled.py)."""
    converged = False
    it = 0
    for it in range(1, max_iterations + 1):
        new_area = material.area_for(peak_tension(area))
        if new_area <= 0.0:
            area = new_area
            break
        change = abs(new_area - area) / new_area
        area = new_area
        if change < tolerance:
            converged = True
            break
    return area, it, converged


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
    # the flyby with no tether mass (a dataclass copy only when it has one: the copies cost as much as a search)
    sized = flyby if flyby.system.tether_mass == 0.0 else flyby.with_tether_mass(0.0)
    p = sized.params()
    sol = None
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
    else:
        # a varying length: the mass enters the dynamics, so every iteration re-integrates
        def peak_tension(a):
            K.set_tether_mass(p, material.density * a * length)
            return solve(sized, integrator, rtol, atol, params=p.copy()).extremum(K.Q_TENSION_CM, +1.0, fb=f_limit)[0]

        area, iterations, converged = iterate_area(peak_tension, material, 0.0, tolerance, MAX_ITERATIONS)
    if not math.isfinite(area):
        # eq (30) has no fixed point: a uniform tether's own spin load, rho A omega^2 r1^2 / 2, grows
        # with A as fast as its strength sigma A / F once omega r1 reaches sqrt(2 sigma / (F rho)), so A
        # grows without bound (the iteration overflows); named by the spin, what a user would lower
        raise errors.InputError("theta_rate0_rad_s", flyby.initial.theta_rate,
                                "a spin a finite tether holds at this length: eq (30) diverges, the tether's own "
                                "spin load outgrowing its strength")
    mass = material.density * max(area, 0.0) * length
    sized = sized.with_tether_mass(mass)
    if summary is None:
        K.set_tether_mass(p, mass)
        sol = solve(sized, integrator, rtol, atol, params=p.copy())
        summary = summarize(sol)
    sol.flyby = sized
    return SizingResult(diameter_from_area(max(area, 0.0)), area, mass, iterations, converged,
                        summary.e2_min, summary.f_at_e2_min, summary.tension_max,
                        summary.f_at_tension_max, summary.tension_min, sol.rhs_evaluations,
                        time.perf_counter() - t0, sized, sol)
