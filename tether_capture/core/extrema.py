"""Global extrema of a scalar along the continuous (dense-output) solution.

Sizing (eq 30) needs the *global* maximum of eq (29) over the flyby and capture
the global minimum of e2: a peak that lies inside a wide integrator step can
exceed every step point (a DOP853 step spans several degrees of true anomaly),
so looking at the step points and refining next to the best one misses it, and
the tether comes out too light.

The search here examines every step:

1. ``build_samples`` evaluates the dense output of every step at
   ``SAMPLES_PER_STEP`` equal sub-intervals (once per solution; the states do
   not depend on which scalar is searched).
2. ``global_extremum`` evaluates the scalar at every sample and bounds each
   sub-interval from above: with |q''| <= C on [a, b], q lies below the chord
   plus C (t - a)(b - t) / 2, and the bound is that envelope's maximum (at most
   max(q(a), q(b)) + C (b - a)^2 / 8; no more than the higher end on a steep
   chord). C is taken as ``BOUND_SAFETY`` times the largest second divided
   difference of the samples around the sub-interval.
3. Every sub-interval whose bound can beat the best value found so far is
   refined by Brent's method on the dense output (the sub-intervals next to the
   best sample first, so that the rest are mostly pruned). Next to a local
   maximum of the samples the refinement brackets it by its two neighbours and
   starts warm (its first step the vertex of the parabola through the three),
   stopping once the parabola promises less than ``VALUE_RTOL`` of the value
   more, or at ``xtol``; elsewhere it runs cold on the sub-interval alone.

The scalar ``q`` is one of the ``kernels.Q_*`` quantities, or ``Q_STATE + j``
for component j of the state itself (``Q_THETA``: the in-plane libration).
Both integration paths feed the same search (scipy's interpolants share the
coefficient layout of the compiled ones).

Everything here is compiled with ``error_model="numpy"``, as the integrator is: a division
by zero gives inf or nan instead of raising. Python's model checks every division, and
each check is a branch to a raise. Across those branches numba keeps the reference count
of every array view handed to an inlined evaluation (an atomic call each), at every
sample. The arithmetic is the same, so the results are the same bits. A flyby's samples
of e2 and eq (29) took 35 us with the checks and take 15 us without.
"""
from __future__ import annotations

import numpy as np
from numba import njit

from . import kernels as K
from .dop853 import dense_eval, state_at
from .jitarg import CompiledFunction, call_quantity
from .kernels import Q_MAIN_ECC, Q_PAYLOAD_ECC, Q_TENSION_CM, quantity

SAMPLES_PER_STEP = 4     # sub-intervals of every integrator step
BOUND_SAFETY = 3.0       # factor on the curvature estimated from the samples
Q_STATE = 100            # q >= Q_STATE: the state component q - Q_STATE
Q_THETA = Q_STATE + 0    # in-plane libration angle (rad)
Q_PHI = Q_STATE + 2      # out-of-plane libration angle (rad)

GOLDEN = 0.3819660112501051
SQRT_EPS = 1.4901161193847656e-08
VALUE_RTOL = 1e-15     # a refinement stops once the parabola promises less than this (relative) more


@njit(cache=True, error_model="numpy", inline="always")
def value(q, f, y, p, nf, nl):
    """The scalar q at (f, y): a kernels quantity or a state component."""
    if q >= Q_STATE:
        return y[q - Q_STATE]
    return quantity(q, f, y, p, nf, nl)


# The searches below evaluate their scalar through a CompiledFunction ``qf`` with value's
# signature (core/jitarg.py), passed in: the search is specialised to it. ``value`` dispatches on
# q to functions it does not inline, and a call in a branch makes numba keep reference counts on
# every array at every evaluation (as kernels.rhs_rigid explains); so the general dispatch (VALUE)
# is itself called (``value_called``), and the quantities the flyby summary and the sizing search
# (min e2, eq 29) have call-free evaluations: ``quantity`` with q fixed, every callee inlined.
# ``evaluator(q)`` picks one. Each is compiled once, as a function of its own (numba types its
# body once, not again at each of the searches' call sites: about a third of the summary's
# compile), and called from the search loops, which are compiled without reference counting.
# LLVM inlines eq (29)'s there (it is linked into the search's code); e2's is too large for its
# threshold and stays a call (numba's convention, each array spread over seven arguments): 8 %
# of the closed loop's searches, 2 % of the simulation, not worth a body inlined at every site.
@njit(cache=True, error_model="numpy", _nrt=False)
def payload_eccentricity(q, f, y, p, nf, nl):
    """``value(Q_PAYLOAD_ECC, ...)`` without the dispatch (the same operations)."""
    return K.body_eccentricity(f, y, p, K.BODY_PAYLOAD)


