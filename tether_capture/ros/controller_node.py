"""tether_controller: the tension law of eq (43) on TetherState and LengthCommand.

For each state k (tether not cut, tension-controlled) it waits for the
LengthCommand answering step k (matched by its step field, whatever the order of
arrival), evaluates the law with the core and publishes a TensionCommand for step k,
clamped to [tension_min_n, tension_max_n], stating the commanded length, gains and
clamp it used. k1, k2 and the clamp can be set while it runs (``ros2 param set``
or any parameter client); a change applies from the next command computed.
Any node speaking the same topics can replace it (docs/interfaces.md).
"""
from __future__ import annotations

import math

from . import environment  # noqa: F401
from rclpy.node import Node
from tether_capture_msgs.msg import LengthCommand, TensionCommand, TetherState

from ..core.control import TensionLaw
from ..scenario import check_value, make_tension_law
from . import qos
from .convert import nondimensional_state
from .parameters import declare_node_parameters, live_update_check

ROLE = "tether_controller"


class ControllerNode(Node):
    def __init__(self, *, context=None, name: str = ROLE, parameter_overrides=None):
        super().__init__(name, context=context, parameter_overrides=parameter_overrides)
        self.scen = declare_node_parameters(self, ROLE)
        flyby = self.scen.flyby(initial=False)
        self._law_params = flyby.params()
        self.law = self._make_law(self.scen.values)
        # load the compiled law now, before the topics exist: the first answer is then as quick
        # as the others (a separately started controller would otherwise miss command_timeout_s)
        self.law.decide(flyby.f_start, flyby.initial_state(), 1.0)
        self._pending = None                # live parameter changes, applied at the next command
        self.parameter_changes = 0
        self.saturated_steps = 0
        self.published_commands = 0
        self.rejected_lengths = 0          # non-finite or out-of-range length commands, refused
        self._last_length = self.scen["tether_length_m"]
        self._answered = -1
        self._states = {}
        self._lengths = {}
        self.direct_command = self.state_check = None   # guards.wire (same process)
        self.rejected_states = 0
        self.pub = self.create_publisher(TensionCommand, qos.TOPIC_TENSION, qos.STREAM)
        self.create_subscription(TetherState, qos.TOPIC_STATE, self._on_state, qos.STREAM)
        self.create_subscription(LengthCommand, qos.TOPIC_LENGTH, self._on_length, qos.STREAM)
        self.add_on_set_parameters_callback(live_update_check(self.scen, ROLE))
        self.add_post_set_parameters_callback(self._on_parameters_set)

    def _make_law(self, v) -> TensionLaw:
        return make_tension_law(v, self._law_params)

    def _on_parameters_set(self, params):
        pending = dict(self._pending or {})
        for p in params:
            if p.name in ("k1", "k2", "tension_min_n", "tension_max_n"):
                pending[p.name] = check_value(p.name, p.value)
        self._pending = pending

    def _apply_pending(self):
        """Live changes take effect here, between two commands (a step boundary)."""
        values = dict(self.scen.values)
        values.update(self._pending)
        self._pending = None
        self.law = self._make_law(values)
        self.scen = type(self.scen)(values, self.scen.source)
        self.parameter_changes += 1
        self.get_logger().info(f"gains now k1 = {values['k1']:g}, k2 = {values['k2']:g}, clamp "
                               f"[{values['tension_min_n']:g}, {values['tension_max_n']:g}] N")

    # --- inputs (each topic handled in one place) ------------------------------------
    def _on_state(self, msg: TetherState):
        if msg.released or msg.finished or msg.length_mode != TetherState.LENGTH_MODE_TENSION:
            return
        if (self.state_check is not None and not self.state_check(msg)) or len(self._states) > 1000:
            self.rejected_states += 1     # spoofed, or a flood: the store stays bounded
            return
        if msg.step <= self._answered:
            return
        self._states[msg.step] = msg
        self._answer(msg.step)

    def _on_length(self, msg: LengthCommand):
        L = self.scen["tether_length_m"]
        value = msg.length
        if not (math.isfinite(value) and 0.5 * L <= value <= 2.0 * L):
            # refused: the law never sees it; the last valid command stands in for it
            self.rejected_lengths += 1
            self.get_logger().warning(f"length command {value!r} m for step {msg.step} refused: "
                                      f"allowed [{0.5 * L:g}, {2.0 * L:g}] m")
            value = self._last_length
        self._last_length = value
        if msg.step <= self._answered or len(self._lengths) > 1000:
            self.rejected_lengths += 1   # stale, duplicate, or a flood from the future
            return
        self._lengths[msg.step] = value
        self._answer(msg.step)

    def _answer(self, step: int):
        state = self._states.get(step)
        length = self._lengths.get(step)
        if state is None or length is None:
            return
        if self._pending:
            self._apply_pending()
        self._answered = step
        # forget what is older than this step: lockstep never goes back
        self._states = {k: v for k, v in self._states.items() if k > step}
        self._lengths = {k: v for k, v in self._lengths.items() if k > step}
        d = self.law.decide(state.true_anomaly, nondimensional_state(state), length / state.nominal_length)
        if d.saturated:
            self.saturated_steps += 1
        cmd = TensionCommand()
        cmd.header.stamp = state.header.stamp
        cmd.header.frame_id = state.header.frame_id
        cmd.step = step
        cmd.tension = d.tension
        cmd.saturated = d.saturated
        cmd.unsaturated_tension = d.unsaturated
        cmd.length_command = length
        cmd.k1 = self.scen["k1"]
        cmd.k2 = self.scen["k2"]
        cmd.tension_min = self.scen["tension_min_n"]
        cmd.tension_max = self.scen["tension_max_n"]
        self.pub.publish(cmd)
        self.published_commands += 1
        if self.direct_command is not None:
            self.direct_command(cmd)


def main(args=None):
    from .executable import run_node
    return run_node(ControllerNode, args)


if __name__ == "__main__":
    import sys
    sys.exit(main())
