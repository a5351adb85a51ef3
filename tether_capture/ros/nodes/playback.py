"""Open-loop replay: answers each state with the command a bag recorded for that step.

Stands in for the live controller (``--tension-from BAG``) or the length profile
(``--length-from BAG``): a recorded controller against a changed simulator.
A step the bag has no command for is not answered (the watchdog then holds the
last command, as for any silent controller). Each answers what the node it stands in
for answers: the tension playback the states a controller reads (the measured ones
with a sensor model), the length playback each /clock tick with the command of the step
after it, as the length profile does (``lockstep.length_steps_of_tick``).
"""
from __future__ import annotations

from .. import environment  # noqa: F401
from builtin_interfaces.msg import Time
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from tether_capture_msgs.msg import LengthCommand, TensionCommand, TetherState

from ...lockstep import length_steps_of_tick
from ...scenario import make_stepper
from ...topics import controller_state_topic
from .. import guards, qos, wire
from ..convert import FRAME_ID, stamp_seconds


class TensionPlaybackNode(Node):
    def __init__(self, commands: dict, *, sensor=None, context=None, name: str = "tension_playback"):
        """``commands``: step -> (tension N, saturated, unsaturated N); ``sensor``: the scenario's
        sensor model (the states are then read on tether_state/measured)."""
        super().__init__(name, context=context)
        self.commands = dict(commands)
        self.missing = 0
        self.pub = self.create_publisher(TensionCommand, qos.TOPIC_TENSION, qos.STREAM)
        self.create_subscription(TetherState, controller_state_topic(sensor), self._on_state, qos.STREAM)

    def _on_state(self, msg: TetherState):
        if msg.released or msg.finished or msg.length_mode != TetherState.LENGTH_MODE_TENSION:
            return
        rec = self.commands.get(msg.step)
        if rec is None:
            self.missing += 1
            return
        cmd = TensionCommand()
        cmd.header = msg.header
        cmd.step = msg.step
        cmd.tension, cmd.saturated, cmd.unsaturated_tension = rec
        self.pub.publish(cmd)


class LengthPlaybackNode(Node):
    def __init__(self, scen, lengths: dict, *, context=None, name: str = "length_playback"):
        """``lengths``: step -> commanded length (m)."""
        super().__init__(name, context=context)
        self.lengths = dict(lengths)
        self.timeline = make_stepper(scen)
        self.pub = self.create_publisher(LengthCommand, qos.TOPIC_LENGTH, qos.STREAM)
        self.clock_guard = guards.ClockGuard()
        self.create_subscription(Clock, qos.TOPIC_CLOCK, self._on_clock, qos.CLOCK)

    def _on_clock(self, msg: Clock):
        if not self.clock_guard.accept(msg):
            return   # a negative or backwards tick (counted)
        line = self.timeline
        for k in length_steps_of_tick(line.step_at_time(stamp_seconds(msg.clock)), line.n_steps):
            if k not in self.lengths:
                continue
            cmd = LengthCommand()
            sec, nanosec = wire.stamp_parts(line.sim_time(k))
            cmd.header.stamp = Time(sec=sec, nanosec=nanosec)
            cmd.header.frame_id = FRAME_ID
            cmd.step = k
            cmd.length = self.lengths[k]
            self.pub.publish(cmd)