@njit(cache=True, error_model="numpy", _nrt=False)
def tension_at_cm(q, f, y, p, nf, nl):
    """``value(Q_TENSION_CM, ...)`` without the dispatch (the same operations)."""
    return K.tension_cm(f, y, p)


@njit(cache=True, error_model="numpy")
def value_called(q, f, y, p, nf, nl):
    """``value``, for the general dispatch: called from the searches, not inlined into them. The
    dispatch holds every quantity's code; inlined into each search and sampling loop it cost
    about 45 s of compiling, called it is compiled once."""
    return value(q, f, y, p, nf, nl)


VALUE = CompiledFunction(value_called)
PAYLOAD_ECCENTRICITY = CompiledFunction(payload_eccentricity)
TENSION_AT_CM = CompiledFunction(tension_at_cm)


def evaluator(q: int) -> CompiledFunction:
    """The evaluation of quantity q for the searches' ``qf``: call-free where there is one."""
    return {Q_PAYLOAD_ECC: PAYLOAD_ECCENTRICITY, Q_TENSION_CM: TENSION_AT_CM}.get(int(q), VALUE)


@njit(cache=True, error_model="numpy")
def build_samples(ts, ys, Fs, have, p, nf, nl, m):
    """States at m equal sub-intervals of every step: (fs, states, evaluations spent).

    fs[k*m + i] = ts[k] + i (ts[k+1] - ts[k]) / m; the step points themselves are
    taken as stored (no interpolation).
    """
    count = (ts.shape[0] - 1) * m + 1
    fs = np.empty(count)
    states = np.empty((count, ys.shape[1]))
    _fill_samples(ts, ys, Fs, m, fs, states)
    return fs, states, 0


# The loops over the samples and the refinements are compiled without numba's reference
# counting (NRT), as the integrator's step loop is (dop853._steps): they allocate nothing, and
# every array they touch belongs to their caller, which holds it for the whole call. With NRT,
# numba counts each array handed to an inlined evaluation (a row of states, p, the dense
# output) at every sample, in atomic calls: half of build_samples' time, for instance.
@njit(cache=True, error_model="numpy", _nrt=False)
def _fill_samples(ts, ys, Fs, m, fs, states):
    """``build_samples``' loop, into fs and states (n_steps * m + 1 rows, as it allocates them)."""
    n_steps = ts.shape[0] - 1
    n = ys.shape[1]
    count = fs.shape[0]
    for k in range(n_steps):
        f0 = ts[k]
        h = ts[k + 1] - f0
        fs[k * m] = f0
        for j in range(n):
            states[k * m, j] = ys[k, j]
        for i in range(1, m):
            f = f0 + h * i / m
            fs[k * m + i] = f
            dense_eval(Fs, k, f0, h, ys, f, states[k * m + i])
    fs[count - 1] = ts[n_steps]
    for j in range(n):
        states[count - 1, j] = ys[n_steps, j]


@njit(cache=True, error_model="numpy", _nrt=False)
def _brent_max(qf, q, sign, a, b, ts, ys, Fs, have, p, nf, nl, xtol, y):
    """Largest sign*q on [a, b] by Brent's method (scipy's fminbound), started cold at the golden
    point of [a, b]: (value, f, spent). y: scratch for the state."""
    x = a + GOLDEN * (b - a)
    state_at(x, ts, ys, Fs, y)
    fx = -sign * call_quantity(qf, q, x, y, p, nf, nl)
    return _brent_from(qf, q, sign, a, b, x, fx, x, fx, x, fx, 0.0, 0.0, ts, ys, Fs, p, nf, nl, xtol, y)


@njit(cache=True, error_model="numpy", _nrt=False)
def _bracketed_max(qf, q, sign, a, sa, x, sx, b, sb, ts, ys, Fs, have, p, nf, nl, xtol, y):
    """Largest sign*q on [a, b] given three of its samples, sign*q = sa, sx, sb at a < x < b with sx
    the largest: Brent's method started warm, its first step the vertex of the parabola through the
    three, and stopped once the parabola promises less than VALUE_RTOL (relative) more: the value at a
    maximum is second order in the abscissa's error. (value, f, spent). y: scratch for the state."""
    return _brent_from(qf, q, sign, a, b, x, -sx, a, -sa, b, -sb, b - a, VALUE_RTOL, ts, ys, Fs, p, nf, nl,
                       xtol, y)


