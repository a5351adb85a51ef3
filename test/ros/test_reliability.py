"""Reliability: message fuzzing, soak, kill, isolation (see docs/reliability.md)."""
import json
import math
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from suite_helpers import PATIENT_ARGS, SCENARIOS, ScriptedController, scenario
from tether_capture import bag as bagmod
from tether_capture.core.stepper import FAULT_BAD_COMMAND, FAULT_NONE
from tether_capture.ros import environment  # noqa: F401
from tether_capture.ros import qos
from tether_capture.ros.bringup import run_suite

from rclpy.node import Node
from tether_capture_msgs.msg import LengthCommand, ReleaseEvent, StepAck, TensionCommand, TetherState

EXTREMES = [float("nan"), float("inf"), -float("inf"), 0.0, -1.0, 1e300, -1e300, 5e-324, 1e-300]


class Fuzzer(Node):
    """On every state, publishes random and extreme messages on the chosen input topics."""

    def __init__(self, context, topics, seed, per_state=3):
        super().__init__("fuzzer", context=context)
        self.rng = np.random.default_rng(seed)
        self.topics = topics
        self.per_state = per_state
        self.sent = 0
        self.pubs = {
            "tension": self.create_publisher(TensionCommand, qos.TOPIC_TENSION, qos.STREAM),
            "length": self.create_publisher(LengthCommand, qos.TOPIC_LENGTH, qos.STREAM),
            "ack": self.create_publisher(StepAck, qos.TOPIC_ACK, qos.STREAM),
            "release": self.create_publisher(ReleaseEvent, qos.TOPIC_RELEASE, qos.LATCHED),
        }
        self.create_subscription(TetherState, qos.TOPIC_STATE, self.on_state, qos.STREAM)

    def _value(self):
        r = self.rng.random()
        if r < 0.5:
            return float(self.rng.choice(EXTREMES))
        return float(self.rng.normal(0.0, 1e4))

    def _step(self, k):
        r = self.rng.random()
        if r < 0.3:
            return int(k)
        if r < 0.6:
            return int(max(0, k + self.rng.integers(-3, 4)))
        return int(self.rng.integers(0, 2**63 - 1))

    def on_state(self, m):
        for _ in range(self.per_state):
            topic = self.topics[int(self.rng.integers(len(self.topics)))]
            if topic == "tension":
                msg = TensionCommand(step=self._step(m.step), tension=self._value())
            elif topic == "length":
                msg = LengthCommand(step=self._step(m.step), length=self._value())
            elif topic == "ack":
                msg = StepAck(step=self._step(m.step), participant=str(self.rng.choice(["x", "", "release"])))
            else:
                # stale or far-future steps only: a release for the step being decided is a
                # legitimate message (it would cut the tether), not a malformed one
                if self.rng.random() < 0.5 and m.step >= 4:
                    k = int(m.step) - int(self.rng.integers(1, 4))
                else:
                    k = int(m.step) + int(self.rng.integers(10, 2**62))
                msg = ReleaseEvent(step=k, reason="fuzz")
            self.pubs[topic].publish(msg)
            self.sent += 1


def _states_finite(states):
    return all(math.isfinite(s.theta) and math.isfinite(s.length) and math.isfinite(s.tension_cm) for s in states)


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_fuzzed_tension_commands_fault_cleanly(seed):
    scen = scenario("table3_venus", controller=True, step_s=50.0)
    fz = []
    r = run_suite(scen, keep_states=True, extra_nodes=[lambda ctx: fz.append(Fuzzer(ctx, ["tension"], seed)) or fz[0]])
    assert fz[0].sent > 0
    assert r.final.finished
    assert _states_finite(r.states)
    # a bad value ends the run with the fault; wrong step indices are counted
    assert r.fault in (FAULT_NONE, FAULT_BAD_COMMAND)
    assert r.rejected_commands >= 1


@pytest.mark.parametrize("seed", [4, 5])
def test_fuzzed_lengths_acks_and_releases_never_stop_the_run(seed):
    # a fuzzed length seen for the current step makes the dynamics refuse that step's tension, and
    # the watchdog integrates the step after command_timeout_s: 0.5 s, not the default 2 s, which
    # made this test 23-32 s of waiting (15 such steps). A stale step holds the last tension for
    # 50 s of flight, harmless; ten in a row would fault the run.
    scen = scenario("table3_venus", controller=True, step_s=50.0, command_timeout_s=0.5)
    fz = []
    r = run_suite(scen, keep_states=True,
                  extra_nodes=[lambda ctx: fz.append(Fuzzer(ctx, ["length", "ack", "release"], seed)) or fz[0]])
    assert r.fault == FAULT_NONE and r.final.finished and r.captured
    assert _states_finite(r.states)
    ctl = r.extra["nodes"]["tether_controller"]
    assert ctl.rejected_lengths > 0
    assert r.rejected_commands > 0          # release events for other steps


