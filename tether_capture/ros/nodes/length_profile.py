"""length_profile: plays the scenario's commanded-length profile on LengthCommand.

The profile is linear between nodes spread evenly over the flyby's true anomaly
(a single value is a constant length). It listens to /clock, not to the full
state: the step index and the true anomaly of a step follow from the simulation
time alone (the conic is known), and so does every step's l_c(f_k). The tick of step
k is therefore answered with the command for step k+1 (steps 0 and 1 at tick 0, nothing
beyond the last step: ``lockstep.length_steps_of_tick``), so that the controller holds
it before state k+1 is out; the state is never decoded.
"""
from __future__ import annotations

from .. import environment  # noqa: F401
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from tether_capture_msgs.msg import LengthCommand

from ...core.stepper import FlybyStepper
from ...lockstep import length_steps_of_tick
from ...scenario import commanded_length_ratio
from .. import guards, qos, wire
from ..parameters import declare_node_parameters
from ..raw_tap import recordable

ROLE = "length_profile"


class LengthProfileNode(Node):
    def __init__(self, *, context=None, name: str = ROLE, parameter_overrides=None):
        super().__init__(name, context=context, parameter_overrides=parameter_overrides)
        self.scen = declare_node_parameters(self, ROLE)
        # the publisher before the compiled profile is loaded (peers discover the node meanwhile);
        # the /clock subscription after it, so that no tick is answered before the profile is ready
        self.pub = recordable(self, self.create_publisher(LengthCommand, qos.TOPIC_LENGTH, qos.STREAM))
        flyby = self.scen.flyby(initial=False)     # the conic and the time line: no libration state needed
        self.profile = self.scen.length_profile(flyby)
        self.timeline = FlybyStepper(flyby, self.scen["step_s"], False)
        commanded_length_ratio(self.profile, flyby.f_start)   # compiled code loaded before the topics exist
        self.nominal_length = self.scen["tether_length_m"]
        self.published_commands = 0
        # the suite's time line: a tick off it (the future included) is refused and counted
        self.clock_guard = guards.ClockGuard(self.timeline.step_s, self.timeline.duration)
        # raw both ways (ros/wire.py): a tick's stamp is read, and the command written, by one struct call
        self.create_subscription(Clock, qos.TOPIC_CLOCK, self._on_clock, qos.CLOCK, raw=True)

    def _on_clock(self, data: bytes):
        stamp = wire.clock_stamp(data)
        if stamp is None or not self.clock_guard.accept_stamp(*stamp):
            if stamp is None:
                self.clock_guard.rejected += 1
            return   # not a clock message, or a negative or backwards tick (counted)
        sec, nanosec = stamp
        line = self.timeline
        for k in length_steps_of_tick(line.step_at_time(sec + nanosec * 1e-9), line.n_steps):
            length = commanded_length_ratio(self.profile, line.true_anomaly_of_step(k)) * self.nominal_length
            self.pub.publish(wire.length_bytes(*wire.stamp_parts(line.sim_time(k)), k, length))
            self.published_commands += 1


def main(args=None):
    from ..executable import run_node
    return run_node(LengthProfileNode, args)


if __name__ == "__main__":
    import sys
    sys.exit(main())