# called, not inlined by numba (LLVM inlines it into its two callers): its body is typed once a
# quantity instead of once a caller
@njit(cache=True, error_model="numpy", _nrt=False)
def _brent_from(qf, q, sign, a, b, x, fx, w, fw, v, fv, e, vrtol, ts, ys, Fs, p, nf, nl, xtol, y):
    """Brent's minimisation of -sign*q on [a, b] (scipy's fminbound) from the best point x and the
    two before it (w, v) with their values (-sign*q there), e the last two steps (0 at a cold start);
    vrtol > 0 also stops once a parabolic step promises a decrease below vrtol |fx|."""
    d = e
    for _ in range(200):
        xm = 0.5 * (a + b)
        tol1 = SQRT_EPS * abs(x) + xtol / 3.0
        tol2 = 2.0 * tol1
        if abs(x - xm) <= tol2 - 0.5 * (b - a):
            break
        golden = True
        if abs(e) > tol1:
            r = (x - w) * (fx - fv)
            qq = (x - v) * (fx - fw)
            pp = (x - v) * qq - (x - w) * r
            qq = 2.0 * (qq - r)
            curvature = qq / ((x - w) * (x - v) * (w - v)) if vrtol > 0.0 and qq != 0.0 else 0.0
            if qq > 0.0:
                pp = -pp
            qq = abs(qq)
            r = e
            e = d
            if abs(pp) < abs(0.5 * qq * r) and pp > qq * (a - x) and pp < qq * (b - x):
                d = pp / qq
                if curvature > 0.0 and 0.5 * curvature * d * d <= vrtol * abs(fx):
                    break
                u = x + d
                if (u - a) < tol2 or (b - u) < tol2:
                    d = tol1 if xm >= x else -tol1
                golden = False
        if golden:
            e = (b - x) if x < xm else (a - x)
            d = GOLDEN * e
        u = x + (d if abs(d) >= tol1 else (tol1 if d > 0 else -tol1))
        state_at(u, ts, ys, Fs, y)
        fu = -sign * call_quantity(qf, q, u, y, p, nf, nl)
        if fu <= fx:
            if u >= x:
                a = x
            else:
                b = x
            v, fv = w, fw
            w, fw = x, fx
            x, fx = u, fu
        else:
            if u < x:
                a = u
            else:
                b = u
            if fu <= fw or w == x:
                v, fv = w, fw
                w, fw = u, fu
            elif fu <= fv or v == x or v == w:
                v, fv = u, fu
    return -fx, x, 0


@njit(cache=True, error_model="numpy", inline="always")
def _refine_sub_interval(qf, q, sign, j, xs, sv, done, ts, ys, Fs, have, p, nf, nl, xtol, y):
    """The largest sign*q on sub-interval j (samples sv = sign*q at xs), marked done. When its higher
    end k is a local maximum of the samples, the search brackets it by its neighbours and covers both
    sub-intervals next to it (k-1 and k) in one warm-started refinement; else it runs on j alone."""
    n = xs.shape[0]
    k = j if sv[j] >= sv[j + 1] else j + 1
    if 0 < k < n - 1 and sv[k] >= sv[k - 1] and sv[k] >= sv[k + 1]:
        done[k - 1] = True
        done[k] = True
        return _bracketed_max(qf, q, sign, xs[k - 1], sv[k - 1], xs[k], sv[k], xs[k + 1], sv[k + 1], ts, ys, Fs,
                              have, p, nf, nl, xtol, y)
    done[j] = True
    return _brent_max(qf, q, sign, xs[j], xs[j + 1], ts, ys, Fs, have, p, nf, nl, xtol, y)


