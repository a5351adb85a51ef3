"""The lockstep across processes: steps per second with every node in a process of its own.

Three runs, each beside the same scenario in one process (``run_suite``, the reference):
- the Venus run of Table 3 (rigid, 1-s steps): ``tether_dynamics`` and ``release_monitor``,
  each its own process (the executables, ``--ros-args --params-file``);
- Table 4 case 1 (tension-controlled, 2-s steps): ``tether_dynamics``, ``length_profile``,
  ``release_monitor`` and ``tether_controller``, four processes;
- Table 4 case 1 with an outside controller in the fourth process instead: the eq-43 law
  computed from the message fields as docs/interfaces.md gives it
  (test/suite_helpers.py ScriptedController: rclpy's decoding and its default executor), which
  knows nothing of the suite's code;
- the same with the outside controller that keeps up (``outside_fast``, docs/interfaces.md,
  "A controller that keeps up"): the same law on the fields read from the serialized state by
  one ``struct`` call, spun by rclpy's EventsExecutor.
A probe here (a raw subscription without an executor: it decodes nothing and, once every node
is up, asks the graph nothing) counts the states and takes when each arrived from its message
info (rmw's ``received_timestamp``); the figure is the states over the time from the first to the
last. The probe takes what its reader holds every PROBE_DRAIN_S, and nothing in its process is
woken by a state: an observer woken at every state takes CPU from the suite's processes on a
2-core machine, which the one-process reference has no observer to pay. Each node's start: from its process's start to its
publisher being seen in the graph (imports, parameters read, publishers up).
Then each node started alone, one after the other (``alone``): its start with nothing else
starting beside it.
``--quick``: Table 4 case 1 at 10-s steps (the same lockstep, a fifth of the steps) and each
node alone once: about a minute and a half on the idle machine.
Run: .venv/bin/python benchmarks/bench_cross_process.py [--quick] [--runs venus,case1,outside,outside_fast,alone]
"""
from __future__ import annotations

import argparse
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import machine, ros_environment  # noqa: E402

ROOT = ros_environment(80)

SCENARIOS = ROOT / "config" / "scenarios"
RUNS = {"venus": ("table3_venus", ("tether_dynamics", "release_monitor")),
        "case1": ("table4_case1", ("tether_dynamics", "length_profile", "release_monitor", "tether_controller")),
        "outside": ("table4_case1", ("tether_dynamics", "length_profile", "release_monitor", "outside_controller")),
        "outside_fast": ("table4_case1", ("tether_dynamics", "length_profile", "release_monitor",
                                          "outside_fast_controller"))}
MODULES = {"tether_dynamics": "tether_capture.ros.nodes.dynamics", "length_profile": "tether_capture.ros.nodes.length_profile",
           "release_monitor": "tether_capture.ros.nodes.release", "tether_controller": "tether_capture.ros.nodes.controller"}
# the topic each node publishes: it is up when its publisher is seen in the graph
PUBLISHES = {"tether_dynamics": "tether_state", "length_profile": "length_command", "release_monitor": "step_ack",
             "tether_controller": "tension_command", "outside_controller": "tension_command",
             "outside_fast_controller": "tension_command"}
RUN_TIMEOUT_S = 900.0
PROBE_DRAIN_S = 0.05      # the states a run publishes in this time stay well within the reader's depth (1000)


def outside_controller(namespace: str, params: str):
    """The fourth process of the ``outside`` run: the contract's controller, until SIGINT/SIGTERM."""
    import rclpy
    from rclpy.executors import ExternalShutdownException
    from suite_helpers import ScriptedController
    from tether_capture.scenario import load_scenario

    scen = load_scenario(params)
    rclpy.init(args=["--ros-args", "-r", f"__ns:={namespace}"])
    node = ScriptedController(None, scen["k1"], scen["k2"])
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass


