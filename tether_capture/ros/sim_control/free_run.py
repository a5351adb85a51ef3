"""The free run's schedule and its account (``FreeRunMeter``).

Step n after an anchor (the start, a resume, a reset) is due at anchor + n * step_s /
real_time_factor, whenever the steps before it ran, so a suite that fell behind runs its late
steps back to back until it is on time again. The meter measures how late each step starts, how
many are late (more than ``LATE_FRACTION`` of a period), how many missed their deadline (started
a whole period or more after it was due), how many were caught up, and the real-time factor
achieved; it goes out on /diagnostics (ros/sim_control/control.py) and into the run's JSON.
"""
from __future__ import annotations

import math

from .. import environment  # noqa: F401  (before rclpy)
from diagnostic_msgs.msg import DiagnosticStatus, KeyValue

LATE_FRACTION = 0.1      # a step is late when it starts more than this part of a period after it was due


class FreeRunMeter:
    """The free run's schedule, and how well each step kept it.

    Schedule: ``anchor(now, k)`` (the start, a resume, a reset) fixes the time line: the step
    from state k + n to k + n + 1 is due at ``now + (n + 1) * period`` whenever the steps before
    it ran. ``delay(now, k)`` is how long the node waits before the step from state k: 0 when
    it is already due (a late suite catches up, running its steps back to back), never a
    fraction of a period added to the last step's actual time (that drifts).

    Account: ``tick(now, k)`` (just before the step from state k, while PLAYING) measures how
    late it started (``now - due``, never negative); a step is late beyond ``LATE_FRACTION`` of a
    period, a deadline miss at a whole period or more; ``caught_up_steps`` started at once because
    they were already due. The achieved real-time factor is simulated over wall time from each
    anchor to its last step (pauses left out).
    """

    def __init__(self, step_s: float, real_time_factor: float):
        self.step_s = float(step_s)
        self.target = float(real_time_factor)
        self.period_s = self.step_s / self.target
        self.lateness = []           # s, one per measured step
        self.late_steps = 0
        self.deadline_misses = 0
        self.caught_up_steps = 0     # measured steps already due when the last one ended
        self.max_steps_behind = 0    # the most whole periods a measured step started late
        self.sim_s = 0.0             # simulated time stepped while measured
        self.wall_s = 0.0            # wall time those steps took (anchor to the last step)
        self._anchor = None          # (wall, state index) of the current segment
        self._last = None            # (wall, state index) of its last measured step
        self._at_once = False        # the last delay() was 0: the next step runs back to back

    def anchor(self, now: float, k: int):
        """From now on the step from state k + n is due at now + (n + 1) * period."""
        self._close_segment()
        self._anchor = (now, k)

    def pause(self):
        """Playing stopped (PAUSED, STOPPED): the wait that follows is not lateness."""
        self._close_segment()
        self._anchor = None

    def _close_segment(self):
        if self._anchor is not None and self._last is not None:
            self.sim_s += (self._last[1] + 1 - self._anchor[1]) * self.step_s
            self.wall_s += self._last[0] - self._anchor[0]
        self._last = None

    def due(self, k: int) -> float:
        """Wall time at which the step from state k is due (an anchor must be set)."""
        return self._anchor[0] + (k + 1 - self._anchor[1]) * self.period_s

    def delay(self, now: float, k: int) -> float:
        """How long to wait before the step from state k: 0 if it is due already."""
        wait = self.due(k) - now
        self._at_once = wait <= 0.0
        return max(0.0, wait)

    def tick(self, now: float, k: int):
        late = max(0.0, now - self.due(k))
        self.lateness.append(late)
        if late > LATE_FRACTION * self.period_s:
            self.late_steps += 1
        if late >= self.period_s:
            self.deadline_misses += 1
            self.max_steps_behind = max(self.max_steps_behind, int(late // self.period_s))
        if self._at_once:
            self.caught_up_steps += 1
        self._last = (now, k)

    def summary(self) -> dict:
        sim_s, wall_s = self.sim_s, self.wall_s
        if self._anchor is not None and self._last is not None:
            sim_s += (self._last[1] + 1 - self._anchor[1]) * self.step_s
            wall_s += self._last[0] - self._anchor[0]
        lat = sorted(self.lateness)
        n = len(lat)

        def quantile(q):
            return lat[min(n - 1, max(0, int(math.ceil(q * n)) - 1))] if n else 0.0
        return {"target_real_time_factor": self.target, "step_period_s": self.period_s,
                "achieved_real_time_factor": sim_s / wall_s if wall_s > 0 else None,
                "measured_steps": n, "late_steps": self.late_steps, "deadline_misses": self.deadline_misses,
                "caught_up_steps": self.caught_up_steps, "max_steps_behind": self.max_steps_behind,
                "late_threshold_s": LATE_FRACTION * self.period_s,
                "max_lateness_s": lat[-1] if n else 0.0, "mean_lateness_s": sum(lat) / n if n else 0.0,
                "p50_lateness_s": quantile(0.5), "p99_lateness_s": quantile(0.99)}

    def status(self, name: str, hardware_id: str) -> DiagnosticStatus:
        s = self.summary()
        st = DiagnosticStatus()
        st.name = name
        st.hardware_id = hardware_id
        st.level = DiagnosticStatus.OK if s["deadline_misses"] == 0 else DiagnosticStatus.WARN
        achieved = s["achieved_real_time_factor"]
        st.message = (f"real-time factor {achieved:.4g} of {self.target:g}" if achieved is not None
                      else f"real-time factor {self.target:g}: no step measured yet") + \
            f", {s['deadline_misses']} deadline misses, {s['late_steps']} late steps of {s['measured_steps']}"
        st.values = [KeyValue(key=k, value="" if v is None else repr(v)) for k, v in s.items()]
        return st
