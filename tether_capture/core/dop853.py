"""Compiled DOP853 (Dormand-Prince 8(5,3)) with 7th-order dense output.

The same algorithm and step-size control as ``scipy.integrate.DOP853`` (Hairer,
Norsett & Wanner, Sec. II), compiled with numba, so that a whole flyby costs well under
a millisecond. The model's right-hand side comes in as an argument: a
``jitarg.RightHandSide`` is called through the address of its compiled code, so the
integrator is compiled once for every model (a ``jitarg.CompiledFunction`` would be inlined
into an integrator specialised to it: core/jitarg.py).

``integrate`` returns the accepted steps (ts, ys) (what the stepper needs);
``integrate_dense`` also keeps every step's dense-output coefficients, built from
the step's own stages as it is accepted (3 more evaluations a step, as scipy's
dense output), which the global extremum search (core/extrema.py) reads.
``dense_coefficients`` rebuilds one step's coefficients from (ts, ys) alone.
The coefficient layout is scipy's ``Dop853DenseOutput.F`` so that the scipy
reference path can feed its own interpolants into the same searches.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from .jitarg import call
from .kernels import interval_index


def _scipy_tableau():
    """scipy's DOP853 coefficients module (scipy.integrate._ivp.dop853_coefficients), read from
    its file: imported by name it runs scipy.integrate's __init__, all of scipy.integrate, which
    was 1.2 s of the start of every process that integrates (a node, a search, a test's
    subprocess). The file imports only numpy. Imported by name when scipy.integrate is loaded
    already or the file is not where scipy keeps it."""
    import importlib.util
    import sys
    from pathlib import Path

    name = "scipy.integrate._ivp.dop853_coefficients"
    scipy_spec = importlib.util.find_spec("scipy")   # finds the package without importing it
    path = (Path(scipy_spec.origin).parent / "integrate" / "_ivp" / "dop853_coefficients.py"
            if scipy_spec is not None and scipy_spec.origin else None)
    if "scipy.integrate" in sys.modules or path is None or not path.is_file():
        return importlib.import_module(name)
    spec = importlib.util.spec_from_file_location(f"{__name__}._scipy_dop853_coefficients", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


# The Butcher tableau is scipy's, taken at import so that the two paths cannot
# drift apart.
_coef = _scipy_tableau()

N_STAGES = _coef.N_STAGES                      # 12
N_STAGES_EXTENDED = _coef.N_STAGES_EXTENDED    # 16
INTERPOLATOR_POWER = _coef.INTERPOLATOR_POWER  # 7
A = np.ascontiguousarray(_coef.A)
B = np.ascontiguousarray(_coef.B)
C = np.ascontiguousarray(_coef.C)
E3 = np.ascontiguousarray(_coef.E3)
E5 = np.ascontiguousarray(_coef.E5)
D = np.ascontiguousarray(_coef.D)

SAFETY = 0.9
MIN_FACTOR = 0.2
MAX_FACTOR = 10.0
ERROR_EXPONENT = -1.0 / 8.0   # error estimator order 7

STATUS_OK = 0
STATUS_TOO_SMALL_STEP = 1
STATUS_MAX_STEPS = 2
STATUS_NON_FINITE = 3

N_STATE = 6


@njit(cache=True, error_model="numpy", inline="always")
def _row_sums6(W, i, count, K):
    """sum_{r < count} W[i, r] K[r, j] for the six components j: the six sums side by side
    (independent chains that overlap), each in the order r = 0, 1, ..., so the same bits as
    one component after the other."""
    a0 = a1 = a2 = a3 = a4 = a5 = 0.0
    for r in range(count):
        c = W[i, r]
        a0 += c * K[r, 0]
        a1 += c * K[r, 1]
        a2 += c * K[r, 2]
        a3 += c * K[r, 3]
        a4 += c * K[r, 4]
        a5 += c * K[r, 5]
    return a0, a1, a2, a3, a4, a5


@njit(cache=True, error_model="numpy", inline="always")
def _stage_state(s, y, h, K, tmp):
    """tmp = y + h * sum_{r < s} A[s, r] K[r]: the state at which stage s is evaluated."""
    if y.shape[0] == 6:
        a0, a1, a2, a3, a4, a5 = _row_sums6(A, s, s, K)
        tmp[0] = y[0] + h * a0
        tmp[1] = y[1] + h * a1
        tmp[2] = y[2] + h * a2
        tmp[3] = y[3] + h * a3
        tmp[4] = y[4] + h * a4
        tmp[5] = y[5] + h * a5
        return
    for j in range(y.shape[0]):
        acc = 0.0
        for r in range(s):
            acc += A[s, r] * K[r, j]
        tmp[j] = y[j] + h * acc


@njit(cache=True, error_model="numpy", inline="always")
def _store_row(K, s, v):
    """K[s] = v by scalar stores: a slice K[s] would be a new array object, whose reference
    count numba keeps with atomic adds at every stage."""
    if v.shape[0] == 6:
        K[s, 0] = v[0]
        K[s, 1] = v[1]
        K[s, 2] = v[2]
        K[s, 3] = v[3]
        K[s, 4] = v[4]
        K[s, 5] = v[5]
        return
    for j in range(v.shape[0]):
        K[s, j] = v[j]


@njit(cache=True, error_model="numpy", inline="always")
def _stages(fun, f, y, fy, h, p, nf, nl, K, y_new, tmp):
    """One DOP853 step: stages into K, the 8th-order result into y_new. Each stage's derivative
    is written by the right-hand side straight into its row of K (the row ``K[s]``: a view, which
    the step loop, compiled without reference counting, makes for free), not into a scratch
    vector copied over after the call."""
    n = y.shape[0]
    _store_row(K, 0, fy)
    for s in range(1, N_STAGES):
        _stage_state(s, y, h, K, tmp)
        call(fun, f + C[s] * h, tmp, p, nf, nl, K[s])
    for j in range(n):
        acc = 0.0
        for r in range(N_STAGES):
            acc += B[r] * K[r, j]
        y_new[j] = y[j] + h * acc
    call(fun, f + h, y_new, p, nf, nl, K[N_STAGES])


@njit(cache=True, error_model="numpy", inline="always")
def _error_norm(K, h, y, y_new, rtol, atol):
    n = y.shape[0]
    e5sum = 0.0
    e3sum = 0.0
    for j in range(n):
        scale = atol + max(abs(y[j]), abs(y_new[j])) * rtol
        e5 = 0.0
        e3 = 0.0
        for r in range(N_STAGES + 1):
            e5 += E5[r] * K[r, j]
            e3 += E3[r] * K[r, j]
        e5 /= scale
        e3 /= scale
        e5sum += e5 * e5
        e3sum += e3 * e3
    if e5sum == 0.0 and e3sum == 0.0:
        return 0.0
    denom = e5sum + 0.01 * e3sum
    return abs(h) * e5sum / math.sqrt(denom * n)


@njit(cache=True, error_model="numpy")
def _rms(x, scale):
    acc = 0.0
    for j in range(x.shape[0]):
        v = x[j] / scale[j]
        acc += v * v
    return math.sqrt(acc / x.shape[0])


@njit(cache=True, error_model="numpy")
def initial_step(fun, f0, y0, fy0, f1, p, nf, nl, rtol, atol):
    """scipy's select_initial_step (Hairer et al. II.4) for order 7."""
    n = y0.shape[0]
    interval = abs(f1 - f0)
    if interval == 0.0:
        return 0.0
    direction = 1.0 if f1 > f0 else -1.0
    scale = np.empty(n)
    for j in range(n):
        scale[j] = atol + abs(y0[j]) * rtol
    d0 = _rms(y0, scale)
    d1 = _rms(fy0, scale)
    if d0 < 1e-5 or d1 < 1e-5:
        h0 = 1e-6
    else:
        h0 = 0.01 * d0 / d1
    h0 = min(h0, interval)
    y1 = np.empty(n)
    for j in range(n):
        y1[j] = y0[j] + h0 * direction * fy0[j]
    fy1 = np.empty(n)
    call(fun, f0 + h0 * direction, y1, p, nf, nl, fy1)
    diff = np.empty(n)
    for j in range(n):
        diff[j] = fy1[j] - fy0[j]
    d2 = _rms(diff, scale) / h0
    if d1 <= 1e-15 and d2 <= 1e-15:
        h1 = max(1e-6, h0 * 1e-3)
    else:
        h1 = (0.01 / max(d1, d2)) ** (1.0 / 8.0)
    return min(100.0 * h0, h1, interval)


