"""The node classes on their own (not through the suite): release monitor, tension law, stepper,
bag writer. Each is built in a context of its own and fed directly; what it answers is checked
against an independent reference (the message documentation's formula, a parabola's minimum,
the in-core runner's states, the messages written)."""
import time

import pytest

from tether_capture.ros import environment  # noqa: F401
import rclpy
from rclpy.parameter import Parameter
from tether_capture_msgs.msg import LengthCommand, ReleaseEvent, StepAck, TensionCommand, TetherState

from suite_helpers import scenario
from tether_capture.incore import run_in_core
from tether_capture.scenario import NODE_PARAMETERS, make_stepper, ros_parameters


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
    values = ros_parameters(values)      # faults: and sensor: as the nodes take them (JSON text)
    return [Parameter(n, value=v) for n, v in values.items() if not (isinstance(v, list) and not v)]


def state(step, f, e2, released=False):
    m = TetherState()
    m.step = step
    m.true_anomaly = f
    m.payload.eccentricity = e2
    m.released = released
    return m


class Bench:
    """A node under test and a probe node in one executor: the probe publishes the node's inputs
    and records what it answers on its topics (the public interface, not internal calls)."""

    def __init__(self, ctx, node, inputs, outputs):
        from tether_capture.ros.executable import events_executor

        self.node = node
        self.probe = rclpy.create_node("test_bench", context=ctx)
        self.pubs = {topic: self.probe.create_publisher(cls, topic, profile) for topic, cls, profile in inputs}
        self.got = {topic: [] for topic, _, _ in outputs}
        for topic, cls, profile in outputs:
            self.probe.create_subscription(cls, topic, self.got[topic].append, profile)
        self.ex = events_executor(ctx)
        self.ex.add_node(node)
        self.ex.add_node(self.probe)
        assert self.until(lambda: all(p.get_subscription_count() for p in self.pubs.values())
                          and all(pub.get_subscription_count() for pub in node.publishers
                                  if pub.topic_name.lstrip("/") in {t.lstrip("/") for t in self.got})), "not matched"

    def until(self, cond, timeout=30.0):
        deadline = time.monotonic() + timeout
        while not cond() and time.monotonic() < deadline:
            self.ex.spin_once(timeout_sec=0.02)
        return cond()

    def close(self):
        self.ex.shutdown()
        self.node.destroy_node()
        self.probe.destroy_node()


def _release_bench(ctx, threshold):
    from tether_capture.ros import qos
    from tether_capture.ros.nodes.release import ReleaseNode

    node = ReleaseNode(context=ctx, parameter_overrides=[Parameter("capture_eccentricity", value=threshold)])
    return Bench(ctx, node, [(qos.TOPIC_STATE, TetherState, qos.STREAM)],
                 [(qos.TOPIC_ACK, StepAck, qos.STREAM), (qos.TOPIC_RELEASE, ReleaseEvent, qos.LATCHED_READER)])


def _feed_parabola(b):
    """e2 = 0.98 + (f - 0.30)^2 at f = 0, 0.05, ..., 0.60, one state per answer (as in lockstep)."""
    from tether_capture.ros import qos

    acks, events = b.got[qos.TOPIC_ACK], b.got[qos.TOPIC_RELEASE]
    for k in range(13):
        f = 0.05 * k
        b.pubs[qos.TOPIC_STATE].publish(state(k, f, 0.98 + (f - 0.30) ** 2))
        assert b.until(lambda: len(acks) + len(events) == k + 1), k
    return acks, events


def test_release_monitor_node_cuts_at_the_minimum_and_acks_every_other_state(ctx):
    b = _release_bench(ctx, 0.995)
    try:
        acks, events = _feed_parabola(b)
        assert len(events) == 1 and events[0].step == 6 and events[0].true_anomaly == pytest.approx(0.30)
        assert events[0].reason == "minimum_eccentricity"
        assert [a.step for a in acks] == [k for k in range(13) if k != 6]
        assert all(a.participant == b.node.get_fully_qualified_name() for a in acks)
    finally:
        b.close()


