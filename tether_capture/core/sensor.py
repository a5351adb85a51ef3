"""The sensor model between the truth and the controller: what the controller reads of a state.

A scenario's ``sensor:`` (core/schema.py's SENSOR table, ``check_sensor``) gives noise and bias
on the libration angles, their rates, the length and its rate (SI), a delay by whole steps and
the chance a measurement is lost, all drawn from its own ``seed``. ``SensorModel.measure`` takes
the true state k and returns the measured one: step k (the controller answers step k with it),
its time stamp, and the content of state k - delay (state 0 before that) with the noise and the
bias added; or None when the measurement of step k is lost. Every step draws the same numbers
(six normals and one uniform) whether or not they are used, so a run's draws do not depend on
its drops. With zero noise, bias and delay the measured state carries the true values as they
are (x + 0.0 is x): the controller then flies the truth bit for bit. A perturbed state's
nondimensional state and its ``zero_acceleration_tension`` (what the law reads besides the
measured values: eq (15) without the tension, u0 N_u) are computed from its measured values, as
the stepper computes them from the true ones (core.kernels.snapshot); N_u
(``tension_per_unit_u``) depends on the true anomaly alone and is the state's.

A lost measurement never reaches the controller, so step k gets no command: the lockstep
coordinator is told of the drop (``Lockstep.drop_measurement``) and integrates the step on the
tension held from the step before (the actuator's input is unchanged), as a flight controller
that misses a sample holds its last output. The truth is still published and recorded.
"""
from __future__ import annotations

from collections import deque
from dataclasses import replace

import numpy as np

from . import kernels as K


def nondimensional_of(s) -> np.ndarray:
    """(theta, theta', phi, phi', lambda, lambda') of a published state (a core StepState or its
    TetherState message, SI): ' is d/df. What a controller reading the message gives its law."""
    fd = s.true_anomaly_rate
    L = s.nominal_length
    return np.array([s.theta, s.theta_rate / fd, s.phi, s.phi_rate / fd, s.length / L, s.length_rate / (L * fd)])


class SensorModel:
    """The measurement of each state (``values``: a checked ``sensor:`` mapping; ``params``: the
    model's parameter vector, for the measured state's zero-acceleration tension)."""

    def __init__(self, values: dict, params: np.ndarray):
        self.v = dict(values)
        self.p = np.array(params, dtype=float)
        self.rng = np.random.default_rng(self.v["seed"])
        self.history: deque = deque(maxlen=self.v["delay_steps"] + 1)
        self.dropped = 0

    def measure(self, state):
        """The measured state of ``state`` (a core StepState), or None when it is lost."""
        self.history.append(state)
        src = self.history[0]
        n = self.rng.standard_normal(6)
        lost = self.rng.random() < self.v["drop_probability"]
        if state.released or state.finished or not state.tension_controlled:
            return state            # nothing for the law to answer: the state as it is
        if lost:
            self.dropped += 1
            return None
        v = self.v
        d_th = v["angle_bias_rad"] + v["angle_noise_rad"] * n[0]
        d_thr = v["angle_rate_noise_rad_s"] * n[1]
        d_ph = v["angle_bias_rad"] + v["angle_noise_rad"] * n[2]
        d_phr = v["angle_rate_noise_rad_s"] * n[3]
        d_l = v["length_bias_m"] + v["length_noise_m"] * n[4]
        d_lr = v["length_rate_noise_m_s"] * n[5]
        m = replace(src, step=state.step, sim_time=state.sim_time, theta=src.theta + d_th,
                    theta_rate=src.theta_rate + d_thr, phi=src.phi + d_ph, phi_rate=src.phi_rate + d_phr,
                    length=src.length + d_l, length_rate=src.length_rate + d_lr)
        if d_th == d_thr == d_ph == d_phr == d_l == d_lr == 0.0:
            return m
        # the law's state from the measured values, as a controller reading the message computes
        # it (nondimensional_of), and u0 N_u on it: the in-core runner and the suite agree
        y = nondimensional_of(m)
        t0 = float(K.length_acceleration_free(m.true_anomaly, y, self.p)) * m.tension_per_unit_u
        return replace(m, zero_acceleration_tension=t0, nondimensional=tuple(float(x) for x in y))
