"""``tether-capture bag play``: a recorded run published again, to a subscriber in another process.

The reference is the bag itself (its messages as rosbags reads them, their recorded time stamps):
every message arrives, in the recorded order, as the bytes recorded, and no message arrives
before its recorded time over the rate, measured from when the player began on the clock both
processes share (a player is never early; being late depends on the machine and is not asserted)."""
import json
import os
import subprocess
import sys

import pytest

from suite_helpers import cli_recorded_bag

RATE = 4000.0          # about 58 states of 200 s: about 2.9 s of playing
PLAYED = ("/clock", "/tether_state", "/step_ack", "/release_event")

LISTENER = r"""
import hashlib, json, sys, time
from tether_capture.ros import environment, qos
import rclpy
from rclpy.node import Node
expected = json.loads(sys.argv[1])
rclpy.init(args=[])
node = Node("bag_play_listener")
got = {t: [] for t in expected}
for t in qos.TOPICS:
    name = t.recorded_name
    if name in got:
        node.create_subscription(qos.message_class(t), name,
                                 lambda data, name=name: got[name].append((time.monotonic(), bytes(data))),
                                 qos.profile(t.reader_qos), raw=True)
print("ready", flush=True)
end = time.monotonic() + 120
while time.monotonic() < end and any(len(got[t]) < n for t, n in expected.items()):
    rclpy.spin_once(node, timeout_sec=0.05)
print(json.dumps({t: [(w, d.rstrip(b"\0").hex()) for w, d in v] for t, v in got.items()}), flush=True)
"""


@pytest.fixture(scope="module")
def venus_bag(tmp_path_factory):
    return cli_recorded_bag(tmp_path_factory.mktemp("play") / "venus")


def play_to_listener(capsys, bag, topics, expected, *extra):
    """``bag play`` here, a listener in its own process: (the player's JSON, what the listener got)."""
    from tether_capture import cli
    listener = subprocess.Popen([sys.executable, "-c", LISTENER, json.dumps(expected)],
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        assert listener.stdout.readline().strip() == "ready"
        capsys.readouterr()
        code = cli.main(["bag", "play", str(bag), "--rate", str(RATE), "--topics", *topics,
                         "--wait-subscribers", "1", "--wait-s", "120", "--json", *extra])
        played = json.loads(capsys.readouterr().out)
        out, _ = listener.communicate(timeout=150)
    finally:
        if listener.poll() is None:
            listener.kill()
    assert code == 0 and played["subscribers_matched"], played
    return played, json.loads(out.strip().splitlines()[-1])


def test_bag_play_publishes_every_recorded_message_in_order_at_the_recorded_pace(venus_bag, capsys):
    from tether_capture import cli
    from tether_capture.bag.reader import raw_messages

    bag = venus_bag
    info, messages = raw_messages(bag, PLAYED)
    expected = {t: sum(1 for m in messages if m[1] == t) for t in PLAYED}
    assert expected["/tether_state"] > 50 and expected["/release_event"] == 1   # a whole flyby, one cut
    played, got = play_to_listener(capsys, bag, PLAYED, expected)
    assert played["counts"] == expected and played["loops"] == 1
    for topic in PLAYED:
        recorded = [(ts, data.rstrip(b"\0").hex()) for ts, t, data in messages if t == topic]
        arrived = got[topic]
        assert [d for _, d in arrived] == [d for _, d in recorded], topic      # every message, in order, as recorded
        # never early: message i is due (t_i - t_0) / rate after the pass began (the player's
        # CLOCK_MONOTONIC, which the listener's shares), and it cannot arrive before it leaves; a
        # late delivery only adds to the arrival time, so nothing here assumes the listener keeps pace
        t_first = min(m[0] for m in messages)
        for (w, _), (ts, _) in zip(arrived, recorded):
            assert w >= played["start_monotonic_s"] + (ts - t_first) * 1e-9 / RATE, topic
    # the recorded QoS: the release event is latched (transient local) as recorded
    assert info["/release_event"][1][0]["durability"] == "transient_local"
    # a topic the bag does not have: named, with the ones it has
    assert cli.main(["bag", "play", str(bag), "--topics", "/nothing"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("tether-capture: error: topics = '/nothing'") and "/clock" in err[0]


@pytest.mark.parametrize("argv, word", [(["--rate", "0"], "rate"), (["--rate", "-2"], "rate"),
                                         (["--rate", "nan"], "rate"), (["--wait-subscribers", "-1"], "wait_subscribers"),
                                         (["--wait-s", "1e9"], "wait_s")])
def test_bag_play_refuses_bad_options_in_one_line(tmp_path, capsys, argv, word):
    from tether_capture import cli
    capsys.readouterr()
    assert cli.main(["bag", "play", str(tmp_path / "any_bag"), *argv]) == 2   # checked before the bag is read
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("tether-capture: error: " + word) and "allowed" in err[0], err


def test_bag_play_clock_ticks_at_each_recorded_time(venus_bag, capsys):
    """--clock: the player's /clock, one tick at each played message's recorded time, before it,
    instead of the recorded /clock."""
    from rclpy.serialization import deserialize_message
    from rosgraph_msgs.msg import Clock
    from tether_capture.bag.reader import raw_messages

    _, messages = raw_messages(venus_bag, ["/tether_state"])
    stamps = [ts for ts, _, _ in messages]
    played, got = play_to_listener(capsys, venus_bag, ["/tether_state", "/clock"],
                                   {"/tether_state": len(stamps), "/clock": len(set(stamps))}, "--clock")
    assert played["counts"] == {"/tether_state": len(stamps)}          # the recorded /clock is not played
    # a Clock is 12 bytes of CDR (header, sec, nanosec): the zeros the listener stripped put back
    ticks = [deserialize_message((bytes.fromhex(d) + bytes(12))[:12], Clock).clock for _, d in got["/clock"]]
    assert [t.sec * 10**9 + t.nanosec for t in ticks] == sorted(set(stamps))
