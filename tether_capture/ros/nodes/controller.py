"""tether_controller: the tension law of eq (43) on TetherState and LengthCommand.

For each state k (tether not cut, tension-controlled) it waits for the
LengthCommand answering step k (matched by its step field, whatever the order of
arrival), evaluates the law with the core and publishes a TensionCommand for step k,
clamped to [tension_min_n, tension_max_n], stating the commanded length, gains and
clamp it used. k1, k2 and the clamp can be set while it runs (``ros2 param set``
or any parameter client); a change applies from the next command computed.
Any node speaking the same topics can replace it (docs/interfaces.md).

Each state goes through one path (``on_state``), whether decoded from the topic or, in the
run's own process, taken as the dynamics node's own state object (``use_direct_link``); each
command through one publish path (the topic, and the in-process link when there is one).
"""
from __future__ import annotations

import math
from collections import namedtuple

from .. import environment  # noqa: F401
from rclpy.node import Node
from tether_capture_msgs.msg import LengthCommand, TensionCommand, TetherState

from ...core.control import TensionLaw
from ...lockstep import MAX_LENGTHS_KEPT
from ...scenario import check_value, make_tension_law
from ...topics import controller_state_topic
from .. import guards, qos, wire
from ..convert import FRAME_ID
from ..parameters import declare_node_parameters, live_update_check
from ..raw_tap import recordable

ROLE = "tether_controller"


