"""The lockstep contract of docs/interfaces.md, as an outside controller meets it."""
import json

import pytest
from rclpy.qos import QoSProfile, ReliabilityPolicy

from suite_helpers import SCENARIOS, ScriptedController, scenario
from tether_capture import cli
from tether_capture.core.stepper import FAULT_COMMAND_TIMEOUT, FAULT_NONE, FAULT_START_TIMEOUT
from tether_capture.ros import environment  # noqa: F401
from tether_capture.ros import qos
from tether_capture.ros.bringup import run_suite, summary_dict

from rclpy.node import Node
from tether_capture_msgs.msg import TensionCommand, TetherState


def _outside(scen, cls, **kw):
    made = []

    def make(ctx):
        made.append(cls(ctx, scen["k1"], scen["k2"]))
        return made[-1]
    r = run_suite(scen, builtin_controller=False, extra_nodes=[make], **kw)
    return r, made[0]


class StatingController(ScriptedController):
    """Eq (43) from the state's fields, stating the commanded length it used (and its gains)."""

    lag = 0   # 1: takes the length command of the step before (the mistake the field catches)

    def __init__(self, ctx, k1, k2):
        super().__init__(ctx, k1, k2)
        self.all_lengths = {}
        self.answered = 0

    def on_length(self, m):
        self.all_lengths[m.step] = m.length
        super().on_length(m)

    def _go(self, k):
        if k not in self.states or k not in self.lengths:
            return
        m = self.states.pop(k)
        self.lengths.pop(k)
        lc = self.all_lengths.get(k - self.lag, self.all_lengths[k])
        L = m.nominal_length
        u = self.k1 * (m.length - lc) / L + self.k2 * m.length_rate / (L * m.true_anomaly_rate)
        cmd = TensionCommand(step=k, tension=m.zero_acceleration_tension + m.tension_per_unit_u * u,
                             length_command=lc, k1=self.k1, k2=self.k2)
        self.pub.publish(cmd)
        self.answered += 1


class LaggingController(StatingController):
    lag = 1


PROFILE = dict(length_profile=[1.0, 1.1, 0.95, 1.0], step_s=50.0)


def test_a_tension_from_the_right_length_command_is_accepted():
    scen = scenario("table4_case1", **PROFILE)
    r, ctl = _outside(scen, StatingController)
    builtin = run_suite(scen)
    assert r.fault == FAULT_NONE and r.rejected_commands == 0 and r.stale_commands == 0
    assert r.extra["dynamics"].wrong_length_commands == 0
    assert r.final.length == pytest.approx(builtin.final.length, rel=1e-9)


def test_a_tension_from_the_previous_length_command_is_refused():
    scen = scenario("table4_case1", **PROFILE, command_timeout_s=0.05, max_stale_steps=3)
    r, ctl = _outside(scen, LaggingController, keep_states=True)
    dyn = r.extra["dynamics"]
    # step 0 has no earlier command (it uses its own); every later one is a step behind
    assert dyn.wrong_length_commands >= 1 and r.rejected_commands == dyn.wrong_length_commands
    assert r.fault == FAULT_COMMAND_TIMEOUT
    # none of the refused tensions was integrated: held steps only, then the watchdog's fault
    assert r.stale_commands == 3 and r.steps == 1 + 3
    assert len({s.control_tension for s in r.states[2:]}) == 1


class SaturatingController(StatingController):
    """Clamps every command to a low ceiling and says so."""

    def _go(self, k):
        if k not in self.states or k not in self.lengths:
            return
        m = self.states.pop(k)
        lc = self.lengths.pop(k)
        L = m.nominal_length
        u = self.k1 * (m.length - lc) / L + self.k2 * m.length_rate / (L * m.true_anomaly_rate)
        want = m.zero_acceleration_tension + m.tension_per_unit_u * u
        self.pub.publish(TensionCommand(step=k, tension=min(want, 600.0), saturated=want > 600.0,
                                        unsaturated_tension=want))
        self.answered += 1


def test_saturated_flags_of_an_outside_controller_are_counted():
    scen = scenario("table4_case1", step_s=50.0)
    r, ctl = _outside(scen, SaturatingController, keep_states=True)
    # the steps integrated with a clamped command (the state after each carries its tension)
    expected = sum(1 for s in r.states[1:] if not s.released and s.control_tension == 600.0)
    assert expected > 10
    assert r.saturated_steps == expected
    assert summary_dict(r)["saturated_steps"] == expected


def test_builtin_controller_saturation_counted_at_the_dynamics():
    scen = scenario("table4_case1", step_s=50.0, tension_max_n=600.0)
    r = run_suite(scen)
    ctl = r.extra["nodes"]["tether_controller"]
    assert ctl.saturated_steps > 10 and r.saturated_steps == ctl.saturated_steps


def test_fault_name_is_the_message_constant():
    scen = scenario("table3_venus", controller=True, step_s=50.0, command_timeout_s=0.05, max_stale_steps=2)
    r, _ = _outside(scen, type("Silent", (ScriptedController,), {"_go": lambda self, k: None}))
    out = summary_dict(r)
    assert out["fault"] == TetherState.FAULT_COMMAND_TIMEOUT
    assert out["fault_name"] == "FAULT_COMMAND_TIMEOUT"
    assert r.stale_commands == 2 and r.steps == 2


def test_no_controller_is_a_start_timeout_with_its_own_exit_status(capsys):
    path = SCENARIOS / "table4_case1.yaml"
    code = cli.main(["run", str(path), "--no-controller", "--no-progress", "--json",
                     "--ros-args", "-p", "start_timeout_s:=0.5"])
    out = json.loads(capsys.readouterr().out)
    assert code == 3 != cli.EXIT_FAILED
    assert out["fault_name"] == "FAULT_START_TIMEOUT" and out["fault"] == FAULT_START_TIMEOUT
    assert out["start_failed"] and out["steps"] == 0 and not out["captured"]


class BestEffortController(Node):
    """Publishes tension_command with a QoS the dynamics' reliable reader cannot hear."""

    def __init__(self, ctx, k1, k2):
        super().__init__("best_effort_controller", context=ctx)
        self.pub = self.create_publisher(TensionCommand, qos.TOPIC_TENSION,
                                         QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT))
        self.create_subscription(TetherState, qos.TOPIC_STATE, lambda m: None, qos.STREAM)


def test_an_incompatible_qos_publisher_is_not_a_participant():
    scen = scenario("table4_case1", step_s=50.0)
    r, _ = _outside(scen, BestEffortController, start_timeout_s=1.0)
    assert r.start_failed and r.fault == FAULT_START_TIMEOUT and r.steps == 0
    r, _ = _outside(scen, StatingController, start_timeout_s=10.0)    # a reliable one starts the run
    assert not r.start_failed and r.fault == FAULT_NONE
