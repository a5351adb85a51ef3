"""The simulation-control endpoints, served from threads of their own (rclpy's EventsExecutor,
which runs the suite, cannot wait in a callback for steps that need other nodes' answers). A call
becomes a ``Request`` in the control's queue and a message on the dynamics node's hidden wake
topic, whose callback takes it up in the dynamics node's thread (ros/sim_control/control.py),
while the caller's thread waits for the answer.

The services are on a helper node spun by an EventsExecutor of its own: a call waits for its
answer in the callback, which holds nothing else up (the services answer one call at a time, in
the order they came), and the executor wakes, takes the request and sends the answer in C++. A
MultiThreadedExecutor there (its wait set rebuilt in Python on every wake-up, the callback
handed to a worker thread, each competing for the interpreter with the dynamics node's thread)
made a one-step call from the run's own process 1.7 times as long. The SimulateSteps action
needs an executor that takes a cancel request while its goal runs: it is on a second helper
node, spun by a MultiThreadedExecutor. The helper nodes take no command-line arguments (``use_global_arguments=False``) and serve no parameters: a
``-r __node:=NAME`` renames the dynamics node alone, the helpers are ``NAME_sim_control`` (the
services) and ``NAME_sim_control_action`` beside it.
"""
from __future__ import annotations

import queue
import threading
from dataclasses import dataclass, field
from pathlib import Path

from .. import environment  # noqa: F401  (before rclpy)
from std_msgs.msg import Empty
from rclpy.action import ActionServer, CancelResponse, GoalResponse
from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.executors import MultiThreadedExecutor
from rclpy.node import Node
from rclpy.task import Future
from tether_capture_msgs.action import SimulateSteps
from tether_capture_msgs.msg import Result, SimulatorFeatures, WorldResource
from tether_capture_msgs.srv import LoadWorld

from ...core import InputError
from .. import qos
from ..executable import SPIN_S, events_executor
from .services import FEATURES, SERVICES, STOPPED, not_stopped, result_of


@dataclass
class Request:
    """A call handed from the endpoints' thread to the dynamics node's, and its answer."""
    kind: str
    arg: object = None
    done: threading.Event = field(default_factory=threading.Event)
    result: Result | None = None
    progress: queue.Queue | None = None     # SimulateSteps: completed step counts
    target: int = 0                          # stepping: the step index to reach

    def finish(self, code: int = Result.RESULT_OK, message: str = ""):
        self.result = result_of(code, message)
        self.done.set()


