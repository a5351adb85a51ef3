"""The ROS 2 node suite in one process (and a controller in another)."""
import math
import os
import subprocess
import sys
import textwrap
import time

import pytest

from suite_helpers import Probe, ScriptedController, scenario
from tether_capture.core import solve, summarize
from tether_capture.core.stepper import FAULT_BAD_COMMAND, FAULT_COMMAND_TIMEOUT, FAULT_NONE
from tether_capture.incore import run_in_core
from tether_capture.ros.bringup import run_suite


@pytest.fixture(scope="module")
def venus_rigid():
    return run_suite(scenario("table3_venus"))


@pytest.fixture(scope="module")
def venus_controlled():
    return run_suite(scenario("table3_venus", controller=True), keep_states=True)


# the swap-in controllers fly 10-s steps (560 a run, not 5,600): the built-in's result at the same steps
SWAP_STEP_S = 10.0


@pytest.fixture(scope="module")
def venus_controlled_swap_steps():
    return run_suite(scenario("table3_venus", controller=True, step_s=SWAP_STEP_S))


def test_venus_capture_through_the_suite(venus_rigid):
    r = venus_rigid
    assert r.captured and r.fault == FAULT_NONE
    assert r.release.payload.eccentricity < 0.995
    assert abs(math.degrees(r.release.true_anomaly)) < 10.0      # near periapsis
    assert r.final.finished and r.final.released
    # the in-core run of the same scenario
    core = run_in_core(scenario("table3_venus"))
    assert r.release.payload.eccentricity == pytest.approx(core.release.payload.eccentricity, abs=1e-4)
    # and the continuous solution's minimum (located on the dense output)
    fb = scenario("table3_venus").flyby()
    assert r.release.payload.eccentricity == pytest.approx(summarize(solve(fb)).e2_min, abs=1e-4)


def test_released_bodies_fly_keplerian_orbits(venus_rigid):
    r = venus_rigid
    # after the cut the elements stay what they were at the cut (two-body motion)
    assert r.final.payload.eccentricity == pytest.approx(r.release.payload.eccentricity, rel=1e-9)
    assert r.final.main_spacecraft.specific_energy == pytest.approx(r.release.main_spacecraft.specific_energy,
                                                                    rel=1e-9)
    assert r.release.payload.apoapsis_radius > 0 and math.isinf(r.release.main_spacecraft.apoapsis_radius)


def test_controller_holds_the_nominal_length(venus_rigid, venus_controlled):
    r = venus_controlled
    assert r.captured
    before = [s for s in r.states if not s.released]
    L = before[0].nominal_length
    assert max(abs(s.length - L) for s in before) < 1e-3 * L
    assert r.release.payload.eccentricity == pytest.approx(venus_rigid.release.payload.eccentricity, abs=1e-4)
    assert all(s.control_tension > 0 for s in before)


def test_determinism_identical_state_streams():
    scen = scenario("table3_venus", controller=True, step_s=20.0)
    streams = []
    for _ in range(2):
        probes = []
        run_suite(scen, extra_nodes=[lambda ctx: probes.append(Probe(ctx)) or probes[-1]])
        streams.append(probes[0].raw)
    assert len(streams[0]) == len(streams[1]) > 500
    assert streams[0] == streams[1]


def test_sim_time_stamps_equal_clock():
    scen = scenario("table3_venus", step_s=30.0)
    probes = []
    r = run_suite(scen, extra_nodes=[lambda ctx: probes.append(Probe(ctx, use_sim_time=True)) or probes[-1]])
    p = probes[0]
    stamps = [m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec for m in p.states]
    assert len(stamps) == r.steps + 1
    assert stamps == p.clock                              # one /clock tick per state, same time
    assert stamps[1] - stamps[0] == 30_000_000_000
    assert p.sim_now_at_state == stamps                   # a use_sim_time node sees simulation time


def _scripted(scen, script, **kw):
    ctl = []

    def make(ctx):
        ctl.append(ScriptedController(ctx, scen["k1"], scen["k2"], script))
        return ctl[-1]
    return run_suite(scen, builtin_controller=False, extra_nodes=[make], start_subscribers=2, **kw)


def test_in_process_swap_in_matches_builtin(venus_controlled_swap_steps):
    builtin = venus_controlled_swap_steps
    scen = scenario("table3_venus", controller=True, step_s=SWAP_STEP_S)
    r = _scripted(scen, lambda k: None)
    assert r.captured and builtin.captured and r.steps == builtin.steps
    assert r.release.payload.eccentricity == pytest.approx(builtin.release.payload.eccentricity, abs=1e-6)


@pytest.mark.parametrize("bad", [float("nan"), float("inf"), -float("inf"), -5.0, 0.0, 1e12])
def test_bad_tension_commands_fault_and_are_never_integrated(bad):
    scen = scenario("table3_venus", controller=True, step_s=50.0)
    r = _scripted(scen, lambda k: bad if k == 3 else None, keep_states=True)
    assert r.fault == FAULT_BAD_COMMAND
    assert r.steps == 3                       # step 4 was never integrated
    assert r.final.fault == FAULT_BAD_COMMAND and r.final.finished
    assert r.rejected_commands == 1
    assert all(math.isfinite(s.length) for s in r.states)