@njit(cache=True, error_model="numpy")
def curvature_window(xs, vs):
    """Per sub-interval [xs[j], xs[j+1]]: the largest |second divided difference| of the samples at
    the points j-1 .. j+2 (those with both neighbours), what bounds q'' there. The same for -vs
    (every operation is odd in vs, and the absolute value is taken), so a max and a min search
    on the same samples share it."""
    n = xs.shape[0]
    window = np.empty(max(n - 1, 0))
    curv = np.zeros(n)
    if n >= 3:
        d0 = (vs[1] - vs[0]) / (xs[1] - xs[0])
        for i in range(1, n - 1):
            d1 = (vs[i + 1] - vs[i]) / (xs[i + 1] - xs[i])
            curv[i] = abs(2.0 * (d1 - d0) / (xs[i + 1] - xs[i - 1]))
            d0 = d1
    for j in range(n - 1):
        c = 0.0
        for i in range(max(j - 1, 1), min(j + 3, n - 1)):
            c = max(c, curv[i])
        window[j] = c
    return window


@njit(cache=True, error_model="numpy")
def bounds_from(xs, sv, window, safety):
    """Upper bound of the sampled function sv on each sub-interval, given ``curvature_window``: with
    |sv''| <= C = safety * window[j] on [a, b], sv lies below the chord plus C (t - a)(b - t) / 2 (their
    difference is convex and zero at both ends), and the bound is that envelope's maximum: the higher
    end when the chord's rise |sv(b) - sv(a)| is at least K = C (b - a)^2 / 2, else
    (sv(a) + sv(b)) / 2 + K / 4 + rise^2 / (4 K) (at most max(sv(a), sv(b)) + K / 4, equal when level)."""
    bounds = np.empty(window.shape[0])
    for j in range(window.shape[0]):
        dx = xs[j + 1] - xs[j]
        k = 0.5 * safety * window[j] * dx * dx
        rise = sv[j + 1] - sv[j]
        if abs(rise) >= k:
            bounds[j] = max(sv[j], sv[j + 1])
        else:
            bounds[j] = 0.5 * (sv[j] + sv[j + 1]) + 0.25 * k + rise * rise / (4.0 * k)
    return bounds


@njit(cache=True, error_model="numpy")
def interval_bounds(xs, vs, safety):
    """Upper bound of the sampled function on each sub-interval [xs[j], xs[j+1]]."""
    return bounds_from(xs, vs, curvature_window(xs, vs), safety)


@njit(cache=True, error_model="numpy")
def sample_values(q, fa, fb, ts, ys, Fs, have, p, nf, nl, fs, states):
    """q at fa, at every sample strictly inside (fa, fb) and at fb: (xs, vs, evaluations spent)."""
    if q == Q_PAYLOAD_ECC:
        return samples_of(PAYLOAD_ECCENTRICITY, q, fa, fb, ts, ys, Fs, have, p, nf, nl, fs, states)
    if q == Q_TENSION_CM:
        return samples_of(TENSION_AT_CM, q, fa, fb, ts, ys, Fs, have, p, nf, nl, fs, states)
    return samples_of(VALUE, q, fa, fb, ts, ys, Fs, have, p, nf, nl, fs, states)


@njit(cache=True, error_model="numpy")
def samples_of(qf, q, fa, fb, ts, ys, Fs, have, p, nf, nl, fs, states):
    """``sample_values`` with q evaluated by ``qf`` (``evaluator(q)``)."""
    i0, m, xs, vs = _span_ends(qf, q, fa, fb, ts, ys, Fs, p, nf, nl, fs)
    _fill_values(qf, q, i0, m, p, nf, nl, fs, states, xs, vs)
    return xs, vs, 0


@njit(cache=True, error_model="numpy", _nrt=False)
def _fill_values(qf, q, i0, m, p, nf, nl, fs, states, xs, vs):
    """``samples_of``' loop: q at the m samples from i0 into xs[1:], vs[1:]."""
    for i in range(m):
        f = fs[i0 + i]
        xs[i + 1] = f
        vs[i + 1] = call_quantity(qf, q, f, states[i0 + i], p, nf, nl)


@njit(cache=True, error_model="numpy", inline="always")
def _span_ends(qf, q, fa, fb, ts, ys, Fs, p, nf, nl, fs):
    """The samples strictly inside (fa, fb) (the first index and how many) and (xs, vs) for them and
    the two ends, with q at the ends (on the dense output) filled in."""
    i0 = np.searchsorted(fs, fa, side="right")
    i1 = np.searchsorted(fs, fb, side="left")
    m = max(i1 - i0, 0)
    xs = np.empty(m + 2)
    vs = np.empty(m + 2)
    y = np.empty(ys.shape[1])
    state_at(fa, ts, ys, Fs, y)
    xs[0] = fa
    vs[0] = call_quantity(qf, q, fa, y, p, nf, nl)
    state_at(fb, ts, ys, Fs, y)
    xs[m + 1] = fb
    vs[m + 1] = call_quantity(qf, q, fb, y, p, nf, nl)
    return i0, m, xs, vs


