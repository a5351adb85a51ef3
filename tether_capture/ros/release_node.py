"""release_monitor: watches the payload's osculating eccentricity and cuts the tether.

It answers every state with a StepAck (a lockstep participant; ``participant`` is
its fully qualified name, so a renamed or namespaced monitor is still recognised),
except the state at which it decides to release: that one it answers with the
ReleaseEvent (transient-local, published once), which the dynamics node also takes
as its ack.
"""
from __future__ import annotations

import math

from . import environment  # noqa: F401
from rclpy.node import Node
from tether_capture_msgs.msg import ReleaseEvent, StepAck, TetherState

from ..scenario import make_release_monitor
from . import qos, wire
from .convert import FRAME_ID
from .parameters import declare_node_parameters
from .raw_tap import recordable

ROLE = "release_monitor"


class ReleaseNode(Node):
    def __init__(self, *, context=None, name: str = ROLE, parameter_overrides=None):
        super().__init__(name, context=context, parameter_overrides=parameter_overrides)
        self.scen = declare_node_parameters(self, ROLE)
        self.participant = self.get_fully_qualified_name()
        self.monitor = make_release_monitor(self.scen)
        self.event: ReleaseEvent | None = None
        self.published_acks = 0
        self.direct_release = self.direct_ack = self.own_state = None   # guards.wire (same process)
        self.rejected_states = 0
        self._participant_cdr = wire.cdr_string(self.participant)
        self.ack_pub = recordable(self, self.create_publisher(StepAck, qos.TOPIC_ACK, qos.STREAM))
        self.release_pub = recordable(self, self.create_publisher(ReleaseEvent, qos.TOPIC_RELEASE, qos.LATCHED))
        # raw: a wired monitor takes the dynamics node's own state object and never decodes the bytes
        self.create_subscription(TetherState, qos.TOPIC_STATE, self._on_raw_state, qos.STREAM, raw=True)

    def _on_raw_state(self, data: bytes):
        if self.own_state is None:
            msg = wire.decode(data, TetherState)
            if msg is None:
                self.rejected_states += 1
                return
            self._on_state(msg)
            return
        s = self.own_state(data)
        if s is None:
            self.rejected_states += 1     # not the dynamics node's state: spoofed
            return
        if s.finished:
            return
        self._new_run(s.step)
        if not s.released and self.monitor.update(s.true_anomaly, s.payload.eccentricity):
            self._release(wire.decode(data, TetherState))
            return
        self._ack(*wire.stamp_parts(s.sim_time), s.step)

    def _on_state(self, msg: TetherState):
        """A state decoded from the topic (a monitor not wired to an in-process dynamics node)."""
        if msg.finished:
            return
        self._new_run(msg.step)
        if not msg.released and self.monitor.update(msg.true_anomaly, msg.payload.eccentricity):
            self._release(msg)
            return
        self._ack(msg.header.stamp.sec, msg.header.stamp.nanosec, msg.step, msg.header.frame_id)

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
        self.release_pub.publish(ev)
        if self.direct_release is not None:
            self.direct_release(ev)
        p, m = msg.payload, msg.main_spacecraft
        self.get_logger().info(
            f"release at step {msg.step}, f = {math.degrees(msg.true_anomaly):.3f} deg: payload e = "
            f"{p.eccentricity:.6f}, a = {p.semi_major_axis / 1e3:.1f} km; main e = {m.eccentricity:.6f}")

    def _ack(self, sec: int, nanosec: int, step: int, frame_id: str = FRAME_ID):
        """The StepAck of a state, serialized directly (ros/wire.py) unless its frame is not ours."""
        if frame_id == FRAME_ID:
            raw = wire.ack_bytes(sec, nanosec, step, self._participant_cdr)
            self.ack_pub.publish(raw)
        else:
            ack = StepAck()
            ack.header.stamp.sec, ack.header.stamp.nanosec, ack.header.frame_id = sec, nanosec, frame_id
            ack.step = step
            ack.participant = self.participant
            self.ack_pub.publish(ack)
            raw = None
        self.published_acks += 1
        if self.direct_ack is not None:
            self.direct_ack(wire.Ack(step, self.participant), raw)


def main(args=None):
    from .executable import run_node
    return run_node(ReleaseNode, args)


if __name__ == "__main__":
    import sys
    sys.exit(main())
