"""The live view: a Foxglove WebSocket client receives every state of a run, raw CDR, and decodes
it from the advertised schema alone; the markers show the planet, both end masses and the tether."""
import json
import math
import socket
import struct
import threading
import time

import pytest

from suite_helpers import Probe, scenario
from tether_capture.core import InputError
from tether_capture.data import planet_radius
from tether_capture.ros.bringup import run_suite
from tether_capture.ros.foxglove_bridge import FoxgloveBridgeNode, live_view_nodes


def _free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Client(threading.Thread):
    """A Foxglove WebSocket protocol client (the `websockets` package, nothing of the suite's):
    subscribes to every advertised channel and keeps (channel, log time, payload) of each message
    until the last state (finished) and a marker for every state have come, or 60 s of silence."""

    def __init__(self, port):
        super().__init__(daemon=True)
        self.port, self.channels, self.messages, self.error = port, {}, [], None
        self.subprotocol = None

    def run(self):
        from websockets.sync.client import connect
        try:
            t_end = time.monotonic() + 60
            while True:
                try:
                    ws = connect(f"ws://127.0.0.1:{self.port}", subprotocols=["foxglove.sdk.v1"], open_timeout=5)
                    break
                except OSError:
                    if time.monotonic() > t_end:
                        raise
                    time.sleep(0.05)
            with ws:
                self.subprotocol = ws.subprotocol
                self._receive(ws)
        except Exception as exc:   # noqa: BLE001 - reported by the test
            self.error = exc

    def _receive(self, ws):
        from mcap.records import Schema
        from mcap_ros2.decoder import DecoderFactory
        factory = DecoderFactory()       # mcap-ros2-support's dynamic decoder, from the schema text
        subs, decoders, finished_at = {}, {}, None
        while True:
            msg = ws.recv(timeout=60)    # silence only ends a broken run: markers may come seconds late on a busy machine
            if isinstance(msg, str):
                obj = json.loads(msg)
                if obj.get("op") == "advertise":
                    new = []
                    # /tether_state last: its subscription starts the run, so every other channel is
                    # subscribed by then (a marker logged before its channel had a subscriber is dropped)
                    for ch in sorted(obj["channels"], key=lambda c: c["topic"] == "/tether_state"):
                        self.channels[ch["id"]] = ch
                        sub = len(subs) + 1
                        subs[sub] = ch["id"]
                        decoders[ch["id"]] = factory.decoder_for(ch["encoding"], Schema(
                            id=ch["id"], name=ch["schemaName"], encoding=ch["schemaEncoding"],
                            data=ch["schema"].encode()))
                        new.append({"id": sub, "channelId": ch["id"]})
                    ws.send(json.dumps({"op": "subscribe", "subscriptions": new}))
                continue
            if msg[0] != 0x01:       # message data; 0x02 is the server's time
                continue
            sub, log_time = struct.unpack_from("<IQ", msg, 1)
            cid = subs[sub]
            payload = bytes(msg[13:])
            decoded = decoders[cid](payload)     # from the advertised schema text alone
            self.messages.append((self.channels[cid]["topic"], log_time, payload, decoded))
            if self.channels[cid]["topic"] == "/tether_state" and decoded.finished:
                finished_at = time.monotonic()
            markers = sum(1 for m in self.messages if m[0] == "/tether_markers")
            states = sum(1 for m in self.messages if m[0] == "/tether_state")
            if finished_at is not None and markers >= states:
                return


