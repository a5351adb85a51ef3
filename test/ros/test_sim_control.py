"""Simulation control (simulation_interfaces, mirrored) and free-run deadline accounting.

The harness tests drive the suite from a separate process, as a flight-software rig would
(tether_capture/tools/sim_rig.py): the suite runs here, the rig there, and every assertion is
on what was published or answered, never on how fast anything ran.
"""
import hashlib
import json
import math
import os
import subprocess
import sys
import time

import pytest
import yaml

from tether_capture.ros import environment  # noqa: F401
from tether_capture.ros.bringup import run_suite, summary_dict
from tether_capture.ros import qos
from tether_capture.ros.sim_control import FreeRunMeter
from rclpy.node import Node
from rclpy.serialization import deserialize_message
from tether_capture_msgs.msg import Result, SimulationState, SimulatorFeatures, TetherState
from tether_capture_msgs.srv import LoadWorld, SetSimulationState

from suite_helpers import SCENARIOS, Probe, scenario

RIG_TIMEOUT_S = 120.0


def drive(scen, script, namespace, *, world=None, **kw):
    """The suite here (started paused, serving sim control), the rig in its own process."""
    args = [sys.executable, "-m", "tether_capture.tools.sim_rig", script, "--namespace", namespace,
            "--timeout", "60"]
    if world:
        args += ["--world", str(world)]
    rig = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + RIG_TIMEOUT_S
    try:
        result = run_suite(scen, sim_control=True, start_state="paused", ros_args=["-r", f"__ns:={namespace}"],
                           keep_states=True,
                           interrupt=lambda: time.monotonic() > deadline, **kw)
        out, err = rig.communicate(timeout=30)
    finally:
        if rig.poll() is None:
            rig.kill()
    assert rig.returncode == 0, f"rig failed: {out[-2000:]} {err[-3000:]}"
    return result, json.loads(out.strip().splitlines()[-1])


