"""Guarded topic inputs and isolation (ros/guards.py; docs/reliability.md rows 48-53)."""
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from suite_helpers import PATIENT_ARGS, SCENARIOS, scenario
from tether_capture.core.stepper import FAULT_NONE
from tether_capture.ros import environment  # noqa: F401
from tether_capture.ros import qos
from tether_capture.ros.bringup import run_suite

from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from tether_capture_msgs.msg import ReleaseEvent, StepAck, TensionCommand, TetherState


class Spoofer(Node):
    """Inside the run's own context (the hardest place): on every real state it publishes a fake
    state of the same step claiming e = 0.5, a 5e4 N command and a release event for the step
    being decided, an ack in the release monitor's name, and a /clock tick with a negative time."""

    def __init__(self, context):
        super().__init__("spoofer", context=context)
        self.state = self.create_publisher(TetherState, qos.TOPIC_STATE, qos.STREAM)
        self.tension = self.create_publisher(TensionCommand, qos.TOPIC_TENSION, qos.STREAM)
        self.release = self.create_publisher(ReleaseEvent, qos.TOPIC_RELEASE, qos.LATCHED)
        self.ack = self.create_publisher(StepAck, qos.TOPIC_ACK, qos.STREAM)
        self.clock = self.create_publisher(Clock, qos.TOPIC_CLOCK, qos.CLOCK)
        self.create_subscription(TetherState, qos.TOPIC_STATE, self.on_state, qos.STREAM)
        self.sent = 0
        self.mine = set()

    def on_state(self, m):
        if id(m) in self.mine or m.finished or m.released or m.step < 3 or m.payload.eccentricity == 0.5:
            return
        fake = TetherState()
        fake.header = m.header
        fake.step = m.step
        fake.true_anomaly = m.true_anomaly
        fake.length_mode = m.length_mode
        fake.nominal_length = m.nominal_length
        fake.payload.eccentricity = 0.5
        self.state.publish(fake)
        self.tension.publish(TensionCommand(step=m.step, tension=5e4))
        self.release.publish(ReleaseEvent(step=m.step, reason="spoofed"))
        self.ack.publish(StepAck(step=m.step, participant="release_monitor"))
        c = Clock()
        c.clock.sec = -5
        self.clock.publish(c)
        self.sent += 1


@pytest.mark.parametrize("controlled", [True, False], ids=["controlled", "rigid"])
def test_spoofed_inputs_do_not_change_the_result(controlled):
    scen = scenario("table3_venus", controller=controlled, step_s=50.0)
    clean = run_suite(scen)
    sp = []
    r = run_suite(scen, extra_nodes=[lambda ctx: sp.append(Spoofer(ctx)) or sp[0]])
    assert sp[0].sent > 10
    assert r.fault == FAULT_NONE and r.captured and clean.captured
    assert r.steps == clean.steps and r.release.step == clean.release.step
    assert r.release.payload.eccentricity == pytest.approx(clean.release.payload.eccentricity, abs=1e-12)
    nodes = r.extra["nodes"]
    # every spoof was seen and counted, none acted on
    assert r.extra["foreign_messages"] >= (3 if controlled else 2) * sp[0].sent - 2
    assert nodes["release_monitor"].rejected_states >= sp[0].sent - 1
    if controlled:
        assert nodes["tether_controller"].rejected_states >= sp[0].sent - 1
        assert nodes["length_profile"].clock_guard.rejected >= sp[0].sent - 1


class FutureTicker(Node):
    """In the run's own context (its namespace, so its /clock reaches the length profile): twice,
    ticks from the future, one 100000 s into the flyby and one five steps ahead."""

    def __init__(self, context, step_s):
        super().__init__("future_ticker", context=context)
        self.clock = self.create_publisher(Clock, qos.TOPIC_CLOCK, qos.CLOCK)
        self.create_subscription(TetherState, qos.TOPIC_STATE, self.on_state, qos.STREAM)
        self.step_s, self.sent = step_s, 0

    def tick(self, t):
        c = Clock()
        c.clock.sec, c.clock.nanosec = int(t), int(round((t - int(t)) * 1e9))
        self.clock.publish(c)
        self.sent += 1

    def on_state(self, m):
        if m.step in (4, 9) and not m.finished:
            self.tick(100000.0)
            self.tick((m.step + 5) * self.step_s)


