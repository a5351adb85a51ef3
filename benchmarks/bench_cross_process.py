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
Each row is run ``--repeats`` times, the one-process reference and the processes alternated
(pairs), and printed as the median with the spread (the lowest and highest) of each figure and
of the pairs' ratios: on two cores one run of a second says little.
The floor (``floor``): a bare ping-pong of two rclpy nodes in two processes, raw subscriptions
with the suite's QoS (reliable writers, ``qos.STREAM``; best-effort readers, ``qos.LOCKSTEP_READER``), its Fast DDS profile (ros/environment.py) and its
executor spun as ``run_node`` spins it: one sends a TetherState-sized state, the other reads its
step by ``struct`` (``wire.state_reader``) and answers with a StepAck (``wire.ack_bytes``), the
first reads that (``wire.ack_fields``) and sends the next; round trips per second, beside the same
two nodes in one process on one executor. A Venus step across processes is one such round trip
plus the suite's own work on each side; the floor is what the transport and the executors allow.
Then each node started alone, one after the other (``alone``): its start with nothing else
starting beside it.
``--quick``: Table 4 case 1 at 5-s steps (the same lockstep, 2,256 steps), three repeats, and
each node alone once: 2 min 19 s at a load of 3.7-5.0.
Run: .venv/bin/python benchmarks/bench_cross_process.py [--quick] [--repeats N]
     [--runs venus,case1,outside,outside_fast,floor,alone]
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
FLOOR_TRIPS = 5000        # round trips of the ping-pong (the Venus run has 11,272 steps)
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


def _pong_node(context, namespace: str):
    """The answering side of the floor's ping-pong: a state in, its step read by ``struct``, a
    StepAck of that step out (what the release monitor does, without its policy)."""
    from rclpy.node import Node
    from tether_capture.ros import qos, wire
    from tether_capture_msgs.msg import StepAck, TetherState

    node = Node("bench_pong", namespace=namespace, context=context)
    pub = node.create_publisher(StepAck, qos.TOPIC_ACK, qos.STREAM)
    name = wire.cdr_string(node.get_fully_qualified_name())
    read = wire.state_reader("s.step")

    def on_state(data):
        sec, nsec, step = read(data)
        pub.publish(wire.ack_bytes(sec, nsec, step, name))
    node.create_subscription(TetherState, qos.TOPIC_STATE, on_state, qos.LOCKSTEP_READER, raw=True)
    return node


def _ping_node(context, namespace: str, trips: int, done):
    """The stepping side of the floor's ping-pong: state k out (the bytes made beforehand), the
    ack of step k in, then state k+1; ``done`` gets the round trips per second once ``trips`` are
    over. Until the first answer it sends state 0 every 0.1 s (a reader may not have matched yet);
    an ack of another step is dropped, so one chain runs."""
    from rclpy.node import Node
    from rclpy.serialization import serialize_message
    from tether_capture.ros import qos, wire
    from tether_capture.ros.convert import FRAME_ID
    from tether_capture_msgs.msg import StepAck, TetherState

    node = Node("bench_ping", namespace=namespace, context=context)
    pub = node.create_publisher(TetherState, qos.TOPIC_STATE, qos.STREAM)
    msg = TetherState()
    msg.header.frame_id = FRAME_ID
    states = []
    for k in range(trips + 1):
        msg.step = k
        states.append(serialize_message(msg))
    at = {"k": 0, "t0": None}

    def on_ack(data):
        ack = wire.ack_fields(data)
        if ack is None or ack.step != at["k"] or done.done():
            return
        if at["k"] == 0:
            at["t0"] = time.perf_counter()
        if at["k"] == trips:
            done.set_result(trips / (time.perf_counter() - at["t0"]))
            return
        at["k"] += 1
        pub.publish(states[at["k"]])

    def first():
        if at["t0"] is None and pub.get_subscription_count() > 0:
            pub.publish(states[0])
    node.create_subscription(StepAck, qos.TOPIC_ACK, on_ack, qos.LOCKSTEP_READER, raw=True)
    node.create_timer(0.1, first)
    return node


def _spin_until(executor, future, timeout_s: float):
    """Spin as ``run_node`` does (many events per call, back at least every 0.1 s) until ``future``."""
    end = time.monotonic() + timeout_s
    while not future.done() and time.monotonic() < end:
        executor.spin_until_future_complete(future, timeout_sec=0.1)


def pong(namespace: str):
    """The floor's answering process, until SIGINT/SIGTERM."""
    from tether_capture.ros import environment  # noqa: F401  (before rclpy)
    import rclpy
    from rclpy.executors import ExternalShutdownException
    from rclpy.task import Future
    from tether_capture.ros.executable import events_executor

    rclpy.init(args=[])
    node = _pong_node(None, namespace)
    executor = events_executor(node.context)
    executor.add_node(node)
    try:
        _spin_until(executor, Future(), float("inf"))
    except (KeyboardInterrupt, ExternalShutdownException):
        pass