@njit(cache=True, error_model="numpy", inline="always")
def _dense_from_stages(fun, K, y, y_new, h, tmp, p, nf, nl, f, F):
    """Step (f, y) -> y_new's dense-output coefficients (scipy's F layout) into F, from the
    step's own stages K[0..12]: the 3 extra interpolation stages go into K[13..15] (written
    there by the right-hand side, as in ``_stages``)."""
    n = y.shape[0]
    for s in range(N_STAGES + 1, N_STAGES_EXTENDED):
        _stage_state(s, y, h, K, tmp)
        call(fun, f + C[s] * h, tmp, p, nf, nl, K[s])
    for j in range(n):
        dlt = y_new[j] - y[j]
        F[0, j] = dlt
        F[1, j] = h * K[0, j] - dlt
        F[2, j] = 2.0 * dlt - h * (K[N_STAGES, j] + K[0, j])
    for i in range(INTERPOLATOR_POWER - 3):
        if n == 6:
            a0, a1, a2, a3, a4, a5 = _row_sums6(D, i, N_STAGES_EXTENDED, K)
            F[3 + i, 0] = h * a0
            F[3 + i, 1] = h * a1
            F[3 + i, 2] = h * a2
            F[3 + i, 3] = h * a3
            F[3 + i, 4] = h * a4
            F[3 + i, 5] = h * a5
            continue
        for j in range(n):
            acc = 0.0
            for r in range(N_STAGES_EXTENDED):
                acc += D[i, r] * K[r, j]
            F[3 + i, j] = h * acc


