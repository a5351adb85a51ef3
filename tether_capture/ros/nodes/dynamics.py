"""tether_dynamics: integrates the flyby on the core and publishes its state and /clock.

Lockstep (default): step k+1 is integrated only when step k has been answered by
the tension command (if the length is tension-controlled and the tether not yet
cut) and by a StepAck from every lockstep participant (the ``lockstep_participants``
parameter); the protocol itself is tether_capture/lockstep.py (no ROS), which this node feeds
with its topics and asks from its timers. Free run: one step per ``step_s / real_time_factor`` of wall time with
the latest command held, on a fixed schedule that catches up when late. Before step 0 it waits, at most ``start_timeout_s``, for its
participants, found in the ROS graph under the resolved (remapped) topic names.
The watchdog, faults and the topics are described in docs/interfaces.md.
"""
from __future__ import annotations

import time

from .. import environment  # noqa: F401  (before rclpy)
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from tether_capture_msgs.msg import LengthCommand, ReleaseEvent, StepAck, TensionCommand, TetherState

from ...core.stepper import (FAULT_BAD_COMMAND, FAULT_COMMAND_TIMEOUT, FAULT_START_TIMEOUT, BadCommand,
                            FlybyStepper, StepState)
from ...lockstep import NOT_YET, Lockstep
from ...scenario import make_sensor, make_stepper
from ...topics import TOPIC_STATE_MEASURED
from .. import guards, qos
from .. import wire
from ..parameters import declare_node_parameters
from ..raw_tap import recordable
from ..sim_control import SimControl
from ..sim_control.control import FaultAnnouncer

ROLE = "tether_dynamics"
MIN_TIMER_NS = 1000           # free run: a step that is due already runs after this (the executor's other events first)
CATCH_UP_WAIT_S = 0.01        # free run, late: the longest a step waits for the answers to its state (or a period)


# Discovery is not symmetric: this node can see a reader matched before the reader has matched
# it, and a VOLATILE reader then misses state 0 (seen across processes: one step held for the
# whole command timeout). Step 0 waits this long after everything is first seen matched.
# 0.5 s was not enough for four processes on two cores at a load of 9 (step 0 held for the whole
# 60-s timeout: the stale command of the namespaced four-process test); in-process suites use 0.
START_SETTLE_S = 2.0