class Endpoints:
    """The services and the action of ``control`` (a SimControl), served from their own thread;
    ``wake``: the dynamics node's wake topic."""

    def __init__(self, control, wake: str):
        self.control = control
        self.closed = False
        node = control.node
        base = node.get_fully_qualified_name()
        # named after the (renamed) dynamics node; the command line's remaps are not for them
        name, ns = node.get_name() + "_sim_control", node.get_namespace() or "/"
        h = self._helper = Node(name, namespace=ns, context=node.context, use_global_arguments=False,
                                start_parameter_services=False)
        self._wake_pub = h.create_publisher(Empty, wake, qos.WAKE)
        self._wake_msg = Empty()
        handlers = {"step_simulation": self._srv_step, "reset_simulation": self._srv_reset,
                    "get_simulation_state": self._srv_get_state, "set_simulation_state": self._srv_set_state,
                    "get_simulator_features": self._srv_features, "load_world": self._srv_load}
        for srv_name, srv in SERVICES:
            h.create_service(srv, f"{base}/{srv_name}", self._counted(srv_name, handlers[srv_name]))
        a = self._action_node = Node(name + "_action", namespace=ns, context=node.context,
                                     use_global_arguments=False, start_parameter_services=False)
        self._action = ActionServer(a, SimulateSteps, f"{base}/simulate_steps", self._act_execute,
                                    goal_callback=lambda _goal: GoalResponse.ACCEPT,
                                    cancel_callback=lambda _goal: CancelResponse.ACCEPT,
                                    callback_group=ReentrantCallbackGroup())
        self._executor = events_executor(node.context)
        self._executor.add_node(h)
        self._action_executor = MultiThreadedExecutor(num_threads=2, context=node.context)
        self._action_executor.add_node(a)
        self._threads = [threading.Thread(target=self._spin_services, name="sim_control", daemon=True),
                         threading.Thread(target=self._spin, args=(self._action_executor,),
                                          name="sim_control_action", daemon=True)]
        for t in self._threads:
            t.start()

    def _spin_services(self):
        """The services' EventsExecutor, SPIN_S at a time until closed (its ``spin()`` polls, taking
        the interpreter from the dynamics node's thread every few milliseconds while idle)."""
        never = Future()
        try:
            while not self.closed and self.control.node.context.ok():
                self._executor.spin_until_future_complete(never, timeout_sec=SPIN_S)
        except Exception:   # the context shut down under it
            if not self.closed:
                raise

    def _spin(self, executor):
        try:
            executor.spin()
        except Exception:   # the context shut down under it
            if not self.closed:
                raise

    def _counted(self, name, cb):
        def call(req, resp):
            self.control.calls[name] = self.control.calls.get(name, 0) + 1
            return cb(req, resp)
        return call

    def put(self, req: Request):
        """Queue a request for the dynamics node's thread and wake it."""
        self.control.requests.put(req)
        self._wake_pub.publish(self._wake_msg)

    def _ask(self, kind, arg=None, progress=None) -> Request:
        """Hand a request to the dynamics node's thread and wait for its answer."""
        req = Request(kind, arg, progress=progress)
        self.put(req)
        while not req.done.wait(0.2):
            if self.closed:
                req.finish(Result.RESULT_OPERATION_FAILED, "the simulation is shutting down")
        return req

    def _srv_step(self, req, resp):
        resp.result = self._ask("step", int(req.steps)).result
        return resp

    def _srv_reset(self, req, resp):
        resp.result = self._ask("reset", int(req.scope)).result
        return resp

    def _srv_get_state(self, _req, resp):
        resp.state.state = self.control.state
        resp.result = result_of()
        return resp

    def _srv_set_state(self, req, resp):
        resp.result = self._ask("set_state", int(req.state.state)).result
        return resp

    def _srv_features(self, _req, resp):
        resp.features.features = [f for f in FEATURES
                                  if self.control.loadable or f not in (SimulatorFeatures.WORLD_LOADING,
                                                                          SimulatorFeatures.WORLD_RESOURCE_STRING)]
        resp.features.custom_info = ("tether_capture tether_dynamics: a tethered planetary-capture flyby; "
                                     "a world is a scenario file (docs/interfaces.md, docs/scenarios.md)")
        return resp

    def _srv_load(self, req, resp):
        if not self.control.loadable:
            resp.result = result_of(Result.RESULT_FEATURE_UNSUPPORTED, "LoadWorld needs the suite's bringup "
                                  "(tether-capture run); this tether_dynamics cannot rebuild its peers")
            return resp
        if self.control.state != STOPPED:      # checked again in the dynamics thread
            resp.result = not_stopped(self.control.state)
            return resp
        scen, world, bad = self._parse_world(req.world_resource)
        if bad is not None:
            resp.result = bad
            return resp
        resp.result = self._ask("load", scen).result
        if resp.result.result == Result.RESULT_OK:
            resp.world = world
        return resp

    @staticmethod
    def _parse_world(res):
        """(scenario, WorldResource, None) or (None, None, the failing Result)."""
        import tempfile

        from ...scenario import load_scenario
        uri, text = res.uri.strip(), res.resource_string
        if not uri and not text.strip():
            return None, None, result_of(LoadWorld.Response.NO_RESOURCE, "world_resource: give uri (a scenario "
                                       "file) or resource_string (its YAML text)")
        if uri:
            path = Path(uri[len("file://"):] if uri.startswith("file://") else uri)
            if not path.is_file():
                return None, None, result_of(Result.RESULT_NOT_FOUND, f"world_resource.uri: no scenario file {path}")
            if path.suffix not in (".yaml", ".yml"):
                return None, None, result_of(LoadWorld.Response.UNSUPPORTED_FORMAT,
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
            return None, None, result_of(LoadWorld.Response.RESOURCE_PARSE_ERROR, f"scenario: {exc}")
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
        req = Request("step", steps, progress=progress)
        self.put(req)
        fb = SimulateSteps.Feedback()
        cancelled = False
        last = None
        while True:
            finished = req.done.is_set()     # read first: the last step's count is queued before it
            if goal.is_cancel_requested and not cancelled:
                cancelled = True
                self.put(Request("cancel", req))
            if self.closed and not finished:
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

    def close(self):
        self.closed = True
        self._action_executor.shutdown(timeout_sec=1.0)
        for t in self._threads:
            t.join(timeout=2.0)
        self._executor.shutdown()
        self._action.destroy()
        self._action_node.destroy_node()
        self._helper.destroy_node()