class ControllerNode(Node):
    def __init__(self, *, context=None, name: str = ROLE, parameter_overrides=None):
        super().__init__(name, context=context, parameter_overrides=parameter_overrides)
        self.scen = declare_node_parameters(self, ROLE)
        # the publisher before the compiled law is loaded (peers discover the node meanwhile); the
        # subscriptions after it, so that no state is answered before the law is ready
        self.pub = recordable(self, self.create_publisher(TensionCommand, qos.TOPIC_TENSION, qos.STREAM))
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
        self._next_run = None               # a reset's length commands that came before its state 0
        self._states = {}
        self._lengths = {}
        self._state_of = None              # the in-process link (use_direct_link): own states by their bytes
        self._direct_command = None        # ... and where the commands go besides the topic
        self.rejected_states = 0
        # raw: a wired controller takes the dynamics node's own state object and never decodes the bytes
        # with a sensor model (core/sensor.py) the law reads the measured states, not the truth
        self.create_subscription(TetherState, controller_state_topic(self.scen["sensor"]), self._on_raw_state,
                                 qos.LOCKSTEP_READER, raw=True)
        self.create_subscription(LengthCommand, qos.TOPIC_LENGTH, self._on_raw_length, qos.LOCKSTEP_READER, raw=True)
        self.add_on_set_parameters_callback(live_update_check(self.scen, ROLE))
        self.add_post_set_parameters_callback(self._on_parameters_set)

    def use_direct_link(self, state_of, *, tension):
        """Link to a dynamics node in this process (ros/guards.wire): ``state_of(raw)`` is its own
        state for the bytes it published (None: not its state, refused and counted), and every
        TensionCommand goes to ``tension(Tension, raw bytes)`` as well as to the topic."""
        self._state_of = state_of
        self._direct_command = tension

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
    def _on_raw_state(self, data: bytes):
        # a state in the suite's frame from another process: its fields by one struct call, not decoded
        read = wire.read_state(data) if self._state_of is None else None
        if read is None:
            got = guards.received_state(self, data, TetherState, self._state_of)
            if got is None:
                return
            msg, s = got
            if s is None:
                if msg.length_mode != TetherState.LENGTH_MODE_TENSION and not (msg.released or msg.finished):
                    return
                stamp = msg.header.stamp
                self.on_state(_Pending(msg.step, msg.released, msg.finished, stamp.sec, stamp.nanosec,
                                        msg.header.frame_id, msg))
                return
            read = (*wire.stamp_parts(s.sim_time), s)       # the dynamics node's own state
        sec, nanosec, s = read
        if s.tension_controlled or s.released or s.finished:
            self.on_state(_Pending(s.step, s.released, s.finished, sec, nanosec, FRAME_ID, s))

    def on_state(self, p):
        """The one path of a state: ``p``, the state to answer (from a decoded message or the
        dynamics node's own state; a spoofed one never gets here, ros/guards.received_state)."""
        if p.released or p.finished:
            self._lengths.clear()         # nothing more to answer: what waits for an answer goes
            self._states.clear()
            return
        if len(self._states) > 1000:
            self.rejected_states += 1     # a flood: the store stays bounded
            return
        if p.step == 0 and self._answered >= 0:
            self._restart()
        if p.step <= self._answered:
            return
        self._states[p.step] = p
        self._answer(p.step)

    def _on_raw_length(self, data: bytes):
        fields = wire.length_fields(data)
        if fields is None:
            self.rejected_lengths += 1
            return
        self._on_length(*fields)

    def _on_length(self, step: int, value: float):
        L = self.scen["tether_length_m"]
        if not (math.isfinite(value) and 0.5 * L <= value <= 2.0 * L):
            # refused: the law never sees it; the last valid command stands in for it
            self.rejected_lengths += 1
            self.get_logger().warning(f"length command {value!r} m for step {step} refused: "
                                      f"allowed [{0.5 * L:g}, {2.0 * L:g}] m")
            value = self._last_length
        self._last_length = value
        if step == 0 and self._answered >= 0:
            self._next_run = {}          # a reset's step 0 (ResetSimulation): kept for when its state comes
        kept = self._next_run is not None and len(self._next_run) <= MAX_LENGTHS_KEPT
        if kept:
            self._next_run[step] = value   # with the ones after it (the profile is a step ahead)
        if step <= self._answered or len(self._lengths) > MAX_LENGTHS_KEPT:
            if not kept:
                self.rejected_lengths += 1   # stale, duplicate, or a flood from the future
            return
        self._lengths[step] = value
        self._answer(step)

    def _restart(self):
        """Step 0 again: the run was reset (ResetSimulation); answer it from scratch."""
        self._answered = -1
        self._states = {}
        self._lengths = self._next_run or {}
        self._next_run = None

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
        d = self.law.command(state.state, length)     # the published fields (docs/interfaces.md's recipe)
        if d.saturated:
            self.saturated_steps += 1
        v = self.scen.values
        k1, k2, t_min, t_max = v["k1"], v["k2"], v["tension_min_n"], v["tension_max_n"]
        if state.frame_id == FRAME_ID:
            out = wire.tension_bytes(state.sec, state.nanosec, step, d.tension, d.saturated, d.unsaturated,
                                     length, k1, k2, t_min, t_max)
        else:
            cmd = TensionCommand()
            cmd.header.stamp.sec, cmd.header.stamp.nanosec = state.sec, state.nanosec
            cmd.header.frame_id = state.frame_id
            cmd.step = step
            cmd.tension = d.tension
            cmd.saturated = d.saturated
            cmd.unsaturated_tension = d.unsaturated
            cmd.length_command = length
            cmd.k1, cmd.k2, cmd.tension_min, cmd.tension_max = k1, k2, t_min, t_max
            out = cmd
        self.published_commands += 1
        self._publish(out, step, d, length)

    def _publish(self, out, step: int, d, length: float):
        """The one publish path: ``out`` (a message, or its bytes) on the topic, and the command to
        the in-process dynamics node when linked (with the bytes, by which it knows its copy)."""
        self.pub.publish(out)
        if self._direct_command is not None:
            self._direct_command(wire.Tension(step, d.tension, d.saturated, length),
                                 out if isinstance(out, bytes) else None)


# a state waiting for its length command: what the answer needs of it (``state``: the message or
# the core StepState, both with the published fields the law reads)
_Pending = namedtuple("_Pending", "step released finished sec nanosec frame_id state")


def main(args=None):
    from ..executable import run_node
    return run_node(ControllerNode, args)


if __name__ == "__main__":
    import sys
    sys.exit(main())
