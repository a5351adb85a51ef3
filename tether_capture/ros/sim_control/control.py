"""``SimControl``: the simulation control of tether_dynamics in the dynamics node's own thread.

Everything that changes the run happens here: the requests the endpoints queue
(ros/sim_control/endpoints.py) are taken up on the wake message, and the dynamics node asks
this class at a few points (``may_advance``, ``may_tick``, ``holding``, ``published``,
``holds_at_end``) and is driven through its public methods (``advance_if_answered``,
``resume``, ``restart``, ``reanchor``, ``end_run``). With no control and no free run the node
has none. Free run: the ``FreeRunMeter`` (ros/sim_control/free_run.py) and /diagnostics.
A run with faults announces each on /diagnostics when it fires (``FaultAnnouncer``).
"""
from __future__ import annotations

import queue
import time

from .. import environment  # noqa: F401  (before rclpy)
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from std_msgs.msg import Empty
from tether_capture_msgs.msg import Result
from tether_capture_msgs.srv import SetSimulationState

from .. import qos, wire
from ..raw_tap import recordable
from .endpoints import Endpoints, Request
from .free_run import FreeRunMeter
from .services import (DIAGNOSTICS_S, FINISH_GRACE_S, PAUSED, PLAYING, QUITTING, RESET_SCOPES, START_STATES,
                       STATE_NAMES, STOPPED, WAKE_NOW_NS, WAKE_TOPIC, not_stopped)


