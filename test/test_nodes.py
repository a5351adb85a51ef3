"""The node classes on their own (not through the suite): release monitor, tension law, stepper,
bag writer. Each is built in a context of its own and fed directly; what it answers is checked
against an independent reference (the message documentation's formula, a parabola's minimum,
the in-core runner's states, the messages written)."""
import time

import pytest

from tether_capture.ros import environment  # noqa: F401
import rclpy
from rclpy.parameter import Parameter
from rclpy.serialization import deserialize_message, serialize_message
from tether_capture_msgs.msg import LengthCommand, TensionCommand, TetherState

from suite_helpers import scenario
from tether_capture.incore import run_in_core
from tether_capture.scenario import NODE_PARAMETERS, make_stepper


@pytest.fixture
def ctx():
    c = rclpy.Context()
    rclpy.init(args=["test_nodes"], context=c)
    yield c
    rclpy.shutdown(context=c)


def overrides(scen, role, **extra):
    """The node's parameters of ``scen`` as parameter overrides (what a params file would give it)."""
    values = {n: scen.get(n) for n in NODE_PARAMETERS[role] if n != "lockstep_participants"}
    values.update(extra)
    return [Parameter(n, value=v) for n, v in values.items() if not (isinstance(v, list) and not v)]


def state(step, f, e2, released=False):
    m = TetherState()
    m.step = step
    m.true_anomaly = f
    m.payload.eccentricity = e2
    m.released = released
    return m


def test_release_monitor_node_cuts_at_the_minimum_and_acks_every_other_state(ctx):
    from tether_capture.ros.release_node import ReleaseNode

    node = ReleaseNode(context=ctx, parameter_overrides=[Parameter("capture_eccentricity", value=0.995)])
    acks, events = [], []
    node.direct_ack = lambda m, raw=None: acks.append(m)
    node.direct_release = lambda m, raw=None: events.append(m)
    try:
        fs = [0.05 * k for k in range(13)]                     # the minimum of the parabola at f = 0.30
        for k, f in enumerate(fs):
            node._on_state(state(k, f, 0.98 + (f - 0.30) ** 2))
        assert len(events) == 1 and events[0].step == 6 and events[0].true_anomaly == pytest.approx(0.30)
        assert events[0].reason == "minimum_eccentricity"
        assert [a.step for a in acks] == [k for k in range(13) if k != 6]
        assert all(a.participant == node.get_fully_qualified_name() for a in acks)
    finally:
        node.destroy_node()


def test_release_monitor_node_never_cuts_above_its_threshold(ctx):
    from tether_capture.ros.release_node import ReleaseNode

    node = ReleaseNode(context=ctx, parameter_overrides=[Parameter("capture_eccentricity", value=0.97)])
    acks, events = [], []
    node.direct_ack = lambda m, raw=None: acks.append(m)
    node.direct_release = lambda m, raw=None: events.append(m)
    try:
        for k in range(13):
            node._on_state(state(k, 0.05 * k, 0.98 + (0.05 * k - 0.30) ** 2))
        assert events == [] and len(acks) == 13
    finally:
        node.destroy_node()


def test_tension_law_node_answers_with_the_documented_law(ctx):
    """TetherState.msg documents eq (43) in SI terms; the controller's command must be that, clamped."""
    from tether_capture.ros.controller_node import ControllerNode
    from tether_capture.ros.convert import state_msg

    scen = scenario("table4_case1", step_s=50.0)
    stepper = make_stepper(scen)
    node = ControllerNode(context=ctx, parameter_overrides=overrides(scen, "tether_controller"))
    commands = []

    class Capture:          # what the node publishes on tension_command, decoded
        def publish(self, m):
            commands.append(deserialize_message(bytes(m), TensionCommand) if isinstance(m, (bytes, bytearray, memoryview)) else m)

    node.pub = Capture()
    try:
        for _ in range(3):
            stepper.advance(None if not commands else commands[-1].tension)
        msg = state_msg(stepper.state())
        assert msg.length_mode == TetherState.LENGTH_MODE_TENSION
        lc = 1.02 * msg.nominal_length
        node._on_raw_state(serialize_message(msg))                  # as the raw subscription hands it over
        assert commands == []                                  # waits for the length command of that step
        cmd = LengthCommand()
        cmd.step, cmd.length = msg.step, lc
        cmd.header.frame_id = msg.header.frame_id
        node._on_raw_length(serialize_message(cmd))
        assert len(commands) == 1 and commands[0].step == msg.step
        L, fd = msg.nominal_length, msg.true_anomaly_rate
        law = msg.zero_acceleration_tension + msg.tension_per_unit_u * (
            scen["k1"] * (msg.length - lc) / L + scen["k2"] * msg.length_rate / (L * fd))
        assert commands[0].unsaturated_tension == pytest.approx(law, rel=1e-9)
        clamped = min(max(law, scen["tension_min_n"]), scen["tension_max_n"])
        assert commands[0].tension == pytest.approx(clamped, rel=1e-9)
        assert commands[0].saturated == (clamped != law)
    finally:
        node.destroy_node()


