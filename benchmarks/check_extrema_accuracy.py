"""Accuracy of the flyby summary and the sizing against an independent reference.

On the 140 random flybys of bench_core.py (all planets, 80-160 km, theta0 0-360 deg, rates
0-0.5 deg/s) this compares what core/extrema.py and core/sizing.py report with a reference
that shares nothing with them but the dense output being searched and eqs (20), (29):

- every quantity at 100,001 equally spaced points of the dense output (a brute force over
  the integrator's own interpolant), then every local extremum of those points that comes
  within 1e-6 (relative) of the best refined by a golden-section search in plain Python,
  on the two grid intervals around it, to 1e-13 rad;
- eq (29) is a difference of large terms: near a peak its rounding noise reaches 1e-12 of
  the value when the peak tension is small, and a search's best evaluation sits on that
  noise. So the reference value is also taken smooth: a least-squares parabola through
  401 evaluations over +-2e-8 rad around the golden search's point, at its vertex (the
  scatter about it is the noise, reported);
- the sizing: the plain fixed-point iteration of eqs (30)-(31), A = F Tmax(A) / sigma, on
  the reference Tmax, until A changes by less than 1e-14 (relative).

Prints the largest relative differences (the summary's min e2, Tmax and Tmin, the sized
tether mass) and how many results lie on the unsafe side (Tmax below the smooth reference,
e2 above it) by more than three times the noise. Run:
.venv/bin/python benchmarks/check_extrema_accuracy.py [N]
"""
from __future__ import annotations

import math
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import numpy as np  # noqa: E402
from numba import njit  # noqa: E402

from bench_core import random_flybys  # noqa: E402
from tether_capture.core import dop853, kernels as K  # noqa: E402

GRID = 100_001
NEAR = 1e-6
GOLDEN_XTOL = 1e-13
INVPHI = (math.sqrt(5.0) - 1.0) / 2.0


@njit(cache=False)
def _grid_values(q, ts, ys, Fs, p, nf, nl, n_points):
    out = np.empty(n_points)
    fs = np.empty(n_points)
    y = np.empty(ys.shape[1])
    span = ts[-1] - ts[0]
    for i in range(n_points):
        f = ts[0] + span * i / (n_points - 1) if i < n_points - 1 else ts[-1]
        dop853.state_at(f, ts, ys, Fs, y)
        fs[i] = f
        out[i] = K.quantity(q, f, y, p, nf, nl)
    return fs, out


@njit(cache=False)
def _point(q, f, ts, ys, Fs, p, nf, nl):
    y = np.empty(ys.shape[1])
    dop853.state_at(f, ts, ys, Fs, y)
    return K.quantity(q, f, y, p, nf, nl)


def golden_max(g, a, b, xtol=GOLDEN_XTOL):
    """(max of g, where) on [a, b] by golden-section search (g unimodal there), the ends included."""
    lo, hi = a, b
    c = hi - INVPHI * (hi - lo)
    d = lo + INVPHI * (hi - lo)
    gc, gd = g(c), g(d)
    while hi - lo > xtol:
        if gc > gd:
            hi, d, gd = d, c, gc
            c = hi - INVPHI * (hi - lo)
            gc = g(c)
        else:
            lo, c, gc = c, d, gd
            d = lo + INVPHI * (hi - lo)
            gd = g(d)
    return max((gc, c), (gd, d), (g(a), a), (g(b), b))


def reference_extremum(sol, q, sign):
    """(value, f) of the global max of sign * q: the grid, then a golden search at every near-best local max."""
    args = (sol.ts, sol.ys, sol.Fs, sol.p, sol.node_f, sol.node_lambda)
    fs, v = _grid_values(q, *args, GRID)
    sv = sign * v
    i = int(np.argmax(sv))
    out = (sv[i], fs[i])
    cut = sv[i] - NEAR * abs(sv[i])
    interior = np.flatnonzero((sv[1:-1] >= sv[:-2]) & (sv[1:-1] >= sv[2:]) & (sv[1:-1] >= cut)) + 1
    for i in interior:
        out = max(out, golden_max(lambda f: sign * _point(q, f, *args), fs[i - 1], fs[i + 1]))
    return sign * out[0], out[1]