def test_watchdog_lockstep_holds_then_faults():
    scen = scenario("table3_venus", controller=True, step_s=50.0, command_timeout_s=0.05, max_stale_steps=4)
    r = _scripted(scen, lambda k: "silent" if k >= 10 else None, keep_states=True)
    assert r.fault == FAULT_COMMAND_TIMEOUT
    # documented: steps 11..14 integrated on the held command (stale 4), the fifth silence ends the run
    assert r.stale_commands == 4                # exactly the steps integrated on a held tension
    assert r.steps == 10 + 4
    held = [s.control_tension for s in r.states if s.step >= 11]
    assert len(set(held)) == 1               # zero-order hold of the last command


def test_watchdog_free_run_holds_then_faults():
    scen = scenario("table3_venus", controller=True, step_s=50.0, mode="free_run", real_time_factor=5000.0,
                    max_stale_steps=20)
    r = _scripted(scen, lambda k: "silent" if k >= 30 else None)
    assert r.fault == FAULT_COMMAND_TIMEOUT
    assert r.stale_commands >= 20
    assert r.steps >= 30


def test_free_run_never_outruns_the_wall_clock():
    scen = scenario("table3_venus", step_s=100.0, mode="free_run", real_time_factor=2000.0)
    r = run_suite(scen)
    # 113 steps of 100 s at 2000x: at least 0.05 s of wall time per step. Only this bound is
    # asserted: a busy machine may fall behind the pace, it may never run ahead of it.
    assert r.steps == 113 and r.captured
    assert r.wall_s > 0.8 * 113 * 0.05


CONTROLLER_SCRIPT = textwrap.dedent('''
    """A controller written from the message definitions alone (eq 43 on the state's fields)."""
    import sys
    import rclpy
    from rclpy.node import Node
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from tether_capture_msgs.msg import LengthCommand, TensionCommand, TetherState

    K1, K2 = float(sys.argv[1]), float(sys.argv[2])

    class Swap(Node):
        def __init__(self):
            super().__init__("swap_in_controller")
            q = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
            self.pub = self.create_publisher(TensionCommand, "tension_command", q)
            self.create_subscription(TetherState, "tether_state", self.on_state, q)
            self.create_subscription(LengthCommand, "length_command", self.on_length, q)
            self.states, self.lengths, self.done = {}, {}, False

        def on_state(self, m):
            if m.finished:
                self.done = True
            if m.released or m.finished:
                return
            self.states[m.step] = m
            self.go(m.step)

        def on_length(self, m):
            self.lengths[m.step] = m.length
            self.go(m.step)

        def go(self, k):
            if k in self.states and k in self.lengths:
                m, lc = self.states.pop(k), self.lengths.pop(k)
                L = m.nominal_length
                u = K1 * (m.length - lc) / L + K2 * m.length_rate / (L * m.true_anomaly_rate)
                cmd = TensionCommand()
                cmd.step = k
                cmd.tension = m.zero_acceleration_tension + m.tension_per_unit_u * u
                self.pub.publish(cmd)

    rclpy.init()
    node = Swap()
    print("ready", flush=True)
    from rclpy.experimental import EventsExecutor
    ex = EventsExecutor()
    ex.add_node(node)
    import time
    t_end = time.monotonic() + 900     # a safety net only: it ends on the final state (a busy machine is slow)
    while not node.done and time.monotonic() < t_end:
        ex.spin_once(timeout_sec=0.1)
    rclpy.shutdown()
''')


def test_swap_in_controller_in_a_separate_process(tmp_path, venus_controlled_swap_steps):
    scen = scenario("table3_venus", controller=True, step_s=SWAP_STEP_S)
    script = tmp_path / "swap_controller.py"
    script.write_text(CONTROLLER_SCRIPT)
    env = dict(os.environ, AMENT_PREFIX_PATH=sys.prefix)
    proc = subprocess.Popen([sys.executable, str(script), str(scen["k1"]), str(scen["k2"])], env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        assert proc.stdout.readline().strip() == "ready"
        t0 = time.perf_counter()
        r = run_suite(scen, builtin_controller=False)
        elapsed = time.perf_counter() - t0
    finally:
        try:
            proc.wait(timeout=30)
        except subprocess.TimeoutExpired:
            proc.kill()
    assert r.captured and r.fault == FAULT_NONE and r.stale_commands == 0
    assert r.steps == venus_controlled_swap_steps.steps
    assert r.release.payload.eccentricity == pytest.approx(venus_controlled_swap_steps.release.payload.eccentricity,
                                                           abs=1e-6)
    assert proc.returncode == 0, proc.stderr.read()
    # the run's wall time starts at step 0: the discovery of the other process before it is counted apart
    assert r.start_wait_s > 0.0 and r.wall_s > 0.0 and r.start_wait_s + r.wall_s <= elapsed


def test_slack_tether_is_a_fault():
    # a tether across the local vertical with no spin, far from periapsis (cos f < 0):
    # gravity gradient and centrifugal terms compress it, eq (29) goes negative
    scen = scenario("table3_venus", theta0_deg=90.0, theta_rate0_deg_s=0.0, step_s=50.0)
    core = run_in_core(scen)
    from tether_capture.core.stepper import FAULT_SLACK_TETHER
    assert core.fault == FAULT_SLACK_TETHER
    r = run_suite(scen)
    assert r.fault == FAULT_SLACK_TETHER and r.steps == core.steps and not r.captured
    assert r.final.finished and r.final.tension_cm <= 0.0
