"""The tension actuator between the law's tension and the tension held over a step.

One model, one function: ``actuate`` is compiled and called both by the compiled loop
(core/loop.py's ``run_steps``, the Monte Carlo) and, from Python, by the suite's stepper
(core/stepper.py, through ``Actuator``), so that a sample flown by either path meets the same
operations. Its parameters are a vector (``A_*``), so that a fault that changes one from a time
on (core/faults.py) changes the vector and nothing else:

- bias (N) added to the command;
- a first-order lag: the output moves by ``alpha = 1 - exp(-step / tau)`` of the way to the
  command each step (alpha 1: no lag, the command itself);
- saturation: the most tension it delivers (0: no limit beyond the law's clamp);
- dropout: the commands stop reaching it, it holds its last output;
- noise (N, one value per step) added to what it delivers.

The state (the loop's ``state[1]``) is the lagged output; step 0 starts it at the command.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

A_BIAS, A_ALPHA, A_SATURATION, A_DROPOUT = 0, 1, 2, 3
N_ACTUATOR = 4


def vector(bias: float = 0.0, alpha: float = 1.0, saturation: float = 0.0, dropout: bool = False) -> np.ndarray:
    """The actuator's parameter vector (see the module's docstring)."""
    a = np.zeros(N_ACTUATOR)
    a[A_BIAS], a[A_ALPHA], a[A_SATURATION], a[A_DROPOUT] = bias, alpha, saturation, 1.0 if dropout else 0.0
    return a


def lag_alpha(step_s: float, tau_s: float) -> float:
    """The lag's share of the way per step: 1 - exp(-step / tau), 1 with no lag (tau 0)."""
    return 1.0 if tau_s <= 0.0 else -math.expm1(-step_s / tau_s)


@njit(cache=True)
def actuate(a, state, k, command, noise_k):
    """The tension delivered over step ``k`` (N) for the law's ``command`` (N), ``state[1]`` the
    lagged output carried from step to step; ``noise_k`` the step's noise (N)."""
    if a[A_DROPOUT] == 0.0:
        target = command + a[A_BIAS]
        if k == 0 or a[A_ALPHA] >= 1.0:
            state[1] = target
        else:
            state[1] += a[A_ALPHA] * (target - state[1])
    out = state[1] + noise_k
    if a[A_SATURATION] > 0.0 and out > a[A_SATURATION]:
        out = a[A_SATURATION]
    return out


class Actuator:
    """``actuate`` for the suite's stepper: the vector, the carried state and the noise of each
    step (``noise``: an array of N per step, as the Monte Carlo draws it; None: none)."""

    def __init__(self, a: np.ndarray | None = None, noise: np.ndarray | None = None):
        self.a = vector() if a is None else np.array(a, dtype=float)
        self.noise = None if noise is None else np.asarray(noise, dtype=float)
        self.state = np.zeros(2)

    @classmethod
    def from_values(cls, values, step_s: float, n_steps: int) -> "Actuator":
        """The actuator of a scenario's entries (tension_bias_n, tension_lag_s, tension_saturation_n,
        tension_noise_n drawn from noise_seed)."""
        sigma = values["tension_noise_n"]
        noise = None
        if sigma > 0.0:
            noise = sigma * np.random.default_rng(values["noise_seed"]).standard_normal(n_steps)
        return cls(vector(values["tension_bias_n"], lag_alpha(step_s, values["tension_lag_s"]),
                          values["tension_saturation_n"]), noise)

    def deliver(self, k: int, command: float) -> float:
        """The tension (N) held over step ``k`` for the law's ``command``."""
        noise = 0.0 if self.noise is None or k >= len(self.noise) else float(self.noise[k])
        return float(actuate(self.a, self.state, k, command, noise))