@njit(cache=True, error_model="numpy")
def integrate(fun, f0, f1, y0, p, nf, nl, rtol, atol, h_start, max_steps):
    """Integrate eqs (13)-(15) from f0 to f1.

    Returns (ts, ys, nfev, status, h_next): the accepted steps, the number of
    right-hand-side evaluations, a STATUS_* code and the step size to start a
    continuation with. ``h_start`` <= 0 selects the initial step automatically.
    """
    ts, ys, _, nfev, status, h = _integrate(fun, f0, f1, y0, p, nf, nl, rtol, atol, h_start, max_steps, False)
    return ts, ys, nfev, status, h


@njit(cache=True, error_model="numpy")
def integrate_dense(fun, f0, f1, y0, p, nf, nl, rtol, atol, h_start, max_steps):
    """``integrate`` that also keeps every accepted step's dense-output coefficients, built from
    the step's own stages (3 more evaluations a step, as scipy's dense output):
    (ts, ys, Fs, nfev, status, h_next) with Fs[k] scipy's F layout for step k."""
    return _integrate(fun, f0, f1, y0, p, nf, nl, rtol, atol, h_start, max_steps, True)


@njit(cache=True, error_model="numpy")
def _integrate(fun, f0, f1, y0, p, nf, nl, rtol, atol, h_start, max_steps, dense):
    n = y0.shape[0]
    cap = 256
    ts = np.empty(cap)
    ys = np.empty((cap, n))
    Fs = np.empty((cap if dense else 0, INTERPOLATOR_POWER, n))
    ts[0] = f0
    for j in range(n):
        ys[0, j] = y0[j]
    count = 1
    direction = 1.0 if f1 >= f0 else -1.0
    K = np.empty((N_STAGES_EXTENDED if dense else N_STAGES + 1, n))
    y = y0.copy()
    y_new = np.empty(n)
    tmp = np.empty(n)
    fy = np.empty(n)
    F = np.empty((INTERPOLATOR_POWER, n))
    call(fun, f0, y, p, nf, nl, fy)
    nfev = 1
    if f1 == f0:
        return ts[:1].copy(), ys[:1].copy(), Fs[:0].copy(), nfev, STATUS_OK, h_start
    if h_start > 0.0:
        h_abs = h_start
    else:
        h_abs = initial_step(fun, f0, y, fy, f1, p, nf, nl, rtol, atol)
        nfev += 1
    # a non-finite start (state, derivative or step size) can only give NaN steps: refuse it
    # here, since NaN compares false with every bound below and the loop would never end
    if not math.isfinite(h_abs):
        return ts[:1].copy(), ys[:1].copy(), Fs[:0].copy(), nfev, STATUS_NON_FINITE, h_start
    for j in range(n):
        if not (math.isfinite(y[j]) and math.isfinite(fy[j])):
            return ts[:1].copy(), ys[:1].copy(), Fs[:0].copy(), nfev, STATUS_NON_FINITE, h_start
    f = f0
    while True:
        f, h_abs, count, nfev, status, full = _steps(fun, f, f1, direction, h_abs, count, nfev, p, nf, nl,
                                                     rtol, atol, max_steps, dense, ts, ys, Fs, K, y, y_new,
                                                     tmp, fy, F)
        if not full:
            break
        # the arrays are full: grow them here, outside the step loop (arrays reassigned inside
        # a loop make numba keep their reference counts at every iteration)
        cap *= 2
        ts2 = np.empty(cap)
        ys2 = np.empty((cap, n))
        ts2[:count] = ts[:count]
        ys2[:count] = ys[:count]
        ts = ts2
        ys = ys2
        if dense:
            Fs2 = np.empty((cap, INTERPOLATOR_POWER, n))
            Fs2[:count - 1] = Fs[:count - 1]
            Fs = Fs2
    for j in range(n):
        if not math.isfinite(y[j]):
            status = STATUS_NON_FINITE
    return ts[:count].copy(), ys[:count].copy(), Fs[:count - 1].copy(), nfev, status, h_abs


