"""The lockstep across processes: steps per second with every node in a process of its own.

Three runs, each beside the same scenario in one process (``run_suite``, the reference):
- the Venus run of Table 3 (rigid, 1-s steps): ``tether_dynamics`` and ``release_monitor``,
  each its own process (the executables, ``--ros-args --params-file``);
- Table 4 case 1 (tension-controlled, 2-s steps): ``tether_dynamics``, ``length_profile``,
  ``release_monitor`` and ``tether_controller``, four processes;
- Table 4 case 1 with an outside controller in the fourth process instead: the eq-43 law
  computed from the message fields as docs/interfaces.md gives it
  (test/suite_helpers.py ScriptedController), which knows nothing of the suite's code.
A probe here records when each state arrives; the figure is the states over the time from the
first to the last. Each node's start: from its process's start to its publisher being seen
in the graph (imports, parameters read, publishers up).
Then each node started alone, one after the other (``alone``): its start with nothing else
starting beside it.
Run: .venv/bin/python benchmarks/bench_cross_process.py [--runs venus,case1,outside,alone]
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
        "outside": ("table4_case1", ("tether_dynamics", "length_profile", "release_monitor", "outside_controller"))}
MODULES = {"tether_dynamics": "tether_capture.ros.nodes.dynamics", "length_profile": "tether_capture.ros.nodes.length_profile",
           "release_monitor": "tether_capture.ros.nodes.release", "tether_controller": "tether_capture.ros.nodes.controller"}
# the topic each node publishes: it is up when its publisher is seen in the graph
PUBLISHES = {"tether_dynamics": "tether_state", "length_profile": "length_command", "release_monitor": "step_ack",
             "tether_controller": "tension_command", "outside_controller": "tension_command"}
RUN_TIMEOUT_S = 900.0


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


def _command(n: str, ns: str, params: str) -> list:
    """The command line of node ``n`` (an executable of the suite, or the outside controller)."""
    if n == "outside_controller":
        return [sys.executable, __file__, "--outside-controller", ns, params]
    return [sys.executable, "-m", MODULES[n], "--ros-args", "--params-file", params, "-r", f"__ns:={ns}",
            *(["-p", "start_timeout_s:=300.0"] if n == "tether_dynamics" else [])]


def ready_alone(n: str) -> float:
    """Node ``n`` started alone (nothing else starting beside it): from its process's start to its
    publisher in the graph, s."""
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


def cross_process(run: str) -> dict:
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from tether_capture.ros import qos
    from tether_capture_msgs.msg import TetherState

    name, nodes = RUNS[run]
    params = str(SCENARIOS / f"{name}.yaml")
    ns = f"/bench_xp_{os.getpid()}_{run}"
    context = rclpy.Context()
    rclpy.init(args=[], context=context)
    probe = Node("bench_probe", namespace=ns, context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(probe)
    arrivals = []
    probe.create_subscription(TetherState, qos.TOPIC_STATE, lambda _m: arrivals.append(time.perf_counter()),
                              qos.STREAM, raw=True)
    procs, started, up = {}, {}, {}
    try:
        for n in nodes:
            started[n] = time.perf_counter()
            procs[n] = subprocess.Popen(_command(n, ns, params), stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, cwd=str(ROOT))
        end = time.monotonic() + RUN_TIMEOUT_S
        while procs["tether_dynamics"].poll() is None and time.monotonic() < end:
            executor.spin_once(timeout_sec=0.01)
            for n in nodes:
                if n not in up and probe.count_publishers(f"{ns}/{PUBLISHES[n]}") > len(
                        [m for m in up if PUBLISHES[m] == PUBLISHES[n]]):
                    up[n] = time.perf_counter() - started[n]
        for _ in range(50):                          # the last states in flight
            executor.spin_once(timeout_sec=0.01)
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
        executor.shutdown()
        probe.destroy_node()
        rclpy.shutdown(context=context)
    steps = len(arrivals) - 1
    span = arrivals[-1] - arrivals[0] if steps > 0 else float("nan")
    return {"steps": steps, "steps_per_s": steps / span if steps > 0 else 0.0, "exit": status, "ready_s": up}


def in_process(run: str) -> dict:
    from suite_helpers import scenario
    from tether_capture.ros.bringup import run_suite
    r = run_suite(scenario(RUNS[run][0]))
    return {"steps": r.steps, "steps_per_s": r.steps / r.wall_s}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", default="venus,case1,outside,alone")
    ap.add_argument("--outside-controller", nargs=2, metavar=("NS", "PARAMS"), help=argparse.SUPPRESS)
    a = ap.parse_args()
    if a.outside_controller:
        return outside_controller(*a.outside_controller)
    print(f"machine: {machine()}; load average {os.getloadavg()[0]:.2f} at the start")
    for run in a.runs.split(","):
        if run == "alone":
            ready = ", ".join(f"{n} {ready_alone(n):.1f} s" for n in MODULES)
            print(f"each node started alone (Table 4 case 1's parameters), up after: {ready}")
            continue
        ref = in_process(run)
        xp = cross_process(run)
        ready = ", ".join(f"{n} {t:.1f} s" for n, t in xp["ready_s"].items())
        print(f"{run:8s} ({RUNS[run][0]}): one process {ref['steps_per_s']:6.0f} steps/s ({ref['steps']} steps); "
              f"{len(RUNS[run][1])} processes {xp['steps_per_s']:6.0f} steps/s ({xp['steps']} steps, "
              f"exit {xp['exit']}), ratio {xp['steps_per_s'] / ref['steps_per_s']:.2f}; up after: {ready}")
    print(f"load average {os.getloadavg()[0]:.2f} at the end")


if __name__ == "__main__":
    main()
