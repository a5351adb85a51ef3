"""A flight-software rig: drives a running suite through its simulation-control services.

It is the outside client the services are for, in a process of its own: it subscribes to the
suite's ``tether_state`` (serialized bytes, as published), calls the services and the
SimulateSteps action of ``tether_dynamics`` (ros/sim_control/) and reports what it saw.

    python -m tether_capture.tools.sim_rig --namespace /rig lockstep   # reset, step 100, step to release, x2
    python -m tether_capture.tools.sim_rig --namespace /rig pause      # play a paused free run, pause, hold, play on

against a suite started paused in that namespace, e.g. ``tether-capture run S.yaml --paused --namespace /rig``
(for ``pause`` also ``--real-time-factor X``; without ``--namespace`` the rig's default ``/`` finds a
``--paused`` run, but a run not started paused lives in a private namespace no rig reaches).

Each script prints one JSON object (the test reads it: test/ros/test_sim_control.py) and ends the
suite with STATE_QUITTING. Nothing here imports the physics core.
"""
from __future__ import annotations

import argparse
import hashlib
import json
import sys
import time

from tether_capture.ros import environment  # noqa: F401  (before rclpy)

import rclpy
from rclpy.action import ActionClient
from rclpy.node import Node
from rclpy.serialization import deserialize_message
from rosgraph_msgs.msg import Clock
from tether_capture_msgs.action import SimulateSteps
from tether_capture_msgs.msg import Resource, Result, SimulationState, TetherState
from tether_capture_msgs.srv import ResetSimulation

from tether_capture.ros import qos
from tether_capture.ros.sim_control import SERVICES as SIM_CONTROL_SERVICES

SERVICES = dict(SIM_CONTROL_SERVICES)   # the dynamics node's one table: name -> service type


# Queries: asking again is harmless. Fast DDS's service waits only 100 ms for its reply writer to
# match the client's reply reader and otherwise drops the answer (ros2/rmw_fastrtps#842), which a
# busy machine's discovery can exceed, so a query unanswered after QUERY_RETRY_S is asked again.
# A command (step, reset, set state, load) is sent once: sent twice it would act twice.
QUERIES = frozenset({"get_simulator_features", "get_simulation_state"})
QUERY_RETRY_S = 2.0


class RigError(RuntimeError):
    pass