class SimControl:
    """What tether_dynamics needs for simulation control and free-run accounting.

    ``serve``: offer the services and the action (LoadWorld only when ``loadable``: whoever
    built the suite rebuilds it on ``loaded`` when the run ends, ros/bringup.py); ``start_state`` "playing" (as without
    control), "paused" or "stopped": hold after step 0 until told (and then, at the end of the
    flyby, hold there too instead of ending the run, until QUITTING).
    """

    @classmethod
    def attach(cls, node, *, serve: bool, start_state: str = "playing", loadable: bool = False):
        """The node's control, or None when there is nothing to do (lockstep, not served)."""
        if not serve and node.lockstep:
            return None
        return cls(node, serve=serve, start_state=start_state, loadable=loadable)

    def __init__(self, node, *, serve: bool, start_state: str = "playing", loadable: bool = False):
        self.node = node
        self.state = START_STATES[start_state]
        self.start_paused = self.state != PLAYING
        self.loadable = bool(loadable)
        self.budget = 0                    # steps still allowed while paused
        self.stepping: Request | None = None
        self.pending_reset: Request | None = None
        self.reset_since = 0.0
        self.loaded = None                 # the scenario LoadWorld accepted
        self.finish_at = None              # QUITTING or LoadWorld: end the run then (its response left)
        self.held_step = None              # lockstep: the step held with every answer in
        self.quit_requested = False
        self.at_end = False
        self.resets = 0
        self.calls = {}                    # service name -> count (the run's JSON)
        self.requests: queue.Queue = queue.Queue()   # from the endpoints' thread
        self.meter = None
        if not node.lockstep:
            self.meter = FreeRunMeter(node.scen["step_s"], node.scen["real_time_factor"])
            self.diag_pub = node.create_publisher(DiagnosticArray, qos.TOPIC_DIAGNOSTICS, qos.DIAGNOSTICS)
            self._diag_timer = node.create_timer(DIAGNOSTICS_S, self.publish_diagnostics)
        self.endpoints = None
        self._later = None
        if serve:
            wake = node.get_fully_qualified_name() + "/" + WAKE_TOPIC
            node.create_subscription(Empty, wake, lambda _msg: self._take_requests(), qos.WAKE)
            # what waits for a time (a reset's command timeout, QUITTING's grace), armed by the
            # dynamics node's own thread only (a timer reset from another thread blocks while it spins)
            self._later = node.create_timer(1.0, self._take_requests)
            self._later.cancel()
            self.endpoints = Endpoints(self, wake)

    # --- the dynamics node's thread ------------------------------------------------------------
    def _take_requests(self):
        """The queued requests, and what waits (a reset, the end after QUITTING or LoadWorld); run
        on a wake message and when ``_later`` fires, in the dynamics node's thread."""
        self._later.cancel()
        while True:
            try:
                req = self.requests.get_nowait()
            except queue.Empty:
                break
            getattr(self, "_do_" + req.kind)(req)
        if self.pending_reset is not None:
            self._try_reset()
        if self.finish_at is not None and time.monotonic() >= self.finish_at:
            self.finish_at = None
            self.node.end_run()          # QUITTING; or LoadWorld: the bringup rebuilds the suite
        waits = [t for t in (self.finish_at,
                             self.reset_since + self.node.scen["command_timeout_s"] if self.pending_reset else None)
                 if t is not None]
        if waits:
            self._check_at(min(waits))

    def _check_at(self, when: float | None = None):
        """Take up requests again at monotonic time ``when`` (None: right after the current callback)."""
        if self._later is None:
            return
        delay_ns = WAKE_NOW_NS if when is None else max(WAKE_NOW_NS, int((when - time.monotonic()) * 1e9))
        self._later.timer_period_ns = delay_ns
        self._later.reset()

    def _do_step(self, req: Request):
        n, node = req.arg, self.node
        if self.state not in (PAUSED, STOPPED):
            # simulation_interfaces' StepSimulation.srv and SimulateSteps.action (and Gazebo):
            # RESULT_OPERATION_FAILED when not paused
            return req.finish(Result.RESULT_OPERATION_FAILED, f"steps: the simulation is "
                              f"{STATE_NAMES.get(self.state)}; stepping needs PAUSED or STOPPED (SetSimulationState)")
        if self.stepping is not None or self.pending_reset is not None:
            return req.finish(Result.RESULT_INCORRECT_STATE, "a StepSimulation, SimulateSteps or reset is "
                              "in progress")
        left = node.stepper.n_steps - node.stepper.k
        if node.stepper.done or self.at_end:
            return req.finish(Result.RESULT_OPERATION_FAILED, f"the run has ended at step {node.stepper.k}: "
                              "ResetSimulation first")
        if not 1 <= n <= left:
            return req.finish(Result.RESULT_OPERATION_FAILED, f"steps = {n}: allowed [1, {left}] "
                              f"(step {node.stepper.k} of {node.stepper.n_steps})")
        req.target = node.stepper.k + n
        if self.state == STOPPED:      # STOPPED is paused and reset (SimulationState.msg): stepping leaves it PAUSED
            self._set(PAUSED)
        self.stepping = req
        self.budget = n
        self.node.resume()

    def _do_cancel(self, req: Request):
        target = req.arg
        if self.stepping is target:
            self.budget = 0
            self.stepping = None
            target.finish(Result.RESULT_OPERATION_FAILED, f"cancelled at step {self.node.stepper.k}")

    def _do_reset(self, req: Request):
        if req.arg not in RESET_SCOPES:
            return req.finish(Result.RESULT_FEATURE_UNSUPPORTED, f"scope = {req.arg}: time and state reset "
                              f"together only (SCOPE_DEFAULT, SCOPE_ALL or SCOPE_TIME|SCOPE_STATE)")
        if self.pending_reset is not None:
            return req.finish(Result.RESULT_INCORRECT_STATE, "a reset is already in progress")
        self._request_reset(req)

    def _request_reset(self, req: Request):
        if self.stepping is not None:
            self.budget = 0
            self.stepping.finish(Result.RESULT_OPERATION_FAILED, "interrupted by a reset")
            self.stepping = None
        self.pending_reset = req
        self.reset_since = time.monotonic()
        self._try_reset()

    def _try_reset(self):
        """Reset once the current step is answered (lockstep), so that no answer to the old run
        arrives in the new one; after command_timeout_s without the answers, reset anyway."""
        node, req = self.node, self.pending_reset
        if not node.started:                # still waiting for the participants: at step 0 already
            self.pending_reset = None
            if req.kind == "set_state":
                self._set(STOPPED)
            return req.finish()
        if node.lockstep and node.started and not node.stepper.done and not self.at_end:
            held = self.held_step == node.stepper.k
            if not held and time.monotonic() - self.reset_since < node.scen["command_timeout_s"]:
                return                    # may_advance holds step k meanwhile
        self.pending_reset = None
        if req.kind == "set_state":       # STOPPED: a reset that stays stopped
            self._set(STOPPED)
        self.resets += 1
        self.at_end = False
        self.held_step = None
        node.restart()
        node.reanchor()                   # free run: the schedule starts again at step 0
        req.finish()
        if self.state == PLAYING and node.lockstep:
            node.advance_if_answered()

    def _do_set_state(self, req: Request):
        target = req.arg
        if target not in STATE_NAMES:
            return req.finish(Result.RESULT_OPERATION_FAILED, f"state = {target}: allowed STATE_STOPPED (0), "
                              "STATE_PLAYING (1), STATE_PAUSED (2), STATE_QUITTING (3)")
        if target == self.state:
            return req.finish(SetSimulationState.Response.ALREADY_IN_TARGET_STATE,
                              f"already {STATE_NAMES[target]}")
        if target == QUITTING:
            self.quit_requested = True
            self.state = QUITTING
            self.budget = 0
            self.finish_at = time.monotonic() + FINISH_GRACE_S
            return req.finish()
        if self.stepping is not None:
            return req.finish(SetSimulationState.Response.INCORRECT_TRANSITION, "a StepSimulation or "
                              "SimulateSteps is in progress (cancel it, or wait)")
        if target == STOPPED:
            return self._request_reset(req)
        if target == PLAYING and (self.at_end or self.node.stepper.done):
            return req.finish(SetSimulationState.Response.INCORRECT_TRANSITION,
                              f"the run has ended at step {self.node.stepper.k}: ResetSimulation first")
        self._set(target)
        req.finish()

    def _do_load(self, req: Request):
        if self.state != STOPPED:
            req.result = not_stopped(self.state)
            return req.done.set()
        self.loaded = req.arg
        self.finish_at = time.monotonic() + FINISH_GRACE_S
        req.finish()

    def _set(self, state: int):
        was = self.state
        self.state = state
        if state == PLAYING and was != PLAYING:
            self.node.resume()
        elif state != PLAYING and self.meter is not None:
            self.meter.pause()


    # --- hooks called by the dynamics node ------------------------------------------------------
    def holding(self) -> bool:
        """Paused with nothing to do: no step, and no watchdog."""
        return self.at_end or (self.state != PLAYING and self.budget == 0)

    def may_advance(self) -> bool:
        """Lockstep, step k fully answered: may step k+1 be integrated now?"""
        if self.pending_reset is not None:
            self.held_step = self.node.stepper.k
            self._check_at()               # the reset goes ahead after this callback
            return False
        if self.state == PLAYING:
            return True
        if self.budget > 0:
            self.budget -= 1
            return True
        self.held_step = self.node.stepper.k
        return False

    def may_tick(self, now: float) -> bool:
        """Free run: may this tick integrate a step (measured when PLAYING)? False: hold; a
        resume or a reset schedules the next tick (``DynamicsNode.reanchor``)."""
        if self.pending_reset is not None or self.holding():
            return False
        if self.state != PLAYING:
            self.budget -= 1
        else:
            self.meter.tick(now, self.node.stepper.k)
        return True

    def published(self, s):
        """After every published state."""
        req = self.stepping
        if req is not None:
            if req.progress is not None:
                req.progress.put(s.step - (req.target - req.arg))
            if s.step >= req.target or s.finished:
                self.stepping = None
                self.budget = 0
                if s.step >= req.target:
                    req.finish()
                else:
                    req.finish(Result.RESULT_OPERATION_FAILED, f"the run ended at step {s.step}"
                               + (f" with fault {s.fault}" if s.fault else ""))
        if s.finished and self.meter is not None:
            self.publish_diagnostics()

    def holds_at_end(self) -> bool:
        """Started paused: the end of the flyby (or a fault) holds the run, until QUITTING."""
        node = self.node
        if not self.start_paused or self.quit_requested or self.loaded is not None or node.interrupted \
                or node.start_failed:
            return False
        if not self.at_end:
            self.at_end = True
            self.state = PAUSED
            self.budget = 0
        return True

    def publish_diagnostics(self):
        if self.meter is None or not self.node.started:
            return
        arr = DiagnosticArray()
        # on the simulation's time line, as everything else the suite publishes (a bag's timestamps)
        s = self.node.last_state
        arr.header.stamp.sec, arr.header.stamp.nanosec = wire.stamp_parts(s.sim_time if s is not None else 0.0)
        arr.status = [self.meter.status(f"{self.node.get_name()}: free run", self.node.get_fully_qualified_name())]
        self.diag_pub.publish(arr)

    def summary(self) -> dict | None:
        """For the run's JSON: None when nobody used the control (the JSON of such a run is unchanged)."""
        if not self.calls and not self.start_paused:
            return None
        return {"state": STATE_NAMES.get(self.state), "resets": self.resets, "calls": dict(self.calls)}

    def close(self):
        if self.endpoints is not None:
            self.endpoints.close()
            self.endpoints = None


