"""Single-process bringup: the suite's nodes in one EventsExecutor (there is no ros2 launch)."""
from __future__ import annotations

import math
import os
import tempfile
import time
from dataclasses import dataclass, field

import yaml

from . import environment

import rclpy
from rclpy.signals import SignalHandlerOptions
from rclpy.task import Future

from ..core.stepper import FAULT_NAMES, StepState
from ..core import InputError
from ..scenario import Scenario
from . import guards, qos
from .nodes.controller import ControllerNode
from .nodes.dynamics import START_SETTLE_S, DynamicsNode
from .executable import events_executor
from .nodes.length_profile import LengthProfileNode
from .nodes.release import ReleaseNode
from ..data import heliocentric


@dataclass
class SuiteResult:
    captured: bool
    steps: int
    wall_s: float
    release: StepState | None
    final: StepState | None
    fault: int
    start_failed: bool
    saturated_steps: int = 0
    rejected_commands: int = 0
    stale_commands: int = 0
    states: list = field(default_factory=list, repr=False)
    extra: dict = field(default_factory=dict, repr=False)
    verdict: str = ""   # core.capture's reason: "captured", "not captured: ...", "invalid: ..."
    faults_fired: list = field(default_factory=list)   # {"kind", "t_s", "step"} of each fault (core/faults.py)
    release_kind: str | None = None   # commanded, delayed, failed (never cut), severed; None: no decision
    dropped_measurements: int = 0     # states the sensor model lost (the controller never saw them)
    start_wait_s: float = 0.0         # wall time before step 0, waiting for the participants (wall_s starts after it)

    @property
    def fault_name(self) -> str:
        return FAULT_NAMES.get(self.fault, str(self.fault))