def _rss_mb():
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024
    return 0.0


def test_soak_fifty_runs_in_one_process():
    scen = scenario("table3_venus", controller=True, step_s=200.0)
    samples = []
    for i in range(50):
        r = run_suite(scen)
        assert r.captured
        samples.append((_rss_mb(), threading.active_count(), len(os.listdir("/proc/self/fd")),
                        len(os.listdir("/proc/self/task"))))
    base = samples[4]
    last = samples[-1]
    assert last[0] - base[0] < 30.0, samples          # memory (MB)
    assert last[1] <= base[1], samples                 # Python threads
    assert last[2] <= base[2] + 3, samples             # file descriptors
    assert last[3] <= base[3] + 2, samples             # OS threads


def test_sigkill_loses_at_most_the_flush_interval(tmp_path):
    """The pace is set by this test, not by the machine: a lockstep run whose controller (here)
    answers steps 0 .. N-1 and then falls silent. Once the run has been idle for longer than the
    flush interval, everything it published must be on disk; SIGKILL then loses nothing."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from tether_capture.ros.nodes.recorder import FLUSH_INTERVAL_S

    n_answered = 40
    bag = tmp_path / "killed"
    scen_file = tmp_path / "scen.yaml"
    scen_file.write_text(bagmod.scenario_yaml_text(scenario(
        "table3_venus", controller=True, step_s=50.0, command_timeout_s=3600.0)))
    exe = Path(sys.executable).with_name("tether-capture")
    env = dict(os.environ, AMENT_PREFIX_PATH=sys.prefix)
    proc = subprocess.Popen([str(exe), "run", str(scen_file), "--no-controller", "--record", str(bag),
                             "--no-progress"], env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    scen = scenario("table3_venus", controller=True)
    ctl = ScriptedController(ctx, scen["k1"], scen["k2"], script=lambda k: "silent" if k >= n_answered else None)
    seen = []
    ctl.create_subscription(TetherState, qos.TOPIC_STATE, lambda m: seen.append(m.step), qos.STREAM)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(ctl)
    try:
        t_end = time.monotonic() + 120          # a safety net only: nothing below depends on it
        while n_answered not in seen and time.monotonic() < t_end and proc.poll() is None:
            ex.spin_once(timeout_sec=0.05)
        assert n_answered in seen, "the run never reached the silent step"
        # idle: nothing new is published; wait past the flush interval (and the 5 ms poll)
        t_idle = time.monotonic() + FLUSH_INTERVAL_S + 2.0
        while time.monotonic() < t_idle:
            ex.spin_once(timeout_sec=0.05)
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
        ex.shutdown()
        ctl.destroy_node()
        rclpy.shutdown(context=ctx)
    contents = bagmod.read_bag(bag)
    assert contents.recovered
    # every state published (steps 0 .. N, the last one unanswered) is there, in order, none missing
    assert [m.step for m in contents.states] == list(range(n_answered + 1))
    assert contents.counts["/clock"] == n_answered + 1
    assert len(contents.messages["/tension_command"]) == n_answered
    assert contents.scenario_yaml   # the bag still says how to reproduce it


def test_nodes_subscribe_only_to_the_suite_topics():
    scen = scenario("table3_venus", controller=True, step_s=500.0)
    r = run_suite(scen)
    allowed = {"/" + t.lstrip("/") for t in (qos.TOPIC_STATE, qos.TOPIC_TENSION, qos.TOPIC_LENGTH, qos.TOPIC_ACK,
                                              qos.TOPIC_RELEASE, qos.TOPIC_CLOCK)}
    for name, node in r.extra["nodes"].items():
        for sub in node.subscriptions:
            assert sub.topic_name in allowed, (name, sub.topic_name)


def test_localhost_discovery_by_default():
    env = {k: v for k, v in os.environ.items() if k != "ROS_AUTOMATIC_DISCOVERY_RANGE"}
    out = subprocess.run([sys.executable, "-c", "import os; from tether_capture.ros import environment; "
                          "print(os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'])"], env=env, capture_output=True,
                         text=True, check=True).stdout.strip()
    assert out == "LOCALHOST"


def test_two_suites_side_by_side(tmp_path):
    exe = Path(sys.executable).with_name("tether-capture")
    env = dict(os.environ, AMENT_PREFIX_PATH=sys.prefix)
    procs = []
    for domain, name in ((11, "table3_venus"), (12, "table3_earth")):
        procs.append(subprocess.Popen([str(exe), "run", str(SCENARIOS / f"{name}.yaml"), "--domain-id", str(domain),
                                       "--json", "--no-progress", "--step-s", "5", *PATIENT_ARGS], env=env,
                                      stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True))
    outs = [json.loads(p.communicate(timeout=120)[0]) for p in procs]
    assert all(p.returncode == 0 for p in procs)
    venus, earth = outs
    assert venus["captured"] and earth["captured"]
    # each got its own planet's result: no cross-talk between the two domains
    assert venus["release"]["payload"]["e"] == pytest.approx(0.99414, abs=2e-4)
    assert earth["release"]["payload"]["e"] == pytest.approx(0.99437, abs=2e-4)
    assert venus["stale_commands"] == earth["stale_commands"] == 0
    assert venus["rejected_commands"] == earth["rejected_commands"] == 0


class EarlyBird(Node):
    """Publishes commands as soon as it exists (before the run starts)."""

    def __init__(self, context):
        super().__init__("early_bird", context=context)
        self.pub = self.create_publisher(TensionCommand, qos.TOPIC_TENSION, qos.STREAM)
        self.ack = self.create_publisher(StepAck, qos.TOPIC_ACK, qos.STREAM)
        self.timer = self.create_timer(0.001, self.tick)
        self.n = 0

    def tick(self):
        if self.n < 5:
            self.pub.publish(TensionCommand(step=0, tension=500.0))
            self.ack.publish(StepAck(step=0, participant="release_monitor"))
            self.n += 1


def test_messages_before_the_start_are_ignored():
    scen = scenario("table3_venus", step_s=100.0)
    r = run_suite(scen, extra_nodes=[lambda ctx: EarlyBird(ctx)])
    dyn = r.extra["nodes"]["tether_dynamics"]
    assert r.captured and r.fault == FAULT_NONE
    # rigid length: tension commands are never expected; early acks are ignored too
    assert dyn.ignored_messages >= 1


def test_messages_after_the_end_are_ignored():
    from tether_capture.ros.nodes.dynamics import DynamicsNode
    scen = scenario("table3_venus", step_s=1000.0)
    r = run_suite(scen)
    dyn = r.extra["nodes"]["tether_dynamics"]
    before = dyn.ignored_messages
    dyn.take_tension(TensionCommand(step=r.steps, tension=500.0))
    dyn.take_ack(StepAck(step=r.steps, participant="release_monitor"))
    dyn.take_release(ReleaseEvent(step=r.steps))
    assert dyn.ignored_messages == before + 3
    assert dyn.stepper.k == r.steps                   # nothing was integrated
    assert isinstance(dyn, DynamicsNode)


def test_duplicate_stale_and_future_step_indices_are_counted():
    scen = scenario("table3_venus", controller=True, step_s=50.0)

    class Noisy(ScriptedController):
        def _go(self, k):
            if k not in self.states or k not in self.lengths:
                return
            m = self.states[k]
            super()._go(k)
            for step in (k, max(0, k - 1), k + 5):     # a duplicate, a stale and a future one
                self.pub.publish(TensionCommand(step=step, tension=m.zero_acceleration_tension))

    ctl = []
    r = run_suite(scen, builtin_controller=False, start_subscribers=2,
                  extra_nodes=[lambda ctx: ctl.append(Noisy(ctx, scen["k1"], scen["k2"])) or ctl[0]])
    assert r.captured and r.fault == FAULT_NONE
    assert r.rejected_commands >= 2 * (r.release.step - 1)
    # and the result is the clean controller's: the extra commands never reached the integrator
    clean = run_suite(scen, builtin_controller=False, start_subscribers=2,
                      extra_nodes=[lambda ctx: ScriptedController(ctx, scen["k1"], scen["k2"])])
    assert r.release.payload.eccentricity == pytest.approx(clean.release.payload.eccentricity, abs=1e-12)


@pytest.mark.parametrize("target", ["missing", "file"])
def test_unreadable_bag(tmp_path, capsys, target):
    from tether_capture import cli
    path = tmp_path / "nope"
    if target == "file":
        path.write_text("not a bag")
    assert cli.main(["bag", "info", str(path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "bag" in err[0]


def test_the_reliability_table_names_real_tests():
    import re
    root = Path(__file__).resolve().parents[1]   # test/
    doc = (root.parent / "docs" / "reliability.md").read_text()
    sources = "\n".join(p.read_text() for p in root.rglob("test_*.py"))
    names = set(re.findall(r"(test_[a-z0-9_]+)", doc)) - {"test_fuzzed_"}
    rows = [line for line in doc.splitlines() if re.match(r"\| \d+ \|", line)]
    assert len(rows) >= 20
    for name in names:
        if any(root.rglob(f"{name}.py")):
            continue   # a test file's name
        assert f"def {name}" in sources or name.rstrip("_") in sources, name