class DynamicsNode(Node):
    def __init__(self, *, context=None, name: str = ROLE, parameter_overrides=None, participants=None,
                 min_state_subscribers: int | None = None, on_state=None, on_finished=None, stop_requested=None,
                 start_settle_s: float = START_SETTLE_S, sim_control: bool = False, start_state: str = "playing",
                 loadable: bool = False):
        """``participants`` / ``min_state_subscribers``: defaults of those parameters (a value
        given with -p or a params file wins). ``sim_control``: serve the simulation-control
        services (LoadWorld too when ``loadable``: the bringup rebuilds the suite); ``start_state``
        "paused" or "stopped" holds after step 0 (ros/sim_control/)."""
        super().__init__(name, context=context, parameter_overrides=parameter_overrides)
        defaults = {}
        if participants is not None:
            defaults["lockstep_participants"] = list(participants)
        if min_state_subscribers is not None:
            defaults["min_state_subscribers"] = int(min_state_subscribers)
        self.scen = declare_node_parameters(self, ROLE, defaults)
        if self.scen["start_paused"] and start_state == "playing":
            start_state, sim_control = "paused", True     # held: only the services can let it go on
        # the publishers before the compiled core is loaded (make_stepper: numba's registries and the
        # cache, about 0.3 s of CPU): peers discover the node while it loads; nothing is published,
        # and no answer taken, before the stepper exists
        # recordable: an in-process recorder takes the bytes at the publisher (ros/raw_tap.py)
        self.state_pub = recordable(self, self.create_publisher(TetherState, qos.TOPIC_STATE, qos.STREAM))
        self.clock_pub = recordable(self, self.create_publisher(Clock, qos.TOPIC_CLOCK, qos.CLOCK))
        self.stepper: FlybyStepper = make_stepper(self.scen)
        self.lockstep = self.scen["mode"] == "lockstep"
        self.coordinator = Lockstep(self.stepper, (self.resolve_node_name(p) for p in self.scen["lockstep_participants"]),
                                    lockstep=self.lockstep, max_stale_steps=self.scen["max_stale_steps"],
                                    warn=self.get_logger().warning)
        self.participants = self.coordinator.participants
        self.min_state_subscribers = self.scen["min_state_subscribers"]
        self.start_timeout_s = self.scen["start_timeout_s"]
        self.on_state = on_state
        self.on_finished = on_finished
        self.stop_requested = stop_requested   # checked before every step: a signal stops the run here
        self.interrupted = False
        self.started = False
        self.started_at = None             # perf_counter() when step 0 went out: the stepping's wall time starts here
        self.finished = False
        self.start_failed = False
        self.ignored_messages = 0          # acks and commands that arrived before the start or after the end
        self.last_state: StepState | None = None
        self._release_nodes: set = set()   # nodes publishing release_event: the event is their ack
        self._published_wall = 0.0
        self._created_wall = time.monotonic()
        self._ready_since = None          # when every participant was first seen matched
        self.start_settle_s = start_settle_s
        self._state_bytes = None           # the last published TetherState, serialized
        self._previous = (None, None)      # (bytes, state) published before it
        self.published_states = 0

        # the sensor model (core/sensor.py): what the controller reads, on a topic of its own
        self.sensor = make_sensor(self.scen)
        self.measured_pub = None if self.sensor is None else recordable(
            self, self.create_publisher(TetherState, TOPIC_STATE_MEASURED, qos.STREAM))
        self._measured = (None, None)      # the last measured state published: (bytes, state)
        self.faults = FaultAnnouncer(self) if self.scen["faults"] else None   # each fault on /diagnostics
        self.trusted = guards.TrustedInputs(self)   # filled by bringup when the nodes share a process
        self.wired_release = None                   # that release monitor's fully qualified name
        t = self.trusted
        on_tension = t.wrap("tension", self.take_tension, msgtype=TensionCommand, read=wire.tension_fields)
        self.tension_pin = None     # the one tension source accepted where the topic is the only link
        if self.stepper.tension_controlled:
            self.tension_pin = guards.SourcePin(self, TensionCommand, self.resolve_topic_name(qos.TOPIC_TENSION),
                                                qos.LOCKSTEP_READER, on_foreign=t.count_foreign)
            on_tension = self.tension_pin.wrap(on_tension, active=lambda: self.started and not self.finished)
        self.tension_sub = self.create_subscription(TensionCommand, qos.TOPIC_TENSION, on_tension,
                                                    qos.LOCKSTEP_READER, raw=True)
        self.ack_sub = self.create_subscription(StepAck, qos.TOPIC_ACK, t.wrap(
            "release_ack", self.take_ack, lambda m: self.resolve_node_name(m.participant) == self.wired_release,
            msgtype=StepAck, read=wire.ack_fields), qos.LOCKSTEP_READER, raw=True)
        self.release_sub = self.create_subscription(ReleaseEvent, qos.TOPIC_RELEASE,
                                                    t.wrap("release", self.take_release), qos.LATCHED_READER)
        self.length_sub = None
        if self.stepper.tension_controlled:
            self.length_sub = self.create_subscription(LengthCommand, qos.TOPIC_LENGTH, self._on_raw_length,
                                                       qos.LOCKSTEP_READER, raw=True)
        self._start_timer = self.create_timer(0.01, self._try_start)
        self._tick_timer = None
        self._catching_up = False          # free run, late: the current step runs when its command comes
        if self.lockstep:
            period = min(self.scen["command_timeout_s"] / 4.0, 0.05)
            self._watchdog = self.create_timer(period, self._watchdog_tick)
        # simulation control and free-run accounting; None: plain lockstep, nothing to ask
        self.control = SimControl.attach(self, serve=sim_control, start_state=start_state, loadable=loadable)

    def destroy_node(self):
        if self.tension_pin is not None:
            self.tension_pin.close()
        super().destroy_node()

    def resolve_node_name(self, name: str) -> str:
        """A node name as a fully qualified one: relative names are taken in this node's namespace."""
        return name if name.startswith("/") else qos.fully_qualified(self.get_namespace(), name)

    # --- start and finish -----------------------------------------------------
    @property
    def expects_tension(self) -> bool:
        return self.coordinator.expects_tension

    # what the run's JSON reports of the protocol (tether_capture/lockstep.py counts it)
    @property
    def release_state(self) -> StepState | None:
        return self.coordinator.release_state

    @property
    def saturated_steps(self) -> int:
        return self.coordinator.saturated_steps

    @property
    def unanswered_steps(self) -> int:
        return self.coordinator.unanswered_steps

    @property
    def wrong_length_commands(self) -> int:
        return self.coordinator.wrong_length_commands

    def missing_participants(self) -> list:
        """What step 0 still waits for (empty: ready). Every name is a resolved topic or node name."""
        missing = []
        state_topic = self.state_pub.topic_name
        state_readers = qos.subscriber_nodes(self, state_topic, qos.STREAM)
        answerers = set()
        ack_nodes = qos.publisher_nodes(self, self.ack_sub.topic_name, qos.STREAM)
        self._release_nodes = qos.publisher_nodes(self, self.release_sub.topic_name, qos.LATCHED_READER)
        for p in sorted(self.participants):
            if p not in ack_nodes | self._release_nodes:
                missing.append(f"participant {p} (publisher on {self.ack_sub.topic_name})")
            answerers.add(p)
        if self.stepper.tension_controlled:
            tension_nodes = qos.publisher_nodes(self, self.tension_sub.topic_name, qos.STREAM)
            if not tension_nodes:
                missing.append(f"a controller (publisher on {self.tension_sub.topic_name})")
            if self.measured_pub is None:
                answerers |= tension_nodes
            else:                           # a sensor model: the controller reads the measured states
                measured = self.measured_pub.topic_name
                for n in sorted(tension_nodes - qos.subscriber_nodes(self, measured, qos.STREAM)):
                    missing.append(f"{n}'s subscription to {measured}")
            if self.tension_pin is not None and not self.tension_pin.matched(self.tension_sub):
                missing.append(f"the source pin's subscription to {self.tension_sub.topic_name}")
            length_nodes = qos.publisher_nodes(self, self.length_sub.topic_name, qos.STREAM)
            if not length_nodes:
                missing.append(f"a length profile (publisher on {self.length_sub.topic_name})")
            clock_readers = qos.subscriber_nodes(self, self.clock_pub.topic_name, qos.CLOCK)
            on_clock = length_nodes & clock_readers
            if self.clock_pub.get_subscription_count() < len(on_clock) or not length_nodes <= (clock_readers | state_readers):
                missing.append(f"the length profile's subscription to {self.clock_pub.topic_name}")
        for n in sorted(answerers - state_readers):
            missing.append(f"{n}'s subscription to {state_topic}")
        if self.state_pub.get_subscription_count() < max(self.min_state_subscribers, len(answerers)):
            missing.append(f"{max(self.min_state_subscribers, len(answerers))} subscriptions to {state_topic} "
                           f"(matched {self.state_pub.get_subscription_count()})")
        return missing

    def _try_start(self):
        if self.started or self.finished:
            return
        missing = self.missing_participants()
        now = time.monotonic()
        if not missing and self._ready_since is None:
            self._ready_since = now
        if missing:
            self._ready_since = None
        elif now - self._ready_since < self.start_settle_s and now - self._created_wall <= self.start_timeout_s:
            return   # matched here; give the readers' side of the match time to complete too
        if missing:
            if now - self._created_wall > self.start_timeout_s:
                self.get_logger().error(f"not started after start_timeout_s = {self.start_timeout_s:g} s: "
                                        "missing " + "; ".join(missing))
                self.start_failed = True
                self._start_timer.cancel()
                self._fault(FAULT_START_TIMEOUT)
            return
        self.started = True
        self.started_at = time.perf_counter()
        self._start_timer.cancel()
        if self.tension_pin is not None:
            self.tension_pin.pin_from_graph()
        self._publish(self.stepper.state())
        if not self.lockstep:
            self._tick_timer = self.create_timer(self.scen["step_s"] / self.scen["real_time_factor"],
                                                 self._free_run_tick)
            self.reanchor()

    def end_run(self):
        """The run ends here (the flyby's end, a fault, an interrupt; the simulation control's
        QUITTING or LoadWorld), unless the control holds it at its end."""
        if self.finished or (self.control is not None and self.control.holds_at_end()):
            return
        self.finished = True
        for t in (self._tick_timer, getattr(self, "_watchdog", None), self._start_timer):
            if t is not None:
                t.cancel()
        if self.on_finished is not None:
            self.on_finished(self)

    @property
    def exit_status(self) -> int:
        """For the executable: 0 a run without fault, 1 a fault, 3 participants missing at the start."""
        if self.start_failed:
            return 3
        return 1 if self.stepper.fault else 0

    def _publish(self, s: StepState):
        """The one publish path of a state: /clock, the state's bytes, then whoever follows it
        in this process (``on_state``, the simulation control)."""
        self._previous = (self._state_bytes, self.last_state)
        self.last_state = s
        # serialized directly (ros/wire.py): the bytes state_msg + publish would give, at a fraction
        self.clock_pub.publish(wire.clock_bytes(s.sim_time))
        self._state_bytes = wire.state_bytes(s)
        self.state_pub.publish(self._state_bytes)
        self.published_states += 1
        if self.faults is not None:
            self.faults.announce(self.stepper.faults.fired)
        if self.sensor is not None:
            self._publish_measured(s)
        self._published_wall = time.monotonic()
        if self.on_state is not None:
            self.on_state(s)
        if self.control is not None:
            self.control.published(s)
        if s.finished:
            self.end_run()
        elif self.lockstep:
            # the next step and its state while state k crosses to its answerers (FlybyStepper.
            # prepare_next: a run that needs no tension; advance takes it only if its inputs are unchanged)
            self.stepper.prepare_next()

    def _publish_measured(self, s: StepState):
        """What the controller reads of ``s`` (core/sensor.py) on tether_state/measured; a lost
        measurement is not published, and the step goes on the held tension (Lockstep.drop_measurement)."""
        m = self.sensor.measure(s)
        if m is None:
            self.coordinator.drop_measurement()
            return
        raw = wire.state_bytes(m)
        self._measured = (raw, m)
        self.measured_pub.publish(raw)

    def restart(self):
        """ResetSimulation: the scenario's step 0 again, as if the run had just started."""
        self.stepper = make_stepper(self.scen)
        self.sensor = make_sensor(self.scen)
        if self.faults is not None:
            self.faults.announced = 0
        self.coordinator.restart(self.stepper)
        self._publish(self.stepper.state())

    def state_of(self, raw: bytes, settled_too: bool = False) -> StepState | None:
        """The core StepState this node published as the bytes ``raw``: its last state, else None
        (spoofed, or a state it has moved past). ``settled_too``: also the state before it when
        that one is released or final (nothing to answer: an in-process controller learns from it
        that it can forget what it keeps). The trusted in-process links take states through this
        (ros/guards.py), and so decode nothing."""
        def same(mine):
            return mine is not None and (raw == mine or (raw[:len(mine)] == mine and len(raw) - len(mine) < 4
                                                         and not any(raw[len(mine):])))   # a transport may pad
        if same(self._state_bytes):
            return self.last_state
        if same(self._measured[0]):
            return self._measured[1]          # the measured state (a sensor model), for the controller
        if settled_too:
            mine, state = self._previous
            if state is not None and (state.released or state.finished) and same(mine):
                return state
        return None

    def close(self):
        if self.control is not None:
            self.control.close()

    def _advance(self, tension, answered: bool = True):
        if self.stop_requested is not None and self.stop_requested():
            self.interrupted = True
            self.end_run()
            return
        self._publish(self.coordinator.advance(tension, answered))

    def _fault(self, code: int):
        self.stepper.stop(code)
        self._publish(self.stepper.state())

    # --- inputs: each topic handled here, in one place; an in-process link calls the same -----
    def take_tension(self, msg: TensionCommand):
        """A TensionCommand (from its topic, or from an in-process controller: ros/guards.py)."""
        if not self.started or self.finished or not self.expects_tension:
            self.ignored_messages += 1
            return
        try:
            value = FlybyStepper.check_tension(msg.tension, self.scen["tension_max_n"])
        except BadCommand as exc:
            self.get_logger().error(f"rejected command for step {msg.step}: {exc}")
            self.stepper.reject(FAULT_BAD_COMMAND)
            self._publish(self.stepper.state())
            return
        if self.coordinator.offer_tension(msg.step, value, msg.saturated, msg.length_command):
            self._answer()

    def _on_raw_length(self, data: bytes):
        fields = wire.length_fields(data)    # (step, length), read without decoding the message
        if fields is not None and self.coordinator.offer_length(*fields):
            self.advance_if_answered()

    def take_ack(self, msg: StepAck):
        """A StepAck (from its topic, or from an in-process release monitor)."""
        if not self.started or self.finished:
            self.ignored_messages += 1
            return
        who = self.resolve_node_name(msg.participant) if msg.participant else ""
        if self.coordinator.offer_ack(who, msg.step):
            self._answer()

    def take_release(self, msg: ReleaseEvent):
        """A ReleaseEvent (from its topic, or from an in-process release monitor): the tether is
        cut, and the event answers for the participants that publish it."""
        if not self.started or self.finished or self.stepper.released:
            self.ignored_messages += 1
            return
        self._release_nodes = qos.publisher_nodes(self, self.release_sub.topic_name, qos.LATCHED_READER)
        if self.coordinator.offer_release(msg.step, self._release_nodes | {self.wired_release}):
            self._answer()

    def _answer(self):
        """An answer came: lockstep, the step goes if it was the last one missing; free run, a late
        step runs now if it was waiting for it."""
        if self.lockstep:
            self.advance_if_answered()
        else:
            self._catch_up()

    # --- stepping ------------------------------------------------------------------
    def advance_if_answered(self):
        """Lockstep: integrate the next step if the current one is answered and the simulation
        control lets it go (the inputs call it; so does the control on a resume or a reset)."""
        if self.finished or self.stepper.done:
            return
        tension = self.coordinator.tension()
        if tension is NOT_YET:
            return
        if self.control is not None and not self.control.may_advance():
            return                       # paused (simulation control)
        self._advance(tension)

    def _watchdog_stale(self) -> bool:
        """A step without every answer: past max_stale_steps in a row the watchdog faults instead.
        Returns True when the run ended."""
        if self.coordinator.stale():
            self.get_logger().error("no answer: watchdog ends the run")
            self._fault(FAULT_COMMAND_TIMEOUT)
            return True
        return False

    def _watchdog_tick(self):
        if not self.started or self.finished or (self.control is not None and self.control.holding()):
            return
        if time.monotonic() - self._published_wall < self.scen["command_timeout_s"]:
            return
        # somebody has not answered step k in time
        if self._watchdog_stale():
            return
        fresh = self.coordinator.held_tension()
        missing = self.coordinator.missing()
        self.get_logger().warning(f"step {self.stepper.k}: no answer in {self.scen['command_timeout_s']} s"
                                  + (" from " + ", ".join(missing) if missing else "")
                                  + ("" if fresh is not None or not self.expects_tension else
                                     ", holding the last tension"))
        self._advance(fresh, answered=False)

    # --- free run: each step at its due time on a fixed schedule (ros/sim_control.FreeRunMeter) ---
    def resume(self):
        """Stepping again after a hold (PLAYING, or a step budget): the watchdog's wait and the
        free run's schedule start now (the wait was no lateness)."""
        self._published_wall = time.monotonic()
        self.reanchor()
        if self.lockstep and self.started:
            self.advance_if_answered()

    def reanchor(self):
        """Free run: the schedule starts now, from the current state (the start, a resume, a reset)."""
        if self._tick_timer is None:
            return
        now = time.monotonic()
        self.control.meter.anchor(now, self.stepper.k)
        self._arm(now)

    def _arm(self, now: float):
        """The next tick at the next step's due time; at once (back to back) when it is due already.
        The timer is re-armed every step: a periodic timer counts its period from when it fired
        (the EventsExecutor's do), so every late firing would push the whole schedule back.

        A late step is not run before the current state could be answered, though: back to back,
        every controlled step would be integrated on a held tension (and the watchdog would end
        the run), and the release monitor's cut would come steps too late. It runs as soon as the
        state is answered as in lockstep (its tension command, every participant's ack: ``Lockstep.answered``),
        at the latest ``CATCH_UP_WAIT_S`` (or one period, if longer) from now."""
        meter = self.control.meter
        delay = meter.delay(now, self.stepper.k)
        self._catching_up = delay == 0.0
        if self._catching_up and not self.coordinator.answered():
            delay = max(meter.period_s, CATCH_UP_WAIT_S)
        delay = max(0.0, delay + self.stepper.faults.jitter())    # a clock_jitter fault (core/faults.py)
        self._tick_timer.timer_period_ns = max(MIN_TIMER_NS, int(delay * 1e9))
        self._tick_timer.reset()

    def _catch_up(self):
        """Free run, late: an answer came; the step runs now if it was the last one missing."""
        if self._catching_up and self.coordinator.answered():
            self._free_run_tick()

    def _free_run_tick(self):
        self._catching_up = False
        if self.finished or self.stepper.done:
            return
        if not self.control.may_tick(time.monotonic()):
            self._tick_timer.cancel()    # holding: a resume or a reset re-arms it
            return
        held = self.coordinator.hold()
        if held is None:
            self.get_logger().error("no answer: watchdog ends the run")
            self._fault(FAULT_COMMAND_TIMEOUT)
            return
        self._advance(*held)
        if not self.finished and not self.stepper.done:
            self._arm(time.monotonic())