# the faults that end the tether's part in the run (an error); the others degrade it (a warning)
FAULTS_ENDING = ("tether_severed", "release_failure")


class FaultAnnouncer:
    """/diagnostics of the faults of tether_dynamics' run (core/faults.py): one DiagnosticStatus per
    fault when it fires (name ``<node>: fault <kind>``; values kind, t_s, step), stamped with the
    simulation time of the state it fired at, recorded as everything the suite publishes."""

    def __init__(self, node):
        self.node = node
        self.pub = recordable(node, node.create_publisher(DiagnosticArray, qos.TOPIC_DIAGNOSTICS, qos.DIAGNOSTICS))
        self.announced = 0

    def announce(self, fired: list):
        """Publish the entries of ``fired`` not announced yet."""
        new = fired[self.announced:]
        if not new:
            return
        self.announced = len(fired)
        arr = DiagnosticArray()
        arr.header.stamp.sec, arr.header.stamp.nanosec = wire.stamp_parts(new[-1]["t_s"])
        for f in new:
            st = DiagnosticStatus()
            st.name = f"{self.node.get_name()}: fault {f['kind']}"
            st.hardware_id = self.node.get_fully_qualified_name()
            st.level = DiagnosticStatus.ERROR if f["kind"] in FAULTS_ENDING else DiagnosticStatus.WARN
            st.message = f"{f['kind']} at t = {f['t_s']:g} s (step {f['step']})"
            st.values = [KeyValue(key=k, value=repr(f[k])) for k in ("kind", "t_s", "step")]
            arr.status.append(st)
        self.pub.publish(arr)