def run_suite(scen: Scenario | None = None, *, params_file=None, ros_args=(), builtin_controller: bool = True,
              progress=None, keep_states: bool = False, domain_id: int | None = None, extra_nodes=(),
              participants=None, start_subscribers: int | None = None, start_timeout_s: float | None = None,
              interrupt=None, executor: str = "events", length_node=None, on_ready=None,
              namespace="auto", sim_control: bool = False, start_state: str = "playing",
              peers=()) -> SuiteResult:
    """Run a scenario through the node suite in this process and return its outcome.

    The nodes read their parameters as separately started nodes do: from
    ``--ros-args --params-file F`` (``params_file``, or ``scen`` written to a
    temporary params file) followed by ``ros_args`` (``-p name:=value``, ``-r`` remaps,
    ``-r __ns:=/ns``, ``-r release_monitor:__node:=cutter``; these win).
    ``builtin_controller=False`` leaves tension_command to an outside node.
    ``progress(state)`` is called after every step; ``extra_nodes`` are callables
    ``(context) -> Node`` added to the executor (a recorder, a test probe).
    ``interrupt()`` returning True stops the run early (the outputs stay valid).
    ``length_node``: a callable ``(context) -> Node`` that replaces the length profile.
    ``participants``: lockstep participants (default: this process's release monitor);
    ``start_subscribers``: tether_state subscriptions to wait for (default: those of
    this process's nodes). ``on_ready(dynamics_node)`` is called before the first spin.
    ``executor``: "events" (rclpy's EventsExecutor, the default) or "single"
    (SingleThreadedExecutor, for comparison).
    ``namespace``: "auto" (the default) isolates a self-contained run under a namespace of its
    own (see ros/guards.py) unless ``ros_args`` choose one (``-r __ns:=...``); None or "" keeps
    the plain topic names (an outside controller).
    ``sim_control``: tether_dynamics serves the simulation-control services (ros/sim_control/);
    ``start_state`` "paused" (``tether-capture run --paused``) or "stopped" holds the run after step 0
    until a client says otherwise, and at its end until STATE_QUITTING; such a run keeps the plain
    names unless ``namespace`` or ``ros_args`` choose one (the client must find it). A LoadWorld
    call rebuilds the suite here on the new scenario, stopped at its step 0.
    ``peers``: outside participants (a recorder in its own process, ros/recorder_process.py):
    ``peer.ready(nodes)`` before the first spin, ``peer.finish(nodes)`` before the nodes are destroyed.
    """
    if namespace == "auto" and sim_control and start_state != "playing":
        namespace = None
    environment.prepare(domain_id=domain_id)
    ros_args = [a for a in ros_args]
    if ros_args and ros_args[0] == "--ros-args":
        ros_args = ros_args[1:]
    # every participant in this process: discovery is immediate, step 0 need not settle
    self_contained = builtin_controller or (scen is not None and not scen["controller"])
    if namespace == "auto":
        namespace = guards.run_namespace() if self_contained and not own_names(ros_args) else None
    tmp = None
    if params_file is not None:
        # node-keyed blocks name the nodes without a namespace: let them match in the run's own;
        # faults: and sensor: as the nodes' parameters hold them (JSON text)
        tmp = _params_in_any_namespace(params_file, bool(namespace))
        params_file = tmp.name
    if params_file is None:
        if scen is None:
            raise ValueError("run_suite needs a scenario or a params file")
        tmp = tempfile.NamedTemporaryFile("w", suffix=".yaml", prefix="tether_capture_params_", delete=False)
        with tmp:
            yaml.safe_dump(scen.as_params_file(), tmp, sort_keys=False)
        params_file = tmp.name
    args = ["tether_capture", "--ros-args", "--params-file", str(params_file)]
    if start_timeout_s is not None:
        args += ["-p", f"start_timeout_s:={float(start_timeout_s)!r}"]
    args += (guards.context_args(namespace) or ["--ros-args"])[1:]
    args += ros_args
    context = rclpy.Context()
    # signals are the caller's business (the command line stops cleanly on SIGINT/SIGTERM)
    try:
        rclpy.init(args=args, context=context, signal_handler_options=SignalHandlerOptions.NO)
    except RuntimeError as exc:   # rcl's RCLInvalidROSArgsError and the like
        if tmp is not None:
            os.unlink(tmp.name)
        raise InputError("--ros-args", " ".join(ros_args), "valid ROS arguments (" + str(exc).splitlines()[0] + ")") from None
    states = []
    done = {"flag": False}

    def on_state(s):
        if keep_states:
            states.append(s)
        if progress is not None:
            progress(s)

    finished = Future()

    def on_finished(_node):
        done["flag"] = True
        finished.set_result(True)

    nodes = []
    executor_kind = executor
    loaded = None
    if executor == "events":
        executor = events_executor(context)
    else:
        from rclpy.executors import SingleThreadedExecutor
        executor = SingleThreadedExecutor(context=context)
    try:
        release = ReleaseNode(context=context)
        nodes.append(release)
        dynamics = DynamicsNode(context=context, start_settle_s=0.0 if self_contained else START_SETTLE_S,
                                participants=participants or (release.get_fully_qualified_name(),),
                                on_state=on_state, on_finished=on_finished, stop_requested=interrupt,
                                sim_control=sim_control, start_state=start_state,
                                loadable=sim_control)
        nodes.append(dynamics)
        controller = None
        controlled = dynamics.stepper.tension_controlled
        if controlled:
            nodes.append(LengthProfileNode(context=context) if length_node is None else length_node(context))
            if builtin_controller:
                controller = ControllerNode(context=context)
                nodes.append(controller)
        for make in extra_nodes:
            nodes.append(make(context))
        n_subs = start_subscribers
        if n_subs is None:
            # every state subscription of this process's nodes (a recorder's, a probe's)
            n_subs = sum(1 for n in nodes for sub in list(n.subscriptions) + getattr(n, "tap_subscriptions", [])
                         if sub.topic_name == dynamics.state_pub.topic_name)
        dynamics.min_state_subscribers = max(dynamics.min_state_subscribers, n_subs)
        guards.wire(dynamics, release=release, controller=controller)
        if sim_control and not namespace and start_state == "paused" and not own_names(ros_args):
            refuse_a_second_plain_suite(dynamics)
        for n in [n for n in nodes if n is not dynamics] + [dynamics]:
            executor.add_node(n)
        if on_ready is not None:
            on_ready(dynamics)
        for peer in peers:
            peer.ready(nodes)
        t0 = time.perf_counter()
        while not done["flag"] and context.ok():
            # many events per call (one per call costs a Python round trip each)
            executor.spin_until_future_complete(finished, timeout_sec=0.05)
            failed = next((n.failure for n in nodes if getattr(n, "failure", None) is not None), None)
            if failed is not None:
                raise failed     # a recorder's full disk: the run's one error line
            if interrupt is not None and interrupt():
                break
        wall = time.perf_counter() - t0
        # the stepping's time from step 0 on; the wait for the participants before it is its own figure
        waited = wall if dynamics.started_at is None else min(wall, max(0.0, dynamics.started_at - t0))
        _drain(executor)
        st = dynamics.stepper
        final = dynamics.last_state
        rel = dynamics.release_state
        verdict = st.verdict(release.scen["capture_eccentricity"], heliocentric(dynamics.scen["planet"]), rel)
        control = dynamics.control
        loaded = control.loaded if control is not None else None
        result = SuiteResult(verdict.captured, st.k, wall - waited, rel, final, st.fault, dynamics.start_failed,
                           dynamics.saturated_steps, st.rejected_commands,
                           st.stale_commands, states, {"nodes": {n.get_name(): n for n in nodes},
                                                       "dynamics": dynamics, "release_monitor": release,
                                                       "foreign_messages": dynamics.trusted.foreign_messages,
                                                       "namespace": namespace,
                                                       "free_run": control.meter.summary()
                                                       if control is not None and control.meter else None,
                                                       "simulation_control": control.summary()
                                                       if sim_control and control is not None else None},
                             verdict.reason, *_faults_of(dynamics), start_wait_s=waited)
    finally:
        for peer in peers:
            peer.finish(nodes)
        for n in nodes:
            close = getattr(n, "close", None)
            if close is not None:
                close()   # a recorder: the bag is complete and readable whatever stopped the run
        for n in nodes:
            executor.remove_node(n)
            n.destroy_node()
        executor.shutdown()
        rclpy.shutdown(context=context)
        if tmp is not None:
            os.unlink(tmp.name)
    if loaded is None:
        return result
    # LoadWorld: the same suite again on the new scenario, stopped at its step 0
    return run_suite(loaded, ros_args=ros_args, builtin_controller=builtin_controller, progress=progress,
                     keep_states=keep_states, domain_id=domain_id, extra_nodes=extra_nodes, participants=participants,
                     start_subscribers=start_subscribers, start_timeout_s=start_timeout_s, interrupt=interrupt,
                     executor=executor_kind, length_node=length_node, on_ready=on_ready,
                     namespace=namespace or "", sim_control=True, start_state="stopped", peers=peers)