def test_release_monitor_node_never_cuts_above_its_threshold(ctx):
    b = _release_bench(ctx, 0.97)
    try:
        acks, events = _feed_parabola(b)
        assert events == [] and [a.step for a in acks] == list(range(13))
    finally:
        b.close()


def test_the_lockstep_readers_are_reliable_when_another_host_can_take_part():
    from rclpy.qos import ReliabilityPolicy
    from tether_capture.ros.qos import lockstep_reader_reliability as rel
    assert rel({"ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"}) == ReliabilityPolicy.BEST_EFFORT
    for env in ({"ROS_AUTOMATIC_DISCOVERY_RANGE": "SUBNET"}, {"ROS_AUTOMATIC_DISCOVERY_RANGE": "SYSTEM_DEFAULT"},
                {"ROS_AUTOMATIC_DISCOVERY_RANGE": "OFF"}, {},
                {"ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST", "ROS_STATIC_PEERS": "192.168.0.7"}):
        assert rel(env) == ReliabilityPolicy.RELIABLE, env


def test_the_nodes_read_the_lockstep_topics_best_effort_from_reliable_writers(ctx):
    """On one host (the suite's default discovery range, which the tests keep), the suite's own
    readers of states, acks, tensions and lengths are best effort (no
    acknowledgement per message to wake the writer's process), its writers reliable: a reliable
    reader such as a recorder still matches them, and a reliable writer such as an outside
    controller is heard by them (DDS: a best-effort reader matches a reliable writer, not the
    reverse)."""
    from rclpy.qos import QoSCompatibility, ReliabilityPolicy, qos_check_compatible
    from tether_capture.ros import qos
    from tether_capture.ros.nodes.controller import ControllerNode
    from tether_capture.ros.nodes.release import ReleaseNode

    scen = scenario("table4_case1")
    nodes = [ReleaseNode(context=ctx), ControllerNode(context=ctx, parameter_overrides=overrides(scen, "tether_controller"))]
    try:
        readers = {(n.get_name(), s.topic_name.lstrip("/")): s.qos_profile.reliability
                   for n in nodes for s in n.subscriptions}
        writers = {(n.get_name(), p.topic_name.lstrip("/")): p.qos_profile.reliability for n in nodes for p in n.publishers}
        for key in (("release_monitor", qos.TOPIC_STATE), ("tether_controller", qos.TOPIC_STATE),
                    ("tether_controller", qos.TOPIC_LENGTH)):
            assert readers[key] == ReliabilityPolicy.BEST_EFFORT, key
        for key in (("release_monitor", qos.TOPIC_ACK), ("tether_controller", qos.TOPIC_TENSION)):
            assert writers[key] == ReliabilityPolicy.RELIABLE, key
        # (writer, reader): the suite's writer with its own reader and with a reliable one; a
        # best-effort writer would be heard by no reliable reader
        assert qos_check_compatible(qos.STREAM, qos.LOCKSTEP_READER)[0] != QoSCompatibility.ERROR
        assert qos_check_compatible(qos.STREAM, qos.STREAM)[0] != QoSCompatibility.ERROR
        assert qos_check_compatible(qos.LOCKSTEP_READER, qos.STREAM)[0] == QoSCompatibility.ERROR
    finally:
        for n in nodes:
            n.destroy_node()


