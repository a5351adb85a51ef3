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
from . import qos
from .parameters import declare_node_parameters

ROLE = "release_monitor"


class ReleaseNode(Node):
    def __init__(self, *, context=None, name: str = ROLE, parameter_overrides=None):
        super().__init__(name, context=context, parameter_overrides=parameter_overrides)
        self.scen = declare_node_parameters(self, ROLE)
        self.participant = self.get_fully_qualified_name()
        self.monitor = make_release_monitor(self.scen)
        self.event: ReleaseEvent | None = None
        self.published_acks = 0
        self.direct_release = self.direct_ack = self.state_check = None   # guards.wire (same process)
        self.rejected_states = 0
        self.ack_pub = self.create_publisher(StepAck, qos.TOPIC_ACK, qos.STREAM)
        self.release_pub = self.create_publisher(ReleaseEvent, qos.TOPIC_RELEASE, qos.LATCHED)
        self.create_subscription(TetherState, qos.TOPIC_STATE, self._on_state, qos.STREAM)

    def _on_state(self, msg: TetherState):
        if msg.finished:
            return
        if self.state_check is not None and not self.state_check(msg):
            self.rejected_states += 1     # not the dynamics node's state: spoofed
            return
        if not msg.released and self.monitor.update(msg.true_anomaly, msg.payload.eccentricity):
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
            return
        ack = StepAck()
        ack.header = msg.header
        ack.step = msg.step
        ack.participant = self.participant
        self.ack_pub.publish(ack)
        self.published_acks += 1
        if self.direct_ack is not None:
            self.direct_ack(ack)


def main(args=None):
    from .executable import run_node
    return run_node(ReleaseNode, args)


if __name__ == "__main__":
    import sys
    sys.exit(main())