# compiled without numba's reference counting (NRT): the loop allocates nothing and every array
# it touches belongs to the caller, which holds it for the whole call. With NRT, numba keeps a
# count on each array argument of each inlined helper at every stage (atomic adds: about a
# quarter of the integration's time). The right-hand side is compiled without NRT too
# (jitarg.RightHandSide): one that allocated would fail to compile rather than leak.
@njit(cache=True, error_model="numpy", _nrt=False)
def _steps(fun, f, f1, direction, h_abs, count, nfev, p, nf, nl, rtol, atol, max_steps, dense,
           ts, ys, Fs, K, y, y_new, tmp, fy, F):
    """The step loop of ``_integrate`` on its preallocated arrays, from (f, y) until f1, a
    failure, max_steps or full arrays (ts has no room for another step): returns
    (f, h_abs, count, nfev, status, full). Makes no array inside the loop (a stage's row ``K[s]``
    is a view, which costs nothing here: numba keeps no reference counts in this function)."""
    n = y.shape[0]
    cap = ts.shape[0]
    status = STATUS_OK
    while direction * (f1 - f) > 0.0:
        if count - 1 >= max_steps:
            status = STATUS_MAX_STEPS
            break
        if count == cap:
            return f, h_abs, count, nfev, status, True
        min_step = 10.0 * abs(np.nextafter(f, direction * np.inf) - f)
        if h_abs < min_step:
            h_abs = min_step
        accepted = False
        rejected = False
        h = 0.0
        f_new = f
        while not accepted:
            if not (h_abs >= min_step):   # also a NaN step size
                status = STATUS_TOO_SMALL_STEP
                break
            h = h_abs * direction
            f_new = f + h
            if direction * (f_new - f1) > 0.0:
                f_new = f1
            h = f_new - f
            h_abs = abs(h)
            _stages(fun, f, y, fy, h, p, nf, nl, K, y_new, tmp)
            nfev += N_STAGES
            err = _error_norm(K, h, y, y_new, rtol, atol)
            if not math.isfinite(err):
                # a non-finite state: shrink, and give up if that does not help
                h_abs *= MIN_FACTOR
                rejected = True
                continue
            if err < 1.0:
                if err == 0.0:
                    factor = MAX_FACTOR
                else:
                    factor = min(MAX_FACTOR, SAFETY * err ** ERROR_EXPONENT)
                if rejected:
                    factor = min(1.0, factor)
                h_abs *= factor
                accepted = True
            else:
                h_abs *= max(MIN_FACTOR, SAFETY * err ** ERROR_EXPONENT)
                rejected = True
        if not accepted:
            break
        if dense:
            _dense_from_stages(fun, K, y, y_new, h, tmp, p, nf, nl, f, F)
            nfev += N_STAGES_EXTENDED - N_STAGES - 1
            for i in range(INTERPOLATOR_POWER):
                for j in range(n):
                    Fs[count - 1, i, j] = F[i, j]
        f = f_new
        for j in range(n):
            y[j] = y_new[j]
            fy[j] = K[N_STAGES, j]
        ts[count] = f
        for j in range(n):
            ys[count, j] = y[j]
        count += 1
    return f, h_abs, count, nfev, status, False


