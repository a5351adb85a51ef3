"""The suite as ROS nodes: one executable per node, parameters from --ros-args and params files,
separate processes, remaps, namespaces and renamed nodes (docs/interfaces.md)."""
import copy
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

from suite_helpers import PATIENT_ARGS, SCENARIOS, Probe, scenario
from tether_capture import cli
from tether_capture.ros import environment  # noqa: F401
from tether_capture.ros.bringup import run_suite
from tether_capture.scenario import LIVE_PARAMETERS, NODE_PARAMETERS, load_scenario

import rclpy
from rclpy.parameter import Parameter

VENUS = SCENARIOS / "table3_venus.yaml"
CASE1 = SCENARIOS / "table4_case1.yaml"
MODULES = {"tether_dynamics": "dynamics", "tether_controller": "controller",
           "length_profile": "length_profile", "release_monitor": "release"}
ROS_OWN = {"use_sim_time", "start_type_description_service"}   # every rclpy node has these


def _env():
    return dict(os.environ, AMENT_PREFIX_PATH=sys.prefix, PYTHONUNBUFFERED="1")


def node_cmd(role, *ros_args):
    return [sys.executable, "-m", f"tether_capture.ros.nodes.{MODULES[role]}", "--ros-args", *ros_args]


def raw_states(bag_path):
    """The serialized TetherState messages of a bag, in order."""
    from rosbags.highlevel import AnyReader
    with AnyReader([Path(bag_path)]) as reader:
        conns = [c for c in reader.connections if c.topic == "/tether_state"]
        return [bytes(raw) for _, _, raw in reader.messages(connections=conns)]


def same_bytes(x: bytes, y: bytes) -> bool:
    """Equal serialized messages; across processes the transport pads a message with zeros to a
    multiple of 4 bytes (a 377-byte TetherState arrives as 380), in one process it does not."""
    if len(x) > len(y):
        x, y = y, x
    return y[:len(x)] == x and len(y) - len(x) < 4 and not any(y[len(x):])


def first_difference(a, b):
    """None, or (index, {field: (a, b)}) of the first state that differs (for a readable failure)."""
    from rclpy.serialization import deserialize_message
    from tether_capture_msgs.msg import TetherState
    for i, (x, y) in enumerate(zip(a, b)):
        if not same_bytes(x, y):
            mx, my = deserialize_message(x, TetherState), deserialize_message(y, TetherState)
            return i, {f: (getattr(mx, f), getattr(my, f)) for f in mx.get_fields_and_field_types()
                       if getattr(mx, f) != getattr(my, f)}
    return None if len(a) == len(b) else (min(len(a), len(b)), "lengths differ")


def probe_run(**kw):
    probes = []
    r = run_suite(extra_nodes=[lambda ctx: probes.append(Probe(ctx)) or probes[-1]], **kw)
    return r, probes[0].raw


# --- parameters -----------------------------------------------------------------------------

@pytest.fixture(scope="module")
def venus_nodes():
    """The suite's nodes built as a run builds them, from the scenario file."""
    from tether_capture.ros.nodes.controller import ControllerNode
    from tether_capture.ros.nodes.dynamics import DynamicsNode
    from tether_capture.ros.nodes.length_profile import LengthProfileNode
    from tether_capture.ros.nodes.release import ReleaseNode
    ctx = rclpy.Context()
    # a namespace of their own: never spun, they must not look like participants of another test's run
    rclpy.init(args=["x", "--ros-args", "--params-file", str(CASE1), "-r", f"__ns:=/param_fixture_{os.getpid()}"],
               context=ctx)
    nodes = {"tether_dynamics": DynamicsNode(context=ctx), "tether_controller": ControllerNode(context=ctx),
             "length_profile": LengthProfileNode(context=ctx), "release_monitor": ReleaseNode(context=ctx)}
    yield nodes
    for n in nodes.values():
        n.destroy_node()
    rclpy.shutdown(context=ctx)


@pytest.mark.parametrize("role", list(MODULES))
def test_each_node_declares_only_its_parameters_with_descriptors(venus_nodes, role):
    node = venus_nodes[role]
    names = set(node._parameters) - ROS_OWN
    assert names == set(NODE_PARAMETERS[role])
    # the release monitor knows nothing of the flyby, the profile nothing of the gains
    assert {"planet", "k1"} & names == ({"planet", "k1"} if role == "tether_controller" else
                                        {"planet"} if role in ("tether_dynamics", "length_profile") else set())
    for name in names:
        d = node.describe_parameter(name)
        assert d.description, name
        assert d.read_only == (name not in LIVE_PARAMETERS.get(role, ())), name
    if "step_s" in names:
        r = node.describe_parameter("step_s").floating_point_range[0]
        assert (r.from_value, r.to_value) == (0.0, 3600.0)
    # values came from the params file, not from defaults
    if role == "tether_controller":
        assert node.get_parameter("k1").value == 100.0 and node.get_parameter("planet").value == "venus"
    if role == "tether_dynamics":
        assert node.get_parameter("theta0_deg").value == 120.0 and node.get_parameter("controller").value is True


