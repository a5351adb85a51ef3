"""Recording cost: the lockstep suite on the Venus flyby (1 s steps) with and without a bag.

Run: .venv/bin/python benchmarks/bench_record.py [--repeat N] [--process] [--only-suite]

Side by side in one run, interleaved (none, mcap at the publisher, mcap by subscription, sqlite3,
[own process,] none, ...), best of N each: the recorder in the run's process as ``run --record``
makes it (at the publisher: the suite's own publishers hand it their bytes, ros/raw_tap.py), the
same recorder taking every topic from DDS readers (``at_publisher=False``, the recorder before
this change, as ``ros2 bag record`` takes them), sqlite3 at the publisher, and with ``--process``
the bag_recorder executable in a process of its own (mcap; started first, the run waits until it
has matched on every recorded topic, ros/recorder_process.py), whose take and write then cost the
suite's process nothing but the DDS delivery inside ``publish``. Measures: the wall-clock step
rate of the stepping, the CPU time per step of the suite's process (all its threads, DDS
included: time.process_time) over the stepping alone (first spin to the final state), and apart
from it the CPU time of the run's start and end (nodes, recorder, closing the bag); the ratio of
the two in-process recorders' added CPU per step is printed. On a shared, loaded machine the
wall-clock figure is noise-dominated (it can even come out negative); the CPU-time figure is the
one to compare between versions.

Then where a recorded message's time goes, each part measured beside its absence in the same run
(thread CPU time, so that waiting for a core under load is left out):
- delivery: what one more DDS reader (the recorder's, KEEP_ALL) adds to a ``publish`` of the
  suite's messages (FastDDS delivers in-process readers in the publisher's thread);
- take: ``take_message`` of rclpy for one raw message, and the raw tap's Python around it
  (stamp, time order; ros/raw_tap.py);
- write: the writer alone, on the messages of the controlled run's bag, in the recorder's batches:
  the lean MCAP writer (bag/mcap_file.py) against the mcap package's Writer (the reference), and
  sqlite3 (with its CRC table).
"""
from __future__ import annotations

import argparse
import logging
import os
import resource
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
os.environ.setdefault("ROS_LOG_DIR", tempfile.mkdtemp(prefix="bench_roslog_"))
os.environ.setdefault("ROS_DOMAIN_ID", "78")

from _common import machine  # noqa: E402


