"""An outside controller for `tether-capture campaign`, written against docs/interfaces.md alone:
the eq-43 law of "The controller's recipe" computed from the message fields, clamped, published.

The campaign starts it per sample as ``python outside_eq43.py --ros-args -r __ns:=NS
-r /clock:=NS/clock --params-file SAMPLE.yaml`` (k1, k2 and the clamps come from the sample's
scenario; with a sensor model also ``-r tether_state:=tether_state/measured``, the states the
controller reads) and stops it with SIGINT. It imports rclpy and the message package only.
"""
import sys

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from tether_capture_msgs.msg import LengthCommand, TensionCommand, TetherState

STREAM = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000, reliability=ReliabilityPolicy.RELIABLE)


class Eq43Controller(Node):
    def __init__(self):
        super().__init__("outside_controller")
        self.k1 = self.declare_parameter("k1", 100.0).value
        self.k2 = self.declare_parameter("k2", 10.0).value
        self.t_min = self.declare_parameter("tension_min_n", 1.0).value
        self.t_max = self.declare_parameter("tension_max_n", 1.0e5).value
        self.states, self.lengths = {}, {}
        self.pub = self.create_publisher(TensionCommand, "tension_command", STREAM)
        self.create_subscription(TetherState, "tether_state", self.on_state, STREAM)
        self.create_subscription(LengthCommand, "length_command", self.on_length, STREAM)

    def on_state(self, m):
        if not (m.released or m.finished):
            self.states[m.step] = m
            self.answer(m.step)

    def on_length(self, m):
        self.lengths[m.step] = m.length
        self.answer(m.step)

    def answer(self, k):
        # state k is answered with length_command k (matched by their step fields)
        if k not in self.states or k not in self.lengths:
            return
        m, lc = self.states.pop(k), self.lengths.pop(k)
        # the recipe's three lines, in its order (IEEE doubles): the built-in controller's bits
        L = m.nominal_length
        u = self.k1 * (m.length - lc) / L + self.k2 * m.length_rate / (L * m.true_anomaly_rate)
        t = m.zero_acceleration_tension + m.tension_per_unit_u * u
        clamped = min(max(t, self.t_min), self.t_max)
        self.pub.publish(TensionCommand(step=k, tension=clamped, saturated=clamped != t, unsaturated_tension=t,
                                        length_command=lc, k1=self.k1, k2=self.k2, tension_min=self.t_min,
                                        tension_max=self.t_max))


def main():
    rclpy.init(args=sys.argv)
    node = Eq43Controller()
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass


if __name__ == "__main__":
    main()