def test_rig_reset_step_release_reset_gives_the_same_stream_and_bad_calls_change_nothing(tmp_path):
    scen = scenario("table3_venus", controller=True, step_s=50.0)
    world = tmp_path / "world.yaml"
    world.write_text(yaml.safe_dump(scen.with_values(theta0_deg=100.0).as_params_file()))
    result, rig = drive(scen, "lockstep", "/rig_lockstep", world=world)
    assert rig["state_at_start"] == SimulationState.STATE_PAUSED
    for f in (SimulatorFeatures.STEP_SIMULATION_ACTION, SimulatorFeatures.SIMULATION_RESET,
              SimulatorFeatures.SIMULATION_STATE_PAUSE, SimulatorFeatures.WORLD_LOADING):
        assert f in rig["features"]
    # time and state reset together only: neither scope is offered alone (docs/interfaces.md)
    assert SimulatorFeatures.SIMULATION_RESET_TIME not in rig["features"]
    assert SimulatorFeatures.SIMULATION_RESET_STATE not in rig["features"]
    p1, p2 = rig["passes"]
    for p in (p1, p2):
        # step 100 from step 0, held there paused; then to the release in SimulateSteps goals
        assert p["after_first"]["step"] == 100 and p["state_after_first"] == SimulationState.STATE_PAUSED
        assert p["after_first"]["sim_time_ns"] == 100 * 50 * 10**9
        assert p["first_step"] == 0 and p["contiguous"] and p["release_step"] is not None
        assert p["release_step"] <= p["last_step"] < p["release_step"] + 25
        for fb in p["feedback"]:
            assert fb == sorted(fb) and fb[-1] == 25       # one feedback per step, the last one all of them
    # both passes published the same states, byte for byte
    assert rig["identical"] and p1["sha256"] == p2["sha256"] and p1["states"] == p2["states"]
    # a bad call: a clear code, and nothing published or changed
    bad = rig["bad_calls"]
    assert bad["unchanged"], bad
    codes = {k: v[0] for k, v in bad["codes"].items()}
    assert codes == {"step_simulation steps=0": Result.RESULT_OPERATION_FAILED,
                     "step_simulation steps=1e9": Result.RESULT_OPERATION_FAILED,
                     "set_simulation_state state=42": Result.RESULT_OPERATION_FAILED,
                     "reset_simulation scope=SCOPE_SPAWNED": Result.RESULT_FEATURE_UNSUPPORTED,
                     "reset_simulation scope=SCOPE_TIME": Result.RESULT_FEATURE_UNSUPPORTED,
                     "reset_simulation scope=SCOPE_STATE": Result.RESULT_FEATURE_UNSUPPORTED,
                     "load_world while paused": Result.RESULT_INCORRECT_STATE,
                     "set_simulation_state PAUSED when paused": SetSimulationState.Response.ALREADY_IN_TARGET_STATE}
    assert "allowed [1, " in bad["codes"]["step_simulation steps=0"][1]
    # LoadWorld: only while stopped; bad resources are named; the new scenario comes up stopped
    load = rig["load"]
    assert load["state_after_stop"] == SimulationState.STATE_STOPPED
    # STOPPED is "paused and reset" (simulation_interfaces): a step from it steps and leaves it PAUSED
    assert load["step_from_stopped"][0] == Result.RESULT_OK, load["step_from_stopped"]
    assert load["step_from_stopped"][2:] == [2, SimulationState.STATE_PAUSED]
    assert {k: v[0] for k, v in load["codes"].items()} == {
        "uri=missing": Result.RESULT_NOT_FOUND, "empty": LoadWorld.Response.NO_RESOURCE,
        "bad yaml": LoadWorld.Response.RESOURCE_PARSE_ERROR}
    assert load["result"][0] == Result.RESULT_OK and load["world"]["name"] == "world"
    assert load["state_after_load"] == SimulationState.STATE_STOPPED
    assert load["theta_before"] == pytest.approx(math.radians(95.0))
    assert load["theta_after"] == pytest.approx(math.radians(100.0))
    assert rig["quit"] == Result.RESULT_OK
    # the summary is the loaded world's run, ended by the rig
    assert result.extra["simulation_control"]["state"] == "QUITTING"
    # stepping in pieces publishes what an uninterrupted lockstep run does (cut at step k: k+1 is released)
    probe = []
    plain = run_suite(scen, extra_nodes=[lambda ctx: probe.append(Probe(ctx)) or probe[0]])
    assert p1["release_step"] == plain.release.step + 1
    same_steps = [bytes(r).rstrip(b"\0") for r in probe[0].raw[:p1["last_step"] + 1]]
    assert hashlib.sha256(b"".join(same_steps)).hexdigest() == p1["sha256_unpadded"]


