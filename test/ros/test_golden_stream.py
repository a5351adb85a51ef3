"""Golden stream: what a lockstep run publishes is unchanged byte for byte by speed work.

The reference, test/ros/data/golden_stream.json, was recorded from the commit named in the file
with ``python test/ros/test_golden_stream.py --record`` (the controlled runs' tensions are the
interfaces' recipe, core.control.published_eq43, evaluated on the published fields); it
holds, per run and topic, the number of messages and a sha256 per block of BLOCK messages (each
block's digest is over the sha256 of every serialized message in it, in order), and the numbers
of the run's JSON summary (``run --json``) without the wall-clock ones. A fresh run must give the
same serialized messages on every topic a user (or a recorder) sees: tether_state, /clock,
tension_command, length_command, step_ack, release_event.

The runs are in one process under a fixed namespace (the step acks carry the release monitor's
fully qualified name), so the bytes are those of rclpy's own serialization (no transport padding).
"""
from __future__ import annotations

import hashlib
import json
import math
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))   # test/: suite_helpers

from suite_helpers import scenario  # noqa: E402
from tether_capture.ros import environment  # noqa: E402,F401
from rclpy.node import Node  # noqa: E402
from rosgraph_msgs.msg import Clock  # noqa: E402
from tether_capture_msgs.msg import LengthCommand, ReleaseEvent, StepAck, TensionCommand, TetherState  # noqa: E402

from tether_capture.ros import qos  # noqa: E402
from tether_capture.ros.bringup import run_suite, summary_dict  # noqa: E402

GOLDEN = Path(__file__).resolve().parent / "data" / "golden_stream.json"
BLOCK = 256
NAMESPACE = "/golden_stream"
TOPICS = ((qos.TOPIC_STATE, TetherState, qos.STREAM), (qos.TOPIC_CLOCK, Clock, qos.CLOCK),
          (qos.TOPIC_TENSION, TensionCommand, qos.STREAM), (qos.TOPIC_LENGTH, LengthCommand, qos.STREAM),
          (qos.TOPIC_ACK, StepAck, qos.STREAM), (qos.TOPIC_RELEASE, ReleaseEvent, qos.LATCHED_READER))
WALL_CLOCK_FIELDS = ("wall_s", "steps_per_s", "start_wait_s")

# name -> (scenario file, changes): the default test runs the cheap ones, the slow test all
RUNS = {
    "venus_rigid": ("table3_venus", {}),
    "venus_rigid_10s": ("table3_venus", {"step_s": 10.0}),
    "case1_controlled_10s": ("table4_case1", {"step_s": 10.0}),
    "case1_controlled": ("table4_case1", {}),
}
CHEAP = ("venus_rigid", "case1_controlled_10s")


class RawTap(Node):
    """The serialized messages of every user-visible topic, in arrival order."""

    def __init__(self, context):
        super().__init__("golden_tap", context=context)
        self.raw = {t: [] for t, _, _ in TOPICS}
        for t, m, p in TOPICS:
            self.create_subscription(m, t, self.raw[t].append, p, raw=True)


def digest(stream: list) -> dict:
    per_msg = [hashlib.sha256(bytes(b)).digest() for b in stream]
    blocks = [hashlib.sha256(b"".join(per_msg[i:i + BLOCK])).hexdigest() for i in range(0, len(per_msg), BLOCK)]
    return {"count": len(stream), "blocks": blocks}


def record(name: str, extra_nodes=()) -> dict:
    file, changes = RUNS[name]
    taps = []
    r = run_suite(scenario(file, **changes), namespace=NAMESPACE,
                  extra_nodes=[lambda ctx: taps.append(RawTap(ctx)) or taps[-1], *extra_nodes])
    summary = {k: v for k, v in summary_dict(r).items() if k not in WALL_CLOCK_FIELDS}
    return {"topics": {t: digest(s) for t, s in taps[0].raw.items()}, "summary": summary}


def first_mismatch(want: dict, got: dict):
    """None, or a readable description of the first difference."""
    for topic, w in want["topics"].items():
        g = got["topics"][topic]
        for i, (a, b) in enumerate(zip(w["blocks"], g["blocks"])):
            if a != b:
                return f"{topic}: messages {i * BLOCK}..{i * BLOCK + BLOCK - 1} differ"
        if w["count"] != g["count"]:
            return f"{topic}: {g['count']} messages, recorded {w['count']}"
    if json.loads(json.dumps(got["summary"])) != want["summary"]:
        diff = {k: (want["summary"].get(k), v) for k, v in got["summary"].items() if want["summary"].get(k) != v}
        return f"summary differs: {diff}"
    return None


def _golden():
    return json.loads(GOLDEN.read_text())["runs"]


def _check(name):
    want = _golden()[name]
    got = record(name)
    assert first_mismatch(want, got) is None, first_mismatch(want, got)
    # the recorded run did something worth comparing: every step answered in time (the watchdog
    # never stood in), states for every step, a release (rigid) or a command for every step
    assert want["summary"]["stale_commands"] == 0 and want["summary"]["fault"] == 0
    assert want["topics"][qos.TOPIC_STATE]["count"] == want["summary"]["steps"] + 1 > 100
    if "controlled" in name:
        assert want["topics"][qos.TOPIC_TENSION]["count"] == want["summary"]["steps"]
    else:
        assert want["summary"]["release"] is not None and want["topics"][qos.TOPIC_RELEASE]["count"] == 1


@pytest.mark.parametrize("name", CHEAP)
def test_lockstep_stream_is_the_recorded_one(name):
    _check(name)


@pytest.mark.slow
@pytest.mark.parametrize("name", [n for n in RUNS if n not in CHEAP])
def test_lockstep_stream_is_the_recorded_one_all_runs(name):
    _check(name)