class SimRig(Node):
    """Service and action clients for one tether_dynamics, and every state it publishes."""

    def __init__(self, context, namespace: str = "/", dynamics: str = "tether_dynamics", timeout_s: float = 60.0):
        ns = "/" + namespace.strip("/") if namespace.strip("/") else ""
        super().__init__("flight_software_rig", namespace=ns or "/", context=context)
        base = f"{ns}/{dynamics}"
        self.timeout_s = timeout_s
        self.clients_ = {name: self.create_client(srv, f"{base}/{name}") for name, srv in SERVICES.items()}
        self.action = ActionClient(self, SimulateSteps, f"{base}/simulate_steps")
        self.raw: list = []             # every state, serialized as it arrived
        self.clock: list = []           # every tick of the run's clock (NS/clock: a namespaced run's own), ns
        self.create_subscription(TetherState, qos.TOPIC_STATE, self.raw.append, qos.STREAM, raw=True)
        self.create_subscription(Clock, ns + qos.TOPIC_CLOCK, lambda m: self.clock.append(
            m.clock.sec * 1_000_000_000 + m.clock.nanosec), qos.CLOCK)
        from tether_capture.ros.executable import events_executor
        self.executor_ = events_executor(context)
        self.executor_.add_node(self)

    # --- plumbing ------------------------------------------------------------------------------
    def spin_until(self, done, what: str, timeout_s: float | None = None):
        end = time.monotonic() + (self.timeout_s if timeout_s is None else timeout_s)
        while not done():
            if time.monotonic() > end:
                raise RigError(f"timed out waiting for {what}")
            self.executor_.spin_once(timeout_sec=0.02)

    def spin_for(self, seconds: float):
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.executor_.spin_once(timeout_sec=0.02)

    def wait_for_services(self):
        """Every service and the action discovered, then one answered query of each kind: the
        server has then matched this rig's reply readers too (their discovery travels together),
        so that the first command's answer is not lost."""
        for name, c in self.clients_.items():
            self.spin_until(c.service_is_ready, f"service {c.srv_name}")
        self.spin_until(self.action.server_is_ready, "the simulate_steps action server")
        for name in sorted(QUERIES):
            self.call(name)

    def call(self, name: str, **fields):
        req = SERVICES[name].Request()
        for k, v in fields.items():
            setattr(req, k, v)
        client = self.clients_[name]
        end = time.monotonic() + self.timeout_s
        while True:
            fut = client.call_async(req)
            left = end - time.monotonic()
            try:
                self.spin_until(fut.done, f"the answer of {name}",
                                timeout_s=min(QUERY_RETRY_S, left) if name in QUERIES else left)
                return fut.result()
            except RigError:
                client.remove_pending_request(fut)
                if name not in QUERIES or time.monotonic() >= end:
                    raise

    def state(self, i: int = -1) -> TetherState:
        return deserialize_message(self.raw[i], TetherState)

    def wait_for_step(self, step: int):
        """Until the state of ``step`` has arrived (it may come after the service's answer)."""
        self.spin_until(lambda: self.raw and self.state().step >= step, f"the state of step {step}")

    # --- the calls, with their result codes -------------------------------------------------------
    def step(self, steps: int) -> Result:
        return self.call("step_simulation", steps=steps).result

    def reset(self, scope: int = ResetSimulation.Request.SCOPE_DEFAULT) -> Result:
        return self.call("reset_simulation", scope=scope).result

    def sim_state(self) -> int:
        return self.call("get_simulation_state").state.state

    def set_state(self, state: int) -> Result:
        req = SimulationState()
        req.state = state
        return self.call("set_simulation_state", state=req).result

    def load(self, uri: str = "", text: str = ""):
        return self.call("load_world", world_resource=Resource(uri=uri, resource_string=text))

    def simulate_steps(self, steps: int):
        """The SimulateSteps action: (result, feedback completed_steps as they came)."""
        feedback = []
        goal = self.action.send_goal_async(SimulateSteps.Goal(steps=steps),
                                           feedback_callback=lambda m: feedback.append(m.feedback.completed_steps))
        self.spin_until(goal.done, "the goal's acceptance")
        res = goal.result().get_result_async()
        self.spin_until(res.done, "the SimulateSteps result")
        result = res.result().result.result
        if result.result == Result.RESULT_OK:     # feedback and result travel apart: the last may lag
            self.spin_until(lambda: feedback and feedback[-1] == steps, "the last feedback", timeout_s=5.0)
        return result, feedback


def _digest(raws) -> str:
    h = hashlib.sha256()
    for r in raws:
        h.update(bytes(r))
    return h.hexdigest()


def _expect(ok: bool, what: str):
    if not ok:
        raise RigError(what)


