"""When to cut the tether: policies on the payload's osculating eccentricity (eq 20)."""
from __future__ import annotations

import math

from . import errors, schema
from .capture import DESIGN_MARGIN_ECCENTRICITY

POLICIES = schema.RELEASE_POLICIES


def delay_steps(delay_s: float, step_s: float) -> int:
    """The cutter's delay after the monitor's decision in whole steps (the nearest): the scenario's
    release_time_s, a release_delay fault, the Monte Carlo's release time error."""
    return int(round(delay_s / step_s))


class ReleaseMonitor:
    """Feed it one (step, true anomaly, payload eccentricity) per step; it says when to release.

    - minimum_eccentricity (default): release at the sampled minimum of e2 once it
      is below the capture threshold. The step whose successor is predicted (by a
      quadratic through the last three samples) to be higher is the minimum, so
      the release happens at the minimum rather than one step after it.
    - first_crossing: the first step with e2 below the threshold.
    - true_anomaly: the first step at or past the given true anomaly (rad).
    """

    def __init__(self, policy: str = "minimum_eccentricity", threshold: float = DESIGN_MARGIN_ECCENTRICITY,
                 true_anomaly: float | None = None):
        self.policy = schema.SCENARIO["release_policy"].choice(policy)
        self.threshold = schema.SCENARIO["capture_eccentricity"].within(threshold)
        if policy == "true_anomaly":
            self.true_anomaly = errors.finite("release_true_anomaly", true_anomaly)
        else:
            self.true_anomaly = None
        self._history: list[float] = []
        self.decided = False

    def update(self, true_anomaly: float, e2: float) -> bool:
        """True exactly once: at the step where the tether is to be cut."""
        if self.decided:
            return False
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