def test_rig_pause_in_free_run_holds_simulation_time():
    # this time the suite is the command line in its own process, the rig here
    import rclpy
    from tether_capture.tools.sim_rig import SimRig, pause_script
    suite = subprocess.Popen([sys.executable, "-m", "tether_capture.cli", "run", str(SCENARIOS / "table3_venus.yaml"),
                              "--step-s", "50", "--real-time-factor", "2500", "--paused", "--namespace", "/rig_pause",
                              "--json", "--no-progress"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    context = rclpy.Context()
    rclpy.init(args=[], context=context)
    rig = SimRig(context, "/rig_pause", timeout_s=60.0)
    try:
        out = pause_script(rig)
    finally:
        rig.executor_.shutdown()
        rig.destroy_node()
        rclpy.shutdown(context=context)
        try:
            stdout, stderr = suite.communicate(timeout=60)
        finally:
            if suite.poll() is None:
                suite.kill()
    assert suite.returncode == 0, stderr[-3000:]
    run = json.loads(stdout)
    n, step, n_clock, clock = out["held"]
    # held: not one state or /clock tick while paused, and sim time stood still
    assert out["after_hold"] == (n, step, n_clock, clock) and clock == step * 50 * 10**9
    assert out["state_while_paused"] == SimulationState.STATE_PAUSED
    # stepping while playing: RESULT_OPERATION_FAILED, as StepSimulation.srv says (and Gazebo answers)
    assert out["step_while_playing"][0] == Result.RESULT_OPERATION_FAILED and "PAUSED" in out["step_while_playing"][1]
    # played on from the next step: no step lost, none repeated, to the end of the flyby
    assert out["contiguous"] and out["resumed_at"] == step + 1
    assert out["steps_first_last"][1] == run["steps"]
    assert out["state_at_end"] == SimulationState.STATE_PAUSED and out["quit"] == Result.RESULT_OK
    assert run["simulation_control"]["state"] == "QUITTING"
    fr = run["free_run"]
    # the pause is not lateness: every step played is measured, against the schedule that each
    # PLAYING (the first, and the one after the pause) anchored anew
    assert fr["target_real_time_factor"] == 2500.0 and fr["measured_steps"] == run["steps"]


def test_free_run_reports_its_timing_on_diagnostics_and_in_the_json():
    from diagnostic_msgs.msg import DiagnosticArray
    scen = scenario("table3_venus", step_s=50.0, mode="free_run", real_time_factor=5000.0)
    got = []

    def listener(ctx):
        p = Probe(ctx)
        p.create_subscription(DiagnosticArray, qos.TOPIC_DIAGNOSTICS, got.append, 10)
        return p
    result = run_suite(scen, extra_nodes=[listener])
    fr = summary_dict(result)["free_run"]
    assert fr["target_real_time_factor"] == 5000.0 and fr["step_period_s"] == pytest.approx(0.01)
    assert fr["measured_steps"] == result.steps            # every step, against the anchor at step 0
    assert 0 <= fr["deadline_misses"] <= fr["late_steps"] <= fr["measured_steps"]
    assert fr["achieved_real_time_factor"] > 0
    assert fr["max_lateness_s"] >= fr["p99_lateness_s"] >= fr["p50_lateness_s"] >= 0.0
    # the last status on /diagnostics is the run's final account (published at the end)
    assert got, "no DiagnosticArray on /diagnostics"
    last = {kv.key: kv.value for kv in got[-1].status[0].values}
    assert got[-1].status[0].name.endswith(": free run")
    assert int(last["measured_steps"]) == fr["measured_steps"]
    assert int(last["deadline_misses"]) == fr["deadline_misses"]


def test_meter_counts_late_steps_and_deadline_misses_against_the_schedule():
    m = FreeRunMeter(step_s=10.0, real_time_factor=100.0)       # period 0.1 s
    m.anchor(100.0, 0)                     # state 0 published: the step from state k is due at 100 + 0.1 (k + 1)
    m.tick(100.1, 0)                       # on time
    m.tick(100.205, 1)                     # 5 ms late: within 10 % of a period
    m.tick(100.33, 2)                      # 30 ms late: late
    m.tick(100.55, 3)                      # 150 ms late: a deadline miss, one whole period behind
    s = m.summary()
    assert s["measured_steps"] == 4 and s["late_steps"] == 2 and s["deadline_misses"] == 1
    assert s["max_lateness_s"] == pytest.approx(0.15) and s["max_steps_behind"] == 1
    assert s["p50_lateness_s"] == pytest.approx(0.005)         # the 2nd of the 4 sorted: 0, 5 ms, 30 ms, 150 ms
    assert s["achieved_real_time_factor"] == pytest.approx(40.0 / 0.55)
    m.pause()                              # a pause: the wait is not lateness
    m.anchor(200.0, 4)
    m.tick(200.1, 4)
    s = m.summary()
    assert s["measured_steps"] == 5 and s["deadline_misses"] == 1
    assert s["achieved_real_time_factor"] == pytest.approx(50.0 / 0.65)


def test_the_schedule_is_fixed_to_its_anchor_and_catches_up():
    """The wait before each step comes from anchor + n period, never from when the last step ran:
    a late step is followed at once by the next (back to back) until the suite is on time again."""
    m = FreeRunMeter(step_s=10.0, real_time_factor=100.0)       # period 0.1 s
    m.anchor(0.0, 0)
    assert m.delay(0.0, 0) == pytest.approx(0.1)
    m.tick(0.1003, 0)                      # a little late, as a timer fires
    assert m.delay(0.1005, 1) == pytest.approx(0.0995)          # not 0.1 after it: no drift
    m.tick(0.2, 1)
    # stalled for 0.35 s: the steps from states 2, 3 and 4 are due already
    assert m.delay(0.55, 2) == 0.0
    m.tick(0.55, 2)
    assert m.delay(0.551, 3) == 0.0
    m.tick(0.551, 3)
    assert m.delay(0.552, 4) == 0.0
    m.tick(0.552, 4)
    assert m.delay(0.553, 5) == pytest.approx(0.047)            # on time again: wait for its slot
    m.tick(0.6, 5)
    s = m.summary()
    assert s["caught_up_steps"] == 3 and s["deadline_misses"] == 2 and s["max_steps_behind"] == 2
    assert s["achieved_real_time_factor"] == pytest.approx(100.0)   # 6 steps of 10 s in 0.6 s: the schedule held


def test_a_stalled_free_run_runs_its_late_steps_back_to_back():
    """A node that holds the (shared) executor for 40 periods at step 20: the steps that fell due
    meanwhile are started at once, one after the other, and counted (whatever the machine's speed:
    at least the 40 due during the stall are behind when it ends)."""
    scen = scenario("table3_venus", step_s=100.0, mode="free_run", real_time_factor=10000.0)   # 10 ms a step
    stall_s = 0.4

    class Staller(Node):
        def __init__(self, ctx):
            super().__init__("staller", context=ctx)
            self.raw = []
            self.create_subscription(TetherState, qos.TOPIC_STATE, self.on_raw, qos.STREAM, raw=True)

        def on_raw(self, data):
            self.raw.append(bytes(data))
            if len(self.raw) == 21:
                time.sleep(stall_s)
    probe = []
    result = run_suite(scen, extra_nodes=[lambda ctx: probe.append(Staller(ctx)) or probe[0]])
    fr = summary_dict(result)["free_run"]
    steps = [deserialize_message(r, TetherState).step for r in probe[0].raw]
    assert steps == list(range(result.steps + 1))               # nothing skipped, nothing repeated
    assert fr["measured_steps"] == result.steps
    assert fr["max_steps_behind"] >= 0.75 * stall_s / fr["step_period_s"]
    assert fr["caught_up_steps"] >= 0.75 * stall_s / fr["step_period_s"]
    assert fr["deadline_misses"] >= fr["max_steps_behind"] > 0


def test_run_flags_real_time_factor_and_bad_values(capsys):
    from tether_capture import cli
    venus = str(SCENARIOS / "table3_venus.yaml")
    assert cli.main(["run", venus, "--step-s", "200", "--real-time-factor", "20000", "--json", "--no-progress"]) == 0
    obj = json.loads(capsys.readouterr().out)
    assert obj["free_run"]["target_real_time_factor"] == 20000.0
    assert obj["free_run"]["step_period_s"] == pytest.approx(0.01)
    assert "simulation_control" not in obj          # served, but nobody called
    for bad in (["--real-time-factor", "0"], ["--real-time-factor", "5", "--mode", "lockstep"]):
        assert cli.main(["run", venus, *bad]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and "real_time_factor" in err[0]


def test_the_standalone_dynamics_executable_starts_paused_and_loads_a_world(tmp_path):
    """tether_dynamics as ros2 run starts it (its own process, -p start_paused:=true), its release
    monitor and a rig here: held at step 0 until stepped, then stopped and given another world,
    which it comes back on, STOPPED at that world's step 0; STATE_QUITTING ends the process (0)."""
    import rclpy
    from tether_capture.ros.nodes.release import ReleaseNode
    from tether_capture.tools.sim_rig import SimRig

    scen = scenario("table3_venus", step_s=200.0)
    params, world = tmp_path / "venus.yaml", tmp_path / "world.yaml"
    params.write_text(yaml.safe_dump(scen.as_params_file()))
    world.write_text(yaml.safe_dump(scen.with_values(theta0_deg=100.0).as_params_file()))
    ns = f"/standalone_{os.getpid()}"
    proc = subprocess.Popen([sys.executable, "-m", "tether_capture.ros.nodes.dynamics", "--ros-args",
                             "--params-file", str(params), "-p", "start_paused:=true", "-r", f"__ns:={ns}"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    context = rclpy.Context()
    rclpy.init(args=["--ros-args", "-r", f"__ns:={ns}"], context=context)
    rig = SimRig(context, ns, timeout_s=60.0)
    release = ReleaseNode(context=context)                    # the dynamics' lockstep participant
    rig.executor_.add_node(release)
    try:
        rig.wait_for_services()
        assert SimulatorFeatures.WORLD_LOADING in rig.call("get_simulator_features").features.features
        rig.wait_for_step(0)
        rig.spin_for(0.3)
        assert rig.sim_state() == SimulationState.STATE_PAUSED
        assert [rig.state(i).step for i in range(len(rig.raw))] == [0]          # held at step 0
        assert rig.step(10).result == Result.RESULT_OK
        rig.wait_for_step(10)
        assert [rig.state(i).step for i in range(len(rig.raw))] == list(range(11))
        assert rig.set_state(SimulationState.STATE_STOPPED).result == Result.RESULT_OK
        rig.spin_until(lambda: rig.state().step == 0, "step 0 after STOPPED")
        resp = rig.load(uri=str(world))
        assert resp.result.result == Result.RESULT_OK, resp.result.error_message
        rig.spin_until(lambda: rig.state().step == 0 and rig.state().theta == pytest.approx(math.radians(100.0)),
                       "step 0 of the loaded world")
        rig.spin_for(0.3)
        assert rig.sim_state() == SimulationState.STATE_STOPPED
        assert rig.state().step == 0                                           # stopped there
        assert rig.set_state(SimulationState.STATE_QUITTING).result == Result.RESULT_OK
        _, err = proc.communicate(timeout=30)
    except BaseException:
        proc.kill()
        print("tether_dynamics' stderr:\n" + proc.communicate(timeout=30)[1][-3000:], file=sys.stderr)
        raise
    finally:
        rig.executor_.shutdown()
        release.destroy_node()
        rig.destroy_node()
        rclpy.shutdown(context=context)
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0, err[-3000:]


def test_the_rig_asks_a_query_again_but_sends_a_command_once():
    """A lost answer (Fast DDS drops one whose reply reader it has not matched within 100 ms): the
    rig asks a query again until it is answered, and sends a command only once (it would act twice).
    No server: the first request of each is never answered, later ones at once."""
    import rclpy
    from rclpy.task import Future
    from tether_capture.tools import sim_rig
    from tether_capture.tools.sim_rig import RigError, SimRig

    context = rclpy.Context()
    rclpy.init(args=[], context=context)
    rig = SimRig(context, f"/lost_answers_{os.getpid()}", timeout_s=3.0 * sim_rig.QUERY_RETRY_S)
    sent = {}

    def first_lost(name):
        def call_async(request):
            sent[name] = sent.get(name, 0) + 1
            fut = Future()
            if sent[name] > 1:
                fut.set_result(sim_rig.SERVICES[name].Response())
            return fut
        return call_async

    try:
        for name in sim_rig.SERVICES:
            rig.clients_[name].call_async = first_lost(name)
        assert "get_simulation_state" in sim_rig.QUERIES and "step_simulation" not in sim_rig.QUERIES
        assert rig.sim_state() == SimulationState().state      # answered on the second asking
        assert sent["get_simulation_state"] == 2
        with pytest.raises(RigError, match="step_simulation"):
            rig.step(1)
        assert sent["step_simulation"] == 1                     # never sent again
    finally:
        rig.executor_.shutdown()
        rig.destroy_node()
        rclpy.shutdown(context=context)


def test_a_renamed_dynamics_node_is_one_node_answering_every_parameter_service(tmp_path):
    """``-r __node:=dyn2`` on the tether_dynamics executable: one /dyn2 in the graph (the
    simulation-control helper keeps a name of its own beside it), and every parameter service of
    /dyn2, asked from this process, is the dynamics node's: its parameters, their values from the
    params file, and a set of a read-only one refused by it. Its services moved with it."""
    import rclpy
    from rcl_interfaces.msg import Parameter as ParameterMsg, ParameterType, ParameterValue
    from rcl_interfaces.srv import (DescribeParameters, GetParameters, GetParameterTypes, ListParameters,
                                    SetParameters, SetParametersAtomically)
    from rclpy.executors import SingleThreadedExecutor
    from tether_capture.scenario import NODE_PARAMETERS

    scen = scenario("table3_venus", step_s=200.0)
    params = tmp_path / "venus.yaml"
    params.write_text(yaml.safe_dump(scen.as_params_file()))
    ns = f"/renamed_{os.getpid()}"
    proc = subprocess.Popen([sys.executable, "-m", "tether_capture.ros.nodes.dynamics", "--ros-args",
                             "--params-file", str(params), "-p", "start_paused:=true", "-p", "start_timeout_s:=60.0",
                             "-r", f"__ns:={ns}", "-r", "__node:=dyn2"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    context = rclpy.Context()
    rclpy.init(args=[], context=context)
    node = Node("rename_check", namespace=ns, context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)

    def call(srv, name, request):
        client = node.create_client(srv, f"{ns}/dyn2/{name}")
        assert client.wait_for_service(timeout_sec=60.0), name
        for _ in range(5):      # a first answer can be lost before the reply reader matched (docs/interfaces.md)
            fut = client.call_async(request)
            executor.spin_until_future_complete(fut, timeout_sec=5.0)
            if fut.done():
                return fut.result()
        raise AssertionError(f"{name}: no answer")

    try:
        declared = set(NODE_PARAMETERS["tether_dynamics"])
        listed = call(ListParameters, "list_parameters", ListParameters.Request())
        assert declared <= set(listed.result.names)
        got = call(GetParameters, "get_parameters", GetParameters.Request(names=["step_s", "planet"]))
        assert [v.double_value for v in got.values[:1]] == [200.0] and got.values[1].string_value == "venus"
        types = call(GetParameterTypes, "get_parameter_types", GetParameterTypes.Request(names=["step_s"]))
        assert list(types.types) == [ParameterType.PARAMETER_DOUBLE]
        described = call(DescribeParameters, "describe_parameters", DescribeParameters.Request(names=["step_s"]))
        assert described.descriptors[0].read_only and described.descriptors[0].description
        one = ParameterMsg(name="step_s", value=ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=5.0))
        refused = call(SetParameters, "set_parameters", SetParameters.Request(parameters=[one]))
        assert not refused.results[0].successful and "read-only" in refused.results[0].reason
        atomic = call(SetParametersAtomically, "set_parameters_atomically",
                      SetParametersAtomically.Request(parameters=[one]))
        assert not atomic.result.successful and "read-only" in atomic.result.reason
        # one /dyn2 in the graph; the simulation-control endpoints under its name
        names = node.get_node_names_and_namespaces()
        assert [n for n in names if n == ("dyn2", ns)] == [("dyn2", ns)]
        assert ("dyn2_sim_control", ns) in names and ("tether_dynamics", ns) not in names
        services = dict(node.get_service_names_and_types())
        assert f"{ns}/dyn2/step_simulation" in services
        assert ("dyn2_sim_control_action", ns) in names                         # the action's helper
        helper = [s for s in services if s.startswith((f"{ns}/dyn2_sim_control/", f"{ns}/dyn2_sim_control_action/"))]
        assert not [s for s in helper if "parameter" in s], helper            # no parameters of their own
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.shutdown(context=context)
        proc.kill()
        proc.communicate(timeout=30)


def _paused_run(name, namespace=None):
    args = [sys.executable, "-m", "tether_capture.cli", "run", str(SCENARIOS / f"{name}.yaml"), "--step-s", "50",
            "--paused", "--json", "--no-progress"] + (["--namespace", namespace] if namespace else [])
    return subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def _rig(namespace):
    return subprocess.Popen([sys.executable, "-m", "tether_capture.tools.sim_rig", "lockstep", "--namespace", namespace,
                             "--timeout", "60"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def _ended(proc, what):
    try:
        out, err = proc.communicate(timeout=RIG_TIMEOUT_S)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode in (0, 1), f"{what}: {err[-3000:]}"
    return json.loads(out.strip().splitlines()[-1])


def test_two_paused_runs_each_driven_by_its_own_rig_give_their_solo_results():
    """Two paused runs on one domain, each in its namespace with a rig of its own: each rig sees
    exactly the stream it sees when its run is alone (the same states, byte for byte)."""
    pid = os.getpid()
    suite, rig = _paused_run("table3_venus", f"/solo_{pid}"), _rig(f"/solo_{pid}")
    solo = _ended(rig, "solo rig")
    _ended(suite, "solo run")
    names = {"table3_venus": f"/pair_a_{pid}", "table3_earth": f"/pair_b_{pid}"}
    suites = {n: _paused_run(n, ns) for n, ns in names.items()}
    rigs = {n: _rig(ns) for n, ns in names.items()}
    together = {n: _ended(r, f"rig of {n}") for n, r in rigs.items()}
    runs = {n: _ended(s, f"run of {n}") for n, s in suites.items()}
    venus, earth = together["table3_venus"], together["table3_earth"]
    for a, b in zip(solo["passes"], venus["passes"]):
        assert a["sha256"] == b["sha256"] and a["states"] == b["states"] and a["release_step"] == b["release_step"]
    assert venus["identical"] and earth["identical"]
    assert earth["passes"][0]["sha256"] != venus["passes"][0]["sha256"]      # each rig its own planet
    assert {r["namespace"] for r in runs.values()} == set(names.values())


def test_a_second_paused_run_with_the_plain_names_is_refused():
    """Without --namespace a paused run keeps the plain names a rig finds; a second one on the domain
    would be stepped and ended by the same calls: it is refused with one line, and the first runs on."""
    first = subprocess.Popen([sys.executable, "-m", "tether_capture.cli", "run", str(SCENARIOS / "table3_venus.yaml"),
                              "--step-s", "50", "--paused", "--no-progress"],
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    rig = None
    try:
        line = first.stderr.readline()       # the run says where it is once its nodes are up
        assert "run in namespace /," in line, line
        second = _paused_run("table3_venus")
        out, err = second.communicate(timeout=RIG_TIMEOUT_S)
        assert second.returncode == 2, err[-2000:]
        assert len(err.strip().splitlines()) == 1 and "--namespace" in err, err
        assert json.loads(out)["exit_status"] == 2
        rig = _rig("/")
        assert _ended(rig, "rig of the first")["identical"]
        first.communicate(timeout=RIG_TIMEOUT_S)
        assert first.returncode == 0
    finally:
        for p in (first, rig):
            if p is not None and p.poll() is None:
                p.kill()
