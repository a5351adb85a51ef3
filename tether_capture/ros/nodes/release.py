"""release_monitor: watches the payload's osculating eccentricity and cuts the tether.

It answers every state with a StepAck (a lockstep participant; ``participant`` is
its fully qualified name, so a renamed or namespaced monitor is still recognised),
except the state at which it decides to release: that one it answers with the
ReleaseEvent (transient-local, published once), which the dynamics node also takes
as its ack.

Each state goes through one path (``on_state``), whether it was decoded from the topic or, in
the run's own process, taken as the dynamics node's own state object (``use_direct_link``);
each answer through one publish path (the topic, and the in-process link when there is one).
"""
from __future__ import annotations

import math
from collections import namedtuple

from .. import environment  # noqa: F401
from rclpy.node import Node
from tether_capture_msgs.msg import ReleaseEvent, StepAck, TetherState

from ...scenario import make_release_monitor
from .. import guards, qos, wire
from ..convert import FRAME_ID
from ..parameters import declare_node_parameters
from ..raw_tap import recordable

ROLE = "release_monitor"


class ReleaseNode(Node):
    def __init__(self, *, context=None, name: str = ROLE, parameter_overrides=None):
        super().__init__(name, context=context, parameter_overrides=parameter_overrides)
        self.scen = declare_node_parameters(self, ROLE)
        self.participant = self.get_fully_qualified_name()
        self.monitor = make_release_monitor(self.scen)
        self.event: ReleaseEvent | None = None
        self.published_acks = 0
        self._state_of = None              # the in-process link (use_direct_link): own states by their bytes
        self._direct = {}                  # ... and where the answers go besides the topic
        self.rejected_states = 0
        self._participant_cdr = wire.cdr_string(self.participant)
        self.ack_pub = recordable(self, self.create_publisher(StepAck, qos.TOPIC_ACK, qos.STREAM))
        self.release_pub = recordable(self, self.create_publisher(ReleaseEvent, qos.TOPIC_RELEASE, qos.LATCHED))
        # raw: a wired monitor takes the dynamics node's own state object and never decodes the bytes
        self.create_subscription(TetherState, qos.TOPIC_STATE, self._on_raw_state, qos.LOCKSTEP_READER, raw=True)

    def use_direct_link(self, state_of, *, release, ack):
        """Link to a dynamics node in this process (ros/guards.wire): ``state_of(raw)`` is its own
        state for the bytes it published (None: not its state, refused and counted), and every
        ReleaseEvent and StepAck goes to ``release(event)`` / ``ack(Ack, raw bytes)`` as well as
        to the topic."""
        self._state_of = state_of
        self._direct = {"release": release, "ack": ack}

    def _on_raw_state(self, data: bytes):
        if self._state_of is None:
            seen = _read_seen(data)        # a state in the suite's frame: its fields, not decoded
            if seen is not None:
                sec, nanosec, *fields = seen
                self.on_state(_Seen(*fields, sec, nanosec, FRAME_ID), lambda: wire.decode(data, TetherState))
                return
        got = guards.received_state(self, data, TetherState, self._state_of)
        if got is None:
            return
        msg, s = got
        if s is None:
            stamp = msg.header.stamp
            self.on_state(_Seen(msg.step, msg.released, msg.finished, msg.true_anomaly, msg.payload.eccentricity,
                                stamp.sec, stamp.nanosec, msg.header.frame_id), lambda: msg)
            return
        self.on_state(_Seen(s.step, s.released, s.finished, s.true_anomaly, s.payload.eccentricity,
                            *wire.stamp_parts(s.sim_time), FRAME_ID), lambda: wire.decode(data, TetherState))

    def on_state(self, seen, message):
        """A state (``seen``: what the policy needs of it; ``message()``: the TetherState, decoded
        only for the release event): answered with a StepAck, or with the release."""
        if seen.finished:
            return
        self._new_run(seen.step)
        if not seen.released and self.monitor.update(seen.true_anomaly, seen.eccentricity, seen.step):
            self._release(message())
            return
        self._ack(seen.sec, seen.nanosec, seen.step, seen.frame_id)

    def _new_run(self, step: int):
        """Step 0 after others: the run was reset (ResetSimulation): the policy starts over."""
        if step == 0 and (self.published_acks or self.event is not None):
            self.monitor = make_release_monitor(self.scen)
            self.event = None

    def _release(self, msg: TetherState):
        ev = ReleaseEvent()
        ev.header = msg.header
        ev.step = msg.step
        ev.time_from_periapsis = msg.time_from_periapsis
        ev.true_anomaly = msg.true_anomaly
        ev.tension_cm = msg.tension_cm
        ev.control_tension = msg.control_tension
        ev.reason = self.monitor.policy
        ev.payload_eccentricity = msg.payload.eccentricity
        ev.payload = msg.payload
        ev.main_spacecraft = msg.main_spacecraft
        ev.state = msg
        self.event = ev
        self._publish("release", self.release_pub, ev, ev)
        p, m = msg.payload, msg.main_spacecraft
        self.get_logger().info(
            f"release at step {msg.step}, f = {math.degrees(msg.true_anomaly):.3f} deg: payload e = "
            f"{p.eccentricity:.6f}, a = {p.semi_major_axis / 1e3:.1f} km; main e = {m.eccentricity:.6f}")

    def _ack(self, sec: int, nanosec: int, step: int, frame_id: str = FRAME_ID):
        """The StepAck of a state, serialized directly (ros/wire.py) unless its frame is not ours."""
        if frame_id == FRAME_ID:
            out = wire.ack_bytes(sec, nanosec, step, self._participant_cdr)
        else:
            out = StepAck()
            out.header.stamp.sec, out.header.stamp.nanosec, out.header.frame_id = sec, nanosec, frame_id
            out.step = step
            out.participant = self.participant
        self.published_acks += 1
        self._publish("ack", self.ack_pub, out, wire.Ack(step, self.participant) if self._direct else None)

    def _publish(self, kind: str, pub, out, answer):
        """The one publish path: ``out`` (a message, or its bytes) on the topic, and ``answer`` to
        the in-process dynamics node when linked (with the bytes, by which it knows its copy)."""
        pub.publish(out)
        deliver = self._direct.get(kind)
        if deliver is not None:
            deliver(answer, out if isinstance(out, bytes) else None)


# what the release policy and the answer need of a state (a decoded message or the core StepState)
_Seen = namedtuple("_Seen", "step released finished true_anomaly eccentricity sec nanosec frame_id")
_read_seen = wire.state_reader("s.step", "bool(s.released)", "bool(s.finished)", "s.true_anomaly",
                               "s.payload.eccentricity")


def main(args=None):
    from ..executable import run_node
    return run_node(ReleaseNode, args)


if __name__ == "__main__":
    import sys
    sys.exit(main())
