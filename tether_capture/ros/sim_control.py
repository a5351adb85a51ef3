"""Simulation control of tether_dynamics, and free-run deadline accounting.

The services and the action are those of ros-simulation/simulation_interfaces (mirrored in
tether_capture_msgs, same names and fields), under the dynamics node's name:
``<node>/step_simulation``, ``<node>/simulate_steps`` (action), ``<node>/reset_simulation``,
``<node>/get_simulation_state``, ``<node>/set_simulation_state``,
``<node>/get_simulator_features``, ``<node>/load_world``. docs/interfaces.md says what each does.

How it is built. rclpy's EventsExecutor, which runs the suite, calls a service callback once
and sends what it returns: it cannot wait for steps that need other nodes' answers (coroutine
callbacks and guard conditions are not supported by it, and a timer reset from another thread
blocks while it spins). So the endpoints live on a small helper node spun by its own
MultiThreadedExecutor in a thread; a call there becomes a request in a queue and a message on
the dynamics node's hidden ``<node>/_sim_control_wake`` topic, whose callback takes the request
up in the dynamics node's thread at once (no polling), while the caller's thread waits for the
answer. Everything that changes the run happens in the dynamics node's thread. The helper node
takes no command-line arguments (``use_global_arguments=False``) and serves no parameters: a
``-r __node:=NAME`` renames the dynamics node alone, the helper is ``NAME_sim_control`` beside it. The dynamics node asks this class at a few points (``may_advance``, ``may_tick``,
``holding``, ``published``, ``holds_at_end``); with no control and no free run it has none.

``FreeRunMeter`` is the free run's schedule and its account: step n after an anchor (the start,
a resume, a reset) is due at anchor + n * step_s / real_time_factor, whenever the steps before
it ran, so a suite that fell behind runs its late steps back to back until it is on time again.
It measures how late each step starts, how many are late (more than ``LATE_FRACTION`` of a
period), how many missed their deadline (started a whole period or more after it was due), how
many were caught up, and the real-time factor achieved. It goes out on /diagnostics
(diagnostic_msgs/DiagnosticArray, about once a second and at the end) and into the run's JSON.
"""
from __future__ import annotations

import math
import queue
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

from . import environment  # noqa: F401  (before rclpy)
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from std_msgs.msg import Empty
from rclpy.action import ActionServer, CancelResponse, GoalResponse
from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.executors import MultiThreadedExecutor
from rclpy.node import Node
from tether_capture_msgs.action import SimulateSteps
from tether_capture_msgs.msg import Result, SimulationState, SimulatorFeatures, WorldResource
from tether_capture_msgs.srv import (GetSimulationState, GetSimulatorFeatures, LoadWorld, ResetSimulation,
                                     SetSimulationState, StepSimulation)

from ..core import InputError
from . import qos, wire

STOPPED, PLAYING, PAUSED, QUITTING = (SimulationState.STATE_STOPPED, SimulationState.STATE_PLAYING,
                                      SimulationState.STATE_PAUSED, SimulationState.STATE_QUITTING)
START_STATES = {"playing": PLAYING, "paused": PAUSED, "stopped": STOPPED}
STATE_NAMES = {STOPPED: "STOPPED", PLAYING: "PLAYING", PAUSED: "PAUSED", QUITTING: "QUITTING"}
# SIMULATION_RESET_TIME and _STATE are not offered: time and state reset together (RESET_SCOPES)
FEATURES = (SimulatorFeatures.SIMULATION_RESET, SimulatorFeatures.SIMULATION_STATE_GETTING,
            SimulatorFeatures.SIMULATION_STATE_SETTING, SimulatorFeatures.SIMULATION_STATE_PAUSE,
            SimulatorFeatures.STEP_SIMULATION_SINGLE, SimulatorFeatures.STEP_SIMULATION_MULTIPLE,
            SimulatorFeatures.STEP_SIMULATION_ACTION, SimulatorFeatures.WORLD_LOADING,
            SimulatorFeatures.WORLD_RESOURCE_STRING)
# ResetSimulation: time and state go back together (the flyby's state is defined at its time:
# a state of step k at the time of step 0, or the reverse, is no state of this scenario); there
# is nothing spawned to remove
RESET_SCOPES = (ResetSimulation.Request.SCOPE_DEFAULT, ResetSimulation.Request.SCOPE_ALL,
                ResetSimulation.Request.SCOPE_TIME | ResetSimulation.Request.SCOPE_STATE)