def lockstep_script(rig: SimRig, passes: int = 2, first: int = 100, chunk: int = 25, world: str = "") -> dict:
    """Reset, step ``first``, read the state, step to the release (SimulateSteps of ``chunk``),
    reset again; ``passes`` times. In the second pass, calls with bad arguments. Then, with a
    ``world`` (a scenario file), stop and load it."""
    out = {"passes": [], "bad_calls": {}}
    rig.wait_for_services()
    out["features"] = list(rig.call("get_simulator_features").features.features)
    out["state_at_start"] = rig.sim_state()
    for p in range(passes):
        r = rig.reset()
        _expect(r.result == Result.RESULT_OK, f"reset: {r.error_message}")
        rig.spin_until(lambda: rig.raw and rig.state().step == 0, "the state of step 0 after the reset")
        start = len(rig.raw) - 1
        r = rig.step(first)
        _expect(r.result == Result.RESULT_OK, f"step {first}: {r.error_message}")
        rig.wait_for_step(first)
        after_first = rig.state()
        record = {"after_first": {"step": after_first.step, "true_anomaly": after_first.true_anomaly,
                                  "sim_time_ns": after_first.header.stamp.sec * 10**9 + after_first.header.stamp.nanosec},
                  "state_after_first": rig.sim_state(), "feedback": []}
        if p == 1:
            out["bad_calls"] = bad_calls(rig)
        while not rig.state().released and not rig.state().finished:
            k = rig.state().step
            code, fb = rig.simulate_steps(chunk)
            _expect(code.result == Result.RESULT_OK, f"simulate_steps at step {k}: {code.error_message}")
            rig.wait_for_step(k + chunk)
            record["feedback"].append(fb)
        stream = rig.raw[start:]
        steps = [deserialize_message(r, TetherState).step for r in stream]
        record.update({"states": len(stream), "first_step": steps[0], "last_step": steps[-1],
                       "contiguous": steps == list(range(steps[0], steps[-1] + 1)),
                       "release_step": next((s.step for s in map(lambda r: deserialize_message(r, TetherState), stream)
                                             if s.released), None),
                       "sha256": _digest(stream),
                       # without the transport's padding (up to 3 zero bytes), to compare with another process
                       "sha256_unpadded": _digest(r.rstrip(b"\0") for r in map(bytes, stream))})
        out["passes"].append(record)
    out["identical"] = len({p["sha256"] for p in out["passes"]}) == 1
    if world:
        out["load"] = load_script(rig, world)
    r = rig.set_state(SimulationState.STATE_QUITTING)
    out["quit"] = r.result
    return out


def bad_calls(rig: SimRig) -> dict:
    """Calls a rig could get wrong; each answer's code, and whether the simulation moved."""
    before = (len(rig.raw), rig.state().step, rig.sim_state())
    codes = {}
    r = rig.step(0)
    codes["step_simulation steps=0"] = (r.result, r.error_message)
    r = rig.step(10**9)
    codes["step_simulation steps=1e9"] = (r.result, r.error_message)
    r = rig.set_state(42)
    codes["set_simulation_state state=42"] = (r.result, r.error_message)
    for scope in ("SCOPE_SPAWNED", "SCOPE_TIME", "SCOPE_STATE"):
        r = rig.reset(getattr(ResetSimulation.Request, scope))
        codes[f"reset_simulation scope={scope}"] = (r.result, r.error_message)
    r = rig.load(uri="/nonexistent/scenario.yaml").result
    codes["load_world while paused"] = (r.result, r.error_message)
    r = rig.set_state(SimulationState.STATE_PAUSED)
    codes["set_simulation_state PAUSED when paused"] = (r.result, r.error_message)
    rig.spin_for(0.3)                     # anything published in answer would have arrived
    after = (len(rig.raw), rig.state().step, rig.sim_state())
    return {"codes": codes, "unchanged": before == after, "before": before, "after": after}