PLAIN_NAMES_WAIT_S = 1.5     # discovery of the suites already on the domain (they are waiting, announced)


def own_names(ros_args) -> bool:
    """Do the ROS arguments give the nodes a namespace of their own (``-r __ns:=...``)?"""
    return any(str(a).startswith("__ns:=") for a in ros_args)


def refuse_a_second_plain_suite(dynamics) -> None:
    """A paused run keeps the plain names so that a rig finds it; a second one on the domain would
    be stepped, paused and ended by the same calls (one StepSimulation steps both): refuse it."""
    service = dynamics.get_fully_qualified_name() + "/step_simulation"
    end = time.monotonic() + PLAIN_NAMES_WAIT_S
    while time.monotonic() < end:
        if dynamics.count_services(service) > 1:
            raise InputError("namespace", dynamics.get_namespace(),
                             f"one no other paused run holds (give --namespace: {service} is taken)")
        time.sleep(0.05)


def _params_in_any_namespace(path, any_namespace: bool = True):
    """A copy of the params file whose node-keyed blocks (``tether_dynamics:``) match those nodes
    in any namespace (``/**/tether_dynamics:``; ``any_namespace``) and whose ``faults:`` and
    ``sensor:`` are JSON text (scenario.ros_parameters); a temporary file the caller deletes."""
    from pathlib import Path

    from ..data import load_yaml
    from ..scenario import ros_parameters
    raw = load_yaml(Path(path), "scenario_file")
    if isinstance(raw, dict):
        raw = {(k if str(k).startswith("/") or not any_namespace else "/**/" + str(k)): v for k, v in raw.items()}
        for block in raw.values():
            if isinstance(block, dict) and isinstance(block.get("ros__parameters"), dict):
                block["ros__parameters"] = ros_parameters(block["ros__parameters"])
    tmp = tempfile.NamedTemporaryFile("w", suffix=".yaml", prefix="tether_capture_params_", delete=False)
    with tmp:
        yaml.safe_dump(raw, tmp, sort_keys=False)
    return tmp


def _drain(executor, quiet_s: float = 0.05, limit_s: float = 2.0):
    """Deliver what is still in flight (the final state to a probe or recorder)."""
    t_end = time.monotonic() + limit_s
    while time.monotonic() < t_end:
        t = time.monotonic()
        executor.spin_once(timeout_sec=quiet_s)
        if time.monotonic() - t >= quiet_s * 0.9:
            return   # nothing arrived for a while


def _faults_of(dynamics) -> tuple:
    """(faults_fired, release_kind, dropped_measurements) of the dynamics node's run."""
    f = dynamics.stepper.faults.summary()
    return f["faults_fired"], f["release_kind"], 0 if dynamics.sensor is None else dynamics.sensor.dropped


def summary_dict(result: SuiteResult) -> dict:
    rel = result.release
    out = {"captured": result.captured, "verdict": result.verdict, "steps": result.steps, "wall_s": result.wall_s,
           "steps_per_s": result.steps / result.wall_s if result.wall_s > 0 else None,
           "start_wait_s": result.start_wait_s,
           "fault": result.fault, "fault_name": result.fault_name,
           "stale_commands": result.stale_commands, "rejected_commands": result.rejected_commands,
           "saturated_steps": result.saturated_steps, "start_failed": result.start_failed, "release": None}
    if rel is not None:
        out["release"] = {"step": rel.step, "true_anomaly_deg": math.degrees(rel.true_anomaly),
                          "time_s": rel.sim_time, "time_from_periapsis_s": rel.time_from_periapsis,
                          "tension_cm_n": rel.tension_cm, "payload": rel.payload.as_dict(),
                          "main": rel.main_spacecraft.as_dict()}
    if result.faults_fired or result.release_kind not in (None, "commanded") or result.dropped_measurements:
        # only runs with faults or a sensor model that lost states (the JSON of any other run is unchanged)
        out.update(faults_fired=result.faults_fired, release_kind=result.release_kind,
                   dropped_measurements=result.dropped_measurements)
    for key in ("free_run", "simulation_control"):     # only runs that have them (the lockstep JSON is unchanged)
        if result.extra.get(key) is not None:
            out[key] = result.extra[key]
    return out