@njit(cache=True, error_model="numpy")
def dense_coefficients(fun, ts, ys, k, p, nf, nl, F):
    """Rebuild step k's dense-output coefficients (scipy's F layout) into F.

    Redoes the step's 12 stages from (ts[k], ys[k]) and adds the 3 extra
    interpolation stages: 16 evaluations; returns that count.
    """
    n = ys.shape[1]
    f = ts[k]
    h = ts[k + 1] - f
    y = ys[k]
    y_new = ys[k + 1]
    K = np.empty((N_STAGES_EXTENDED, n))
    tmp = np.empty(n)
    fy = np.empty(n)
    call(fun, f, y, p, nf, nl, fy)
    # bitwise the same stages as the accepted step (same f, y, h), so stage 12
    # is the derivative at the stored ys[k + 1]
    _stages(fun, f, y, fy, h, p, nf, nl, K, np.empty(n), tmp)
    _dense_from_stages(fun, K, y, y_new, h, tmp, p, nf, nl, f, F)
    return 1 + N_STAGES + 1 + (N_STAGES_EXTENDED - N_STAGES - 1)


@njit(cache=True, error_model="numpy", inline="always")
def dense_eval(Fs, k, f_old, h, ys, f, out):
    """Evaluate step k's interpolant at f (scipy's Dop853DenseOutput), index by index."""
    x = (f - f_old) / h
    xm = 1.0 - x
    n = ys.shape[1]
    if n == 6:
        # the model's six components side by side in registers (six independent chains that
        # overlap), each component's own operations in scipy's order: the same bits
        F = Fs[k]
        a0 = a1 = a2 = a3 = a4 = a5 = 0.0
        for i in range(INTERPOLATOR_POWER):
            w = x if i % 2 == 0 else xm
            r = INTERPOLATOR_POWER - 1 - i
            a0 = (a0 + F[r, 0]) * w
            a1 = (a1 + F[r, 1]) * w
            a2 = (a2 + F[r, 2]) * w
            a3 = (a3 + F[r, 3]) * w
            a4 = (a4 + F[r, 4]) * w
            a5 = (a5 + F[r, 5]) * w
        out[0] = a0 + ys[k, 0]
        out[1] = a1 + ys[k, 1]
        out[2] = a2 + ys[k, 2]
        out[3] = a3 + ys[k, 3]
        out[4] = a4 + ys[k, 4]
        out[5] = a5 + ys[k, 5]
        return
    for j in range(n):
        acc = 0.0
        for i in range(INTERPOLATOR_POWER):
            acc += Fs[k, INTERPOLATOR_POWER - 1 - i, j]
            acc *= x if i % 2 == 0 else xm
        out[j] = acc + ys[k, j]


# --- the continuous solution: (ts, ys, Fs) --------------------------------------------
@njit(cache=True, error_model="numpy")
def ensure_dense(fun, k, ts, ys, Fs, have, p, nf, nl):
    """Build step k's coefficients into Fs[k] unless have[k] says they are there (16 evaluations)."""
    if have[k] == 0:
        dense_coefficients(fun, ts, ys, k, p, nf, nl, Fs[k])
        have[k] = 1
        return 16
    return 0


@njit(cache=True, error_model="numpy", inline="always")
def step_index(ts, f):
    """Index k of the step [ts[k], ts[k+1]] holding f (clamped); ts increasing."""
    return interval_index(ts, f)


@njit(cache=True, error_model="numpy", inline="always")
def state_at(f, ts, ys, Fs, out):
    """The continuous solution at f: a stored step point as it is, else its step's interpolant.

    Reads the dense output only (no right-hand side): small enough to be inlined where the
    extremum search calls it thousands of times.
    """
    k = step_index(ts, f)
    if f == ts[k]:
        for j in range(ys.shape[1]):
            out[j] = ys[k, j]
        return
    if f == ts[k + 1]:
        for j in range(ys.shape[1]):
            out[j] = ys[k + 1, j]
        return
    dense_eval(Fs, k, ts[k], ts[k + 1] - ts[k], ys, f, out)