def test_tension_law_node_answers_with_the_documented_law(ctx):
    """TetherState.msg documents eq (43) in SI terms; the controller's command must be that, clamped."""
    from tether_capture.ros import qos
    from tether_capture.ros.nodes.controller import ControllerNode
    from tether_capture.ros.convert import state_msg

    scen = scenario("table4_case1", step_s=50.0)
    stepper = make_stepper(scen)
    for _ in range(3):   # a few steps into the flyby, holding the length (u = 0)
        stepper.advance(stepper.state().zero_acceleration_tension)
    msg = state_msg(stepper.state())
    assert msg.length_mode == TetherState.LENGTH_MODE_TENSION
    node = ControllerNode(context=ctx, parameter_overrides=overrides(scen, "tether_controller"))
    b = Bench(ctx, node, [(qos.TOPIC_STATE, TetherState, qos.STREAM), (qos.TOPIC_LENGTH, LengthCommand, qos.STREAM)],
              [(qos.TOPIC_TENSION, TensionCommand, qos.STREAM)])
    try:
        commands = b.got[qos.TOPIC_TENSION]
        lc = 1.02 * msg.nominal_length
        b.pubs[qos.TOPIC_STATE].publish(msg)
        assert not b.until(lambda: commands, timeout=0.5)     # waits for the length command of that step
        cmd = LengthCommand()
        cmd.header = msg.header
        cmd.step, cmd.length = msg.step, lc
        b.pubs[qos.TOPIC_LENGTH].publish(cmd)
        assert b.until(lambda: commands)
        assert len(commands) == 1 and commands[0].step == msg.step and commands[0].length_command == lc
        L, fd = msg.nominal_length, msg.true_anomaly_rate
        law = msg.zero_acceleration_tension + msg.tension_per_unit_u * (
            scen["k1"] * (msg.length - lc) / L + scen["k2"] * msg.length_rate / (L * fd))
        assert commands[0].unsaturated_tension == pytest.approx(law, rel=1e-9)
        clamped = min(max(law, scen["tension_min_n"]), scen["tension_max_n"])
        assert commands[0].tension == pytest.approx(clamped, rel=1e-9)
        assert commands[0].saturated == (clamped != law)
    finally:
        b.close()


def test_length_profile_answers_each_tick_with_the_next_steps_command(ctx):
    """The commanded length follows from the time line alone: /clock k is answered with the
    command of step k+1 (0 and 1 at tick 0, nothing beyond the last step), each stamped with its
    own step's time and valued on the profile, linear in the true anomaly between its nodes.
    At 1000-s steps the flyby's last step is a short one (0.27 of a step): its tick is its own."""
    from rosgraph_msgs.msg import Clock
    from tether_capture.ros import qos
    from tether_capture.ros.nodes.length_profile import LengthProfileNode

    scen = scenario("table4_case1", step_s=1000.0, length_profile=[1.0, 1.5])
    line = make_stepper(scen)
    last = line.n_steps
    assert 0.0 < line.sim_time(last) - line.sim_time(last - 1) < 0.5 * line.step_s
    node = LengthProfileNode(context=ctx, parameter_overrides=overrides(scen, "length_profile"))
    b = Bench(ctx, node, [(qos.TOPIC_CLOCK, Clock, qos.CLOCK)], [(qos.TOPIC_LENGTH, LengthCommand, qos.STREAM)])
    got = b.got[qos.TOPIC_LENGTH]

    def tick(k):
        t = line.sim_time(k)
        c = Clock()
        c.clock.sec, c.clock.nanosec = divmod(int(round(t * 1e9)), 10**9)
        b.pubs[qos.TOPIC_CLOCK].publish(c)

    try:
        for k, want in ((0, [0, 1]), (1, [2]), (2, [3]), (0, [0, 1])):     # then a reset's step 0
            n = len(got)
            tick(k)
            assert b.until(lambda: len(got) >= n + len(want)), k
            assert [m.step for m in got[n:]] == want
        for k in range(1, last + 1):
            tick(k)
        assert b.until(lambda: got[-1].step == last)
        assert not b.until(lambda: len(got) > 6 + last - 1, timeout=0.3)   # the last tick answers nothing
        assert [m.step for m in got[6:]] == list(range(2, last + 1))
        f0, f_end = line.true_anomaly_of_step(0), line.true_anomaly_of_step(last)
        L = scen["tether_length_m"]
        for m in got:
            t = line.sim_time(m.step)
            assert m.header.stamp.sec + m.header.stamp.nanosec * 1e-9 == pytest.approx(t, abs=1e-9)
            f = line.true_anomaly_of_step(m.step)
            assert m.length == pytest.approx(L * (1.0 + 0.5 * (f - f0) / (f_end - f0)), rel=1e-12)
    finally:
        b.close()