@pytest.mark.parametrize("name", ["venus_rigid_10s", "case1_controlled_10s"])
def test_recording_at_the_publisher_leaves_the_stream_as_it_was(tmp_path, name):
    """With the in-process recorder attached to the suite's publishers (ros/raw_tap.py), every topic
    still carries the golden stream (the release event, published as an object, included: its bytes
    are rmw's, zero padding and all), the summary is the same, and the bag holds those messages."""
    from mcap.reader import make_reader
    from tether_capture import bag as bagmod
    from tether_capture.ros.nodes.recorder import RecorderNode

    file, changes = RUNS[name]
    scen, recs = scenario(file, **changes), []
    got = record(name, [lambda ctx: recs.append(RecorderNode(
        tmp_path / "b", scenario_yaml=bagmod.scenario_yaml_text(scen), context=ctx)) or recs[-1]])
    want = _golden()[name]
    assert {"/tether_state", "/clock", "/release_event", "/step_ack"} <= set(recs[0].recorded_at_publisher)
    assert ("/tension_command" in recs[0].recorded_at_publisher) == ("controlled" in name)
    assert first_mismatch(want, got) is None, first_mismatch(want, got)
    with open(next((tmp_path / "b").glob("*.mcap")), "rb") as fh:
        in_bag = [(c.topic, bytes(m.data)) for _s, c, m in make_reader(fh).iter_messages()]
    for topic, w in want["topics"].items():
        assert digest([d for t, d in in_bag if t == "/" + topic.lstrip("/")]) == w, topic
    assert want["topics"][qos.TOPIC_RELEASE]["count"] == (0 if "controlled" in name else 1)


def test_the_comparison_sees_a_one_bit_change():
    """The check itself can fail: one flipped bit in one state, or one message fewer."""
    states = [bytes([i % 256]) * 40 for i in range(600)]
    want = {"topics": {"s": digest(states)}, "summary": {"x": 1.0}}
    flipped = list(states)
    flipped[300] = bytes([flipped[300][0] ^ 1]) + flipped[300][1:]
    assert "messages 256..511" in first_mismatch(want, {"topics": {"s": digest(flipped)}, "summary": {"x": 1.0}})
    assert "messages 512..767" in first_mismatch(want, {"topics": {"s": digest(states[:-1])}, "summary": {"x": 1.0}})
    assert "summary" in first_mismatch(want, {"topics": {"s": digest(states)}, "summary": {"x": math.nextafter(1.0, 2)}})
    assert first_mismatch(want, {"topics": {"s": digest(states)}, "summary": {"x": 1.0}}) is None


if __name__ == "__main__" and "--record" in sys.argv:
    import logging
    import subprocess
    logging.disable(logging.INFO)
    commit = subprocess.run(["git", "rev-parse", "HEAD"], capture_output=True, text=True,
                            cwd=GOLDEN.parent.parent).stdout.strip()
    out = {"recorded_from_commit": commit, "block": BLOCK, "namespace": NAMESPACE,
           "runs": {n: record(n) for n in RUNS}}
    GOLDEN.parent.mkdir(exist_ok=True)
    GOLDEN.write_text(json.dumps(out, indent=1, allow_nan=False) + "\n")
    print(f"wrote {GOLDEN}: " + ", ".join(f"{n} {r['topics'][qos.TOPIC_STATE]['count']} states"
                                          for n, r in out["runs"].items()))


def test_packed_messages_are_rclpys_bytes():
    """ros/wire.py's packed messages decode (with rclpy) to the message they stand for and have
    its serialized length; padding is zero, as in what rmw publishes (rclpy's serialize_message
    leaves its padding bytes unset, so the bytes themselves are compared on the run's stream)."""
    import dataclasses
    from rclpy.serialization import deserialize_message, serialize_message
    from tether_capture.incore import make_stepper
    from tether_capture.ros import wire
    from tether_capture.ros.convert import FRAME_ID, stamp, state_msg

    st = make_stepper(scenario("table4_case1"))
    for _ in range(30):
        st.advance(2000.0)
    s = st.state()
    odd = dataclasses.replace(s, released=True, fault=3, stale_commands=7, rejected_commands=2**32 - 1,
                              finished=True, step=2**40, sim_time=12345.678901234)

    def stamped(msg):
        msg.header.stamp, msg.header.frame_id = stamp(3.5), FRAME_ID
        return msg

    def same(raw, msg):
        assert deserialize_message(raw, type(msg)) == msg and len(raw) == len(serialize_message(msg))

    for state in (s, odd):
        same(wire.state_bytes(state), state_msg(state))
    c = Clock()
    c.clock = stamp(odd.sim_time)
    same(wire.clock_bytes(odd.sim_time), c)
    sec, ns = wire.stamp_parts(3.5)
    same(wire.ack_bytes(sec, ns, 99, wire.cdr_string("/ns/release_monitor")),
         stamped(StepAck(step=99, participant="/ns/release_monitor")))
    same(wire.tension_bytes(sec, ns, 5, 1.5, True, -3.0, 1e5, 100.0, 10.0, 1.0, 1e5),
         stamped(TensionCommand(step=5, tension=1.5, saturated=True, unsaturated_tension=-3.0, length_command=1e5,
                                k1=100.0, k2=10.0, tension_min=1.0, tension_max=1e5)))
    lc = stamped(LengthCommand(step=5, length=99999.5))
    same(wire.length_bytes(sec, ns, 5, 99999.5), lc)
    # and read back: any frame_id, and a message that is not one
    lc.header.frame_id = "another_frame_of_odd_length"
    assert wire.length_fields(serialize_message(lc)) == (5, 99999.5)
    assert wire.length_fields(b"\x00\x01\x00\x00\xff") is None and wire.clock_stamp(b"xx") is None
