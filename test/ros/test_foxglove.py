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


def _connect(port):
    """A WebSocket connection to the bridge (the `websockets` package), once the server listens."""
    from websockets.sync.client import connect
    t_end = time.monotonic() + 60
    while True:
        try:
            return connect(f"ws://127.0.0.1:{port}", subprotocols=["foxglove.sdk.v1"], open_timeout=5)
        except OSError:
            if time.monotonic() > t_end:
                raise
            time.sleep(0.05)


class Client(threading.Thread):
    """A Foxglove WebSocket protocol client (the `websockets` package, nothing of the suite's):
    subscribes to every advertised channel and keeps (channel, log time, payload) of each message
    until the last state (finished) and a marker for every state have come, or 60 s of silence."""

    def __init__(self, port):
        super().__init__(daemon=True)
        self.port, self.channels, self.messages, self.error = port, {}, [], None
        self.subprotocol = None

    def run(self):
        try:
            with _connect(self.port) as ws:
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


class ControlClient(threading.Thread):
    """A Foxglove WebSocket client of the parameters and services capabilities (JSON getParameters
    and setParameters, binary service calls encoded from the advertised schemas alone): reads the
    controller's k1, sets it, steps the paused suite one step and ends the run (STATE_QUITTING),
    keeping every state and tension command it received and every answer."""

    def __init__(self, port, controller, new_k1):
        super().__init__(daemon=True)
        self.port, self.controller, self.new_k1 = port, controller, new_k1
        self.error, self.capabilities, self.services, self.answers = None, None, {}, {}
        self.states, self.commands = {}, {}

    def run(self):
        try:
            with _connect(self.port) as ws:
                self._script(ws)
        except Exception as exc:   # noqa: BLE001 - reported by the test
            self.error = exc

    def _script(self, ws):
        from mcap_ros2._dynamic import serialize_dynamic   # mcap-ros2-support's encoder, from the schema text
        from mcap_ros2.decoder import DecoderFactory
        self.ws, self.factory, self.subs, self.call_id = ws, DecoderFactory(), {}, 0
        self._until(lambda: self.capabilities is not None and self.services and self.subs)
        self._until(lambda: 0 in self.states and 0 in self.commands)     # paused after step 0, answered
        k1 = self.controller + ".k1"
        self.answers["before"] = self._parameters({"op": "getParameters", "parameterNames": [k1], "id": "before"})
        self.answers["set"] = self._parameters({"op": "setParameters", "id": "set", "parameters": [
            {"name": k1, "value": self.new_k1, "type": "float64"}]})
        self.answers["step"] = self._call("step_simulation", {"steps": 1}, serialize_dynamic)
        self._until(lambda: 1 in self.states and 1 in self.commands)
        # the controller's own check refuses k1 < 0: it reads back what it holds
        self.answers["refused"] = self._parameters({"op": "setParameters", "id": "refused", "parameters": [
            {"name": k1, "value": -1.0, "type": "float64"}]})
        self.answers["all"] = self._parameters({"op": "getParameters", "parameterNames": [], "id": "all"})
        self.answers["quit"] = self._call("set_simulation_state", {"state": {"state": 3}}, serialize_dynamic)

    def _parameters(self, request):
        self.ws.send(json.dumps(request))
        got = {}
        self._until(lambda: got, lambda obj: obj.get("op") == "parameterValues" and obj.get("id") == request["id"]
                    and got.update(obj))
        return {p["name"]: p["value"] for p in got["parameters"]}

    def _call(self, short, fields, serialize_dynamic):
        from mcap.records import Schema
        service = next(s for s in self.services.values() if s["name"].endswith("/" + short))
        req = service["request"]
        payload = serialize_dynamic(req["schemaName"], req["schema"])[req["schemaName"]](fields)
        self.call_id += 1
        enc = req["encoding"].encode()
        self.ws.send(struct.pack("<BIII", 0x02, service["id"], self.call_id, len(enc)) + enc + payload)
        answer = {}
        self._until(lambda: answer, binary=lambda sid, cid, data: cid == self.call_id and answer.update(data=data))
        res = service["response"]
        decode = self.factory.decoder_for(res["encoding"], Schema(id=1, name=res["schemaName"],
                                                                  encoding=res["schemaEncoding"],
                                                                  data=res["schema"].encode()))
        return decode(answer["data"])

    def _until(self, done, on_json=None, binary=None):
        from mcap.records import Schema
        while not done():
            msg = self.ws.recv(timeout=120)
            if isinstance(msg, str):
                obj = json.loads(msg)
                op = obj.get("op")
                if op == "serverInfo":
                    self.capabilities = obj["capabilities"]
                elif op == "advertiseServices":
                    self.services.update({s["id"]: s for s in obj["services"]})
                elif op == "serviceCallFailure":
                    raise AssertionError(obj)
                elif op == "advertise":
                    new = []
                    for ch in obj["channels"]:
                        if ch["topic"] in ("/tether_state", "/tension_command"):
                            sub = len(self.subs) + 1
                            self.subs[sub] = (ch["topic"], self.factory.decoder_for(ch["encoding"], Schema(
                                id=ch["id"], name=ch["schemaName"], encoding=ch["schemaEncoding"],
                                data=ch["schema"].encode())))
                            new.append({"id": sub, "channelId": ch["id"]})
                    # /tether_state last: its subscription starts the run
                    new.sort(key=lambda n: self.subs[n["id"]][0] == "/tether_state")
                    self.ws.send(json.dumps({"op": "subscribe", "subscriptions": new}))
                elif on_json is not None:
                    on_json(obj)
            elif msg[0] == 0x01:          # message data
                sub, _log_time = struct.unpack_from("<IQ", msg, 1)
                topic, decode = self.subs[sub]
                m = decode(bytes(msg[13:]))
                (self.states if topic == "/tether_state" else self.commands)[m.step] = m
            elif msg[0] == 0x03 and binary is not None:   # service call response
                sid, cid, n = struct.unpack_from("<III", msg, 1)
                binary(sid, cid, bytes(msg[13 + n:]))