@njit(cache=True, error_model="numpy")
def search_samples(q, sign, xs, vs, ts, ys, Fs, have, p, nf, nl, xtol, safety):
    """The global max of sign*q given its samples (xs, vs = q there): refine what can beat the best.

    Returns (value of q, f where it is reached, evaluations spent, refinements run).
    """
    if q == Q_PAYLOAD_ECC:
        return search_of(PAYLOAD_ECCENTRICITY, q, sign, xs, vs, ts, ys, Fs, have, p, nf, nl, xtol, safety)
    if q == Q_TENSION_CM:
        return search_of(TENSION_AT_CM, q, sign, xs, vs, ts, ys, Fs, have, p, nf, nl, xtol, safety)
    return search_of(VALUE, q, sign, xs, vs, ts, ys, Fs, have, p, nf, nl, xtol, safety)


@njit(cache=True, error_model="numpy")
def search_of(qf, q, sign, xs, vs, ts, ys, Fs, have, p, nf, nl, xtol, safety):
    """``search_samples`` with q evaluated by ``qf`` (``evaluator(q)``)."""
    return search_bounded(qf, q, sign, xs, vs, curvature_window(xs, vs), ts, ys, Fs, have, p, nf, nl, xtol, safety)


@njit(cache=True, error_model="numpy")
def search_bounded(qf, q, sign, xs, vs, window, ts, ys, Fs, have, p, nf, nl, xtol, safety):
    """``search_of`` given the samples' ``curvature_window``."""
    n_pts = xs.shape[0]
    sv = sign * vs
    k_best = 0
    for i in range(1, n_pts):
        if sv[i] > sv[k_best]:
            k_best = i
    best = sv[k_best]
    best_f = xs[k_best]
    if n_pts < 2 or xs[n_pts - 1] <= xs[0]:
        return sign * best, best_f, 0, 0
    bounds = bounds_from(xs, sv, window, safety)
    done = np.zeros(n_pts - 1, np.bool_)
    y = np.empty(ys.shape[1])
    return _refine_candidates(qf, q, sign, xs, sv, bounds, done, k_best, best, best_f, ts, ys, Fs, have, p, nf,
                              nl, xtol, y)


@njit(cache=True, error_model="numpy", _nrt=False)
def _refine_candidates(qf, q, sign, xs, sv, bounds, done, k_best, best, best_f, ts, ys, Fs, have, p, nf, nl, xtol,
                       y):
    """``search_bounded``'s refinements: (value of q, f, evaluations spent, refinements run)."""
    n_pts = xs.shape[0]
    spent = 0
    refined = 0
    # the sub-intervals next to the best sample first, then every one that can beat the best
    for sweep in range(2):
        lo = max(k_best - 1, 0) if sweep == 0 else 0
        hi = min(k_best + 1, n_pts - 1) if sweep == 0 else n_pts - 1
        for j in range(lo, hi):
            if done[j] or not bounds[j] > best:
                continue
            v, f, s = _refine_sub_interval(qf, q, sign, j, xs, sv, done, ts, ys, Fs, have, p, nf, nl, xtol, y)
            spent += s
            refined += 1
            if v > best:
                best = v
                best_f = f
    return sign * best, best_f, spent, refined


@njit(cache=True, error_model="numpy")
def global_extremum(q, sign, fa, fb, ts, ys, Fs, have, p, nf, nl, xtol, fs, states, safety):
    """Global max (sign = +1) or min (sign = -1) of q on [fa, fb] of the continuous solution.

    ``fs, states`` come from ``build_samples``. Returns (value of q, f where it is
    reached, evaluations spent on dense coefficients, refinements run).
    """
    xs, vs, spent = sample_values(q, fa, fb, ts, ys, Fs, have, p, nf, nl, fs, states)
    v, f, s, refined = search_samples(q, sign, xs, vs, ts, ys, Fs, have, p, nf, nl, xtol, safety)
    return v, f, spent + s, refined