def test_controller_keeps_a_resets_length_commands_that_come_before_its_state(ctx):
    """After a reset the length profile answers step 0 with the commands of steps 0 and 1; when
    both come before state 0 the controller keeps them and answers states 0 and 1."""
    from tether_capture.ros import qos
    from tether_capture.ros.convert import state_msg
    from tether_capture.ros.nodes.controller import ControllerNode

    scen = scenario("table4_case1", step_s=50.0)
    stepper = make_stepper(scen)
    states = [state_msg(stepper.state())]
    stepper.advance(stepper.state().zero_acceleration_tension)
    states.append(state_msg(stepper.state()))
    node = ControllerNode(context=ctx, parameter_overrides=overrides(scen, "tether_controller"))
    b = Bench(ctx, node, [(qos.TOPIC_STATE, TetherState, qos.STREAM), (qos.TOPIC_LENGTH, LengthCommand, qos.STREAM)],
              [(qos.TOPIC_TENSION, TensionCommand, qos.STREAM)])
    commands = b.got[qos.TOPIC_TENSION]
    L = scen["tether_length_m"]

    def length(k):
        cmd = LengthCommand()
        cmd.header = states[k].header
        cmd.step, cmd.length = k, L * (1.0 + 0.01 * k)
        b.pubs[qos.TOPIC_LENGTH].publish(cmd)

    try:
        for k in (0, 1):                      # a first run: lengths ahead of their states
            length(k)
        for k in (0, 1):
            b.pubs[qos.TOPIC_STATE].publish(states[k])
            assert b.until(lambda: len(commands) == k + 1), k
        for k in (0, 1):                      # the reset: both lengths first, then the states
            length(k)
        b.until(lambda: False, timeout=0.3)
        for k in (0, 1):
            b.pubs[qos.TOPIC_STATE].publish(states[k])
            assert b.until(lambda: len(commands) == 3 + k), k
        assert [c.step for c in commands] == [0, 1, 0, 1]
        assert [c.length_command for c in commands] == [L, L * 1.01, L, L * 1.01]
    finally:
        b.close()


def test_stepper_node_alone_publishes_the_in_core_run(ctx):
    """tether_dynamics with no participant, free running: the states it publishes are the in-core
    runner's (the same stepper, no commands)."""
    from tether_capture.ros.executable import events_executor
    from tether_capture.ros.nodes.dynamics import DynamicsNode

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
    from tether_capture.ros.executable import events_executor
    from tether_capture.ros.nodes.recorder import RecorderNode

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


def test_every_node_executable_has_help_and_refuses_a_bad_command_line_in_one_line(tmp_path):
    """``--help`` on each console script: the usage, exit 0, nothing started. A params file that
    is not there, a malformed remap and a stray argument: one line naming it, exit 2, no traceback."""
    import subprocess
    import sys
    from pathlib import Path

    bindir = Path(sys.executable).parent
    names = ("tether_dynamics", "tether_controller", "length_profile", "release_monitor", "bag_recorder")
    runs = {("help", n): [str(bindir / n), "--help"] for n in names}
    runs[("missing params file", "tether_dynamics")] = [str(bindir / "tether_dynamics"), "--ros-args",
                                                       "--params-file", str(tmp_path / "nowhere.yaml")]
    runs[("bad remap", "release_monitor")] = [str(bindir / "release_monitor"), "--ros-args", "-r", "no_separator"]
    runs[("stray argument", "tether_controller")] = [str(bindir / "tether_controller"), "--fast"]
    procs = {k: subprocess.Popen(v, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True) for k, v in runs.items()}
    out = {}
    try:
        for k, p in procs.items():
            out[k] = (*p.communicate(timeout=120), p.returncode)
    finally:
        for p in procs.values():
            if p.poll() is None:
                p.kill()
    for n in names:
        stdout, stderr, code = out[("help", n)]
        assert code == 0, stderr[-2000:]
        assert stdout.startswith(f"usage: {n} ") and "--ros-args" in stdout
    assert "step_s" in out[("help", "tether_dynamics")][0]          # its parameters listed
    for (what, n), word in ((("missing params file", "tether_dynamics"), "params_file"),
                            (("bad remap", "release_monitor"), "--ros-args"),
                            (("stray argument", "tether_controller"), "--fast")):
        stdout, stderr, code = out[(what, n)]
        assert code == 2, (what, stderr[-2000:])
        lines = stderr.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith(f"{n}: error: ") and word in lines[0], (what, stderr[-2000:])
        assert "Traceback" not in stderr