def test_a_client_sets_the_controller_gain_and_steps_the_suite_through_the_bridge():
    # 100-s steps: by step 1 the length is far enough from its command for k1 to tell
    # a patient watchdog, but not the test session's 3600 s: with that, the paused run does not end
    # after the client's quit (ros/sim_control), which a minute does not show
    scen = scenario("table4_case1", step_s=100.0, command_timeout_s=60.0)
    port = _free_port()
    new_k1 = 1.0e5        # the scenario's k1 is 100 (Table 4)
    client = ControlClient(port, "/fox_control/tether_controller", new_k1)
    client.start()
    nodes = live_view_nodes(scen, port, wait_for_client=True, linger_s=300.0)
    result = run_suite(scen, extra_nodes=nodes, sim_control=True, start_state="paused",
                       ros_args=["-r", "__ns:=/fox_control"])
    client.join(300)
    assert client.error is None, repr(client.error)
    assert {"parameters", "services", "time"} <= set(client.capabilities)
    names = {s["name"] for s in client.services.values()}
    assert "/fox_control/tether_dynamics/step_simulation" in names
    assert all(s["type"].startswith("tether_capture_msgs/srv/") for s in client.services.values())
    k1 = "/fox_control/tether_controller.k1"
    assert client.answers["before"] == {k1: 100.0}
    assert client.answers["set"] == {k1: new_k1}
    assert client.answers["step"].result.result == 1          # Result.RESULT_OK
    assert client.answers["refused"] == {k1: new_k1}           # k1 >= 0: refused, unchanged
    assert client.answers["all"][k1] == new_k1 and client.answers["all"]["/fox_control/tether_controller.k2"] == 10.0
    assert client.answers["quit"].result.result == 1
    # the step advanced: step 1 came, then (QUITTING) the last state, nothing further
    assert sorted(client.states)[:2] == [0, 1] and result.steps == 1
    # step 0 was answered with the old gain, step 1 with the new one: eq (43) from the state's fields
    c0, c1 = client.commands[0], client.commands[1]
    assert (c0.k1, c1.k1) == (100.0, new_k1)
    s1 = client.states[1]
    L = s1.nominal_length

    def law(gain):
        u = gain * (s1.length - c1.length_command) / L + c1.k2 * s1.length_rate / (L * s1.true_anomaly_rate)
        return s1.zero_acceleration_tension + s1.tension_per_unit_u * u
    assert c1.unsaturated_tension == pytest.approx(law(new_k1), rel=1e-9)
    assert abs(law(new_k1) - law(100.0)) > 1e-6 * abs(law(100.0))