def loaded_world_node(node: DynamicsNode):
    """The executable's LoadWorld: what builds a new tether_dynamics on the world ``node`` accepted,
    STOPPED at its step 0 (None: no world was loaded, the run has ended). The world's flyby and physics
    parameters replace the node's; how it takes part in the run (``RUN_SCHEMA``: participants,
    start timeout, ...) stays as the process was started. Peers in other processes keep their own
    parameters and take the new step 0 as the start of a new run."""
    from rclpy.parameter import Parameter

    from ...scenario import NODE_PARAMETERS, RUN_SCHEMA, ros_parameters
    world = node.control.loaded if node.control is not None else None
    if world is None:
        return None
    values = ros_parameters({name: world.get(name) for name in NODE_PARAMETERS[ROLE] if name not in RUN_SCHEMA})
    overrides = [Parameter(name, value=v) for name, v in values.items()]
    context, name = node.context, node.get_name()
    return lambda: DynamicsNode(context=context, name=name, parameter_overrides=overrides,
                                sim_control=True, start_state="stopped", loadable=True)


def main(args=None):
    from ..executable import run_node
    return run_node(lambda: DynamicsNode(sim_control=True, loadable=True), args, until_finished=True,
                    successor=loaded_world_node)


if __name__ == "__main__":
    import sys
    sys.exit(main())
