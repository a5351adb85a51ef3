"""The closed loop: a zero-order-hold step of any model, a tension law with ``decide()``, and the
release monitor (core/release.py) that ends it.

Step k holds an input constant over [f_k, f_k+1] (the tension the law decided on the state of
step k, or the rigid length's when nobody controls it) and integrates the model across it; a
step is accepted when the integrator reached its end with a finite state and a positive length
(``span_accepted``). The step anomalies are the conic's at k times the step (``step_timing``).
Every run that flies a law step by step is this loop:

- ``core.stepper.FlybyStepper.advance`` is one step, its span integrated through the solver seam
  (``ode.integrate_span``). The node suite runs it in the dynamics node, the law in the
  controller node, the monitor in the release monitor node; the in-core runner
  (``incore.run_in_core``) runs the three in one process through the same lockstep coordinator
  (tether_capture/lockstep.py).
- ``run_steps`` is the same step compiled over many steps, the law called through its compiled
  kernel; ``fly_sampled`` feeds the monitor from it (the Monte Carlo's closed loop).

Both pass the law's tension through the one actuator model (core/actuator.py: bias, first-order
lag, saturation, dropout, noise) on its way to the hold, and both cut the tether the release
time after the monitor's decision (``release.delay_steps``). Compiled code
  cannot call back into the seam's Python, so its span is ``dop853.integrate``, the call
  ``ode.integrate_span`` makes for the compiled integrator; with no actuator error it is
  the in-core run step for step.

A tension law is a ``TensionLaw``: a compiled kernel ``kernel(q, f, y, p, g, lc)`` returning the
unclamped tension in N on the state (f, y) for the commanded length ratio ``lc[0]`` (``q`` unused:
``jitarg.call_quantity`` calls it), the model's parameter vector ``p`` (the law's own copy) and
the law's gains ``g``, and the clamp. ``command`` answers a published state (the controller node
and the in-core runner: one call, so the two send the same bits): ``published_tension``, the
kernel on the state the message carries unless the law states its tension as a formula of the
published fields (eq 43: docs/interfaces.md's recipe, which an outside controller follows to
the bit). ``decide`` evaluates the kernel on a nondimensional state, as the compiled loop does;
eq (43)'s kernel evaluates the recipe's formula on the fields the state would publish, so the
compiled loop, the suite and an outside controller hold the same tension to the bit. The laws
are named in core/laws.py (the scenario's ``controller_law``).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from . import dop853, errors, kernels as K
from . import actuator as A
from .actuator import actuate
from .conic import true_anomaly_at
from .jitarg import CompiledFunction, call_quantity
from .sensor import nondimensional_of

MAX_STEPS_PER_INTERVAL = 100_000
RELEASE_LOOKAHEAD_STEPS = 32

# run_steps' faults (the stepper reports them as TetherState's FAULT_SLACK_TETHER, FAULT_INTEGRATION)
LOOP_OK, LOOP_SLACK, LOOP_INTEGRATION = 0, 1, 2


# --- the law ------------------------------------------------------------------------------------
@dataclass(frozen=True)
class TensionDecision:
    tension: float            # N, after clamping
    unsaturated: float        # N, what the law asked for
    saturated: bool


class TensionLaw:
    """A tension law clamped to [tension_min, tension_max] N (see the module's docstring).

    A law sets ``kernel`` (a CompiledFunction) and ``PARAMETERS`` (the scenario values its
    constructor takes after the parameter vector, before the clamp), and its gains into
    ``self.gains`` (or its mode into ``self.p``) in ``__init__``."""

    kernel: CompiledFunction
    PARAMETERS: tuple = ()

    def __init__(self, params: np.ndarray, tension_min: float, tension_max: float):
        self.p = np.array(params, dtype=float)
        self.gains = np.zeros(0)
        self.tension_min = errors.positive("tension_min_n", tension_min)
        self.tension_max = errors.finite("tension_max_n", tension_max)
        if not self.tension_max > self.tension_min:
            raise errors.InputError("tension_max_n", tension_max, f"> tension_min_n = {tension_min:g}")
        self._lc = np.ones(1)

    @classmethod
    def from_values(cls, params: np.ndarray, values) -> "TensionLaw":
        """The law with the gains and clamp of ``values`` (a Scenario or its values)."""
        return cls(params, *(values[k] for k in cls.PARAMETERS), values["tension_min_n"], values["tension_max_n"])

    def decide(self, true_anomaly: float, state: np.ndarray, length_ratio_c: float) -> TensionDecision:
        """The clamped tension (N) on the state (true anomaly, nondimensional state) for the
        commanded length lambda_c = l_c / L: the kernel, as the compiled loop evaluates it."""
        self._lc[0] = length_ratio_c
        y = np.asarray(state, dtype=float)
        return self.clamp(float(self.kernel.fn(0, true_anomaly, y, self.p, self.gains, self._lc)))

    def command(self, s, length_command: float) -> TensionDecision:
        """The clamped tension (N) answering the published state ``s`` (a TetherState message or a
        core StepState: SI fields) for the commanded length ``length_command`` (m): what the
        controller node and the in-core runner send. ``published_tension`` gives the law's tension."""
        return self.clamp(self.published_tension(s, length_command))

    def published_tension(self, s, length_command: float) -> float:
        """The unclamped tension (N) on a published state: the kernel on the state the message
        carries (core.sensor.nondimensional_of), lambda_c = l_c / L. A law whose tension is a
        formula of the published fields overrides this with it (LengthRateLaw)."""
        self._lc[0] = length_command / s.nominal_length
        y = nondimensional_of(s)
        return float(self.kernel.fn(0, s.true_anomaly, y, self.p, self.gains, self._lc))

    def clamp(self, t: float) -> TensionDecision:
        """``t`` (N) clamped to [tension_min, tension_max]; a tension that is not finite is the floor."""
        if not math.isfinite(t):
            return TensionDecision(self.tension_min, t, True)
        clamped = min(max(t, self.tension_min), self.tension_max)
        return TensionDecision(clamped, t, clamped != t)


# --- the step -----------------------------------------------------------------------------------
def step_timing(flyby, step_s: float):
    """(time from periapsis at the start s, duration s, steps) of ``flyby`` in steps of ``step_s``."""
    c = flyby.conic
    t_start = c.time_from_periapsis(flyby.f_start)
    duration = c.time_from_periapsis(flyby.f_end) - t_start
    return t_start, duration, max(1, int(math.ceil(duration / step_s - 1e-9)))


@njit(cache=True)
def step_anomaly(k, f_start, timing):
    """The true anomaly of step k; timing = [t_start, duration, step_s, ecc, mu, slr]."""
    if k == 0:
        return f_start
    return true_anomaly_at(timing[0] + min(k * timing[2], timing[1]), timing[3], timing[4], timing[5])


@njit(cache=True)
def span_accepted(status, ys):
    """Whether a step's span ended well: the integrator reached its end, the state is finite, the
    length positive."""
    last = ys.shape[0] - 1
    if status != dop853.STATUS_OK or not ys[last, 4] > 0.0:
        return False
    for j in range(ys.shape[1]):
        if not math.isfinite(ys[last, j]):
            return False
    return True


@njit(cache=True, error_model="numpy")
def hold_step(fun, f0, f1, y, p, nf, nl, rtol, atol, h, max_steps):
    """One step of the compiled loop: ``fun`` (its input held in ``p``) from (f0, y) to f1, ``y``
    replaced by the state reached when accepted. Returns (accepted, next initial step, evaluations)."""
    ts, ys, nfev, status, h_next = dop853.integrate(fun, f0, f1, y, p, nf, nl, rtol, atol, h, max_steps)
    if not span_accepted(status, ys):
        return False, h, nfev
    last = ys.shape[0] - 1
    for j in range(y.shape[0]):
        y[j] = ys[last, j]
    return True, h_next, nfev


# --- the loop compiled over many steps ------------------------------------------------------------
@njit(cache=True)
def _record(k, f, y, p, e2_out, tcm_out, length_out, ys_out):
    """What the release monitor and the sizing read at step k, as core.kernels.snapshot computes it
    (e2 by the same operations as kernels.orbital_elements); the state is kept for the payload's
    orbit at the step of the cut."""
    e2_out[k] = K.body_eccentricity(f, y, p, K.BODY_PAYLOAD)
    tcm_out[k] = K.tension_cm(f, y, p)
    length_out[k] = y[4] * K.nominal_length(p)
    for j in range(y.shape[0]):
        ys_out[k, j] = y[j]


@njit(cache=True)
def apoapsis_at(f, y, p):
    """The payload's osculating apoapsis radius (m; inf when unbound) at (f, y), as kernels.snapshot."""
    pos = np.empty(3)
    vel = np.empty(3)
    el = np.empty(7)
    K.body_state(f, y, p, K.BODY_PAYLOAD, pos, vel)
    K.orbital_elements(pos, vel, K.gravitational_parameter(p), el)
    return el[4]


@njit(cache=True)
def run_steps(fun, law, k0, k_stop, stop_below, threshold, seen_noise, fs, timing, y, state, p_hold, p_law,
              g_law, prof_f, prof_l, rtol, atol, tension_min, tension_max, act, noise, e2_out, tcm_out,
              length_out, ys_out):
    """Steps k0 .. k_stop of the loop: the law's kernel ``law`` (on ``p_law``, gains ``g_law``) evaluated
    on the state of every step for the commanded length (prof_f, prof_l), clamped, through the
    actuator (core/actuator.py's ``actuate`` on its vector ``act``, ``noise[k]`` N at step k) and
    held over the step (``fun`` on ``p_hold``). ``y`` and ``state`` = [h, actuator output] carry the
    loop from one call to the next. Records e2, the tension at the centre of mass (eq 29) and the
    length at every step; with ``stop_below`` it stops at the first step whose e2 + seen_noise is
    below ``threshold``. The step anomalies ``fs`` are filled as the loop reaches them
    (``step_anomaly``, where fs is still NaN; fs[k0] is known): a run cut at periapsis does not
    solve Kepler's equation for the rest of the flyby, and the runs of one conic share the array.
    Returns (last step reached, LOOP_OK | LOOP_SLACK | LOOP_INTEGRATION)."""
    no_nodes = np.zeros(0)
    lc = np.ones(1)
    if k0 == 0:
        _record(0, fs[0], y, p_hold, e2_out, tcm_out, length_out, ys_out)
        if stop_below and e2_out[0] + seen_noise[0] < threshold:
            return 0, LOOP_OK
    for k in range(k0, k_stop):
        f = fs[k]
        lc[0] = K.commanded_length(f, prof_f, prof_l)
        t = call_quantity(law, 0, f, y, p_law, g_law, lc)
        if not math.isfinite(t):
            t = tension_min
        t = min(max(t, tension_min), tension_max)
        applied = actuate(act, state, k, t, noise[k])
        if not applied > 0.0:
            return k, LOOP_SLACK
        K.set_held_tension(p_hold, applied)
        if math.isnan(fs[k + 1]):
            fs[k + 1] = step_anomaly(k + 1, fs[0], timing)
        ok, h_next, _ = hold_step(fun, f, fs[k + 1], y, p_hold, no_nodes, no_nodes, rtol, atol, state[0],
                                  MAX_STEPS_PER_INTERVAL)
        if not ok:
            return k, LOOP_INTEGRATION
        state[0] = h_next
        _record(k + 1, fs[k + 1], y, p_hold, e2_out, tcm_out, length_out, ys_out)
        if tcm_out[k + 1] <= 0.0:
            return k + 1, LOOP_SLACK
        if stop_below and e2_out[k + 1] + seen_noise[k + 1] < threshold:
            return k + 1, LOOP_OK
    return k_stop, LOOP_OK


_ANOMALIES = {}      # the step anomalies of the last conic flown in this process (see step_anomalies)


def step_anomalies(f_start: float, timing: np.ndarray, n: int) -> np.ndarray:
    """The array of step anomalies run_steps fills, shared by the runs of one conic: they are a
    function of (f_start, timing) alone, so a run reads what an earlier one solved. One conic is
    kept (a dispersed arrival makes every run's conic its own)."""
    key = (f_start, n) + tuple(timing)
    fs = _ANOMALIES.get(key)
    if fs is None:
        _ANOMALIES.clear()
        fs = np.full(n + 1, np.nan)
        fs[0] = f_start
        _ANOMALIES[key] = fs
    return fs


@dataclass
class SampledRun:
    """What ``fly_sampled`` recorded: per step (up to ``done``) the anomaly, e2, eq (29)'s tension,
    the length and the state; the step of the cut (None: none, or not reached before a fault)."""

    fs: np.ndarray
    e2: np.ndarray
    tension_cm: np.ndarray
    length: np.ndarray
    ys: np.ndarray
    p: np.ndarray             # the model's parameter vector (held tension mode)
    done: int
    fault: int                # LOOP_*
    release: int | None

    @property
    def upto(self) -> int:
        """The last step flown attached: the cut's, or the last reached."""
        return self.done if self.release is None else self.release


def fly_sampled(flyby, law: TensionLaw, monitor, step_s: float, profile, rtol: float, atol: float,
                act=None, noise=None, delay_steps: int = 0) -> SampledRun:
    """``flyby`` flown by ``law`` in steps of ``step_s`` (the compiled loop, ``run_steps``) until
    ``monitor`` (a core.release.ReleaseMonitor) fires on the e2 samples (its estimate: e2 plus its
    noise, ``estimate_noise``), the cut ``delay_steps`` after it; ``profile`` = (node anomalies, node l_c/L)
    (Scenario.length_profile); the actuator's vector ``act`` (core/actuator.py; None: none) and its
    noise (N per step) between the law and the hold."""
    t_start, duration, n = step_timing(flyby, step_s)
    c = flyby.conic
    timing = np.array([t_start, duration, step_s, c.eccentricity, c.mu, c.semi_latus_rectum])
    fs = step_anomalies(flyby.f_start, timing, n)
    p_hold = flyby.params()
    K.set_mode(p_hold, K.MODE_HELD_TENSION)
    prof_f, prof_l = (np.asarray(a, dtype=float) for a in profile)
    noise = np.zeros(n) if noise is None else noise
    act = A.vector() if act is None else act
    seen_noise = monitor.estimate_noise(n + 1)     # what the compiled loop's early stop adds, as the monitor does
    e2 = np.full(n + 1, np.nan)
    tcm = np.full(n + 1, np.nan)
    length = np.full(n + 1, np.nan)
    ys = np.empty((n + 1, 6))
    y = flyby.initial_state()
    state = np.zeros(2)
    threshold = monitor.threshold
    by_threshold = monitor.policy != "true_anomaly"

    def advance(k0, k_stop, stop_below):
        return run_steps(K.RHS_HELD_TENSION, law.kernel, k0, k_stop, stop_below, threshold, seen_noise, fs, timing,
                         y, state, p_hold, law.p, law.gains, prof_f, prof_l, rtol, atol, law.tension_min, law.tension_max, act,
                         noise, e2, tcm, length, ys)

    # up to the first sample the monitor could act on (the whole flyby for a release by true anomaly);
    # the monitor remembers three samples: it is fed from two samples before that
    done, fault = advance(0, n, by_threshold)
    fired = None
    fed = max(0, done - 2) if by_threshold else 0
    while fired is None:
        for k in range(fed, done + 1):
            if monitor.update(float(fs[k]), float(e2[k]), k):
                fired = k
                break
        fed = done + 1
        if fired is not None or fault or done >= n:
            break
        done, fault = advance(done, min(n, done + RELEASE_LOOKAHEAD_STEPS), False)
    k_rel = None if fired is None else min(max(fired + delay_steps, 0), n)
    if k_rel is not None and k_rel > done and not fault:
        done, fault = advance(done, k_rel, False)
    if k_rel is not None and k_rel > done:
        k_rel = None
    return SampledRun(fs, e2, tcm, length, ys, p_hold, done, fault, k_rel)


# --- the loop one step at a time (the node suite's stepper) -------------------------------------