def bag_states(path: Path) -> int:
    """The tether_state messages the bag's metadata counts."""
    import yaml
    meta = yaml.safe_load((path / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    return sum(t["message_count"] for t in meta["topics_with_message_count"]
               if t["topic_metadata"]["name"] == "/tether_state")


def bag_bytes(path: Path) -> int:
    return sum(p.stat().st_size for p in path.rglob("*") if p.is_file())


MODES = {   # key: (what is printed, storage, recorder's at_publisher; None: the recorder process)
    None: ("without recording", None, None),
    "publisher": ("mcap, at the publisher", "mcap", True),
    "subscribed": ("mcap, by subscription", "mcap", False),
    "sqlite3": ("sqlite3, at the publisher", "sqlite3", True),
    "process": ("mcap, own process", "mcap", None),
}


def main(argv=None):
    from tether_capture.bag import scenario_yaml_text
    from tether_capture.ros.bringup import run_suite
    from tether_capture.ros import guards
    from tether_capture.ros.nodes.recorder import RecorderNode
    from tether_capture.ros.recorder_process import RecorderProcess
    from tether_capture.scenario import load_scenario

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--process", action="store_true", help="also the recorder in its own process")
    ap.add_argument("--only-suite", action="store_true", help="the suite runs alone (no per-message parts)")
    args = ap.parse_args(argv)
    print(f"machine: {machine()}; load average {os.getloadavg()[0]:.1f}")
    base = load_scenario(ROOT / "config" / "scenarios" / "table3_venus.yaml")
    tmp = Path(tempfile.mkdtemp(prefix="bench_bags_"))
    modes = [m for m in MODES if m != "process" or args.process]
    for label, scen in (("rigid length", base), ("tension-controlled", base.with_values(controller=True))):
        run_suite(scen.with_values(step_s=200.0))    # warm-up (JIT, discovery)
        best, lost = {}, {}
        for i in range(args.repeat):
            for mode in modes:
                _, storage, at_publisher = MODES[mode]
                path = tmp / f"{label.split()[0]}_{mode}_{i}"
                extra, peers, ns, child = [], [], "auto", 0.0
                if at_publisher is not None:
                    extra = [lambda ctx, p=path, s=storage, a=at_publisher: RecorderNode(
                        p, scenario_yaml=scenario_yaml_text(scen), storage=s, context=ctx, at_publisher=a)]
                elif mode == "process":     # started first; the run waits until it has matched
                    ns = guards.run_namespace()
                    peers = [RecorderProcess(path, scenario=scen, namespace=ns)]
                marks = {}
                c0 = time.process_time()
                try:
                    # CPU time of the stepping alone (first spin to the final state), and of the rest (the
                    # nodes' and the recorder's start and end) apart; the wall rate is the stepping's
                    r = run_suite(scen, extra_nodes=extra, peers=peers, namespace=ns,
                                  on_ready=lambda _d: marks.setdefault("ready", time.process_time()),
                                  progress=lambda s: s.finished and marks.setdefault("end", time.process_time()))
                    total = time.process_time() - c0
                    cpu = marks["end"] - marks["ready"]
                    fixed = total - cpu
                finally:
                    if peers:
                        u0 = resource.getrusage(resource.RUSAGE_CHILDREN)
                        status = peers[0].stop()
                        u1 = resource.getrusage(resource.RUSAGE_CHILDREN)
                        child = (u1.ru_utime + u1.ru_stime - u0.ru_utime - u0.ru_stime)
                        if status != 0:
                            raise SystemExit(f"the recorder process exited with status {status}")
                wall_rate, cpu_step = r.steps / r.wall_s, cpu / r.steps
                if mode is not None:
                    lost[mode] = max(lost.get(mode, 0), r.steps + 1 - bag_states(path))
                old = best.get(mode)
                best[mode] = (max(old[0], wall_rate) if old else wall_rate,
                              min(old[1], cpu_step) if old else cpu_step, r.steps, path,
                              min(old[4], child / r.steps) if old else child / r.steps,
                              min(old[5], fixed) if old else fixed)
        idle_cpu = None
        if args.process:    # the recorder process's start-up and stop alone (no run): in its CPU per step above
            u0 = resource.getrusage(resource.RUSAGE_CHILDREN)
            idle = RecorderProcess(tmp / f"{label.split()[0]}_idle", scenario=scen, namespace=guards.run_namespace())
            idle.heard.wait(30)
            idle.stop()
            u1 = resource.getrusage(resource.RUSAGE_CHILDREN)
            idle_cpu = u1.ru_utime + u1.ru_stime - u0.ru_utime - u0.ru_stime
        r0, c0, steps, _, _, f0 = best[None]
        print(f"{label}: {steps} steps, best of {args.repeat}; load average {os.getloadavg()[0]:.1f}")
        print(f"  {MODES[None][0]:27s} {r0:8.0f} steps/s   {c0 * 1e6:7.1f} us CPU/step           "
              f"start and end {f0 * 1e3:6.1f} ms CPU")
        for mode in modes[1:]:
            r1, c1, _, path, child, f1 = best[mode]
            print(f"  recording, {MODES[mode][0]:16s} {r1:8.0f} steps/s   {c1 * 1e6:7.1f} us CPU/step (+{(c1 - c0) * 1e6:5.1f})   "
                  f"start and end {f1 * 1e3:6.1f} ms CPU (+{(f1 - f0) * 1e3:5.1f})   cost {100 * (1 - r1 / r0):5.1f} % of "
                  f"the rate (wall), {100 * (1 - c0 / c1):5.1f} % (CPU)   bag {bag_bytes(path) / 1e6:.1f} MB, at worst "
                  f"{lost[mode]} of {steps + 1} states lost"
                  + (f"   (the recorder process: {child * 1e6:.1f} us CPU/step, its start-up and stop included; "
                     f"those alone, without a run: {idle_cpu:.2f} s CPU = {idle_cpu / steps * 1e6:.1f} us/step)"
                     if mode == "process" else ""))
        pub, sub = best["publisher"][1] - c0, best["subscribed"][1] - c0
        print(f"  ratio: recording at the publisher adds {pub * 1e6:.1f} us CPU a step ({100 * pub / (c0 + pub):.1f} % of "
              f"the rate), by subscription {sub * 1e6:.1f} us ({100 * sub / (c0 + sub):.1f} %): x{pub / sub:.2f}"
              if sub > 0 else "  ratio: n/a (no cost measured)")
        last = best["publisher"][3]
    if args.only_suite:
        return
    delivery_and_take(args.repeat)
    writer_alone(last, tmp, args.repeat)


def delivery_and_take(repeat: int, steps: int = 300, per_poll: int = 10):
    """Per message: the publish with and without the recorder's reader, and its take."""
    import rclpy
    from rclpy.node import Node
    from rclpy.serialization import serialize_message
    from rosgraph_msgs.msg import Clock
    from tether_capture_msgs.msg import StepAck, TetherState

    from tether_capture.ros import qos
    from tether_capture.ros.raw_tap import RawTap, recordable

    ctx = rclpy.Context()
    rclpy.init(args=[], context=ctx)
    node = Node("bench_publisher", context=ctx)
    # registered as the suite's publishers are: the publisher-side tap hands their bytes over
    kinds = [(recordable(node, node.create_publisher(Clock, qos.TOPIC_CLOCK, qos.CLOCK)), serialize_message(Clock())),
             (recordable(node, node.create_publisher(TetherState, qos.TOPIC_STATE, qos.STREAM)),
              serialize_message(TetherState())),
             (recordable(node, node.create_publisher(StepAck, qos.TOPIC_ACK, qos.STREAM)), serialize_message(StepAck()))]

    def publish_cost(tap):
        best = float("inf")
        for _ in range(repeat):
            spent = 0.0
            for _ in range(steps // per_poll):
                t0 = time.thread_time()
                for _ in range(per_poll):
                    for pub, data in kinds:
                        pub.publish(data)
                spent += time.thread_time() - t0
                if tap is not None:
                    tap.take()
            best = min(best, spent / (steps * len(kinds)))
        return best

    def take_cost(take):
        """Thread CPU time per message of ``take()`` (returns how many it took), after each poll's steps."""
        best = float("inf")
        for _ in range(repeat):
            spent, n = 0.0, 0
            for _ in range(steps // per_poll):
                for _ in range(per_poll):
                    for pub, data in kinds:
                        pub.publish(data)
                t0 = time.thread_time()
                n += take()
                spent += time.thread_time() - t0
            best = min(best, spent / n)
        return best

    bare = publish_cost(None)
    # at the publisher: the hand-over inside publish, then the tap's take of what was handed over
    tap = RawTap("bench_tap_at_publisher", ctx, at_publisher=True)
    assert len(tap.at_publisher) == 3, "the bench's publishers were not attached"
    handing = publish_cost(tap)
    hand_take = take_cost(lambda: len(tap.take()))
    tap.destroy()
    tap = RawTap("bench_tap", ctx)
    time.sleep(1.0)                               # discovery: the reader matched
    with_reader = publish_cost(tap)
    handles = [(r[2], r[3]) for r in tap.readers]

    def raw_takes():
        n = 0
        for take, msgtype in handles:
            while take(msgtype, True) is not None:
                n += 1
        return n
    raw_take = take_cost(raw_takes)
    tap_take = take_cost(lambda: len(tap.take()))
    tap.destroy()
    node.destroy_node()
    rclpy.shutdown(context=ctx)
    print(f"where a recorded message's time goes (clock, state, ack; {per_poll} steps a poll), best of {repeat}:")
    print(f"  delivery to the recorder's reader, in publish: {1e6 * (with_reader - bare):5.2f} us/message "
          f"(publish {1e6 * bare:.2f} us without it, {1e6 * with_reader:.2f} us with it)")
    print(f"  take: rclpy take_message {1e6 * raw_take:5.2f} us/message; the raw tap's take in all "
          f"{1e6 * tap_take:5.2f} us/message (its Python {1e6 * (tap_take - raw_take):.2f})")
    print(f"  at the publisher instead: the hand-over in publish {1e6 * (handing - bare):5.2f} us/message, "
          f"the tap's take of it {1e6 * hand_take:5.2f} us/message: {1e6 * (handing - bare + hand_take):.2f} "
          f"against {1e6 * (with_reader - bare + tap_take):.2f} by subscription (the writer's share below comes "
          f"on top of both)")


def writer_alone(src: Path, tmp: Path, repeat: int):
    from rosbags.highlevel import AnyReader

    from tether_capture import bag as bagmod

    with AnyReader([src]) as reader:
        records = [(ts, c.topic, bytes(raw)) for c, ts, raw in reader.messages() if c.topic != bagmod.SCENARIO_TOPIC]
    costs = {}
    for i in range(repeat):
        for label, storage, library in (("lean MCAP", "mcap", False), ("mcap.writer", "mcap", True),
                                        ("sqlite3", "sqlite3", False)):
            w = bagmod.BagWriter(tmp / f"w_{storage}_{library}_{i}", storage, "", mcap_library=library)
            c0 = time.process_time()
            for k in range(0, len(records), 12):     # a few steps per 5 ms poll, as the recorder takes them
                w.write_stamped(records[k:k + 12])
                if k % 3000 == 0:
                    w.flush()
            w.close()
            dt = (time.process_time() - c0) / len(records)
            costs[label] = min(costs.get(label, dt), dt)
    print(f"the writer alone, {len(records)} messages, best of {repeat}:")
    for label, dt in costs.items():
        print(f"  {label:12s} {dt * 1e6:6.2f} us CPU/message   x{dt / costs['lean MCAP']:.2f} of the lean writer")


if __name__ == "__main__":
    logging.disable(logging.INFO)
    main()
