"""The tension law of eq (43) as a controller applies it to a sampled state."""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from . import errors, kernels as K


@dataclass(frozen=True)
class TensionDecision:
    tension: float            # N, after clamping
    unsaturated: float        # N, what the law asked for
    saturated: bool


class TensionLaw:
    """u = u0 + k1 (lambda - lambda_c) + k2 lambda' (eq 43), clamped to [T_min, T_max] in N.

    Evaluated by the same kernel as the in-core closed loop, on the state the
    dynamics node published: (true anomaly, nondimensional state).
    """

    def __init__(self, params: np.ndarray, k1: float, k2: float, tension_min: float, tension_max: float):
        self.p = params.copy()
        K.set_length_law(self.p, errors.positive("k1", k1), errors.positive("k2", k2))
        self.tension_min = errors.positive("tension_min_n", tension_min)
        self.tension_max = errors.finite("tension_max_n", tension_max)
        if not self.tension_max > self.tension_min:
            raise errors.InputError("tension_max_n", tension_max, f"> tension_min_n = {tension_min:g}")
        self._node_f = np.zeros(1)
        self._node_lambda = np.ones(1)

    def decide(self, true_anomaly: float, state: np.ndarray, length_ratio_c: float) -> TensionDecision:
        """The clamped tension (N) for commanded length lambda_c = l_c / L."""
        self._node_lambda[0] = length_ratio_c
        y = np.asarray(state, dtype=float)
        t = float(K.control_tension(true_anomaly, y, self.p, self._node_f, self._node_lambda))
        if not math.isfinite(t):
            return TensionDecision(self.tension_min, t, True)
        clamped = min(max(t, self.tension_min), self.tension_max)
        return TensionDecision(clamped, t, clamped != t)