def outside_fast_controller(namespace: str, params: str):
    """The fourth process of the ``outside_fast`` run: the same eq-43 law as ScriptedController,
    on the fields read from the serialized state and length command (one ``struct`` call each,
    ros/wire.py), the command written the same way, spun by rclpy's EventsExecutor."""
    import rclpy
    from rclpy.executors import ExternalShutdownException
    from rclpy.task import Future
    from tether_capture.ros import qos, wire
    from tether_capture.ros.executable import events_executor
    from tether_capture.scenario import load_scenario
    from tether_capture_msgs.msg import LengthCommand, TensionCommand, TetherState

    scen = load_scenario(params)
    k1, k2 = scen["k1"], scen["k2"]
    rclpy.init(args=["--ros-args", "-r", f"__ns:={namespace}"])
    node = rclpy.create_node("fast_controller")
    read = wire.state_reader("s.step", "bool(s.released)", "bool(s.finished)", "s.length", "s.length_rate",
                             "s.true_anomaly_rate", "s.nominal_length", "s.zero_acceleration_tension",
                             "s.tension_per_unit_u")
    pub = node.create_publisher(TensionCommand, qos.TOPIC_TENSION, qos.STREAM)
    states, lengths = {}, {}

    def go(k):
        if k in states and k in lengths:
            sec, nsec, _, _, _, length, rate, f_rate, L, t0, per_u = states.pop(k)
            lc = lengths.pop(k)
            u = k1 * (length - lc) / L + k2 * rate / (L * f_rate)
            pub.publish(wire.tension_bytes(sec, nsec, k, t0 + per_u * u, False, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0))

    def on_state(data):
        v = read(data)
        if v is not None and not (v[3] or v[4]):
            states[v[2]] = v
            go(v[2])

    def on_length(data):
        f = wire.length_fields(data)
        if f is not None:
            lengths[f[0]] = f[1]
            go(f[0])
    node.create_subscription(TetherState, qos.TOPIC_STATE, on_state, qos.STREAM, raw=True)
    node.create_subscription(LengthCommand, qos.TOPIC_LENGTH, on_length, qos.STREAM, raw=True)
    executor = events_executor(node.context)
    executor.add_node(node)
    never = Future()
    try:
        while rclpy.ok():       # EventsExecutor.spin() polls: a future nobody completes instead
            executor.spin_until_future_complete(never, timeout_sec=0.1)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass


def _command(n: str, ns: str, params: str) -> list:
    """The command line of node ``n`` (an executable of the suite, or an outside controller)."""
    if n in ("outside_controller", "outside_fast_controller"):
        return [sys.executable, __file__, "--" + n.replace("_", "-"), ns, params]
    return [sys.executable, "-m", MODULES[n], "--ros-args", "--params-file", params, "-r", f"__ns:={ns}",
            *(["-p", "start_timeout_s:=300.0"] if n == "tether_dynamics" else [])]


def ready_alone(n: str) -> float:
    """Node ``n`` started alone (nothing else starting beside it): from its process's start to its
    publisher in the graph, s."""
    from tether_capture.ros import environment  # noqa: F401  (before rclpy, as in every process of the suite)
    import rclpy
    from rclpy.node import Node

    params = str(SCENARIOS / "table4_case1.yaml")
    ns = f"/bench_xp_{os.getpid()}_alone"
    context = rclpy.Context()
    rclpy.init(args=[], context=context)
    probe = Node("bench_probe", namespace=ns, context=context)
    try:
        t0 = time.perf_counter()
        proc = subprocess.Popen(_command(n, ns, params), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                                cwd=str(ROOT))
        up = float("nan")
        end = time.monotonic() + RUN_TIMEOUT_S
        while proc.poll() is None and time.monotonic() < end:
            if probe.count_publishers(f"{ns}/{PUBLISHES[n]}") > 0:
                up = time.perf_counter() - t0
                break
            time.sleep(0.005)
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(timeout=30)
        except subprocess.TimeoutExpired:
            proc.kill()
        return up
    finally:
        probe.destroy_node()
        rclpy.shutdown(context=context)