@njit(cache=True, error_model="numpy")
def extremum_of(qf, q, sign, fa, fb, ts, ys, Fs, have, p, nf, nl, xtol, fs, states, safety):
    """``global_extremum`` with q evaluated by ``qf`` (``evaluator(q)``): (value, f, evaluations spent)."""
    xs, vs, spent = samples_of(qf, q, fa, fb, ts, ys, Fs, have, p, nf, nl, fs, states)
    v, f, s, _ = search_of(qf, q, sign, xs, vs, ts, ys, Fs, have, p, nf, nl, xtol, safety)
    return v, f, spent + s


@njit(cache=True, error_model="numpy")
def flyby_summary(ts, ys, Fs, have, p, nf, nl, xtol, fs, states, safety):
    """Min e2 (and e1 there), max and min of eq (29) over the whole solution, in one call.

    Returns (e2, f_e2, e1, tmax, f_tmax, tmin, f_tmin, evaluations spent): the same searches
    as Solution.extremum / Solution.extrema, without a round trip through Python for each.
    Both scalars are sampled in one pass (``_tension_and_eccentricity_samples``).
    """
    xs, vt, ve = _tension_and_eccentricity_samples(ts[0], ts[ts.shape[0] - 1], ts, ys, Fs, p, nf, nl, fs, states)
    return summary_of_samples(xs, vt, ve, 0, ts, ys, Fs, have, p, nf, nl, xtol, fs, states, safety)


@njit(cache=True, error_model="numpy")
def sampled_summary(ts, ys, Fs, have, p, nf, nl, xtol, m, safety):
    """``build_samples`` (m a step) and ``flyby_summary`` on them in one call: (fs, states, the summary)."""
    fs, states, spent = build_samples(ts, ys, Fs, have, p, nf, nl, m)
    r = flyby_summary(ts, ys, Fs, have, p, nf, nl, xtol, fs, states, safety)
    return fs, states, r[:7] + (r[7] + spent,)


@njit(cache=True, error_model="numpy")
def _tension_and_eccentricity_samples(fa, fb, ts, ys, Fs, p, nf, nl, fs, states):
    """``samples_of`` for eq (29) and for e2 on [fa, fb] in one pass over the samples (xs, eq 29, e2):
    the same values as sampling each alone; what the two share of a state (the conic, the libration
    angles' cosines) is then computed once."""
    i0, m, xs, vt = _span_ends(TENSION_AT_CM, Q_TENSION_CM, fa, fb, ts, ys, Fs, p, nf, nl, fs)
    ve = np.empty(m + 2)
    y = np.empty(ys.shape[1])
    state_at(fa, ts, ys, Fs, y)
    ve[0] = call_quantity(PAYLOAD_ECCENTRICITY, Q_PAYLOAD_ECC, fa, y, p, nf, nl)
    state_at(fb, ts, ys, Fs, y)
    ve[m + 1] = call_quantity(PAYLOAD_ECCENTRICITY, Q_PAYLOAD_ECC, fb, y, p, nf, nl)
    _fill_tension_and_eccentricity(i0, m, p, nf, nl, fs, states, xs, vt, ve)
    return xs, vt, ve


@njit(cache=True, error_model="numpy", _nrt=False)
def _fill_tension_and_eccentricity(i0, m, p, nf, nl, fs, states, xs, vt, ve):
    """``_tension_and_eccentricity_samples``' loop, into xs[1:], vt[1:], ve[1:]."""
    for i in range(m):
        f = fs[i0 + i]
        xs[i + 1] = f
        vt[i + 1] = call_quantity(TENSION_AT_CM, Q_TENSION_CM, f, states[i0 + i], p, nf, nl)
        ve[i + 1] = call_quantity(PAYLOAD_ECCENTRICITY, Q_PAYLOAD_ECC, f, states[i0 + i], p, nf, nl)


@njit(cache=True, error_model="numpy")
def summary_given_tension(xs, vs, spent, ts, ys, Fs, have, p, nf, nl, xtol, fs, states, safety):
    """``flyby_summary`` given eq (29)'s samples over the whole solution (xs, vs: sample_values')."""
    _, ve, s = samples_of(PAYLOAD_ECCENTRICITY, Q_PAYLOAD_ECC, ts[0], ts[ts.shape[0] - 1], ts, ys, Fs, have, p,
                          nf, nl, fs, states)
    return summary_of_samples(xs, vs, ve, spent + s, ts, ys, Fs, have, p, nf, nl, xtol, fs, states, safety)