# the services, under the dynamics node's name (the action: simulate_steps)
SERVICES = (("step_simulation", StepSimulation), ("reset_simulation", ResetSimulation),
            ("get_simulation_state", GetSimulationState), ("set_simulation_state", SetSimulationState),
            ("get_simulator_features", GetSimulatorFeatures), ("load_world", LoadWorld))

WAKE_TOPIC = "_sim_control_wake"   # under the dynamics node's name; hidden (a leading underscore)
WAKE_NOW_NS = 1000       # a deferred request check runs after the executor's current callback
DIAGNOSTICS_S = 1.0      # free run: /diagnostics period (wall time)
FINISH_GRACE_S = 0.3     # QUITTING, LoadWorld: time for the response to leave before the run ends
LATE_FRACTION = 0.1      # a step is late when it starts more than this part of a period after it was due


def _result(code: int = Result.RESULT_OK, message: str = "") -> Result:
    r = Result()
    r.result = code
    r.error_message = message
    return r


# --- free-run schedule and deadline accounting -----------------------------------------------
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


# --- requests from the control thread to the dynamics node's thread ---------------------------
@dataclass
class _Request:
    kind: str
    arg: object = None
    done: threading.Event = field(default_factory=threading.Event)
    result: Result | None = None
    progress: queue.Queue | None = None     # SimulateSteps: completed step counts
    target: int = 0                          # stepping: the step index to reach

    def finish(self, code: int = Result.RESULT_OK, message: str = ""):
        self.result = _result(code, message)
        self.done.set()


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
        self.stepping: _Request | None = None
        self.pending_reset: _Request | None = None
        self.reset_since = 0.0
        self.loaded = None                 # the scenario LoadWorld accepted
        self.finish_at = None              # QUITTING or LoadWorld: end the run then (its response left)
        self.held_step = None              # lockstep: the step held with every answer in
        self.quit_requested = False
        self.at_end = False
        self.resets = 0
        self.calls = {}                    # service name -> count (the run's JSON)
        self._requests: queue.Queue = queue.Queue()
        self._closed = False
        self.meter = None
        if not node.lockstep:
            self.meter = FreeRunMeter(node.scen["step_s"], node.scen["real_time_factor"])
            self.diag_pub = node.create_publisher(DiagnosticArray, qos.TOPIC_DIAGNOSTICS, qos.DIAGNOSTICS)
            self._diag_timer = node.create_timer(DIAGNOSTICS_S, self.publish_diagnostics)
        self._helper = self._executor = self._thread = None
        self._later = None
        if serve:
            wake = node.get_fully_qualified_name() + "/" + WAKE_TOPIC
            node.create_subscription(Empty, wake, lambda _msg: self._take_requests(), qos.WAKE)
            # what waits for a time (a reset's command timeout, QUITTING's grace), armed by the
            # dynamics node's own thread only (a timer reset from another thread blocks while it spins)
            self._later = node.create_timer(1.0, self._take_requests)
            self._later.cancel()
            self._serve(wake)

    # --- the endpoints (helper node, its own thread) -----------------------------------------
    def _serve(self, wake: str):
        node = self.node
        base = node.get_fully_qualified_name()
        # named after the (renamed) dynamics node; the command line's remaps are not for it
        self._helper = Node(node.get_name() + "_sim_control", namespace=node.get_namespace() or "/",
                            context=node.context, use_global_arguments=False, start_parameter_services=False)
        group = ReentrantCallbackGroup()
        h = self._helper
        self._wake_pub = h.create_publisher(Empty, wake, qos.WAKE)
        self._wake_msg = Empty()
        handlers = {"step_simulation": self._srv_step, "reset_simulation": self._srv_reset,
                    "get_simulation_state": self._srv_get_state, "set_simulation_state": self._srv_set_state,
                    "get_simulator_features": self._srv_features, "load_world": self._srv_load}
        for name, srv in SERVICES:
            h.create_service(srv, f"{base}/{name}", self._counted(name, handlers[name]), callback_group=group)
        self._action = ActionServer(h, SimulateSteps, f"{base}/simulate_steps", self._act_execute,
                                    goal_callback=lambda _goal: GoalResponse.ACCEPT,
                                    cancel_callback=lambda _goal: CancelResponse.ACCEPT, callback_group=group)
        self._executor = MultiThreadedExecutor(num_threads=2, context=node.context)
        self._executor.add_node(h)
        self._thread = threading.Thread(target=self._spin, name="sim_control", daemon=True)
        self._thread.start()

    def _spin(self):
        try:
            self._executor.spin()
        except Exception:   # the context shut down under it
            if not self._closed:
                raise

    def _counted(self, name, cb):
        def call(req, resp):
            self.calls[name] = self.calls.get(name, 0) + 1
            return cb(req, resp)
        return call

    def _put(self, req: _Request):
        """Queue a request for the dynamics node's thread and wake it."""
        self._requests.put(req)
        self._wake_pub.publish(self._wake_msg)

    def _ask(self, kind, arg=None, progress=None) -> _Request:
        """Hand a request to the dynamics node's thread and wait for its answer."""
        req = _Request(kind, arg, progress=progress)
        self._put(req)
        while not req.done.wait(0.2):
            if self._closed:
                req.finish(Result.RESULT_OPERATION_FAILED, "the simulation is shutting down")
        return req

    def _srv_step(self, req, resp):
        resp.result = self._ask("step", int(req.steps)).result
        return resp

    def _srv_reset(self, req, resp):
        resp.result = self._ask("reset", int(req.scope)).result
        return resp

    def _srv_get_state(self, _req, resp):
        resp.state.state = self.state
        resp.result = _result()
        return resp

    def _srv_set_state(self, req, resp):
        resp.result = self._ask("set_state", int(req.state.state)).result
        return resp

    def _srv_features(self, _req, resp):
        resp.features.features = [f for f in FEATURES
                                  if self.loadable or f not in (SimulatorFeatures.WORLD_LOADING,
                                                                          SimulatorFeatures.WORLD_RESOURCE_STRING)]
        resp.features.custom_info = ("tether_capture tether_dynamics: a tethered planetary-capture flyby; "
                                     "a world is a scenario file (docs/interfaces.md, docs/scenarios.md)")
        return resp

    def _srv_load(self, req, resp):
        if not self.loadable:
            resp.result = _result(Result.RESULT_FEATURE_UNSUPPORTED, "LoadWorld needs the suite's bringup "
                                  "(tether-capture run); this tether_dynamics cannot rebuild its peers")
            return resp
        if self.state != STOPPED:      # checked again in the dynamics thread
            resp.result = self._not_stopped()
            return resp
        scen, world, bad = self._parse_world(req.world_resource)
        if bad is not None:
            resp.result = bad
            return resp
        resp.result = self._ask("load", scen).result
        if resp.result.result == Result.RESULT_OK:
            resp.world = world
        return resp

    def _not_stopped(self) -> Result:
        return _result(Result.RESULT_INCORRECT_STATE, f"LoadWorld needs STOPPED (the simulation is "
                       f"{STATE_NAMES.get(self.state)}): SetSimulationState to STATE_STOPPED first")

    @staticmethod
    def _parse_world(res):
        """(scenario, WorldResource, None) or (None, None, the failing Result)."""
        import tempfile

        from ..scenario import load_scenario
        uri, text = res.uri.strip(), res.resource_string
        if not uri and not text.strip():
            return None, None, _result(LoadWorld.Response.NO_RESOURCE, "world_resource: give uri (a scenario "
                                       "file) or resource_string (its YAML text)")
        if uri:
            path = Path(uri[len("file://"):] if uri.startswith("file://") else uri)
            if not path.is_file():
                return None, None, _result(Result.RESULT_NOT_FOUND, f"world_resource.uri: no scenario file {path}")
            if path.suffix not in (".yaml", ".yml"):
                return None, None, _result(LoadWorld.Response.UNSUPPORTED_FORMAT,
                                           f"world_resource.uri: {path.name} is not a scenario (.yaml) file")
            name = path.stem
        else:
            tmp = tempfile.NamedTemporaryFile("w", suffix=".yaml", prefix="tether_capture_world_", delete=False)
            with tmp:
                tmp.write(text)
            path, name = Path(tmp.name), "resource_string"
        try:
            scen = load_scenario(path)
        except (InputError, OSError, ValueError) as exc:
            return None, None, _result(LoadWorld.Response.RESOURCE_PARSE_ERROR, f"scenario: {exc}")
        finally:
            if not uri:
                path.unlink(missing_ok=True)
        world = WorldResource()
        world.name = name
        world.world_resource = res
        world.description = f"{scen['planet']} flyby, {scen['mode']}, step_s {scen['step_s']:g} s"
        world.tags = [scen["planet"], scen["mode"], "tension-controlled" if scen["controller"] else "rigid"]
        return scen, world, None

    def _act_execute(self, goal):
        steps = int(goal.request.steps)
        progress = queue.Queue()
        req = _Request("step", steps, progress=progress)
        self._put(req)
        fb = SimulateSteps.Feedback()
        cancelled = False
        last = None
        while True:
            finished = req.done.is_set()     # read first: the last step's count is queued before it
            if goal.is_cancel_requested and not cancelled:
                cancelled = True
                self._put(_Request("cancel", req))
            if self._closed and not finished:
                req.finish(Result.RESULT_OPERATION_FAILED, "the simulation is shutting down")
            done = last
            try:
                done = progress.get(timeout=0.05)
                while True:                  # only the latest count matters
                    done = progress.get_nowait()
            except queue.Empty:
                pass
            if done is not None and done != last:
                last = fb.completed_steps = done
                fb.remaining_steps = max(0, steps - done)
                goal.publish_feedback(fb)
            if finished:
                break
        out = SimulateSteps.Result()
        out.result = req.result
        if cancelled and req.result.result != Result.RESULT_OK:
            goal.canceled()
        elif req.result.result == Result.RESULT_OK:
            goal.succeed()
        else:
            goal.abort()
        return out

    # --- the dynamics node's thread ------------------------------------------------------------
    def _take_requests(self):
        """The queued requests, and what waits (a reset, the end after QUITTING or LoadWorld); run
        on a wake message and when ``_later`` fires, in the dynamics node's thread."""
        self._later.cancel()
        while True:
            try:
                req = self._requests.get_nowait()
            except queue.Empty:
                break
            getattr(self, "_do_" + req.kind)(req)
        if self.pending_reset is not None:
            self._try_reset()
        if self.finish_at is not None and time.monotonic() >= self.finish_at:
            self.finish_at = None
            self.node._finish()          # QUITTING; or LoadWorld: the bringup rebuilds the suite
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

    def _do_step(self, req: _Request):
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
        self._resume()

    def _do_cancel(self, req: _Request):
        target = req.arg
        if self.stepping is target:
            self.budget = 0
            self.stepping = None
            target.finish(Result.RESULT_OPERATION_FAILED, f"cancelled at step {self.node.stepper.k}")

    def _do_reset(self, req: _Request):
        if req.arg not in RESET_SCOPES:
            return req.finish(Result.RESULT_FEATURE_UNSUPPORTED, f"scope = {req.arg}: time and state reset "
                              f"together only (SCOPE_DEFAULT, SCOPE_ALL or SCOPE_TIME|SCOPE_STATE)")
        if self.pending_reset is not None:
            return req.finish(Result.RESULT_INCORRECT_STATE, "a reset is already in progress")
        self._request_reset(req)

    def _request_reset(self, req: _Request):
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
            node._try_advance()

    def _do_set_state(self, req: _Request):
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

    def _do_load(self, req: _Request):
        if self.state != STOPPED:
            req.result = self._not_stopped()
            return req.done.set()
        self.loaded = req.arg
        self.finish_at = time.monotonic() + FINISH_GRACE_S
        req.finish()

    def _set(self, state: int):
        was = self.state
        self.state = state
        if state == PLAYING and was != PLAYING:
            self._resume()
        elif state != PLAYING and self.meter is not None:
            self.meter.pause()

    def _resume(self):
        """Stepping again (PLAYING, or a step budget): the watchdog's wait starts now."""
        node = self.node
        node._published_wall = time.monotonic()
        node.reanchor()                   # free run: the schedule starts now (the wait was no lateness)
        if node.lockstep and node.started:
            node._try_advance()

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
        self._closed = True
        if self._executor is not None:
            self._executor.shutdown(timeout_sec=1.0)
            self._thread.join(timeout=2.0)
            self._action.destroy()
            self._helper.destroy_node()
            self._executor = None