def smooth_extremum(sol, q, sign, f):
    """(value, noise rms): the parabola fitted to q at 401 points over +-2e-8 rad around f (within the span),
    at its vertex (at the nearer end of the fit's points when the vertex lies outside them)."""
    args = (sol.ts, sol.ys, sol.Fs, sol.p, sol.node_f, sol.node_lambda)
    x = np.clip(f + np.linspace(-2e-8, 2e-8, 401), sol.f_start, sol.f_end) - f
    v = np.array([_point(q, f + dx, *args) for dx in x])
    c = np.polyfit(x, v, 2)
    top = -c[1] / (2.0 * c[0]) if sign * c[0] < 0.0 else x[np.argmax(sign * np.polyval(c, x))]
    top = min(max(top, x.min()), x.max())
    return float(np.polyval(c, top)), float(np.std(v - np.polyval(c, x)))


def reference_sizing(sol, material, length):
    """Plain fixed-point iteration of eqs (30)-(31) on the reference Tmax: the tether mass."""
    area = 0.0
    for _ in range(200):
        K.set_tether_mass(sol.p, material.density * area * length)
        new = material.area_for(reference_extremum(sol, K.Q_TENSION_CM, 1.0)[0])
        change = abs(new - area) / new
        area = new
        if change < 1e-14:
            break
    return material.density * area * length


def main():
    from tether_capture import data
    from tether_capture.core import size_tether, solve, summarize

    n = int(sys.argv[1]) if len(sys.argv) > 1 else 140
    mat = data.paper_system().material
    worst = {}
    unsafe = 0

    def compare(name, got, sol, q, sign, scale=None):
        nonlocal unsafe
        value, f = reference_extremum(sol, q, sign)
        smooth, noise = smooth_extremum(sol, q, sign, f)
        scale = abs(value) if scale is None else abs(scale)
        w = worst.setdefault(name, [0.0, 0.0, 0.0])
        w[0] = max(w[0], abs(got - value) / scale)
        w[1] = max(w[1], abs(got - smooth) / scale)
        w[2] = max(w[2], noise / scale)
        unsafe += sign * (smooth - got) > 3.0 * noise + 1e-16 * scale
        return value

    for fb in random_flybys(140)[:n]:
        sol = solve(fb)
        s = summarize(sol)
        compare("e2_min", s.e2_min, sol, K.Q_PAYLOAD_ECC, -1.0)
        tmax = compare("tension_max", s.tension_max, sol, K.Q_TENSION_CM, 1.0)
        compare("tension_min (relative to Tmax)", s.tension_min, sol, K.Q_TENSION_CM, -1.0, tmax)
        r = size_tether(fb, mat)
        ref = solve(fb)
        mass = reference_sizing(ref, mat, fb.system.length)
        w = worst.setdefault("sized tether mass", [0.0, 0.0, 0.0])
        w[0] = max(w[0], abs(r.tether_mass - mass) / mass)
        K.set_tether_mass(ref.p, r.tether_mass)   # the summary at the sized mass
        compare("e2_min at the sized mass", r.e2_min, ref, K.Q_PAYLOAD_ECC, -1.0)
        compare("tension_max at the sized mass", r.tension_max, ref, K.Q_TENSION_CM, 1.0)
    print(f"{n} random flybys against the independent reference (grid {GRID} + golden search to {GOLDEN_XTOL:g} rad); "
          "largest relative differences:")
    print(f"  {'':32s} {'vs golden':>10s} {'vs smooth':>10s} {'noise rms':>10s}")
    for name, (g, sm, noise) in worst.items():
        print(f"  {name:32s} {g:10.2e} {sm:10.2e} {noise:10.2e}")
    print(f"  on the unsafe side (Tmax low, e2 high) of the smooth reference by more than 3 noise rms: "
          f"{unsafe} of {5 * n}")

if __name__ == "__main__":
    main()
