"""When to cut the tether: policies on the payload's osculating eccentricity (eq 20)."""
from __future__ import annotations

import math

import numpy as np

from . import errors, schema
from .capture import DESIGN_MARGIN_ECCENTRICITY

POLICIES = schema.RELEASE_POLICIES


def delay_steps(delay_s: float, step_s: float) -> int:
    """The cutter's delay after the monitor's decision in whole steps (the nearest): the scenario's
    release_time_s, a release_delay fault, the Monte Carlo's release time error."""
    return int(round(delay_s / step_s))


# the stream of a noise seed the monitor's e2 estimate draws from (the seed's own stream is the
# actuator's, core/actuator.step_noise): the two noises of one seed are independent
E2_NOISE_STREAM = 1


class ReleaseMonitor:
    """Feed it one (true anomaly, payload eccentricity, step) per step; it says when to release.

    - minimum_eccentricity (default): release at the sampled minimum of e2 once it
      is below the capture threshold. The step whose successor is predicted (by a
      quadratic through the last three samples) to be higher is the minimum, so
      the release happens at the minimum rather than one step after it.
    - first_crossing: the first step with e2 below the threshold.
    - true_anomaly: the first step at or past the given true anomaly (rad).

    With ``e2_noise`` > 0 the policy reads an estimate of e2, not e2: e2 plus ``e2_noise`` times
    a standard normal drawn for each step index from ``noise_seed`` (``estimate_noise``), as
    navigation would give it. The draw of step k is the k-th of one sequence whatever the steps
    the monitor is fed, so the node, the in-core runner and the Monte Carlo's compiled loop see
    the same estimate on the same step.
    """

    def __init__(self, policy: str = "minimum_eccentricity", threshold: float = DESIGN_MARGIN_ECCENTRICITY,
                 true_anomaly: float | None = None, e2_noise: float = 0.0, noise_seed: int = 0):
        self.policy = schema.SCENARIO["release_policy"].choice(policy)
        self.threshold = schema.SCENARIO["capture_eccentricity"].within(threshold)
        if policy == "true_anomaly":
            self.true_anomaly = errors.finite("release_true_anomaly", true_anomaly)
        else:
            self.true_anomaly = None
        self._history: list[float] = []
        self.decided = False
        self.e2_noise = schema.SCENARIO["release_e2_noise"].within(e2_noise)
        self._rng = np.random.default_rng(np.random.SeedSequence(noise_seed, spawn_key=(E2_NOISE_STREAM,)))
        self._draws = np.zeros(0)

    def estimate_noise(self, n: int) -> np.ndarray:
        """The e2 estimate's noise of steps 0 .. n-1 (zeros without ``e2_noise``)."""
        if not self.e2_noise > 0.0:
            return np.zeros(n)
        return self.e2_noise * self._drawn(n)[:n]

    def _drawn(self, n: int) -> np.ndarray:
        """At least n standard normals of the sequence (drawn in blocks: a generator's draws do
        not depend on how they are split)."""
        if self._draws.shape[0] < n:
            self._draws = np.concatenate([self._draws, self._rng.standard_normal(max(n - self._draws.shape[0], 256))])
        return self._draws

    def update(self, true_anomaly: float, e2: float, step: int = 0) -> bool:
        """True exactly once: at the step where the tether is to be cut (``step``: the state's index,
        whose estimate noise is added to ``e2``)."""
        if self.decided:
            return False
        if self.e2_noise > 0.0:
            e2 = e2 + float(self.e2_noise * self._drawn(step + 1)[step])
        if self.policy == "true_anomaly":
            fire = true_anomaly >= self.true_anomaly
        elif self.policy == "first_crossing":
            fire = e2 < self.threshold
        else:
            h = self._history
            h.append(e2)
            if len(h) > 3:
                del h[0]
            fire = False
            if e2 < self.threshold and math.isfinite(e2):
                if len(h) >= 2 and h[-1] > h[-2]:
                    fire = True   # already past the minimum: now is the closest we can do
                elif len(h) == 3:
                    predicted_next = 3.0 * h[2] - 3.0 * h[1] + h[0]
                    fire = predicted_next >= h[2]
        if fire:
            self.decided = True
        return fire