def load_script(rig: SimRig, world: str) -> dict:
    """STOPPED, LoadWorld with bad resources, then ``world``: the suite comes back stopped on it."""
    out = {"codes": {}}
    r = rig.set_state(SimulationState.STATE_STOPPED)
    _expect(r.result == Result.RESULT_OK, f"stop: {r.error_message}")
    rig.spin_until(lambda: rig.state().step == 0, "step 0 after STOPPED")
    out["state_after_stop"] = rig.sim_state()
    # STOPPED is paused and reset: stepping from it steps, and leaves it PAUSED
    r = rig.step(2)
    rig.wait_for_step(2)
    out["step_from_stopped"] = (r.result, r.error_message, rig.state().step, rig.sim_state())
    r = rig.set_state(SimulationState.STATE_STOPPED)
    _expect(r.result == Result.RESULT_OK, f"stop: {r.error_message}")
    rig.spin_until(lambda: rig.state().step == 0, "step 0 after STOPPED again")
    for what, kw in (("uri=missing", {"uri": "/nonexistent/scenario.yaml"}), ("empty", {}),
                     ("bad yaml", {"text": "/**: {ros__parameters: {planet: pluto}}"})):
        r = rig.load(**kw).result
        out["codes"][what] = (r.result, r.error_message)
    before = rig.state()
    resp = rig.load(uri=world)
    out["result"] = (resp.result.result, resp.result.error_message)
    out["world"] = {"name": resp.world.name, "tags": list(resp.world.tags), "description": resp.world.description}
    c = rig.clients_["get_simulation_state"]
    rig.spin_until(lambda: not c.service_is_ready(), "the old suite to go")
    rig.wait_for_services()
    out["state_after_load"] = rig.sim_state()
    n = len(rig.raw)
    r = rig.reset()
    _expect(r.result == Result.RESULT_OK, f"reset after the load: {r.error_message}")
    rig.spin_until(lambda: len(rig.raw) > n and rig.state().step == 0, "step 0 of the loaded world")
    out["theta_before"], out["theta_after"] = before.theta, rig.state().theta
    return out


def pause_script(rig: SimRig, pause_at: int = 20, hold_s: float = 0.5) -> dict:
    """A free run started paused: play, pause it, hold, check nothing moved, play on to the end."""
    rig.wait_for_services()
    r = rig.set_state(SimulationState.STATE_PLAYING)
    _expect(r.result == Result.RESULT_OK, f"play: {r.error_message}")
    rig.wait_for_step(pause_at)
    r = rig.step(1)                       # not paused: refused
    step_while_playing = (r.result, r.error_message)
    r = rig.set_state(SimulationState.STATE_PAUSED)
    _expect(r.result == Result.RESULT_OK, f"pause: {r.error_message}")
    rig.spin_for(0.2)                     # the last step before the pause arrives
    held = (len(rig.raw), rig.state().step, len(rig.clock), rig.clock[-1] if rig.clock else None)
    rig.spin_for(hold_s)
    after = (len(rig.raw), rig.state().step, len(rig.clock), rig.clock[-1] if rig.clock else None)
    state_paused = rig.sim_state()
    r = rig.set_state(SimulationState.STATE_PLAYING)
    _expect(r.result == Result.RESULT_OK, f"play: {r.error_message}")
    rig.spin_until(lambda: rig.state().finished, "the end of the run")
    steps = [deserialize_message(x, TetherState).step for x in rig.raw]
    out = {"held": held, "after_hold": after, "state_while_paused": state_paused,
           "steps_first_last": (steps[0], steps[-1]), "contiguous": steps == list(range(steps[0], steps[-1] + 1)),
           "resumed_at": steps[held[0]] if len(steps) > held[0] else None, "step_while_playing": step_while_playing}
    out["state_at_end"] = rig.sim_state()
    out["quit"] = rig.set_state(SimulationState.STATE_QUITTING).result
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m tether_capture.tools.sim_rig", description=__doc__.splitlines()[0])
    ap.add_argument("script", choices=("lockstep", "pause"))
    ap.add_argument("--namespace", default="/", help="the suite's namespace (default: none)")
    ap.add_argument("--timeout", type=float, default=60.0, help="wall time any one wait may take, s")
    ap.add_argument("--world", default="", help="lockstep: a scenario file to load at the end (LoadWorld)")
    a = ap.parse_args(argv)
    context = rclpy.Context()
    rclpy.init(args=[], context=context)
    rig = SimRig(context, a.namespace, timeout_s=a.timeout)
    status = 0
    try:
        out = lockstep_script(rig, world=a.world) if a.script == "lockstep" else pause_script(rig)
    except RigError as exc:
        out, status = {"error": str(exc)}, 1
    finally:
        rig.executor_.shutdown()
        rig.destroy_node()
        rclpy.shutdown(context=context)
    print(json.dumps(out))
    return status


if __name__ == "__main__":
    sys.exit(main())
