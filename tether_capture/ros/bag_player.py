"""Playing a recorded bag back onto its topics (``tether-capture bag play``), as ``ros2 bag play`` does.

Every message is published as recorded (its CDR bytes, never decoded), on its recorded topic
name, with the QoS profile the bag recorded as offered for it (rosbag2's mappings,
bag/metadata.py), in the bag's order; message i leaves at ``start + (t_i - t_0) / rate`` of
wall time (``t`` the recorded time stamps: the simulation's time line), so that a recorded
scenario drives a node under test at the recorded pace, or ``rate`` times faster. ``clock``:
/clock is published from the player (one tick at each message's recorded time, before it)
instead of the recorded /clock. No executor spins: a player only publishes.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field

from . import environment  # noqa: F401  (before rclpy)
from rclpy.node import Node

from . import qos, wire
from ..core import schema

CLOCK_TOPIC = "/clock"
MAX_RATE = schema.ARGUMENTS["rate"].high     # the ceilings of bag play --rate and --wait-s (core/schema.py)
MAX_WAIT_S = schema.ARGUMENTS["wait_s"].high
SLEEP_SLICE_S = 0.1          # the longest sleep between two checks of a stop
FLUSH_S = 10.0               # at the end: the longest wait for the subscribers' acknowledgements


@dataclass
class PlayResult:
    messages: int = 0                                   # published, all loops
    loops: int = 0                                      # complete passes through the bag
    counts: dict = field(default_factory=dict)          # topic -> published
    wall_s: float = 0.0
    max_late_s: float = 0.0                             # the most a message left after its time
    start_monotonic_s: float = 0.0                      # CLOCK_MONOTONIC (time.monotonic) when the first
                                                        # pass began: its message i is due then + (t_i - t_0) / rate
    stopped: bool = False


class BagPlayer(Node):
    """Publishers for the recorded topics; ``play`` sends the messages."""

    def __init__(self, info: dict, *, clock: bool = False, context=None, name: str = "bag_player"):
        super().__init__(name, context=context)
        self.clock = clock
        self.pubs = {}
        for topic, (msgtype, offered) in info.items():
            if clock and topic == CLOCK_TOPIC:
                continue                     # the player's own ticks instead
            profile = qos.profile_from_recorded(offered[0]) if offered else qos.STREAM
            self.pubs[topic] = self.create_publisher(qos.type_class(msgtype), topic, profile)
        self.clock_pub = None
        if clock:
            self.clock_pub = self.create_publisher(qos.type_class("rosgraph_msgs/msg/Clock"), CLOCK_TOPIC, qos.CLOCK)

    def wait_for_subscribers(self, n: int, timeout_s: float, stop=None) -> bool:
        """Until every publisher has ``n`` matched subscriptions (True), or ``timeout_s`` (False)."""
        end = time.monotonic() + timeout_s
        pubs = list(self.pubs.values()) + ([self.clock_pub] if self.clock_pub is not None else [])
        while any(p.get_subscription_count() < n for p in pubs):
            if time.monotonic() > end or (stop is not None and stop()):
                return False
            time.sleep(0.05)
        return True

    def play(self, messages, *, rate: float = 1.0, loop: bool = False, stop=None) -> PlayResult:
        """Publish ``messages`` ((t_ns, topic, bytes), in order) at the recorded pace over ``rate``;
        ``loop``: again from the start, until ``stop()``."""
        out = PlayResult()
        messages = [m for m in messages if m[1] in self.pubs]
        t_start = time.monotonic()
        while messages:
            t0, begin = messages[0][0], time.monotonic()
            if not out.loops:
                out.start_monotonic_s = begin
            last_tick = None
            for ts, topic, data in messages:
                due = begin + (ts - t0) * 1e-9 / rate
                while True:
                    if stop is not None and stop():
                        out.stopped = True
                        out.wall_s = time.monotonic() - t_start
                        return out
                    wait = due - time.monotonic()
                    if wait <= 0:
                        break
                    time.sleep(min(wait, SLEEP_SLICE_S))
                out.max_late_s = max(out.max_late_s, time.monotonic() - due)
                if self.clock_pub is not None and ts != last_tick:
                    self.clock_pub.publish(wire.clock_bytes_ns(ts))
                    last_tick = ts
                self.pubs[topic].publish(data)
                out.messages += 1
                out.counts[topic] = out.counts.get(topic, 0) + 1
            out.loops += 1
            if not loop:
                break
        out.wall_s = time.monotonic() - t_start
        self.flush()
        return out

    def flush(self, timeout_s: float = FLUSH_S):
        """Until every reliable subscriber has acknowledged what was published (at most ``timeout_s``):
        a publisher destroyed at once would drop the last messages still in flight."""
        from rclpy.duration import Duration
        pubs = list(self.pubs.values()) + ([self.clock_pub] if self.clock_pub is not None else [])
        end = time.monotonic() + timeout_s
        for p in pubs:
            p.wait_for_all_acked(Duration(nanoseconds=int(max(0.0, end - time.monotonic()) * 1e9)))