@njit(cache=True, error_model="numpy")
def max_and_min_of_samples(qf, q, xs, vs, ts, ys, Fs, have, p, nf, nl, xtol, safety):
    """The global max and min of q (``qf`` evaluates it) given its samples vs at xs, with one
    curvature window for both: (max, f, min, f, evaluations spent)."""
    window = curvature_window(xs, vs)
    vmax, fmax, s_max, _ = search_bounded(qf, q, 1.0, xs, vs, window, ts, ys, Fs, have, p, nf, nl, xtol, safety)
    vmin, fmin, s_min, _ = search_bounded(qf, q, -1.0, xs, vs, window, ts, ys, Fs, have, p, nf, nl, xtol, safety)
    return vmax, fmax, vmin, fmin, s_max + s_min


@njit(cache=True, error_model="numpy")
def max_and_min(qf, q, fa, fb, ts, ys, Fs, have, p, nf, nl, xtol, fs, states, safety):
    """The global max and min of q on [fa, fb], from one set of samples: (max, min, evaluations
    spent), what Solution.extrema gives."""
    xs, vs, spent = samples_of(qf, q, fa, fb, ts, ys, Fs, have, p, nf, nl, fs, states)
    vmax, _, vmin, _, s = max_and_min_of_samples(qf, q, xs, vs, ts, ys, Fs, have, p, nf, nl, xtol, safety)
    return vmax, vmin, spent + s


@njit(cache=True, error_model="numpy")
def summary_of_samples(xs, vt, ve, spent, ts, ys, Fs, have, p, nf, nl, xtol, fs, states, safety):
    """``flyby_summary``'s searches given eq (29)'s samples vt and e2's ve at xs, the whole solution."""
    e2, fe, s, _ = search_of(PAYLOAD_ECCENTRICITY, Q_PAYLOAD_ECC, -1.0, xs, ve, ts, ys, Fs, have, p, nf, nl, xtol,
                             safety)
    spent += s
    tmax, fmax, tmin, fmin, s = max_and_min_of_samples(TENSION_AT_CM, Q_TENSION_CM, xs, vt, ts, ys, Fs, have, p,
                                                      nf, nl, xtol, safety)
    spent += s
    y = np.empty(ys.shape[1])
    state_at(fe, ts, ys, Fs, y)
    e1 = value(Q_MAIN_ECC, fe, y, p, nf, nl)
    return e2, fe, e1, tmax, fmax, tmin, fmin, spent


# --- eq (29) on one trajectory at many tether masses (the sizing) ------------------------------
@njit(cache=True, error_model="numpy")
def tension_geometry(fs, states, p):
    """Per sample: what eq (29) takes of the state whatever the tether mass (kernels.libration_geometry:
    R, cos(phi)cos(theta), squared rotation rate) and lambda, as rows of a (len(fs), 4) array."""
    g = np.empty((fs.shape[0], 4))
    _fill_geometry(fs, states, p, g)
    return g


@njit(cache=True, error_model="numpy", _nrt=False)
def _fill_geometry(fs, states, p, g):
    """``tension_geometry``'s loop, into g."""
    for i in range(fs.shape[0]):
        R, cc, omega2 = K.libration_geometry(fs[i], states[i], p)
        g[i, 0] = R
        g[i, 1] = cc
        g[i, 2] = omega2
        g[i, 3] = states[i, 4]


@njit(cache=True, error_model="numpy")
def tension_samples(fa, fb, ts, ys, Fs, have, p, nf, nl, fs, states, geometry):
    """``sample_values(Q_TENSION_CM, ...)`` at the tether mass in p, the samples' mass-free part
    read from ``tension_geometry`` (the same operations on the same numbers, so the same bits)."""
    i0, m, xs, vs = _span_ends(TENSION_AT_CM, Q_TENSION_CM, fa, fb, ts, ys, Fs, p, nf, nl, fs)
    _fill_tension_from_geometry(i0, m, p, fs, geometry, xs, vs)
    return xs, vs, 0


@njit(cache=True, error_model="numpy", _nrt=False)
def _fill_tension_from_geometry(i0, m, p, fs, geometry, xs, vs):
    """``tension_samples``' loop, into xs[1:], vs[1:]."""
    for i in range(m):
        k = i0 + i
        xs[i + 1] = fs[k]
        r1, _ = K.end_mass_distances(p, geometry[k, 3])
        vs[i + 1] = K.tension_cm_from(geometry[k, 0], r1, geometry[k, 1], geometry[k, 2], p)