def test_a_client_receives_every_state_raw_and_decodes_it(tmp_path):
    scen = scenario("table3_venus", step_s=100.0)
    port = _free_port()
    client = Client(port)
    client.start()
    probe, bridges = [], []
    # the server waits for the client to disconnect (however busy the machine): every state reaches it
    nodes = live_view_nodes(scen, port, wait_for_client=True, on_ready=bridges.append, linger_s=300.0)
    result = run_suite(scen, extra_nodes=[lambda ctx: probe.append(Probe(ctx)) or probe[0]] + nodes)
    client.join(300)
    assert client.error is None, client.error
    assert client.subprotocol == "foxglove.sdk.v1"
    channels = {c["topic"]: c for c in client.channels.values()}
    for topic in ("/tether_state", "/clock", "/step_ack", "/release_event", "/tether_markers"):
        assert channels[topic]["encoding"] == "cdr" and channels[topic]["schemaEncoding"] == "ros2msg"
    assert channels["/tether_state"]["schemaName"] == "tether_capture_msgs/msg/TetherState"
    assert channels["/tether_state"]["metadata"]["topic_type_hash"].startswith("RIHS01_")
    states = [(t, raw, m) for topic, t, raw, m in client.messages if topic == "/tether_state"]
    # every state of the run, in order, waited for (the first one too)
    assert [m.step for _, _, m in states] == list(range(result.steps + 1))
    # raw CDR: the very bytes DDS delivered to a subscriber, not re-encoded
    assert [raw for _, raw, _ in states] == probe[0].raw
    # logged at the simulation time of the state
    assert all(t == m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec for t, _, m in states)
    last = states[-1][2]
    assert last.released and last.finished
    assert result.release is not None
    assert sum(1 for m in client.messages if m[0] == "/release_event") == 1
    assert bridges[0].forwarded["/tether_state"] == result.steps + 1

    # the markers: planet to scale at the origin, both end masses where the state has them, the tether between
    by_stamp = {(m.header.stamp.sec, m.header.stamp.nanosec): m for _, _, m in states}
    markers = [m for topic, _, _, m in client.messages if topic == "/tether_markers"]
    assert len(markers) == result.steps + 1
    radius = planet_radius("venus")
    for arr in markers:
        planet, main, payload, tether = arr.markers
        st = by_stamp[(planet.header.stamp.sec, planet.header.stamp.nanosec)]
        assert {mk.header.frame_id for mk in arr.markers} == {st.header.frame_id} == {"planet_inertial"}
        assert planet.type == 2 and planet.scale.x == pytest.approx(2 * radius) and planet.pose.position.x == 0.0
        for mk, body in ((main, st.main_spacecraft), (payload, st.payload)):
            assert (mk.pose.position.x, mk.pose.position.y, mk.pose.position.z) == \
                   (body.position.x, body.position.y, body.position.z)
        if st.released:
            assert tether.action == 2       # DELETE: the tether is cut
        else:
            a, b = tether.points
            assert math.dist((a.x, a.y, a.z), (b.x, b.y, b.z)) == pytest.approx(st.length, rel=1e-6)


def test_a_port_in_use_is_one_input_error():
    from tether_capture.ros import environment
    import rclpy
    environment.prepare()
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        ctx = rclpy.Context()
        rclpy.init(context=ctx)
        try:
            with pytest.raises(InputError) as info:
                FoxgloveBridgeNode(s.getsockname()[1], context=ctx)
            assert info.value.parameter == "foxglove" and "free TCP port" in str(info.value)
            with pytest.raises(InputError):
                FoxgloveBridgeNode(70000, context=ctx)
        finally:
            rclpy.shutdown(context=ctx)


def test_run_foxglove_flag(capsys):
    from suite_helpers import SCENARIOS
    from tether_capture import cli
    venus = str(SCENARIOS / "table3_venus.yaml")
    assert cli.main(["run", venus, "--step-s", "200", "--foxglove", "0", "--no-progress", "--json"]) == 0
    cap = capsys.readouterr()
    out = json.loads(cap.out)
    assert out["foxglove"]["url"].startswith("ws://127.0.0.1:") and "live view on ws://" in cap.err
    assert out["foxglove"]["forwarded"]["/tether_state"] == out["steps"] + 1     # all went to the server
    for argv, expect in ((["--foxglove-wait"], "foxglove_wait"), (["--foxglove", "70000"], "foxglove")):
        assert cli.main(["run", venus, "--step-s", "200", "--no-progress"] + argv) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and expect in err[0] and len(err[0]) < 300