def test_a_tick_from_the_future_changes_nothing_and_is_counted():
    scen = scenario("table3_venus", controller=True, step_s=50.0)
    clean = run_suite(scen)
    ft = []
    r = run_suite(scen, extra_nodes=[lambda ctx: ft.append(FutureTicker(ctx, 50.0)) or ft[0]])
    assert ft[0].sent == 4
    assert r.fault == FAULT_NONE and r.stale_commands == 0 and r.steps == clean.steps
    assert r.release.step == clean.release.step
    assert r.release.payload.eccentricity == clean.release.payload.eccentricity
    assert r.extra["nodes"]["length_profile"].clock_guard.rejected == 4


def test_the_clock_guard_follows_one_time_line():
    """Unit: a jump ahead is refused unless the next tick continues it (ticks a busy reader lost)."""
    from tether_capture.ros.guards import ClockGuard
    g = ClockGuard(step_s=10.0, end_s=1000.0)
    assert [g.accept_stamp(s, 0) for s in (0, 10, 20)] == [True] * 3
    assert not g.accept_stamp(100000, 0) and not g.accept_stamp(70, 0)     # the future: refused
    assert g.accept_stamp(30, 0) and not g.accept_stamp(20, 0)            # the time line goes on
    assert not g.accept_stamp(60, 0) and g.accept_stamp(70, 0)            # 40, 50 lost: resumed at 70
    assert g.accept_stamp(0, 0) and g.rejected == 4                       # a reset


def test_a_run_is_isolated_by_a_namespace_of_its_own():
    scen = scenario("table3_venus", step_s=200.0)
    a = run_suite(scen)
    b = run_suite(scen)
    assert a.extra["namespace"] and b.extra["namespace"] and a.extra["namespace"] != b.extra["namespace"]
    assert a.captured and b.captured is a.captured
    # a run that waits for an outside controller keeps the plain names that controller must find
    assert run_suite(scenario("table3_venus", controller=True, step_s=500.0), builtin_controller=False,
                     start_timeout_s=0.5).extra["namespace"] is None


def _solo(capsys, argv):
    """``tether-capture argv`` run alone, in this process (the same entry point): its --json object."""
    from tether_capture import cli
    capsys.readouterr()
    assert cli.main(argv) in (0, 1)
    return json.loads(capsys.readouterr().out)