def floor(trips: int) -> dict:
    """The ping-pong's round trips per second in one process (both nodes on one executor) and
    across two (the answering side in a process of its own)."""
    from tether_capture.ros import environment  # noqa: F401  (before rclpy)
    import rclpy
    from rclpy.task import Future
    from tether_capture.ros.executable import events_executor

    out = {}
    for where in ("one process", "2 processes"):
        ns = f"/bench_xp_{os.getpid()}_floor_{len(out)}"
        context = rclpy.Context()
        rclpy.init(args=[], context=context)
        done = Future()
        nodes = [_ping_node(context, ns, trips, done)]
        proc = None
        if where == "one process":
            nodes.append(_pong_node(context, ns))
        else:
            proc = subprocess.Popen([sys.executable, __file__, "--pong", ns], stdout=subprocess.DEVNULL,
                                    stderr=subprocess.DEVNULL, cwd=str(ROOT))
        executor = events_executor(context)
        for n in nodes:
            executor.add_node(n)
        try:
            _spin_until(executor, done, RUN_TIMEOUT_S)
        finally:
            executor.shutdown()
            for n in nodes:
                n.destroy_node()
            rclpy.shutdown(context=context)
            if proc is not None:
                proc.send_signal(signal.SIGINT)
                try:
                    proc.wait(timeout=30)
                except subprocess.TimeoutExpired:
                    proc.kill()
        out[where] = done.result() if done.done() else float("nan")
    return out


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


QUICK_STEP_S = 5.0        # --quick: Table 4 case 1 at 5-s steps
QUICK_REPEATS = 3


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


def _spread(values) -> str:
    """``median (lowest-highest)`` of ``values``."""
    import statistics
    fmt = "{:,.0f}" if max(values) >= 10 else "{:.2f}"
    med = fmt.format(statistics.median(values))
    return med if len(values) == 1 else f"{med} ({fmt.format(min(values))}-{fmt.format(max(values))})"


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", default="venus,case1,outside,outside_fast,floor,alone")
    ap.add_argument("--quick", action="store_true",
                    help=f"Table 4 case 1 at {QUICK_STEP_S:g}-s steps, {QUICK_REPEATS} repeats")
    ap.add_argument("--repeats", type=int, default=None,
                    help=f"runs of each row, alternated with its reference (default {QUICK_REPEATS} with --quick, else 1)")
    ap.add_argument("--outside-controller", nargs=2, metavar=("NS", "PARAMS"), help=argparse.SUPPRESS)
    ap.add_argument("--outside-fast-controller", nargs=2, metavar=("NS", "PARAMS"), help=argparse.SUPPRESS)
    ap.add_argument("--pong", metavar="NS", help=argparse.SUPPRESS)
    a = ap.parse_args()
    if a.outside_controller:
        return outside_controller(*a.outside_controller)
    if a.outside_fast_controller:
        return outside_fast_controller(*a.outside_fast_controller)
    if a.pong:
        return pong(a.pong)
    repeats = a.repeats if a.repeats is not None else (QUICK_REPEATS if a.quick else 1)
    print(f"machine: {machine()}; load average {os.getloadavg()[0]:.2f} at the start; "
          f"each row: median (lowest-highest) of {repeats}")
    for run in a.runs.split(","):
        if run == "alone":
            ready = ", ".join(f"{n} {ready_alone(n):.1f} s" for n in MODULES)
            print(f"each node started alone (Table 4 case 1's parameters), up after: {ready} "
                  f"(load {os.getloadavg()[0]:.2f})")
            continue
        if run == "floor":
            got = [floor(FLOOR_TRIPS) for _ in range(repeats)]
            one, two = [g["one process"] for g in got], [g["2 processes"] for g in got]
            print(f"{'floor':12s} (ping-pong, {FLOOR_TRIPS} round trips): one process {_spread(one)} round trips/s; "
                  f"2 processes {_spread(two)} round trips/s, ratio {_spread([b / o for o, b in zip(one, two)])} "
                  f"(load {os.getloadavg()[0]:.2f})", flush=True)
            continue
        params = params_file(run, a.quick)
        refs, xps = [], []
        for _ in range(repeats):
            refs.append(in_process(params))
            xps.append(cross_process(run, params))
        ref_rate, xp_rate = [r["steps_per_s"] for r in refs], [x["steps_per_s"] for x in xps]
        ready = ", ".join(f"{n} {_spread([x['ready_s'].get(n, float('nan')) for x in xps])} s"
                          for n in xps[-1]["ready_s"])
        print(f"{run:12s} ({RUNS[run][0]}{', quick' if params != str(SCENARIOS / (RUNS[run][0] + '.yaml')) else ''}): "
              f"one process {_spread(ref_rate)} steps/s ({refs[-1]['steps']} steps); "
              f"{len(RUNS[run][1])} processes {_spread(xp_rate)} steps/s ({xps[-1]['steps']} steps, "
              f"exit {sorted({x['exit'] for x in xps}, key=str)}), ratio {_spread([x / r for r, x in zip(ref_rate, xp_rate)])} "
              f"(load {os.getloadavg()[0]:.2f}); up after: {ready}", flush=True)
    print(f"load average {os.getloadavg()[0]:.2f} at the end")


if __name__ == "__main__":
    main()