def test_read_only_and_out_of_range_sets_are_refused(venus_nodes):
    ctl = venus_nodes["tether_controller"]
    assert not ctl.set_parameters([Parameter("planet", value="mars")])[0].successful       # read-only
    bad = ctl.set_parameters([Parameter("k1", value=-3.0)])[0]
    assert not bad.successful and "k1" in bad.reason
    inverted = ctl.set_parameters([Parameter("tension_max_n", value=0.5)])[0]               # below tension_min_n
    assert not inverted.successful and "tension_max_n" in inverted.reason
    assert ctl.get_parameter("k1").value == 100.0 and ctl.get_parameter("tension_max_n").value == 1e5
    assert not venus_nodes["tether_dynamics"].set_parameters([Parameter("step_s", value=2.0)])[0].successful


@pytest.mark.parametrize("role,bad,name", [
    ("tether_dynamics", "step_s:=-1.0", "step_s"),
    ("tether_dynamics", "planet:=pluto", "planet"),
    ("tether_controller", "k2:=0.0", "k2"),
    ("length_profile", "length_profile:=[1.0,3.0]", "length_profile"),
    ("release_monitor", "capture_eccentricity:=1.5", "capture_eccentricity"),
    # rcl itself drops an override of another type than the params file's value: checked by us
    ("tether_dynamics", "step_s:=fast", "step_s"),
    ("release_monitor", "controller:=1", "controller"),
])
def test_out_of_range_parameter_is_one_line_and_exit_2(role, bad, name):
    proc = subprocess.run(node_cmd(role, "--params-file", str(VENUS), "-p", bad), env=_env(),
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2, proc.stderr
    lines = [line for line in proc.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and name in lines[0] and "allowed" in lines[0] and "Traceback" not in lines[0], lines


def test_required_parameter_missing_exits_2():
    proc = subprocess.run(node_cmd("tether_dynamics", "-p", "theta0_deg:=95.0"), env=_env(),
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2 and "planet" in proc.stderr and "required" in proc.stderr


def _node_keyed(tmp_path, scen_path, namespace_glob=False):
    """The scenario as node-keyed blocks: each node gets only its own parameters."""
    values = load_scenario(scen_path).values
    out = {}
    for role, names in NODE_PARAMETERS.items():
        key = ("/**/" + role) if namespace_glob else role
        # a copy each: one list in two blocks would be written as a YAML alias, which files may not hold
        out[key] = {"ros__parameters": {n: copy.deepcopy(values[n]) for n in names if n in values}}
    path = tmp_path / f"keyed_{scen_path.stem}.yaml"
    path.write_text(yaml.safe_dump(out, sort_keys=False))
    return path


def test_node_keyed_params_file_gives_the_same_run(tmp_path):
    base, base_raw = probe_run(params_file=VENUS, ros_args=["-p", "step_s:=25.0"])
    keyed = _node_keyed(tmp_path, VENUS)
    # the command line reads the node-keyed form too
    assert load_scenario(keyed).values == load_scenario(VENUS).values
    r, raw = probe_run(params_file=keyed, ros_args=["-p", "step_s:=25.0"])
    assert base.captured and r.captured and len(raw) > 300
    assert raw == base_raw


def test_node_keyed_file_refuses_a_parameter_the_node_does_not_declare(tmp_path, capsys):
    path = tmp_path / "bad.yaml"
    path.write_text(VENUS.read_text() + "release_monitor:\n  ros__parameters:\n    k1: 5.0\n")
    assert cli.main(["run", str(path), "--no-progress"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "release_monitor.k1" in err[0]


def test_ros_args_override_the_scenario_file_in_run(capsys, tmp_path):
    bag = tmp_path / "b"
    code = cli.main(["run", str(VENUS), "--no-progress", "--json", "--record", str(bag),
                     "--ros-args", "-p", "step_s:=50.0"])
    out = json.loads(capsys.readouterr().out)
    assert code == 0 and out["captured"]
    assert out["release"]["time_s"] % 50.0 == 0.0 and out["steps"] == 226   # ceil(11273 s / 50 s)
    from tether_capture import bag as bagmod
    assert bagmod.scenario_of(bagmod.read_bag(bag))["step_s"] == 50.0       # the bag says what ran
    code = cli.main(["run", str(VENUS), "--no-progress", "--ros-args", "-p", "capture_eccentricity:=1.5"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and "capture_eccentricity" in err[0]


# --- live parameter changes -----------------------------------------------------------------

class CommandTap(rclpy.node.Node):
    def __init__(self, ctx):
        super().__init__("command_tap", context=ctx)
        from tether_capture.ros import qos
        from tether_capture_msgs.msg import TensionCommand
        self.commands = []
        self.create_subscription(TensionCommand, qos.TOPIC_TENSION, self.commands.append, qos.STREAM)


def _controlled_run(change_at=None, changes=()):
    """table4_case1 through the suite; at state ``change_at`` the controller's parameters are set
    (as ``ros2 param set`` would: through the node's parameter interface)."""
    scen = scenario("table4_case1", step_s=20.0)
    taps, found = [], {}

    def find_controller(dyn):
        found["controller"] = next(n for n in dyn.executor.get_nodes() if n.get_name() == "tether_controller")

    def progress(s):
        if change_at is not None and s.step == change_at:
            results = found["controller"].set_parameters([Parameter(n, value=v) for n, v in changes])
            assert all(x.successful for x in results)

    def tap(ctx):
        taps.append(CommandTap(ctx))
        return taps[-1]
    r = run_suite(scen, extra_nodes=[tap], progress=progress, keep_states=True, on_ready=find_controller)
    return r, {c.step: c for c in taps[0].commands}


def test_live_gain_change_applies_at_the_next_step_and_is_recorded():
    base, base_cmd = _controlled_run()
    r, cmd = _controlled_run(change_at=100, changes=[("k1", 40.0), ("tension_max_n", 2000.0)])
    assert base.steps == r.steps > 200
    # up to the change nothing differs; from the next command on the new gains are used and stated
    for k in range(0, 100):
        assert cmd[k].tension == base_cmd[k].tension and cmd[k].k1 == 100.0 and cmd[k].tension_max == 1e5
    changed = [k for k in cmd if k > 100]
    assert all(cmd[k].k1 == 40.0 and cmd[k].k2 == 10.0 and cmd[k].tension_max == 2000.0 for k in changed)
    assert cmd[100].k1 in (100.0, 40.0)          # step 100 itself: answered before or after the set
    assert any(cmd[k].tension != base_cmd[k].tension for k in changed)
    assert all(cmd[k].tension <= 2000.0 for k in changed)
    # the dynamics integrated what was commanded: the states differ from the change on
    assert [s.control_tension for s in r.states[:100]] == [s.control_tension for s in base.states[:100]]
    assert r.states[-1].theta != base.states[-1].theta


# --- four nodes, four processes -----------------------------------------------------------------

# a watchdog that never fires on a loaded machine (the stream must not depend on speed)
PATIENT = PATIENT_ARGS[1:]


def run_separate_processes(params_file, ros_args=(), node_args=None, probe_ros_args=(), timeout=600):
    """The four nodes as four OS processes, each ``--ros-args --params-file params_file *ros_args``
    (plus ``node_args[role]``); a probe in this process takes the state stream.
    Returns (dynamics exit status, raw states, the other processes' exit statuses)."""
    node_args = node_args or {}
    ctx = rclpy.Context()
    rclpy.init(args=["probe", "--ros-args", *probe_ros_args], context=ctx)
    probe = Probe(ctx)
    from tether_capture.ros.executable import events_executor
    ex = events_executor(ctx)
    ex.add_node(probe)
    others = []
    try:
        for role in ("release_monitor", "tether_controller", "length_profile"):
            others.append(subprocess.Popen(node_cmd(role, "--params-file", str(params_file), *ros_args,
                                                    *node_args.get(role, ())),
                                           env=_env(), stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True))
        # the probe's two state subscriptions are waited for too
        dyn = subprocess.Popen(node_cmd("tether_dynamics", "--params-file", str(params_file), *ros_args,
                                        "-p", "min_state_subscribers:=4", *PATIENT,
                                        *node_args.get("tether_dynamics", ())),
                               env=_env(), stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        t_end = time.monotonic() + timeout
        while dyn.poll() is None and time.monotonic() < t_end:
            ex.spin_once(timeout_sec=0.05)
        t_quiet = time.monotonic() + 1.0
        while time.monotonic() < t_quiet:   # what is still in flight
            ex.spin_once(timeout_sec=0.05)
        dyn_status = dyn.wait(timeout=5)
        statuses = []
        for p in others:
            p.send_signal(signal.SIGINT)
        for p in others:    # a hang guard, not a speed limit: a loaded machine may take its time
            statuses.append(p.wait(timeout=300))
        return dyn_status, probe.raw, statuses, dyn.stderr.read()
    finally:
        for p in others:
            if p.poll() is None:
                p.kill()
        ex.shutdown()
        probe.destroy_node()
        rclpy.shutdown(context=ctx)


def cli_run_states(tmp_path, scen_path, *ros_args):
    bag = tmp_path / f"cli_{scen_path.stem}"
    code = cli.main(["run", str(scen_path), "--no-progress", "--json", "--record", str(bag),
                     "--ros-args", *PATIENT, *ros_args])
    return code, raw_states(bag)


@pytest.mark.parametrize("scen_path,extra", [(VENUS, ("-p", "step_s:=5.0")), (CASE1, ("-p", "step_s:=10.0"))],
                         ids=["table3_venus_5s", "table4_case1_10s"])
def test_four_processes_give_the_run_command_stream(tmp_path, capsys, scen_path, extra):
    code, expected = cli_run_states(tmp_path, scen_path, *extra)
    capsys.readouterr()
    assert len(expected) > 1000 and code in (0, 1)
    status, raw, others, err = run_separate_processes(scen_path, extra)
    assert status == 0, err
    assert others == [0, 0, 0]
    assert len(raw) == len(expected)
    assert first_difference(raw, expected) is None, err  # byte for byte, step for step (stderr: a held step says why)


@pytest.mark.slow
@pytest.mark.parametrize("scen_path", [VENUS, CASE1], ids=["table3_venus", "table4_case1"])
def test_four_processes_full_scenario_files(tmp_path, capsys, scen_path):
    """The files exactly as they are (1 s steps: about 11,300 states)."""
    code, expected = cli_run_states(tmp_path, scen_path)
    capsys.readouterr()
    status, raw, others, err = run_separate_processes(scen_path)
    assert status == 0, err
    assert first_difference(raw, expected) is None and len(raw) > 10000


def test_namespaced_renamed_and_remapped_processes_run_to_the_same_result(tmp_path, capsys):
    code, expected = cli_run_states(tmp_path, CASE1, "-p", "step_s:=20.0")
    capsys.readouterr()
    remaps = ["-p", "step_s:=20.0", "-r", "__ns:=/sim1", "-r", "tether_state:=tc/state",
              "-r", "tension_command:=tc/tension", "-r", "length_command:=tc/length", "-r", "step_ack:=tc/ack",
              "-r", "release_event:=tc/release"]
    names = {"tether_dynamics": ["-r", "__node:=sim", "-p", "lockstep_participants:=[cutter]"],
             "tether_controller": ["-r", "__node:=tension_law"], "length_profile": ["-r", "__node:=profile"],
             "release_monitor": ["-r", "__node:=cutter"]}
    status, raw, others, err = run_separate_processes(CASE1, remaps, names,
                                                      probe_ros_args=["-r", "__ns:=/sim1", "-r", "tether_state:=tc/state"])
    assert status == 0, err
    assert first_difference(raw, expected) is None and len(raw) > 500


@pytest.fixture(scope="module")
def plain_case1_run():
    args = ["run", str(CASE1), "--no-progress", "--json", "--step-s", "20"]
    import contextlib
    import io
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        assert cli.main(args) in (0, 1)
    return args, json.loads(buf.getvalue())


@pytest.mark.parametrize("how", [
    ["--namespace", "/sim1"],
    ["--ros-args", "-r", "__ns:=/sim2"],
    ["--ros-args", "-r", "tether_state:=state_b", "-r", "tension_command:=tension_b", "-r", "step_ack:=ack_b",
     "-r", "length_command:=length_b", "-r", "release_event:=release_b"],
    ["--ros-args", "-r", "tether_dynamics:__node:=sim", "-r", "release_monitor:__node:=cutter",
     "-r", "tether_controller:__node:=law", "-r", "length_profile:__node:=profile"],
], ids=["namespace", "ns_remap", "topic_remaps", "renamed"])
def test_run_command_remapped_runs_to_the_same_result(plain_case1_run, capsys, how):
    args, base = plain_case1_run
    assert cli.main(args + how) in (0, 1)
    out = json.loads(capsys.readouterr().out)
    assert base["fault_name"] == out["fault_name"] == "FAULT_NONE" and out["stale_commands"] == 0
    assert out["steps"] == base["steps"] > 500
    assert out["release"] == base["release"]