def test_stepper_node_alone_publishes_the_in_core_run(ctx):
    """tether_dynamics with no participant, free running: the states it publishes are the in-core
    runner's (the same stepper, no commands)."""
    from tether_capture.ros.bringup import events_executor
    from tether_capture.ros.dynamics_node import DynamicsNode

    scen = scenario("table3_venus", step_s=400.0)
    seen = []
    node = DynamicsNode(context=ctx, parameter_overrides=overrides(scen, "tether_dynamics", mode="free_run",
                                                                   real_time_factor=1e6), participants=[],
                        on_state=seen.append, start_settle_s=0.0)
    ex = events_executor(ctx)
    ex.add_node(node)
    try:
        deadline = time.monotonic() + 300.0
        while not node.finished and time.monotonic() < deadline:
            ex.spin_once(timeout_sec=0.1)
        assert node.finished and not node.start_failed
        ref = run_in_core(scen, keep_states=True).states
        assert len(seen) == len(ref) == node.published_states
        for a, b in zip(seen, ref):
            assert a.step == b.step and a.true_anomaly == b.true_anomaly
            assert (a.theta, a.theta_rate, a.payload.eccentricity) == (b.theta, b.theta_rate, b.payload.eccentricity)
    finally:
        ex.shutdown()
        node.destroy_node()


def test_bag_writer_node_records_what_was_published(ctx, tmp_path):
    from tether_capture import bag
    from tether_capture.ros import qos
    from tether_capture.ros.bringup import events_executor
    from tether_capture.ros.recorder_node import RecorderNode

    scen = scenario("table3_venus")
    path = tmp_path / "b"
    rec = RecorderNode(path, scenario_yaml=bag.scenario_yaml_text(scen), context=ctx)
    talker = rclpy.create_node("talker", context=ctx)
    pub = talker.create_publisher(TetherState, qos.TOPIC_STATE, qos.STREAM)
    ex = events_executor(ctx)
    ex.add_node(rec)
    ex.add_node(talker)
    try:
        deadline = time.monotonic() + 30.0
        while not pub.get_subscription_count() and time.monotonic() < deadline:
            ex.spin_once(timeout_sec=0.05)
        sent = []
        for k in range(5):
            m = state(k, -1.0 + 0.1 * k, 1.2 - 0.01 * k)
            m.header.stamp.sec = 10 * k
            m.finished = k == 4
            pub.publish(m)
            sent.append(m)
        deadline = time.monotonic() + 30.0
        while rec.counts.get("/tether_state", 0) < 5 and time.monotonic() < deadline:
            ex.spin_once(timeout_sec=0.05)
        rec.close()
        got = bag.read_bag(path)
        assert [s.step for s in got.states] == [0, 1, 2, 3, 4]
        assert [s.true_anomaly for s in got.states] == [m.true_anomaly for m in sent]
        assert [s.payload.eccentricity for s in got.states] == [m.payload.eccentricity for m in sent]
        assert [s.header.stamp.sec for s in got.states] == [0, 10, 20, 30, 40]
        assert bag.info(path)["topics"]["/tether_state"] == 5
    finally:
        ex.shutdown()
        rec.destroy_node()
        talker.destroy_node()