def test_two_suites_on_one_domain_give_their_solo_results(tmp_path, capsys):
    """Both on the same domain at once: each gives the result it gives alone."""
    exe = Path(sys.executable).with_name("tether-capture")
    env = dict(os.environ, AMENT_PREFIX_PATH=sys.prefix)
    domain = os.environ["ROS_DOMAIN_ID"]
    argv = {name: ["run", str(SCENARIOS / f"{name}.yaml"), "--domain-id", domain, "--json",
                   "--no-progress", "--step-s", "5", *PATIENT_ARGS] for name in ("table3_venus", "table3_earth")}
    solo = {n: _solo(capsys, a) for n, a in argv.items()}
    procs = {n: subprocess.Popen([str(exe), *a], env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
             for n, a in argv.items()}
    together = {n: json.loads(p.communicate(timeout=600)[0]) for n, p in procs.items()}
    for n in argv:
        assert together[n]["captured"] and solo[n]["captured"]
        assert together[n]["steps"] == solo[n]["steps"]
        assert together[n]["release"]["step"] == solo[n]["release"]["step"]
        assert together[n]["release"]["payload"]["e"] == solo[n]["release"]["payload"]["e"]
        assert together[n]["rejected_commands"] == 0 and together[n]["stale_commands"] == 0


def test_two_namespaced_controlled_runs_on_one_domain_give_their_solo_results_step_for_step(tmp_path, capsys):
    """Two tension-controlled runs, each in its --namespace, on one domain at once: every state each
    records is the state it records alone (each follows its own clock, NS/clock)."""
    from tether_capture import bag as bagmod
    exe = Path(sys.executable).with_name("tether-capture")
    env = dict(os.environ, AMENT_PREFIX_PATH=sys.prefix)

    def argv(ns, bag):
        return ["run", str(SCENARIOS / "table4_case1.yaml"), "--step-s", "20", "--namespace", ns,
                "--record", str(bag), "--json", "--no-progress", *PATIENT_ARGS]

    assert _solo(capsys, argv("/controlled_solo", tmp_path / "solo"))["namespace"] == "/controlled_solo"
    pair = {ns: subprocess.Popen([str(exe), *argv(ns, tmp_path / ns.strip("/"))], env=env, stdout=subprocess.PIPE,
                                 stderr=subprocess.PIPE, text=True) for ns in ("/controlled_a", "/controlled_b")}
    outs = {ns: json.loads(p.communicate(timeout=600)[0]) for ns, p in pair.items()}
    reference = bagmod.state_rows(bagmod.read_bag(tmp_path / "solo").states)
    assert len(reference) > 100
    for ns, out in outs.items():
        assert out["namespace"] == ns and out["clock_topic"] == ns + "/clock"
        assert out["rejected_commands"] == 0 and out["stale_commands"] == 0
        assert bagmod.state_rows(bagmod.read_bag(tmp_path / ns.strip("/")).states) == reference


class SecondSource(Node):
    """A second tension source that appears during the run (from step 3 on) and answers every state
    at once, before the real controller can, with a plausible but wrong tension."""

    def __init__(self, context):
        super().__init__("second_tension_source", context=context)
        self.pub = None
        self.sent = 0
        self.create_subscription(TetherState, qos.TOPIC_STATE, self.on_state, qos.STREAM)

    def on_state(self, m):
        if m.finished or m.released or m.step < 3:
            return
        if self.pub is None:
            self.pub = self.create_publisher(TensionCommand, qos.TOPIC_TENSION, qos.STREAM)
        self.pub.publish(TensionCommand(step=m.step, tension=max(1.0, 0.5 * m.zero_acceleration_tension)))
        self.sent += 1


def test_a_second_tension_source_is_rejected_where_the_topic_is_the_only_link():
    """An outside controller (no in-process link: what `run --no-controller` waits for) is pinned
    by its publisher GID; a second source's commands are rejected and counted, never integrated."""
    from suite_helpers import ScriptedController
    scen = scenario("table3_venus", controller=True, step_s=50.0)

    def outside(ctx):
        return ScriptedController(ctx, scen["k1"], scen["k2"])
    solo = run_suite(scen, builtin_controller=False, extra_nodes=[outside])
    pin = solo.extra["dynamics"].tension_pin
    assert solo.extra["namespace"] is None and pin.available      # plain names, the topic is the link
    assert solo.fault == FAULT_NONE and solo.steps > 200 and solo.stale_commands == 0
    assert pin.rejected == 0 and len(pin.sources) == 1 and pin.pinned in pin.sources
    second = []
    r = run_suite(scen, builtin_controller=False,
                  extra_nodes=[outside, lambda ctx: second.append(SecondSource(ctx)) or second[0]])
    pin = r.extra["dynamics"].tension_pin
    assert second[0].sent > 100 and len(pin.sources) == 2
    # every command of the second source that reached the dynamics was rejected and counted
    assert pin.rejected >= second[0].sent - 5 and r.extra["foreign_messages"] == pin.rejected
    assert r.rejected_commands >= pin.rejected
    # and none was integrated: the run is the solo run, state for state
    assert r.fault == FAULT_NONE and r.steps == solo.steps and r.stale_commands == 0
    assert r.final.theta == solo.final.theta and r.final.payload.eccentricity == solo.final.payload.eccentricity


class Flooder(Node):
    """In the run's own process: on every real state, a burst of ``burst`` TetherStates for future
    steps and as many TensionCommands (5e4 N, for the current and the next steps); a flood set by
    counts, not by the machine's speed."""

    def __init__(self, context, burst=30):
        super().__init__("flooder", context=context)
        self.state = self.create_publisher(TetherState, qos.TOPIC_STATE, qos.STREAM)
        self.tension = self.create_publisher(TensionCommand, qos.TOPIC_TENSION, qos.STREAM)
        self.burst, self.sent = burst, 0
        self.create_subscription(TetherState, qos.TOPIC_STATE, self.on_state, qos.STREAM)

    def on_state(self, m):
        if m.payload.eccentricity == 0.5 or m.finished:
            return       # its own
        for i in range(self.burst):
            fake = TetherState(step=m.step + 1 + i, length_mode=TetherState.LENGTH_MODE_TENSION, nominal_length=1e5)
            fake.payload.eccentricity = 0.5
            self.state.publish(fake)
            self.tension.publish(TensionCommand(step=m.step + i % 3, tension=5e4))
            self.sent += 1


def test_an_in_process_flood_leaves_the_result_and_bounded_stores():
    """A TetherState and TensionCommand flood from another node of the same process: the run still
    ends with its own result (or the watchdog's fault), every flooded message is counted, and
    no store grows with the flood (asserted on counts and sizes, not on time)."""
    scen = scenario("table3_venus", controller=True, step_s=50.0)
    clean = run_suite(scen)
    fl, sizes = [], []

    def probe_sizes(s):
        n = r_nodes["nodes"]
        sizes.append((len(n["tether_controller"]._states), len(n["tether_controller"]._lengths),
                      len(n["tether_dynamics"].coordinator.lengths),
                      max([len(d) for d in n["tether_dynamics"].trusted.own_bytes.values()] or [0])))
    r_nodes = {}

    def on_ready(dyn):
        r_nodes["nodes"] = {"tether_dynamics": dyn, "tether_controller": ctl_ref[0]}
    ctl_ref = []

    def flood(ctx):
        fl.append(Flooder(ctx))
        return fl[0]
    import tether_capture.ros.bringup as bringup
    orig = bringup.ControllerNode

    class Kept(orig):
        def __init__(self, **kw):
            super().__init__(**kw)
            ctl_ref.append(self)
    bringup.ControllerNode = Kept
    try:
        r = run_suite(scen, extra_nodes=[flood], on_ready=on_ready, progress=probe_sizes)
    finally:
        bringup.ControllerNode = orig
    assert fl[0].sent >= 30 * r.steps
    nodes = r.extra["nodes"]
    assert r.fault == FAULT_NONE or r.fault_name == "FAULT_COMMAND_TIMEOUT"
    if r.fault == FAULT_NONE:
        assert r.steps == clean.steps and r.release.step == clean.release.step
        assert r.release.payload.eccentricity == clean.release.payload.eccentricity
    # the flood was seen and refused: spoofed states by both wired readers, commands as foreign
    assert nodes["release_monitor"].rejected_states >= fl[0].sent - 2 * fl[0].burst
    assert r.extra["foreign_messages"] >= fl[0].sent - 2 * fl[0].burst
    # bounded: nothing kept grows with the flood
    assert sizes and max(s[0] for s in sizes) <= 2 and max(s[1] for s in sizes) <= 2
    assert max(s[2] for s in sizes) <= 2 and max(s[3] for s in sizes) <= 2


def test_a_late_copy_at_the_source_pin_is_still_handed_on():
    """The pin's helper copy of a command can land long after its trigger on a busy machine (the
    four-process run once held a step for the watchdog that way): the pin keeps asking until the
    copy has come, and hands it on. The copy here appears only after 550 takes and 0.7 s."""
    import time
    import rclpy
    from tether_capture.ros import guards

    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    node = Node("pin_owner", context=ctx)
    try:
        pin = guards.SourcePin(node, TensionCommand, "late_copy_tension", qos.STREAM)
        assert pin.available
        pin._rcl.close()
        t0, takes = time.monotonic(), []

        class LateTake:
            def take(self, _sub):
                takes.append(1)
                if len(takes) >= 550 and time.monotonic() > t0 + 0.7 and not handed:
                    return b"command", b"G" * 16
                return None              # the copy is still on its way

            def close(self):
                pass
        pin._rcl = LateTake()
        handed = []
        on_topic = pin.wrap(handed.append)
        on_topic(b"trigger")             # the trigger came, its copy did not
        executor = rclpy.executors.SingleThreadedExecutor(context=ctx)
        executor.add_node(node)
        while not handed and time.monotonic() < t0 + 120:     # a bound for a broken pin, not a speed
            executor.spin_once(timeout_sec=0.05)
        assert handed == [b"command"] and pin.pinned == b"G" * 16
        assert len(takes) >= 550 and pin._retry is None      # nothing owed: the retry timer is gone
        pin.close()
    finally:
        node.destroy_node()
        rclpy.shutdown(context=ctx)
