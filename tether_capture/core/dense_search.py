"""The global extremum of a Python callable over a dense solution's steps.

The rule of core/extrema.py (which works on the flyby's compiled quantities), for any continuous
fun(t): the exact-gravity, elastic and lumped models' quantities are searched with it.
"""
from __future__ import annotations

import numpy as np

from .extrema import BOUND_SAFETY, interval_bounds

SAMPLES_PER_STEP = 8


def dense_extremum(fun, ts, sign: float, samples_per_step: int = SAMPLES_PER_STEP):
    """Global (value, t) of the max (sign=+1) or min (-1) of a continuous fun(t) over [ts[0], ts[-1]].

    The rule of core/extrema.py, for a Python callable: samples inside every
    accepted step, a curvature bound on every sub-interval, and a Brent
    refinement of every sub-interval whose bound can beat the best value found
    (refining only around the best few samples misses peaks inside wide steps).
    """
    from scipy.optimize import minimize_scalar

    grid = np.concatenate([np.linspace(ts[k], ts[k + 1], samples_per_step, endpoint=False)
                           for k in range(len(ts) - 1)] + [ts[-1:]])
    vals = np.array([sign * fun(t) for t in grid])
    k_best = int(np.argmax(vals))
    best_v, best_t = float(vals[k_best]), float(grid[k_best])
    if len(grid) < 2:
        return sign * best_v, best_t
    bounds = interval_bounds(grid, vals, BOUND_SAFETY)
    # the sub-intervals next to the best sample first, so that most others are pruned
    order = sorted(range(len(bounds)), key=lambda j: (abs(j - k_best) > 1, -bounds[j]))
    for j in order:
        if not bounds[j] > best_v:
            continue
        lo, hi = grid[j], grid[j + 1]
        r = minimize_scalar(lambda x: -sign * fun(x), bounds=(lo, hi), method="bounded",
                            options={"xatol": 1e-12 * max(1.0, abs(hi))})
        if -r.fun > best_v:
            best_v, best_t = float(-r.fun), float(r.x)
    return sign * best_v, best_t