def cross_process(run: str, params: str) -> dict:
    from tether_capture.ros import environment  # noqa: F401  (before rclpy, as in every process of the suite)
    import rclpy
    from rclpy.node import Node
    from tether_capture.ros import qos
    from tether_capture_msgs.msg import TetherState

    nodes = RUNS[run][1]
    ns = f"/bench_xp_{os.getpid()}_{run}"
    context = rclpy.Context()
    rclpy.init(args=[], context=context)
    probe = Node("bench_probe", namespace=ns, context=context)
    # no executor: the states wait in the reader (its depth, 1000) and are taken with their message
    # info every PROBE_DRAIN_S; nothing in this process is woken by a state
    sub = probe.create_subscription(TetherState, qos.TOPIC_STATE, lambda _m: None, qos.STREAM, raw=True)
    arrivals = []          # rmw's received_timestamp of each state, ns

    def drain():
        with sub.handle:
            while (taken := sub.handle.take_message(sub.msg_type, True)) is not None:
                arrivals.append(taken[1]["received_timestamp"])

    procs, started, up = {}, {}, {}
    try:
        for n in nodes:
            started[n] = time.perf_counter()
            procs[n] = subprocess.Popen(_command(n, ns, params), stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, cwd=str(ROOT))
        end = time.monotonic() + RUN_TIMEOUT_S
        while procs["tether_dynamics"].poll() is None and time.monotonic() < end:
            if len(up) < len(nodes):            # starting: ask the graph every 5 ms
                time.sleep(0.005)
                for n in nodes:
                    if n not in up and probe.count_publishers(f"{ns}/{PUBLISHES[n]}") > len(
                            [m for m in up if PUBLISHES[m] == PUBLISHES[n]]):
                        up[n] = time.perf_counter() - started[n]
            else:                               # running: the states that came meanwhile, until the dynamics ends
                time.sleep(PROBE_DRAIN_S)
            drain()
        time.sleep(0.5)                         # the last states in flight
        drain()
        status = procs["tether_dynamics"].poll()
    finally:
        for p in procs.values():
            if p.poll() is None:
                p.send_signal(signal.SIGINT)
        for p in procs.values():
            try:
                p.communicate(timeout=30)
            except subprocess.TimeoutExpired:
                p.kill()
        probe.destroy_node()
        rclpy.shutdown(context=context)
    steps = len(arrivals) - 1
    span = (arrivals[-1] - arrivals[0]) * 1e-9 if steps > 0 else float("nan")
    return {"steps": steps, "steps_per_s": steps / span if steps > 0 else 0.0, "exit": status, "ready_s": up}


def in_process(params: str) -> dict:
    from tether_capture.ros.bringup import run_suite
    from tether_capture.scenario import load_scenario
    r = run_suite(load_scenario(params))
    return {"steps": r.steps, "steps_per_s": r.steps / r.wall_s}


QUICK_STEP_S = 10.0       # --quick: Table 4 case 1 at 10-s steps


def params_file(run: str, quick: bool) -> str:
    """The scenario file of ``run`` (with --quick, Table 4 case 1 at QUICK_STEP_S steps, written once)."""
    name = RUNS[run][0]
    path = SCENARIOS / f"{name}.yaml"
    if not quick or name != "table4_case1":
        return str(path)
    import tempfile

    import yaml
    data = yaml.safe_load(path.read_text())
    data[next(iter(data))]["ros__parameters"]["step_s"] = QUICK_STEP_S
    out = Path(tempfile.gettempdir()) / f"bench_xp_{os.getpid()}_{name}_quick.yaml"
    out.write_text(yaml.safe_dump(data))
    return str(out)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", default="venus,case1,outside,outside_fast,alone")
    ap.add_argument("--quick", action="store_true", help=f"Table 4 case 1 at {QUICK_STEP_S:g}-s steps")
    ap.add_argument("--outside-controller", nargs=2, metavar=("NS", "PARAMS"), help=argparse.SUPPRESS)
    ap.add_argument("--outside-fast-controller", nargs=2, metavar=("NS", "PARAMS"), help=argparse.SUPPRESS)
    a = ap.parse_args()
    if a.outside_controller:
        return outside_controller(*a.outside_controller)
    if a.outside_fast_controller:
        return outside_fast_controller(*a.outside_fast_controller)
    print(f"machine: {machine()}; load average {os.getloadavg()[0]:.2f} at the start")
    for run in a.runs.split(","):
        if run == "alone":
            ready = ", ".join(f"{n} {ready_alone(n):.1f} s" for n in MODULES)
            print(f"each node started alone (Table 4 case 1's parameters), up after: {ready} "
                  f"(load {os.getloadavg()[0]:.2f})")
            continue
        params = params_file(run, a.quick)
        ref = in_process(params)
        xp = cross_process(run, params)
        ready = ", ".join(f"{n} {t:.1f} s" for n, t in xp["ready_s"].items())
        print(f"{run:12s} ({RUNS[run][0]}{', quick' if params != str(SCENARIOS / (RUNS[run][0] + '.yaml')) else ''}): "
              f"one process {ref['steps_per_s']:6.0f} steps/s ({ref['steps']} steps); "
              f"{len(RUNS[run][1])} processes {xp['steps_per_s']:6.0f} steps/s ({xp['steps']} steps, "
              f"exit {xp['exit']}), ratio {xp['steps_per_s'] / ref['steps_per_s']:.2f} "
              f"(load {os.getloadavg()[0]:.2f}); up after: {ready}", flush=True)
    print(f"load average {os.getloadavg()[0]:.2f} at the end")


if __name__ == "__main__":
    main()
