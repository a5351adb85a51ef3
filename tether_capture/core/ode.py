"""The solver seam: what an ODE integrator offers the model, after scipy's ``OdeSolver``.

A solver is made from the right-hand side, the start (t0, y0) and the end t_bound; it
offers ``step()`` (one accepted step; ``status`` "running", "finished" or "failed"),
``dense_output()`` (the last step's interpolant as a ``DenseOutput`` object), ``t``,
``y``, ``nfev``, and ``solve()``: the whole span as a ``DenseSolution`` (ts, ys and
every step's coefficients Fs in scipy's DOP853 layout), which the extremum search
(core/extrema.py) reads and nothing else.

Every solver is made the same way, ``Solver(fun, t0, y0, t_bound, args, rtol, atol,
max_steps)``: ``fun`` is the model's right-hand side, a compiled kernel with the signature
``fun(t, y, a, b, c, dy)`` (float64 and five contiguous float64 vectors) wrapped as a
``jitarg.RightHandSide`` (kernels.RHS, kernels.RHS_RIGID, or another model's), ``args = (a,
b, c)`` the model's data (the flyby model: p, nf, nl). Two solvers stand behind the seam:

- ``CompiledDOP853``: core/dop853.py, compiled with numba once for every model: ``fun`` is
  passed in as the address of its own compiled code (core/jitarg.py).
- ``ScipyDOP853``: ``scipy.integrate.DOP853`` on ``fun``'s Python source: the reference path.

Every model integrates through here, by the integrator's name (``solver_class``,
``solve_span``, ``integrate_span``): the flyby (core/flyby.py), exact gravity and the reeled
tether (core/exact_gravity.py, core/reeled_gravity.py), the elastic dumbbell, the lumped chain
and the three-body propagation. A compiled hot loop (numba code that calls
``dop853.integrate_dense`` inside njit: the sizing row, the closed loop) calls the compiled
integrator directly, since that is what the name "compiled" stands for behind the seam; every
other name takes the general path, one span at a time through its Solver class.

A new integrator is a class here with the same constructor and members, and its name in
tether_capture/integrators.py; a scipy Runge-Kutta method is ``ScipySolver`` with its
``METHOD`` (its interpolant is re-expressed in the DOP853 layout, ``DenseOutput.from_monomials``).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..integrators import INTEGRATORS
from . import dop853, jitarg, schema

RUNNING, FINISHED, FAILED = "running", "finished", "failed"


class DenseOutput:
    """The interpolant of one step [t_old, t] (scipy's DOP853 coefficient layout F)."""

    def __init__(self, t_old: float, t: float, y_old: np.ndarray, F: np.ndarray):
        self.t_old = float(t_old)
        self.t = float(t)
        self._ys = np.ascontiguousarray(np.asarray(y_old, float)[None, :])
        self._F = np.ascontiguousarray(np.asarray(F, float)[None, :, :])

    def __call__(self, t: float) -> np.ndarray:
        out = np.empty(self._ys.shape[1])
        dop853.dense_eval(self._F, 0, self.t_old, self.t - self.t_old, self._ys, float(t), out)
        return out

    @classmethod
    def from_monomials(cls, t_old: float, t: float, y_old, C) -> "DenseOutput":
        """The interpolant y_old + sum_k C[k-1] x^k (x = (t' - t_old) / (t - t_old), k = 1..7 at
        most: any polynomial Runge-Kutta interpolant) in the DOP853 layout, exactly (both bases
        span the polynomials of degree <= 7 that vanish at x = 0)."""
        C = np.asarray(C, float)
        padded = np.zeros((dop853.INTERPOLATOR_POWER, C.shape[1]))
        padded[:C.shape[0]] = C
        return cls(t_old, t, y_old, np.linalg.solve(_LAYOUT_MONOMIALS, padded))

    def monomials(self) -> np.ndarray:
        """The interpolant's coefficients C (7, dim) of x^1..x^7, as from_monomials takes them."""
        return _LAYOUT_MONOMIALS @ self._F[0]

    def truncated(self, t_end: float) -> "DenseOutput":
        """The same polynomial on [t_old, t_end] (a step cut short at a terminal event)."""
        s = (float(t_end) - self.t_old) / (self.t - self.t_old)
        powers = s ** np.arange(1, dop853.INTERPOLATOR_POWER + 1)
        return DenseOutput.from_monomials(self.t_old, t_end, self._ys[0], self.monomials() * powers[:, None])


def _layout_monomials() -> np.ndarray:
    """M with M[k-1, j] the x^k coefficient of the DOP853 layout's j-th basis polynomial: y - y_old =
    x (F0 + (1-x) (F1 + x (F2 + (1-x) (F3 + ...)))), scipy's Dop853DenseOutput."""
    n = dop853.INTERPOLATOR_POWER
    P = np.polynomial.polynomial
    M = np.zeros((n, n))
    for j in range(n):
        c = np.array([1.0])
        for i in range(j + 1):   # x, x(1-x), x(1-x)x, ...
            c = P.polymul(c, [0.0, 1.0] if i % 2 == 0 else [1.0, -1.0])
        M[:len(c) - 1, j] = c[1:]
    return M


_LAYOUT_MONOMIALS = _layout_monomials()


@dataclass
class DenseSolution:
    """Accepted steps and their interpolants: ts (n+1), ys (n+1, dim), Fs (n, 7, dim)."""

    ts: np.ndarray
    ys: np.ndarray
    Fs: np.ndarray
    nfev: int
    status: str = FINISHED
    message: str = ""
    t_events: tuple = ()   # solve_span's events: the times each one occurred

    def __call__(self, t: float) -> np.ndarray:
        """The continuous solution at t (a stored step point, else its step's interpolant)."""
        out = np.empty(self.ys.shape[1])
        dop853.state_at(float(t), self.ts, self.ys, self.Fs, out)
        return out


def check_args(integrator: str, rtol: float, atol: float) -> None:
    """What every integration refuses: an unknown integrator, tolerances out of range (InputError:
    core/schema.py's entries)."""
    schema.check_solver(integrator, rtol, atol)


def solver_class(integrator: str):
    """The solver class behind the seam for a name of tether_capture/integrators.py."""
    return globals()[INTEGRATORS[integrator]]


def integrate_span(integrator: str, fun, t0: float, t1: float, y0, args, rtol: float, atol: float,
                   h_start: float = 0.0, max_steps: int = 1_000_000):
    """One span [t0, t1] of any model through the seam, without dense output: (ts, ys, nfev,
    status, h_next) with status a dop853.STATUS_* code, as ``dop853.integrate`` returns them.
    The compiled integrator is called as it is (the closed loop's zero-order-hold steps, the
    stepper's ticks); any other is ``solve_span``'s dense solution, read as its steps."""
    if integrator == "compiled":
        return dop853.integrate(fun, t0, t1, y0, *args, rtol, atol, h_start, max_steps)
    d = solve_span(integrator, fun, t0, t1, y0, args, rtol, atol, max_steps)
    status = dop853.STATUS_OK if d.status == FINISHED else dop853.STATUS_TOO_SMALL_STEP
    h_next = float(d.ts[-1] - d.ts[-2]) if len(d.ts) > 1 else float(h_start)
    return d.ts, d.ys, d.nfev, status, h_next


def solve_span(integrator: str, fun, t0: float, t1: float, y0, args, rtol: float, atol: float,
               max_steps: int = 1_000_000, events=()) -> DenseSolution:
    """One span [t0, t1] of any model with its dense output, by the integrator's name: the
    solver's ``solve()``, or its steps one by one when there are ``events``. An event is
    ``g(t, y)`` with solve_ivp's ``terminal`` and ``direction`` attributes: its zeros on the
    dense output go into ``t_events``, and the first terminal one ends the span (its state the
    last point, its step's interpolant cut there)."""
    solver = solver_class(integrator)(fun, t0, y0, t1, args, rtol, atol, max_steps)
    if not events:
        return solver.solve()
    from scipy.optimize import brentq

    ts, ys, Fs = [solver.t], [np.array(solver.y, float)], []
    found = [[] for _ in events]
    g_old = [float(e(solver.t, solver.y)) for e in events]
    while solver.status == RUNNING:
        solver.step()
        if solver.status == FAILED:
            break
        d = solver.dense_output()
        g_new = [float(e(solver.t, solver.y)) for e in events]
        hits = []
        for i, e in enumerate(events):
            up = g_old[i] <= 0.0 <= g_new[i]   # solve_ivp's rule for a sign change
            down = g_old[i] >= 0.0 >= g_new[i]
            direction = getattr(e, "direction", 0)
            if g_old[i] != g_new[i] and ((up and direction >= 0) or (down and direction <= 0)):
                eps = 4 * np.finfo(float).eps
                hits.append((brentq(lambda t: e(t, d(t)), d.t_old, d.t, xtol=eps, rtol=eps), i))
        hits.sort()
        end = None
        for t, i in hits:
            found[i].append(t)
            if getattr(events[i], "terminal", False):
                end = t
                break
        if end is not None:
            d = d.truncated(end)
            ts.append(end)
            ys.append(d(end))
            Fs.append(d._F[0])
            break
        ts.append(solver.t)
        ys.append(np.array(solver.y, float))
        Fs.append(d._F[0])
        g_old = g_new
    dim = len(ys[0])
    status = FAILED if solver.status == FAILED else FINISHED
    return DenseSolution(np.ascontiguousarray(ts), np.ascontiguousarray(ys),
                         np.ascontiguousarray(np.array(Fs).reshape(len(Fs), dop853.INTERPOLATOR_POWER, dim)),
                         int(solver.nfev), status, getattr(solver, "message", ""),
                         tuple(np.array(f) for f in found))


class OdeSolver:
    """The seam (scipy.integrate.OdeSolver's members that the model uses)."""

    t: float
    y: np.ndarray
    status: str
    nfev: int

    def step(self) -> str:
        raise NotImplementedError

    def dense_output(self) -> DenseOutput:
        raise NotImplementedError

    def solve(self) -> DenseSolution:
        """Step to t_bound, keeping every step's interpolant (the default: step by step)."""
        ts, ys, Fs = [self.t], [self.y.copy()], []
        while self.status == RUNNING:
            self.step()
            if self.status == FAILED:
                break
            d = self.dense_output()
            ts.append(self.t)
            ys.append(self.y.copy())
            Fs.append(d._F[0])
        dim = len(ys[0])
        return DenseSolution(np.ascontiguousarray(ts), np.ascontiguousarray(ys),
                             np.ascontiguousarray(np.array(Fs).reshape(len(Fs), dop853.INTERPOLATOR_POWER, dim)),
                             int(self.nfev), self.status, getattr(self, "message", ""))


class CompiledDOP853(OdeSolver):
    """core/dop853.py behind the seam, on the right-hand side ``fun`` (a jitarg.RightHandSide)."""

    def __init__(self, fun, t0: float, y0, t_bound: float, args, rtol: float, atol: float,
                 max_steps: int = 1_000_000):
        self.fun = fun
        self.t = float(t0)
        self.y = np.array(y0, dtype=float)
        self.t_bound = float(t_bound)
        self.args = tuple(np.ascontiguousarray(a, dtype=float) for a in args)
        self.rtol, self.atol, self.max_steps = float(rtol), float(atol), int(max_steps)
        self.status = RUNNING if self.t != self.t_bound else FINISHED
        self.nfev = 0
        self.message = ""
        self._h = 0.0
        self._last = None

    def _run(self, max_steps):
        ts, ys, Fs, nfev, status, h = dop853.integrate_dense(self.fun, self.t, self.t_bound, self.y, *self.args, self.rtol,
                                                             self.atol, self._h, max_steps)
        self.nfev += int(nfev)
        ok = status in (dop853.STATUS_OK, dop853.STATUS_MAX_STEPS) and len(ts) > 1
        if not ok and not (status == dop853.STATUS_OK and len(ts) == 1):
            self.status = FAILED
            self.message = f"compiled DOP853 stopped at f = {ts[-1]:.6g} rad (status {status})"
        return ts, ys, Fs, status, h

    def step(self) -> str:
        """One accepted step (from a fresh start derivative: one evaluation more than inside solve)."""
        t_old, y_old = self.t, self.y.copy()
        ts, ys, Fs, status, h = self._run(1)
        if self.status == FAILED:
            return self.status
        self._h = h
        self.t, self.y = float(ts[-1]), ys[-1].copy()
        self._last = DenseOutput(t_old, self.t, y_old, Fs[0])
        if self.t == self.t_bound:
            self.status = FINISHED
        return self.status

    def dense_output(self) -> DenseOutput:
        if self._last is None:
            raise RuntimeError("dense_output() before the first step")
        return self._last

    def solve(self) -> DenseSolution:
        """The whole span in one compiled call."""
        ts, ys, Fs, status, _ = self._run(self.max_steps)
        if self.status != FAILED and status != dop853.STATUS_OK:
            self.status = FAILED
            self.message = f"compiled DOP853 stopped at f = {ts[-1]:.6g} rad (status {status})"
        elif self.status != FAILED:
            self.status = FINISHED
        self.t, self.y = float(ts[-1]), ys[-1].copy()
        return DenseSolution(ts, ys, Fs, self.nfev, self.status, self.message)


class ScipySolver(OdeSolver):
    """A scipy.integrate Runge-Kutta method (``METHOD``) behind the seam, on the Python source of
    ``fun`` (the same source as the compiled kernel, run by the interpreter: an independent
    integrator on the one written-down model). ``fun`` may also be a plain Python
    ``fun(t, y, *args, dy)``."""

    METHOD = ""

    def __init__(self, fun, t0: float, y0, t_bound: float, args=(), rtol: float = 1e-9, atol: float = 1e-9,
                 max_steps: int | None = None):
        import scipy.integrate

        method = getattr(scipy.integrate, self.METHOD)
        source = jitarg.python_twin(fun)
        y0 = np.asarray(y0, float)
        dim = y0.shape[0]

        def f(t, y):
            dy = np.empty(dim)
            source(t, y, *args, dy)
            return dy

        self._s = method(f, t0, y0, t_bound, rtol=rtol, atol=atol)
        self.message = ""

    t = property(lambda self: float(self._s.t))
    y = property(lambda self: self._s.y)
    nfev = property(lambda self: self._s.nfev)

    @property
    def status(self) -> str:
        return self._s.status

    def step(self) -> str:
        msg = self._s.step()
        if self._s.status == FAILED:
            self.message = str(msg)
        elif not np.all(np.isfinite(self._s.y)):
            self._s.status = FAILED
            self.message = "non-finite state"
        return self._s.status

    def dense_output(self) -> DenseOutput:
        d = self._s.dense_output()
        if hasattr(d, "F"):   # DOP853's own layout
            return DenseOutput(d.t_old, d.t, d.y_old, d.F)
        return DenseOutput.from_monomials(d.t_old, d.t, d.y_old, (d.t - d.t_old) * np.asarray(d.Q).T)


class ScipyDOP853(ScipySolver):
    """scipy.integrate.DOP853 behind the seam: the reference path."""

    METHOD = "DOP853"
